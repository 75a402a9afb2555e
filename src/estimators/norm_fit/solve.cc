// The norm fit's problem and its solves: the residual blocks, one Ceres
// solve, the gauge after a solve, the log of the solves on one iteration
// budget, the re-weighting rounds, the robust pass and the solution's tests
// (estimators/norm_fit/parts.h).
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/SVD>
#include <ceres/ceres.h>

#include "estimators/common/gauge_free.h"
#include "estimators/common/information.h"
#include "estimators/common/robust_loss.h"
#include "estimators/common/solver.h"
#include "estimators/common/solver_text.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "magcal/fit.h"

// Why the geometric residual |M (b - o)| - F. The constraint of eq 2 could
// be written algebraically, |M (b - o)|^2 - F^2 = 0, which is a polynomial
// and tempting (Ceres' examples/circle_fit.cc fits a circle that way, by the
// residual r^2 - |p - c|^2), but its noise grows with |M (b - o)|, and on
// partial arcs its minimizer is biased towards smaller ellipsoids (the
// algebraic fits of docs/MATH.md section 5). To first order
// |M (b_i - o)| - F is the distance of the calibrated point from the sphere
// of radius F, with the noise of b_i projected on the sphere's normal;
// divided by that noise's standard deviation it is the residual whose least
// squares is the maximum-likelihood estimate under Gaussian noise. Within
// one solve the weights are held fixed, so the problem is a plain weighted
// least-squares problem; they are then re-evaluated at the solution and the
// problem solved again until they no longer change (Reweight).

namespace magcal::internal {
namespace {

// Re-weighting rounds of weighted fits (see Reweight).
constexpr int kMaxReweightRounds = 10;
constexpr double kReweightTolerance = 1e-10;

// Adds the residual blocks of all points to `problem`. The reduced
// formulation carries a loss inside (re-weighting the points at each
// evaluation, as Ceres' per-point loss does); the others give it to Ceres,
// one point per block.
void AddResiduals(NormProblem& p, double field, Gauge gauge,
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

// One solve; `run_off` (or null) watches the offset.
ceres::Solver::Summary Solve(NormProblem& p, double field, Gauge gauge,
                             const FitOptions& options, RobustLoss loss,
                             double loss_scale, int max_iterations, RunOff* run_off,
                             std::unique_ptr<ceres::Problem>* kept) {
  ceres::Problem::Options problem_options;
  auto problem = std::make_unique<ceres::Problem>(problem_options);
  AddResiduals(p, field, gauge, options, MakeLoss(loss, loss_scale),
               problem.get());
  internal::RestrictToModel(p.model, p.m, problem.get());
  ceres::Solver::Options solver = SolverOptionsOf(options.solver);
  solver.max_num_iterations = max_iterations;  // within the fit's budget
  // The plain formulation as it is usually written; the blocked one has 9
  // columns and many rows, where the normal equations (with Ceres' Jacobi
  // column scaling) are accurate and cheapest; the reduced one has 10 rows.
  solver.linear_solver_type = options.formulation == CostFormulation::kAutoDiff
                                  ? ceres::DENSE_QR
                                  : ceres::DENSE_NORMAL_CHOLESKY;
  // Threads only where there are enough residual blocks to share (the
  // per-point formulations of a large dataset): Ceres starts its thread
  // pool whenever num_threads > 1, and on the reduced problem (one block)
  // or a few hundred points each hand-off between the threads costs more
  // than the evaluation it shares; on a loaded machine, milliseconds of
  // waiting for the scheduler per iteration.
  constexpr int kMinBlocksForThreads = 20000;
  solver.num_threads =
      problem->NumResidualBlocks() >= kMinBlocksForThreads ? options.num_threads : 1;
  if (run_off != nullptr) {
    solver.update_state_every_iteration = true;
    solver.callbacks.push_back(run_off);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem.get(), &summary);
  *kept = std::move(problem);
  return summary;
}

// Puts the solved M back in its gauge (the norm does not see the sign of
// a row, so a triangular diagonal may have turned negative) and reports
// whether M is usable. A smaller model's M is diagonal: a row's sign is
// its diagonal entry's.
bool Regauge(NormProblem& p, Gauge gauge) {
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

// The robust loss's scale from the residuals of the plain fit: 1.4826 MAD
// is a robust estimate of their standard deviation.
double LossScale(const NormProblem& p, double field, const FitOptions& options) {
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
void WeightedResiduals(const NormProblem& p, const Calibration& c,
                       const FitOptions& options, FitResult* r) {
  double chi2 = 0.0;
  for (std::size_t i = 0; i < p.points.size(); ++i) {
    const double ri = p.weights[i] * (c.Apply(p.points[i]).norm() - r->field_magnitude);
    chi2 += ri * ri;
    if (options.loss != RobustLoss::kNone && r->points.loss_scale > 0.0) {
      // Weight rho'(r^2) < 1/2: Huber beyond 2 c, Cauchy beyond c.
      const double a = std::abs(ri) / r->points.loss_scale;
      if ((options.loss == RobustLoss::kHuber && a > 2.0) ||
          (options.loss == RobustLoss::kCauchy && a > 1.0)) {
        ++r->points.discounted;
      }
    }
  }
  const double dof =
      static_cast<double>(p.points.size()) - internal::ModelParameters(p.model);
  r->summary.reduced_chi_square = dof > 0.0 ? chi2 / dof : 0.0;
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

// The re-weighting rounds: the weights come from the calibration they are
// evaluated with, so re-weight at the solution and solve again until they
// stop changing, and the answer does not depend on the start (a fixed point,
// reached in two or three rounds: the weights depend only weakly on M).
void Reweight(const std::vector<Eigen::Vector3d>& points,
              const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
              double field, bool weighted, Solves* solves) {
  NormProblem& p = solves->p;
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

}  // namespace

Eigen::Matrix3d MatrixOf(const NormProblem& p, Gauge gauge) {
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

bool IsUsable(const Calibration& c) {
  if (!c.matrix.allFinite() || !c.offset.allFinite()) return false;
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(c.matrix).singularValues();
  return sv(2) > 1e-12 * sv(0);
}

ceres::CallbackReturnType RunOff::operator()(const ceres::IterationSummary&) {
  if (!((Eigen::Vector3d(o_[0], o_[1], o_[2]) - start_).norm() > limit_)) {
    return ceres::SOLVER_CONTINUE;
  }
  ran_off_ = true;
  return ceres::SOLVER_ABORT;
}

SolveLog SolveLog::NextModel() const {
  SolveLog next = *this;
  next.started = false;
  return next;
}

void SolveLog::Add(const ceres::Solver::Summary& s) {
  if (!started) initial_cost = s.initial_cost;
  started = true;
  iterations += std::max(static_cast<int>(s.iterations.size()) - 1, 0);
  ++solves;
  time_s += s.total_time_in_seconds;
}

void SolveLog::Fill(const ceres::Solver::Summary& last, FitSummary* out) const {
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

void Solves::Run(double field, const FitOptions& options, RobustLoss loss,
                 double loss_scale) {
  const int limit =
      std::min(options.solver.max_iterations, options.iteration_budget - log.iterations);
  s = Solve(p, field, options.gauge, options, loss, loss_scale, limit, run_off.get(),
            &problem);
  log.Add(s);
}

internal::Information Solves::Information() {
  if (p.model == FitModel::kOffsetOnly) {
    return internal::EvaluateInformation(problem.get(), {p.o});
  }
  return internal::EvaluateInformation(problem.get(), {p.m, p.o});
}

NormProblem StartProblem(const std::vector<Eigen::Vector3d>& points,
                         const std::vector<Eigen::Vector3d>& sigma, const Calibration& c0,
                         FitModel model, bool* weighted) {
  NormProblem p;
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

StepOutcome SolveAll(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<Eigen::Vector3d>& sigma,
                     const FitOptions& options, Solves* solves, FitResult* r) {
  solves->Run(r->field_magnitude, options, RobustLoss::kNone, 0.0);
  if (solves->s.IsSolutionUsable() && Regauge(solves->p, options.gauge)) {
    const internal::Information info = solves->Information();
    r->summary.information_ratio = info.ratio;
    if (info.evaluated && info.ratio < options.determinacy.min_information_ratio) {
      solves->log.Fill(solves->s, &r->summary);
      return Refuse(*r, FitStatus::kUnobservable,
                    UnobservableMessage(info, options, r->model));
    }
  }
  Reweight(points, sigma, options, r->field_magnitude, r->points.weighted,
           solves);
  if (options.loss != RobustLoss::kNone && solves->s.IsSolutionUsable() &&
      solves->BudgetLeft(options) && Regauge(solves->p, options.gauge)) {
    r->points.loss_scale = LossScale(solves->p, r->field_magnitude, options);
    solves->Run(r->field_magnitude, options, options.loss,
                r->points.loss_scale);
  }
  solves->log.Fill(solves->s, &r->summary);
  return Proceed();
}

StepOutcome TakeSolution(const std::vector<Eigen::Vector3d>& points,
                         const FitOptions& options, Solves* solves,
                         FitResult* r) {
  if (!Regauge(solves->p, options.gauge)) {
    return Refuse(*r, FitStatus::kNotPositiveDefinite,
                  "the fitted matrix is singular or not finite");
  }
  r->calibration = solves->Current(options.gauge);
  r->gauge_free = GaugeFree(r->calibration);
  NormResiduals(points, r->calibration, r->field_magnitude,
                &r->points.residual_rms, &r->points.residual_max);
  WeightedResiduals(solves->p, r->calibration, options, r);
  if (r->summary.converged) return Proceed();
  if (solves->RanOff()) return Refuse(*r, FitStatus::kNoConvergence, RunOffMessage());
  if (!solves->BudgetLeft(options)) {
    return Refuse(*r, FitStatus::kIterationBudget,
                  "the solver spent its budget of " +
                      std::to_string(options.iteration_budget) +
                      " iterations without converging (" + r->summary.solver_outcome +
                      "): the data determine the calibration poorly");
  }
  return Refuse(*r, FitStatus::kNoConvergence,
                "the solver stopped before converging (" + r->summary.solver_outcome + ")");
}

}  // namespace magcal::internal
