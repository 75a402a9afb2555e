// The full-matrix norm fit (magcal/fit.h): its solves, re-weighting, robust
// pass, standard errors and bootstrap bias correction.
#include "magcal/fit.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <atomic>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <mutex>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <ceres/ceres.h>

#include "estimators/norm_fit/cell_points.h"
#include "diagnostics/coverage.h"
#include "internal/enum_string.h"
#include "estimators/norm_fit/model.h"
#include "estimators/common/reading_scale.h"
#include "estimators/common/robust_loss.h"
#include "estimators/common/solver_text.h"
#include "estimators/common/gauge_free.h"
#include "estimators/common/information.h"
#include "estimators/norm_fit/bias.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/design.h"
#include "internal/split_mix.h"
#include "internal/text_format.h"
#include "estimators/common/step_weights.h"
#include "magcal/closed_form.h"
#include "magcal/crlb.h"
#include "magcal/ellipsoid_fit.h"

// Why the geometric residual |M (b - o)| - F. The constraint of eq 2 could
// be written algebraically, |M (b - o)|^2 - F^2 = 0, which is a polynomial
// and tempting (Ceres' examples/circle_fit.cc fits a circle that way, by the
// residual r^2 - |p - c|^2), but its noise grows with |M (b - o)|, and on
// partial arcs its minimizer is biased towards smaller ellipsoids (the
// algebraic fits of docs/MATH.md section 5). To first order
// |M (b_i - o)| - F is the distance of the calibrated point from the sphere
// of radius F, with the noise of b_i projected on the sphere's normal;
// divided by that noise's standard deviation it is the residual whose least
// squares is the maximum-likelihood estimate under Gaussian noise. Within one solve the weights are held fixed, so the
// problem is a plain weighted least-squares problem; they are then
// re-evaluated at the solution and the problem solved again until they no
// longer change.

namespace magcal {
namespace {

constexpr int kParameters = 9;  // 6 entries of M + 3 of o
// Re-weighting rounds of weighted fits (see FitCalibrationToPoints).
constexpr int kMaxReweightRounds = 10;
constexpr double kReweightTolerance = 1e-10;

struct Problem {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;  // 1 / sigma_i
  double m[6];
  double o[3];
  FitModel model = FitModel::kFull;  // which of m the fit moves
};

Eigen::Matrix3d MatrixOf(const Problem& p, Gauge gauge) {
  return internal::GaugedMatrix(p.m, gauge);
}

void NormResiduals(const std::vector<Eigen::Vector3d>& points,
                   const Calibration& c, double field, double* rms,
                   double* max) {
  double sum2 = 0.0, worst = 0.0;
  for (const Eigen::Vector3d& b : points) {
    const double e = c.Apply(b).norm() - field;
    sum2 += e * e;
    worst = std::max(worst, std::abs(e));
  }
  *rms = points.empty() ? 0.0
                        : std::sqrt(sum2 / static_cast<double>(points.size()));
  *max = worst;
}

FitResult Fail(FitResult r, FitStatus status, std::string message) {
  r.summary.status = status;
  r.summary.message = std::move(message);
  return r;
}

// Adds the residual blocks of all points to `problem`. The reduced
// formulation carries a loss inside (re-weighting the points at each
// evaluation, as Ceres' per-point loss does); the others give it to Ceres,
// one point per block.
void AddResiduals(Problem& p, double field, Gauge gauge,
                  const FitOptions& options, std::unique_ptr<ceres::LossFunction> owned,
                  ceres::Problem* problem) {
  const int n = static_cast<int>(p.points.size());
  if (options.formulation == CostFormulation::kNormalEquations) {
    problem->AddResidualBlock(
        new internal::NormResidualNormalEquations(p.points.data(), p.weights.data(),
                                                  n, field, gauge, std::move(owned)),
        nullptr, p.m, p.o);
    return;
  }
  // The problem owns the loss (one object shared by all blocks).
  ceres::LossFunction* loss = owned.release();
  if (options.formulation == CostFormulation::kAutoDiff) {
    for (int i = 0; i < n; ++i) {
      problem->AddResidualBlock(
          internal::NormResidual::Create(p.points[i], field, p.weights[i], gauge),
          loss, p.m, p.o);
    }
    return;
  }
  // A loss applies to a whole residual block: one point per block then.
  const int block = loss != nullptr ? 1 : std::max(1, options.points_per_block);
  for (int begin = 0; begin < n; begin += block) {
    const int count = std::min(block, n - begin);
    problem->AddResidualBlock(
        new internal::NormResidualBlock(&p.points[begin], &p.weights[begin],
                                        count, field, gauge),
        loss, p.m, p.o);
  }
}

using internal::MakeLoss;
using internal::MedianAbs;

// How far the offset may run from the start's, in start radii, before a
// smaller model's fit with a yet smaller one to fall back on is stopped
// (RunOffMessage; see WhyStopped).
constexpr double kRunOffRadii = 1.0;

// Stops a solve whose offset runs further than `limit` from `start` (it
// reads the offset block `o`, which Ceres updates every iteration).
class RunOff : public ceres::IterationCallback {
 public:
  RunOff(const double* o, const Eigen::Vector3d& start, double limit)
      : o_(o), start_(start), limit_(limit) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (!((Eigen::Vector3d(o_[0], o_[1], o_[2]) - start_).norm() > limit_)) {
      return ceres::SOLVER_CONTINUE;
    }
    ran_off_ = true;
    return ceres::SOLVER_ABORT;
  }
  bool ran_off() const { return ran_off_; }

 private:
  const double* o_;
  Eigen::Vector3d start_;
  double limit_;
  bool ran_off_ = false;
};

// One solve; `run_off` (or null) watches the offset.
ceres::Solver::Summary Solve(Problem& p, double field, Gauge gauge,
                             const FitOptions& options, RobustLoss loss,
                             double loss_scale, int max_iterations, RunOff* run_off,
                             std::unique_ptr<ceres::Problem>* kept) {
  ceres::Problem::Options problem_options;
  auto problem = std::make_unique<ceres::Problem>(problem_options);
  AddResiduals(p, field, gauge, options, MakeLoss(loss, loss_scale),
               problem.get());
  internal::RestrictToModel(p.model, p.m, problem.get());
  ceres::Solver::Options solver;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // The plain formulation as it is usually written; the blocked one has 9
  // columns and many rows, where the normal equations (with Ceres' Jacobi
  // column scaling) are accurate and cheapest; the reduced one has 10 rows.
  solver.linear_solver_type = options.formulation == CostFormulation::kAutoDiff
                                  ? ceres::DENSE_QR
                                  : ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = options.gradient_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  // Threads only where there are enough residual blocks to share (the
  // per-point formulations of a large dataset): Ceres starts its thread
  // pool whenever num_threads > 1, and on the reduced problem (one block)
  // or a few hundred points each hand-off between the threads costs more
  // than the evaluation it shares; on a loaded machine, milliseconds of
  // waiting for the scheduler per iteration.
  constexpr int kMinBlocksForThreads = 20000;
  solver.num_threads =
      problem->NumResidualBlocks() >= kMinBlocksForThreads ? options.num_threads : 1;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  if (run_off != nullptr) {
    solver.update_state_every_iteration = true;
    solver.callbacks.push_back(run_off);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem.get(), &summary);
  *kept = std::move(problem);
  return summary;
}

// A calibration the fit can use: finite, and M not (numerically) singular.
bool IsUsable(const Calibration& c) {
  if (!c.matrix.allFinite() || !c.offset.allFinite()) return false;
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(c.matrix).singularValues();
  return sv(2) > 1e-12 * sv(0);
}

// Puts the solved M back in its gauge (the norm does not see the sign of
// a row, so a triangular diagonal may have turned negative) and reports
// whether M is usable. A smaller model's M is diagonal: a row's sign is
// its diagonal entry's.
bool Regauge(Problem& p, Gauge gauge) {
  const Eigen::Matrix3d m = MatrixOf(p, gauge);
  if (!IsUsable(Calibration{m, Eigen::Vector3d(p.o[0], p.o[1], p.o[2])})) return false;
  if (p.model != FitModel::kFull) {
    for (int j : {0, 3, 5}) p.m[j] = std::abs(p.m[j]);
    return true;
  }
  // Singular values 1e-12 apart pass IsUsable but leave M^T M (their
  // squares) beyond double's precision: no gauge then, and no usable M.
  try {
    internal::GaugedParameters(ToGauge(m, gauge), p.m);
  } catch (const std::invalid_argument&) {
    return false;
  }
  return true;
}

// Per-point standard deviation of |M (b - o)| from per-channel sigmas, to
// first order: sigma_i^2 = g^T M diag(sigma^2) M^T g, g = M (b - o) / |.|.
std::vector<double> NormSigmas(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c) {
  std::vector<double> out(points.size(), 0.0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d y = c.Apply(points[i]);
    const double norm = y.norm();
    if (!(norm > 0.0)) return {};
    const Eigen::Vector3d t = c.matrix.transpose() * (y / norm);
    out[i] = std::sqrt(t.cwiseProduct(sigma[i]).squaredNorm());
    if (!(out[i] > 0.0) || !std::isfinite(out[i])) return {};
  }
  return out;
}

using internal::SplitMix64;

// The per-channel noise level of the raw points, common to all points,
// from the residuals of a fit: r_i = |M (b_i - o)| - F has, to first
// order, the variance sum_j a_ij sigma_j^2 with a_ij = (M^T g_i)_j^2,
// g_i = M (b_i - o) / |.|, so sigma^2 is the least-squares solution of
// sum_j a_ij sigma_j^2 = r_i^2, scaled by n / (n - k) for the k fitted
// parameters (9 in the full model). When the directions do not separate the channels (or a
// variance comes out negative) one level for all channels:
// sigma^2 = sum r_i^2 / sum |M^T g_i|^2, scaled the same way.
// Residuals also hold model error (nonlinearity, distortion), which is no
// noise and has no noise bias to remove. It is smooth along the recording,
// while noise is not, so the level is capped by the successive-difference
// (von Neumann) estimate sum (r_{i+1} - r_i)^2 / (2 (n - 1)), the points
// taken in their order (time, or table angle), where it is significantly
// smaller: for white noise the ratio of the two has mean 1 and standard
// deviation about 1 / sqrt(n), and the cap applies below 1 - 4 / sqrt(n)
// (a cap at every ratio below 1 would lower the level by about 0.4 / sqrt(n)
// on white noise, and under-correct).
Eigen::Vector3d NoiseFromResiduals(const std::vector<Eigen::Vector3d>& points,
                                   const Calibration& c, double field, int parameters) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atr = Eigen::Vector3d::Zero();
  double sum_r2 = 0.0, sum_a = 0.0, sum_d2 = 0.0, previous = 0.0;
  int differences = 0;
  bool have_previous = false;
  for (const Eigen::Vector3d& b : points) {
    const Eigen::Vector3d y = c.Apply(b);
    const double norm = y.norm();
    if (!(norm > 0.0)) {
      have_previous = false;
      continue;
    }
    const Eigen::Vector3d a = (c.matrix.transpose() * (y / norm)).cwiseAbs2();
    const double r = norm - field;
    ata += a * a.transpose();
    atr += a * (r * r);
    sum_r2 += r * r;
    sum_a += a.sum();
    if (have_previous) {
      sum_d2 += (r - previous) * (r - previous);
      ++differences;
    }
    previous = r;
    have_previous = true;
  }
  const double n = static_cast<double>(points.size());
  const double scale = n > parameters ? n / (n - parameters) : 1.0;
  Eigen::Vector3d level = Eigen::Vector3d::Constant(
      sum_a > 0.0 ? std::sqrt(scale * sum_r2 / sum_a) : 0.0);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    const Eigen::Vector3d v = ldlt.solve(atr);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(ata);
    const Eigen::Vector3d sv = svd.singularValues();
    if (v.allFinite() && (v.array() > 0.0).all() && sv(2) > 1e-6 * sv(0)) {
      level = (scale * v).cwiseSqrt();
    }
  }
  // The cap: the variance of r from successive differences against the
  // variance of r itself.
  if (differences > 0 && sum_r2 > 0.0) {
    const double var_d = sum_d2 / (2.0 * differences);
    const double var_r = scale * sum_r2 / n;
    if (var_d < (1.0 - 4.0 / std::sqrt(n)) * var_r) level *= std::sqrt(var_d / var_r);
  }
  return level;
}

// The 9 parameters of a calibration in the gauge.
Eigen::Matrix<double, kParameters, 1> ParametersOf(const Calibration& c, Gauge gauge) {
  Eigen::Matrix<double, kParameters, 1> theta;
  internal::GaugedParameters(ToGauge(c.matrix, gauge), theta.data());
  theta.tail<3>() = c.offset;
  return theta;
}

// The start in the gauge, scaled so that the RMS of |M (b - o)| is F
// (unless `rescale` is false: the offset-only model holds M = I).
std::optional<Calibration> ScaledStart(const std::vector<Eigen::Vector3d>& points,
                                       const Calibration& start, Gauge gauge,
                                       double field, bool rescale, std::string* why) {
  if (!IsUsable(start)) {
    *why = "the start has a singular matrix";
    return std::nullopt;
  }
  Calibration c = start;
  c.matrix = ToGauge(start.matrix, gauge);
  double sum2 = 0.0;
  for (const Eigen::Vector3d& b : points) sum2 += c.Apply(b).squaredNorm();
  const double rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  if (!(rms > 0.0) || !std::isfinite(rms)) {
    *why = "the start maps every point to zero";
    return std::nullopt;
  }
  if (rescale) c.matrix *= field / rms;
  return c;
}

std::string StartResidualMessage(const FitResult& r, const FitOptions& options) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "the start (%s) leaves norm residuals of %.3g %% of the field "
                "(RMS; at most %.3g %% can start the fit): the points do not lie "
                "near one ellipsoid (outliers, or a field that changed during "
                "the recording)",
                ToString(r.start_used), 100.0 * r.residual_rms_start / r.field_magnitude,
                100.0 * options.max_start_residual);
  return buf;
}

// The solves of one fit, which share FitOptions::iteration_budget (with
// the fallback, over all the models tried).
struct SolveLog {
  int iterations = 0;
  int solves = 0;
  double time_s = 0.0;
  double initial_cost = 0.0;
  bool started = false;  // initial_cost is this model's

  // The log of the next model: the counts go on, the costs start anew.
  SolveLog NextModel() const {
    SolveLog next = *this;
    next.started = false;
    return next;
  }
  void Add(const ceres::Solver::Summary& s) {
    if (!started) initial_cost = s.initial_cost;
    started = true;
    iterations += std::max(static_cast<int>(s.iterations.size()) - 1, 0);
    ++solves;
    time_s += s.total_time_in_seconds;
  }
  // The summary of the fit, `last` its last solve.
  void Fill(const ceres::Solver::Summary& last, FitSummary* out) const {
    out->termination = ceres::TerminationTypeToString(last.termination_type);
    out->termination += ": " + internal::ScrubSolverText(last.message);
    out->solver_outcome = internal::SolverOutcome(last.termination_type, last.message);
    out->iterations = iterations;
    out->initial_cost = initial_cost;
    out->final_cost = last.final_cost;
    out->solve_time_s = time_s;
    out->solves = solves;
    out->converged = last.termination_type == ceres::CONVERGENCE;
  }
};

// What data would determine the norm fit, the end of its messages.
constexpr const char* kRecordMoreDirections =
    "Record more directions of the field (all three sweeps, whole turns, or "
    "rotations about other axes)";

// Why the fit is not determined: the ratio against the threshold and the
// parameters that make up the direction the data do not see.
std::string UnobservableMessage(const internal::Information& info,
                                const FitOptions& options, FitModel model) {
  if (!info.evaluated) {
    return "the data do not determine the calibration: the Jacobian at the "
           "solution is not finite";
  }
  return internal::UndeterminedMessage(internal::ModelParameterNames(model, options.gauge),
                                       info, options.min_information_ratio,
                                       kRecordMoreDirections);
}

// The robust loss's scale from the residuals of the plain fit: 1.4826 MAD
// is a robust estimate of their standard deviation.
double LossScale(const Problem& p, double field, const FitOptions& options) {
  std::vector<double> res(p.points.size());
  const Calibration c{MatrixOf(p, options.gauge), Eigen::Vector3d(p.o[0], p.o[1], p.o[2])};
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    res[i] = p.weights[i] * (c.Apply(p.points[i]).norm() - field);
  }
  const double sigma_hat = 1.4826 * MedianAbs(res);
  const double k =
      options.loss_scale > 0.0 ? options.loss_scale : internal::LossTuning(options.loss);
  return k * (sigma_hat > 0.0 ? sigma_hat : 1.0);
}

// The weighted residuals of the solution: reduced chi-square and the points
// the loss discounts.
void WeightedResiduals(const Problem& p, const Calibration& c,
                       const FitOptions& options, FitResult* r) {
  double chi2 = 0.0;
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const double ri = p.weights[i] * (c.Apply(p.points[i]).norm() - r->field_magnitude);
    chi2 += ri * ri;
    if (options.loss != RobustLoss::kNone && r->loss_scale > 0.0) {
      // Weight rho'(r^2) < 1/2: Huber beyond 2 c, Cauchy beyond c.
      const double a = std::abs(ri) / r->loss_scale;
      if ((options.loss == RobustLoss::kHuber && a > 2.0) ||
          (options.loss == RobustLoss::kCauchy && a > 1.0)) {
        ++r->discounted;
      }
    }
  }
  const double dof =
      static_cast<double>(p.points.size()) - internal::ModelParameters(p.model);
  r->reduced_chi_square = dof > 0.0 ? chi2 / dof : 0.0;
}

// Standard errors from the covariance of (entries of M, o), mapped by the
// delta method to the derived quantities: J C J^T with
// J = d(s, gamma) / d(entries of M).
void StandardErrors(const Eigen::MatrixXd& cov, const Problem& p, Gauge gauge,
                    FitResult* r) {
  const Eigen::Matrix<double, 6, 6> cmm = cov.topLeftCorner<6, 6>();
  for (int j = 0; j < 6; ++j) r->matrix_std(j) = std::sqrt(std::max(cmm(j, j), 0.0));
  for (int j = 0; j < 3; ++j) {
    r->offset_std(j) = std::sqrt(std::max(cov(6 + j, 6 + j), 0.0));
  }
  // d(s, gamma) / d(entries of M), W = M^-1.
  const Eigen::Matrix<double, 6, 1> chart = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(p.m);
  const Eigen::MatrixXd jac = internal::DeltaJacobian(
      [gauge](const internal::DeltaVector& x) -> internal::DeltaVector {
        using internal::DeltaScalar;
        const Eigen::Matrix<DeltaScalar, 3, 3> m =
            internal::GaugedMatrix<DeltaScalar>(x.data(), gauge);
        Eigen::Matrix<DeltaScalar, 3, 1> o;
        for (int j = 0; j < 3; ++j) o(j) = DeltaScalar(0.0, Eigen::VectorXd::Zero(6));
        return internal::GaugeFreeOf<DeltaScalar>(m.inverse(), o, false)
            .segment<6>(kSensitivityIndex);
      },
      chart);
  const Eigen::Matrix<double, 6, 6> cd = jac * cmm * jac.transpose();
  for (int j = 0; j < 3; ++j) {
    r->sensitivity_std(j) = std::sqrt(std::max(cd(j, j), 0.0));
    r->nonorthogonality_std_rad(j) = std::sqrt(std::max(cd(3 + j, 3 + j), 0.0));
  }
  r->covariance_ok = true;
}

// The algebraic ellipsoid fit as the start: sets *start, or returns the
// failed result `r` with the reason.
std::optional<FitResult> EllipsoidStart(const std::vector<Eigen::Vector3d>& points,
                                        const FitOptions& options, const FitResult& r,
                                        Calibration* start) {
  EllipsoidFitOptions eo;
  eo.field_magnitude = options.field_magnitude;
  eo.gauge = options.gauge;
  eo.min_points = options.min_points;
  eo.min_coverage_ratio = options.min_coverage_ratio;
  const EllipsoidFitResult e = FitEllipsoid(points, eo);
  switch (e.status) {
    case EllipsoidFitStatus::kSuccess:
      *start = e.calibration;
      return std::nullopt;
    case EllipsoidFitStatus::kTooFewPoints:
      return Fail(r, FitStatus::kTooFewPoints, e.message);
    case EllipsoidFitStatus::kCoplanar: {
      FitResult out = Fail(r, FitStatus::kCoplanar, e.message);
      out.coverage_ratio = e.coverage_ratio;
      return out;
    }
    case EllipsoidFitStatus::kNotPositiveDefinite:
      return Fail(r, FitStatus::kNotPositiveDefinite, "ellipsoid start: " + e.message);
    case EllipsoidFitStatus::kNotRun:
      break;
  }
  return Fail(r, FitStatus::kStartFailed, e.message);
}

// The points projected radially on the fitted ellipsoid: the "truth" of
// the bootstrap world.
std::vector<Eigen::Vector3d> OnSurface(const std::vector<Eigen::Vector3d>& points,
                                       const Calibration& c, double field) {
  const Eigen::Matrix3d w = c.matrix.inverse();
  std::vector<Eigen::Vector3d> on_surface(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d y = c.Apply(points[i]);
    const double norm = y.norm();
    on_surface[i] = norm > 0.0 ? Eigen::Vector3d(w * (y * (field / norm)) + c.offset)
                               : points[i];
  }
  return on_surface;
}

// The per-channel noise the bootstrap adds: the RMS of the given per-point
// sigmas, or the level estimated from the residuals of the model's fit.
Eigen::Vector3d BootstrapNoise(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c, double field, FitModel model) {
  if (sigma.empty()) {
    return NoiseFromResiduals(points, c, field, internal::ModelParameters(model));
  }
  Eigen::Vector3d level = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : sigma) level += s.cwiseAbs2();
  return (level / static_cast<double>(sigma.size())).cwiseSqrt();
}

// The options of a bootstrap refit: the model fitted (no fallback), no
// correction, no covariance, the estimate as the start, one thread each.
FitOptions ReplicateOptions(const FitOptions& options, FitModel model) {
  FitOptions sub = options;
  sub.model = model;
  sub.fallback = false;
  sub.bias_correction = BiasCorrection::kNone;
  sub.compute_covariance = false;
  sub.start = FitStart::kGiven;
  sub.num_threads = 1;  // the replicates share the threads instead
  sub.bootstrap_progress = nullptr;
  // A replicate starts at the estimate, one noise draw away from its own
  // optimum: a few iterations. One that needs more counts as failed.
  sub.max_iterations = std::min(options.max_iterations, options.bootstrap_max_iterations);
  sub.iteration_budget = sub.max_iterations;
  return sub;
}

// The noise seed: bias_seed mixed with a hash of the data, so that the
// answer is a deterministic function of both while different data sets
// get independent replicates (one fixed noise for every data set would
// make the replicates' own error, 1 / replicates of the variance, the
// same in every calibration: a bias across them).
std::uint64_t NoiseSeed(unsigned long long bias_seed,
                        const std::vector<Eigen::Vector3d>& points) {
  std::uint64_t seed = SplitMix64(bias_seed);
  for (const Eigen::Vector3d& b : points) {
    for (int j = 0; j < 3; ++j) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &b(j), sizeof bits);
      seed = SplitMix64(seed ^ bits);
    }
  }
  return seed;
}

// The bootstrap world: the fitted ellipsoid's points, the noise added to
// them and the fit each replicate repeats.
struct BootstrapWorld {
  std::vector<Eigen::Vector3d> on_surface;
  const std::vector<Eigen::Vector3d>& sigma;  // per point, or empty
  Eigen::Vector3d level;                       // without per-point sigmas
  Calibration start;
  FitOptions options;
  std::uint64_t seed;
};

// One bootstrap refit (defined below, after the fit of one model).
FitResult FitReplicate(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                       const FitOptions& options);

// The bootstrap fits: replicate k, on num_threads threads, refits noisy
// points drawn from its own generator, so that the answer does not depend on
// how the replicates are shared among the threads. A failed replicate is
// empty; *iterations gets each one's solver iterations.
std::vector<std::optional<Calibration>> BootstrapFits(
    const BootstrapWorld& world, int replicates, int num_threads,
    const std::function<void(int, int)>& progress, std::vector<int>* iterations) {
  std::vector<std::optional<Calibration>> fits(static_cast<std::size_t>(replicates));
  iterations->assign(static_cast<std::size_t>(replicates), 0);
  const std::size_t n = world.on_surface.size();
  std::atomic<int> next{0};
  std::mutex progress_mutex;
  int done = 0;
  auto worker = [&]() {
    std::vector<Eigen::Vector3d> noisy(n);
    for (int k = next++; k < replicates; k = next++) {
      std::mt19937_64 rng(SplitMix64(world.seed + static_cast<std::uint64_t>(k)));
      std::normal_distribution<double> normal(0.0, 1.0);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d& s = !world.sigma.empty() ? world.sigma[i] : world.level;
        for (int j = 0; j < 3; ++j) noisy[i](j) = world.on_surface[i](j) + s(j) * normal(rng);
      }
      try {
        const FitResult f = FitReplicate(noisy, world.sigma, world.start, world.options);
        (*iterations)[static_cast<std::size_t>(k)] = f.summary.iterations;
        if (f.IsSolutionUsable()) fits[static_cast<std::size_t>(k)] = f.calibration;
      } catch (const std::exception&) {
        // counted as a failed replicate (not expected: the points are finite)
      }
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, replicates);
      }
    }
  };
  const int threads = std::min(num_threads, replicates);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return fits;
}

// The standard deviations of the gauge-free vectors of the bootstrap fits
// (offset, sensitivities, non-orthogonality: the first 9 of the vector).
GaugeFreeParameters BootstrapSpread(const std::vector<Eigen::Matrix<double, 9, 1>>& derived) {
  const int used = static_cast<int>(derived.size());
  Eigen::Matrix<double, 9, 1> mean = Eigen::Matrix<double, 9, 1>::Zero(),
                              var = Eigen::Matrix<double, 9, 1>::Zero();
  for (const auto& d : derived) mean += d;
  mean /= used;
  for (const auto& d : derived) var += (d - mean).cwiseAbs2();
  const Eigen::Matrix<double, 9, 1> sd = (var / (used - 1)).cwiseSqrt();
  GaugeFreeParameters spread;
  spread.offset = sd.head<3>();
  spread.sensitivity = sd.segment<3>(3);
  spread.nonorthogonality_rad = sd.tail<3>();
  return spread;
}

// Replaces r->calibration by the corrected one and records the bias it
// removed (the gauge-free parameters before less after).
void ApplyBiasCorrection(const Calibration& corrected, FitResult* r) {
  const GaugeFreeParameters before = r->gauge_free;
  r->calibration = corrected;
  r->gauge_free = GaugeFree(corrected);
  r->estimated_bias.offset = before.offset - r->gauge_free.offset;
  r->estimated_bias.sensitivity = before.sensitivity - r->gauge_free.sensitivity;
  r->estimated_bias.nonorthogonality_rad =
      before.nonorthogonality_rad - r->gauge_free.nonorthogonality_rad;
}

// The parametric bootstrap of the bias correction (see magcal/fit.h):
// replaces r->calibration by 2 theta_hat - mean(theta*). Returns false with
// a warning in r when it cannot (too many bootstrap fits failed, or the
// corrected matrix is not usable); r is then unchanged but for the warning.
bool BootstrapBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<Eigen::Vector3d>& sigma,
                             const FitOptions& options, FitResult* r) {
  const Calibration c = r->calibration;
  const BootstrapWorld world{OnSurface(points, c, r->field_magnitude), sigma,
                             BootstrapNoise(points, sigma, c, r->field_magnitude, r->model),
                             c, ReplicateOptions(options, r->model),
                             NoiseSeed(options.bias_seed, points)};
  r->bootstrap_noise = world.level;
  r->noise_estimated = sigma.empty();
  const Eigen::Matrix<double, kParameters, 1> theta_hat = ParametersOf(c, options.gauge);
  const int replicates = options.bias_replicates;  // >= 2 (IsValid)
  std::vector<int> iterations;
  const std::vector<std::optional<Calibration>> fits =
      BootstrapFits(world, replicates, options.num_threads, options.bootstrap_progress,
                    &iterations);
  for (int it : iterations) r->bias_iterations += it;

  Eigen::Matrix<double, kParameters, 1> sum = Eigen::Matrix<double, kParameters, 1>::Zero();
  std::vector<Eigen::Matrix<double, 9, 1>> derived;
  int failed = 0;
  for (const std::optional<Calibration>& f : fits) {
    if (!f) {
      ++failed;
      continue;
    }
    sum += ParametersOf(*f, options.gauge);
    // Offset, sensitivities, non-orthogonality: the first 9 of the vector.
    derived.push_back(GaugeFreeVector(f->matrix.inverse(), f->offset).head<9>());
  }
  const int used = replicates - failed;
  if (used < 2 || 4 * failed > replicates) {
    r->warnings.push_back("bias correction skipped: " + std::to_string(failed) + " of " +
                          std::to_string(replicates) + " bootstrap fits failed");
    return false;
  }
  const Eigen::Matrix<double, kParameters, 1> theta =
      2.0 * theta_hat - sum / static_cast<double>(used);
  Calibration corrected;
  corrected.matrix = internal::GaugedMatrix(theta.data(), options.gauge);
  corrected.offset = theta.tail<3>();
  if (!IsUsable(corrected)) {
    r->warnings.push_back("bias correction skipped: the corrected matrix is singular");
    return false;
  }
  corrected.matrix = ToGauge(corrected.matrix, options.gauge);
  ApplyBiasCorrection(corrected, r);
  r->bootstrap_std = BootstrapSpread(derived);
  r->bias_corrected = true;
  r->bias_method = BiasCorrection::kBootstrap;
  r->bias_replicates = used;
  if (failed > 0) {
    r->warnings.push_back("bias correction: " + std::to_string(failed) + " of " +
                          std::to_string(replicates) + " bootstrap fits failed");
  }
  return true;
}

// Above this change of the analytic bias between the estimate and the
// corrected estimate, in standard errors (the Mahalanobis length in the
// Fisher information), the second-order expansion does not describe the
// bias: the next term is then comparable to the error the correction
// removes. Measured in the accuracy study: at 2 and 3 uT over 1,000 trials
// at most 0.10 standard errors on seed, 0.25 on axis_ns and 1.83 on
// axis_vertical70 (the field 20 deg from the table's axis, where the
// correction still brings the offset from 0.66x to 0.29x the bound at 3 uT);
// at 3 uT over 40 trials 0.24 on partial and 0.35 on partial45 (fits of
// smaller models there); 46-94 on the usable fits of axis_vertical89 (1 deg
// from the axis), whose offsets were 5 or more of their standard errors off.
// 5 lies between. (On partial at 2 uT it refuses 237 of 500 fits, where the
// bootstrap's refits fail on 266; the fits accepted by either are still 5x
// the bound there: the check catches the worst, not every one.)
constexpr double kMaxBiasChange = 5.0;

// The analytic bias of the model's fit at `c` for the points (projected on
// c's ellipsoid), their noise and weights (NormFitBias), checked by its
// change at the corrected estimate, in the standard errors of the points'
// noise `point_noise` (per point; empty: `noise`, which is per point or
// one for all): the corrected calibration, or nullopt with *why.
std::optional<Calibration> AnalyticCorrected(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<Eigen::Vector3d>& noise,
                                             const std::vector<double>& weights,
                                             const Calibration& c, double field, Gauge gauge,
                                             FitModel model, std::string* why,
                                             const std::vector<Eigen::Vector3d>& point_noise = {}) {
  Eigen::Matrix<double, kParameters, 1> beta, again;
  Eigen::MatrixXd information;
  if (!internal::NormFitBias(OnSurface(points, c, field), noise, weights, c, gauge, model,
                             &beta, &information, point_noise)) {
    *why = "the analytic bias could not be evaluated (a point at the offset, or singular "
           "information)";
    return std::nullopt;
  }
  const Eigen::Matrix<double, kParameters, 1> theta = ParametersOf(c, gauge) - beta;
  Calibration corrected;
  corrected.matrix = internal::GaugedMatrix(theta.data(), gauge);
  corrected.offset = theta.tail<3>();
  if (!IsUsable(corrected)) {
    *why = "the corrected matrix is singular";
    return std::nullopt;
  }
  if (!internal::NormFitBias(OnSurface(points, corrected, field), noise, weights, corrected,
                             gauge, model, &again)) {
    *why = "the analytic bias could not be evaluated at the corrected estimate";
    return std::nullopt;
  }
  // The change in the model's coordinates (ModelBasis has orthogonal
  // columns: its least squares solve is exact), in standard errors.
  const Eigen::MatrixXd basis = internal::ModelBasis(model);
  const Eigen::VectorXd change = basis.colPivHouseholderQr().solve(
      Eigen::VectorXd(again - beta));
  const double change_se = std::sqrt(std::max(0.0, change.dot(information * change)));
  if (!(change_se <= kMaxBiasChange)) {
    *why = internal::Format(
        "the noise bias is beyond second order: the analytic bias evaluated at the "
        "corrected estimate differs from that at the estimate by %.3g standard errors "
        "(above %.0f); the data determine the calibration too weakly for this noise",
        change_se, kMaxBiasChange);
    return std::nullopt;
  }
  corrected.matrix = ToGauge(corrected.matrix, gauge);
  return corrected;
}

// Records an analytic correction in r (no replicates, no spread).
void RecordAnalytic(const Calibration& corrected, const Eigen::Vector3d& level,
                    bool noise_estimated, FitResult* r) {
  ApplyBiasCorrection(corrected, r);
  r->bootstrap_noise = level;
  r->noise_estimated = noise_estimated;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r->bootstrap_std.offset.setConstant(nan);
  r->bootstrap_std.sensitivity.setConstant(nan);
  r->bootstrap_std.nonorthogonality_rad.setConstant(nan);
  r->bias_corrected = true;
  r->bias_method = BiasCorrection::kAnalytic;
  r->bias_replicates = 0;
}

// The analytic second-order correction (estimators/norm_fit/bias.h, docs/MATH.md
// section 8.4): the bias of the estimating equation evaluated once at the
// fitted ellipsoid's points with the bootstrap's noise, subtracted. The
// weights are the fit's: 1 / sigma_i^2 of the re-weighted fit (NormSigmas),
// times rho' of the robust loss at the solution's residuals. Returns false
// with a warning in r when it cannot; r is then unchanged but for it.
bool AnalyticBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigma,
                            const FitOptions& options, FitResult* r) {
  const Calibration c = r->calibration;
  const double field = r->field_magnitude;
  const Eigen::Vector3d level = BootstrapNoise(points, sigma, c, field, r->model);
  std::vector<double> weights;
  if (r->weighted && !sigma.empty()) {
    weights = NormSigmas(points, sigma, c);
    for (double& w : weights) w = 1.0 / (w * w);
  }
  if (options.loss != RobustLoss::kNone && r->loss_scale > 0.0) {
    const std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options.loss, r->loss_scale);
    if (weights.empty()) weights.assign(points.size(), 1.0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double ri = c.Apply(points[i]).norm() - field;
      double rho[3];
      loss->Evaluate(weights[i] * ri * ri, rho);
      weights[i] *= rho[1];
    }
  }
  const std::vector<Eigen::Vector3d> noise =
      sigma.empty() ? std::vector<Eigen::Vector3d>{level} : sigma;
  std::string why;
  const std::optional<Calibration> corrected =
      AnalyticCorrected(points, noise, weights, c, field, options.gauge, r->model, &why);
  if (!corrected) {
    r->warnings.push_back("bias correction skipped: " + why);
    return false;
  }
  RecordAnalytic(*corrected, level, sigma.empty(), r);
  return true;
}

// Why a solve was stopped by RunOff: where the offset runs off, the cost
// falls towards a degenerate quadric, and the model's least squares have no
// minimum near the data.
std::string RunOffMessage() {
  return "the solve was stopped: the offset ran further from the start's than "
         "the start's radius; the model's least squares have no minimum near the "
         "data (a flatter surface than its ellipsoids fits them better, as points "
         "on one side of the sphere allow)";
}

// A result for `n` points with the options' gauge and F.
FitResult NewResult(const FitOptions& options, std::size_t n) {
  FitResult r;
  r.gauge = options.gauge;
  r.field_given = options.field_magnitude > 0.0;
  r.field_magnitude = r.field_given ? options.field_magnitude : 1.0;
  r.points = static_cast<int>(n);
  return r;
}

// Throws std::invalid_argument for what FitCalibrationToPoints cannot take.
void CheckPointArguments(const std::vector<Eigen::Vector3d>& points,
                         const std::vector<Eigen::Vector3d>& sigma,
                         const FitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitOptions: " + why);
  if (!sigma.empty() && sigma.size() != points.size()) {
    throw std::invalid_argument(
        "FitCalibrationToPoints: sigma must be empty or one per point");
  }
  for (const Eigen::Vector3d& b : points) {
    if (!b.allFinite()) throw std::invalid_argument("FitCalibrationToPoints: non-finite point");
  }
}

// The coverage test, then the start on the model r->model, scaled to F
// (r->start), and the test that it describes the data: the failed result,
// or nothing.
std::optional<FitResult> CheckCoverageAndStart(const std::vector<Eigen::Vector3d>& points,
                                               const Calibration& start,
                                               const FitOptions& options, FitResult* r) {
  std::string why;
  switch (internal::CheckCoverage(points, options.min_points,
                                  options.min_coverage_ratio, &r->coverage_ratio,
                                  &why)) {
    case internal::CoverageCheck::kTooFewPoints:
      return Fail(*r, FitStatus::kTooFewPoints, why);
    case internal::CoverageCheck::kCoplanar:
      return Fail(*r, FitStatus::kCoplanar, why);
    case internal::CoverageCheck::kOk:
      break;
  }
  std::optional<Calibration> c0 =
      ScaledStart(points, internal::ModelStart(start, r->model, points, r->field_magnitude),
                  options.gauge,
                  r->field_magnitude, r->model != FitModel::kOffsetOnly, &why);
  if (!c0) return Fail(*r, FitStatus::kNotPositiveDefinite, why);
  r->start = *c0;
  r->calibration = *c0;
  NormResiduals(points, *c0, r->field_magnitude, &r->residual_rms_start,
                &r->residual_max_start);
  if (!(r->residual_rms_start <= options.max_start_residual * r->field_magnitude)) {
    return Fail(*r, FitStatus::kStartFailed, StartResidualMessage(*r, options));
  }
  return std::nullopt;
}

// The problem of `model` at the start c0: the points, their weights
// 1 / sigma_i (unit weights without per-point sigmas; *weighted says which)
// and the parameters.
Problem StartProblem(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<Eigen::Vector3d>& sigma, const Calibration& c0,
                     FitModel model, bool* weighted) {
  Problem p;
  p.model = model;
  p.points = points;
  std::vector<double> sigmas;
  if (!sigma.empty()) sigmas = NormSigmas(points, sigma, c0);
  *weighted = !sigmas.empty();
  p.weights.resize(points.size(), 1.0);
  if (*weighted) {
    for (std::size_t i = 0; i < points.size(); ++i) p.weights[i] = 1.0 / sigmas[i];
  }
  internal::GaugedParameters(c0.matrix, p.m);
  internal::ProjectOnModel(model, p.m);
  for (int j = 0; j < 3; ++j) p.o[j] = c0.offset(j);
  return p;
}

// The solves of one fit and what they share: the problem, Ceres' problem
// and summary of the latest solve, and the log that keeps the iteration
// budget.
struct Solves {
  Problem p;
  SolveLog log;
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Summary s;
  std::unique_ptr<RunOff> run_off;  // with a smaller model to fall back on

  // One solve, limited by what is left of FitOptions::iteration_budget.
  void Run(double field, const FitOptions& options, RobustLoss loss, double loss_scale) {
    const int limit =
        std::min(options.max_iterations, options.iteration_budget - log.iterations);
    s = Solve(p, field, options.gauge, options, loss, loss_scale, limit, run_off.get(),
              &problem);
    log.Add(s);
  }
  bool RanOff() const { return run_off != nullptr && run_off->ran_off(); }
  bool BudgetLeft(const FitOptions& options) const {
    return log.iterations < options.iteration_budget;
  }
  Calibration Current(Gauge gauge) const {
    return Calibration{MatrixOf(p, gauge), Eigen::Vector3d(p.o[0], p.o[1], p.o[2])};
  }
  // The information of the latest problem at the current parameters, in
  // the model's parameters (the offset alone when M is held).
  internal::Information Information() {
    if (p.model == FitModel::kOffsetOnly) {
      return internal::EvaluateInformation(problem.get(), {p.o});
    }
    return internal::EvaluateInformation(problem.get(), {p.m, p.o});
  }
};

// The re-weighting rounds: the weights come from the calibration they are
// evaluated with, so re-weight at the solution and solve again until they
// stop changing, and the answer does not depend on the start (a fixed point,
// reached in two or three rounds: the weights depend only weakly on M).
void Reweight(const std::vector<Eigen::Vector3d>& points,
              const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
              double field, bool weighted, Solves* solves) {
  Problem& p = solves->p;
  for (int round = 0; weighted && round < kMaxReweightRounds &&
                      solves->BudgetLeft(options) && solves->s.IsSolutionUsable() &&
                      Regauge(p, options.gauge);
       ++round) {
    const std::vector<double> next = NormSigmas(points, sigma, solves->Current(options.gauge));
    if (next.empty()) break;
    double change = 0.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double w = 1.0 / next[i];
      change = std::max(change, std::abs(w / p.weights[i] - 1.0));
      p.weights[i] = w;
    }
    if (change < kReweightTolerance) break;
    solves->Run(field, options, RobustLoss::kNone, 0.0);
  }
}

// Every solve of the fit on one iteration budget: the plain solve, the
// determinacy test at its solution (before more work is spent on a problem
// whose solution is not unique), the re-weighting rounds and the robust
// pass. The failed result, or nothing (r->summary filled either way).
std::optional<FitResult> SolveAll(const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<Eigen::Vector3d>& sigma,
                                  const FitOptions& options, Solves* solves, FitResult* r) {
  solves->Run(r->field_magnitude, options, RobustLoss::kNone, 0.0);
  if (solves->s.IsSolutionUsable() && Regauge(solves->p, options.gauge)) {
    const internal::Information info = solves->Information();
    r->information_ratio = info.ratio;
    if (info.evaluated && info.ratio < options.min_information_ratio) {
      solves->log.Fill(solves->s, &r->summary);
      return Fail(*r, FitStatus::kUnobservable,
                  UnobservableMessage(info, options, r->model));
    }
  }
  Reweight(points, sigma, options, r->field_magnitude, r->weighted, solves);
  if (options.loss != RobustLoss::kNone && solves->s.IsSolutionUsable() &&
      solves->BudgetLeft(options) && Regauge(solves->p, options.gauge)) {
    r->loss_scale = LossScale(solves->p, r->field_magnitude, options);
    solves->Run(r->field_magnitude, options, options.loss, r->loss_scale);
  }
  solves->log.Fill(solves->s, &r->summary);
  return std::nullopt;
}

// The solution into r (calibration, gauge-free parameters, residuals), and
// the tests that it is one: M usable, the solver converged.
std::optional<FitResult> TakeSolution(const std::vector<Eigen::Vector3d>& points,
                                      const FitOptions& options, Solves* solves,
                                      FitResult* r) {
  if (!Regauge(solves->p, options.gauge)) {
    return Fail(*r, FitStatus::kNotPositiveDefinite,
                "the fitted matrix is singular or not finite");
  }
  r->calibration = solves->Current(options.gauge);
  r->gauge_free = GaugeFree(r->calibration);
  NormResiduals(points, r->calibration, r->field_magnitude, &r->residual_rms,
                &r->residual_max);
  WeightedResiduals(solves->p, r->calibration, options, r);
  if (r->summary.converged) return std::nullopt;
  if (solves->RanOff()) return Fail(*r, FitStatus::kNoConvergence, RunOffMessage());
  if (!solves->BudgetLeft(options)) {
    return Fail(*r, FitStatus::kIterationBudget,
                "the solver spent its budget of " +
                    std::to_string(options.iteration_budget) +
                    " iterations without converging (" + r->summary.solver_outcome +
                    "): the data determine the calibration poorly");
  }
  return Fail(*r, FitStatus::kNoConvergence,
              "the solver stopped before converging (" + r->summary.solver_outcome + ")");
}

// The two tests of determinacy at the current parameters, on the model's
// own parameters: the information ratio, then the standard errors against
// the natural scales.
struct Determinacy {
  internal::Information info;
  Eigen::MatrixXd cov;  // of the model's parameters; empty when not computed
  std::string why;      // why the data do not determine the model; empty if they do
};
Determinacy TestDeterminacy(const FitOptions& options, Solves* solves, const FitResult& r) {
  Determinacy d;
  d.info = solves->Information();
  if (!d.info.evaluated || d.info.ratio < options.min_information_ratio) {
    d.why = UnobservableMessage(d.info, options, r.model);
    return d;
  }
  if (!d.info.Covariance(options.min_information_ratio, &d.cov)) {
    d.cov.resize(0, 0);
    return d;
  }
  // Unit weights carry no noise level: scale by the residual variance.
  if (!r.weighted) d.cov *= r.reduced_chi_square;
  double worst = 0.0;
  const std::vector<int> poor = internal::PoorlyDetermined(
      d.cov, internal::ModelParameterScales(r.model, r.calibration.matrix, r.field_magnitude),
      options.max_relative_std, &worst);
  if (!poor.empty()) {
    d.why = internal::UndeterminedMessage(
        internal::ModelParameterNames(r.model, options.gauge), poor, worst,
        options.max_relative_std, kRecordMoreDirections);
  }
  return d;
}

// The spreads of what `model` holds (not estimated): NaN, never a 0 that
// reads as valid (fit.h FitResult).
void MarkHeld(FitModel model, Eigen::Vector3d* sensitivity, Eigen::Vector3d* angles) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!EstimatesSensitivity(model)) sensitivity->setConstant(nan);
  if (!EstimatesNonorthogonality(model)) angles->setConstant(nan);
}

// Both tests of determinacy at the solution, then the standard errors into
// r (the model's covariance mapped to the chart's 9 parameters; NaN where
// the model holds one): the failed result, or nothing.
std::optional<FitResult> DetermineSolution(const FitOptions& options, Solves* solves,
                                           FitResult* r) {
  const Determinacy d = TestDeterminacy(options, solves, *r);
  r->information_ratio = d.info.ratio;
  if (!d.why.empty()) return Fail(*r, FitStatus::kUnobservable, d.why);
  if (d.cov.size() == 0 || !options.compute_covariance) return std::nullopt;
  if (r->model == FitModel::kFull) {
    StandardErrors(d.cov, solves->p, options.gauge, r);
  } else {
    const Eigen::MatrixXd basis = internal::ModelBasis(r->model);
    StandardErrors(basis * d.cov * basis.transpose(), solves->p, options.gauge, r);
    MarkHeld(r->model, &r->sensitivity_std, &r->nonorthogonality_std_rad);
    for (int j = 0; j < 6; ++j) {
      if (basis.row(j).isZero()) r->matrix_std(j) = std::numeric_limits<double>::quiet_NaN();
    }
  }
  return std::nullopt;
}

// The bias ratio sigma_r sqrt(n) / F, then the bootstrap correction where
// the options ask for it, or the warning where the bias matters.
// How much the design inflates the offset's second-order bias in its own
// standard errors (docs/MATH.md section 8.2): design_std_ratio, at least 1.
double DesignFactor(const FitResult& r) {
  return std::isfinite(r.design_std_ratio) ? std::max(1.0, r.design_std_ratio) : 1.0;
}

// The offset's predicted second-order bias in its standard errors:
// bias_ratio times the design's factor.
double PredictedOffsetBias(const FitResult& r) { return r.bias_ratio * DesignFactor(r); }

void CorrectBias(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 FitResult* r) {
  r->bias_ratio =
      r->residual_rms * std::sqrt(static_cast<double>(points.size())) / r->field_magnitude;
  // One-sided coverage makes the offset's bias larger in its standard
  // errors than the scale's (magcal/fit.h): the ratio grows by the
  // offset's standard-error inflation.
  r->design_std_ratio =
      internal::AssessNormDesign(points, r->weighted ? sigma : std::vector<Eigen::Vector3d>(),
                                 r->calibration, r->field_magnitude, r->model)
          .std_ratio;
  const double predicted = PredictedOffsetBias(*r);
  const bool significant = predicted > options.bias_ratio_threshold;
  const bool bootstrap = options.bias_correction == BiasCorrection::kBootstrap;
  const bool analytic = options.bias_correction == BiasCorrection::kAnalytic ||
                        (options.bias_correction == BiasCorrection::kAuto && significant);
  if (analytic) {
    if (AnalyticBiasCorrection(points, sigma, options, r)) {
      NormResiduals(points, r->calibration, r->field_magnitude, &r->residual_rms,
                    &r->residual_max);
    }
  } else if (bootstrap) {
    if (BootstrapBiasCorrection(points, sigma, options, r)) {
      MarkHeld(r->model, &r->bootstrap_std.sensitivity, &r->bootstrap_std.nonorthogonality_rad);
      NormResiduals(points, r->calibration, r->field_magnitude, &r->residual_rms,
                    &r->residual_max);
    }
  } else if (significant) {
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "the noise is high enough for the fit's second-order bias to "
                  "matter (bias ratio sigma_r sqrt(n) / F = %.2f, times the "
                  "design_std_ratio %.2f, > %.2f): about "
                  "2 sigma_r^2 / F^2 = %.0f ppm of scale; use the bias "
                  "correction (analytic, or auto)",
                  r->bias_ratio, DesignFactor(*r),
                  options.bias_ratio_threshold,
                  2e6 * r->residual_rms * r->residual_rms /
                      (r->field_magnitude * r->field_magnitude));
    r->warnings.push_back(buf);
  }
}

// One model's fit, and why the data do not determine it: what lets a
// smaller model try (empty when they do, or when the fit failed otherwise).
struct ModelFit {
  FitResult r;
  std::string undetermined;
  SolveLog log;  // the solves so far, this model's included
};

// The distance of r's offset from its start's, in units of the start's
// radius in raw units (F over the RMS row norm of the start's M).
double OffsetRunInRadii(const FitResult& r) {
  const double radius = r.field_magnitude * std::sqrt(3.0) / r.start.matrix.norm();
  return (r.calibration.offset - r.start.offset).norm() / radius;
}

// Why the data do not determine a fit that TakeSolution rejected: it ran off
// to a singular M; or its offset ran off (RunOff during the solve, or at
// least one start radius by the time the solver stopped unconverged, where
// a fit from a start that describes the data converges within a fraction of
// it); or the solver stopped unconverged where the tests of determinacy
// fail. Empty otherwise.
std::string WhyStopped(const FitResult& failed, const FitOptions& options, Solves* solves) {
  if (failed.summary.status == FitStatus::kNotPositiveDefinite) {
    return "the solve ran off to a singular matrix";
  }
  if (solves->RanOff()) return failed.summary.message;
  const std::string stopped =
      "the solver stopped without converging (" + failed.summary.solver_outcome + ")";
  const double run = OffsetRunInRadii(failed);
  if (run > kRunOffRadii) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  " with the offset %.3g times the start's radius from the start's: the "
                  "model's least squares have no minimum near the data (a flatter "
                  "surface than its ellipsoids fits them better, as points on one side "
                  "of the sphere allow)",
                  run);
    return stopped + buf;
  }
  const Determinacy d = TestDeterminacy(options, solves, failed);
  if (d.why.empty()) return "";
  return stopped + ", and where it stopped " + d.why;
}

// The fit of one model from `start` (projected on it), its solves counted
// on from `log`: set-up, the solves, the solution, the determinacy tests and
// the bias correction. With `watch` (a smaller model to fall back on) a
// solve whose offset runs off is stopped.
// A bootstrap replicate (`replicate`) needs only the calibration: the bias
// correction's design test (CorrectBias) is skipped.
ModelFit FitModelToPoints(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                          const FitOptions& options, FitModel model, const SolveLog& log,
                          bool watch, bool replicate = false) {
  ModelFit out;
  out.log = log;
  FitResult& r = out.r;
  r = NewResult(options, points.size());
  r.model = model;
  // Called directly, the start is the caller's.
  r.start_used = options.start == FitStart::kAuto ? FitStart::kGiven : options.start;
  r.loss = options.loss;
  r.calibration = start;
  if (std::optional<FitResult> failed = CheckCoverageAndStart(points, start, options, &r)) {
    r = *failed;
    return out;
  }
  Solves solves;
  solves.log = log;
  solves.p = StartProblem(points, sigma, r.start, model, &r.weighted);
  if (watch) {
    // The start's radius in raw units: F over the RMS row norm of M.
    const double radius = r.field_magnitude * std::sqrt(3.0) / r.start.matrix.norm();
    solves.run_off =
        std::make_unique<RunOff>(solves.p.o, r.start.offset, kRunOffRadii * radius);
  }
  std::optional<FitResult> failed = SolveAll(points, sigma, options, &solves, &r);
  if (failed) {
    out.undetermined = failed->summary.message;
  } else if ((failed = TakeSolution(points, options, &solves, &r))) {
    out.undetermined = WhyStopped(*failed, options, &solves);
  } else if ((failed = DetermineSolution(options, &solves, &r))) {
    out.undetermined = failed->summary.message;
  }
  out.log = solves.log;
  if (failed) {
    r = *failed;
    return out;
  }
  if (!replicate) CorrectBias(points, sigma, options, &r);
  r.summary.status = FitStatus::kSuccess;
  r.summary.message = "ok";
  return out;
}

// A bootstrap refit (ReplicateOptions: the model fitted, no fallback, no
// correction, no covariance, from the estimate): the fit of that model and
// nothing a replicate does not use. The design test (AssessNormDesign,
// twice in a full fit: CorrectBias and JudgeDesign) was about a third of a
// replicate's time; the estimate the replicates start from is judged by it.
FitResult FitReplicate(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                       const FitOptions& options) {
  return FitModelToPoints(points, sigma, start, options, options.model, SolveLog(), false,
                          true)
      .r;
}

// The models to try: options.model, then with the fallback the smaller
// ones down to the sphere. Offset only is never chosen for the caller: it
// takes the readings to be in the field's units, and where a sensor's scale
// is off by a few percent its offset is off by as many percent of F, an
// error no test on the data sees (docs/MATH.md section 3.2).
std::vector<FitModel> ModelsToTry(const FitOptions& options) {
  std::vector<FitModel> models = {options.model};
  if (!options.fallback) return models;
  for (FitModel m : {FitModel::kDiagonal, FitModel::kSphere}) {
    if (static_cast<int>(m) <= static_cast<int>(options.model)) continue;
    models.push_back(m);
  }
  return models;
}

// "full", "offset-only": the model's name in the messages.
std::string ModelName(FitModel model) {
  return model == FitModel::kOffsetOnly ? "offset-only" : ToString(model);
}

// "Full model: the data do not determine ...": why a model was not fitted.
std::string ModelReason(const ModelFit& f) {
  std::string name = ModelName(f.r.model);
  name[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
  const std::string why = !f.undetermined.empty()
                              ? f.undetermined
                              : std::string(ToString(f.r.summary.status)) + ": " +
                                    f.r.summary.message;
  return name + " model: " + why;
}

// Whether the fit of `data` is to step means (else to raw samples); throws
// std::invalid_argument for options that the data cannot serve. Free
// rotation with steps is a hand-held static test (magcal/static_detect.h:
// StaticDataset): its steps (sweep kNone, no angle) are the held positions,
// fitted as turntable step means are, with their standard errors.
bool UsesSteps(const Dataset& data, const FitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitOptions: " + why);
  const bool turntable = data.kind == DataKind::kTurntable;
  const bool has_steps = turntable || !data.steps.empty();
  const bool use_steps =
      has_steps && (options.points == FitPoints::kAuto ||
                    options.points == FitPoints::kSteps);
  if (!has_steps && options.points == FitPoints::kSteps) {
    throw std::invalid_argument("FitCalibration: free-rotation data have no steps");
  }
  if (turntable && !use_steps && data.samples.empty()) {
    throw std::invalid_argument(
        "FitCalibration: raw samples asked for but the dataset keeps none "
        "(ReadOptions::keep_samples)");
  }
  if (!turntable && options.start == FitStart::kClosedForm) {
    throw std::invalid_argument(
        "FitCalibration: the closed-form start needs turntable data");
  }
  return use_steps;
}

// The points to fit: the step means with the standard errors of
// EstimateStepSigmas under `weighting` (docs/MATH.md section 2.5; no sigmas,
// so unit weights, without a within-step noise), or the raw samples with
// unit weights. Returns the weighting used (FitResult::step_weighting).
std::string PointsOf(const Dataset& data, bool use_steps, StepWeighting weighting,
                     std::vector<Eigen::Vector3d>* points,
                     std::vector<Eigen::Vector3d>* sigma) {
  if (!use_steps) {
    points->reserve(data.samples.size());
    for (const Sample& s : data.samples) points->push_back(s.b);
    return "none";
  }
  StepSigmas weights = EstimateStepSigmas(data, weighting);
  for (const Step& s : data.steps) points->push_back(s.mean);
  if (weights.available) *sigma = std::move(weights.sigma);
  return internal::DescribeStepWeights(weights, "none");
}

// The tests before any start: turntable data need two sweeps, every fit
// enough points. The failed result, or nothing.
std::optional<FitResult> CheckDataSize(const Dataset& data, const FitOptions& options,
                                       const FitResult& r) {
  if (data.kind == DataKind::kTurntable) {
    // A sweep turns through at least 3 distinct angles; one at fewer adds
    // points, not an ellipse.
    int turning = 0;
    std::string short_sweeps;
    for (Sweep k : data.SweepsPresent()) {
      std::vector<double> angles;
      for (const Step& s : data.StepsOf(k)) angles.push_back(s.angle_deg);
      std::sort(angles.begin(), angles.end());
      const auto distinct = std::unique(angles.begin(), angles.end()) - angles.begin();
      if (distinct >= 3) {
        ++turning;
      } else {
        short_sweeps += std::string(short_sweeps.empty() ? "" : ", ") + "sweep " +
                        ToString(k) + " has " + std::to_string(distinct) +
                        " distinct angle" + (distinct == 1 ? "" : "s");
      }
    }
    if (turning < 2) {
      return Fail(r, FitStatus::kSingleSweep,
                  "the data hold " + std::to_string(turning) +
                      " sweep(s) through at least 3 distinct angles" +
                      (short_sweeps.empty() ? std::string() : " (" + short_sweeps + ")") +
                      ": one sweep traces one ellipse in a plane, and the calibration "
                      "needs sweeps about at least two axes (three for a well-determined "
                      "fit)");
    }
  }
  const int min_points = std::max(options.min_points, 10);
  if (r.points < min_points) {
    return Fail(r, FitStatus::kTooFewPoints,
                internal::TooFewPointsMessage(r.points, min_points));
  }
  return std::nullopt;
}

// The start: the given one, the sine-fit closed form of turntable data
// (the ellipsoid fit where it fails) or the ellipsoid fit. Sets *start and
// *used (from options.start), adds warnings; the failed result, or nothing.
std::optional<FitResult> ChooseStart(const Dataset& data,
                                     const std::vector<Eigen::Vector3d>& points,
                                     const FitOptions& options, const FitResult& r,
                                     Calibration* start, FitStart* used,
                                     std::vector<std::string>* warnings) {
  const bool turntable = data.kind == DataKind::kTurntable;
  if (turntable && data.SweepsPresent().size() == 2) {
    warnings->push_back(
        "two sweeps only: two ellipses leave the ellipsoid poorly determined; "
        "record all three");
  }
  if (*used == FitStart::kAuto) *used = turntable ? FitStart::kClosedForm : FitStart::kEllipsoid;
  if (*used == FitStart::kGiven) {
    *start = options.initial;
  } else if (*used == FitStart::kClosedForm) {
    const ClosedFormResult cf = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    // Constants whose assumptions fail are no calibration but still a start.
    if (cf.HasConstants()) {
      *start = cf.calibration;
    } else {
      warnings->push_back("sine-fit start failed (" + cf.message +
                          "); starting from the ellipsoid fit");
      *used = FitStart::kEllipsoid;
    }
  }
  if (*used == FitStart::kEllipsoid) return EllipsoidStart(points, options, r, start);
  return std::nullopt;
}

// The first model and, where the data do not determine it, the fallback's.
FitResult FitWithFallback(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                          const FitOptions& options) {
  const std::vector<FitModel> models = ModelsToTry(options);
  // The first model is fitted as without the fallback (its failure, when no
  // smaller model is determined, is the one fallback = false gives).
  ModelFit first =
      FitModelToPoints(points, sigma, start, options, models.front(), SolveLog(), false);
  if (first.r.IsSolutionUsable() || first.undetermined.empty() || models.size() == 1) {
    return first.r;
  }
  // The fallback: the smaller models in turn, on what is left of the budget;
  // a solve whose offset runs off is stopped where a smaller model follows.
  std::string reason = ModelReason(first);
  SolveLog log = first.log;
  for (std::size_t k = 1; k < models.size() && log.iterations < options.iteration_budget;
       ++k) {
    ModelFit next = FitModelToPoints(points, sigma, start, options, models[k], log.NextModel(),
                                     k + 1 < models.size());
    log = next.log;
    if (next.r.IsSolutionUsable()) {
      next.r.model_reason = reason;
      next.r.warnings.insert(next.r.warnings.begin(),
                             "the data do not determine the " + ModelName(models.front()) +
                                 " model: fitted the " + internal::ModelDescription(models[k]) +
                                 " instead. " + reason);
      return next.r;
    }
    reason += ". " + ModelReason(next);
  }
  first.r.model_reason = "No smaller model is determined either. " + reason;
  if (options.field_magnitude > 0.0) {
    first.r.model_reason +=
        ". With readings already in the field's units (a sensor whose scale is trusted), "
        "the offset alone may be determined: FitModel::kOffsetOnly (--model offset_only)";
  }
  first.r.summary.iterations = log.iterations;
  first.r.summary.solves = log.solves;
  first.r.summary.solve_time_s = log.time_s;
  return first.r;
}


// Above this predicted offset bias (in its standard errors) a fit that
// needed the bias correction and did not get it is weak.
constexpr double kMaxUncorrectedBias = 1.0;

// The design test and the held parameters' shift (FitOptions::
// max_design_std_ratio, FitResult::design_std_ratio, held_offset_shift;
// docs/MATH.md section 5.6) on a usable fit. The messages give ratios only:
// the fit may be of scaled readings (FitCalibration).
void JudgeDesign(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 FitResult* r) {
  if (!r->IsSolutionUsable()) return;
  const internal::NormDesign d = internal::AssessNormDesign(
      points, r->weighted ? sigma : std::vector<Eigen::Vector3d>(), r->calibration,
      r->field_magnitude, r->model);
  r->design_std_ratio = d.std_ratio;
  r->held_offset_shift = d.held_offset_shift;
  if (!d.evaluated) return;
  // Whether the points contradict the model, first: where they do, what it
  // holds is sized by what they show, the larger of the measured structure
  // and the stated sizes (the shifts are linear in the sizes).
  internal::HeldMisfit m;
  bool misfit = false;
  if (r->model != FitModel::kFull) {
    m = internal::AssessHeldMisfit(points, r->weighted ? sigma : std::vector<Eigen::Vector3d>(),
                                   r->calibration, r->field_magnitude, r->model);
    r->held_misfit_chi2 = m.chi2;
    r->held_misfit_dof = m.dof;
    r->held_misfit_fraction = m.structure_fraction;
    r->held_misfit_stated_fraction = m.stated_fraction;
    misfit = m.evaluated && m.chi2 > internal::ChiSquare999(m.dof) &&
             m.structure_fraction > m.stated_fraction;
  }
  const double size = misfit ? m.structure_fraction / m.stated_fraction : 1.0;
  r->held_size_factor = r->model != FitModel::kFull ? size : 1.0;
  r->held_offset_shift = size * d.held_offset_shift;
  const Eigen::Vector3d sensitivity_shift = size * d.held_sensitivity_shift;
  const double held = (r->held_offset_shift.array() / r->offset_std.array()).maxCoeff();
  if (r->model != FitModel::kFull && r->covariance_ok && held > 3.0) {
    r->warnings.push_back(internal::Format(
        "the %s model's offset rests on what it holds: %.2g deg of non-orthogonality or "
        "%.2g %% of sensitivity difference between axes (%s) would move it by up to %.0f "
        "of its standard errors (held_offset_shift). Orientations that "
        "spread the field over the whole sphere let the full model be fitted",
        ModelName(r->model).c_str(), size * internal::kHeldAngleDeg,
        100.0 * size * internal::kHeldScaleFraction,
        misfit ? "what the held misfit shows, beyond the stated 1 deg and 1 %"
               : "the stated sizes; the data show only part of that (held_misfit)",
        held));
  }
  // What the model holds is part of the offset's uncertainty: a standard
  // error from the data alone would claim what only the assumption gives.
  if (r->model != FitModel::kFull && r->covariance_ok) {
    r->offset_std = (r->offset_std.cwiseAbs2() + r->held_offset_shift.cwiseAbs2()).cwiseSqrt();
    if (EstimatesSensitivity(r->model)) {
      r->sensitivity_std =
          (r->sensitivity_std.cwiseAbs2() + sensitivity_shift.cwiseAbs2()).cwiseSqrt();
    }
  }
  if (misfit && held <= 1.0) {
    // What the model holds does not move the offset here (coverage on
    // every side): the offset stands, the matrix is not the sensor's.
    r->warnings.push_back(internal::Format(
        "the %s model leaves the residuals' dependence on the field's direction that "
        "unequal sensitivities or non-orthogonal axes would (held_misfit chi^2 %.0f on %d "
        "degrees of freedom, %.2f %% of the field): its matrix is not the sensor's; on "
        "these points what it holds, at the %.2g deg and %.2g %% the misfit shows, moves "
        "the offset by less than one standard error",
        ModelName(r->model).c_str(), m.chi2, m.dof, 100.0 * m.structure_fraction,
        size * internal::kHeldAngleDeg, 100.0 * size * internal::kHeldScaleFraction));
  } else if (misfit) {
    r->summary.status = FitStatus::kWeak;
    r->summary.message = internal::Format(
        "the %s model does not fit the points: its residuals follow the field's direction "
        "as unequal sensitivities or non-orthogonal axes would (held_misfit chi^2 %.0f on "
        "%d degrees of freedom, above %.1f, the 0.999 quantile; %.2f %% of the field, "
        "beyond the %.2f %% that what it holds could leave within 1 deg and 1 %%). At the "
        "%.2g deg and %.2g %% that shows, what it holds moves the offset by up to %.1f of "
        "its standard errors: its offset would rest on an assumption the data contradict. "
        "Orientations that spread the field over the sphere let the full model be fitted",
        ModelName(r->model).c_str(), m.chi2, m.dof, internal::ChiSquare999(m.dof),
        100.0 * m.structure_fraction, 100.0 * m.stated_fraction,
        size * internal::kHeldAngleDeg, 100.0 * size * internal::kHeldScaleFraction, held);
    return;
  }
  const double bias = PredictedOffsetBias(*r);
  if (options.bias_correction != BiasCorrection::kNone && !r->bias_corrected &&
      bias > kMaxUncorrectedBias) {
    r->summary.status = FitStatus::kWeak;
    r->summary.message = internal::Format(
        "the fit's second-order noise bias is predicted at about %.1f of the offset's "
        "standard errors (bias_ratio %.2f times design_std_ratio %.1f) and the bias "
        "correction could not remove it (%s): the offset would be wrong by "
        "more than its standard errors say. More points, less noise per point (averaging), "
        "or orientations that spread the field over the sphere",
        bias, r->bias_ratio, d.std_ratio,
        options.bias_correction == BiasCorrection::kBootstrap
            ? "its refits did not converge"
            : "the analytic correction was refused: see the warning that says why");
    return;
  }
  if (!(d.std_ratio > options.max_design_std_ratio)) return;
  r->summary.status = FitStatus::kWeak;
  r->summary.message = internal::Format(
      "the points determine the offset %.0f times worse than as many spread over the sphere "
      "would (design_std_ratio, above %.0f is weak): the field's directions cover little of "
      "the sphere (on a turntable: the field lies near the table's axis). Add orientations "
      "that turn the field across the sensor's axes, or use the known-angle fit",
      d.std_ratio, options.max_design_std_ratio);
}

// Whether the fit of free-rotation `data` is to direction cells
// (FitOptions::binning); throws std::invalid_argument where the per-sample
// fit is asked for and the dataset keeps a decimated series only.
bool UsesCells(const Dataset& data, const FitOptions& options) {
  if (data.kind != DataKind::kFreeRotation) return false;
  const std::size_t n = data.SampleCount();
  const bool cells = options.points != FitPoints::kSamples &&
                     (options.binning == Binning::kOn ||
                      (options.binning == Binning::kAuto && n > kMaxKeptSamples));
  if (!cells && data.samples.size() != n) {
    throw std::invalid_argument(
        "FitCalibration: the per-sample fit needs every sample, and the dataset keeps " +
        std::to_string(data.samples.size()) + " of its " + std::to_string(n) +
        " (an evenly decimated series beside its direction cells: read it with "
        "ReadOptions::binning = kOff to keep them all)");
  }
  if (cells && data.cells.empty() && data.samples.size() != n) {
    throw std::invalid_argument("FitCalibration: the dataset has neither its cells nor every sample");
  }
  return cells;
}

// What the cell fit's result says about its cells, and the first pass's
// solves, start and warnings carried into the second pass's result.
void DescribeCells(const DirectionCells& binned, const FitResult& first,
                   const std::vector<std::string>& warnings, FitResult* out) {
  out->binned = true;
  out->cell_size = binned.cell_size;
  out->samples = static_cast<double>(binned.sample_count);
  out->summary.iterations += first.summary.iterations;
  out->summary.solves += first.summary.solves;
  out->summary.solve_time_s += first.summary.solve_time_s;
  out->start = first.start;
  out->start_used = first.start_used;
  out->residual_rms_start = first.residual_rms_start;
  out->residual_max_start = first.residual_max_start;
  out->model_reason = first.model_reason;
  std::vector<std::string> all = warnings;
  all.insert(all.end(), first.warnings.begin(), first.warnings.end());
  all.insert(all.end(), out->warnings.begin(), out->warnings.end());
  out->warnings = std::move(all);
}

// The analytic correction of a cell fit: the samples' own second-order bias,
// which the cell fit follows (its cell means keep the samples' mean norm to
// second order). The estimating equation is the cell fit's, sum_i c_i r_i
// grad r_i with c_i = 1 / sigma_i^2 of the cell sigmas (count / (sigma^2
// |M^T v|^2)), and every sample's noise is sigma on each channel: beta of
// norm_bias.h with those weights and the noise of one sample. False with a
// warning when it cannot.
bool CellAnalyticCorrection(const std::vector<Eigen::Vector3d>& means,
                            const std::vector<Eigen::Vector3d>& cell_sigmas,
                            double sample_sigma, const FitOptions& options, FitResult* r) {
  std::vector<double> weights = NormSigmas(means, cell_sigmas, r->calibration);
  for (double& w : weights) w = 1.0 / (w * w);
  std::string why = "the cell sigmas could not be evaluated";
  const Eigen::Vector3d level = Eigen::Vector3d::Constant(sample_sigma);
  const std::optional<Calibration> corrected =
      weights.empty() ? std::nullopt
                      : AnalyticCorrected(means, {level}, weights, r->calibration,
                                          r->field_magnitude, options.gauge, r->model, &why,
                                          cell_sigmas);
  if (!corrected) {
    r->warnings.push_back("bias correction skipped: " + why);
    return false;
  }
  RecordAnalytic(*corrected, level, true, r);
  return true;
}

// The bias of a cell fit: its ratio is that of the samples' own fit, which
// the cell fit follows to second order (noise included), sigma_r sqrt(N) / F
// with sigma_r the samples' norm residual. The analytic correction runs
// where asked for, or with kAuto where the bias matters (as CorrectBias);
// the bootstrap is not run on cells (it would resimulate the cell means, not
// the samples). Where the bias matters, or a correction was asked for, and
// none was made, the warning says so.
void CellBias(const std::vector<Eigen::Vector3d>& means,
              const std::vector<Eigen::Vector3d>& cell_sigmas, double sample_sigma,
              const FitOptions& options, double field_variance, FitResult* r) {
  r->bias_ratio = std::sqrt(field_variance * r->samples) / r->field_magnitude;
  // The design's factor as for the samples' own fit (CorrectBias).
  const bool significant = PredictedOffsetBias(*r) > options.bias_ratio_threshold;
  const bool analytic = options.bias_correction == BiasCorrection::kAnalytic ||
                        (options.bias_correction == BiasCorrection::kAuto && significant);
  if (analytic && CellAnalyticCorrection(means, cell_sigmas, sample_sigma, options, r)) return;
  if (!significant && options.bias_correction != BiasCorrection::kBootstrap &&
      options.bias_correction != BiasCorrection::kAnalytic) {
    return;
  }
  r->warnings.push_back(internal::Format(
      "the noise is high enough for the fit's second-order bias to matter (bias ratio "
      "sigma_r sqrt(n) / F = %.2f, times the design_std_ratio %.2f): about 2 sigma_r^2 / "
      "F^2 = %.0f ppm of scale; %s",
      r->bias_ratio, DesignFactor(*r),
      2e6 * field_variance / (r->field_magnitude * r->field_magnitude),
      analytic ? "the analytic correction could not remove it (above): fit every sample "
                 "(binning off), or average more samples per point"
               : "the bootstrap bias correction is not run on direction cells: use the "
                 "analytic one (or auto), or fit every sample (binning off)"));
}

// The norm fit of direction cells (docs/MATH.md section 3.6): the cell
// means, each moved by its cell's curvature term so that its norm is, to
// second order, the mean norm of the cell's samples, weighted by count. Two
// solves: the first with unit noise per sample, whose solution gives the
// noise of one sample (EstimateCellNoise); the second from there with the
// means corrected at that solution and weighted by that noise, so that its
// standard errors are those of the samples' own fit.
FitResult FitCells(const Dataset& data, const FitOptions& options) {
  const DirectionCells binned =
      data.cells.empty() ? BinReadings(data.samples, options.bin_options) : data.cells;
  std::vector<Eigen::Vector3d> means;
  means.reserve(binned.cells.size());
  for (const DirectionCell& c : binned.cells) means.push_back(c.mean);
  FitResult r = NewResult(options, means.size());
  r.binned = true;
  r.cell_size = binned.cell_size;
  r.samples = static_cast<double>(binned.sample_count);
  if (std::optional<FitResult> failed = CheckDataSize(data, options, r)) return *failed;
  Calibration start;
  FitStart used = options.start;
  std::vector<std::string> warnings;
  if (std::optional<FitResult> failed =
          ChooseStart(data, means, options, r, &start, &used, &warnings)) {
    return *failed;
  }
  FitOptions o1 = options;
  o1.start = used;
  o1.bias_correction = BiasCorrection::kNone;
  o1.bias_ratio_threshold = std::numeric_limits<double>::max();  // CellBias warns
  FitResult first = FitCalibrationToPoints(
      internal::CurvatureCorrectedMeans(binned, start, 0.0),
      internal::CountSigmas(binned, 1.0), start, o1);
  if (!first.IsSolutionUsable()) {
    first.warnings.insert(first.warnings.begin(), warnings.begin(), warnings.end());
    first.binned = true;
    first.cell_size = binned.cell_size;
    first.samples = r.samples;
    return first;
  }
  const std::vector<Eigen::Vector3d> corrected =
      internal::CurvatureCorrectedMeans(binned, first.calibration, 0.0);
  const internal::CellNoise noise = internal::EstimateCellNoise(
      binned, corrected, first.calibration, first.field_magnitude,
      internal::ModelParameters(first.model));
  // Noise-free cells leave a variance of rounding: floor it far below any
  // noise so that the weights stay finite.
  const double variance =
      std::max(noise.raw_variance, 1e-24 * binned.cell_size * binned.cell_size);
  FitOptions o2 = o1;
  o2.start = FitStart::kGiven;
  o2.initial = first.calibration;
  o2.model = first.model;
  o2.fallback = false;
  const std::vector<Eigen::Vector3d> cell_sigmas =
      internal::CountSigmas(binned, std::sqrt(variance));
  FitResult out = FitCalibrationToPoints(corrected, cell_sigmas, first.calibration, o2);
  DescribeCells(binned, first, warnings, &out);
  if (out.IsSolutionUsable()) {
    CellBias(corrected, cell_sigmas, std::sqrt(variance), options, noise.field_variance,
             &out);
  }
  return out;
}

}  // namespace

const char* ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
    case RobustLoss::kNone: break;
  }
  return "none";
}

bool RobustLossFromString(const std::string& text, RobustLoss* loss) {
  return internal::EnumFromString(
      text, {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}, loss);
}

const char* ToString(CostFormulation formulation) {
  switch (formulation) {
    case CostFormulation::kNormalEquations: return "normal_equations";
    case CostFormulation::kBlocks: return "blocks";
    case CostFormulation::kAutoDiff: return "autodiff";
  }
  return "unknown";
}

const char* ToString(BiasCorrection correction) {
  switch (correction) {
    case BiasCorrection::kNone: return "none";
    case BiasCorrection::kBootstrap: return "bootstrap";
    case BiasCorrection::kAuto: return "auto";
    case BiasCorrection::kAnalytic: return "analytic";
  }
  return "unknown";
}

bool BiasCorrectionFromString(const std::string& text,
                              BiasCorrection* correction) {
  return internal::EnumFromString(
      text,
      {BiasCorrection::kNone, BiasCorrection::kBootstrap, BiasCorrection::kAuto,
       BiasCorrection::kAnalytic},
      correction);
}

const char* ToString(FitStart start) {
  switch (start) {
    case FitStart::kAuto: return "auto";
    case FitStart::kClosedForm: return "sine_fit";
    case FitStart::kEllipsoid: return "ellipsoid";
    case FitStart::kGiven: return "given";
  }
  return "unknown";
}

const char* ToString(FitStatus status) {
  switch (status) {
    case FitStatus::kSuccess: return "success";
    case FitStatus::kNotRun: return "not_run";
    case FitStatus::kTooFewPoints: return "too_few_points";
    case FitStatus::kSingleSweep: return "single_sweep";
    case FitStatus::kCoplanar: return "coplanar";
    case FitStatus::kStartFailed: return "start_failed";
    case FitStatus::kNotPositiveDefinite: return "not_positive_definite";
    case FitStatus::kNoConvergence: return "no_convergence";
    case FitStatus::kUnobservable: return "unobservable";
    case FitStatus::kIterationBudget: return "iteration_budget";
    case FitStatus::kWeak: return "weak";
  }
  return "unknown";
}

const char* ToString(FitModel model) {
  switch (model) {
    case FitModel::kFull: return "full";
    case FitModel::kDiagonal: return "diagonal";
    case FitModel::kSphere: return "sphere";
    case FitModel::kOffsetOnly: return "offset_only";
  }
  return "unknown";
}

bool FitModelFromString(const std::string& text, FitModel* model) {
  return internal::EnumFromString(
      text, {FitModel::kFull, FitModel::kDiagonal, FitModel::kSphere, FitModel::kOffsetOnly},
      model);
}

const char* ToString(FitPoints points) {
  switch (points) {
    case FitPoints::kAuto: return "auto";
    case FitPoints::kSteps: return "steps";
    case FitPoints::kSamples: return "samples";
  }
  return "unknown";
}

bool FitStartFromString(const std::string& text, FitStart* start) {
  return internal::EnumFromString(
      text, {FitStart::kAuto, FitStart::kClosedForm, FitStart::kEllipsoid, FitStart::kGiven},
      start);
}

bool FitPointsFromString(const std::string& text, FitPoints* points) {
  return internal::EnumFromString(
      text, {FitPoints::kAuto, FitPoints::kSteps, FitPoints::kSamples}, points);
}

bool CostFormulationFromString(const std::string& text,
                               CostFormulation* formulation) {
  return internal::EnumFromString(text,
                                  {CostFormulation::kNormalEquations,
                                   CostFormulation::kBlocks, CostFormulation::kAutoDiff},
                                  formulation);
}

bool FitStatusFromString(const std::string& text, FitStatus* status) {
  return internal::EnumFromString(
      text,
      {FitStatus::kNotRun, FitStatus::kSuccess, FitStatus::kTooFewPoints,
       FitStatus::kSingleSweep, FitStatus::kCoplanar, FitStatus::kStartFailed,
       FitStatus::kNotPositiveDefinite, FitStatus::kNoConvergence,
       FitStatus::kUnobservable, FitStatus::kIterationBudget, FitStatus::kWeak},
      status);
}

std::string FitSummary::BriefReport() const {
  char buf[512];
  if (status == FitStatus::kNotRun) return message;
  if (status != FitStatus::kSuccess) {
    std::snprintf(buf, sizeof buf, "Fit failed (%s): %s", ToString(status),
                  message.c_str());
    return buf;
  }
  std::snprintf(buf, sizeof buf,
                "Fit converged: %d iterations, cost %.6g -> %.6g (%s)",
                iterations, initial_cost, final_cost, termination.c_str());
  return buf;
}

std::string FitSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "  solves: %d (plain, re-weighting, robust), iterations: %d\n"
                "  cost: initial %.10g, final %.10g\n"
                "  converged: %s\n  solver time: %.6f s\n",
                solves, iterations, initial_cost, final_cost,
                converged ? "yes" : "no", solve_time_s);
  out += buf;
  if (!termination.empty()) out += "  last termination: " + termination + "\n";
  return out;
}

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!std::isfinite(field_magnitude)) return fail("field_magnitude is not finite");
  if (std::string why; !bin_options.IsValid(&why)) {
    if (error != nullptr) *error = "bin_options: " + why;
    return false;
  }
  if (!(loss_scale >= 0.0) || !std::isfinite(loss_scale)) {
    return fail("loss_scale must be zero (default) or positive");
  }
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (iteration_budget < 1) return fail("iteration_budget must be at least 1");
  if (bootstrap_max_iterations < 1) {
    return fail("bootstrap_max_iterations must be at least 1");
  }
  if (!(min_information_ratio >= 0.0) || !(min_information_ratio < 1.0)) {
    return fail("min_information_ratio must be in [0, 1)");
  }
  if (!(max_start_residual > 0.0)) return fail("max_start_residual must be positive");
  if (!(max_design_std_ratio > 0.0)) return fail("max_design_std_ratio must be positive");
  if (!(max_relative_std > 0.0)) return fail("max_relative_std must be positive");
  if (model == FitModel::kOffsetOnly && !(field_magnitude > 0.0)) {
    return fail("model offset_only needs field_magnitude (M = I: the readings in field units)");
  }
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return fail("tolerances must not be negative");
  }
  if (num_threads < 1) return fail("num_threads must be at least 1");
  if (points_per_block < 1) return fail("points_per_block must be at least 1");
  if (!(min_coverage_ratio >= 0.0)) return fail("min_coverage_ratio must not be negative");
  if (bias_replicates < 2) return fail("bias_replicates must be at least 2");
  if (!(bias_ratio_threshold >= 0.0) || !std::isfinite(bias_ratio_threshold)) {
    return fail("bias_ratio_threshold must be finite and not negative");
  }
  return true;
}

FitResult FitCalibrationToPoints(const std::vector<Eigen::Vector3d>& points,
                                 const std::vector<Eigen::Vector3d>& sigma,
                                 const Calibration& start,
                                 const FitOptions& options) {
  CheckPointArguments(points, sigma, options);
  FitResult r = FitWithFallback(points, sigma, start, options);
  JudgeDesign(points, sigma, options, &r);
  return r;
}

FitResult FitCalibration(const Dataset& data, const FitOptions& options) {
  // The readings are fitted divided by a power of two that brings them near
  // 1 (estimators/common/reading_scale.h); scaled data need none, so this recurses
  // once.
  // A given field is scaled with them (M unchanged, so that the offset-only
  // model's M = I still means readings in the field's units); a given loss
  // scale is in the residuals' units, so those fits run unscaled.
  const bool field_given = options.field_magnitude > 0.0;
  if (const double s = internal::ReadingScale(data);
      s != 1.0 && !(field_given && options.loss_scale > 0.0)) {
    FitOptions scaled = options;
    if (field_given) {
      scaled.field_magnitude = options.field_magnitude / s;
      scaled.initial.offset = options.initial.offset / s;
    } else {
      // The given start as one of the readings divided by s.
      scaled.initial.matrix = options.initial.matrix * s;
      scaled.initial.offset = options.initial.offset / s;
    }
    FitResult r = FitCalibration(internal::ScaleReadings(data, s), scaled);
    internal::UnscaleFitResult(s, field_given, &r);
    return r;
  }
  const bool use_steps = UsesSteps(data, options);
  // Free rotation with steps (static positions) fits the steps, never cells.
  if (!use_steps && UsesCells(data, options)) return FitCells(data, options);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> sigma;
  const std::string weighting =
      PointsOf(data, use_steps, options.step_weighting, &points, &sigma);
  FitResult r = NewResult(options, points.size());
  r.step_weighting = weighting;
  if (std::optional<FitResult> failed = CheckDataSize(data, options, r)) return *failed;

  Calibration start;
  FitStart used = options.start;
  std::vector<std::string> warnings;
  if (std::optional<FitResult> failed =
          ChooseStart(data, points, options, r, &start, &used, &warnings)) {
    return *failed;
  }
  FitOptions o = options;
  o.start = used;
  FitResult out = FitCalibrationToPoints(points, sigma, start, o);
  // A closed-form start that does not describe the data (partial sweeps,
  // outliers) is replaced by the ellipsoid start rather than followed.
  if (out.summary.status == FitStatus::kStartFailed && used == FitStart::kClosedForm &&
      options.start == FitStart::kAuto) {
    warnings.push_back("sine-fit start rejected (" + out.summary.message +
                       "); starting from the ellipsoid fit");
    if (std::optional<FitResult> failed = EllipsoidStart(points, options, r, &start)) {
      failed->warnings = warnings;
      return *failed;
    }
    o.start = FitStart::kEllipsoid;
    out = FitCalibrationToPoints(points, sigma, start, o);
  }
  out.warnings.insert(out.warnings.begin(), warnings.begin(), warnings.end());
  out.step_weighting = weighting;
  return out;
}

}  // namespace magcal
