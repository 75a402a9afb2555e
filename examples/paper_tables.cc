// Reproduces Tables 1 and 2 of Hudak et al. (2010) on simulated HMC2003 and
// MicroMag sensors built from the paper's constants: 360 degree sweeps, 100
// samples a step, 0.042 and 0.406 uT of noise per sample.
#include <cmath>
#include <cstdio>

#include <magcal/magcal.h>

namespace {

struct PaperSensor {
  const char* name;
  double additive[3];        // Table 1, b0 as the paper defines it (-o)
  double multiplicative[3];  // Table 2
  double noise_ut;
};

bool Run(const PaperSensor& p, std::uint64_t seed) {
  magcal::SimulatorOptions sim;
  for (int j = 0; j < 3; ++j) {
    sim.sensor.offset(j) = -p.additive[j];       // eq 8 as written: b0 = -o
    sim.sensor.w(j, j) = 1.0 / p.multiplicative[j];  // eq 11: m = A_min / A
  }
  sim.sensor.noise.setConstant(p.noise_ut);
  sim.samples_per_step = 100;
  sim.seed = seed;
  const magcal::Dataset data = magcal::SimulateTurntable(sim);
  const auto r = magcal::ComputeClosedForm(data, magcal::ClosedFormMethod::kLiteral);
  std::printf("%s (noise %.3f uT per sample)\n", p.name, p.noise_ut);
  std::printf("  %-6s %10s %10s %12s %10s %10s\n", "", "b0 paper", "b0 est",
              "-M o (est)", "m paper", "m est");
  bool ok = r.IsSolutionUsable();
  const Eigen::Vector3d consistent = r.calibration.Bias();
  for (int j = 0; j < 3; ++j) {
    std::printf("  %-6s %10.2f %10.2f %12.2f %10.2f %10.2f\n",
                j == 0 ? "x" : j == 1 ? "y" : "z", p.additive[j], r.additive(j),
                consistent(j), p.multiplicative[j], r.multiplicative(j));
    // The paper prints two decimals: the estimate must round to its value.
    ok = ok && std::abs(r.additive(j) - p.additive[j]) < 0.005 &&
         std::abs(r.multiplicative(j) - p.multiplicative[j]) < 0.005;
  }
  std::printf("  (-M o is the additive constant consistent with eq 1; the paper's"
              " eq 8 prints -o)\n\n");
  return ok;
}

}  // namespace

int main() {
  const PaperSensor hmc{"HMC2003", {-13.39, -1.92, -1.55}, {1.00, 0.48, 0.61}, 0.042};
  const PaperSensor micromag{"MicroMag", {1.92, -1.56, -0.38}, {0.94, 1.00, 0.89}, 0.406};
  const bool ok = Run(hmc, 2010) && Run(micromag, 2011);
  std::printf(ok ? "Tables 1 and 2 reproduced.\n" : "MISMATCH with the paper.\n");
  return ok ? 0 : 1;
}
