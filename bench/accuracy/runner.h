// The accuracy study's runner: the trials of every cell (scenario x noise)
// on threads, their errors against the truth, and the efficiency against
// the Cramer-Rao bound (include/magcal/crlb.h, docs/MATH.md section 5).
//
// Method, per cell:
// - The design is fixed per scenario (turntable angles, or free-rotation
//   orientations drawn once with a fixed seed); every trial adds fresh
//   Gaussian noise with its own seed, so the results do not depend on the
//   number of threads, and all estimators see the same trials.
// - Step means are drawn directly: the mean of n samples with noise sigma is
//   Gaussian with sigma / sqrt(n) (Step::stddev is set to sigma, count to n).
//   Every estimator here uses step means only, so n samples per step at
//   sigma is the same experiment as 1 sample at sigma / sqrt(n). The CSV's
//   noise_step_ut is the noise of one observation: sigma / sqrt(n) for a
//   step, sigma for a free-rotation sample (the free scenario has n times
//   as many samples as the turntable has steps).
// - Errors of the gauge-free quantities (docs/MATH.md section 1) against the
//   truth: offset (nT), sensitivity (ppm of the true s_j), relative
//   sensitivity s_j / mean(s) (ppm), non-orthogonality (urad); RMSE over
//   trials and the three axes; bias = RMS over axes of the mean error;
//   std = RMS over axes of the spread about it (rmse^2 = bias^2 + std^2);
//   efficiency = RMSE / sqrt(CRLB), the bound's variances averaged over
//   the axes the same way, against the estimator's reference bound
//   (BoundKind).
// - Heading: on the level swing of MakeSwing, noise-free readings from the
//   true sensor, calibrated with the estimate, heading = atan2(-B_y, B_x);
//   RMS of the error over the swing, then RMS over the trials
//   (heading_rms_deg). A norm-only estimator cannot see a rotation of M
//   (docs/MATH.md section 4): its M is the truth's M_true = R U_true put in its
//   gauge, U_true (upper triangular: Cholesky; symmetric: polar factor), so
//   its heading error carries the gauge rotation R, about the sensor's
//   misalignment to the fixture, whatever the noise.
//   heading_gauge_removed_deg is the same after M -> R M with the true R:
//   what is left once the mounting rotation is calibrated separately (equal
//   to heading_rms_deg for the estimators that claim the full M: the closed
//   forms and the known-angle fit).
#ifndef MAGCAL_BENCH_ACCURACY_RUNNER_H_
#define MAGCAL_BENCH_ACCURACY_RUNNER_H_

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "accuracy/scenarios.h"
#include "magcal/direction_cells.h"
#include "magcal/step_noise.h"

namespace magcal::accuracy {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct StudyOptions {
  std::string out_dir = "accuracy_study";
  int threads = 2;
  int trials = 200;  // --quick: 20 unless --trials is given
  bool trials_given = false;
  int samples_per_step = 1;
  std::uint64_t seed = 20240611;
  bool quick = false;
  bool plots = true;
  // The line per cell on stderr ("[k/N] scenario noise: trials in s; rmse"),
  // the study's progress: shown when stderr is a terminal, unless --quiet.
  bool progress = false;
  StepWeighting weighting = StepWeighting::kAuto;  // the fits'; --weighting
  double cell_fraction = DirectionBinOptions{}.cell_fraction;  // --cell-fraction
  std::vector<double> noise_sample_ut;
  std::vector<std::string> scenarios;   // empty: all
  std::vector<std::string> estimators;  // empty: all
};

// A quantity group's RMSE, bias, standard deviation, bound and efficiency:
// per axis, bias the mean error and std its spread about it over the trials
// (divided by the trials, so that rmse^2 = bias^2 + std^2), each the RMS
// over the axes.
struct Metric {
  double rmse = kNaN, bias = kNaN, std = kNaN, crlb = kNaN, efficiency = kNaN;
};

// One row of the output: an estimator, or a bound (estimator "bound_*"), in
// one cell.
struct CellResult {
  std::string scenario;
  std::string estimator;
  std::string reference;
  bool estimates_nonorthogonality = true;
  double noise_sample_ut = 0.0, noise_step_ut = 0.0;
  int trials = 0, failures = 0;
  Metric offset, sensitivity, relative_sensitivity, nonorthogonality;
  double heading_rms_deg = kNaN;
  double heading_gauge_removed_deg = kNaN;
  double time_us = kNaN;
  // Trust (accuracy_trust.md): the statuses of the trials that were not
  // usable ("unobservable 12, no_convergence 3"); of the usable ones, those
  // with an offset or sensitivity error beyond 5 of the estimator's own
  // standard errors (-1: it reported none), beyond 5 times the reference
  // bound (-1: no bound), and either (confidently wrong); the largest
  // |error| / own standard error and |error| / bound over those trials.
  std::string failure_statuses;
  int beyond_own_se = -1, beyond_bound = -1, confidently_wrong = 0;
  double worst_own_se_ratio = kNaN, worst_bound_ratio = kNaN;
};

// True for the rows of a bound ("bound_norm_only", "bound_known_angle").
bool IsBoundRow(const std::string& estimator);

// Runs every cell, scenario by scenario and noise by noise
// (options.noise_sample_ut), with options.trials trials each on
// options.threads threads, printing a line per cell on stderr with
// options.progress. Returns, per
// cell, one row per applicable estimator chosen by options.estimators (all
// when empty), then the bound rows.
std::vector<CellResult> RunStudy(const std::vector<Scenario>& scenarios,
                                 const StudyOptions& options);

}  // namespace magcal::accuracy

#endif  // MAGCAL_BENCH_ACCURACY_RUNNER_H_
