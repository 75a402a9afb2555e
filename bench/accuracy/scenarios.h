// The accuracy study's scenarios: the designs (turntable sweeps or free
// rotation) and the true sensors and fields the estimators are judged by.
#ifndef MAGCAL_BENCH_ACCURACY_SCENARIOS_H_
#define MAGCAL_BENCH_ACCURACY_SCENARIOS_H_

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "magcal/simulator.h"
#include "magcal/sweep_data.h"

namespace magcal::accuracy {

inline constexpr double kDegToRad = M_PI / 180.0;

struct Scenario {
  std::string name;
  std::string description;
  DataKind kind = DataKind::kTurntable;
  SensorModel sensor;  // noise set per cell
  FieldModel field;
  double sweep_deg = 360.0;
};

// Every scenario, in the study's order.
std::vector<Scenario> AllScenarios();

// The fixed design of a scenario: noise-free steps (each of
// `samples_per_step` samples) or, for free rotation, as many noise-free
// samples as the turntable design has, at orientations drawn once with a
// fixed seed.
Dataset CleanDesign(const Scenario& s, int samples_per_step);

// The design with fresh Gaussian noise of `sigma_sample` per sample, drawn
// with `seed`. Step means get sigma_sample / sqrt(samples_per_step) (the mean
// of that many samples) and Step::stddev = sigma_sample.
Dataset NoisyCopy(const Dataset& clean, double sigma_sample,
                  int samples_per_step, std::uint64_t seed);

// The level swing the heading error is measured on: the sensor level (z
// down), turned through 360 one-degree headings in the scenario's field;
// the true headings and the true sensor's noise-free readings.
struct HeadingSwing {
  std::vector<Eigen::Vector3d> readings;
  std::vector<double> heading_rad;
};

HeadingSwing MakeSwing(const Scenario& s);

}  // namespace magcal::accuracy

#endif  // MAGCAL_BENCH_ACCURACY_SCENARIOS_H_
