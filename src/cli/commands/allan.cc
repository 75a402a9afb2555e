// magcal allan FILE.csv --rate HZ [--tau LIST] [--json OUT|-]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli/views/format.h"
#include "cli/commands/commands.h"
#include "cli/io.h"
#include "magcal/allan.h"
#include "magcal/csv.h"
#include "magcal/error.h"

namespace magcal::cli {
namespace {

std::string Report(const AllanResult& r, const std::string& source,
                   const std::string& rate_note,
                   const std::vector<Warning>& warnings) {
  std::ostringstream out;
  char buf[256];
  out << "magcal allan: " << source << "\n";
  std::snprintf(buf, sizeof buf, "  %lld samples at %.6g Hz (%.6g s)\n",
                static_cast<long long>(r.samples), r.rate_hz,
                static_cast<double>(r.samples) / r.rate_hz);
  out << buf;
  if (!rate_note.empty()) out << "  " << rate_note << "\n";
  for (const Warning& w : warnings) out << "  warning: " << w.message << "\n";
  out << "\n  Allan deviation, input units: overlapping (IEEE 952 / NIST SP "
         "1065) and non-overlapping (eq 12)\n";
  out << "       tau_s         m     oadev_x     oadev_y     oadev_z"
         "      adev_x      adev_y      adev_z\n";
  for (std::size_t i = 0; i < r.m.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    std::snprintf(buf, sizeof buf,
                  "  %10.5g %9lld %11.4g %11.4g %11.4g %11.4g %11.4g %11.4g\n",
                  r.tau_s[i], static_cast<long long>(r.m[i]), r.oadev(0, c),
                  r.oadev(1, c), r.oadev(2, c), r.adev(0, c), r.adev(1, c),
                  r.adev(2, c));
    out << buf;
  }
  std::snprintf(buf, sizeof buf,
                "\n  white noise (oadev at tau0), 1 sigma per sample: "
                "%.4g %.4g %.4g\n",
                r.white_noise(0), r.white_noise(1), r.white_noise(2));
  out << buf;
  std::snprintf(buf, sizeof buf,
                "  as a density (x sqrt(tau0)), units sqrt(s):          "
                "%.4g %.4g %.4g\n",
                r.white_noise_density(0), r.white_noise_density(1),
                r.white_noise_density(2));
  out << buf;
  out << "  minimum of oadev at tau_s:";
  for (int j = 0; j < 3; ++j) {
    out << Fmt(" %.5g", r.tau_s[static_cast<std::size_t>(r.index_at_min(j))]);
  }
  out << "\n  recommended samples per step (minimum of the summed variance): "
      << r.recommended_samples_per_step;
  if (!r.minimum_found) {
    out << " (a lower bound: the deviation still falls at the longest tau; "
           "record longer to see where averaging stops paying)";
  }
  out << "\n";
  return out.str();
}

nlohmann::json AllanJson(const AllanResult& r) {
  nlohmann::json j;
  j["tau_s"] = r.tau_s;
  j["m"] = r.m;
  nlohmann::json oadev = nlohmann::json::array(),
                 adev = nlohmann::json::array();
  for (int c = 0; c < 3; ++c) {
    std::vector<double> o(r.oadev.cols()), a(r.adev.cols());
    for (Eigen::Index i = 0; i < r.oadev.cols(); ++i) {
      o[static_cast<std::size_t>(i)] = r.oadev(c, i);
      a[static_cast<std::size_t>(i)] = r.adev(c, i);
    }
    oadev.push_back(o);
    adev.push_back(a);
  }
  j["oadev"] = oadev;
  j["adev"] = adev;
  j["oadev_relative_error"] = r.relative_error;
  j["white_noise"] = ToJson(r.white_noise);
  j["white_noise_density"] = ToJson(r.white_noise_density);
  j["recommended_samples_per_step"] = r.recommended_samples_per_step;
  j["minimum_found"] = r.minimum_found;
  j["samples"] = r.samples;
  j["rate_hz"] = r.rate_hz;
  return j;
}

struct AllanArgs {
  std::string input;
  std::string json_path;
  double rate_hz = 0.0;
  std::vector<double> tau_s;
  int min_clusters = AllanOptions{}.min_clusters;
  bool quiet = false;
  InputOptions input_options;
};

void AddAllanOptions(CLI::App* cmd, AllanArgs* args) {
  cmd->add_option("file", args->input, "Input CSV file")->required();
  cmd->add_option("--rate", args->rate_hz,
                  "Sample rate, Hz (default: estimated from a t_s column)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--tau", args->tau_s,
                  "Taus to evaluate, s, comma-separated (default: octave "
                  "grid); one the record has no room for is dropped with a "
                  "warning")
      ->delimiter(',')
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-clusters", args->min_clusters,
                  "Octave grid: stop where fewer clusters remain")
      ->capture_default_str()
      ->check(CLI::Range(2, 1 << 30));
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the table");
  AddInputOptions(cmd, &args->input_options);
}

// The static record: free-rotation columns (bx,by,bz[,t_s]); throws
// InputError for turntable columns.
Dataset ReadStaticFile(const std::string& path, const ReadOptions& options) {
  ReadOptions read = options;
  read.binning = Binning::kOff;  // the Allan deviation needs every sample
  Dataset data = ReadCsv(path, read);
  if (data.kind != DataKind::kFreeRotation) {
    throw InputError(path, 0, 0,
                     "expected a static record (bx,by,bz[,t_s]), found "
                     "turntable columns (" +
                         read.sweep_column + "," + read.angle_column + ")");
  }
  return data;
}

// The options of ComputeAllan: the rate from --rate or else from the time
// stamps (said in *rate_note). Throws CLI::ValidationError when there is
// neither.
AllanOptions ResolveAllanOptions(const AllanArgs& args, const Dataset& data,
                                 const ReadOptions& read,
                                 std::string* rate_note) {
  AllanOptions options;
  options.tau_s = args.tau_s;
  options.min_clusters = args.min_clusters;
  if (args.rate_hz > 0.0) {
    options.rate_hz = args.rate_hz;
  } else if (!RateFromTimeStamps(data.samples, &options.rate_hz, rate_note)) {
    throw CLI::ValidationError(
        "--rate", "required: the file has no increasing " + read.time_column +
                      " column to estimate it from");
  }
  return options;
}

// Why the record of `n` samples at `rate_hz` has no room for `tau`, or ""
// where it has (1 <= m <= (M - 1) / 2).
std::string TauOutsideRecord(double tau, double rate_hz, std::int64_t n) {
  const std::int64_t m = AveragingFactor(tau, rate_hz);
  const std::int64_t max_m = MaxAveragingFactor(n);
  if (m >= 1 && m <= max_m) return "";
  char buf[256];
  std::snprintf(buf, sizeof buf, "tau %.6g s is m = %lld samples at %.6g Hz, ",
                tau, static_cast<long long>(m), rate_hz);
  std::string why = buf;
  if (m < 1) return why + "less than one sample";
  std::snprintf(buf, sizeof buf,
                "more than the %lld that the record of %lld samples allows",
                static_cast<long long>(max_m), static_cast<long long>(n));
  return why + buf;
}

// The taus of --tau that the record has room for; each other one is dropped
// with a warning. Throws InputError when none is left.
std::vector<double> TausInRecord(const AllanArgs& args, double rate_hz,
                                 std::int64_t n,
                                 std::vector<Warning>* warnings) {
  const double tau0 = 1.0 / rate_hz;
  char range[128];
  std::snprintf(range, sizeof range,
                "taus from %.6g s to %.6g s (m = 1 to %lld)", tau0, static_cast<double>(MaxAveragingFactor(n)) * tau0,
                static_cast<long long>(MaxAveragingFactor(n)));
  std::vector<double> kept;
  std::string reasons;
  for (double tau : args.tau_s) {
    const std::string why = TauOutsideRecord(tau, rate_hz, n);
    if (why.empty()) {
      kept.push_back(tau);
      continue;
    }
    warnings->push_back({WarningCode::kTauDropped,
                         why + ": dropped; the record has room for " + range});
    reasons += (reasons.empty() ? "" : "; ") + why;
  }
  if (!args.tau_s.empty() && kept.empty()) {
    throw InputError(args.input, 0, 0,
                     "no tau of --tau fits the record: expected " +
                         std::string(range) + ", found " + reasons);
  }
  return kept;
}

// The samples as rows x, y, z; throws InputError for fewer than 3.
Eigen::MatrixX3d SampleMatrix(const std::string& path, const Dataset& data) {
  if (data.samples.size() < 3) {
    throw InputError(
        path, 0, 0,
        "needs at least 3 samples for an Allan deviation, found " +
            std::to_string(data.samples.size()));
  }
  Eigen::MatrixX3d samples(static_cast<Eigen::Index>(data.samples.size()), 3);
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
    samples.row(static_cast<Eigen::Index>(i)) = data.samples[i].b.transpose();
  }
  return samples;
}

int RunAllan(const AllanArgs& args) {
  RefuseOverwritingInputs({args.input}, {{"--json", args.json_path}});
  const ReadOptions read = args.input_options.Resolve();
  const Dataset data = ReadStaticFile(args.input, read);
  std::string rate_note;
  AllanOptions options = ResolveAllanOptions(args, data, read, &rate_note);
  const Eigen::MatrixX3d samples = SampleMatrix(args.input, data);
  std::vector<Warning> warnings;
  options.tau_s =
      TausInRecord(args, options.rate_hz, samples.rows(), &warnings);
  const AllanResult result = ComputeAllan(samples, options);
  nlohmann::json j = AllanJson(result);
  j["source"] = data.source;
  if (!rate_note.empty()) j["rate_note"] = rate_note;
  AppendWarnings(warnings, &j);
  WriteResults(args.json_path, j, args.quiet,
               Report(result, data.source, rate_note, warnings));
  return 0;
}

}  // namespace

Runner AddAllanCommand(CLI::App& app) {
  return AddCommand<AllanArgs>(
      app, "allan",
      "Allan deviation of a static record (columns bx,by,bz in time order, "
      "optional t_s): overlapping and non-overlapping, white noise, "
      "recommended samples per step",
      AddAllanOptions, RunAllan);
}

}  // namespace magcal::cli
