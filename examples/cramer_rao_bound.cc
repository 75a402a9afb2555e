// How good can a calibration be? The Cramer-Rao bound (docs/MATH.md section 5) of
// the paper's design for the HMC2003 (42 nT per sample, 100 averaged per
// step): with the norm |M (b - o)| = F alone, and with the known angles.
#include <cstdio>

#include <magcal/magcal.h>

int main() {
  // The design: 3 sweeps x 360 one-degree steps, axis east-west, noise-free
  // (the bound is evaluated at the truth).
  magcal::SimulatorOptions sim;
  sim.sensor.w << 1.0731, 0.0213, -0.0147,
                  0.0089, 0.9418, 0.0311,
                 -0.0262, 0.0175, 1.1123;
  sim.sensor.offset << 3.719, -1.284, 0.4517;
  sim.samples_per_step = 1;
  const magcal::Dataset design = magcal::SimulateTurntable(sim);

  // The noise of one step mean: 42 nT / sqrt(100).
  magcal::CramerRaoOptions options;
  options.observation_noise = Eigen::Vector3d::Constant(0.042 / 10.0);

  const magcal::CramerRaoBound norm = magcal::NormOnlyBound(sim.sensor, design, options);
  const magcal::CramerRaoBound known =
      magcal::KnownAngleBound(sim.sensor, sim.field, design, options);
  if (!norm.IsSolutionUsable() || !known.IsSolutionUsable()) {
    std::printf("bound failed: %s%s\n", norm.message.c_str(), known.message.c_str());
    return 1;
  }
  const magcal::GaugeFreeParameters truth =
      magcal::GaugeFreeFromSensor(sim.sensor.w, sim.sensor.offset);
  std::printf("1-sigma bound  offset x,y,z (nT)     sensitivity (ppm)   non-orth. (urad)\n");
  for (const auto* b : {&norm, &known}) {
    std::printf("%-12s", b == &norm ? "norm-only" : "known angle");
    for (int j = 0; j < 3; ++j) std::printf(" %6.3f", 1e3 * b->stddev.offset(j));
    std::printf("  ");
    for (int j = 0; j < 3; ++j) {
      std::printf(" %5.1f", 1e6 * b->stddev.sensitivity(j) / truth.sensitivity(j));
    }
    std::printf("  ");
    for (int j = 0; j < 3; ++j) std::printf(" %5.1f", 1e6 * b->stddev.nonorthogonality_rad(j));
    std::printf("\n");
  }
  return 0;
}
