// The coverage of the sphere of field directions, and what to add.
#include "magcal/sphere_coverage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "magcal/units.h"

namespace magcal {
namespace {

const char* const kAxisNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};

Eigen::Vector3d AxisDirection(int a) {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  d(a / 2) = a % 2 == 0 ? 1.0 : -1.0;
  return d;
}

// The cell of the equal-area grid that unit direction u falls in.
int CellOf(const Eigen::Vector3d& u, const SphereCoverageOptions& options) {
  const int band = std::clamp(static_cast<int>((u.z() + 1.0) / 2.0 * options.bands), 0,
                              options.bands - 1);
  double lon = std::atan2(u.y(), u.x());  // (-pi, pi]
  if (lon < 0) lon += 2.0 * kPi;
  const int sector = std::clamp(static_cast<int>(lon / (2.0 * kPi) * options.sectors), 0,
                                options.sectors - 1);
  return band * options.sectors + sector;
}

// "x" for the sensor axis nearest to unit vector n.
char NearestAxis(const Eigen::Vector3d& n) {
  int j = 0;
  n.cwiseAbs().maxCoeff(&j);
  return static_cast<char>('x' + j);
}

std::vector<std::string> Hints(const SphereCoverage& c, const SphereCoverageOptions& options) {
  std::vector<std::string> hints;
  std::vector<int> missing;
  for (int a = 0; a < 6; ++a) {
    if (c.axis_fraction[a] < options.missing_fraction) missing.push_back(a);
  }
  char buf[512];
  if (!missing.empty()) {
    std::string names;
    for (std::size_t k = 0; k < missing.size(); ++k) {
      names += k == 0 ? "" : (k + 1 == missing.size() ? " and " : ", ");
      names += kAxisNames[missing[k]];
    }
    const bool one = missing.size() == 1;
    std::snprintf(buf, sizeof buf,
                  "no samples with the field along the sensor's %s %s (under %.2g %% of them "
                  "within %g deg): turn the sensor so that %s along the field (north, and down "
                  "in the northern hemisphere)",
                  names.c_str(), one ? "axis" : "axes", 100.0 * options.missing_fraction,
                  options.cap_half_angle_deg,
                  one ? ("its " + names + " axis points").c_str() : "each of them points in turn");
    hints.push_back(buf);
  }
  if (c.plane_spread < options.min_plane_spread) {
    const char axis = NearestAxis(c.plane_normal);
    std::snprintf(buf, sizeof buf,
                  "the field directions lie about one plane (normal (%.2f, %.2f, %.2f), spread "
                  "%.2g of the total): the sensor was turned about its %c axis only; rotate it "
                  "about the other axes too",
                  c.plane_normal.x(), c.plane_normal.y(), c.plane_normal.z(), c.plane_spread,
                  axis);
    hints.push_back(buf);
  }
  return hints;
}

}  // namespace

std::string SphereCoverage::Summary() const {
  std::string s;
  for (const std::string& h : hints) s += (s.empty() ? "" : "; ") + h;
  return s;
}

SphereCoverage AnalyzeSphereCoverage(const std::vector<Eigen::Vector3d>& samples,
                                     const Calibration& calibration,
                                     const SphereCoverageOptions& options) {
  SphereCoverage c;
  c.samples = static_cast<int>(samples.size());
  const double cos_cap = std::cos(options.cap_half_angle_deg * kDegToRad);
  if (samples.empty() || options.bands < 1 || options.sectors < 1 ||
      !calibration.matrix.allFinite() || !calibration.offset.allFinite()) {
    return c;
  }
  c.cell_counts.assign(static_cast<std::size_t>(options.bands * options.sectors), 0);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int in_cap[6] = {0, 0, 0, 0, 0, 0};
  int used = 0;
  for (const Eigen::Vector3d& b : samples) {
    const Eigen::Vector3d v = calibration.Apply(b);
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    const Eigen::Vector3d u = v / norm;
    ++c.cell_counts[static_cast<std::size_t>(CellOf(u, options))];
    for (int a = 0; a < 6; ++a) in_cap[a] += u.dot(AxisDirection(a)) >= cos_cap;
    sum += u;
    outer += u * u.transpose();
    ++used;
  }
  if (used == 0) return c;
  c.analyzed = true;
  const double n = used;
  c.cell_fraction = static_cast<double>(std::count_if(c.cell_counts.begin(), c.cell_counts.end(),
                                                      [](int k) { return k > 0; })) /
                    static_cast<double>(c.cell_counts.size());
  const Eigen::Vector3d mean = sum / n;
  c.mean_resultant = mean.norm();
  if (c.mean_resultant > 0) c.mean_direction = mean / c.mean_resultant;
  for (int a = 0; a < 6; ++a) c.axis_fraction[a] = in_cap[a] / n;
  const Eigen::Matrix3d cov = outer / n - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const double trace = cov.trace();
  c.plane_spread = trace > 0 ? eig.eigenvalues()(0) / trace : 0.0;
  c.plane_normal = eig.eigenvectors().col(0);
  c.hints = Hints(c, options);
  return c;
}

}  // namespace magcal
