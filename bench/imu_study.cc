// The joint magnetometer-accelerometer fit's accuracy study (issue 30):
// Monte Carlo of FitImu over noise seeds on five designs, next to the
// Cramer-Rao bound of the same design (crlb.h, ImuCramerRaoBound). Per
// design: the RMSE of the magnetometer-to-accelerometer rotation (each
// rotation-vector component) and of the dip over the bound, the share of
// rotation components within 3 of their own standard error, the heading
// error of a level vehicle (Monte Carlo, predicted by each fit's
// covariance, and the bound's), and with pointing groups the laser's error.
//
//   magcal_imu_study [--seeds 200] [--out DIR] [--quick]
//
// Writes DIR/imu_study.csv and DIR/imu_study.md (the table of
// bench/README.md).
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "imu_test_util.h"
#include "magcal/crlb.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"

namespace {

using magcal::kDegToRad;
using magcal::kRadToDeg;

// The SAP-like pair of the joint fit's tests (tests/imu_test_util.h):
// non-diagonal, non-round, a 2 deg rotation about a non-principal axis.
using Truth = magcal::testing::ImuTestTruth;
using magcal::testing::SapLike;

struct Design {
  std::string name, what;
  std::vector<Eigen::Matrix3d> attitudes;  // world to body
  std::vector<std::vector<std::size_t>> groups;
  Eigen::Vector3d laser = Eigen::Vector3d::Zero();
  // Per pose, its sample count (ImuPose::weight; its noise the per-sample
  // noise over sqrt(w)); empty: every pose one sample of the study's noise.
  std::vector<double> weights;
};

Eigen::Matrix3d RandomRotation(std::mt19937_64* rng) {
  std::normal_distribution<double> z(0.0, 1.0);
  return Eigen::Quaterniond(z(*rng), z(*rng), z(*rng), z(*rng))
      .normalized()
      .toRotationMatrix();
}

Design Uniform(int n) {
  Design d;
  d.name = "uniform" + std::to_string(n);
  d.what = std::to_string(n) + " poses uniform over the rotations";
  std::mt19937_64 rng(7);
  for (int i = 0; i < n; ++i) d.attitudes.push_back(RandomRotation(&rng));
  return d;
}

// A hand-held test's still intervals: 24 poses uniform over the rotations,
// each the mean of 60 to 400 samples (uniform, seeded), fitted weighted by
// its count. Per sample the noise is 10 times the study's, so that a pose
// of 100 samples has the study's noise.
Design HandHeld() {
  Design d;
  d.name = "handheld24";
  d.what = "24 still intervals of 60-400 samples, weighted by their counts";
  std::mt19937_64 rng(13);
  std::uniform_int_distribution<int> count(60, 400);
  for (int i = 0; i < 24; ++i) {
    d.attitudes.push_back(RandomRotation(&rng));
    d.weights.push_back(static_cast<double>(count(rng)));
  }
  return d;
}

// The paper's test with its accelerometer: the sensor turned about its x, y
// and z axes in turn on a table whose axis is horizontal at `azimuth_deg`
// east of north (the paper's is east-west: 90), 5 deg steps (3 x 72 poses;
// the paper's 1 deg would be 1080, above the fit's 500).
Design Turntable(double azimuth_deg) {
  Design d;
  const int az = static_cast<int>(azimuth_deg);
  d.name = "turntable_az" + std::to_string(az);
  d.what = "3 sweeps about x, y, z, table axis horizontal at azimuth " +
           std::to_string(az) + " deg, 5 deg steps";
  // World: x north, y west.
  const Eigen::Vector3d axis(std::cos(azimuth_deg * kDegToRad),
                             -std::sin(azimuth_deg * kDegToRad), 0.0);
  for (int k = 0; k < 3; ++k) {
    // Body to world at angle 0: body axis k along the table axis.
    const Eigen::Matrix3d mount =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::Unit(k), axis)
            .toRotationMatrix();
    for (int step = 0; step < 72; ++step) {
      const Eigen::Matrix3d body_to_world =
          Eigen::AngleAxisd(5.0 * step * kDegToRad, axis).toRotationMatrix() *
          mount;
      d.attitudes.push_back(body_to_world.transpose());
    }
  }
  return d;
}

// A survey instrument's calibration (the SAP5's): 8 poses spread over the
// sphere, then two rolls of 8 shots pointing the laser (0.7 deg off +y) at
// a target, 45 deg a shot.
Design Survey(bool pointed) {
  Design d;
  d.name = pointed ? "survey" : "survey_free";
  d.what = pointed ? "8 spread + 2 rolls of 8 about the laser, rolls held"
                   : "the same shots, the rolls not held (free fit)";
  d.laser =
      (Eigen::AngleAxisd(0.7 * kDegToRad, Eigen::Vector3d(0.6, 0.0, 0.8)) *
       Eigen::Vector3d::UnitY())
          .normalized();
  std::mt19937_64 rng(11);
  for (int i = 0; i < 8; ++i) d.attitudes.push_back(RandomRotation(&rng));
  const std::vector<std::vector<std::size_t>> groups =
      magcal::testing::AppendRolls(d.laser, &d.attitudes);
  if (pointed) d.groups = groups;
  return d;
}

// The readings of a level vehicle at heading psi (deg) under the truth.
void LevelReadings(const Truth& t, double psi_deg, Eigen::Vector3d* a,
                   Eigen::Vector3d* b) {
  // Body x at heading psi east of north: world (cos psi, -sin psi, 0).
  const Eigen::Matrix3d body_to_world =
      Eigen::AngleAxisd(-psi_deg * kDegToRad, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  const Eigen::Matrix3d r = body_to_world.transpose();
  const double dip = t.dip_deg * kDegToRad;
  *a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa;
  *b = t.Wm() * (r * (t.field *
                      Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
       t.om;
}

struct Row {
  std::string name, what;
  std::size_t poses = 0;
  int seeds = 0, failed = 0;
  double rotation_ratio[3] = {0, 0, 0}, dip_ratio = 0, pooled = 0;
  double within3 = 0;  // share of rotation components within 3 SE
  double heading_mc = 0, heading_predicted = 0, heading_bound = 0;
  double bound_rotation = 0, bound_dip = 0;
  double laser_rmse = NAN, laser_bound = NAN;
  double ms_per_fit = 0;
};

Row Run(const Truth& t, const Design& d, int seeds, double sa, double sm) {
  Row row;
  row.name = d.name;
  row.what = d.what;
  row.poses = d.attitudes.size();
  row.seeds = seeds;
  magcal::ImuTruth truth = magcal::testing::BoundTruth(t, d.attitudes);
  truth.pointing_groups = d.groups;
  truth.pointing_axis = d.laser;
  truth.weights = d.weights;
  // With weights, sa and sm are per sample: a pose's noise over sqrt(w).
  const magcal::ImuBound bound = magcal::ImuCramerRaoBound(truth, sa, sm);
  const Eigen::Vector3d truth_deg = magcal::RotationVectorDeg(t.rotation);
  std::mt19937_64 rng(2026);
  std::normal_distribution<double> z(0.0, 1.0);
  const double dip = t.dip_deg * kDegToRad;
  Eigen::Vector4d sq = Eigen::Vector4d::Zero();
  double within = 0.0, heading_sq = 0.0, predicted_sq = 0.0, laser_sq = 0.0;
  int headings = 0, used = 0;
  double seconds = 0.0;
  for (int seed = 0; seed < seeds; ++seed) {
    std::vector<magcal::ImuPose> poses;
    for (std::size_t i = 0; i < d.attitudes.size(); ++i) {
      const Eigen::Matrix3d& r = d.attitudes[i];
      magcal::ImuPose p;
      p.weight = d.weights.empty() ? 1.0 : d.weights[i];
      const double s = 1.0 / std::sqrt(p.weight);
      p.a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa +
            s * sa * Eigen::Vector3d(z(rng), z(rng), z(rng));
      p.b = t.Wm() * (r * (t.field * Eigen::Vector3d(std::cos(dip), 0.0,
                                                     -std::sin(dip)))) +
            t.om + s * sm * Eigen::Vector3d(z(rng), z(rng), z(rng));
      poses.push_back(p);
    }
    magcal::ImuFitOptions o;
    o.field_magnitude = t.field;
    o.gravity = t.gravity;
    o.pointing_groups = d.groups;
    o.pointing_axis = Eigen::Vector3d::UnitY();
    const auto start = std::chrono::steady_clock::now();
    const magcal::ImuFitResult r = magcal::FitImu(poses, o);
    seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    if (!r.IsSolutionUsable()) {
      ++row.failed;
      continue;
    }
    ++used;
    const Eigen::Vector3d e = r.alignment_deg - truth_deg;
    for (int j = 0; j < 3; ++j) {
      sq(j) += e(j) * e(j);
      within += std::abs(e(j)) <= 3.0 * r.alignment_std_deg(j) ? 1.0 : 0.0;
    }
    sq(3) += (r.dip_deg - t.dip_deg) * (r.dip_deg - t.dip_deg);
    predicted_sq += r.heading_error_rms_deg * r.heading_error_rms_deg;
    for (int psi = 0; psi < 360; psi += 5) {
      Eigen::Vector3d a, b;
      LevelReadings(t, psi, &a, &b);
      double h =
          magcal::HeadingDeg(r.accelerometer, r.magnetometer, a, b) - psi;
      h -= 360.0 * std::round(h / 360.0);
      heading_sq += h * h;
      ++headings;
    }
    if (!d.groups.empty()) {
      const double angle =
          std::acos(std::min(1.0, r.pointing_axis.dot(d.laser))) * kRadToDeg;
      laser_sq += angle * angle;
    }
  }
  const Eigen::Vector4d b(bound.alignment_std_deg(0),
                          bound.alignment_std_deg(1),
                          bound.alignment_std_deg(2), bound.dip_std_deg);
  const Eigen::Vector4d ratio = (sq / used).cwiseSqrt().cwiseQuotient(b);
  for (int j = 0; j < 3; ++j) row.rotation_ratio[j] = ratio(j);
  row.dip_ratio = ratio(3);
  row.pooled = std::sqrt(ratio.squaredNorm() / 4.0);
  row.within3 = within / (3.0 * used);
  row.heading_mc = std::sqrt(heading_sq / headings);
  row.heading_predicted = std::sqrt(predicted_sq / used);
  row.heading_bound = bound.heading_error_rms_deg;
  row.bound_rotation = bound.alignment_std_deg.norm();
  row.bound_dip = bound.dip_std_deg;
  if (!d.groups.empty()) {
    row.laser_rmse = std::sqrt(laser_sq / used);
    row.laser_bound = bound.pointing_axis_std_deg;
  }
  row.ms_per_fit = 1e3 * seconds / seeds;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The joint magnetometer-accelerometer fit against its bound"};
  int seeds = 200;
  std::string out = ".";
  bool quick = false;
  app.add_option("--seeds", seeds, "Noise seeds per design (default 200)")
      ->check(CLI::PositiveNumber);
  app.add_option("--out", out, "Output folder (default .)");
  app.add_flag("--quick", quick, "10 seeds (ctest)");
  CLI11_PARSE(app, argc, argv);
  if (quick) seeds = 10;
  const double sa = 0.001, sm = 0.05;  // 1 mg, 0.05 uT: the SAP5's class
  const Truth t = SapLike();
  std::vector<Design> designs = {Uniform(24),     Uniform(50),     Uniform(100),
                                 Turntable(90.0), Turntable(45.0), Survey(true),
                                 Survey(false),   HandHeld()};
  std::vector<Row> rows;
  for (const Design& d : designs) {
    // The hand-held poses' noise is per sample (10 times, so that 100
    // samples give the others').
    const double k = d.weights.empty() ? 1.0 : 10.0;
    rows.push_back(Run(t, d, seeds, k * sa, k * sm));
    std::fprintf(stderr, "imu study: %s done\n", d.name.c_str());
  }
  std::filesystem::create_directories(out);
  std::ofstream csv(std::filesystem::path(out) / "imu_study.csv");
  csv << "design,poses,seeds,failed,rmse_over_bound_rx,rmse_over_bound_ry,"
         "rmse_over_bound_rz,rmse_over_bound_dip,pooled,within_3_se,"
         "bound_rotation_deg,bound_dip_deg,heading_mc_deg,heading_predicted_"
         "deg,heading_bound_deg,laser_rmse_deg,laser_bound_deg,ms_per_fit\n";
  std::ofstream md(std::filesystem::path(out) / "imu_study.md");
  md << "Noise 1 mg and 0.05 uT per axis per pose (handheld24: 10 mg and "
        "0.5 uT per sample, a pose the mean of its samples), F = 48.5 uT, dip "
        "66.6 deg, a 2 deg rotation between the sensors; "
     << seeds
     << " seeds per design.\n\n"
        "| design | poses | RMSE / bound: rotation x, y, z; dip | pooled | "
        "within 3 SE | bound: rotation, dip (deg) | heading RMS: Monte Carlo, "
        "predicted, bound (deg) | laser RMSE, bound (deg) | ms per fit |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  char line[1024];
  std::vector<Row> notes;
  for (const Row& r : rows) {
    std::snprintf(line, sizeof line,
                  "%s,%zu,%d,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.5f,%.5f,%.5f,"
                  "%.5f,%.5f,%.5f,%.5f,%.2f\n",
                  r.name.c_str(), r.poses, r.seeds, r.failed,
                  r.rotation_ratio[0], r.rotation_ratio[1], r.rotation_ratio[2],
                  r.dip_ratio, r.pooled, r.within3, r.bound_rotation,
                  r.bound_dip, r.heading_mc, r.heading_predicted,
                  r.heading_bound, r.laser_rmse, r.laser_bound, r.ms_per_fit);
    csv << line;
    std::string laser = "-";
    if (std::isfinite(r.laser_rmse)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.4f, %.4f", r.laser_rmse, r.laser_bound);
      laser = buf;
    }
    std::snprintf(line, sizeof line,
                  "| %s (%s) | %zu | %.3f, %.3f, %.3f; %.3f | %.3f | %.1f %% | "
                  "%.4f, %.4f | %.4f, %.4f, %.4f | %s | %.1f |\n",
                  r.name.c_str(), r.what.c_str(), r.poses, r.rotation_ratio[0],
                  r.rotation_ratio[1], r.rotation_ratio[2], r.dip_ratio,
                  r.pooled, 100.0 * r.within3, r.bound_rotation, r.bound_dip,
                  r.heading_mc, r.heading_predicted, r.heading_bound,
                  laser.c_str(), r.ms_per_fit);
    md << line;
    if (r.failed > 0 || !std::isfinite(r.bound_dip)) notes.push_back(r);
  }
  for (const Row& r : notes) {
    md << "\n"
       << r.name << ": " << r.failed << " of " << r.seeds << " fits not usable"
       << (std::isfinite(r.bound_dip)
               ? std::string()
               : std::string("; the bound is singular: the design does not "
                             "determine the model"))
       << ".\n";
  }
  std::cout << "wrote "
            << (std::filesystem::path(out) / "imu_study.md").string() << "\n";
  return 0;
}
