// The field that follows the battery's current: a motor's or a power
// cable's, which no static offset calibrates out. The model (docs/MATH.md's
// sensor model with a term that follows the current I):
//   b = W B + o + k I + n,   |B| = F,
// k the change of the reading per ampere (readings' units per A, the
// sensor's axes). FitCurrentInterference estimates k jointly with the
// calibration M = W^-1 (upper-triangular gauge) and o by least squares on
//   r_i = |M (b_i - o - k (I_i - I_mean))| - F
// (the current centred on its mean, so that o and k are not confounded by a
// large mean current; the offset at zero current is o - k I_mean), started
// from a calibration of the same readings without k. The firmwares apply
// the compensation as (PX4 Magnetometer::Correct, CAL_MAG_COMP_TYP 2)
//   B = S ((b + (I / 1000) comp) - offset),  comp = -1000 k  (G/kA),
// and (ArduPilot AP_Compass_Backend::correct_field, COMPASS_MOTCT 2)
//   B = D (b + OFS) + mot I,  mot = -D k  (mG/A).
// A current that does not vary leaves k confounded with o: a named status
// (kUnexcited), not a number.
#ifndef MAGCAL_CURRENT_COMPENSATION_H_
#define MAGCAL_CURRENT_COMPENSATION_H_

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/estimator_options.h"
#include "magcal/flight_log.h"
#include "magcal/sweep_data.h"

namespace magcal {

enum class CurrentFitStatus {
  kDetermined,     // k estimated, with standard errors
  kTooFewSamples,  // fewer than CurrentFitOptions::min_samples with a current
  kUnexcited,      // the current does not vary: k is confounded with o
  kUndetermined,   // the information test fails (the current moves with
                   // the attitude, or too little of either)
  kNoConvergence,  // the solver did not converge
};
const char* ToString(CurrentFitStatus status);  // "determined", ...

struct CurrentFitOptions {
  SolverControl solver;
  // Fewer samples with a known current than this: kTooFewSamples.
  std::size_t min_samples = 30;
  // A current whose standard deviation over the samples is below this (A):
  // kUnexcited. The default is what a current sensor resolves (PX4 and
  // ArduPilot log it to 0.01 A).
  double min_current_std_a = 0.01;
  // The information test of magcal/estimator_options.h.
  double min_information_ratio = 1e-10;
  // The local field's inclination (deg), for the heading error: the
  // horizontal field is F cos(inclination). NaN: not known (F stands in,
  // and the heading error is a lower bound).
  double inclination_deg = std::numeric_limits<double>::quiet_NaN();
  // Samples whose nearer battery reading is further away in time than
  // this (s) have no current (CurrentAtSamples).
  double max_gap_s = 2.0;
};

struct CurrentFitResult {
  CurrentFitStatus status = CurrentFitStatus::kTooFewSamples;
  std::string message;      // why, for any status but kDetermined
  std::size_t samples = 0;  // fitted (with a known current)
  // The current over those samples (A).
  double current_mean_a = 0.0, current_std_a = 0.0;
  double current_min_a = 0.0, current_max_a = 0.0;
  // k (readings' units per A, sensor axes), its standard errors and
  // covariance (unit-weight residuals scaled by their RMS, N - 12 degrees of
  // freedom). Zero unless kDetermined.
  Eigen::Vector3d per_amp = Eigen::Vector3d::Zero();
  Eigen::Vector3d standard_error = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  // k^T C^-1 k: chi-square with 3 degrees of freedom where k = 0;
  // `significant` where it exceeds 16.27 (its 0.999 quantile).
  double chi_square = 0.0;
  bool significant = false;
  // The joint fit's calibration, offset at zero current.
  Calibration calibration;
  double field = 0.0;  // F, the calibrated field's magnitude
  // RMS of |B| - F over the samples (field units): the start's calibration
  // without k, and the joint fit's with it.
  double norm_rms_without = 0.0, norm_rms_with = 0.0;
  // The heading error the current causes, the largest over the samples of
  // atan(|M k (I_i - I_mean)| / H) (deg; the disturbance taken as
  // horizontal and across the field, the worst case), uncompensated
  // (the static offset holds the mean current's part), and compensated,
  // from k's standard error: sqrt(trace(M C M^T)) |I_i - I_mean| in place
  // of |M k (I_i - I_mean)| (1 sigma). H = F cos(inclination), or F where
  // the inclination is not known (horizontal_known false).
  double heading_error_without_deg = 0.0, heading_error_with_deg = 0.0;
  bool horizontal_known = false;
};

// The current at each of `times` (s, the log's clock): linear between the
// two battery readings around it; NaN where the nearer of the two is
// further away than max_gap_s, before the first reading or after the last
// (nothing says what the current did there), or the time is NaN. `battery`
// in time order.
std::vector<double> CurrentAtSamples(const std::vector<double>& times,
                                     const std::vector<BatteryReading>& battery,
                                     double max_gap_s);

// Fits k as said at the top. readings[i] with current_a[i] (NaN: left out);
// `start` calibrates the readings without k onto |B| = `field` (F; e.g. an
// ellipsoid fit of them, EllipsoidFitResult::calibration and
// field_magnitude). Throws std::invalid_argument where the two sizes
// differ, start's matrix is not invertible or the field is not positive.
CurrentFitResult FitCurrentInterference(
    const std::vector<Eigen::Vector3d>& readings,
    const std::vector<double>& current_a, const Calibration& start,
    double field, const CurrentFitOptions& options = {});

// The readings with the interference taken out, b_i - k I_i (the readings
// at zero current); readings whose current is NaN are left out. Returns the
// number left out.
std::size_t RemoveCurrentInterference(const Eigen::Vector3d& per_amp,
                                      const std::vector<double>& current_a,
                                      std::vector<Sample>* samples);

}  // namespace magcal

#endif  // MAGCAL_CURRENT_COMPENSATION_H_
