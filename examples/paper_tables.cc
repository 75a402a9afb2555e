// Tables 1 and 2 of Hudak et al. (2010) as a consistency check: simulated
// HMC2003 and MicroMag sensors built from the paper's constants on an ideal
// design (360 degree sweeps, 100 samples a step, 0.042 and 0.406 uT of
// noise per sample) give those constants back. That shows the literal
// eqs 6-11 and the simulator agree; it is not a reproduction of the paper's
// measurement (its recordings are not published). Beside it, the same
// sensors on the paper's own 450 degree sweeps: what eqs 6-8 as written
// then make of the constants (docs/MATH.md section 2, whole turns).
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
              " eq 8 prints -o)\n");

  // The same sensor and noise on the paper's 450 degree sweeps (1.25 turns,
  // 450 steps): the literal mean and RMS are no longer the offset and
  // amplitude over 5/4 of a period.
  sim.sweep_deg = 450.0;
  const magcal::Dataset long_data = magcal::SimulateTurntable(sim);
  const auto l = magcal::ComputeClosedForm(long_data, magcal::ClosedFormMethod::kLiteral);
  std::printf("  on the paper's 450 degree sweeps, literal eqs 6-11:\n");
  std::printf("  %-6s %10s %10s %10s %10s\n", "", "b0 paper", "b0 450", "m paper",
              "m 450");
  for (int j = 0; j < 3; ++j) {
    std::printf("  %-6s %10.2f %10.2f %10.2f %10.2f\n",
                j == 0 ? "x" : j == 1 ? "y" : "z", p.additive[j], l.additive(j),
                p.multiplicative[j], l.multiplicative(j));
  }
  std::printf("\n");
  return ok;
}

}  // namespace

int main() {
  const PaperSensor hmc{"HMC2003", {-13.39, -1.92, -1.55}, {1.00, 0.48, 0.61}, 0.042};
  const PaperSensor micromag{"MicroMag", {1.92, -1.56, -0.38}, {0.94, 1.00, 0.89}, 0.406};
  const bool ok = Run(hmc, 2010) && Run(micromag, 2011);
  std::printf(ok ? "Tables 1 and 2 recovered on the ideal design (consistency of eqs 6-11\n"
                   "with the simulator, not a reproduction of the paper's measurement).\n"
                 : "MISMATCH with the paper's constants on the ideal design.\n");
  return ok ? 0 : 1;
}
