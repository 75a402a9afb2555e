// The algebraic ellipsoid-specific fit of Li and Griffiths (2004) for
// free-rotation data (docs/MATH.md section 3.1): an estimator of its own and
// the start of the nonlinear fit (magcal/fit.h) when the data have no angles.
// It minimizes |D v|^2 over the quadric's 10 coefficients v subject to
// k J - I^2 = 1 (k = 4): an ellipsoid whenever the problem has a solution,
// exact for ellipsoids whose shortest semi-axis is at least half the longest.
// From the quadric's matrix A and linear part p, o = -A^-1 p and
// M^T M = F^2 A / rho, M then put in the requested gauge (section 4). The fit
// is algebraic, not geometric: it is biased at low signal-to-noise (section
// 5); use it as a start.
#ifndef MAGCAL_ELLIPSOID_FIT_H_
#define MAGCAL_ELLIPSOID_FIT_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"

namespace magcal {

struct EllipsoidFitOptions {
  // The field magnitude F of the calibrated data. Zero or negative: unknown,
  // then F = 1 and calibrated magnitudes are relative to the field.
  double field_magnitude = 0.0;
  // Gauge of the returned M (docs/MATH.md section 4).
  Gauge gauge = Gauge::kUpperTriangular;
  // Turntable data: fit the step means (true) or the raw samples
  // (Dataset::samples, which must then be present). Free-rotation data are
  // always fitted sample by sample.
  bool use_steps = true;
  // Fewer points than this (at least 10: the quadric has 10 coefficients,
  // 9 after scale) is a failure.
  int min_points = 10;
  // Coverage: sqrt(lambda_min / lambda_max) of the scatter matrix of the
  // centred points below this means the points are (nearly) coplanar.
  double min_coverage_ratio = 0.02;
};

enum class EllipsoidFitStatus {
  kNotRun,               // FitEllipsoid was not called
  kSuccess,
  kTooFewPoints,
  kCoplanar,             // points in (nearly) one plane: a single sweep
  kNotPositiveDefinite,  // no ellipsoid: the quadric is not definite
};
const char* ToString(EllipsoidFitStatus status);
bool EllipsoidFitStatusFromString(const std::string& text,
                                  EllipsoidFitStatus* status);

struct EllipsoidFitResult {
  EllipsoidFitStatus status = EllipsoidFitStatus::kNotRun;
  std::string message = "FitEllipsoid was not called.";
  Calibration calibration;  // in the requested gauge, |M (b - o)| = field
  double field_magnitude = 1.0;  // F used for the scale
  bool field_given = false;
  Gauge gauge = Gauge::kUpperTriangular;
  // Quadric coefficients (a, b, c, f, g, h, p, q, r, d) in the units of the
  // normalized points (centred on their mean, divided by their RMS radius).
  Eigen::Matrix<double, 10, 1> coefficients =
      Eigen::Matrix<double, 10, 1>::Zero();
  int points = 0;
  // sqrt(lambda_min / lambda_max) of the centred scatter matrix.
  double coverage_ratio = 0.0;
  // Norm residual |M (b_i - o)| - F over the points, field units.
  double residual_rms = 0.0;
  double residual_max = 0.0;

  bool IsSolutionUsable() const { return status == EllipsoidFitStatus::kSuccess; }
  // One line: status, points, residual.
  std::string BriefReport() const;
};

// Fits the points. Throws std::invalid_argument for non-finite points.
EllipsoidFitResult FitEllipsoid(const std::vector<Eigen::Vector3d>& points,
                                const EllipsoidFitOptions& options = {});
// Fits a dataset: samples of free-rotation data, step means (or samples) of
// turntable data. Throws std::invalid_argument if samples are asked for and
// absent.
EllipsoidFitResult FitEllipsoid(const Dataset& data,
                                const EllipsoidFitOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_ELLIPSOID_FIT_H_
