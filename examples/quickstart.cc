// The library in a few lines: read turntable data (or simulate it), compute
// the paper's constants, and apply the calibration B = M (b - o).
#include <cstdio>

#include <magcal/magcal.h>

int main(int argc, char** argv) {
  magcal::Dataset data;
  if (argc > 1) {
    data = magcal::ReadCsv(argv[1]);  // throws magcal::InputError on bad input
  } else {
    magcal::SimulatorOptions sim;
    sim.sensor.offset << 2.5, -1.7, 0.8;
    sim.sensor.noise.setConstant(0.05);
    data = magcal::SimulateTurntable(sim);
  }
  const magcal::ClosedFormResult r =
      magcal::ComputeClosedForm(data, magcal::ClosedFormMethod::kSineFit);
  if (!r.IsSolutionUsable()) {
    std::fprintf(stderr, "no calibration: %s\n", r.message.c_str());
    return 1;
  }
  const magcal::Calibration& cal = r.calibration;
  const Eigen::Vector3d b0 = cal.Bias();
  std::printf("offset o  = %.4f %.4f %.4f\n", cal.offset(0), cal.offset(1), cal.offset(2));
  std::printf("b0 = -M o = %.4f %.4f %.4f\n", b0(0), b0(1), b0(2));
  const Eigen::Vector3d field = cal.Apply(data.steps.front().mean);
  std::printf("first step calibrated: %.3f %.3f %.3f (|B| = %.3f)\n", field(0),
              field(1), field(2), field.norm());
  return 0;
}
