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
#include "magcal/units.h"

namespace magcal::accuracy {

struct Scenario {
  std::string name;
  std::string description;
  DataKind kind = DataKind::kTurntable;
  SensorModel sensor;  // noise set per cell
  FieldModel field;    // the true field (inclination as at the site)
  double sweep_deg = 360.0;
  // The turntable axis vertical (field.axis_azimuth_deg unused): the field
  // stands its inclination out of the plane in which the table turns.
  bool axis_vertical = false;
  // A trust scenario (accuracy_trust.md): the estimators run with their
  // standard errors and determinacy tests (the library's defaults), and the
  // study counts their statuses and confidently wrong answers.
  bool trust = false;
};

// Every scenario, in the study's order.
std::vector<Scenario> AllScenarios();

// The field in the simulator's table axes (FieldModel::InTable: t1 the
// turntable axis, horizontal). For a vertical axis at inclination I: the
// axis north-south at inclination 90 deg - I, which splits the field into
// the same axial part F sin(I) and rotating part F cos(I) (the turn of the
// table's frame about its axis goes into the angle zeros).
FieldModel TableField(const Scenario& s);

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
