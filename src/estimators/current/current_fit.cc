// The current-interference fit of magcal/current_compensation.h: one
// Levenberg-Marquardt problem in the upper-triangular gauge of the norm fit
// (M's 6 free entries, o, k), its standard errors from the information
// J^T J (estimators/common/information.h).
#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/common/information.h"
#include "estimators/common/solver.h"
#include "estimators/norm_fit/cost.h"
#include "internal/text_format.h"
#include "magcal/current_compensation.h"

namespace magcal {
namespace {

// The 0.999 quantile of chi-square with 3 degrees of freedom.
constexpr double kChiSquare3At999 = 16.266;

// r = |M (b - o - k c)| - F, c the centred current.
class CurrentResidual {
 public:
  CurrentResidual(const Eigen::Vector3d& b, double centred_a, double field)
      : b_(b), c_(centred_a), field_(field) {}

  template <typename T>
  bool operator()(const T* m, const T* o, const T* k, T* residual) const {
    const Eigen::Matrix<T, 3, 3> mm =
        internal::GaugedMatrix(m, Gauge::kUpperTriangular);
    Eigen::Matrix<T, 3, 1> v;
    for (int j = 0; j < 3; ++j) v(j) = T(b_(j)) - o[j] - k[j] * T(c_);
    residual[0] = (mm * v).norm() - T(field_);
    return true;
  }

 private:
  Eigen::Vector3d b_;
  double c_;
  double field_;
};

double Rms(const std::vector<double>& r) {
  double s = 0.0;
  for (double x : r) s += x * x;
  return r.empty() ? 0.0 : std::sqrt(s / static_cast<double>(r.size()));
}

}  // namespace

const char* ToString(CurrentFitStatus status) {
  switch (status) {
    case CurrentFitStatus::kDetermined:
      return "determined";
    case CurrentFitStatus::kTooFewSamples:
      return "too_few_samples";
    case CurrentFitStatus::kUnexcited:
      return "current_unexcited";
    case CurrentFitStatus::kUndetermined:
      return "not_determined";
    case CurrentFitStatus::kNoConvergence:
      break;
  }
  return "no_convergence";
}

std::vector<double> CurrentAtSamples(const std::vector<double>& times,
                                     const std::vector<BatteryReading>& battery,
                                     double max_gap_s) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> out(times.size(), nan);
  if (battery.empty()) return out;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double t = times[i];
    if (!std::isfinite(t)) continue;
    const auto after = std::lower_bound(
        battery.begin(), battery.end(), t,
        [](const BatteryReading& r, double v) { return r.t_s < v; });
    if (after == battery.end()) continue;  // after the last reading
    if (after == battery.begin()) {
      if (after->t_s == t) out[i] = after->current_a;
      continue;  // before the first
    }
    const BatteryReading& a = *(after - 1);
    const BatteryReading& b = *after;
    const double gap = std::min(t - a.t_s, b.t_s - t);
    if (gap > max_gap_s) continue;
    const double span = b.t_s - a.t_s;
    const double w = span > 0.0 ? (t - a.t_s) / span : 0.0;
    out[i] = a.current_a + w * (b.current_a - a.current_a);
  }
  return out;
}

CurrentFitResult FitCurrentInterference(
    const std::vector<Eigen::Vector3d>& readings,
    const std::vector<double>& current_a, const Calibration& start,
    double field, const CurrentFitOptions& options) {
  if (readings.size() != current_a.size()) {
    throw std::invalid_argument(
        "FitCurrentInterference: one current a reading");
  }
  if (!start.matrix.allFinite() ||
      !(std::abs(start.matrix.determinant()) > 0.0)) {
    throw std::invalid_argument(
        "FitCurrentInterference: the start's matrix must be invertible");
  }
  if (!(field > 0.0) || !std::isfinite(field)) {
    throw std::invalid_argument(
        "FitCurrentInterference: the field must be positive");
  }
  CurrentFitResult r;
  std::vector<Eigen::Vector3d> b;
  std::vector<double> c;
  for (std::size_t i = 0; i < readings.size(); ++i) {
    if (std::isfinite(current_a[i]) && readings[i].allFinite()) {
      b.push_back(readings[i]);
      c.push_back(current_a[i]);
    }
  }
  r.samples = b.size();
  if (b.empty()) {
    r.message = internal::Format(
        "no sample has a battery current within %g s of it", options.max_gap_s);
    return r;
  }
  double sum = 0.0;
  r.current_min_a = c.front();
  r.current_max_a = c.front();
  for (double x : c) {
    sum += x;
    r.current_min_a = std::min(r.current_min_a, x);
    r.current_max_a = std::max(r.current_max_a, x);
  }
  r.current_mean_a = sum / static_cast<double>(c.size());
  double ss = 0.0;
  for (double x : c) ss += (x - r.current_mean_a) * (x - r.current_mean_a);
  r.current_std_a = std::sqrt(ss / static_cast<double>(c.size()));

  // The uncompensated spread, from the start.
  r.field = field;
  std::vector<double> resid(b.size());
  for (std::size_t i = 0; i < b.size(); ++i)
    resid[i] = start.Apply(b[i]).norm() - r.field;
  r.norm_rms_without = Rms(resid);
  r.calibration = start;
  r.norm_rms_with = r.norm_rms_without;
  const double cos_inc = std::cos(options.inclination_deg / kRadToDeg);
  r.horizontal_known = std::isfinite(cos_inc);
  const double horizontal = r.field * (r.horizontal_known ? cos_inc : 1.0);

  if (b.size() < std::max<std::size_t>(options.min_samples, 13)) {
    r.status = CurrentFitStatus::kTooFewSamples;
    r.message = std::to_string(b.size()) +
                " samples with a battery current; the current fit takes at "
                "least " +
                std::to_string(std::max<std::size_t>(options.min_samples, 13));
    return r;
  }
  if (!(r.current_std_a >= options.min_current_std_a)) {
    r.status = CurrentFitStatus::kUnexcited;
    r.message = internal::Format(
        "the battery current does not vary (standard deviation %.3g A, below "
        "%.3g A): its field is indistinguishable from the offset; record with "
        "the throttle, and so the current, changing",
        r.current_std_a, options.min_current_std_a);
    return r;
  }

  // The start in the upper-triangular gauge (|M (b - o)| is unchanged by
  // M -> Q M), k = 0.
  Eigen::Matrix3d m0 = start.matrix;
  if (m0.determinant() < 0.0) m0 = -m0;
  double m[6], o[3], k[3] = {0.0, 0.0, 0.0};
  internal::GaugedParameters(ToGauge(m0, Gauge::kUpperTriangular), m);
  for (int j = 0; j < 3; ++j) o[j] = start.offset(j);
  ceres::Problem problem;
  for (std::size_t i = 0; i < b.size(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CurrentResidual, 1, 6, 3, 3>(
            new CurrentResidual(b[i], c[i] - r.current_mean_a, r.field)),
        nullptr, m, o, k);
  }
  ceres::Solver::Options solver = internal::SolverOptionsOf(options.solver);
  solver.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  // The information first: a current that moves with the attitude leaves a
  // flat valley the solver wanders along without converging.
  const internal::Information info =
      internal::EvaluateInformation(&problem, {m, o, k});
  Eigen::MatrixXd cov;
  const bool determined =
      info.evaluated && info.Covariance(options.min_information_ratio, &cov);
  if (determined && (!summary.IsSolutionUsable() ||
                     summary.termination_type == ceres::NO_CONVERGENCE)) {
    r.status = CurrentFitStatus::kNoConvergence;
    r.message = "the current fit did not converge (" + summary.message + ")";
    return r;
  }
  if (!determined) {
    r.status = CurrentFitStatus::kUndetermined;
    r.message = internal::Format(
        "the data do not tell the current's field from the calibration "
        "(information ratio %.3g below %.3g): the current changes with the "
        "attitude, or either changes too little; record turns at several "
        "throttle settings",
        info.ratio, options.min_information_ratio);
    return r;
  }
  const Eigen::Matrix3d mm = internal::GaugedMatrix(m, Gauge::kUpperTriangular);
  const Eigen::Map<const Eigen::Vector3d> ko(k), oo(o);
  for (std::size_t i = 0; i < b.size(); ++i) {
    resid[i] =
        (mm * (b[i] - oo - ko * (c[i] - r.current_mean_a))).norm() - r.field;
  }
  r.norm_rms_with = Rms(resid);
  const double dof = static_cast<double>(b.size()) - 12.0;
  double rss = 0.0;
  for (double x : resid) rss += x * x;
  const double s2 = rss / dof;
  r.covariance = s2 * cov.block<3, 3>(9, 9);
  r.per_amp = ko;
  for (int j = 0; j < 3; ++j)
    r.standard_error(j) = std::sqrt(std::max(0.0, r.covariance(j, j)));
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(r.covariance);
  r.chi_square = ldlt.info() == Eigen::Success
                     ? r.per_amp.dot(ldlt.solve(r.per_amp))
                     : std::numeric_limits<double>::infinity();
  r.significant = r.chi_square > kChiSquare3At999;
  r.calibration.matrix = mm;
  r.calibration.offset = oo - ko * r.current_mean_a;
  // Heading errors at the log's largest departure from the mean current.
  const double departure = std::max(r.current_max_a - r.current_mean_a,
                                    r.current_mean_a - r.current_min_a);
  const double disturbance = (mm * ko).norm() * departure;
  const double sigma =
      std::sqrt(std::max(0.0, (mm * r.covariance * mm.transpose()).trace())) *
      departure;
  r.heading_error_without_deg = std::atan2(disturbance, horizontal) * kRadToDeg;
  r.heading_error_with_deg = std::atan2(sigma, horizontal) * kRadToDeg;
  r.status = CurrentFitStatus::kDetermined;
  return r;
}

std::size_t RemoveCurrentInterference(const Eigen::Vector3d& per_amp,
                                      const std::vector<double>& current_a,
                                      std::vector<Sample>* samples) {
  if (samples->size() != current_a.size()) {
    throw std::invalid_argument(
        "RemoveCurrentInterference: one current a sample");
  }
  std::vector<Sample> kept;
  kept.reserve(samples->size());
  for (std::size_t i = 0; i < samples->size(); ++i) {
    if (!std::isfinite(current_a[i])) continue;
    Sample s = (*samples)[i];
    s.b -= per_amp * current_a[i];
    kept.push_back(s);
  }
  const std::size_t dropped = samples->size() - kept.size();
  *samples = std::move(kept);
  return dropped;
}

}  // namespace magcal
