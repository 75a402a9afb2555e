// Fit a full calibration to free-rotation data: the algebraic ellipsoid fit
// starts the nonlinear least squares of |M (b - o)| = F (magcal/fit.h).
#include <cmath>
#include <cstdio>

#include "magcal/fit.h"
#include "magcal/simulator.h"

int main() {
  // A sensor with scale errors, non-orthogonality, soft iron and an offset.
  magcal::SensorModel sensor;
  sensor.w << 1.0731, 0.0213, -0.0147,
              0.0089, 0.9418, 0.0311,
             -0.0262, 0.0175, 1.1123;
  sensor.offset << 3.719, -1.284, 0.4517;
  sensor.noise.setConstant(0.1);
  const double field_ut = 48.5;
  const magcal::Dataset data =
      magcal::SimulateFreeRotation(sensor, field_ut, 2000, /*seed=*/7);

  magcal::FitOptions options;
  options.field_magnitude = field_ut;  // omit for F = 1 (relative)
  options.gauge = magcal::Gauge::kSymmetric;
  const magcal::FitResult fit = magcal::FitCalibration(data, options);
  std::printf("%s\n", fit.summary.BriefReport().c_str());
  if (!fit.IsSolutionUsable()) return 1;

  const magcal::GaugeFreeParameters truth =
      magcal::GaugeFreeFromSensor(sensor.w, sensor.offset);
  for (int j = 0; j < 3; ++j) {
    std::printf(
        "offset %c: %8.4f +- %.4f (true %8.4f)   sensitivity %.5f +- "
        "%.5f (true %.5f)\n",
        "xyz"[j], fit.calibration.offset(j), fit.uncertainty.offset_std(j),
        truth.offset(j), fit.gauge_free.sensitivity(j),
        fit.uncertainty.sensitivity_std(j), truth.sensitivity(j));
  }
  std::printf("norm residual RMS: start %.4f, fit %.4f uT\n",
              fit.points.residual_rms_start, fit.points.residual_rms);
  // The fitted offset should be within a few standard errors of the truth.
  const double z = ((fit.calibration.offset - sensor.offset).array() /
                    fit.uncertainty.offset_std.array())
                       .abs()
                       .maxCoeff();
  return z < 5.0 ? 0 : 1;
}
