// The parts of the norm fit (magcal/fit.h) that its files share: the
// outcome of a step that may end the fit, the problem and its solves
// (solve.cc), the starts (starts.cc), determinacy and standard errors
// (uncertainty.cc), the bias corrections (correct_bias.cc, bootstrap.cc,
// analytic_correction.cc), the model fallback (fallback.cc), the design
// verdict (verdict.cc), the direction-cell fit (cells.cc) and fit.cc's tests.
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_PARTS_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_PARTS_H_

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "estimators/common/information.h"
#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

constexpr int kParameters = 9;  // 6 entries of M + 3 of o

// ---------------------------------------------------------------------------
// The outcome of a step that may end the fit.

// What a step that may end the fit gives: refused, with the failed result
// the fit returns (its summary's status and message say why); or not, and
// the fit goes on (`failure` is then unused).
struct StepOutcome {
  bool refused = false;
  FitResult failure;
};

// The fit goes on.
inline StepOutcome Proceed() { return StepOutcome(); }

// The fit ends with `failure`.
inline StepOutcome Refuse(FitResult failure) {
  StepOutcome out;
  out.refused = true;
  out.failure = std::move(failure);
  return out;
}

// The fit ends with r, its status and message set.
inline StepOutcome Refuse(FitResult r, FitStatus status, std::string message) {
  r.summary.status = status;
  r.summary.message = std::move(message);
  return Refuse(std::move(r));
}

// A result for `n` points with the options' gauge and F.
inline FitResult NewResult(const FitOptions& options, std::size_t n) {
  FitResult r;
  r.gauge = options.gauge;
  r.field_given = options.field_magnitude > 0.0;
  r.field_magnitude = r.field_given ? options.field_magnitude : 1.0;
  r.points.count = static_cast<int>(n);
  return r;
}

// ---------------------------------------------------------------------------
// The problem and its solves (solve.cc).

struct NormProblem {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;  // 1 / sigma_i
  double m[6];
  double o[3];
  FitModel model = FitModel::kFull;  // which of m the fit moves
};

Eigen::Matrix3d MatrixOf(const NormProblem& p, Gauge gauge);

// The RMS and the largest of |M (b - o)| - F over the points.
void NormResiduals(const std::vector<Eigen::Vector3d>& points, const Calibration& c,
                   double field, double* rms, double* max);

// A calibration the fit can use: finite, and M not (numerically) singular.
bool IsUsable(const Calibration& c);

// Stops a solve whose offset runs further than `limit` from `start` (it
// reads the offset block `o`, which Ceres updates every iteration).
class RunOff : public ceres::IterationCallback {
 public:
  RunOff(const double* o, const Eigen::Vector3d& start, double limit)
      : o_(o), start_(start), limit_(limit) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override;
  bool ran_off() const { return ran_off_; }

 private:
  const double* o_;
  Eigen::Vector3d start_;
  double limit_;
  bool ran_off_ = false;
};

// The solves of one fit, which share FitOptions::iteration_budget (with
// the fallback, over all the models tried).
struct SolveLog {
  int iterations = 0;
  int solves = 0;
  double time_s = 0.0;
  double initial_cost = 0.0;
  bool started = false;  // initial_cost is this model's

  // The log of the next model: the counts go on, the costs start anew.
  SolveLog NextModel() const;
  void Add(const ceres::Solver::Summary& s);
  // The summary of the fit, `last` its last solve.
  void Fill(const ceres::Solver::Summary& last, FitSummary* out) const;
};

// The solves of one fit and what they share: the problem, Ceres' problem
// and summary of the latest solve, and the log that keeps the iteration
// budget.
struct Solves {
  NormProblem p;
  SolveLog log;
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Summary s;
  std::unique_ptr<RunOff> run_off;  // with a smaller model to fall back on

  // One solve, limited by what is left of FitOptions::iteration_budget.
  void Run(double field, const FitOptions& options, RobustLoss loss, double loss_scale);
  bool RanOff() const { return run_off != nullptr && run_off->ran_off(); }
  bool BudgetLeft(const FitOptions& options) const {
    return log.iterations < options.iteration_budget;
  }
  Calibration Current(Gauge gauge) const {
    return Calibration{MatrixOf(p, gauge), Eigen::Vector3d(p.o[0], p.o[1], p.o[2])};
  }
  // The information of the latest problem at the current parameters, in
  // the model's parameters (the offset alone when M is held).
  internal::Information Information();
};

// The problem of `model` at the start c0: the points, their weights
// 1 / sigma_i (unit weights without per-point sigmas; *weighted says which)
// and the parameters.
NormProblem StartProblem(const std::vector<Eigen::Vector3d>& points,
                         const std::vector<Eigen::Vector3d>& sigma, const Calibration& c0,
                         FitModel model, bool* weighted);

// Every solve of the fit on one iteration budget: the plain solve, the
// determinacy test at its solution (before more work is spent on a problem
// whose solution is not unique), the re-weighting rounds and the robust
// pass. Refused with the failed result, or not (r->summary filled either
// way).
StepOutcome SolveAll(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                     Solves* solves, FitResult* r);

// The solution into r (calibration, gauge-free parameters, residuals), and
// the tests that it is one: M usable, the solver converged.
StepOutcome TakeSolution(const std::vector<Eigen::Vector3d>& points,
                         const FitOptions& options, Solves* solves, FitResult* r);

// ---------------------------------------------------------------------------
// The starts (starts.cc).

// The algebraic ellipsoid fit as the start: sets *start, or refuses with
// the failed result `r` and the reason.
StepOutcome EllipsoidStart(const std::vector<Eigen::Vector3d>& points,
                           const FitOptions& options, const FitResult& r, Calibration* start);

// The coverage test, then the start on the model r->model, scaled to F
// (r->start), and the test that it describes the data.
StepOutcome CheckCoverageAndStart(const std::vector<Eigen::Vector3d>& points,
                                  const Calibration& start, const FitOptions& options,
                                  FitResult* r);

// The start: the given one, the sine-fit closed form of turntable data
// (the ellipsoid fit where it fails) or the ellipsoid fit. Sets *start and
// *used (from options.start), adds warnings.
StepOutcome ChooseStart(const Dataset& data,
                        const std::vector<Eigen::Vector3d>& points,
                        const FitOptions& options, const FitResult& r,
                        Calibration* start, FitStart* used,
                        std::vector<Warning>* warnings);

// ---------------------------------------------------------------------------
// Determinacy, standard errors and noise (uncertainty.cc).

// Per-point standard deviation of |M (b - o)| from per-channel sigmas, to
// first order: sigma_i^2 = g^T M diag(sigma^2) M^T g, g = M (b - o) / |.|.
// Empty where one is not positive and finite.
std::vector<double> NormSigmas(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c);

// The per-channel noise level of the raw points, common to all points,
// from the residuals of a fit of `parameters` parameters (the method is
// described at the definition).
Eigen::Vector3d NoiseFromResiduals(const std::vector<Eigen::Vector3d>& points,
                                   const Calibration& c, double field, int parameters);

// Why the fit is not determined: the ratio against the threshold and the
// parameters that make up the direction the data do not see.
std::string UnobservableMessage(const internal::Information& info,
                                const FitOptions& options, FitModel model);

// The two tests of determinacy at the current parameters, on the model's
// own parameters: the information ratio, then the standard errors against
// the natural scales.
struct Determinacy {
  internal::Information info;
  Eigen::MatrixXd cov;  // of the model's parameters; empty when not computed
  std::string why;      // why the data do not determine the model; empty if they do
};
Determinacy TestDeterminacy(const FitOptions& options, Solves* solves, const FitResult& r);

// The spreads of what `model` holds (not estimated): NaN, never a 0 that
// reads as valid (fit.h FitResult).
void MarkHeld(FitModel model, Eigen::Vector3d* sensitivity, Eigen::Vector3d* angles);

// Both tests of determinacy at the solution, then the standard errors into
// r (the model's covariance mapped to the chart's 9 parameters; NaN where
// the model holds one).
StepOutcome DetermineSolution(const FitOptions& options, Solves* solves, FitResult* r);

// ---------------------------------------------------------------------------
// The bias step and what its corrections share (correct_bias.cc).

// A bootstrap refit: the fit of one replicate's points from `start` under
// the replicate's options (ReplicateOptions: one model, no fallback, no
// bias correction, no covariance). The fit hands it to the bias step
// (fallback.cc FitReplicate), so that the bootstrap does not call the fit
// it is part of.
using Refit = std::function<FitResult(const std::vector<Eigen::Vector3d>& points,
                                      const std::vector<Eigen::Vector3d>& sigma,
                                      const Calibration& start, const FitOptions& options)>;

// How much the design inflates the offset's second-order bias in its own
// standard errors (docs/MATH.md section 8.2): design_std_ratio, at least 1.
double DesignFactor(const FitResult& r);

// The offset's predicted second-order bias in its standard errors:
// bias_ratio times the design's factor.
double PredictedOffsetBias(const FitResult& r);

// The bias ratio sigma_r sqrt(n) / F and the design's factor, then the
// analytic or the bootstrap correction (with `refit`) where the options ask
// for it, or the warning where the bias matters.
void CorrectBias(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 const Refit& refit, FitResult* r);

// The 9 parameters of a calibration in the gauge.
Eigen::Matrix<double, kParameters, 1> ParametersOf(const Calibration& c, Gauge gauge);

// The points projected radially on the fitted ellipsoid: the "truth" of
// the bootstrap world.
std::vector<Eigen::Vector3d> OnSurface(const std::vector<Eigen::Vector3d>& points,
                                       const Calibration& c, double field);

// The per-channel noise the bootstrap adds: the RMS of the given per-point
// sigmas, or the level estimated from the residuals of the model's fit.
Eigen::Vector3d BootstrapNoise(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c, double field, FitModel model);

// Replaces r->calibration by the corrected one and records the bias it
// removed (the gauge-free parameters before less after).
void ApplyBiasCorrection(const Calibration& corrected, FitResult* r);

// ---------------------------------------------------------------------------
// The corrections (bootstrap.cc, analytic_correction.cc).

// The parametric bootstrap of the bias correction (see magcal/fit.h):
// replaces r->calibration by 2 theta_hat - mean(theta*), each theta* the
// `refit` of one replicate. Returns false with a warning in r when it cannot
// (too many bootstrap fits failed, or the corrected matrix is not usable); r
// is then unchanged but for the warning.
bool BootstrapBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<Eigen::Vector3d>& sigma,
                             const FitOptions& options, const Refit& refit, FitResult* r);

// The analytic bias of the model's fit at `c` for the points (projected on
// c's ellipsoid), their noise and weights (NormFitBias), checked by its
// change at the corrected estimate, in the standard errors of the points'
// noise `point_noise` (per point; empty: `noise`, which is per point or
// one for all): the corrected calibration, or nullopt with *why.
std::optional<Calibration> AnalyticCorrected(
    const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& noise,
    const std::vector<double>& weights, const Calibration& c, double field, Gauge gauge,
    FitModel model, std::string* why, const std::vector<Eigen::Vector3d>& point_noise = {});

// Records an analytic correction in r (no replicates, no spread).
void RecordAnalytic(const Calibration& corrected, const Eigen::Vector3d& level,
                    bool noise_estimated, FitResult* r);

// The analytic second-order correction (estimators/norm_fit/bias.h, docs/MATH.md
// section 8.4): the bias of the estimating equation evaluated once at the
// fitted ellipsoid's points with the bootstrap's noise, subtracted. The
// weights are the fit's: 1 / sigma_i^2 of the re-weighted fit (NormSigmas),
// times rho' of the robust loss at the solution's residuals. Returns false
// with a warning in r when it cannot; r is then unchanged but for it.
bool AnalyticBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigma,
                            const FitOptions& options, FitResult* r);

// ---------------------------------------------------------------------------
// The model fallback (fallback.cc), the design verdict (verdict.cc).

// The first model and, where the data do not determine it, the fallback's.
FitResult FitWithFallback(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                          const FitOptions& options);

// "full", "offset-only": the model's name in the messages.
std::string ModelName(FitModel model);

// The design test and the held parameters' shift (FitOptions::determinacy.
// max_design_std_ratio, FitSummary::design_std_ratio,
// FitDesign::held_offset_shift;
// docs/MATH.md section 5.6) on a usable fit: the held parameters join the
// offset's (and sensitivities') standard errors, and a fit the design or
// the held misfit leaves weak becomes kWeak. The messages give ratios only:
// the fit may be of scaled readings (FitCalibration).
void JudgeDesign(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 FitResult* r);

// ---------------------------------------------------------------------------
// The data's tests (fit.cc) and the direction-cell fit (cells.cc).

// The tests before any start: turntable data need two sweeps, every fit
// enough points.
StepOutcome CheckDataSize(const Dataset& data, const FitOptions& options, const FitResult& r);

// Whether the fit of free-rotation `data` is to direction cells
// (FitOptions::binning); throws std::invalid_argument where the per-sample
// fit is asked for and the dataset keeps a decimated series only.
bool UsesCells(const Dataset& data, const FitOptions& options);

// The norm fit of direction cells (docs/MATH.md section 3.6): the cell
// means, each moved by its cell's curvature term so that its norm is, to
// second order, the mean norm of the cell's samples, weighted by count. Two
// solves: the first with unit noise per sample, whose solution gives the
// noise of one sample (EstimateCellNoise); the second from there with the
// means corrected at that solution and weighted by that noise, so that its
// standard errors are those of the samples' own fit.
FitResult FitCells(const Dataset& data, const FitOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_PARTS_H_
