// Noise, Allan deviation and nonlinearity on a real HMC5883L recording
// (sunsided/sensor-fusion, data/set-2, EUPL-1.2: read in place from
// MAGCAL_SHARED_DATA_DIR, never copied into the project).
//
// The static record gives the Allan deviation and the per-sample noise.
// The four hand turns (two turns each about one sensor axis) are sweeps
// WITHOUT angles: what can be said from them is the radial deviation from
// the best circle of the turning channels and from the sphere, the
// harmonics of that deviation against the point's own polar angle, and the
// wobble of the axis; what cannot is the per-channel harmonic analysis
// against the table angle (which tells a channel's k2 / k3 from a gain or
// non-orthogonality error), the table-angle of the maximum, and a noise
// floor from within-step scatter (there are no steps: the noise comes from
// the static record instead).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "magcal/allan.h"
#include "magcal/csv.h"
#include "magcal/fit.h"
#include "magcal/nonlinearity.h"
#include "magcal/units.h"

namespace magcal {
namespace {

const std::string kDir =
    std::string(MAGCAL_SHARED_DATA_DIR) + "/hmc5883l-sunsided/";

bool Available(const std::string& file) {
  return std::ifstream(kDir + file).good();
}

// The whole test is skipped, with a message, only where the recording's
// folder is absent (a clone without ../shared/data); with the folder there,
// a missing file fails the test instead of dropping its checks.
#define SKIP_WITHOUT(file)                                                  \
  if (!std::filesystem::is_directory(kDir)) {                               \
    GTEST_SKIP() << "shared data not found: " << kDir                       \
                 << " (set up ../shared/data to run the real-data checks)"; \
  }                                                                         \
  ASSERT_TRUE(Available(file)) << "missing from the data folder: " << kDir << file

Dataset Read(const std::string& file, Sweep sweep = Sweep::kNone) {
  ReadOptions options;
  options.field_columns = {"mx_gauss", "my_gauss", "mz_gauss"};
  Dataset data = ReadCsv(kDir + file, options);
  for (Sample& s : data.samples) s.sweep = sweep;
  return data;
}

// The library's geometric fit of |M (b - o)| = F on the full sphere, F
// unknown (the fit fixes F = 1), rescaled so that F is the raw ellipsoid's
// geometric-mean radius det(W)^(1/3): calibrated units stay gauss.
Calibration SphereCalibration(const Dataset& data) {
  const FitResult fit = FitCalibration(data);
  EXPECT_TRUE(fit.summary.IsSolutionUsable()) << fit.summary.message;
  Calibration c = fit.calibration;
  c.matrix *= std::cbrt(c.matrix.inverse().determinant());
  return c;
}

TEST(RealDataHmc5883l, AllanDeviationOfTheStaticRecord) {
  const std::string file = "unmoved-with-x-pointing-forward_mag.csv";
  SKIP_WITHOUT(file);
  const Dataset data = Read(file);
  const auto n = static_cast<Eigen::Index>(data.samples.size());
  Eigen::MatrixX3d samples(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    samples.row(i) = data.samples[static_cast<std::size_t>(i)].b.transpose();
  }
  // Host-side time stamps: the mean rate, as `magcal allan` estimates it.
  AllanOptions options;
  options.rate_hz =
      (n - 1) / (data.samples.back().t_s - data.samples.front().t_s);
  const AllanResult r = ComputeAllan(samples, options);
  std::printf("  rate %.4f Hz, %lld samples\n", options.rate_hz,
              static_cast<long long>(n));
  for (std::size_t i = 0; i < r.m.size(); ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    std::printf(
        "  tau %8.4f s  m %5lld  oadev %.3e %.3e %.3e  adev %.3e %.3e %.3e\n",
        r.tau_s[i], static_cast<long long>(r.m[i]), r.oadev(0, c),
        r.oadev(1, c), r.oadev(2, c), r.adev(0, c), r.adev(1, c), r.adev(2, c));
  }
  std::printf(
      "  white noise %.4e %.4e %.4e G, recommended m %lld (minimum %s)\n",
      r.white_noise(0), r.white_noise(1), r.white_noise(2),
      static_cast<long long>(r.recommended_samples_per_step),
      r.minimum_found ? "found" : "not found");
  // The HMC5883L at its default gain reads in steps of 1/1090 G: the
  // noise of one sample cannot be below the quantization noise LSB/sqrt(12)
  // of a rounding to that step, and a working sensor is within a few LSB.
  const double lsb = 1.0 / 1090.0;
  for (const Sample& s : data.samples) {
    for (int j = 0; j < 3; ++j) {
      const double counts = s.b(j) / lsb;
      ASSERT_NEAR(counts, std::round(counts), 1e-4) << "not in steps of 1/1090 G";
    }
  }
  for (int j = 0; j < 3; ++j) {
    EXPECT_GT(r.white_noise(j), lsb / std::sqrt(12.0));
    EXPECT_LT(r.white_noise(j), 5.0 * lsb);
    // Averaging pays at first: white noise dominates the shortest taus.
    EXPECT_LT(r.oadev(j, 1), r.oadev(j, 0));
    EXPECT_LT(r.oadev(j, 3), r.oadev(j, 1));
  }
  EXPECT_GT(r.recommended_samples_per_step, 1);
}

TEST(RealDataHmc5883l, HandTurnsAsSweepsWithoutAngles) {
  const std::string sphere_file = "full-sphere_mag.csv";
  const std::string static_file = "unmoved-with-x-pointing-forward_mag.csv";
  SKIP_WITHOUT(sphere_file);
  SKIP_WITHOUT(static_file);
  const Dataset sphere = Read(sphere_file);
  const Calibration cal = SphereCalibration(sphere);
  // The per-sample noise from the static record (white noise at tau0 is
  // the sample sigma; see allan.h), for the noise floors.
  const Dataset still = Read(static_file);
  Eigen::MatrixX3d samples(static_cast<Eigen::Index>(still.samples.size()), 3);
  for (std::size_t i = 0; i < still.samples.size(); ++i) {
    samples.row(static_cast<Eigen::Index>(i)) = still.samples[i].b.transpose();
  }
  AllanOptions allan;
  allan.rate_hz = 77.0;  // the white-noise level does not depend on it
  NonlinearityOptions options;
  options.sample_noise = ComputeAllan(samples, allan).white_noise;

  const NonlinearityResult full = AnalyzeNonlinearity(sphere, cal, options);
  ASSERT_TRUE(full.sphere.IsSolutionUsable());
  std::printf("  full sphere: %s", full.BriefReport().c_str());
  // The turns against the full sphere's |B| = F, centre fixed at the
  // calibrated origin: a band of a sphere does not fix a best sphere of its
  // own (centre and radius trade off along the axis).
  NonlinearityOptions fixed = options;
  fixed.sphere_fit_centre = false;
  fixed.field_magnitude = full.sphere.radius;

  struct Turn {
    const char* file;
    Sweep sweep;
  };
  const Turn turns[] = {
      {"rotate-ccw-around-x-pointing-forward_mag.csv", Sweep::kX},
      {"rotate-ccw-around-x-pointing-up_mag.csv", Sweep::kX},
      {"rotate-ccw-around-y-pointing-left_mag.csv", Sweep::kY},
      {"rotate-ccw-around-z-pointing-up_mag.csv", Sweep::kZ},
  };
  for (const Turn& t : turns) {
    SCOPED_TRACE(t.file);
    ASSERT_TRUE(Available(t.file)) << "missing from the data folder: " << kDir << t.file;
    const Dataset data = Read(t.file, t.sweep);
    const NonlinearityResult r = AnalyzeNonlinearity(data, cal, options);
    ASSERT_EQ(r.sweeps.size(), 1u);
    const SweepNonlinearity& k = r.sweeps[0];
    ASSERT_TRUE(k.circle.IsSolutionUsable());
    ASSERT_TRUE(r.sphere.IsSolutionUsable());
    std::printf(
        "  %s: %d samples\n    circle R %.4f G, max |d| %.4f G (%.2f %%), rms "
        "%.4f G, floor %.4f G, axial sd %.4f G\n    radial harmonics 1-4: "
        "%.4f %.4f %.4f %.4f G\n    sphere R %.4f G, max |d| %.4f G (%.2f %%), "
        "rms %.4f G, floor %.4f G\n",
        t.file, k.circle.points, k.circle.radius, k.circle.max_deviation,
        k.circle.max_deviation_percent, k.circle.rms_deviation,
        k.circle.noise_floor, k.axial_stddev, k.circle.radial_harmonics(0),
        k.circle.radial_harmonics(1), k.circle.radial_harmonics(2),
        k.circle.radial_harmonics(3), r.sphere.radius, r.sphere.max_deviation,
        r.sphere.max_deviation_percent, r.sphere.rms_deviation,
        r.sphere.noise_floor);
    const NonlinearityResult same = AnalyzeNonlinearity(data, cal, fixed);
    ASSERT_TRUE(same.sphere.IsSolutionUsable());
    std::printf(
        "    |B| - F (F = %.4f G, centre fixed): max %.4f G (%.2f %%), "
        "rms %.4f G, floor %.4f G\n",
        fixed.field_magnitude, same.sphere.max_deviation,
        same.sphere.max_deviation_percent, same.sphere.rms_deviation,
        same.sphere.noise_floor);
    // The turns lie on the full sphere's ellipsoid (data README): their
    // spread about |B| = F is of the full sphere's own order. From below,
    // derived: noise alone gives an RMS of sigma_r sqrt(1 - k / N) (k = 0,
    // centre and radius fixed) with the relative standard error
    // 1 / sqrt(2 N) (1.6 % at N = 1865); it must not fall 4 of those below.
    // From above no bound follows from the noise: a turn's |B| - F less the
    // full sphere's mean deviation within 4 deg of the same direction has
    // an RMS of 1.5-2.9 sigma_r (measured, 2026-12: 2.9, 2.1, 1.5, 1.5 for
    // the four turns in the order below), an error between recordings the
    // noise does not describe. Factor 3 on the full sphere's RMS (the turns
    // measure 1.76, 0.94, 1.22, 0.98 of it) stays a sanity bound for that.
    const double n_sphere = same.sphere.points;
    EXPECT_GT(same.sphere.rms_deviation,
              same.sphere.radial_noise * (1.0 - 4.0 / std::sqrt(2.0 * n_sphere)));
    EXPECT_LT(same.sphere.rms_deviation, 3.0 * full.sphere.rms_deviation);
    // A hand turn wobbles: the tilt moves the large axial field into the
    // turning channels, so the circle deviates far beyond the noise floor.
    // This is why, without a turntable, the circle is no nonlinearity
    // measure and the sphere is.
    // Noise alone: max |d| over N points has the mean noise_floor and, as
    // the maximum of 2N one-sided normal tails (Gumbel, scale sigma_r /
    // sqrt(2 ln 2N)), the standard deviation pi / sqrt(6) sigma_r /
    // sqrt(2 ln 2N) (0.32 sigma_r at N = 1865). The wobble must lift it
    // more than 4 of those above the floor.
    const double n = k.circle.points;
    const double max_sd = kPi / std::sqrt(6.0) * k.circle.radial_noise /
                          std::sqrt(2.0 * std::log(2.0 * n));
    EXPECT_GT(k.circle.max_deviation, k.circle.noise_floor + 4.0 * max_sd);
    // No angles: no harmonics against the table angle, no angle at max.
    EXPECT_FALSE(k.has_angles);
    EXPECT_FALSE(k.harmonics.valid);
    EXPECT_TRUE(std::isnan(k.circle.angle_deg_at_max));
    EXPECT_TRUE(std::isfinite(k.circle.noise_floor));
  }
}

}  // namespace
}  // namespace magcal
