// The fit on real recordings published by others, against their published
// results (../shared/data/README.md).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "magcal/csv.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

std::string SharedData(const std::string& name) {
  return testing::RealDataPath(name);
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

#define SKIP_IF_ABSENT(path)                                                 \
  if (!Exists(path)) {                                                       \
    GTEST_SKIP() << "shared data not found: " << (path)                      \
                 << " (set up ../shared/data, MAGCAL_SHARED_DATA_DIR)";      \
  }

// The least-squares sphere |b - c| = R by Gauss-Newton from the algebraic
// sphere (|b|^2 = 2 c.b + R^2 - |c|^2, linear): PX4's first stage.
void FitSphere(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* c,
               double* radius) {
  const int n = static_cast<int>(points.size());
  Eigen::MatrixXd a(n, 4);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    a.row(i) << 2 * points[i].transpose(), 1.0;
    y(i) = points[i].squaredNorm();
  }
  const Eigen::Vector4d s = a.colPivHouseholderQr().solve(y);
  Eigen::Vector4d p;  // c, R
  p << s.head<3>(), std::sqrt(s(3) + s.head<3>().squaredNorm());
  for (int it = 0; it < 50; ++it) {
    Eigen::MatrixXd j(n, 4);
    Eigen::VectorXd r(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d d = points[i] - p.head<3>();
      r(i) = d.norm() - p(3);
      j.row(i) << -d.transpose() / d.norm(), -1.0;
    }
    const Eigen::Vector4d step = j.colPivHouseholderQr().solve(-r);
    p += step;
    if (step.norm() < 1e-14 * p.norm()) break;
  }
  *c = p.head<3>();
  *radius = p(3);
}

// PX4's ellipsoid stage fits |S (b - o)| = R with S symmetric and R held at
// the sphere stage's radius: so its S is "normalized" to the best sphere,
// and its diagonal (1, 1.06, 0.94) is that of our symmetric-gauge M with
// F = R (M^T M is unique; the symmetric square root makes M unique).
TEST(RealDataFit, Px4MagData1SymmetricGauge) {
  const std::string path = testing::TestDataPath("px4-mag-data1/px4_mag_data1.csv");
  ReadOptions read;
  read.field_columns = {"x_gauss", "y_gauss", "z_gauss"};
  const Dataset data = ReadCsv(path, read);
  ASSERT_EQ(data.samples.size(), 231u);
  std::vector<Eigen::Vector3d> points;
  for (const Sample& s : data.samples) points.push_back(s.b);
  Eigen::Vector3d centre;
  double radius = 0.0;
  FitSphere(points, &centre, &radius);

  FitOptions options;
  options.gauge = Gauge::kSymmetric;
  options.field_magnitude = radius;
  const FitResult r = FitCalibration(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
  const Eigen::Vector3d o = r.calibration.offset;
  const Eigen::Vector3d diag = r.calibration.matrix.diagonal();
  std::printf(
      "[ px4: sphere radius %.4f G; offset %.4f %.4f %.4f; diagonal "
      "%.4f %.4f %.4f; coverage %.3f; residual RMS %.4g G ]\n",
      radius, o(0), o(1), o(2), diag(0), diag(1), diag(2),
      r.design.coverage_ratio, r.points.residual_rms);
  // PX4's test: radius 0.4 +- 0.1, offset and diagonal +- 0.01.
  EXPECT_NEAR(radius, 0.4, 0.1);
  EXPECT_NEAR(o(0), -0.18, 0.01);
  EXPECT_NEAR(o(1), 0.05, 0.01);
  EXPECT_NEAR(o(2), -0.58, 0.01);
  EXPECT_NEAR(diag(0), 1.0, 0.01);
  EXPECT_NEAR(diag(1), 1.06, 0.01);
  EXPECT_NEAR(diag(2), 0.94, 0.01);
  EXPECT_TRUE(testing::EigenNear(r.calibration.matrix,
                                 r.calibration.matrix.transpose(), 1e-15));
}

// Calibrated norm spread std(|B|) / mean(|B|).
double NormSpread(const std::vector<Eigen::Vector3d>& calibrated) {
  double sum = 0.0, sum2 = 0.0;
  for (const Eigen::Vector3d& b : calibrated) {
    sum += b.norm();
    sum2 += b.squaredNorm();
  }
  const double n = static_cast<double>(calibrated.size());
  const double mean = sum / n;
  return std::sqrt(std::max(sum2 / n - mean * mean, 0.0)) / mean;
}

TEST(RealDataFit, Qmc5883lNormSpreadNoWorseThanTheAuthors) {
  const std::string path = SharedData("qmc5883l-tomisuarez2/filtered_raw_data.csv");
  const std::string params = SharedData(
      "qmc5883l-tomisuarez2/paramters_mag_for_filtered_raw_data_commit9590433.csv");
  SKIP_IF_ABSENT(path);
  ReadOptions read;
  read.skip_lines = 2;  // "Fs,50.00", "Initialization time,60"
  read.field_columns = {"mx", "my", "mz"};
  read.skip_rows = 3000;  // the first 60 s at rest
  const Dataset data = ReadCsv(path, read);
  const FitResult r = FitCalibration(data);  // unknown field: F = 1
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
  std::vector<Eigen::Vector3d> ours;
  for (const Sample& s : data.samples) ours.push_back(r.calibration.Apply(s.b));
  const double spread = NormSpread(ours);
  FitOptions huber;
  huber.loss = RobustLoss::kHuber;
  const FitResult rh = FitCalibration(data, huber);
  ASSERT_TRUE(rh.IsSolutionUsable()) << rh.summary.BriefReport();
  std::vector<Eigen::Vector3d> robust;
  for (const Sample& s : data.samples) robust.push_back(rh.calibration.Apply(s.b));
  const double spread_huber = NormSpread(robust);

  // The authors' calibration m_cal = A m_raw + B on the same rows: the
  // recording's folder is there, so its parameter file must be too (a
  // missing file fails the test rather than dropping the comparison).
  double authors = 0.0;
  {
    ASSERT_TRUE(Exists(params)) << "the authors' parameter file is missing: " << params;
    std::ifstream in(params);
    std::vector<double> v;
    double x;
    while (in >> x) v.push_back(x);
    ASSERT_EQ(v.size(), 12u);
    Eigen::Matrix3d a;
    a << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    const Eigen::Vector3d b(v[9], v[10], v[11]);
    std::vector<Eigen::Vector3d> theirs;
    for (const Sample& s : data.samples) theirs.push_back(a * s.b + b);
    authors = NormSpread(theirs);
  }
  std::printf(
      "[ qmc5883l: %zu samples, norm spread %.4f %% (Huber: %.4f %%, "
      "%d discounted; authors' calibration on the same rows: %.4f %%, "
      "published 2.90 %%), %d iterations ]\n",
      data.samples.size(), 100 * spread, 100 * spread_huber,
      rh.points.discounted, 100 * authors, r.summary.iterations);
  // The published 2.90 % is rounded: no worse than 2.905 %, and no worse
  // than the authors' calibration recomputed on the same rows.
  EXPECT_LE(spread, 0.02905);
  EXPECT_GT(authors, 0.0);
  EXPECT_LE(spread, authors * 1.0001);
}

// imu_tk's accelerometer record: `t x y z` text, no header.
struct TimedSample {
  double t;
  Eigen::Vector3d a;
};

std::vector<TimedSample> LoadImuTk(const std::string& path) {
  std::ifstream in(path);
  std::vector<TimedSample> out;
  TimedSample s;
  while (in >> s.t >> s.a(0) >> s.a(1) >> s.a(2)) out.push_back(s);
  return out;
}

// Static intervals by a moving-variance detector (as imu_tk does): the sum
// of the three channels' variances over a centred window of `half` samples
// each side, static where it is below `factor` times its mean over the
// initial rest of `init_s` seconds; runs of at least `min_samples` static
// samples become one step each (mean, stddev, count).
std::vector<Step> StaticIntervals(const std::vector<TimedSample>& d, int half,
                                  double init_s, double factor,
                                  int min_samples) {
  const int n = static_cast<int>(d.size());
  // Prefix sums for O(n) moving variance.
  std::vector<Eigen::Vector3d> s1(n + 1, Eigen::Vector3d::Zero()),
      s2(n + 1, Eigen::Vector3d::Zero());
  for (int i = 0; i < n; ++i) {
    s1[i + 1] = s1[i] + d[i].a;
    s2[i + 1] = s2[i] + d[i].a.cwiseAbs2();
  }
  std::vector<double> var(n, 0.0);
  for (int i = 0; i < n; ++i) {
    const int lo = std::max(0, i - half), hi = std::min(n, i + half + 1);
    const double m = hi - lo;
    const Eigen::Vector3d mean = (s1[hi] - s1[lo]) / m;
    var[i] = ((s2[hi] - s2[lo]) / m - mean.cwiseAbs2()).sum();
  }
  double init = 0.0;
  int init_n = 0;
  for (int i = 0; i < n && d[i].t - d[0].t < init_s; ++i, ++init_n) init += var[i];
  init /= std::max(init_n, 1);
  std::vector<Step> steps;
  int start = -1;
  for (int i = 0; i <= n; ++i) {
    const bool is_static = i < n && var[i] < factor * init;
    if (is_static && start < 0) start = i;
    if (!is_static && start >= 0) {
      if (i - start >= min_samples) {
        StepAccumulator acc;
        for (int k = start; k < i; ++k) acc.Add(Sweep::kNone, 0.0, d[k].a);
        steps.push_back(acc.Finish().front());
      }
      start = -1;
    }
  }
  return steps;
}

TEST(RealDataFit, ImuTkXsensAccelerometer) {
  const std::string path = SharedData("imu_tk-xsens-acc/xsens_acc.mat");
  SKIP_IF_ABSENT(path);
  const std::vector<TimedSample> d = LoadImuTk(path);
  ASSERT_EQ(d.size(), 51175u);
  // 100 Hz: a 1 s window, 50 s initial rest, intervals of at least 1 s.
  const std::vector<Step> steps = StaticIntervals(d, 50, 50.0, 4.0, 100);
  ASSERT_GE(steps.size(), 20u);
  std::vector<Eigen::Vector3d> points, sigma;
  for (const Step& s : steps) {
    points.push_back(s.mean);
    sigma.push_back(s.StandardError());
  }
  constexpr double kG = 9.81744;  // imu_tk's g
  EllipsoidFitOptions eo;
  eo.field_magnitude = kG;
  const EllipsoidFitResult start = FitEllipsoid(points, eo);
  ASSERT_TRUE(start.IsSolutionUsable()) << start.BriefReport();
  FitOptions options;
  options.field_magnitude = kG;
  const FitResult r = FitCalibrationToPoints(points, sigma, start.calibration, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();

  // imu_tk: a = T K (raw - bias), T upper triangular with unit diagonal, K
  // diagonal: T K is our upper-triangular gauge.
  Eigen::Matrix3d t, k;
  t << 1, -0.0033593, -0.00890639, 0, 1, -0.0213341, 0, 0, 1;
  k = Eigen::Vector3d(0.00241278, 0.00242712, 0.00241168).asDiagonal();
  const Calibration ref{t * k, Eigen::Vector3d(33124.2, 33275.2, 32364.4)};
  const Eigen::Matrix3d m = r.calibration.matrix;
  const Eigen::Vector3d o = r.calibration.offset;
  const Eigen::Vector3d scale_rel = m.diagonal().cwiseQuotient(ref.matrix.diagonal()) -
                                    Eigen::Vector3d::Ones();
  const GaugeFreeParameters g = GaugeFree(r.calibration), gr = GaugeFree(ref);
  const Eigen::Vector3d angle_diff_deg =
      (g.nonorthogonality_rad - gr.nonorthogonality_rad) * kRadToDeg;
  // Each calibration applied to the static means: |a| - g.
  double rms_ours = 0.0, rms_ref = 0.0;
  for (const Eigen::Vector3d& b : points) {
    rms_ours += std::pow(r.calibration.Apply(b).norm() - kG, 2);
    rms_ref += std::pow(ref.Apply(b).norm() - kG, 2);
  }
  rms_ours = std::sqrt(rms_ours / points.size());
  rms_ref = std::sqrt(rms_ref / points.size());
  std::printf(
      "[ imu_tk xsens: %zu static intervals; offset diff (ours - imu_tk) "
      "%.2f %.2f %.2f counts (std %.2f %.2f %.2f); scale diff %.3g %.3g %.3g "
      "%%; non-orthogonality diff %.4f %.4f %.4f deg; |a| - g RMS on the "
      "intervals: ours %.4g, imu_tk %.4g m/s^2 ]\n",
      steps.size(), o(0) - ref.offset(0), o(1) - ref.offset(1),
      o(2) - ref.offset(2), r.uncertainty.offset_std(0),
      r.uncertainty.offset_std(1), r.uncertainty.offset_std(2),
      100 * scale_rel(0), 100 * scale_rel(1), 100 * scale_rel(2),
      angle_diff_deg(0), angle_diff_deg(1), angle_diff_deg(2), rms_ours,
      rms_ref);
  // Agreement: offsets within 10 counts (about 0.025 m/s^2, 0.25 % of g),
  // scale factors within 0.1 %, angles within 0.05 deg; and our fit is at
  // least as consistent with |a| = g on these intervals (it minimizes that).
  EXPECT_TRUE(testing::EigenNear(o, ref.offset, 10.0 / 33000.0));
  EXPECT_LT(scale_rel.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(angle_diff_deg.cwiseAbs().maxCoeff(), 0.05);
  EXPECT_LE(rms_ours, rms_ref * 1.0001);
}

}  // namespace
}  // namespace magcal
