// A 2-D calibration for a vehicle that turns about one axis only (a car, a
// boat, a rover: level, turning in yaw). Its readings lie on an ellipse in
// a plane, which determines the calibration within that plane and nothing
// across it (docs/MATH.md section 12): the fit finds the plane (the
// smallest principal axis of the readings' scatter, the turning axis n),
// fits in-plane coordinates p = E^T (b - m) (E = [e1 e2], m the readings'
// mean) by least squares on
//   r_i = |A (p_i - c)| - H,   A = [a b; 0 d] (upper triangular, a, d > 0),
// H = F cos(inclination) where F and the inclination are known, else 1
// (relative), and holds the third axis: its sensitivity taken as the
// in-plane one, s = 1 / sqrt(a d), and its offset such that the calibrated
// field's part along n is the local vertical field V = F sin(inclination)
// where known (n taken as pointing down: the sensor axis nearest it
// positive, as a compass is mounted z down; one mounted upside down gets V
// with the wrong sign), else 0. The 3-D form
//   M = P diag(A, 1/s) R^T,  o = m + R (c, q0),  R = [e1 e2 n],
// P the cyclic permutation onto the sensor's axes (e1, e2, n to the axes
// after the nearest one, and the nearest), puts the level field in the
// plane of the other two sensor axes whatever the readings' plane's tilt;
// valid for the attitude recorded (level): a tilt brings the held axis's
// error into the heading. M is not symmetric: a firmware's symmetric form
// (PX4, ArduPilot) drops the rotation P R^T holds with A's, tilting the
// field by the plane's tilt (the export says the level heading error that
// leaves).
#ifndef MAGCAL_PLANAR_FIT_H_
#define MAGCAL_PLANAR_FIT_H_

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/estimator_options.h"

namespace magcal {

enum class PlanarFitStatus {
  kSuccess,
  kTooFewPoints,   // fewer than 8
  kNotPlanar,      // the readings fill a volume: use the 3-D fit
  kNotDetermined,  // too little of a turn (an arc, a line): the ellipse
                   // is not determined
  kNoConvergence,
};
const char* ToString(PlanarFitStatus status);  // "success", ...

struct PlanarFitOptions {
  SolverControl solver;
  // F in the readings' units (0: not known) and the inclination (deg, NaN:
  // not known); both known: H = F cos I and V = F sin I.
  double field_magnitude = 0.0;
  double inclination_deg = std::numeric_limits<double>::quiet_NaN();
  // Flatness sqrt(lambda_min / lambda_max) of the scatter above this: not
  // planar.
  double max_flatness = 0.2;
  double min_information_ratio = 1e-10;
};

struct PlanarFitResult {
  PlanarFitStatus status = PlanarFitStatus::kTooFewPoints;
  std::string message;
  int points = 0;
  double flatness = 0.0;  // sqrt(lambda_min / lambda_max)
  // The turning axis n (unit, sensor axes; its largest component positive)
  // and the sensor axis it is nearest (0, 1, 2), with the angle between
  // them (deg).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  int nearest_axis = 2;
  double axis_tilt_deg = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // m
  Eigen::Matrix<double, 3, 2> basis = Eigen::Matrix<double, 3, 2>::Zero();
  // P: the calibrated field's axes (columns e1, e2, n to sensor axes).
  Eigen::Matrix3d output_axes = Eigen::Matrix3d::Identity();
  // A as (a, b, d) and c, with their standard errors (s^2 (J^T J)^-1, s^2 =
  // RSS / (N - 5)).
  Eigen::Matrix2d matrix2 = Eigen::Matrix2d::Identity();
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 5, 5> covariance = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Vector3d matrix2_std = Eigen::Vector3d::Zero();
  Eigen::Vector2d center_std = Eigen::Vector2d::Zero();
  double horizontal = 1.0;        // H
  bool horizontal_known = false;  // H = F cos I (else relative, 1)
  bool vertical_known = false;    // the held axis's offset from V
  double vertical = 0.0;          // V where known
  Calibration calibration;        // the 3-D form above
  double residual_rms = 0.0;      // of |A (p - c)| - H, field units
  // The level heading error: from the parameters' standard errors, the
  // largest over headings of sqrt(d^T C d), d the heading's gradient less
  // its mean over headings (1 sigma; a constant heading offset, the
  // in-plane rotation no norm determines, left out); and one reading's,
  // atan(rms / H).
  double heading_error_deg = 0.0;
  double heading_noise_deg = 0.0;

  bool IsSolutionUsable() const { return status == PlanarFitStatus::kSuccess; }
};

// Fits the readings (sensor units). Throws std::invalid_argument for
// non-finite readings or options that cannot work (a negative field).
PlanarFitResult FitPlanar(const std::vector<Eigen::Vector3d>& readings,
                          const PlanarFitOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_PLANAR_FIT_H_
