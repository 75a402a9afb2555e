// The paper's own 450 degree sweeps break eqs 6-7: the mean and RMS are only
// unbiased over whole turns. The least-squares sine fit against the known
// angle is unbiased for any sweep length (docs/MATH.md section 2).
#include <cmath>
#include <cstdio>

#include <magcal/magcal.h>

int main() {
  magcal::SimulatorOptions sim;
  sim.sensor.w.diagonal() << 1.0, 2.083, 1.639;  // an HMC2003-like sensor
  sim.sensor.offset << 13.39, 1.92, 1.55;
  sim.sensor.noise.setConstant(0.042);
  sim.samples_per_step = 100;
  sim.sweep_deg = 450.0;
  const magcal::Dataset data = magcal::SimulateTurntable(sim);

  std::printf("450 degree sweeps, offset error per channel (uT):\n");
  bool ok = true;
  for (auto method : {magcal::ClosedFormMethod::kLiteral,
                      magcal::ClosedFormMethod::kSineFit}) {
    const auto r = magcal::ComputeClosedForm(data, method);
    const Eigen::Vector3d err = r.calibration.offset - sim.sensor.offset;
    std::printf("  %-9s %9.4f %9.4f %9.4f\n", magcal::ToString(method), err(0),
                err(1), err(2));
    if (method == magcal::ClosedFormMethod::kSineFit) {
      ok = err.cwiseAbs().maxCoeff() < 0.01;  // noise alone: ~0.002 uT
    } else {
      ok = err.cwiseAbs().maxCoeff() > 1.0;  // the bias is several uT
      for (const auto& w : r.warnings)
        std::printf("  warning: %s\n", w.message.c_str());
    }
    if (!ok) break;
  }
  return ok ? 0 : 1;
}
