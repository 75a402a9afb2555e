// magcal allan FILE.csv --rate HZ [--tau LIST] [--json OUT|-]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli/format.h"
#include "cli/commands.h"
#include "cli/io.h"
#include "magcal/allan.h"
#include "magcal/csv.h"
#include "magcal/error.h"

namespace magcal::cli {
namespace {

// Mean rate from the time stamps, (M - 1) / (t_M - t_1), and the spread of
// the intervals, for the report. Returns false when the stamps do not give
// a rate (missing, not increasing).
bool RateFromTimeStamps(const std::vector<Sample>& samples, double* rate_hz,
                        std::string* note) {
  if (samples.size() < 2) return false;
  for (const Sample& s : samples) {
    if (!std::isfinite(s.t_s)) return false;
  }
  const double span = samples.back().t_s - samples.front().t_s;
  if (!(span > 0.0)) return false;
  *rate_hz = static_cast<double>(samples.size() - 1) / span;
  std::vector<double> dt;
  dt.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i) {
    dt.push_back(samples[i].t_s - samples[i - 1].t_s);
  }
  std::sort(dt.begin(), dt.end());
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "rate %.6g Hz estimated from the t_s column (no --rate): "
                "intervals min %.4g s, median %.4g s, max %.4g s; the Allan "
                "deviation assumes even sampling",
                *rate_hz, dt.front(), dt[dt.size() / 2], dt.back());
  *note = buf;
  return true;
}

std::string Report(const AllanResult& r, const std::string& source,
                   const std::string& rate_note) {
  std::ostringstream out;
  char buf[256];
  out << "magcal allan: " << source << "\n";
  std::snprintf(buf, sizeof buf, "  %lld samples at %.6g Hz (%.6g s)\n",
                static_cast<long long>(r.samples), r.rate_hz,
                static_cast<double>(r.samples) / r.rate_hz);
  out << buf;
  if (!rate_note.empty()) out << "  " << rate_note << "\n";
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
                  "Taus to evaluate, s, comma-separated (default: octave grid)")
      ->delimiter(',')
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-clusters", args->min_clusters,
                  "Octave grid: stop where fewer clusters remain")
      ->capture_default_str()
      ->check(CLI::Range(2, 1 << 30));
  cmd->add_option("--json", args->json_path,
                  "Write the result as JSON to this file ('-' = stdout)");
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the table");
  AddInputOptions(cmd, &args->input_options);
}

// The static record: free-rotation columns (bx,by,bz[,t_s]); throws
// InputError for turntable columns.
Dataset ReadStaticFile(const std::string& path, const ReadOptions& read) {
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
  const AllanOptions options =
      ResolveAllanOptions(args, data, read, &rate_note);
  const Eigen::MatrixX3d samples = SampleMatrix(args.input, data);
  AllanResult result;
  try {
    result = ComputeAllan(samples, options);
  } catch (const std::invalid_argument& e) {
    throw InputError(args.input, 0, 0, e.what());  // a tau too long
  }
  nlohmann::json j = AllanJson(result);
  j["source"] = data.source;
  if (!rate_note.empty()) j["rate_note"] = rate_note;
  WriteResults(args.json_path, j, args.quiet,
               Report(result, data.source, rate_note));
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
