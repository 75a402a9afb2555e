// Nonlinearity as the deviation from the ideal circle (Hudak et al. 2010,
// Figs 4-6; docs/MATH.md section 6.1), the deviation from the sphere
// |B| = F, harmonic analysis against the known angle (section 6.3), and the
// per-sample noise from the scatter within steps (section 7.1).
// The circle of a sweep: the geometric best circle through the calibrated
// step means of its two turning channels (TurningAxes), centre free, so an
// offset error of the calibration does not count as nonlinearity and a gain
// or non-orthogonality error does; the sphere likewise over all calibrated
// points. The deviation is d_i = |p_i - c| - R; its noise floor (section
// 6.2) is what noise alone makes of max_i |d_i|,
// sigma_r sqrt(1 - k / N) E[max_{i<=N} |Z_i|] (ExpectedMaxAbsNormal).
#ifndef MAGCAL_NONLINEARITY_H_
#define MAGCAL_NONLINEARITY_H_

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"
#include "magcal/warning.h"

namespace magcal {

// E[max_{i=1..n} |Z_i|] for n independent standard normal Z_i:
//   E = integral_0^inf (1 - erf(x / sqrt 2)^n) dx
// (the mean of a non-negative variable is the integral of its survival
// function; P(max |Z| <= x) = (2 Phi(x) - 1)^n = erf(x / sqrt 2)^n),
// evaluated by composite Simpson quadrature on [0, 40] (the integrand is
// below 1e-300 beyond). 0 for n <= 0; sqrt(2 / pi) for n = 1.
double ExpectedMaxAbsNormal(long n);

// Harmonic analysis of one sweep: per raw channel j the least-squares fit
//   b_j(theta) = a_0 + sum_{n=1..3} (a_n cos(n theta) + b_n sin(n theta))
// against the known table angle, amplitude h_n = sqrt(a_n^2 + b_n^2).
// The raw step means are analysed, not the calibrated ones: a linear
// calibration scales a channel (leaving h_n / h_1 unchanged) and a
// non-diagonal M would mix one channel's harmonics into another's.
// For b = y + k2 y^2 + k3 y^3 with y = A cos(theta) (docs/MATH.md section 6):
//   h_2 / h_1 = (k2 A^2 / 2) / A = k2 A / 2,
//   h_3 / h_1 = (k3 A^3 / 4) / (A + 3 k3 A^3 / 4).
struct HarmonicAnalysis {
  bool valid = false;  // false without angles or with < 7 distinct angles
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // a_0, raw units
  Eigen::Vector3d h1 = Eigen::Vector3d::Zero();    // raw units
  Eigen::Vector3d h2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d h3 = Eigen::Vector3d::Zero();
  // h_n / h_1 for the two turning channels; NaN for the axial channel (its
  // h_1 is crosstalk only, so the ratio means nothing).
  Eigen::Vector3d relative_h2 =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d relative_h3 =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // RMS of the fit residual per channel, raw units.
  Eigen::Vector3d residual_rms = Eigen::Vector3d::Zero();
};

// The least-squares fit of harmonics 0..3 of three channels against
// angles (deg); `axial` is the channel along the turning axis (-1: none).
HarmonicAnalysis FitHarmonics(const std::vector<double>& angle_deg,
                              const std::vector<Eigen::Vector3d>& values,
                              int axial = -1);

enum class ShapeFitStatus {
  kNotRun,         // not computed (no points)
  kSuccess,        // converged
  kMaxIterations,  // result usable but the fit stopped early
  kDegenerate,     // too few points, or all on a line (circle) / plane
};
// "not_run", "converged" (kSuccess: the spelling of the JSON contract),
// "max_iterations", "degenerate".
const char* ToString(ShapeFitStatus status);

// The radial deviation from a best circle or sphere, in calibrated units.
struct ShapeDeviation {
  ShapeFitStatus status = ShapeFitStatus::kNotRun;
  int iterations = 0;
  int points = 0;
  // Circle: components p and q are the circle's centre in the plane of the
  // turning channels; the axial component is the mean of the calibrated
  // axial channel. Sphere: the 3-D centre.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0.0;
  double max_deviation = 0.0;          // max_i |d_i|
  double max_deviation_percent = 0.0;  // 100 max |d| / R
  double rms_deviation = 0.0;          // sqrt(mean d_i^2)
  int index_at_max = -1;               // into the points, in data order
  // Table angle of the point at max (NaN without angles; sphere: NaN).
  double angle_deg_at_max = std::numeric_limits<double>::quiet_NaN();
  // Circle: atan2 of the point at max about the centre, (p, q) plane, deg.
  double polar_angle_deg_at_max = std::numeric_limits<double>::quiet_NaN();
  // Sphere: unit vector from the centre to the point at max.
  Eigen::Vector3d direction_at_max = Eigen::Vector3d::Zero();
  // Radial noise of one point (sigma_r above) and the noise floor; NaN when
  // the per-sample noise is unknown.
  double radial_noise = std::numeric_limits<double>::quiet_NaN();
  double noise_floor = std::numeric_limits<double>::quiet_NaN();
  // Circle only: amplitudes of orders n = 1..4 of the least-squares fit
  // d_i = r_0 + sum_n (a_n cos(n phi_i) + b_n sin(n phi_i)) against the
  // polar angle phi_i of the point itself, calibrated units; NaN with fewer
  // than 9 points or angles that do not determine the fit. This needs no
  // table angle. To first order: n = 2 an ellipse (gain or
  // non-orthogonality left by the calibration, or a tilted circle), n = 3 a
  // quadratic term (k2), n = 4 a cubic term (k3: F kappa / 4 with
  // kappa = k3 A^2 equal in both channels); n = 1 is near 0 at the best
  // centre.
  Eigen::Vector4d radial_harmonics =
      Eigen::Vector4d::Constant(std::numeric_limits<double>::quiet_NaN());
  // d_i in data order, for plots.
  std::vector<double> deviations;

  bool IsSolutionUsable() const {
    return status == ShapeFitStatus::kSuccess ||
           status == ShapeFitStatus::kMaxIterations;
  }
};

struct SweepNonlinearity {
  Sweep sweep = Sweep::kNone;
  int p = -1, q = -1;  // the turning channels (TurningAxes)
  bool has_angles = false;
  ShapeDeviation circle;
  HarmonicAnalysis harmonics;  // valid only with angles
  // Standard deviation of the calibrated axial channel over the sweep: a
  // wobbling axis (hand turns) tilts the circle out of the (p, q) plane,
  // which the circle counts as deviation.
  double axial_stddev = 0.0;
};

struct NonlinearityOptions {
  // Per-sample noise of the raw channels (1 sigma, raw units) for the
  // noise floor. NaN (default): the pooled within-step scatter
  // (EstimateStepNoise); NaN floors when that is unavailable too.
  Eigen::Vector3d sample_noise =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // The sphere: fit its centre (default) or keep it at the calibrated
  // origin, as |M (b - o)| = F asserts.
  bool sphere_fit_centre = true;
  // The sphere radius F in calibrated units; <= 0 (default) fits it.
  double field_magnitude = 0.0;
  // Keep ShapeDeviation::deviations (default); false saves memory.
  bool keep_deviations = true;
  // Levenberg-Marquardt of the best circle / sphere.
  int max_iterations = 100;
  double tolerance = 1e-15;

  bool IsValid(std::string* error) const;
};

struct NonlinearityResult {
  std::vector<SweepNonlinearity> sweeps;  // present sweeps, x, y, z order
  ShapeDeviation sphere;
  NoiseEstimate noise;          // pooled from the data
  Eigen::Vector3d noise_used =  // per-sample noise behind the floors
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<Warning> warnings;

  // One line per sweep and the sphere.
  std::string BriefReport() const;
};

// Circles per sweep (turntable steps, or free-rotation samples that carry
// sweep labels), the sphere over all data, harmonics where angles exist.
// Throws std::invalid_argument for invalid options; a fit that cannot be
// made is a ShapeFitStatus, never an exception.
NonlinearityResult AnalyzeNonlinearity(const Dataset& data,
                                       const Calibration& calibration,
                                       const NonlinearityOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_NONLINEARITY_H_
