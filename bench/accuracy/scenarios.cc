// The accuracy study's scenarios (scenarios.h): sensors, fields, designs.
#include "accuracy/scenarios.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <random>
#include <string>

namespace magcal::accuracy {
namespace {

// Offsets of a few uT, scale factors that differ by several percent.
SensorModel OrthogonalSensor() {
  SensorModel s;
  s.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  s.offset << 3.719, -1.284, 0.4517;
  return s;
}

// The same with about 1 deg of non-orthogonality and misalignment: rows of
// W tilted by 5-10 mrad (neither triangular nor symmetric).
SensorModel NonOrthogonalSensor() {
  SensorModel s = OrthogonalSensor();
  Eigen::Matrix3d n;
  // clang-format off
  n << 1.0, 0.0087, -0.0061,
       0.0094, 1.0, 0.0072,
       -0.0053, 0.0101, 1.0;
  // clang-format on
  s.w = s.w * n;
  return s;
}

// n samples per 2 deg step at the same step noise (issue 13 item 8): how
// the fits' weights fare when each step's own standard deviation rests on
// n - 1 degrees of freedom.
void AddSamplesScenarios(std::vector<Scenario>* v) {
  for (const int n : {1, 2, 4, 10, 100}) {
    const std::string count = std::to_string(n);
    Scenario s;
    s.name = "samples" + count;
    s.description = "3 x 360 deg in 2 deg steps of " + count +
                    " sample(s), axis east-west, ~1 deg non-orthogonality";
    s.sensor = NonOrthogonalSensor();
    s.field.axis_azimuth_deg = 90.0;
    s.step_deg = 2.0;
    s.samples_per_step = n;
    v->push_back(s);
  }
}

// Free rotation over one side of the sphere plus one horizontal circle
// (issue 13 item 8): the data of a sensor that is never turned upside
// down, as a hand-held recording often is. Two readings of "a 90 deg cap":
// the field within 90 deg of sensor +z (the hemisphere) and a cap 90 deg
// across (within 45 deg).
void AddPartialScenarios(std::vector<Scenario>* v) {
  const struct {
    const char* name;
    double half_angle_deg;
    const char* cap;
  } caps[] = {{"partial", 90.0, "within 90 deg of sensor +z (the hemisphere)"},
              {"partial45", 45.0, "within 45 deg of sensor +z (a cap 90 deg "
                                  "across)"}};
  for (const auto& c : caps) {
    Scenario s;
    s.name = c.name;
    s.description =
        std::string("partial coverage: free rotation with the field ") +
        c.cap +
        " for 2/3 of the samples (uniform over the cap), plus one circle in "
        "the sensor's x-y plane for 1/3 (equally spaced), as many samples as "
        "free, ~1 deg non-orthogonality";
    s.sensor = NonOrthogonalSensor();
    s.kind = DataKind::kFreeRotation;
    s.cap_half_angle_deg = c.half_angle_deg;
    v->push_back(s);
  }
  // Issue 28 item 4: a hemisphere alone, 300 samples, a sensor 1-2 deg
  // non-orthogonal with sensitivities 7 % apart: the full model is not
  // determined, and the smaller one it falls back to must not be
  // confidently wrong (a trust scenario).
  Scenario h;
  h.name = "hemisphere";
  h.description =
      "partial coverage: 300 free-rotation samples with the field within 90 deg of "
      "sensor +z (uniform over the hemisphere, no circle), sensitivities 7 % apart, "
      "1-2 deg non-orthogonality";
  h.sensor.w << 1.0731, 0.0213, -0.0147, 0.0089, 0.9418, 0.0311, -0.0262, 0.0175, 1.1123;
  h.sensor.offset << 13.7, -21.3, 7.45;
  h.kind = DataKind::kFreeRotation;
  h.cap_half_angle_deg = 90.0;
  h.cap_circle = false;
  h.free_samples = 300;
  h.trust = true;
  v->push_back(h);
}

}  // namespace

std::vector<Eigen::Vector3d> PartialCoverageDirections(const Scenario& s,
                                                        int count) {
  std::mt19937_64 rng(0x5eed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int circle = s.cap_circle ? count / 3 : 0;
  const double cos_cap = std::cos(s.cap_half_angle_deg * kDegToRad);
  std::vector<Eigen::Vector3d> u;
  u.reserve(static_cast<std::size_t>(count));
  // Uniform over the cap's area: z uniform in [cos_cap, 1] (Archimedes),
  // the azimuth uniform.
  for (int i = 0; i < count - circle; ++i) {
    const double z = cos_cap + (1.0 - cos_cap) * uniform(rng);
    const double phi = 2.0 * kPi * uniform(rng);
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    u.emplace_back(rho * std::cos(phi), rho * std::sin(phi), z);
  }
  for (int i = 0; i < circle; ++i) {
    const double phi = 2.0 * kPi * i / circle;
    u.emplace_back(std::cos(phi), std::sin(phi), 0.0);
  }
  return u;
}

std::vector<Scenario> AllScenarios() {
  std::vector<Scenario> v;
  auto add = [&](const char* name, const char* description, SensorModel sensor,
                 double azimuth_deg, double sweep_deg, DataKind kind) {
    Scenario s;
    s.name = name;
    s.description = description;
    s.sensor = sensor;
    s.field.axis_azimuth_deg = azimuth_deg;
    s.sweep_deg = sweep_deg;
    s.kind = kind;
    v.push_back(s);
  };
  add("seed", "3 x 360 deg, axis east-west, orthogonal sensor",
      OrthogonalSensor(), 90.0, 360.0, DataKind::kTurntable);
  add("sweep450",
      "3 x 450 deg (the paper's own sweeps), axis east-west, orthogonal sensor",
      OrthogonalSensor(), 90.0, 450.0, DataKind::kTurntable);
  add("nonorth1", "3 x 360 deg, axis east-west, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 90.0, 360.0, DataKind::kTurntable);
  add("axis45", "3 x 360 deg, axis 45 deg from north, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 45.0, 360.0, DataKind::kTurntable);
  add("axis_ns", "3 x 360 deg, axis north-south, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 0.0, 360.0, DataKind::kTurntable);
  add("free",
      "free rotation, uniformly random orientations, as many samples, ~1 deg "
      "non-orthogonality",
      NonOrthogonalSensor(), 90.0, 360.0, DataKind::kFreeRotation);
  // The turntable axis vertical at high inclination (issue 13): the field
  // near the axis, its rotating part F cos(I) small. Which estimators say
  // that the data do not suffice, and which answer confidently and wrongly
  // (accuracy_trust.md).
  const struct {
    const char* name;
    double inclination_deg;
    const char* description;
  } vertical[] = {
      {"axis_vertical70", 70.0,
       "3 x 360 deg, axis vertical, inclination 70 deg (the field 20 deg "
       "from the axis), ~1 deg non-orthogonality"},
      {"axis_vertical85", 85.0,
       "3 x 360 deg, axis vertical, inclination 85 deg (the field 5 deg "
       "from the axis), ~1 deg non-orthogonality"},
      {"axis_vertical89", 89.0,
       "3 x 360 deg, axis vertical, inclination 89 deg (the field 1 deg "
       "from the axis), ~1 deg non-orthogonality"},
  };
  for (const auto& c : vertical) {
    add(c.name, c.description, NonOrthogonalSensor(), 0.0, 360.0,
        DataKind::kTurntable);
    v.back().field.inclination_deg = c.inclination_deg;
    v.back().axis_vertical = true;
    v.back().trust = true;
  }
  AddPartialScenarios(&v);
  AddSamplesScenarios(&v);
  return v;
}

ScenarioGroup GroupOf(const Scenario& s) {
  if (s.trust) return ScenarioGroup::kTrust;
  return s.samples_per_step > 0 ? ScenarioGroup::kSamples
                                : ScenarioGroup::kStudy;
}

int SamplesPerStep(const Scenario& s, int samples_per_step) {
  return s.samples_per_step > 0 ? s.samples_per_step : samples_per_step;
}

double SampleNoise(const Scenario& s, double noise, int samples_per_step) {
  if (s.samples_per_step <= 0) return noise;
  return noise *
         std::sqrt(static_cast<double>(SamplesPerStep(s, samples_per_step)));
}

FieldModel TableField(const Scenario& s) {
  if (!s.axis_vertical) return s.field;
  FieldModel f = s.field;
  f.axis_azimuth_deg = 0.0;
  f.inclination_deg = 90.0 - s.field.inclination_deg;
  return f;
}

Dataset CleanDesign(const Scenario& s, int samples_per_step) {
  if (s.kind == DataKind::kFreeRotation) {
    SensorModel clean = s.sensor;
    clean.noise.setZero();
    // As many samples as the turntable design has.
    const int count = s.free_samples > 0
                          ? s.free_samples
                          : 3 * static_cast<int>(std::lround(s.sweep_deg)) * samples_per_step;
    if (s.cap_half_angle_deg <= 0.0)
      return SimulateFreeRotation(clean, s.field.magnitude, count, 0x5eed);
    Dataset d;
    d.kind = DataKind::kFreeRotation;
    d.source = "simulated";
    for (const Eigen::Vector3d& u : PartialCoverageDirections(s, count)) {
      Sample sample;
      sample.b = clean.Reading(s.field.magnitude * u);
      d.samples.push_back(sample);
    }
    return d;
  }
  SimulatorOptions sim;
  sim.sensor = s.sensor;
  sim.sensor.noise.setZero();
  sim.field = TableField(s);
  sim.sweep_deg = s.sweep_deg;
  sim.step_deg = s.step_deg;
  sim.samples_per_step = 1;
  Dataset d = SimulateTurntable(sim);
  for (Step& step : d.steps) step.count = samples_per_step;
  return d;
}

Dataset NoisyCopy(const Dataset& clean, double sigma_sample,
                  int samples_per_step, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Dataset d = clean;
  const double sigma_step =
      sigma_sample / std::sqrt(static_cast<double>(samples_per_step));
  const int dof = samples_per_step - 1;
  std::chi_squared_distribution<double> chi_square(std::max(dof, 1));
  for (Step& s : d.steps) {
    for (int j = 0; j < 3; ++j) s.mean(j) += sigma_step * normal(rng);
    // One sample has no spread; its stddev is the true sigma, which only
    // the closed forms' rescaling reads (estimators.cc, RescaleToField).
    s.stddev = Eigen::Vector3d::Constant(sigma_sample);
    if (dof < 1) continue;
    for (int j = 0; j < 3; ++j) {
      s.stddev(j) = sigma_sample * std::sqrt(chi_square(rng) / dof);
    }
  }
  for (Sample& s : d.samples) {
    for (int j = 0; j < 3; ++j) s.b(j) += sigma_sample * normal(rng);
  }
  return d;
}

HeadingSwing MakeSwing(const Scenario& s) {
  HeadingSwing swing;
  const double inc = s.field.inclination_deg * kDegToRad;
  // Field in north-east-down axes.
  const Eigen::Vector3d f_ned =
      s.field.magnitude * Eigen::Vector3d(std::cos(inc), 0.0, std::sin(inc));
  for (int i = 0; i < 360; ++i) {
    const double psi = i * kDegToRad;
    // Body axes turned by psi about down: B_body = Rz(-psi) f_ned.
    const Eigen::Vector3d b_body =
        Eigen::AngleAxisd(-psi, Eigen::Vector3d::UnitZ()) * f_ned;
    swing.readings.push_back(s.sensor.w * b_body + s.sensor.offset);
    swing.heading_rad.push_back(std::atan2(-b_body(1), b_body(0)));
  }
  return swing;
}

}  // namespace magcal::accuracy
