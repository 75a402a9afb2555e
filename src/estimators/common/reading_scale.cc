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

}  // namespace magcal::internal
