// Power-of-two scaling of readings before a fit, and the results mapped back.
#include "estimators/common/reading_scale.h"

#include <algorithm>
#include <cmath>

namespace magcal::internal {
namespace {

double LargestReading(const Dataset& data) {
  double largest = 0.0;
  for (const Step& s : data.steps) largest = std::max(largest, s.mean.cwiseAbs().maxCoeff());
  for (const Sample& s : data.samples) largest = std::max(largest, s.b.cwiseAbs().maxCoeff());
  for (const DirectionCell& c : data.cells.cells) {
    largest = std::max(largest, c.mean.cwiseAbs().maxCoeff());
  }
  return largest;
}

}  // namespace

double ReadingScale(const Dataset& data) {
  const double largest = LargestReading(data);
  if (!(largest > 0.0) || !std::isfinite(largest)) return 1.0;
  // At most 2^1023, the largest power of two (readings near the largest
  // double then lie below 2).
  const long k = std::min(std::lround(std::log2(largest)), 1023L);
  return std::ldexp(1.0, static_cast<int>(k));
}

Dataset ScaleReadings(const Dataset& data, double s) {
  // Divided, not multiplied by 1 / s: a subnormal s has no finite inverse.
  Dataset d = data;
  for (Step& st : d.steps) {
    st.mean /= s;
    st.stddev /= s;
  }
  for (Sample& x : d.samples) x.b /= s;
  for (DirectionCell& c : d.cells.cells) {
    c.mean /= s;
    c.scatter = c.scatter / s / s;
  }
  d.cells.cell_size /= s;
  return d;
}

Calibration UnscaleCalibration(const Calibration& c, double s) {
  Calibration u;
  u.matrix = c.matrix / s;
  u.offset = c.offset * s;
  return u;
}

GaugeFreeParameters UnscaleGaugeFree(const GaugeFreeParameters& g, double s) {
  GaugeFreeParameters u = g;
  u.offset *= s;
  u.sensitivity *= s;  // s_j = sqrt((W W^T)_jj), W in raw units per field unit
  return u;
}

namespace {

// Field and raw units both scaled by s: M and the sensitivities (W = M^-1)
// are unchanged, offsets and field-unit quantities scale by s.
void UnscaleWithTheField(double s, FitResult* r) {
  r->calibration.offset *= s;
  r->start.offset *= s;
  r->gauge_free.offset *= s;
  r->uncertainty.offset_std *= s;
  r->design.held_offset_shift *= s;
  r->bias.estimated.offset *= s;
  r->bias.bootstrap_std.offset *= s;
  r->bias.noise *= s;
  r->field_magnitude *= s;
  r->points.residual_rms_start *= s;
  r->points.residual_max_start *= s;
  r->points.residual_rms *= s;
  r->points.residual_max *= s;
  if (!r->points.weighted)
    r->points.loss_scale *= s;  // in units of the residuals
}

}  // namespace

void UnscaleFitResult(double s, bool field_scaled, FitResult* r) {
  r->points.cell_size *= s;  // raw units
  if (field_scaled) {
    UnscaleWithTheField(s, r);
    return;
  }
  r->calibration = UnscaleCalibration(r->calibration, s);
  r->start = UnscaleCalibration(r->start, s);
  r->gauge_free = UnscaleGaugeFree(r->gauge_free, s);
  r->uncertainty.offset_std *= s;
  r->design.held_offset_shift *= s;
  r->uncertainty.sensitivity_std *= s;
  r->uncertainty.matrix_std /= s;
  r->bias.estimated = UnscaleGaugeFree(r->bias.estimated, s);
  r->bias.bootstrap_std = UnscaleGaugeFree(r->bias.bootstrap_std, s);
  r->bias.noise *= s;
  // F = 1 in both: residuals, the loss scale, chi-square and the
  // information ratio are in field units or unit-free.
}

void UnscaleTurntableFitResult(double s, TurntableFitResult* r) {
  r->calibration = UnscaleCalibration(r->calibration, s);
  r->sensor_matrix *= s;
  r->offset *= s;
  r->upper_triangular *= s;
  r->gauge_free = UnscaleGaugeFree(r->gauge_free, s);
  r->drift_per_turn *= s;
  r->points.residual_rms *= s;
  r->points.step_noise *= s;
  r->uncertainty.offset_std *= s;
  r->uncertainty.sensitivity_std *= s;
  r->uncertainty.sensor_matrix_std *= s;
  r->start.w *= s;
  r->start.offset *= s;
}

}  // namespace magcal::internal
