// The calibrated norm |M (b - o)| - F against the noise alone would give it
// (CalibrateResults::norm_check).
#include "pipeline/norm_check.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace magcal::internal {
namespace {

// |M (b - o)| - F over the steps of turntable data, else the samples.
NormCheck NormResiduals(const Dataset& data, const Calibration& cal, double F) {
  NormCheck n;
  double sum2 = 0.0;
  const auto add = [&](const Eigen::Vector3d& b) {
    const double r = cal.Apply(b).norm() - F;
    sum2 += r * r;
    n.max = std::max(n.max, std::abs(r));
    ++n.points;
  };
  if (data.kind == DataKind::kTurntable) {
    for (const Step& s : data.steps) add(s.mean);
  } else {
    for (const Sample& s : data.samples) add(s.b);
  }
  if (n.points > 0) n.rms = std::sqrt(sum2 / static_cast<double>(n.points));
  return n;
}

// Free rotation has no repeated samples; a static record's white noise
// sigma_j per sample (the Allan deviation's level at tau0) gives what
// noise alone does to the norm: at a calibrated direction u,
// |M (b + e - o)| - |M (b - o)| = u . M e to first order, of variance
// sum_j (M^T u)_j^2 sigma_j^2, averaged over the samples. NaN where no
// sample has a calibrated direction.
double StaticRecordNoise(const Dataset& data, const Eigen::Vector3d& white_noise,
                         const Calibration& cal) {
  const Eigen::Vector3d var = white_noise.cwiseAbs2();
  double sum = 0.0;
  std::size_t used = 0;
  for (const Sample& s : data.samples) {
    const Eigen::Vector3d c = cal.Apply(s.b);
    if (!(c.norm() > 0.0)) continue;
    const Eigen::Vector3d g = cal.matrix.transpose() * (c / c.norm());
    sum += g.cwiseAbs2().dot(var);
    ++used;
  }
  if (used == 0) return std::nan("");
  return std::sqrt(sum / static_cast<double>(used));
}

}  // namespace

void AddNormCheck(const Dataset& data, CalibrateResults* r) {
  if (!r->calibration) return;
  const Calibration& cal = r->calibration->calibration;
  NormCheck n = NormResiduals(data, cal, r->calibration->field_magnitude);
  n.noise = r->nonlinearity ? r->nonlinearity->sphere.radial_noise : std::nan("");
  if (!(std::isfinite(n.noise) && n.noise > 0.0) && data.kind != DataKind::kTurntable &&
      r->allan && r->allan->white_noise.allFinite()) {
    const double noise = StaticRecordNoise(data, r->allan->white_noise, cal);
    if (std::isfinite(noise)) {
      n.noise = noise;
      n.noise_from_static_record = true;
    }
  }
  r->norm_check = n;
}

}  // namespace magcal::internal
