// The known-angle turntable fit (magcal/turntable_fit.h), model (1).
#include "magcal/turntable_fit.h"

#include <ceres/ceres.h>

#include "estimators/common/information.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "internal/enum_string.h"
#include "estimators/common/reading_scale.h"
#include "estimators/common/robust_loss.h"
#include "estimators/common/solver_text.h"
#include "estimators/common/gauge_free.h"
#include "estimators/common/step_weights.h"
#include "estimators/turntable/cost.h"
#include "magcal/units.h"

namespace magcal {
namespace {
// Relative floor of the residual weights and of the step noise, times the
// largest sine-fit amplitude: keeps noise-free data finite.
constexpr double kRelativeNoiseFloor = 1e-9;

std::string Fmt(const char* format, double a) {
  char buf[160];
  std::snprintf(buf, sizeof buf, format, a);
  return buf;
}

double WrapPi(double a) { return std::remainder(a, 2.0 * kPi); }

// One sweep as the fit sees it: its steps with the angles in the fit's
// direction, its sine-fit constants and the weights.
struct SweepData {
  Sweep sweep = Sweep::kNone;
  std::vector<Step> steps;
  SweepConstants constants;
  double mid_deg = 0.0;
  // Per step, the standard error of EstimateStepSigmas (empty when the
  // data have no within-step noise).
  std::vector<Eigen::Vector3d> sigma;
};

// Steps with every angle negated when `reverse`.
std::vector<Step> Directed(std::vector<Step> steps, bool reverse) {
  if (reverse) {
    for (Step& s : steps) s.angle_deg = -s.angle_deg;
  }
  return steps;
}

SweepData MakeSweep(Sweep k, std::vector<Step> steps) {
  SweepData d;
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

double NoiseFloor(const std::vector<SweepData>& sweeps) {
  double scale = 0.0;
  for (const SweepData& d : sweeps) {
    scale = std::max(scale, d.constants.amplitude.maxCoeff());
    scale = std::max(scale, d.constants.offset.cwiseAbs().maxCoeff());
  }
  return kRelativeNoiseFloor * std::max(scale, 1e-300);
}

// The sweep's step noise: RMS over channels of the sine-fit residual RMS.
double StepNoise(const SweepData& d, double floor) {
  return std::max(std::sqrt(d.constants.residual_rms.squaredNorm() / 3.0),
                  floor);
}

// The standard error used to weight step i of sweep d: EstimateStepSigmas's
// (docs/MATH.md section 2.5) where the data have a within-step noise and it
// is above the floor, else the sweep's sine-fit residual RMS (at least the
// floor).
Eigen::Vector3d StepSigma(const SweepData& d, std::size_t i, double floor) {
  Eigen::Vector3d sigma;
  for (int j = 0; j < 3; ++j) {
    const bool given = i < d.sigma.size() && d.sigma[i](j) > floor;
    sigma(j) = given ? d.sigma[i](j) : std::max(d.constants.residual_rms(j), floor);
  }
  return sigma;
}

// The parameters of model (1) in Ceres's layout.
struct Parameters {
  std::array<double, 9> w{};  // row-major
  std::array<double, 3> o{};
  double elevation = 0.0;
  std::array<double, 3> zero{};                  // per sweep index
  std::array<std::array<double, 3>, 3> drift{};  // per sweep index

  Eigen::Matrix3d W() const {
    return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        w.data());
  }
  void SetW(const Eigen::Matrix3d& m) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(w.data()) = m;
  }
};

// The outcome of one fit of model (1) with fixed directions.
struct FitOnce {
  Parameters p;
  TurntableStart start;
  ceres::Solver::Summary ceres;
  bool solved = false;
  double cost = 0.0;
  Eigen::Vector3d residual_rms = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d step_noise = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d ratio = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Matrix<double, 13, 13> covariance =
      Eigen::Matrix<double, 13, 13>::Zero();
  bool covariance_ok = false;
  internal::Information information;  // over every free parameter
  std::vector<std::string> parameter_names;  // its columns
  std::vector<int> poorly_determined;  // standard error above its scale
  double worst_relative_std = 0.0;
  int residual_count = 0;
  int parameter_count = 0;
  double loss_scale = 0.0;  // with a robust loss
  int discounted = 0;
};

// --- The steps of the closed-form start (ComputeTurntableStart) --------------

// The sweeps present: their sine-fit constants by axis, their axes in order,
// and each axis's slot i among the unknowns (cos psi_k, sin psi_k) at 2 i.
struct StartSweeps {
  std::array<const SweepConstants*, 3> by_axis = {nullptr, nullptr, nullptr};
  std::vector<int> present;
  std::array<int, 3> slot = {-1, -1, -1};
};

StartSweeps IndexSweeps(const std::vector<SweepConstants>& sweeps) {
  StartSweeps s;
  for (const SweepConstants& c : sweeps) {
    if (c.sweep == Sweep::kNone) continue;
    s.by_axis[SweepIndex(c.sweep)] = &c;
  }
  for (int k = 0; k < 3; ++k) {
    if (s.by_axis[k]) s.present.push_back(k);
  }
  for (int i = 0; i < static_cast<int>(s.present.size()); ++i) {
    s.slot[s.present[i]] = i;
  }
  return s;
}

// Column j of f_p W from sweep k (constants s), as a 3 x 2 map of
// (cos psi_k, sin psi_k): f_p W_p = u c - v s, f_p W_q = -u s - v c.
Eigen::Matrix<double, 3, 2> ColumnMap(const SweepConstants& s, int k, int j) {
  Eigen::Matrix<double, 3, 2> a;
  if (j == (k + 1) % 3) {
    a.col(0) = s.cos_coefficient;
    a.col(1) = -s.sin_coefficient;
  } else {
    a.col(0) = -s.sin_coefficient;
    a.col(1) = -s.cos_coefficient;
  }
  return a;
}

// The homogeneous phase system (header): the two copies of each column of
// f_p W seen in two sweeps, equated; 3 rows per such column.
Eigen::MatrixXd PhaseSystem(const StartSweeps& s) {
  const int n = static_cast<int>(s.present.size());
  std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> rows;
  for (int j = 0; j < 3; ++j) {
    const int k1 = (j + 2) % 3, k2 = (j + 1) % 3;  // j = p of k1, q of k2
    if (s.slot[k1] < 0 || s.slot[k2] < 0) continue;
    Eigen::Matrix<double, 3, Eigen::Dynamic> block =
        Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, 2 * n);
    block.middleCols<2>(2 * s.slot[k1]) = ColumnMap(*s.by_axis[k1], k1, j);
    block.middleCols<2>(2 * s.slot[k2]) = -ColumnMap(*s.by_axis[k2], k2, j);
    rows.push_back(block);
  }
  Eigen::MatrixXd a(3 * rows.size(), 2 * n);
  for (std::size_t i = 0; i < rows.size(); ++i)
    a.middleRows<3>(3 * i) = rows[i];
  return a;
}

// (cos psi_k, sin psi_k) of every sweep: the smallest right singular vector
// of the phase system `a`, each pair scaled to unit length; r's
// phase_residual. False, with r's status and message, when nothing turns or
// a sweep's phase is undetermined.
bool SolvePhases(const StartSweeps& s, const Eigen::MatrixXd& a,
                 TurntableStart* r, Eigen::VectorXd* x) {
  const int n = static_cast<int>(s.present.size());
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv(0) > 0.0)) {
    r->status = TurntableFitStatus::kStartFailed;
    r->message = "the sweeps' sine coefficients are all zero: nothing turns";
    return false;
  }
  r->phase_residual = a.rows() >= a.cols() ? sv(sv.size() - 1) / sv(0) : 0.0;
  *x = svd.matrixV().col(2 * n - 1);
  for (int i = 0; i < n; ++i) {
    const double norm = x->segment<2>(2 * i).norm();
    if (!(norm > 1e-3 / std::sqrt(static_cast<double>(n)))) {
      r->status = TurntableFitStatus::kStartFailed;
      r->message = std::string("the phase of sweep ") + "xyz"[s.present[i]] +
                   " is undetermined (the field along the turntable axis?)";
      return false;
    }
    x->segment<2>(2 * i) /= norm;
  }
  return true;
}

// f_p W, each column averaged over the sweeps in which it turns.
Eigen::Matrix3d ScaledW(const StartSweeps& s, const Eigen::VectorXd& x) {
  Eigen::Matrix3d wp = Eigen::Matrix3d::Zero();
  for (int j = 0; j < 3; ++j) {
    int count = 0;
    for (int k : s.present) {
      if (k == j) continue;
      wp.col(j) += ColumnMap(*s.by_axis[k], k, j) * x.segment<2>(2 * s.slot[k]);
      ++count;
    }
    wp.col(j) /= count;
  }
  return wp;
}

// The split into axial and perpendicular field (header): c_k = o + t
// (f_p W)_k, t = f_a / f_p = tan e, by linear least squares in (o, t); then
// r's offset, elevation and W = (f_p W) / f_p.
void SplitTheField(const StartSweeps& s, const Eigen::Matrix3d& wp,
                   TurntableStart* r) {
  const int n = static_cast<int>(s.present.size());
  Eigen::MatrixXd g(3 * n, 4);
  Eigen::VectorXd c(3 * n);
  for (int i = 0; i < n; ++i) {
    const int k = s.present[i];
    g.block<3, 3>(3 * i, 0).setIdentity();
    g.block<3, 1>(3 * i, 3) = wp.col(k);
    c.segment<3>(3 * i) = s.by_axis[k]->offset;
  }
  const Eigen::Vector4d ot = g.colPivHouseholderQr().solve(c);
  r->offset = ot.head<3>();
  r->elevation_rad = std::atan(ot(3));
  const double f_p = r->field_magnitude * std::cos(r->elevation_rad);
  r->w = wp / f_p;
}

// --- The steps of one fit of model (1) ---------------------------------------

// The parameters at the closed-form start: W, o, e and each present sweep's
// angle zero (the drifts start at zero).
void SetStartParameters(const TurntableStart& start,
                        const std::vector<SweepData>& sweeps, Parameters* p) {
  p->SetW(start.w);
  for (int j = 0; j < 3; ++j) p->o[j] = start.offset(j);
  p->elevation = start.elevation_rad;
  for (const SweepData& d : sweeps) {
    p->zero[SweepIndex(d.sweep)] = start.zero_rad(SweepIndex(d.sweep));
  }
}

// The weighted least-squares problem of model (1): one cost function per
// sweep, the exact reduction of its step residuals
// (internal::TurntableSweepCost), or with options.reduce_steps false one
// autodiff block of three residuals per step (internal::TurntableStepCost,
// the reference); the drifts held constant unless fitted. Returns the number
// of step residuals (3 a step) either way.
int AddStepResiduals(const std::vector<SweepData>& sweeps, double magnitude,
                     double floor, const TurntableFitOptions& options,
                     Parameters* p, ceres::Problem* problem,
                     ceres::LossFunction* loss = nullptr) {
  int residual_count = 0;
  for (const SweepData& d : sweeps) {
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
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = options.gradient_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solve(solver, problem, summary);
}

// The branch and ranges of the gauge (header): trace(W) > 0,
// e in [-90, 90] deg, zeros in (-180, 180] deg.
void PutInGauge(Parameters* p) {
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

// The unweighted residual RMS per sweep against the sweep's step noise.
void SweepResiduals(const std::vector<SweepData>& sweeps, double magnitude,
                    double floor, FitOnce* f) {
  const Parameters& p = f->p;
  for (const SweepData& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    double sum = 0.0;
    for (const Step& s : d.steps) {
      const Eigen::Vector3d b = TurntableReading<double>(
          k, p.w.data(), p.o.data(), magnitude, p.elevation,
          s.angle_deg * kDegToRad + p.zero[k], p.drift[k].data(),
          (s.angle_deg - d.mid_deg) / 360.0);
      sum += (b - s.mean).squaredNorm();
    }
    f->residual_rms(k) =
        std::sqrt(sum / (3.0 * static_cast<double>(d.steps.size())));
    f->step_noise(k) = StepNoise(d, floor);
    f->ratio(k) = f->residual_rms(k) / f->step_noise(k);
  }
}

// The parameter blocks of the information, W, o, e first (the covariance's
// 13 x 13 block is theirs), then the zeros and the drifts; their names in
// *names, one per column.
std::vector<double*> InformationBlocks(const std::vector<SweepData>& sweeps,
                                       bool fit_drift, Parameters* p,
                                       std::vector<std::string>* names) {
  std::vector<double*> blocks = {p->w.data(), p->o.data(), &p->elevation};
  *names = {"W(0,0)",   "W(0,1)",   "W(0,2)",         "W(1,0)", "W(1,1)",
            "W(1,2)",   "W(2,0)",   "W(2,1)",         "W(2,2)", "x offset",
            "y offset", "z offset", "field elevation"};
  for (const SweepData& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    blocks.push_back(&p->zero[k]);
    names->push_back(std::string("angle zero of sweep ") + ToString(d.sweep));
  }
  if (fit_drift) {
    for (const SweepData& d : sweeps) {
      blocks.push_back(p->drift[SweepIndex(d.sweep)].data());
      for (const char* c : {"x", "y", "z"}) {
        names->push_back(std::string("drift of ") + c + " in sweep " +
                         ToString(d.sweep));
      }
    }
  }
  return blocks;
}

// The determinacy tests (TurntableFitOptions::min_information_ratio and
// max_relative_std) on the information over every free parameter, and
// Cov(W, o, e) with the others marginalized when both pass.
void EvaluateDeterminacy(const std::vector<SweepData>& sweeps, double magnitude,
                         const TurntableFitOptions& options,
                         ceres::Problem* problem, FitOnce* f) {
  Parameters& p = f->p;
  const std::vector<double*> blocks =
      InformationBlocks(sweeps, options.fit_drift, &p, &f->parameter_names);
  f->information = internal::EvaluateInformation(problem, blocks);
  Eigen::MatrixXd c;
  if (!f->information.Covariance(options.min_information_ratio, &c)) return;
  f->covariance = c.topLeftCorner<13, 13>();
  // The natural scales, in the order of `blocks`.
  const double w_scale = p.W().norm() / std::sqrt(3.0);
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(c.rows());
  scale.head<9>().setConstant(w_scale);
  scale.segment<3>(9).setConstant(w_scale * magnitude);
  if (options.fit_drift)
    scale.tail(3 * sweeps.size()).setConstant(w_scale * magnitude);
  f->poorly_determined = internal::PoorlyDetermined(
      c, scale, options.max_relative_std, &f->worst_relative_std);
  f->covariance_ok = f->poorly_determined.empty();
}

// One fit of model (1) from the closed-form start, with the sweeps'
// directions as given; the information and covariance when `covariance`.
FitOnce Fit(const std::vector<SweepData>& sweeps, double magnitude,
            const TurntableFitOptions& options, bool covariance) {
  FitOnce f;
  std::vector<SweepConstants> constants;
  for (const SweepData& d : sweeps) constants.push_back(d.constants);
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
  // With a robust loss: the loss on each step's block, its scale from the
  // least-squares residuals (whitened: in the steps' standard errors),
  // solved from the least-squares estimate; the information then the loss's.
  ceres::Problem::Options owned;
  owned.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  std::unique_ptr<ceres::LossFunction> loss;
  std::optional<ceres::Problem> weighted;
  if (options.loss != RobustLoss::kNone && f.solved) {
    ceres::Problem plain(owned);
    TurntableFitOptions per_step = options;
    per_step.reduce_steps = false;
    AddStepResiduals(sweeps, magnitude, floor, per_step, &f.p, &plain);
    std::vector<double> residuals;
    plain.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &residuals, nullptr, nullptr);
    const double sigma_hat = 1.4826 * internal::MedianAbs(residuals);
    f.loss_scale = options.loss_scale > 0.0
                       ? options.loss_scale
                       : internal::LossTuning(options.loss) * std::sqrt(3.0) *
                             (sigma_hat > 0.0 ? sigma_hat : 1.0);
    loss = internal::MakeLoss(options.loss, f.loss_scale);
    weighted.emplace(owned);
    AddStepResiduals(sweeps, magnitude, floor, per_step, &f.p, &*weighted, loss.get());
    Solve(options, &*weighted, &f.ceres);
    f.solved = f.ceres.IsSolutionUsable() &&
               f.ceres.termination_type != ceres::NO_CONVERGENCE;
    f.cost = f.ceres.final_cost;
    plain.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, &residuals, nullptr, nullptr);
    for (std::size_t i = 0; i + 2 < residuals.size(); i += 3) {
      const double s2 = residuals[i] * residuals[i] + residuals[i + 1] * residuals[i + 1] +
                        residuals[i + 2] * residuals[i + 2];
      f.discounted += internal::LossWeight(options.loss, f.loss_scale, s2) < 0.5;
    }
  }
  PutInGauge(&f.p);
  SweepResiduals(sweeps, magnitude, floor, &f);
  if (covariance && f.solved) {
    EvaluateDeterminacy(sweeps, magnitude, options, weighted ? &*weighted : &problem, &f);
  }
  return f;
}

// Why the known-angle fit is not determined: the ratio, the threshold and
// the parameters that make up the direction the data do not see.
std::string UnobservableMessage(const FitOnce& f, const TurntableFitOptions& options) {
  if (!f.poorly_determined.empty()) {
    return internal::UndeterminedMessage(
        f.parameter_names, f.poorly_determined, f.worst_relative_std,
        options.max_relative_std,
        "A sweep whose readings hardly turn (the field near its turntable "
        "axis) determines neither its channels' offsets nor their scale: "
        "tilt the axis away from the field");
  }
  return internal::UndeterminedMessage(
      f.parameter_names, f.information, options.min_information_ratio,
      "A sweep whose readings do not turn (the field along its turntable "
      "axis) determines neither its channels' offsets nor their scale: "
      "tilt the axis away from the field");
}

std::string SweepList(const std::vector<Sweep>& sweeps) {
  std::string s;
  for (std::size_t i = 0; i < sweeps.size(); ++i) {
    if (i > 0) s += (i + 1 == sweeps.size()) ? " and " : ", ";
    s += ToString(sweeps[i]);
  }
  return s;
}

// Sweeps whose residual exceeds the limit, worst first.
std::vector<Sweep> BadSweeps(const FitOnce& f, double limit) {
  std::vector<Sweep> bad;
  for (Sweep k : kAllSweeps) {
    const double r = f.ratio(SweepIndex(k));
    if (std::isfinite(r) && r > limit) bad.push_back(k);
  }
  std::sort(bad.begin(), bad.end(), [&](Sweep a, Sweep b) {
    return f.ratio(SweepIndex(a)) > f.ratio(SweepIndex(b));
  });
  return bad;
}

// The sweeps whose angles are reversed, given a W fitted with all angles
// reversed (`all_reversed`) or as recorded: flipping the sign of column j of
// W toggles the direction of the two sweeps other than j (conjugation of
// R_k by the reflection of axis j), so the signs of diag(W) say which
// reversals give a W with a positive diagonal.
std::vector<Sweep> ReversalsFromSigns(const Eigen::Matrix3d& w,
                                      bool all_reversed) {
  std::array<bool, 3> reversed = {all_reversed, all_reversed, all_reversed};
  for (int j = 0; j < 3; ++j) {
    if (w(j, j) < 0.0) {
      for (int k = 0; k < 3; ++k) {
        if (k != j) reversed[k] = !reversed[k];
      }
    }
  }
  std::vector<Sweep> out;
  for (int k = 0; k < 3; ++k) {
    if (reversed[k]) out.push_back(kAllSweeps[k]);
  }
  return out;
}

// "The sensor axes lie along the fixture axes": every column j of W has its
// largest entry on the diagonal, positive. The physical meaning of a known
// mount; it singles out one of the fits that the symmetries above make
// equally good (column sign flips, and with two sweeps a 90 deg turn of W).
bool AxesAlongFixture(const Eigen::Matrix3d& w) {
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      if (i != j && !(w(j, j) > std::abs(w(i, j)))) return false;
    }
  }
  return true;
}

// RMS residual of sweep d (raw units) under the W, o, e of another fit, the
// sweep's own zero fitted in closed form: with f_p [W_p W_q] S(psi) = [u v]
// (ComputeTurntableStart), (cos psi, sin psi) by linear least squares on the
// six sine coefficients. Drift is not fitted.
double ResidualGiven(const SweepData& d, const Parameters& p,
                     double magnitude) {
  const int k = SweepIndex(d.sweep), pa = (k + 1) % 3, qa = (k + 2) % 3;
  const Eigen::Matrix3d w = p.W();
  const double f_p = magnitude * std::cos(p.elevation);
  // u = f_p (W_p c - W_q s), v = f_p (-W_p s - W_q c).
  Eigen::Matrix<double, 6, 2> a;
  a.topRows<3>() << f_p * w.col(pa), -f_p * w.col(qa);
  a.bottomRows<3>() << -f_p * w.col(qa), -f_p * w.col(pa);
  Eigen::Matrix<double, 6, 1> y;
  y << d.constants.cos_coefficient, d.constants.sin_coefficient;
  const Eigen::Vector2d cs = a.colPivHouseholderQr().solve(y);
  const double zero = std::atan2(cs(1), cs(0));
  const double no_drift[3] = {0.0, 0.0, 0.0};
  double sum = 0.0;
  for (const Step& s : d.steps) {
    const Eigen::Vector3d b = TurntableReading<double>(
        k, p.w.data(), p.o.data(), magnitude, p.elevation,
        s.angle_deg * kDegToRad + zero, no_drift, 0.0);
    sum += (b - s.mean).squaredNorm();
  }
  return std::sqrt(sum / (3.0 * static_cast<double>(d.steps.size())));
}

// --- The steps of FitTurntable
// ------------------------------------------------

// The standard errors of sweep k's steps (in Dataset::StepsOf order) out of
// those of all steps; empty without a within-step noise.
std::vector<Eigen::Vector3d> SigmasOf(const Dataset& data, const StepSigmas& all,
                                      Sweep k) {
  std::vector<Eigen::Vector3d> sigma;
  if (!all.available) return sigma;
  for (std::size_t i = 0; i < data.steps.size(); ++i) {
    if (data.steps[i].sweep == k) sigma.push_back(all.sigma[i]);
  }
  return sigma;
}

// The data's sweeps as the fit sees them, each with its steps' standard
// errors out of `weights`. False, with the status in *sum, when a sweep has
// fewer than 3 steps or fewer than two sweeps are present.
bool CollectSweeps(const Dataset& data, const TurntableFitOptions& options,
                   const StepSigmas& weights, std::vector<SweepData>* sweeps,
                   TurntableFitSummary* sum) {
  for (Sweep k : data.SweepsPresent()) {
    std::vector<Step> steps = data.StepsOf(k);
    if (steps.size() < 3) {
      sum->status = TurntableFitStatus::kTooFewSweeps;
      sum->message = std::string("sweep ") + ToString(k) + " has " +
                     std::to_string(steps.size()) +
                     " steps; at least 3 are needed";
      return false;
    }
    sweeps->push_back(
        MakeSweep(k, Directed(std::move(steps), options.reverse_angles)));
    sweeps->back().sigma = SigmasOf(data, weights, k);
  }
  if (sweeps->size() < 2) {
    sum->status = TurntableFitStatus::kTooFewSweeps;
    sum->message =
        "the known-angle fit needs sweeps about two or three distinct axes";
    return false;
  }
  return true;
}

// Ceres's counts and costs, and the reduced chi-square.
void SummarizeSolve(const FitOnce& f, TurntableFitSummary* sum) {
  sum->ceres_report = internal::ScrubSolverText(f.ceres.BriefReport());
  sum->iterations = static_cast<int>(f.ceres.iterations.size()) - 1;
  sum->initial_cost = f.ceres.initial_cost;
  sum->final_cost = f.ceres.final_cost;
  sum->residual_count = f.residual_count;
  sum->parameter_count = f.parameter_count;
  const int dof = f.residual_count - f.parameter_count;
  sum->reduced_chi_square = dof > 0 ? 2.0 * f.cost / dof : std::nan("");
}

// The estimates: W, o, M = W^-1, the gauge-free parameters, e, the zeros
// and drifts, the residuals and, for det W > 0, the misalignment.
void FillEstimates(const FitOnce& f, const std::vector<SweepData>& sweeps,
                   TurntableFitResult* r) {
  const Parameters& p = f.p;
  r->sensor_matrix = p.W();
  r->offset = Eigen::Vector3d(p.o[0], p.o[1], p.o[2]);
  r->calibration.offset = r->offset;
  const double det = r->sensor_matrix.determinant();
  if (det != 0.0) r->calibration.matrix = r->sensor_matrix.inverse();
  r->gauge_free = GaugeFreeFromSensor(r->sensor_matrix, r->offset);
  r->field_elevation_deg = p.elevation * kRadToDeg;
  for (const SweepData& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    r->angle_zero_deg(k) = p.zero[k] * kRadToDeg;
    r->drift_per_turn.col(k) =
        Eigen::Vector3d(p.drift[k][0], p.drift[k][1], p.drift[k][2]);
  }
  r->residual_rms = f.residual_rms;
  r->step_noise = f.step_noise;
  r->residual_ratio = f.ratio;
  r->loss_scale = f.loss_scale;
  r->discounted = f.discounted;
  if (det > 0.0) {
    r->misalignment_rotation =
        MisalignmentRotation(r->calibration.matrix, &r->upper_triangular);
    r->misalignment_deg = RotationVectorDeg(r->misalignment_rotation);
  } else {
    r->misalignment_deg.setConstant(std::nan(""));
    r->summary.warnings.push_back(
        "det W <= 0: the fitted sensor axes are left-handed (a channel's "
        "sign reversed; with only two sweeps, reversed angles look the "
        "same); no misalignment rotation");
  }
}

// True when a determinacy test failed (TurntableFitOptions::
// min_information_ratio, max_relative_std).
bool IsUnobservable(const FitOnce& f, const TurntableFitOptions& options) {
  return f.information.evaluated &&
         (f.information.ratio < options.min_information_ratio ||
          !f.poorly_determined.empty());
}

// The delta method on W (row-major, the covariance's order, with covariance
// cw): the covariance of the sensitivities and, for det W > 0, of the
// misalignment's rotation vector in degrees (zero rows otherwise).
Eigen::Matrix<double, 6, 6> DerivedCovariance(
    const Eigen::Matrix3d& sensor_matrix, double det,
    const Eigen::Matrix<double, 9, 9>& cw) {
  Eigen::Matrix<double, 9, 1> w_row_major;
  for (int i = 0; i < 9; ++i) w_row_major(i) = sensor_matrix(i / 3, i % 3);
  const Eigen::MatrixXd jac = internal::DeltaJacobian(
      [det](const internal::DeltaVector& x) -> internal::DeltaVector {
        using internal::DeltaScalar;
        const Eigen::Matrix<DeltaScalar, 3, 3> w = internal::RowMajorMatrix(x);
        Eigen::Matrix<DeltaScalar, 3, 1> o;
        for (int j = 0; j < 3; ++j)
          o(j) = DeltaScalar(0.0, Eigen::VectorXd::Zero(9));
        internal::DeltaVector out(6);
        out.head<3>() = internal::GaugeFreeOf<DeltaScalar>(w, o, false)
                            .segment<3>(kSensitivityIndex);
        if (det > 0.0) {
          out.tail<3>() = internal::RotationVectorOf<DeltaScalar>(
                              internal::MisalignmentOf<DeltaScalar>(w)) *
                          DeltaScalar(kRadToDeg);
        } else {
          for (int j = 3; j < 6; ++j)
            out(j) = DeltaScalar(0.0, Eigen::VectorXd::Zero(9));
        }
        return out;
      },
      w_row_major);
  return jac * cw * jac.transpose();
}

// Standard errors: Cov(W, o, e) from the information, the delta method for
// the sensitivities and the misalignment; a warning when the information
// of a determined fit could not be inverted.
void FillStandardErrors(const FitOnce& f, const TurntableFitOptions& options,
                        bool unobservable, TurntableFitResult* r) {
  TurntableFitSummary& sum = r->summary;
  sum.covariance_ok = f.covariance_ok;
  sum.information_ratio = f.information.ratio;
  if (options.compute_covariance && !f.covariance_ok && f.solved &&
      !unobservable) {
    sum.warnings.push_back(
        "the information matrix could not be inverted: no standard errors");
  }
  if (!f.covariance_ok) return;
  const Eigen::Matrix<double, 13, 13>& c = f.covariance;
  for (int j = 0; j < 3; ++j) r->offset_std(j) = std::sqrt(c(9 + j, 9 + j));
  for (int i = 0; i < 9; ++i) {
    r->sensor_matrix_std(i / 3, i % 3) = std::sqrt(c(i, i));
  }
  r->field_elevation_std_deg = std::sqrt(c(12, 12)) * kRadToDeg;
  const double det = r->sensor_matrix.determinant();
  const Eigen::Matrix<double, 6, 6> cd =
      DerivedCovariance(r->sensor_matrix, det, c.topLeftCorner<9, 9>());
  r->sensitivity_std = cd.diagonal().head<3>().cwiseSqrt();
  if (det > 0.0) r->misalignment_std_deg = cd.diagonal().tail<3>().cwiseSqrt();
}

// With three sweeps of which some fit badly: the message naming the one
// sweep without which the other two fit together with the sensor axes along
// the fixture axes (a least-squares fit spreads one bad sweep's misfit over
// all three; two sweeps suffice), or "" when no single sweep is to blame.
// `all_three` describes the residuals of the fit to all three.
std::string OddSweepOut(const std::vector<SweepData>& sweeps, const FitOnce& f,
                        double magnitude, const TurntableFitOptions& options,
                        const std::string& all_three) {
  int culprit = -1, good = 0;
  FitOnce pair_fit;
  for (std::size_t out = 0; out < 3; ++out) {
    std::vector<SweepData> two;
    for (std::size_t i = 0; i < 3; ++i) {
      if (i != out) two.push_back(sweeps[i]);
    }
    FitOnce g = Fit(two, magnitude, options, false);
    if (g.start.IsSolutionUsable() && g.solved &&
        BadSweeps(g, options.max_residual_ratio).empty() &&
        AxesAlongFixture(g.p.W())) {
      ++good;
      culprit = static_cast<int>(out);
      pair_fit = std::move(g);
    }
  }
  if (good != 1) return "";
  const SweepData& d = sweeps[culprit];
  const int k = SweepIndex(d.sweep);
  const double ratio =
      ResidualGiven(d, pair_fit.p, magnitude) / f.step_noise(k);
  std::vector<Sweep> others;
  for (const SweepData& e : sweeps) {
    if (e.sweep != d.sweep) others.push_back(e.sweep);
  }
  return std::string("sweep ") + ToString(d.sweep) + " residual RMS " +
         Fmt("%.3g", ratio) +
         "x the step noise under the model "
         "fitted to sweeps " +
         SweepList(others) +
         ", which fit together: wrong mount or reversed angles? "
         "(All three together: " +
         all_three + ".)";
}

// The message of kLargeResiduals for the sweeps `bad`: each one's residual
// against its step noise, or the one sweep to blame (OddSweepOut).
std::string LargeResidualMessage(const std::vector<SweepData>& sweeps,
                                 const FitOnce& f,
                                 const std::vector<Sweep>& bad,
                                 double magnitude,
                                 const TurntableFitOptions& options) {
  std::string s;
  for (Sweep k : bad) {
    if (!s.empty()) s += "; ";
    s += std::string("sweep ") + ToString(k) + " residual RMS " +
         Fmt("%.3g", f.ratio(SweepIndex(k))) + "x the step noise";
  }
  std::string message = s + ": wrong mount or reversed angles?";
  if (!f.solved) {
    message += " (the solver " +
               internal::SolverOutcome(f.ceres.termination_type, f.ceres.message) + ")";
  }
  if (sweeps.size() == 3) {
    const std::string odd = OddSweepOut(sweeps, f, magnitude, options, s);
    if (!odd.empty()) message = odd;
  }
  return message;
}

// The warnings of a successful fit whose W does not have the sensor axes
// along the fixture axes: negative diagonal entries (reversed sweeps), or
// no diagonal dominance.
void WarnAboutTheAxes(const Eigen::Matrix3d& w, TurntableFitSummary* sum) {
  const std::vector<Sweep> pairs = ReversalsFromSigns(w, false);
  if (!pairs.empty()) {
    sum->warnings.push_back(
        "W has negative diagonal entries: the data fit equally well with "
        "the angles of sweeps " +
        SweepList(pairs) +
        " reversed and a W with a positive diagonal (a sensor turned 180 "
        "deg on the fixture, or channel signs reversed)");
  } else if (!AxesAlongFixture(w)) {
    sum->warnings.push_back(
        "W is not diagonally dominant: the sensor axes do not lie along "
        "the fixture axes (sweeps labelled with the wrong axes, or the "
        "sensor turned on the fixture?)");
  }
}

// The named outcome. Large residuals come first: a model that does not fit
// often also stops Ceres on the iteration limit.
// The design test (TurntableFitOptions::max_design_std_ratio): W's largest
// standard error against sigma sqrt(3) / (F sqrt(N)), the N steps' noise
// sigma with the field across the axis (sum f f^T = N F^2 / 3 I, the
// information of each row of W). A fit that passes the other tests but
// whose ratio exceeds the option is kWeak.
void TestDesign(const std::vector<SweepData>& sweeps, double magnitude,
                const TurntableFitOptions& options, TurntableFitResult* r) {
  TurntableFitSummary& sum = r->summary;
  double noise2 = 0.0;
  int steps = 0;
  for (const SweepData& d : sweeps) {
    noise2 += std::pow(r->step_noise(SweepIndex(d.sweep)), 2);
    steps += static_cast<int>(d.steps.size());
  }
  const double sigma = std::sqrt(noise2 / static_cast<double>(sweeps.size()));
  const double scale = r->sensor_matrix.norm() * magnitude;
  if (!sum.covariance_ok || !(sigma > 1e-10 * scale) || steps == 0) return;
  const double design = sigma * std::sqrt(3.0) / (magnitude * std::sqrt(steps));
  sum.design_std_ratio = r->sensor_matrix_std.maxCoeff() / design;
  if (sum.status != TurntableFitStatus::kSuccess ||
      !(sum.design_std_ratio > options.max_design_std_ratio)) {
    return;
  }
  sum.status = TurntableFitStatus::kWeak;
  sum.message =
      Fmt("weakly determined: W's standard errors reach %.0fx what these steps "
          "would give with the field across the turntable axis",
          sum.design_std_ratio) +
      Fmt(" (above %.0fx is weak)", options.max_design_std_ratio) +
      Fmt("; the field stands %.1f deg out of the plane the table turns in: "
          "turn the axis so that the field lies across it",
          std::abs(r->field_elevation_deg));
}

void NameOutcome(const std::vector<SweepData>& sweeps, const FitOnce& f,
                 double magnitude, const TurntableFitOptions& options,
                 bool unobservable, TurntableFitResult* r) {
  TurntableFitSummary& sum = r->summary;
  const std::vector<Sweep> bad = BadSweeps(f, options.max_residual_ratio);
  if (!bad.empty()) {
    sum.status = TurntableFitStatus::kLargeResiduals;
    sum.message = LargeResidualMessage(sweeps, f, bad, magnitude, options);
  } else if (unobservable) {
    sum.status = TurntableFitStatus::kUnobservable;
    sum.message = UnobservableMessage(f, options);
  } else if (!f.solved) {
    sum.status = TurntableFitStatus::kNoConvergence;
    sum.message = "the solver did not converge: " +
                  internal::SolverOutcome(f.ceres.termination_type, f.ceres.message);
  } else {
    sum.status = TurntableFitStatus::kSuccess;
    sum.message = "ok";
    WarnAboutTheAxes(r->sensor_matrix, &sum);
  }
}

// Would theta -> -theta fit much better? Reversing one sweep's angles is
// equivalent to reversing all three with the sign of one column of W
// flipped (conjugation by a reflection), so a single fit with all angles
// reversed tests every odd set of reversals; the signs of the diagonal of
// its W then say which sweeps turned the other way (kAnglesReversed).
void CheckReversedAngles(const std::vector<SweepData>& sweeps, const FitOnce& f,
                         double magnitude, const TurntableFitOptions& options,
                         TurntableFitSummary* sum) {
  std::vector<SweepData> flipped;
  for (const SweepData& d : sweeps) {
    flipped.push_back(MakeSweep(d.sweep, Directed(d.steps, true)));
    flipped.back().sigma = d.sigma;
  }
  const FitOnce g = Fit(flipped, magnitude, options, false);
  if (!g.start.IsSolutionUsable()) return;
  sum->reversed_cost = g.cost;
  if (!(g.cost < options.reversed_cost_fraction * f.cost &&
        BadSweeps(g, options.max_residual_ratio).empty())) {
    return;
  }
  sum->status = TurntableFitStatus::kAnglesReversed;
  const std::vector<Sweep> reversed = ReversalsFromSigns(g.p.W(), true);
  sum->message +=
      " With the angles reversed (theta -> -theta) the fit's cost is " +
      Fmt("%.3g", f.cost / std::max(g.cost, 1e-300)) + "x lower";
  if (reversed.size() == 3) {
    sum->message +=
        ": the table turns the other way than docs/MATH.md section 2 (rerun "
        "with reverse_angles, or --reverse-angles).";
  } else {
    sum->message += "; with the sensor axes along the fixture axes, sweep " +
                    SweepList(reversed) +
                    " turned the other way: its sensor axis was mounted "
                    "against the turntable axis, or its angles were "
                    "recorded the other way.";
  }
}

}  // namespace

const char* ToString(TurntableFitStatus status) {
  switch (status) {
    case TurntableFitStatus::kNotRun: return "not_run";
    case TurntableFitStatus::kSuccess: return "success";
    case TurntableFitStatus::kNoConvergence: return "no_convergence";
    case TurntableFitStatus::kTooFewSweeps: return "too_few_sweeps";
    case TurntableFitStatus::kStartFailed: return "start_failed";
    case TurntableFitStatus::kLargeResiduals: return "large_residuals";
    case TurntableFitStatus::kAnglesReversed: return "angles_reversed";
    case TurntableFitStatus::kUnobservable: return "unobservable";
    case TurntableFitStatus::kWeak: return "weak";
  }
  return "unknown";
}

bool TurntableFitStatusFromString(const std::string& text,
                                  TurntableFitStatus* status) {
  return internal::EnumFromString(
      text,
      {TurntableFitStatus::kNotRun, TurntableFitStatus::kSuccess,
       TurntableFitStatus::kNoConvergence, TurntableFitStatus::kTooFewSweeps,
       TurntableFitStatus::kStartFailed, TurntableFitStatus::kLargeResiduals,
       TurntableFitStatus::kAnglesReversed, TurntableFitStatus::kUnobservable,
       TurntableFitStatus::kWeak},
      status);
}

bool TurntableFitOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(field_magnitude == field_magnitude))
    return fail("field_magnitude is NaN");
  if (!(max_residual_ratio > 0.0))
    return fail("max_residual_ratio must be > 0");
  if (!(reversed_cost_fraction > 0.0 && reversed_cost_fraction <= 1.0)) {
    return fail("reversed_cost_fraction must be in (0, 1]");
  }
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return fail("tolerances must be >= 0");
  }
  if (!(min_information_ratio >= 0.0) || !(min_information_ratio < 1.0)) {
    return fail("min_information_ratio must be in [0, 1)");
  }
  if (!(max_relative_std > 0.0)) return fail("max_relative_std must be positive");
  if (!(max_design_std_ratio > 0.0)) return fail("max_design_std_ratio must be positive");
  return true;
}

std::string TurntableFitSummary::BriefReport() const {
  std::string s = std::string("Known-angle turntable fit: ") + ToString(status);
  if (status == TurntableFitStatus::kNotRun) return s + ". " + message;
  s += ", " + std::to_string(iterations) + " iterations";
  s += Fmt(", cost %.6g", initial_cost) + Fmt(" -> %.6g", final_cost);
  s += Fmt(", reduced chi-square %.4g", reduced_chi_square);
  if (status != TurntableFitStatus::kSuccess) s += ". " + message;
  return s;
}
TurntableStart ComputeTurntableStart(const std::vector<SweepConstants>& sweeps,
                                     double field_magnitude) {
  TurntableStart r;
  r.status = TurntableFitStatus::kSuccess;
  r.message = "ok";
  r.field_magnitude = field_magnitude > 0.0 ? field_magnitude : 1.0;
  const StartSweeps s = IndexSweeps(sweeps);
  if (s.present.size() < 2) {
    r.status = TurntableFitStatus::kTooFewSweeps;
    r.message =
        "the known-angle start needs sweeps about two or three distinct axes";
    return r;
  }
  Eigen::VectorXd x;
  if (!SolvePhases(s, PhaseSystem(s), &r, &x)) return r;
  Eigen::Matrix3d wp = ScaledW(s, x);
  if (wp.trace() < 0.0) {  // the branch trace(W) > 0 of the header
    x = -x;
    wp = -wp;
  }
  SplitTheField(s, wp, &r);
  for (int i = 0; i < static_cast<int>(s.present.size()); ++i) {
    r.zero_rad(s.present[i]) = std::atan2(x(2 * i + 1), x(2 * i));
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> wsvd(r.w);
  const Eigen::Vector3d ws = wsvd.singularValues();
  if (!(ws(2) > 1e-9 * ws(0))) {
    r.status = TurntableFitStatus::kStartFailed;
    r.message = "the start's sensor matrix is singular";
  }
  return r;
}

TurntableFitResult FitTurntable(const Dataset& data,
                                const TurntableFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) {
    throw std::invalid_argument("FitTurntable: " + why);
  }
  if (data.kind != DataKind::kTurntable) {
    throw std::invalid_argument(
        "FitTurntable: needs turntable data (sweep and angle columns)");
  }
  // The readings are fitted divided by a power of two that brings them near
  // 1 (estimators/common/reading_scale.h); scaled data need none, so this recurses
  // once.
  if (const double s = internal::ReadingScale(data); s != 1.0) {
    TurntableFitResult scaled =
        FitTurntable(internal::ScaleReadings(data, s), options);
    internal::UnscaleTurntableFitResult(s, &scaled);
    return scaled;
  }
  TurntableFitResult r;
  TurntableFitSummary& sum = r.summary;
  const double magnitude =
      options.field_magnitude > 0.0 ? options.field_magnitude : 1.0;
  r.field_magnitude = magnitude;
  const StepSigmas weights = EstimateStepSigmas(data, options.step_weighting);
  r.step_weighting = internal::DescribeStepWeights(weights, "residual_rms");
  r.loss = options.loss;
  std::vector<SweepData> sweeps;
  if (!CollectSweeps(data, options, weights, &sweeps, &sum)) return r;

  const FitOnce f = Fit(sweeps, magnitude, options, options.compute_covariance);
  r.start = f.start;
  if (!f.start.IsSolutionUsable()) {
    sum.status = TurntableFitStatus::kStartFailed;
    sum.message = "closed-form start failed: " + f.start.message;
    return r;
  }
  SummarizeSolve(f, &sum);
  FillEstimates(f, sweeps, &r);
  const bool unobservable = IsUnobservable(f, options);
  FillStandardErrors(f, options, unobservable, &r);
  NameOutcome(sweeps, f, magnitude, options, unobservable, &r);
  TestDesign(sweeps, magnitude, options, &r);
  if (sum.status == TurntableFitStatus::kLargeResiduals &&
      options.check_reversed && sweeps.size() >= 3) {
    CheckReversedAngles(sweeps, f, magnitude, options, &sum);
  }
  return r;
}

}  // namespace magcal
