// magcal_accuracy_study: Monte Carlo of every estimator over the noise per
// sample, for several designs, next to the Cramer-Rao bound
// (include/magcal/crlb.h, docs/MATH.md section 5). `--help` lists the options.
//
// Writes DIR/accuracy_study.csv (every cell), DIR/accuracy_study.md (the
// tables), DIR/accuracy_summary.md (one line per scenario and estimator),
// for the trust scenarios (the turntable axis vertical at high inclination)
// DIR/accuracy_trust.csv and accuracy_trust.md instead (statuses and
// confidently wrong answers beside the errors), for the samples-per-step
// scenarios (samples1 ... samples100: n samples per step at equal step
// noise) DIR/accuracy_samples.csv and accuracy_samples.md and, when gnuplot
// is found,
// DIR/accuracy_<scenario>.png (RMSE against
// noise per estimator, log-log, with the bounds as lines; the .dat and .gp
// files beside redraw them with `gnuplot accuracy_<scenario>.gp` in DIR).
//
// The files: scenarios.h (designs and truths), estimators.h (the estimators
// on one trial), runner.h (trials, cells and the method), writers.h (the
// outputs).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "accuracy/estimators.h"
#include "accuracy/runner.h"
#include "accuracy/scenarios.h"
#include "accuracy/writers.h"

namespace magcal::accuracy {
namespace {

// "a, b, c": the names of the scenarios or of the estimators, for --help.
std::string ScenarioNames() {
  std::string names;
  for (const Scenario& s : AllScenarios())
    names += (names.empty() ? "" : ", ") + s.name;
  return names;
}
std::string EstimatorNames() {
  std::string names;
  for (const Estimator& e : AllEstimators()) {
    names += (names.empty() ? "" : ", ") + std::string(e.name);
  }
  return names;
}

void AddOptions(CLI::App& app, StudyOptions* o) {
  app.add_option("--out", o->out_dir, "Output directory (created if missing)")
      ->type_name("DIR")
      ->capture_default_str();
  app.add_option("--threads", o->threads,
                 "Threads running the trials (at least 1)")
      ->capture_default_str();
  app.add_option("--trials", o->trials,
                 "Trials per cell (at least 2); default 200, 20 with --quick");
  app.add_option(
         "--samples-per-step", o->samples_per_step,
         "Samples per turntable step, averaged (at least 1); the free "
         "scenario has this many times as many samples as the turntable "
         "has steps")
      ->capture_default_str();
  app.add_option("--seed", o->seed, "Seed of the trials' noise")
      ->capture_default_str();
  app.add_option(
         "--scenarios", o->scenarios,
         "Scenarios to run, comma-separated (default: all; with --quick: "
         "seed,axis_ns,free,axis_vertical85,samples4): " +
             ScenarioNames())
      ->delimiter(',')
      ->allow_extra_args(false)
      ->type_name("a,b,...");
  app.add_option(
         "--estimators", o->estimators,
         "Estimators to run, comma-separated (default: all that apply): " +
             EstimatorNames())
      ->delimiter(',')
      ->allow_extra_args(false)
      ->type_name("a,b,...");
  app.add_option("--noise", o->noise_sample_ut,
                 "Noise per sample in uT, comma-separated (default: 10 values "
                 "log-spaced 0.004..3 with the paper's 0.042 and 0.406; with "
                 "--quick: 0.042,0.406,3); per step in the samples* "
                 "scenarios")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->type_name("uT,uT,...");
  app.add_option_function<std::string>(
         "--weighting",
         [o](const std::string& text) {
           StepWeightingFromString(text, &o->weighting);
         },
         "The fits' weights of the step means: auto (default), pooled, "
         "per_step (FitOptions::step_weighting)")
      ->check(CLI::IsMember({"auto", "pooled", "per_step"}))
      ->type_name("auto|pooled|per_step");
  app.add_option("--cell-fraction", o->cell_fraction,
                 "fit_binned's direction cells: their side over the data's "
                 "radius (DirectionBinOptions::cell_fraction)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag(
      "--quick", o->quick,
      "Quick mode: 20 trials, 3 noise levels, 5 scenarios (unless given)");
  app.add_flag(
      "--no-plots", [o](std::int64_t) { o->plots = false; },
      "Do not draw the plots with gnuplot");
  app.add_flag(
      "-q,--quiet", [o](std::int64_t) { o->progress = false; },
      "No line per cell on stderr (shown only when stderr is a terminal)");
}

// Parses the command line into `o` (the values as given, but for the lower
// limits of --threads, --trials and --samples-per-step). Returns the exit
// code when the program is to stop: 0 after --help, 2 on a usage error.
std::optional<int> ParseOptions(int argc, char** argv, StudyOptions* o) {
  o->progress = isatty(STDERR_FILENO) == 1;
  CLI::App app{
      "magcal_accuracy_study: Monte Carlo of the calibration estimators "
      "against "
      "the Cramer-Rao bound, per scenario and noise level; writes "
      "DIR/accuracy_study.csv, accuracy_study.md, accuracy_summary.md and, "
      "when "
      "gnuplot is found, accuracy_<scenario>.png with their .dat and .gp."};
  AddOptions(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  o->threads = std::max(1, o->threads);
  o->trials = std::max(2, o->trials);
  o->trials_given = app.count("--trials") > 0;
  o->samples_per_step = std::max(1, o->samples_per_step);
  for (std::vector<std::string>* names : {&o->scenarios, &o->estimators}) {
    names->erase(std::remove(names->begin(), names->end(), std::string()),
                 names->end());
  }
  return std::nullopt;
}

// Fills in the defaults (the noise grid; --quick's trials, noise and
// scenarios), checks the names and values, and picks the scenarios. Returns 0,
// or 2 with a message on a bad value.
int ResolveOptions(StudyOptions* options, std::vector<Scenario>* scenarios) {
  const bool noise_given = !options->noise_sample_ut.empty();
  if (!noise_given) {
    options->noise_sample_ut = {0.004, 0.01,  0.02, 0.042, 0.1,
                                0.2,   0.406, 1.0,  2.0,   3.0};
  }
  for (const double n : options->noise_sample_ut) {
    if (!(n > 0.0) || !std::isfinite(n)) {
      std::fprintf(stderr, "accuracy_study: --noise values must be positive\n");
      return 2;
    }
  }
  for (const std::string& name : options->estimators) {
    if (FindEstimator(name) == nullptr) {
      std::fprintf(stderr, "accuracy_study: unknown estimator %s\n",
                   name.c_str());
      return 2;
    }
  }
  if (options->quick) {
    if (!noise_given) options->noise_sample_ut = {0.042, 0.406, 3.0};
    if (!options->trials_given) options->trials = 20;
    if (options->scenarios.empty())
      options->scenarios = {"seed", "axis_ns", "free", "axis_vertical85",
                            "samples4"};
  }
  *scenarios = AllScenarios();
  if (options->scenarios.empty()) return 0;
  std::vector<Scenario> chosen;
  for (const std::string& name : options->scenarios) {
    const auto it =
        std::find_if(scenarios->begin(), scenarios->end(),
                     [&](const Scenario& s) { return s.name == name; });
    if (it == scenarios->end()) {
      std::fprintf(stderr, "accuracy_study: unknown scenario %s\n",
                   name.c_str());
      return 2;
    }
    chosen.push_back(*it);
  }
  *scenarios = chosen;
  return 0;
}

// The scenarios of `group` and their rows.
void SelectScenarios(const std::vector<Scenario>& scenarios,
                     const std::vector<CellResult>& rows, ScenarioGroup group,
                     std::vector<Scenario>* chosen,
                     std::vector<CellResult>* chosen_rows) {
  for (const Scenario& s : scenarios) {
    if (GroupOf(s) != group) continue;
    chosen->push_back(s);
    for (const CellResult& c : rows) {
      if (c.scenario == s.name) chosen_rows->push_back(c);
    }
  }
}

// accuracy_study.csv, .md and accuracy_summary.md for the scenarios that are
// neither trust nor samples-per-step scenarios, accuracy_trust.csv and .md
// for the trust scenarios, accuracy_samples.csv and .md for the
// samples-per-step ones (each set only when it has a scenario), then the
// plots of all.
void WriteOutputs(const std::vector<Scenario>& scenarios,
                  const std::vector<CellResult>& rows,
                  const StudyOptions& options, double seconds) {
  std::vector<Scenario> study, trust, samples;
  std::vector<CellResult> study_rows, trust_rows, samples_rows;
  SelectScenarios(scenarios, rows, ScenarioGroup::kStudy, &study, &study_rows);
  SelectScenarios(scenarios, rows, ScenarioGroup::kTrust, &trust, &trust_rows);
  SelectScenarios(scenarios, rows, ScenarioGroup::kSamples, &samples,
                  &samples_rows);
  std::string wrote;
  if (!study.empty()) {
    const std::string csv = options.out_dir + "/accuracy_study.csv";
    const std::string md = options.out_dir + "/accuracy_study.md";
    WriteCsv(csv, study_rows, study.front().field.magnitude);
    WriteMarkdown(md, study, study_rows, options);
    WriteSummary(options.out_dir + "/accuracy_summary.md", study, study_rows,
                 options);
    wrote = csv + ", " + md;
  }
  if (!trust.empty()) {
    WriteTrust(options.out_dir, trust, trust_rows, options);
    wrote +=
        (wrote.empty() ? "" : ", ") + options.out_dir + "/accuracy_trust.md";
  }
  if (!samples.empty()) {
    WriteSamples(options.out_dir, samples, samples_rows, options);
    wrote +=
        (wrote.empty() ? "" : ", ") + options.out_dir + "/accuracy_samples.md";
  }
  const int cells =
      static_cast<int>(scenarios.size() * options.noise_sample_ut.size());
  std::fprintf(stderr,
               "accuracy_study: %d cells in %.1f s (%d threads); wrote %s\n",
               cells, seconds, options.threads, wrote.c_str());
  if (!options.plots) return;
  if (HaveGnuplot()) {
    for (const Scenario& s : scenarios) WritePlot(options.out_dir, s, rows);
    std::fprintf(stderr, "accuracy_study: plots in %s/accuracy_*.png\n",
                 options.out_dir.c_str());
  } else {
    std::fprintf(stderr, "accuracy_study: gnuplot not found, plots skipped\n");
  }
}

int Main(int argc, char** argv) {
  StudyOptions options;
  if (const std::optional<int> rc = ParseOptions(argc, argv, &options))
    return *rc;
  std::vector<Scenario> scenarios;
  if (const int rc = ResolveOptions(&options, &scenarios)) return rc;
  std::error_code error;
  std::filesystem::create_directories(options.out_dir, error);
  if (error) {
    std::fprintf(stderr, "accuracy_study: cannot create %s: %s\n",
                 options.out_dir.c_str(), error.message().c_str());
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<CellResult> rows = RunStudy(scenarios, options);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  WriteOutputs(scenarios, rows, options, seconds);
  return 0;
}

}  // namespace
}  // namespace magcal::accuracy

int main(int argc, char** argv) { return magcal::accuracy::Main(argc, argv); }
