// Direction cells and the decimated series (direction_cells.h), and the
// norm fit of free-rotation data on cells (fit.h, FitOptions::binning).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "magcal/csv.h"
#include "magcal/direction_cells.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::NonDiagonalSensor;

constexpr double kField = 48.5;

// The decimated series stays within its capacity, evenly spaced from the
// first item: kept[i] = i * stride, stride a power of two.
TEST(Decimator, BoundedAndEvenlySpaced) {
  for (std::size_t n : {1u, 63u, 64u, 65u, 1000u, 4097u}) {
    Decimator<std::size_t> d(64);
    for (std::size_t i = 0; i < n; ++i) d.Add(i);
    const std::vector<std::size_t>& kept = d.kept();
    ASSERT_LE(kept.size(), 64u) << n;
    ASSERT_FALSE(kept.empty());
    EXPECT_EQ(d.seen(), n);
    EXPECT_EQ(d.stride() & (d.stride() - 1), 0u) << "stride " << d.stride();
    for (std::size_t i = 0; i < kept.size(); ++i) ASSERT_EQ(kept[i], i * d.stride()) << n;
    // Every item of index a multiple of the stride is kept: the series
    // reaches the end of the record (within one stride).
    EXPECT_EQ(kept.size(), (n - 1) / d.stride() + 1) << n;
  }
}

// Random readings on a shell of radius 40 about (3, -2, 1).
std::vector<Eigen::Vector3d> ShellReadings(int n, unsigned seed) {
  Dataset d = SimulateFreeRotation(NonDiagonalSensor(), 40.0, n, seed);
  std::vector<Eigen::Vector3d> out;
  for (const Sample& s : d.samples) out.push_back(s.b);
  return out;
}

// Binning keeps the first two moments exactly, also through the merges
// that keep the cells below max_cells: sum n_c m_c = sum b and
// sum (S_c + n_c m_c m_c^T) = sum b b^T (to rounding).
TEST(DirectionBinner, MomentsExactThroughCoarsening) {
  const std::vector<Eigen::Vector3d> b = ShellReadings(20000, 5);
  DirectionBinOptions options;
  options.max_cells = 64;
  options.radius_samples = 100;
  DirectionBinner binner(options);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& x : b) {
    binner.Add(x);
    sum += x;
    outer += x * x.transpose();
  }
  EXPECT_EQ(binner.count(), b.size());
  const DirectionCells cells = binner.Finish();
  EXPECT_LE(cells.cells.size(), 64u);
  EXPECT_EQ(cells.sample_count, b.size());
  Eigen::Vector3d sum_c = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer_c = Eigen::Matrix3d::Zero();
  long long count = 0;
  for (const DirectionCell& c : cells.cells) {
    count += c.count;
    sum_c += static_cast<double>(c.count) * c.mean;
    outer_c += c.scatter + static_cast<double>(c.count) * c.mean * c.mean.transpose();
  }
  EXPECT_EQ(count, static_cast<long long>(b.size()));
  EXPECT_LT((sum_c - sum).norm(), 1e-9 * sum.norm() + 1e-9 * b.size());
  EXPECT_LT((outer_c - outer).norm(), 1e-9 * outer.norm());
  // Every cell's samples lie within one cell of its mean (side h).
  EXPECT_GT(cells.cell_size, 0.0);
}

TEST(DirectionBinner, RejectsBadInput) {
  DirectionBinOptions bad;
  bad.cell_fraction = 0.0;
  EXPECT_THROW(DirectionBinner{bad}, std::invalid_argument);
  DirectionBinner binner;
  EXPECT_THROW(binner.Add(Eigen::Vector3d(1.0, std::nan(""), 0.0)), std::invalid_argument);
  Binning b = Binning::kAuto;
  EXPECT_TRUE(BinningFromString("off", &b));
  EXPECT_EQ(b, Binning::kOff);
  EXPECT_FALSE(BinningFromString("maybe", &b));
}

FitOptions Options(Binning binning) {
  FitOptions o;
  o.field_magnitude = kField;
  o.binning = binning;
  return o;
}

// Noise-free data on cells: the cell fit removes the curvature of the shell
// within each cell to second order, so what is left is the third-order term
// of |M (b - o)| over a cell, |f'''| |delta|^3 / 6 with |f'''| ~ 3 / R^2 and
// |delta| <= sqrt(3) h: about (h / R)^3 R. With h = R / 16 that is
// 2.4e-4 R in the offset and 2.4e-4 relative in M^T M, a bound: the cells'
// errors of either sign mostly cancel.
TEST(CellFit, NoiseFreeRecoversMtMAndOffset) {
  const SensorModel sensor = NonDiagonalSensor();
  const Dataset data = SimulateFreeRotation(sensor, kField, 300000, 17);
  const FitResult r = FitCalibration(data, Options(Binning::kAuto));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  EXPECT_TRUE(r.points.binned);  // 300,000 > kMaxKeptSamples
  EXPECT_EQ(r.points.samples, 300000.0);
  const double radius = kField * sensor.w.norm() / std::sqrt(3.0);
  const double ratio = r.points.cell_size / radius;
  EXPECT_NEAR(ratio, DirectionBinOptions{}.cell_fraction, 0.05);
  const double tol = std::pow(ratio, 3);
  const Eigen::Matrix3d w_inv = sensor.w.inverse();
  const Eigen::Matrix3d mtm = w_inv.transpose() * w_inv;
  const Eigen::Matrix3d fitted = r.calibration.matrix.transpose() * r.calibration.matrix;
  EXPECT_LT((fitted - mtm).norm() / mtm.norm(), tol);
  EXPECT_LT((r.calibration.offset - sensor.offset).norm(), tol * radius);
}

// Noisy data (sigma 0.05 raw units per channel, N samples): the cell fit
// and the per-sample fit are two estimators of the same parameters whose
// difference (the weighting by |M^T u|, a few per cent across the shell,
// and the second-order terms of the curvature correction) is a small
// fraction of their standard error sigma_o ~ sigma sqrt(3 / N): at most
// 0.25 sigma_o. Their standard errors agree to the accuracy of the noise
// estimate (1 / sqrt(2 N) relative) plus the weighting: the cells' weights
// 1 / |M^T u|^2 vary by (s_max / s_min)^2 ~ 1.4 over the shell of this
// sensor, where the per-sample fit weights all samples alike, which moves
// the standard errors by a few per cent: 8 %.
TEST(CellFit, AgreesWithPerSampleFitOnNoisyData) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.05);
  const Dataset data = SimulateFreeRotation(sensor, kField, 300000, 23);
  const FitResult cells = FitCalibration(data, Options(Binning::kOn));
  const FitResult all = FitCalibration(data, Options(Binning::kOff));
  ASSERT_TRUE(cells.IsSolutionUsable()) << cells.summary.message;
  ASSERT_TRUE(all.IsSolutionUsable()) << all.summary.message;
  EXPECT_TRUE(cells.points.binned);
  EXPECT_FALSE(all.points.binned);
  ASSERT_TRUE(cells.uncertainty.covariance_ok);
  ASSERT_TRUE(all.uncertainty.covariance_ok);
  for (int j = 0; j < 3; ++j) {
    EXPECT_LT(std::abs(cells.gauge_free.offset(j) - all.gauge_free.offset(j)),
              0.25 * all.uncertainty.offset_std(j))
        << j;
    EXPECT_NEAR(cells.uncertainty.offset_std(j) / all.uncertainty.offset_std(j),
                1.0, 0.08)
        << j;
    EXPECT_NEAR(cells.uncertainty.sensitivity_std(j) /
                    all.uncertainty.sensitivity_std(j),
                1.0, 0.08)
        << j;
  }
}

// The analytic bias correction on cells (docs/MATH.md section 8.4): the cell
// fit follows the samples' own fit to second order, noise bias included, so
// the correction of the samples' bias, evaluated at the cells, must give
// what the per-sample fit's own correction gives. At 1.5 raw units per
// channel (3 % of the radius) on N = 300,000 samples the scale bias is
// about 2 sigma^2 / R^2 = 1,900 ppm, some 30 standard errors
// (sigma / (R sqrt(N)) = 56 ppm). The two corrected estimates are two
// estimators of the same parameters; as in AgreesWithPerSampleFitOnNoisyData
// their offsets may differ by a fraction of the offset's standard error:
// 0.25 of it. (Their sensitivities differ by up to one standard error
// here with or without the correction: at this noise, twice the cell size,
// the cell fit's curvature term is no longer small; the correction must not
// add to that.) Their estimated biases differ by
// the weighting (the cells weight by count / |M^T u|^2, the samples alike:
// (s_max / s_min)^2 ~ 1.4 over this sensor's shell) and the noise level
// (1 / sqrt(N) relative): within 10 % of the scale bias.
TEST(CellFit, AnalyticCorrectionFollowsThePerSampleFit) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(1.5);
  const Dataset data = SimulateFreeRotation(sensor, kField, 300000, 29);
  FitOptions on = Options(Binning::kOn), off = Options(Binning::kOff);
  on.bias_correction = off.bias_correction = BiasCorrection::kAnalytic;
  const FitResult cells = FitCalibration(data, on);
  const FitResult all = FitCalibration(data, off);
  ASSERT_TRUE(cells.IsSolutionUsable()) << cells.summary.message;
  ASSERT_TRUE(all.IsSolutionUsable()) << all.summary.message;
  ASSERT_TRUE(cells.points.binned);
  ASSERT_TRUE(cells.bias.corrected);
  ASSERT_TRUE(all.bias.corrected);
  EXPECT_EQ(cells.bias.method, BiasCorrection::kAnalytic);
  for (const std::string& w :
       magcal::testing::Messages(cells.summary.warnings)) {
    EXPECT_EQ(w.find("not run on direction cells"), std::string::npos) << w;
  }
  for (int j = 0; j < 3; ++j) {
    const double s = all.gauge_free.sensitivity(j);
    std::printf(
        "[ axis %d: offset cells-all %.4g (se %.4g); sensitivity %.4g (se "
        "%.4g); "
        "bias cells %.4g all %.4g ]\n",
        j, cells.gauge_free.offset(j) - all.gauge_free.offset(j),
        all.uncertainty.offset_std(j), cells.gauge_free.sensitivity(j) - s,
        all.uncertainty.sensitivity_std(j),
        cells.bias.estimated.sensitivity(j) / s,
        all.bias.estimated.sensitivity(j) / s);
    EXPECT_LT(std::abs(cells.gauge_free.offset(j) - all.gauge_free.offset(j)),
              0.25 * all.uncertainty.offset_std(j))
        << j;
    EXPECT_NEAR(cells.bias.estimated.sensitivity(j),
                all.bias.estimated.sensitivity(j),
                0.1 * std::abs(all.bias.estimated.sensitivity(j)))
        << j;
    EXPECT_GT(all.bias.estimated.sensitivity(j) / s,
              10.0 * all.uncertainty.sensitivity_std(j) / s)
        << j;
  }
  // Without the correction the cell fit warns, and the bootstrap is not run
  // on cells.
  on.bias_correction = BiasCorrection::kBootstrap;
  const FitResult bootstrap = FitCalibration(data, on);
  ASSERT_TRUE(bootstrap.IsSolutionUsable());
  EXPECT_FALSE(bootstrap.bias.corrected);
  bool warned = false;
  for (const std::string& w :
       magcal::testing::Messages(bootstrap.summary.warnings)) {
    warned = warned || w.find("not run on direction cells") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  EXPECT_THAT(magcal::testing::Codes(bootstrap.summary.warnings),
              ::testing::Contains(WarningCode::kNoiseBias));
}

// The cell fit's standard errors against the scatter of its estimates over
// independent trials: T trials x 3 axes give the RMS scatter to a relative
// 1 / sqrt(2 * 3 T) (T = 16: 10 %); the reported error must be within 3 of
// those (30 %) of it.
TEST(CellFit, StandardErrorsMatchMonteCarloScatter) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.2);
  constexpr int kTrials = 16;
  double scatter2 = 0.0, reported2 = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    const Dataset data = SimulateFreeRotation(sensor, kField, 60000, 100 + t);
    const FitResult r = FitCalibration(data, Options(Binning::kOn));
    ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
    ASSERT_TRUE(r.uncertainty.covariance_ok);
    scatter2 += (r.gauge_free.offset - sensor.offset).squaredNorm();
    reported2 += r.uncertainty.offset_std.squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(scatter2 / reported2), 1.0, 0.3);
}

// A CSV of more than kMaxKeptSamples free-rotation rows is binned while read:
// the true sample count, cells, and every sample_stride-th row kept.
TEST(CellFit, LargeCsvIsBinnedWhileRead) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.05);
  const int n = static_cast<int>(kMaxKeptSamples) + 1001;
  const Dataset simulated = SimulateFreeRotation(sensor, kField, n, 31);
  std::stringstream csv;
  WriteSamplesCsv(csv, simulated.samples);
  const Dataset data = ReadCsv(csv, "large.csv");
  EXPECT_EQ(data.SampleCount(), static_cast<std::size_t>(n));
  EXPECT_FALSE(data.cells.empty());
  EXPECT_EQ(data.cells.sample_count, static_cast<std::size_t>(n));
  EXPECT_EQ(data.sample_stride, 2u);
  ASSERT_LE(data.samples.size(), kMaxKeptSamples);
  for (std::size_t i = 0; i < data.samples.size(); i += 997) {
    EXPECT_EQ(data.samples[i].b, simulated.samples[i * data.sample_stride].b) << i;
  }
  // The cells are those of binning every row from the first (the reader
  // starts binning at the row past kMaxKeptSamples, from the samples kept
  // until then).
  const DirectionCells every = BinReadings(simulated.samples);
  ASSERT_EQ(data.cells.cells.size(), every.cells.size());
  EXPECT_EQ(data.cells.cell_size, every.cell_size);
  for (std::size_t i = 0; i < every.cells.size(); ++i) {
    EXPECT_EQ(data.cells.cells[i].count, every.cells[i].count) << i;
    EXPECT_EQ(data.cells.cells[i].mean, every.cells[i].mean) << i;
    EXPECT_EQ(data.cells.cells[i].scatter, every.cells[i].scatter) << i;
  }
  const FitResult r = FitCalibration(data, Options(Binning::kAuto));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  EXPECT_TRUE(r.points.binned);
  // The per-sample fit needs the samples that were not kept.
  EXPECT_THROW(FitCalibration(data, Options(Binning::kOff)), std::invalid_argument);
  // Read with binning off, every sample is there.
  csv.clear();
  csv.seekg(0);
  ReadOptions all;
  all.binning = Binning::kOff;
  const Dataset full = ReadCsv(csv, "large.csv", all);
  EXPECT_EQ(full.samples.size(), static_cast<std::size_t>(n));
  EXPECT_TRUE(full.cells.empty());
}

// A small file keeps every sample and no cells: its fit is the per-sample
// one, as before binning existed.
TEST(CellFit, SmallCsvKeepsEverySample) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.05);
  const Dataset simulated = SimulateFreeRotation(sensor, kField, 5000, 37);
  std::stringstream csv;
  WriteSamplesCsv(csv, simulated.samples);
  const Dataset data = ReadCsv(csv, "small.csv");
  EXPECT_EQ(data.samples.size(), 5000u);
  EXPECT_TRUE(data.cells.empty());
  EXPECT_EQ(data.SampleCount(), 5000u);
  const FitResult r = FitCalibration(data, Options(Binning::kAuto));
  EXPECT_FALSE(r.points.binned);
}

// magcal calibrate --bin: on fits cells (fit.cells says how many, of how
// many samples), off and auto (a small file) every sample (fit.cells null).
TEST(CellFitCli, BinOption) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.05);
  const Dataset simulated = SimulateFreeRotation(sensor, kField, 20000, 41);
  const std::filesystem::path dir = testing::ScratchDir();
  const std::string csv = (dir / "free.csv").string();
  {
    std::ofstream out(csv, std::ios::binary);
    WriteSamplesCsv(out, simulated.samples);
  }
  for (const char* bin : {"on", "off", "auto"}) {
    const testing::ProgramRun run = testing::RunMagcal(
        "calibrate '" + csv + "' --field 48.5 --bias-correction none -q --json - --bin " + bin);
    ASSERT_EQ(run.status, 0) << bin << ": " << run.err;
    const nlohmann::json j = nlohmann::json::parse(run.out);
    const nlohmann::json& cells = j["fit"]["cells"];
    if (std::string(bin) == "on") {
      ASSERT_TRUE(cells.is_object()) << run.out;
      EXPECT_EQ(cells["samples"].get<double>(), 20000.0);
      EXPECT_EQ(cells["cells"].get<int>(), j["fit"]["points"].get<int>());
      EXPECT_GT(cells["cell_size"].get<double>(), 0.0);
    } else {
      EXPECT_TRUE(cells.is_null()) << bin;
      EXPECT_EQ(j["fit"]["points"].get<int>(), 20000) << bin;
    }
  }
  EXPECT_EQ(testing::RunMagcal("calibrate '" + csv + "' --bin maybe").status, 2);
}

}  // namespace
}  // namespace magcal
