// The norm fit: nonlinear least squares of eq 1 under the constraint of
// eq 2, |M (b_i - o)| = F, on turntable step means, free-rotation samples or
// direction cells, in one of four models (FitModel: the full matrix, a scale
// per axis, one scale, the offset alone; docs/MATH.md sections 3.2, 3.6).
// Residual: the geometric r_i = (|M (b_i - o)| - F) / sigma_i. Gauge
// (section 4): M upper triangular (default) or symmetric, 6 + 3 parameters;
// F is given or 1, never free. Start: the sine-fit closed form (turntable)
// or the ellipsoid fit (free rotation). Contract: FitResult::summary says
// whether the fit is usable and why not (determinacy, and the design
// verdict kWeak: sections 5.6-5.7); standard errors from the information at
// the solution; the second-order noise bias removed analytically or by a
// parametric bootstrap (section 8); where the data do not determine the
// model asked for, the largest smaller one they do (FitOptions::fallback).
#ifndef MAGCAL_FIT_H_
#define MAGCAL_FIT_H_

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/direction_cells.h"
#include "magcal/estimator_options.h"
#include "magcal/step_noise.h"
#include "magcal/sweep_data.h"
#include "magcal/warning.h"

namespace magcal {

enum class FitStart {
  kAuto,        // closed form for turntable data, ellipsoid otherwise
  kClosedForm,  // the sine-fit closed form (turntable data only)
  kEllipsoid,   // the algebraic ellipsoid fit
  kGiven,       // FitOptions::initial
};
const char* ToString(FitStart start);  // "auto", "sine_fit", ...
bool FitStartFromString(const std::string& text, FitStart* start);

enum class FitPoints {
  kAuto,     // step means of turntable data, samples of free-rotation data
  kSteps,    // step means (turntable data)
  kSamples,  // raw samples (Dataset::samples must be present)
};
const char* ToString(FitPoints points);  // "auto", "steps", "samples"
bool FitPointsFromString(const std::string& text, FitPoints* points);

// How the residuals are handed to Ceres. All give the same minimum.
enum class CostFormulation {
  // Default: all points in one cost function that returns the exact
  // Gauss-Newton reduction of the problem (10 residuals whose cost,
  // gradient and J^T J equal those of the n point residuals; analytic
  // Jacobian). Fastest by far on raw samples.
  kNormalEquations,
  // points_per_block points per cost function, one residual each, analytic
  // Jacobian, DENSE_NORMAL_CHOLESKY.
  kBlocks,
  // The plain formulation: one autodiff residual block per point,
  // DENSE_QR. The reference for tests and benchmarks.
  kAutoDiff,
};
const char* ToString(CostFormulation formulation);
bool CostFormulationFromString(const std::string& text,
                               CostFormulation* formulation);

enum class BiasCorrection {
  kNone,       // the maximum-likelihood estimate as it is
  kBootstrap,  // second-order bias removed (see the top of this header)
  kAuto,       // kAnalytic when bias_ratio * max(1, design_std_ratio)
               // > bias_ratio_threshold
  kAnalytic,   // second-order bias evaluated once at the estimate and
               // subtracted (docs/MATH.md section 8.4)
};
// "none", "bootstrap", "auto", "analytic"
const char* ToString(BiasCorrection correction);
bool BiasCorrectionFromString(const std::string& text,
                              BiasCorrection* correction);

// What the fit estimates. M is restricted, o always free (3 parameters).
enum class FitModel {
  kFull,        // M in the gauge: 6 + 3 parameters (default)
  kDiagonal,    // M diagonal (a scale per axis, no cross-axis terms): 3 + 3
  kSphere,      // M = s I (offset and one scale: the sphere fit): 1 + 3
  // M = I: the offset alone, the readings taken to be in the field's units
  // already (the sensor's own scale trusted), so that |b - o| = F. Without a
  // given field magnitude there is no radius to hold (the offset and one
  // free radius are kSphere), so this model needs FitOptions::field_magnitude.
  kOffsetOnly,
};
const char* ToString(FitModel model);  // "full", "diagonal", "sphere", "offset_only"
bool FitModelFromString(const std::string& text, FitModel* model);
// Whether the model estimates the sensitivities (all but offset only) and
// the non-orthogonality angles (the full model only); what it holds has no
// standard error (reported as not estimated, never as 0).
inline bool EstimatesSensitivity(FitModel model) { return model != FitModel::kOffsetOnly; }
inline bool EstimatesNonorthogonality(FitModel model) { return model == FitModel::kFull; }

struct FitOptions {
  // Gauge of M (see the top of this header).
  Gauge gauge = Gauge::kUpperTriangular;
  // F in field units; zero or negative: unknown, F = 1 (relative).
  double field_magnitude = 0.0;
  // Robust loss against magnetic disturbances. The default formulation
  // applies it inside its reduction (the points re-weighted by the loss at
  // each evaluation, the steps of Ceres' per-point loss); the others give
  // it to Ceres with one residual block per point. Its scale is loss_scale
  // times a robust estimate of the residuals' standard deviation
  // (1.4826 MAD of the residuals of a first, plain least-squares fit).
  RobustLoss loss = RobustLoss::kNone;
  // Zero: the 95 %-efficiency constants, 1.345 (Huber), 2.385 (Cauchy).
  double loss_scale = 0.0;
  // What to fit.
  FitPoints points = FitPoints::kAuto;
  // Free rotation (points kAuto): the direction cells (magcal/direction_cells.h,
  // docs/MATH.md section 3.6) instead of the samples: kAuto above
  // kMaxKeptSamples samples (so smaller data get the per-sample fit, as
  // before binning existed), kOn always, kOff never (needs every sample).
  // The cells are the dataset's own (binned while reading), or else its
  // samples binned with bin_options. The cell fit runs two solves (up to
  // twice iteration_budget); its residuals, points and bias ratio are those
  // of the cell means.
  Binning binning = Binning::kAuto;
  DirectionBinOptions bin_options;
  // The weights of turntable step means (magcal/step_noise.h, docs/MATH.md
  // section 2.5): kAuto the noise the steps share, pooled per channel over
  // the whole test and divided by each step's count, unless Bartlett's test
  // says a channel's noise really differs between steps (then that
  // channel's own standard errors); kPooled always the pooled noise;
  // kPerStep each step's own standard error (the pooled noise for a step of
  // one sample or no spread). A step's own standard deviation rests on
  // n - 1 degrees of freedom: with a few samples per step it is noisy
  // enough to cost the fit 1.3-1.4x of its Cramer-Rao bound. Without any
  // within-step noise (every step one sample) the fit uses unit weights;
  // raw samples always do.
  StepWeighting step_weighting = StepWeighting::kAuto;
  FitStart start = FitStart::kAuto;
  Calibration initial;  // used with FitStart::kGiven
  // Solver limits (Ceres' Levenberg-Marquardt). solver.max_iterations
  // bounds one solve; iteration_budget bounds the sum over all solves of one fit (the
  // plain solve, the re-weighting rounds and the robust pass): a fit that
  // has not converged when it is spent fails with kIterationBudget. Each
  // bootstrap replicate of the bias correction may take at most
  // bootstrap_max_iterations (it starts at the estimate; one that needs
  // more counts as failed). So no call runs more than
  // iteration_budget + bias_replicates * bootstrap_max_iterations
  // iterations (200 + 32 * 20 = 840 with the defaults).
  SolverControl solver;  // max_iterations: one solve
  int iteration_budget = 200;
  int bootstrap_max_iterations = 20;
  int num_threads = 1;  // Ceres' threads; the bootstrap's replicates too
  // Called as the bootstrap's replicates finish, with (done, total), one
  // call at a time (from the fitting threads); empty: never. For a
  // progress display; it must not throw.
  std::function<void(int, int)> bootstrap_progress;
  // Failure checks: fewer points than this (at least 10), or coverage
  // sqrt(lambda_min / lambda_max) of the centred points below
  // min_coverage_ratio (coplanar data).
  int min_points = 10;
  double min_coverage_ratio = 0.02;
  // Determinacy (magcal/estimator_options.h): below min_information_ratio
  // or above max_relative_std (of a parameter's natural scale: M's entries
  // the RMS row norm of M, offsets the field in raw units) the fit fails
  // with kUnobservable (Ceres' own covariance refuses below 1e-14 of the
  // unscaled matrix). The design test (docs/MATH.md section 5.6), on a fit
  // that passed both: the offset's standard errors from the expected
  // information at the estimate (the points moved onto the fitted surface)
  // over what the same points spread over the whole sphere would give,
  // sqrt(3 / sum 1 / sigma_i^2) (FitSummary::design_std_ratio). Above
  // max_design_std_ratio the parameters are determined but that many times
  // worse than the points could give (near a turntable axis, where the
  // observed information also overstates what they fix): kWeak, not a
  // usable calibration. No fallback follows (a smaller model would rest on
  // its assumptions instead).
  DeterminacyOptions determinacy;
  // The model to fit and, with fallback, where the data do not determine it
  // (either test above, on the model's own parameters; or its solve runs off
  // to a singular M, or stops unconverged with the offset further from the
  // start's than the start's radius, or where either test fails), the
  // smaller models after it in FitModel's order down to the sphere (offset
  // only trusts the sensor's scale, which the data cannot check, so it is
  // fitted only when asked for): the first that is determined is the result
  // (kSuccess, with FitResult::model_reason and a warning). The first model
  // is fitted as without the fallback; when no smaller one is determined,
  // its failure is the result. All the models tried share one
  // iteration_budget; each starts from the start projected on it.
  FitModel model = FitModel::kFull;
  bool fallback = true;
  // The start (scaled so that the RMS of |M (b - o)| is F) must describe the
  // data: an RMS norm residual above max_start_residual * F is no start
  // (kStartFailed; FitCalibration then tries the ellipsoid start).
  double max_start_residual = 0.5;
  // Formulation (for tests and benchmarks; the answers agree).
  CostFormulation formulation = CostFormulation::kNormalEquations;
  int points_per_block = 512;  // for CostFormulation::kBlocks
  // Second-order bias correction (see the top of this header), the number
  // of bootstrap fits it costs (at least 2) and the seed of their noise,
  // mixed with a hash of the points (the answer is a deterministic function
  // of the data and the seed; different data get independent noise).
  BiasCorrection bias_correction = BiasCorrection::kNone;
  int bias_replicates = 32;
  unsigned long long bias_seed = 0x6d616763616cULL;
  double bias_ratio_threshold = 0.3;  // kAuto and the warning

  // False with a reason for options that cannot work.
  bool IsValid(std::string* error) const;
};

// Why a fit produced no usable calibration.
enum class FitStatus {
  kNotRun,               // FitCalibration was not called
  kSuccess,              // usable
  kTooFewPoints,
  kSingleSweep,          // turntable data with one sweep: one ellipse
  kCoplanar,             // points in (nearly) one plane
  kStartFailed,          // no start (defensive: the built-in starts fall
                         // back to the ellipsoid fit and report its failure)
  kNotPositiveDefinite,  // the start or the result has singular M
  kNoConvergence,        // the solver stopped before converging
  kUnobservable,         // the data do not determine every parameter
  kIterationBudget,      // FitOptions::iteration_budget spent, not converged
  kWeak,                 // determined, but not to be trusted: the offset
                         // far worse than the points could give
                         // (design_std_ratio above FitOptions::
                         // max_design_std_ratio); or a second-order bias
                         // above one standard error (bias_ratio times
                         // max(1, design_std_ratio)) that the bias
                         // correction, analytic or bootstrap, could not
                         // remove; or a smaller model the points contradict
                         // (held_misfit) where what it holds moves the offset
                         // by more than one standard error
};
const char* ToString(FitStatus status);  // "success", "no_convergence", ...
bool FitStatusFromString(const std::string& text, FitStatus* status);

struct FitSummary {
  FitStatus status = FitStatus::kNotRun;
  std::string message = "FitCalibration was not called.";
  // Ceres' termination type and message, when the solver ran (addresses
  // and non-finite values in the message replaced), and what it means in
  // words (no numbers): the text the fit's messages quote.
  std::string termination;
  std::string solver_outcome;
  // Over all solves of all the models tried (FitOptions::fallback); the
  // costs and Ceres' termination are those of FitResult::model's fit.
  int iterations = 0;
  int solves = 0;      // plain, re-weighting rounds, robust
  bool converged = false;  // the last solve converged
  double initial_cost = 0.0;  // 1/2 sum rho(r_i^2) at the start
  double final_cost = 0.0;
  double solve_time_s = 0.0;  // Ceres' time over all solves
  // Weighted residuals: sum r_i^2 / (n - k), k the model's parameters (9 for
  // the full model; about 1 when the step standard errors describe the
  // scatter; meaningless with unit weights).
  double reduced_chi_square = 0.0;
  // Smallest over largest eigenvalue of the unit-free information at the
  // solution (see FitOptions::determinacy); 0 when not evaluated.
  double information_ratio = 0.0;
  // The design test (FitOptions::determinacy.max_design_std_ratio): the
  // offset's largest standard error from the expected information at the
  // estimate over sqrt(3 / sum 1 / sigma_i^2); NaN when not evaluated (no
  // solution, or the expected information is singular).
  double design_std_ratio = std::numeric_limits<double>::quiet_NaN();
  // The threshold the design test held it to (FitOptions::determinacy).
  double max_design_std_ratio = 0.0;
  std::vector<Warning> warnings;

  bool IsSolutionUsable() const { return status == FitStatus::kSuccess; }
  // One line: outcome, iterations, cost.
  std::string BriefReport() const;
  // Several lines: the above, solves, costs, time, Ceres' termination.
  std::string FullReport() const;
};

// Standard errors: 1 sigma from the inverse information in the gauged
// chart, mapped by the delta method to the derived quantities. Residuals
// carry their own standard deviations when the data give them (step
// standard errors); otherwise (raw samples) the covariance is scaled by the
// reduced chi-square. Zero when not computed (covariance_ok = false); NaN
// where the model holds the quantity (EstimatesSensitivity,
// EstimatesNonorthogonality): not estimated, no standard error.
struct FitUncertainty {
  Eigen::Vector3d offset_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensitivity_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d nonorthogonality_std_rad = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 1> matrix_std =
      Eigen::Matrix<double, 6, 1>::Zero();  // of the 6 free entries of M
                                            // (NaN where the model holds one)
  bool covariance_ok = false;
};

// How well the points could determine the calibration, and what a smaller
// model's assumptions cost (docs/MATH.md sections 5.6-5.7). The design
// ratio itself, on which the status is decided, is in FitSummary.
struct FitDesign {
  double coverage_ratio = 0.0;
  // A model that holds parameters (diagonal, sphere, offset only): per
  // axis, how far the offset would move, raw units, if what it holds were
  // off by 1 deg of non-orthogonality and 1 % of sensitivity difference
  // between axes (each in turn, the shifts added in quadrature; the
  // linearized omitted-variable shift). The offset rests on the model's
  // assumption where this exceeds its standard errors (a warning says so
  // above 3 of them), and it is added to offset_std in quadrature (the
  // sensitivities' shift, likewise, to sensitivity_std): the standard
  // errors then include what the model assumes. Zero for the full model;
  // NaN when not evaluated.
  Eigen::Vector3d held_offset_shift = Eigen::Vector3d::Zero();
  // A model that holds parameters: whether it fits its points (docs/MATH.md
  // section 5.7). The residuals regressed on the quadratics of the field's
  // direction that what it holds would leave: chi^2 on dof degrees of
  // freedom where the model is right, at any noise level, and the RMS of
  // that structure over the field. Above the 0.999 quantile and above the
  // most that what it holds within 1 deg and 1 % could leave on these
  // points, the data contradict the model: the fit is kWeak where that moves
  // the offset by more than one standard error (held_offset_shift), and warns
  // that the matrix is not the sensor's where it does not. NaN (dof 0) for
  // the full model and where not evaluated.
  double held_misfit_chi2 = std::numeric_limits<double>::quiet_NaN();
  int held_misfit_dof = 0;
  double held_misfit_fraction = std::numeric_limits<double>::quiet_NaN();
  // The most that what the model holds within 1 deg and 1 % could leave
  // on these points (over the field): the bound held_misfit_fraction is
  // held to.
  double held_misfit_stated_fraction = std::numeric_limits<double>::quiet_NaN();
  // The sizes of what the model holds, over the stated 1 deg and 1 %: 1, or
  // where the points contradict the model, held_misfit_fraction over
  // held_misfit_stated_fraction (the larger of what the data show and what
  // is stated). held_offset_shift and the inflated standard errors are at
  // these sizes.
  double held_size_factor = 1.0;
};

// The bias correction, when asked for and successful: the estimated bias of
// the uncorrected fit (mean of the bootstrap fits less the estimate, or the
// analytic second-order term), which has been subtracted from `calibration`
// and `gauge_free`, and the standard deviations of the bootstrap fits (a
// second set of standard errors, from the simulated noise rather than the
// linearization). The noise the correction used: per channel, raw units (the
// RMS of the given per-point sigmas, or the level estimated from the
// residuals).
struct FitBias {
  double ratio = 0.0;  // sigma_r sqrt(n) / F, before any correction
  bool corrected = false;
  // How: kAnalytic or kBootstrap (kNone when not corrected). The analytic
  // correction has no replicates and no spread (bootstrap_std NaN).
  BiasCorrection method = BiasCorrection::kNone;
  int replicates = 0;
  int iterations = 0;                 // solver iterations of all bootstrap fits
  GaugeFreeParameters estimated;      // subtracted from calibration
  GaugeFreeParameters bootstrap_std;  // spread of the bootstrap fits (NaN: held)
  Eigen::Vector3d noise = Eigen::Vector3d::Zero();
  bool noise_estimated = false;  // noise from the residuals
};

// The points fitted and how the calibration fits them.
struct FittedPoints {
  int count = 0;
  // Direction cells (FitOptions::binning): whether the points were cell
  // means, the cells' side h in raw units and the samples behind them.
  bool binned = false;
  double cell_size = 0.0;
  double samples = 0.0;
  bool weighted = false;  // residuals divided by per-point sigma
  // The step means' weights (FitOptions::step_weighting): "pooled",
  // "per_step", per channel ("pooled x y, per_step z") where kAuto's test
  // split them, or "none" (unit weights: raw samples, or steps without
  // within-step noise).
  std::string step_weighting = "none";
  // Norm residual |M (b_i - o)| - F in field units, at the start and after
  // the fit.
  double residual_rms_start = 0.0;
  double residual_max_start = 0.0;
  double residual_rms = 0.0;
  double residual_max = 0.0;
  // Points the robust loss gives less than half the weight of a
  // least-squares residual (0 without a loss).
  int discounted = 0;
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 0.0;  // the loss's scale, in units of r_i
};

struct FitResult {
  // The fitted calibration, M in `gauge`. On failure: the start, if any.
  Calibration calibration;
  Calibration start;  // the start, in `gauge`, scaled to F
  FitStart start_used = FitStart::kAuto;
  Gauge gauge = Gauge::kUpperTriangular;
  double field_magnitude = 1.0;  // F
  bool field_given = false;
  // The model fitted (FitOptions::model, or a smaller one by the fallback),
  // and, when it is not FitOptions::model, why: which parameters the data
  // did not determine in each larger model. On failure after a fallback:
  // why none of the smaller models was fitted either (the result is then
  // the first model's). Empty otherwise.
  FitModel model = FitModel::kFull;
  std::string model_reason;
  // Offset, sensitivities and non-orthogonality angles (docs/MATH.md section
  // 1).
  GaugeFreeParameters gauge_free;
  FitUncertainty uncertainty;
  FitDesign design;
  FitBias bias;
  FittedPoints points;
  FitSummary
      summary;  // the status, why, the warnings and the numbers they rest on

  bool IsSolutionUsable() const { return summary.IsSolutionUsable(); }
  std::string BriefReport() const { return summary.BriefReport(); }
};

// Fits a dataset. Throws std::invalid_argument for invalid options, or
// options that the data cannot serve (samples asked for and not kept, the
// closed-form start on free-rotation data).
FitResult FitCalibration(const Dataset& data, const FitOptions& options = {});

// Fits explicit points with per-point, per-channel standard deviations
// (empty: unit weights) from `start` (in any gauge).
FitResult FitCalibrationToPoints(const std::vector<Eigen::Vector3d>& points,
                                 const std::vector<Eigen::Vector3d>& sigma,
                                 const Calibration& start,
                                 const FitOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_FIT_H_
