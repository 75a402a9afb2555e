// The parts the known-angle turntable fit (magcal/turntable_fit.h) shares
// across its files: one sweep as the fit sees it, the parameters of model (1)
// and the outcome of one fit, and the steps one file calls in another: the
// solve (solve.cc), determinacy and standard errors (determinacy.cc), the
// named outcome and the residual diagnosis (diagnosis.cc).
#ifndef MAGCAL_ESTIMATORS_TURNTABLE_PARTS_H_
#define MAGCAL_ESTIMATORS_TURNTABLE_PARTS_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "estimators/common/information.h"
#include "magcal/turntable_fit.h"

namespace magcal::internal {


// One sweep as the fit sees it: its steps with the angles in the fit's
// direction, its sine-fit constants and the weights.
struct TurntableSweep {
  Sweep sweep = Sweep::kNone;
  std::vector<Step> steps;
  SweepConstants constants;
  double mid_deg = 0.0;
  // Per step, the standard error of EstimateStepSigmas (empty when the
  // data have no within-step noise).
  std::vector<Eigen::Vector3d> sigma;
};

// Steps with every angle negated when `reverse`.
std::vector<Step> Directed(std::vector<Step> steps, bool reverse);

// Sweep k with its steps, their sine-fit constants and the middle of its
// angles (no standard errors: the caller sets `sigma`).
TurntableSweep MakeSweep(Sweep k, std::vector<Step> steps);

// The parameters of model (1) in Ceres's layout.
struct TurntableParameters {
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
struct TurntableFitOnce {
  TurntableParameters p;
  TurntableStart start;
  ceres::Solver::Summary ceres;
  bool solved = false;
  double cost = 0.0;
  Eigen::Vector3d residual_rms = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d step_noise = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d ratio = Eigen::Vector3d::Constant(std::nan(""));
  // Per sweep index, each step's mean minus the model's reading.
  std::array<std::vector<Eigen::Vector3d>, 3> step_residuals;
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

// --- solve.cc ---------------------------------------------------------------

// One fit of model (1) from the closed-form start, with the sweeps'
// directions as given; the information and covariance when `covariance`.
TurntableFitOnce Fit(const std::vector<TurntableSweep>& sweeps, double magnitude,
                     const TurntableFitOptions& options, bool covariance);

// --- determinacy.cc ---------------------------------------------------------

// The determinacy tests (TurntableFitOptions::determinacy: the information
// ratio and the relative standard errors) on the information over every free parameter, and
// Cov(W, o, e) with the others marginalized when both pass.
void EvaluateDeterminacy(const std::vector<TurntableSweep>& sweeps, double magnitude,
                         const TurntableFitOptions& options, ceres::Problem* problem,
                         TurntableFitOnce* f);

// Why the known-angle fit is not determined: the ratio, the threshold and
// the parameters that make up the direction the data do not see.
std::string UnobservableMessage(const TurntableFitOnce& f, const TurntableFitOptions& options);

// True when a determinacy test failed (TurntableFitOptions::
// min_information_ratio, max_relative_std).
bool IsUnobservable(const TurntableFitOnce& f, const TurntableFitOptions& options);

// Standard errors: Cov(W, o, e) from the information, the delta method for
// the sensitivities and the misalignment; a warning when the information
// of a determined fit could not be inverted.
void FillStandardErrors(const TurntableFitOnce& f, const TurntableFitOptions& options,
                        bool unobservable, TurntableFitResult* r);

// The design test (TurntableFitOptions::determinacy.max_design_std_ratio): W's largest
// standard error against sigma sqrt(3) / (F sqrt(N)), the N steps' noise
// sigma with the field across the axis (sum f f^T = N F^2 / 3 I, the
// information of each row of W). A fit that passes the other tests but
// whose ratio exceeds the option is kWeak.
void TestDesign(const std::vector<TurntableSweep>& sweeps, double magnitude,
                const TurntableFitOptions& options, TurntableFitResult* r);

// --- diagnosis.cc -----------------------------------------------------------

// The named outcome. Large residuals come first: a model that does not fit
// often also stops Ceres on the iteration limit.
void NameOutcome(const std::vector<TurntableSweep>& sweeps, const TurntableFitOnce& f,
                 double magnitude, const TurntableFitOptions& options, bool unobservable,
                 TurntableFitResult* r);

// Would theta -> -theta fit much better? Reversing one sweep's angles is
// equivalent to reversing all three with the sign of one column of W
// flipped (conjugation by a reflection), so a single fit with all angles
// reversed tests every odd set of reversals; the signs of the diagonal of
// its W then say which sweeps turned the other way (kAnglesReversed).
void CheckReversedAngles(const std::vector<TurntableSweep>& sweeps, const TurntableFitOnce& f,
                         double magnitude, const TurntableFitOptions& options,
                         TurntableFitSummary* sum);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_TURNTABLE_PARTS_H_
