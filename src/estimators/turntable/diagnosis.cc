// The residual diagnosis of the known-angle fit (parts.h): the sweeps that
// fit badly, the one sweep to blame, the axes' warnings, the named outcome
// and the check for reversed angles.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "estimators/common/solver_text.h"
#include "estimators/turntable/parts.h"
#include "magcal/units.h"
#include "internal/text_format.h"

namespace magcal::internal {
namespace {

std::string SweepList(const std::vector<Sweep>& sweeps) {
  std::string s;
  for (std::size_t i = 0; i < sweeps.size(); ++i) {
    if (i > 0) s += (i + 1 == sweeps.size()) ? " and " : ", ";
    s += ToString(sweeps[i]);
  }
  return s;
}

// Sweeps whose residual exceeds the limit, worst first.
std::vector<Sweep> BadSweeps(const TurntableFitOnce& f, double limit) {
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
double ResidualGiven(const TurntableSweep& d, const TurntableParameters& p,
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

// With three sweeps of which some fit badly: the message naming the one
// sweep without which the other two fit together with the sensor axes along
// the fixture axes (a least-squares fit spreads one bad sweep's misfit over
// all three; two sweeps suffice), or "" when no single sweep is to blame.
// `all_three` describes the residuals of the fit to all three.
std::string OddSweepOut(const std::vector<TurntableSweep>& sweeps, const TurntableFitOnce& f,
                        double magnitude, const TurntableFitOptions& options,
                        const std::string& all_three) {
  int culprit = -1, good = 0;
  TurntableFitOnce pair_fit;
  for (std::size_t out = 0; out < 3; ++out) {
    std::vector<TurntableSweep> two;
    for (std::size_t i = 0; i < 3; ++i) {
      if (i != out) two.push_back(sweeps[i]);
    }
    TurntableFitOnce g = Fit(two, magnitude, options, false);
    if (g.start.IsSolutionUsable() && g.solved &&
        BadSweeps(g, options.max_residual_ratio).empty() &&
        AxesAlongFixture(g.p.W())) {
      ++good;
      culprit = static_cast<int>(out);
      pair_fit = std::move(g);
    }
  }
  if (good != 1) return "";
  const TurntableSweep& d = sweeps[culprit];
  const int k = SweepIndex(d.sweep);
  const double ratio =
      ResidualGiven(d, pair_fit.p, magnitude) / f.step_noise(k);
  std::vector<Sweep> others;
  for (const TurntableSweep& e : sweeps) {
    if (e.sweep != d.sweep) others.push_back(e.sweep);
  }
  return std::string("sweep ") + ToString(d.sweep) + " residual RMS " +
         Format("%.3g", ratio) +
         "x the step noise under the model "
         "fitted to sweeps " +
         SweepList(others) +
         ", which fit together: wrong mount or reversed angles? "
         "(All three together: " +
         all_three + ".)";
}

// The message of kLargeResiduals for the sweeps `bad`: each one's residual
// against its step noise, or the one sweep to blame (OddSweepOut).
std::string LargeResidualMessage(const std::vector<TurntableSweep>& sweeps,
                                 const TurntableFitOnce& f,
                                 const std::vector<Sweep>& bad,
                                 double magnitude,
                                 const TurntableFitOptions& options) {
  std::string s;
  for (Sweep k : bad) {
    if (!s.empty()) s += "; ";
    s += std::string("sweep ") + ToString(k) + " residual RMS " +
         Format("%.3g", f.ratio(SweepIndex(k))) + "x the step noise";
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
        {WarningCode::kAxesFlipped,
         "W has negative diagonal entries: the data fit equally well with "
         "the angles of sweeps " +
             SweepList(pairs) +
             " reversed and a W with a positive diagonal (a sensor turned 180 "
             "deg on the fixture, or channel signs reversed)"});
  } else if (!AxesAlongFixture(w)) {
    sum->warnings.push_back(
        {WarningCode::kAxesOffFixture,
         "W is not diagonally dominant: the sensor axes do not lie along "
         "the fixture axes (sweeps labelled with the wrong axes, or the "
         "sensor turned on the fixture?)"});
  }
}

}  // namespace

void NameOutcome(const std::vector<TurntableSweep>& sweeps, const TurntableFitOnce& f,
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

void CheckReversedAngles(const std::vector<TurntableSweep>& sweeps, const TurntableFitOnce& f,
                         double magnitude, const TurntableFitOptions& options,
                         TurntableFitSummary* sum) {
  std::vector<TurntableSweep> flipped;
  for (const TurntableSweep& d : sweeps) {
    flipped.push_back(MakeSweep(d.sweep, Directed(d.steps, true)));
    flipped.back().sigma = d.sigma;
  }
  const TurntableFitOnce g = Fit(flipped, magnitude, options, false);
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
      Format("%.3g", f.cost / std::max(g.cost, 1e-300)) + "x lower";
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

}  // namespace magcal::internal
