// The norm fit of direction cells (docs/MATH.md section 3.6): whether a
// dataset is fitted by its cells, the two passes over the cell means, the
// cell fit's bias and its analytic correction (estimators/norm_fit/parts.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimators/norm_fit/cell_points.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "internal/text_format.h"
#include "magcal/direction_cells.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// What the cell fit's result says about its cells, and the first pass's
// solves, start and warnings carried into the second pass's result.
void DescribeCells(const DirectionCells& binned, const FitResult& first,
                   const std::vector<Warning>& warnings, FitResult* out) {
  out->points.binned = true;
  out->points.cell_size = binned.cell_size;
  out->points.samples = static_cast<double>(binned.sample_count);
  out->summary.iterations += first.summary.iterations;
  out->summary.solves += first.summary.solves;
  out->summary.solve_time_s += first.summary.solve_time_s;
  out->start = first.start;
  out->start_used = first.start_used;
  out->points.residual_rms_start = first.points.residual_rms_start;
  out->points.residual_max_start = first.points.residual_max_start;
  out->model_reason = first.model_reason;
  std::vector<Warning> all = warnings;
  all.insert(all.end(), first.summary.warnings.begin(),
             first.summary.warnings.end());
  all.insert(all.end(), out->summary.warnings.begin(),
             out->summary.warnings.end());
  out->summary.warnings = std::move(all);
}

// The analytic correction of a cell fit: the samples' own second-order bias,
// which the cell fit follows (its cell means keep the samples' mean norm to
// second order). The estimating equation is the cell fit's, sum_i c_i r_i
// grad r_i with c_i = 1 / sigma_i^2 of the cell sigmas (count / (sigma^2
// |M^T v|^2)), and every sample's noise is sigma on each channel: beta of
// norm_bias.h with those weights and the noise of one sample. False with a
// warning when it cannot.
bool CellAnalyticCorrection(const std::vector<Eigen::Vector3d>& means,
                            const std::vector<Eigen::Vector3d>& cell_sigmas,
                            double sample_sigma, const FitOptions& options, FitResult* r) {
  std::vector<double> weights = NormSigmas(means, cell_sigmas, r->calibration);
  for (double& w : weights) w = 1.0 / (w * w);
  std::string why = "the cell sigmas could not be evaluated";
  const Eigen::Vector3d level = Eigen::Vector3d::Constant(sample_sigma);
  const std::optional<Calibration> corrected =
      weights.empty() ? std::nullopt
                      : AnalyticCorrected(means, {level}, weights, r->calibration,
                                          r->field_magnitude, options.gauge, r->model, &why,
                                          cell_sigmas);
  if (!corrected) {
    r->summary.warnings.push_back({WarningCode::kBiasCorrectionSkipped,
                                   "bias correction skipped: " + why});
    return false;
  }
  RecordAnalytic(*corrected, level, true, r);
  return true;
}

// The bias of a cell fit: its ratio is that of the samples' own fit, which
// the cell fit follows to second order (noise included), sigma_r sqrt(N) / F
// with sigma_r the samples' norm residual. The analytic correction runs
// where asked for, or with kAuto where the bias matters (as CorrectBias);
// the bootstrap is not run on cells (it would resimulate the cell means, not
// the samples). Where the bias matters, or a correction was asked for, and
// none was made, the warning says so.
void CellBias(const std::vector<Eigen::Vector3d>& means,
              const std::vector<Eigen::Vector3d>& cell_sigmas, double sample_sigma,
              const FitOptions& options, double field_variance, FitResult* r) {
  r->bias.ratio =
      std::sqrt(field_variance * r->points.samples) / r->field_magnitude;
  // The design's factor as for the samples' own fit (CorrectBias).
  const bool significant = PredictedOffsetBias(*r) > options.bias_ratio_threshold;
  const bool analytic = options.bias_correction == BiasCorrection::kAnalytic ||
                        (options.bias_correction == BiasCorrection::kAuto && significant);
  if (analytic && CellAnalyticCorrection(means, cell_sigmas, sample_sigma, options, r)) return;
  if (!significant && options.bias_correction != BiasCorrection::kBootstrap &&
      options.bias_correction != BiasCorrection::kAnalytic) {
    return;
  }
  r->summary.warnings.push_back(
      {WarningCode::kNoiseBias,
       internal::Format(
           "the noise is high enough for the fit's second-order bias to matter "
           "(bias ratio "
           "sigma_r sqrt(n) / F = %.2f, times the design_std_ratio %.2f): "
           "about 2 "
           "sigma_r^2 / "
           "F^2 = %.0f ppm of scale; %s",
           r->bias.ratio, DesignFactor(*r),
           2e6 * field_variance / (r->field_magnitude * r->field_magnitude),
           analytic
               ? "the analytic correction could not remove it (above): fit "
                 "every sample "
                 "(binning off), or average more samples per point"
               : "the bootstrap bias correction is not run on direction cells: "
                 "use the "
                 "analytic one (or auto), or fit every sample (binning off)")});
}

}  // namespace

bool UsesCells(const Dataset& data, const FitOptions& options) {
  if (data.kind != DataKind::kFreeRotation) return false;
  const std::size_t n = data.SampleCount();
  const bool cells = options.points != FitPoints::kSamples &&
                     (options.binning == Binning::kOn ||
                      (options.binning == Binning::kAuto && n > kMaxKeptSamples));
  if (!cells && data.samples.size() != n) {
    throw std::invalid_argument(
        "FitCalibration: the per-sample fit needs every sample, and the dataset keeps " +
        std::to_string(data.samples.size()) + " of its " + std::to_string(n) +
        " (an evenly decimated series beside its direction cells: read it with "
        "ReadOptions::binning = kOff to keep them all)");
  }
  if (cells && data.cells.empty() && data.samples.size() != n) {
    throw std::invalid_argument("FitCalibration: the dataset has neither its cells nor every sample");
  }
  return cells;
}

FitResult FitCells(const Dataset& data, const FitOptions& options) {
  const DirectionCells binned =
      data.cells.empty() ? BinReadings(data.samples, options.bin_options) : data.cells;
  std::vector<Eigen::Vector3d> means;
  means.reserve(binned.cells.size());
  for (const DirectionCell& c : binned.cells) means.push_back(c.mean);
  FitResult r = NewResult(options, means.size());
  r.points.binned = true;
  r.points.cell_size = binned.cell_size;
  r.points.samples = static_cast<double>(binned.sample_count);
  if (StepOutcome o = CheckDataSize(data, options, r); o.refused) return o.failure;
  Calibration start;
  FitStart used = options.start;
  std::vector<Warning> warnings;
  if (StepOutcome o = ChooseStart(data, means, options, r, &start, &used, &warnings);
      o.refused) {
    return o.failure;
  }
  FitOptions o1 = options;
  o1.start = used;
  o1.bias_correction = BiasCorrection::kNone;
  o1.bias_ratio_threshold = std::numeric_limits<double>::max();  // CellBias warns
  FitResult first = FitCalibrationToPoints(
      internal::CurvatureCorrectedMeans(binned, start, 0.0),
      internal::CountSigmas(binned, 1.0), start, o1);
  if (!first.IsSolutionUsable()) {
    first.summary.warnings.insert(first.summary.warnings.begin(),
                                  warnings.begin(), warnings.end());
    first.points.binned = true;
    first.points.cell_size = binned.cell_size;
    first.points.samples = r.points.samples;
    return first;
  }
  const std::vector<Eigen::Vector3d> corrected =
      internal::CurvatureCorrectedMeans(binned, first.calibration, 0.0);
  const internal::CellNoise noise = internal::EstimateCellNoise(
      binned, corrected, first.calibration, first.field_magnitude,
      internal::ModelParameters(first.model));
  // Noise-free cells leave a variance of rounding: floor it far below any
  // noise so that the weights stay finite.
  const double variance =
      std::max(noise.raw_variance, 1e-24 * binned.cell_size * binned.cell_size);
  FitOptions o2 = o1;
  o2.start = FitStart::kGiven;
  o2.initial = first.calibration;
  o2.model = first.model;
  o2.fallback = false;
  const std::vector<Eigen::Vector3d> cell_sigmas =
      internal::CountSigmas(binned, std::sqrt(variance));
  FitResult out = FitCalibrationToPoints(corrected, cell_sigmas, first.calibration, o2);
  DescribeCells(binned, first, warnings, &out);
  if (out.IsSolutionUsable()) {
    CellBias(corrected, cell_sigmas, std::sqrt(variance), options, noise.field_variance,
             &out);
  }
  return out;
}

}  // namespace magcal::internal
