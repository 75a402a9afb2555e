// A program outside the magcal tree: simulate a turntable test, compute the
// sine-fit closed form, and check that the offset comes back.
#include <cmath>
#include <cstdio>

#include <magcal/magcal.h>

int main() {
  magcal::SimulatorOptions sim;
  sim.sensor.offset = Eigen::Vector3d(3.7, -1.3, 0.45);
  sim.samples_per_step = 1;
  const magcal::Dataset data = magcal::SimulateTurntable(sim);
  const magcal::ClosedFormResult r =
      magcal::ComputeClosedForm(data, magcal::ClosedFormMethod::kSineFit);
  const double err = (r.calibration.offset - sim.sensor.offset).norm();
  std::printf("consumer: offset error %.3g\n", err);
  return r.IsSolutionUsable() && err < 1e-9 ? 0 : 1;
}
