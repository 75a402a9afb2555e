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
  // Turntable step, deg.
  double step_deg = 1.0;
  // > 0: a samples-per-step scenario (accuracy_samples.md, issue 13): this
  // many samples per step whatever --samples-per-step says, at equal step
  // noise: the noise grid gives the noise of a step mean, each sample's
  // sigma is that times sqrt(n), and each step's standard deviation is
  // drawn as that of its n samples (n - 1 degrees of freedom), as the fits
  // see it in a real recording.
  int samples_per_step = 0;
  // > 0: partial coverage (free rotation, issue 13 item 8; the scenarios
  // partial, 90 deg, and partial45, 45 deg). Two thirds of
  // the samples have the field direction in sensor axes uniform over the
  // cap within cap_half_angle_deg of sensor +z (90: the hemisphere
  // u_z >= 0, a sensor never turned upside down), the last third on one
  // horizontal circle: the field in the sensor's x-y plane (u_z = 0, the
  // sensor's z axis held across the field) at equally spaced angles over
  // 360 deg. Random cap directions, drawn once with a fixed seed.
  double cap_half_angle_deg = 0.0;
  // With a cap: false leaves out the horizontal circle (every sample on the
  // cap).
  bool cap_circle = true;
  // > 0: this many free-rotation samples (else as many as the turntable
  // design has steps).
  int free_samples = 0;
};

// Where a scenario's rows go: accuracy_study.md, accuracy_trust.md
// (Scenario::trust) or accuracy_samples.md (Scenario::samples_per_step).
enum class ScenarioGroup { kStudy, kTrust, kSamples };
ScenarioGroup GroupOf(const Scenario& s);

// The samples per step of scenario `s` in a study run with
// `samples_per_step` (--samples-per-step).
int SamplesPerStep(const Scenario& s, int samples_per_step);

// The noise of one sample for grid value `noise`: the value itself, or for
// a samples-per-step scenario noise sqrt(n) (the grid is the step noise).
double SampleNoise(const Scenario& s, double noise, int samples_per_step);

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

// The field directions (unit vectors, sensor axes) of the partial-coverage
// design of `s` (Scenario::cap_half_angle_deg), `count` in all.
std::vector<Eigen::Vector3d> PartialCoverageDirections(const Scenario& s,
                                                        int count);

// The design with fresh Gaussian noise of `sigma_sample` per sample, drawn
// with `seed`. Step means get sigma_sample / sqrt(samples_per_step) (the mean
// of that many samples) and, with two or more samples, Step::stddev the
// sample standard deviation of that many: sigma_sample sqrt(chi^2_{n-1} /
// (n - 1)) per channel, independent of the mean (with one sample, which
// has none, sigma_sample itself: the rescaling of the closed forms reads
// it; the fits ignore the stddev of one-sample steps).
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
