// Where on the sphere of field directions a free-rotation recording has
// samples, and what to add where it has none: the view MotionCal users rely
// on, in numbers. The directions are those of the calibrated field
// M (b - o) in the sensor's axes; a region without samples is named by the
// sensor axis that never pointed along the field there, with the motion
// that fills it ("turn the sensor so that its -z axis points along the
// field", "rotate about another axis than z"). Whether the calibration is
// determined is decided by the fit's information (fit.h), not here: these
// are the hints that go with its verdict. docs/MATH.md section 3.4.
#ifndef MAGCAL_SPHERE_COVERAGE_H_
#define MAGCAL_SPHERE_COVERAGE_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"

namespace magcal {

struct SphereCoverageOptions {
  // The equal-area grid: `bands` bands of equal height in u_z (equal area by
  // Archimedes' hat-box theorem), each cut into `sectors` equal sectors of
  // longitude; 8 x 16 = 128 cells of 4 pi / 128 sr (a cap of about 18 deg
  // across).
  int bands = 8;
  int sectors = 16;
  // A sensor axis direction (+x, -x, ..., -z) is missing when the cap of
  // this half-angle around it holds less than missing_fraction of the
  // samples (a cap of 45 deg is 14.6 % of the sphere).
  double cap_half_angle_deg = 45.0;
  double missing_fraction = 0.005;
  // The directions lie about one plane (a rotation about one axis only) when
  // the smallest eigenvalue of their covariance is below this fraction of
  // its trace (a full sphere gives 1/3 each, a ring 0).
  double min_plane_spread = 0.02;
};

struct SphereCoverage {
  bool analyzed = false;  // false without samples or with a singular M
  int samples = 0;
  // Cells of the grid with at least one sample, over all cells.
  double cell_fraction = 0.0;
  // Per cell (band-major, band 0 at u_z = -1), the number of samples: the
  // coverage map's data.
  std::vector<int> cell_counts;
  // |mean of the unit directions|: 0 for a full sphere, 1/2 for a uniformly
  // covered hemisphere, near 1 for a small cap ("one-sided").
  double mean_resultant = 0.0;
  Eigen::Vector3d mean_direction = Eigen::Vector3d::Zero();  // unit
  // The fraction of samples within the cap around +x, -x, +y, -y, +z, -z.
  double axis_fraction[6] = {0, 0, 0, 0, 0, 0};
  // The smallest eigenvalue of the directions' covariance over its trace,
  // and its eigenvector (the axis of the one rotation, when small).
  double plane_spread = 0.0;
  Eigen::Vector3d plane_normal = Eigen::Vector3d::Zero();
  // One line each: what is missing and what to do, e.g. "no samples with
  // the sensor's -z axis along the field (the field toward -z: turn the
  // sensor upside down)". Empty when nothing is missing.
  std::vector<std::string> hints;
  // The hints in one sentence ("" when there are none).
  std::string Summary() const;
};

// The coverage of `samples` (raw readings) under `calibration`.
SphereCoverage AnalyzeSphereCoverage(const std::vector<Eigen::Vector3d>& samples,
                                     const Calibration& calibration,
                                     const SphereCoverageOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_SPHERE_COVERAGE_H_
