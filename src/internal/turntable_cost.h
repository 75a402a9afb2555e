// Cost functor of the known-angle turntable fit
// (magcal/turntable_fit.h, model (1); magcal/turntable_model.h): the weighted residual of one
// step.
#ifndef MAGCAL_INTERNAL_TURNTABLE_COST_H_
#define MAGCAL_INTERNAL_TURNTABLE_COST_H_

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "magcal/turntable_model.h"

namespace magcal::internal {

// r = (TurntableReading(W, o, F, e, theta + zero_k, d_k, tau) - mean) / sigma
// per channel, for one step of sweep k at recorded angle theta (radians,
// after any reversal) and tau turns from the sweep's middle. The field
// magnitude F is a constant of the problem (the scale gauge).
//
// Parameter blocks: W (9, row-major), o (3), e (1), zero_k (1), d_k (3).
class TurntableStepCost {
 public:
  TurntableStepCost(int sweep_index, double theta_rad, double turns,
                    const Eigen::Vector3d& mean, const Eigen::Vector3d& sigma,
                    double magnitude)
      : k_(sweep_index),
        theta_rad_(theta_rad),
        turns_(turns),
        mean_(mean),
        inverse_sigma_(sigma.cwiseInverse()),
        magnitude_(magnitude) {}

  template <typename T>
  bool operator()(const T* w, const T* o, const T* elevation, const T* zero,
                  const T* drift, T* residual) const {
    const Eigen::Matrix<T, 3, 1> predicted =
        TurntableReading<T>(k_, w, o, T(magnitude_), elevation[0],
                            T(theta_rad_) + zero[0], drift, T(turns_));
    for (int j = 0; j < 3; ++j) {
      residual[j] = (predicted(j) - mean_(j)) * inverse_sigma_(j);
    }
    return true;
  }

  static ceres::CostFunction* Create(int sweep_index, double theta_rad,
                                     double turns, const Eigen::Vector3d& mean,
                                     const Eigen::Vector3d& sigma,
                                     double magnitude) {
    return new ceres::AutoDiffCostFunction<TurntableStepCost, 3, 9, 3, 1, 1, 3>(
        new TurntableStepCost(sweep_index, theta_rad, turns, mean, sigma,
                              magnitude));
  }

 private:
  int k_;
  double theta_rad_;
  double turns_;
  Eigen::Vector3d mean_;
  Eigen::Vector3d inverse_sigma_;
  double magnitude_;
};

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_TURNTABLE_COST_H_
