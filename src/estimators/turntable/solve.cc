// One fit of model (1) with the sweeps' directions fixed (parts.h, Fit): the
// closed-form start, the weighted least-squares problem, Ceres's solve, the
// robust re-solve, the gauge and the residuals per sweep.
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "estimators/common/robust_loss.h"
#include "estimators/common/solver.h"
#include "estimators/turntable/cost.h"
#include "estimators/turntable/parts.h"
#include "magcal/units.h"

namespace magcal::internal {
namespace {
// Relative floor of the residual weights and of the step noise, times the
// largest sine-fit amplitude: keeps noise-free data finite.
constexpr double kRelativeNoiseFloor = 1e-9;

double WrapPi(double a) { return std::remainder(a, 2.0 * kPi); }

double NoiseFloor(const std::vector<TurntableSweep>& sweeps) {
  double scale = 0.0;
  for (const TurntableSweep& d : sweeps) {
    scale = std::max(scale, d.constants.amplitude.maxCoeff());
    scale = std::max(scale, d.constants.offset.cwiseAbs().maxCoeff());
  }
  return kRelativeNoiseFloor * std::max(scale, 1e-300);
}

// The sweep's step noise: RMS over channels of the sine-fit residual RMS.
double StepNoise(const TurntableSweep& d, double floor) {
  return std::max(std::sqrt(d.constants.residual_rms.squaredNorm() / 3.0),
                  floor);
}

// The standard error used to weight step i of sweep d: EstimateStepSigmas's
// (docs/MATH.md section 2.5) where the data have a within-step noise and it
// is above the floor, else the sweep's sine-fit residual RMS (at least the
// floor).
Eigen::Vector3d StepSigma(const TurntableSweep& d, std::size_t i, double floor) {
  Eigen::Vector3d sigma;
  for (int j = 0; j < 3; ++j) {
    const bool given = i < d.sigma.size() && d.sigma[i](j) > floor;
    sigma(j) = given ? d.sigma[i](j) : std::max(d.constants.residual_rms(j), floor);
  }
  return sigma;
}

// The parameters at the closed-form start: W, o, e and each present sweep's
// angle zero (the drifts start at zero).
void SetStartParameters(const TurntableStart& start,
                        const std::vector<TurntableSweep>& sweeps, TurntableParameters* p) {
  p->SetW(start.w);
  for (int j = 0; j < 3; ++j) p->o[j] = start.offset(j);
  p->elevation = start.elevation_rad;
  for (const TurntableSweep& d : sweeps) {
    p->zero[SweepIndex(d.sweep)] = start.zero_rad(SweepIndex(d.sweep));
  }
}

// The weighted least-squares problem of model (1): one cost function per
// sweep, the exact reduction of its step residuals
// (internal::TurntableSweepCost), or with options.reduce_steps false one
// autodiff block of three residuals per step (internal::TurntableStepCost,
// the reference); the drifts held constant unless fitted. Returns the number
// of step residuals (3 a step) either way.
int AddStepResiduals(const std::vector<TurntableSweep>& sweeps, double magnitude,
                     double floor, const TurntableFitOptions& options,
                     TurntableParameters* p, ceres::Problem* problem,
                     ceres::LossFunction* loss = nullptr) {
  int residual_count = 0;
  for (const TurntableSweep& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    std::vector<double> theta, turns;
    std::vector<Eigen::Vector3d> mean, sigma;
    for (std::size_t i = 0; i < d.steps.size(); ++i) {
      const Step& s = d.steps[i];
      theta.push_back(s.angle_deg * kDegToRad);
      turns.push_back((s.angle_deg - d.mid_deg) / 360.0);
      mean.push_back(s.mean);
      sigma.push_back(StepSigma(d, i, floor));
      residual_count += 3;
    }
    if (options.reduce_steps && loss == nullptr) {
      problem->AddResidualBlock(
          new internal::TurntableSweepCost(k, theta, turns, mean, sigma,
                                           magnitude),
          nullptr, p->w.data(), p->o.data(), &p->elevation, &p->zero[k],
          p->drift[k].data());
    } else {
      for (std::size_t i = 0; i < theta.size(); ++i) {
        problem->AddResidualBlock(
            internal::TurntableStepCost::Create(k, theta[i], turns[i], mean[i],
                                                sigma[i], magnitude),
            loss, p->w.data(), p->o.data(), &p->elevation, &p->zero[k],
            p->drift[k].data());
      }
    }
    if (!options.fit_drift) problem->SetParameterBlockConstant(p->drift[k].data());
  }
  return residual_count;
}

// Ceres's dense Levenberg-Marquardt with the options' stopping rules.
void Solve(const TurntableFitOptions& options, ceres::Problem* problem,
           ceres::Solver::Summary* summary) {
  ceres::Solver::Options solver = SolverOptionsOf(options.solver);
  solver.linear_solver_type = ceres::DENSE_QR;
  ceres::Solve(solver, problem, summary);
}

// The branch and ranges of the gauge (header): trace(W) > 0,
// e in [-90, 90] deg, zeros in (-180, 180] deg.
void PutInGauge(TurntableParameters* p) {
  if (p->W().trace() < 0.0) {
    p->SetW(-p->W());
    p->elevation = -p->elevation;
    for (double& z : p->zero) z += kPi;
  }
  p->elevation = WrapPi(p->elevation);
  if (std::cos(p->elevation) < 0.0) {  // f_p < 0: the same field, turned 180
    p->elevation = WrapPi(kPi - p->elevation);
    for (double& z : p->zero) z += kPi;
  }
  for (double& z : p->zero) z = WrapPi(z);
}

// Each step's residual, and the unweighted residual RMS per sweep against
// the sweep's step noise.
void SweepResiduals(const std::vector<TurntableSweep>& sweeps, double magnitude,
                    double floor, TurntableFitOnce* f) {
  const TurntableParameters& p = f->p;
  for (const TurntableSweep& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    double sum = 0.0;
    std::vector<Eigen::Vector3d>& res =
        f->step_residuals[static_cast<std::size_t>(k)];
    res.clear();
    for (const Step& s : d.steps) {
      const Eigen::Vector3d b = TurntableReading<double>(
          k, p.w.data(), p.o.data(), magnitude, p.elevation,
          s.angle_deg * kDegToRad + p.zero[k], p.drift[k].data(),
          (s.angle_deg - d.mid_deg) / 360.0);
      res.push_back(s.mean - b);
      sum += (b - s.mean).squaredNorm();
    }
    f->residual_rms(k) =
        std::sqrt(sum / (3.0 * static_cast<double>(d.steps.size())));
    f->step_noise(k) = StepNoise(d, floor);
    f->ratio(k) = f->residual_rms(k) / f->step_noise(k);
  }
}

// The problem of a robust re-solve and its loss, which the problem does not
// own; the information is then this problem's.
struct RobustProblem {
  std::unique_ptr<ceres::LossFunction> loss;
  std::optional<ceres::Problem> weighted;
};

// The re-solve with a robust loss: the loss on each step's block, its scale
// from the least-squares residuals (whitened: in the steps' standard errors),
// solved from the least-squares estimate in *f; then the steps the loss
// discounts (weight below 1/2) counted in *f.
void SolveRobustly(const std::vector<TurntableSweep>& sweeps, double magnitude, double floor,
                   const TurntableFitOptions& options, TurntableFitOnce* f,
                   RobustProblem* robust) {
  ceres::Problem::Options owned;
  owned.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem plain(owned);
  TurntableFitOptions per_step = options;
  per_step.reduce_steps = false;
  AddStepResiduals(sweeps, magnitude, floor, per_step, &f->p, &plain);
  std::vector<double> residuals;
  plain.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &residuals, nullptr, nullptr);
  const double sigma_hat = 1.4826 * internal::MedianAbs(residuals);
  f->loss_scale = options.loss_scale > 0.0
                      ? options.loss_scale
                      : internal::LossTuning(options.loss) * std::sqrt(3.0) *
                            (sigma_hat > 0.0 ? sigma_hat : 1.0);
  robust->loss = internal::MakeLoss(options.loss, f->loss_scale);
  robust->weighted.emplace(owned);
  AddStepResiduals(sweeps, magnitude, floor, per_step, &f->p, &*robust->weighted,
                   robust->loss.get());
  Solve(options, &*robust->weighted, &f->ceres);
  f->solved = f->ceres.IsSolutionUsable() &&
              f->ceres.termination_type != ceres::NO_CONVERGENCE;
  f->cost = f->ceres.final_cost;
  plain.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &residuals, nullptr, nullptr);
  for (std::size_t i = 0; i + 2 < residuals.size(); i += 3) {
    const double s2 = residuals[i] * residuals[i] + residuals[i + 1] * residuals[i + 1] +
                      residuals[i + 2] * residuals[i + 2];
    f->discounted += internal::LossWeight(options.loss, f->loss_scale, s2) < 0.5;
  }
}
}  // namespace

std::vector<Step> Directed(std::vector<Step> steps, bool reverse) {
  if (reverse) {
    for (Step& s : steps) s.angle_deg = -s.angle_deg;
  }
  return steps;
}

TurntableSweep MakeSweep(Sweep k, std::vector<Step> steps) {
  TurntableSweep d;
  d.sweep = k;
  d.steps = std::move(steps);
  d.constants = SineFitSweepConstants(k, d.steps);
  double lo = d.steps.front().angle_deg, hi = lo;
  for (const Step& s : d.steps) {
    lo = std::min(lo, s.angle_deg);
    hi = std::max(hi, s.angle_deg);
  }
  d.mid_deg = 0.5 * (lo + hi);
  return d;
}

TurntableFitOnce Fit(const std::vector<TurntableSweep>& sweeps, double magnitude,
                     const TurntableFitOptions& options, bool covariance) {
  TurntableFitOnce f;
  std::vector<SweepConstants> constants;
  for (const TurntableSweep& d : sweeps) constants.push_back(d.constants);
  f.start = ComputeTurntableStart(constants, magnitude);
  if (!f.start.IsSolutionUsable()) return f;
  SetStartParameters(f.start, sweeps, &f.p);

  const double floor = NoiseFloor(sweeps);
  ceres::Problem problem;
  f.residual_count =
      AddStepResiduals(sweeps, magnitude, floor, options, &f.p, &problem);
  const int n_sweeps = static_cast<int>(sweeps.size());
  f.parameter_count = 13 + n_sweeps * (options.fit_drift ? 4 : 1);

  Solve(options, &problem, &f.ceres);
  f.solved = f.ceres.IsSolutionUsable() &&
             f.ceres.termination_type != ceres::NO_CONVERGENCE;
  f.cost = f.ceres.final_cost;
  RobustProblem robust;
  if (options.loss != RobustLoss::kNone && f.solved) {
    SolveRobustly(sweeps, magnitude, floor, options, &f, &robust);
  }
  PutInGauge(&f.p);
  SweepResiduals(sweeps, magnitude, floor, &f);
  if (covariance && f.solved) {
    EvaluateDeterminacy(sweeps, magnitude, options,
                        robust.weighted ? &*robust.weighted : &problem, &f);
  }
  return f;
}
}  // namespace magcal::internal
