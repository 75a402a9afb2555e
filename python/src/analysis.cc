// The simulators, the Allan deviation and the Cramer-Rao bounds.
#include <string>
#include <vector>

#include "bindings.h"
#include "magcal/allan.h"
#include "magcal/crlb.h"
#include "magcal/simulator.h"
#include "magcal/units.h"

namespace magcal::python {

using namespace pybind11::literals;

namespace {

FieldModel FieldFromArgs(py::handle field, py::handle inclination_deg, py::handle azimuth_deg) {
  FieldModel f;
  f.magnitude = Finite(field, "field");
  if (!(f.magnitude > 0.0)) throw py::value_error("field must be positive");
  f.inclination_deg = Finite(inclination_deg, "inclination_deg");
  f.axis_azimuth_deg = Finite(azimuth_deg, "azimuth_deg");
  return f;
}

std::array<double, 3> AngleZeros(py::handle angle_zero_deg) {
  const Eigen::Vector3d z = Vector3(angle_zero_deg, "angle_zero_deg", true);
  return {z(0), z(1), z(2)};
}

std::uint64_t Seed(long long seed) {
  if (seed < 0) throw py::value_error("seed must not be negative");
  return static_cast<std::uint64_t>(seed);
}

Dataset SimulateTurntableArgs(py::handle matrix, py::handle offset, py::handle noise,
                              py::handle k2, py::handle k3, py::handle field,
                              py::handle inclination_deg, py::handle azimuth_deg,
                              const std::string& sweeps, double sweep_deg, double step_deg,
                              double start_deg, bool repeat_end_point, int samples_per_step,
                              py::handle angle_zero_deg, bool keep_samples, long long seed) {
  SimulatorOptions o;
  o.sensor = SensorFromArgs(matrix, offset, noise, k2, k3);
  o.field = FieldFromArgs(field, inclination_deg, azimuth_deg);
  o.sweeps = sweeps;
  o.sweep_deg = sweep_deg;
  o.step_deg = step_deg;
  o.start_deg = start_deg;
  o.repeat_end_point = repeat_end_point;
  o.samples_per_step = samples_per_step;
  o.angle_zero_deg = AngleZeros(angle_zero_deg);
  o.keep_samples = keep_samples;
  o.seed = Seed(seed);
  py::gil_scoped_release release;
  return SimulateTurntable(o);  // std::invalid_argument -> ValueError
}

Dataset SimulateFreeArgs(int count, py::handle matrix, py::handle offset, py::handle noise,
                         py::handle k2, py::handle k3, py::handle field, long long seed) {
  if (count < 1) throw py::value_error("count must be at least 1");
  const SensorModel s = SensorFromArgs(matrix, offset, noise, k2, k3);
  const double f = Finite(field, "field");
  if (!(f > 0.0)) throw py::value_error("field must be positive");
  const std::uint64_t sd = Seed(seed);
  py::gil_scoped_release release;
  return SimulateFreeRotation(s, f, count, sd);
}

AllanResult AllanArgs(py::handle b, double rate_hz, py::handle taus, int min_clusters) {
  const py::array_t<double> field = FieldArray(b, "b");
  AllanOptions o;
  o.rate_hz = rate_hz;
  o.min_clusters = min_clusters;
  if (!taus.is_none()) {
    const py::array_t<double> tau_array = FloatArray(taus, "taus", 1, 0);
    auto t = tau_array.unchecked<1>();
    for (py::ssize_t i = 0; i < t.shape(0); ++i) o.tau_s.push_back(t(i));
  }
  std::string error;
  if (!o.IsValid(&error)) throw py::value_error(error);
  py::gil_scoped_release release;
  auto r = field.unchecked<2>();
  Eigen::MatrixX3d samples(r.shape(0), 3);
  for (py::ssize_t i = 0; i < r.shape(0); ++i) samples.row(i) = Row(r, i).transpose();
  return ComputeAllan(samples, o);
}

CramerRaoOptions BoundOptions(py::handle observation_noise) {
  CramerRaoOptions o;
  if (!observation_noise.is_none()) {
    o.observation_noise = Vector3(observation_noise, "observation_noise", true);
  }
  return o;
}

CramerRaoBound NormOnlyArgs(const Dataset& design, py::handle matrix, py::handle offset,
                            py::handle noise, py::handle observation_noise) {
  const SensorModel s = SensorFromArgs(matrix, offset, noise, py::none(), py::none());
  const CramerRaoOptions o = BoundOptions(observation_noise);
  py::gil_scoped_release release;
  return NormOnlyBound(s, design, o);
}

CramerRaoBound KnownAngleArgs(const Dataset& design, py::handle matrix, py::handle offset,
                              py::handle noise, py::handle field, py::handle inclination_deg,
                              py::handle azimuth_deg, py::handle angle_zero_deg,
                              bool estimate_angle_zeros, bool estimate_field,
                              py::handle observation_noise) {
  const SensorModel s = SensorFromArgs(matrix, offset, noise, py::none(), py::none());
  const FieldModel f = FieldFromArgs(field, inclination_deg, azimuth_deg);
  CramerRaoOptions o = BoundOptions(observation_noise);
  o.angle_zero_deg = AngleZeros(angle_zero_deg);
  o.estimate_angle_zeros = estimate_angle_zeros;
  o.estimate_field = estimate_field;
  py::gil_scoped_release release;
  return KnownAngleBound(s, f, design, o);
}

py::array_t<long long> ToIntArray(const std::vector<std::int64_t>& v) {
  py::array_t<long long> a(static_cast<py::ssize_t>(v.size()));
  auto w = a.mutable_unchecked<1>();
  for (std::size_t i = 0; i < v.size(); ++i) w(static_cast<py::ssize_t>(i)) = v[i];
  return a;
}

constexpr const char* kSensorDoc = R"doc(
The sensor (b = W B + o, then y_j + k2_j y_j^2 + k3_j y_j^3 per channel, then
noise): matrix W (3, 3) (identity when None), offset o (3,) in raw units,
noise the 1-sigma noise of one sample (a number or (3,)), k2, k3 the
nonlinearity (a number or (3,)).)doc";

}  // namespace

void BindAnalysis(py::module_& m) {
  m.def("simulate_turntable", &SimulateTurntableArgs, py::kw_only(), "matrix"_a = py::none(),
        "offset"_a = py::none(), "noise"_a = 0.0, "k2"_a = py::none(), "k3"_a = py::none(),
        "field"_a = 48.5, "inclination_deg"_a = 64.0, "azimuth_deg"_a = 90.0,
        "sweeps"_a = "xyz", "sweep_deg"_a = 360.0, "step_deg"_a = 1.0, "start_deg"_a = 0.0,
        "repeat_end_point"_a = false, "samples_per_step"_a = 100,
        "angle_zero_deg"_a = 0.0, "keep_samples"_a = false, "seed"_a = 1,
        (std::string(R"doc(
The multi-position turntable test (`magcal simulate`; docs/MATH.md section
2), as a turntable Dataset: for each sweep of `sweeps` in order, the table
angles start_deg + i step_deg over sweep_deg, samples_per_step samples at
each, in the field of magnitude `field` (inclination_deg, the table axis at
azimuth_deg from north). angle_zero_deg: each sweep's angle zero (a number
or (3,)). keep_samples keeps the raw samples (Dataset.samples). The same
numbers as the program from the same seed.
)doc") + kSensorDoc).c_str());
  m.def("simulate_free", &SimulateFreeArgs, "count"_a, py::kw_only(), "matrix"_a = py::none(),
        "offset"_a = py::none(), "noise"_a = 0.0, "k2"_a = py::none(), "k3"_a = py::none(),
        "field"_a = 48.5, "seed"_a = 1,
        (std::string(R"doc(
Free rotation (`magcal simulate --free N`): `count` readings in uniformly
random orientations of a field of magnitude `field`, as a free-rotation
Dataset.
)doc") + kSensorDoc).c_str());

  py::class_<AllanResult>(m, "AllanResult", R"doc(
The Allan deviation of a static record per channel (docs/MATH.md section 7).
)doc")
      .def_property_readonly("tau_s", [](const AllanResult& r) { return ToArray(r.tau_s); },
                             "The taus evaluated, s, (K,): m / rate_hz.")
      .def_property_readonly("m", [](const AllanResult& r) { return ToIntArray(r.m); },
                             "The averaging factors, (K,).")
      .def_property_readonly("oadev", [](const AllanResult& r) { return ToArray(r.oadev); },
                             "The overlapping deviation, (3, K), input units.")
      .def_property_readonly("adev", [](const AllanResult& r) { return ToArray(r.adev); },
                             "The non-overlapping deviation of the paper's eq 12, (3, K).")
      .def_property_readonly("white_noise",
                             [](const AllanResult& r) { return ToArray(r.white_noise); },
                             "The overlapping deviation at tau0, (3,): the noise of one "
                             "sample for white noise.")
      .def_property_readonly(
          "white_noise_density",
          [](const AllanResult& r) { return ToArray(r.white_noise_density); },
          "white_noise sqrt(tau0), (3,), input units sqrt(s).")
      .def_property_readonly(
          "index_at_min",
          [](const AllanResult& r) {
            return py::make_tuple(r.index_at_min(0), r.index_at_min(1), r.index_at_min(2));
          },
          "Per channel, the index into tau_s of the minimum overlapping deviation.")
      .def_readonly("recommended_samples_per_step", &AllanResult::recommended_samples_per_step,
                    "m at the minimum of the summed overlapping variance.")
      .def_readonly("minimum_found", &AllanResult::minimum_found,
                    "False when that minimum is the last tau (a lower bound only).")
      .def_readonly("samples", &AllanResult::samples, "The samples of the record.")
      .def_readonly("rate_hz", &AllanResult::rate_hz, "The sample rate, Hz.");

  m.def("allan", &AllanArgs, "b"_a, "rate_hz"_a, "taus"_a = py::none(), py::kw_only(),
        "min_clusters"_a = 8, R"doc(
The Allan deviation (overlapping and eq 12's non-overlapping) of a static
record b, (n, 3) float64 in time order, sampled at rate_hz: at the taus
given (s, each rounded to a multiple of 1 / rate_hz), or on the octave grid
down to min_clusters clusters (`magcal allan`). Raises ValueError for a bad
array, a rate that is not positive, fewer than 3 samples or a tau out of
range. The GIL is released while it is computed.
)doc");

  py::class_<CramerRaoBound>(m, "CramerRaoBound", R"doc(
A Cramer-Rao bound (docs/MATH.md section 5): one standard deviation per
gauge-free quantity, the covariance and the Fisher information.
)doc")
      .def_property_readonly(
          "offset_std", [](const CramerRaoBound& b) { return ToArray(b.stddev.offset); },
          "Offset o, (3,), raw units.")
      .def_property_readonly(
          "sensitivity_std",
          [](const CramerRaoBound& b) { return ToArray(b.stddev.sensitivity); },
          "Sensitivities s_j, (3,), raw units per field unit.")
      .def_property_readonly(
          "nonorthogonality_std_deg",
          [](const CramerRaoBound& b) {
            return ToArray(Eigen::Vector3d(b.stddev.nonorthogonality_rad * kRadToDeg));
          },
          "Non-orthogonality angles xy, xz, yz, (3,), degrees.")
      .def_property_readonly(
          "relative_sensitivity_std",
          [](const CramerRaoBound& b) { return ToArray(b.relative_sensitivity_stddev); },
          "Relative sensitivities s_j / mean(s), (3,).")
      .def_property_readonly(
          "misalignment_std_deg",
          [](const CramerRaoBound& b) {
            return ToArray(Eigen::Vector3d(b.misalignment_stddev_rad * kRadToDeg));
          },
          "Misalignment rotation vector, (3,), degrees (NaN for the norm-only bound).")
      .def_property_readonly(
          "covariance", [](const CramerRaoBound& b) { return ToArray(b.covariance); },
          "The bound on the covariance of the gauge-free vector, (15, 15): o, s, "
          "non-orthogonality (rad), relative s, misalignment (rad).")
      .def_property_readonly(
          "information", [](const CramerRaoBound& b) { return ToArray(b.information); },
          "The Fisher information in the chart.")
      .def_readonly("chart", &CramerRaoBound::chart, "The chart's parameter names.")
      .def_readonly("observations", &CramerRaoBound::observations,
                    "Observations used (steps or samples).")
      .def_property_readonly(
          "status", [](const CramerRaoBound& b) { return std::string(ToString(b.status)); },
          "'success', 'singular' or 'not_run'.")
      .def_readonly("message", &CramerRaoBound::message, "Why, when not 'success'.")
      .def_property_readonly("usable", &CramerRaoBound::IsSolutionUsable,
                             "True when the bound was computed.")
      .def("__repr__", [](const CramerRaoBound& b) {
        return "<magcal.CramerRaoBound " + b.BriefReport() + ">";
      });

  m.def("crlb_norm_only", &NormOnlyArgs, "design"_a, py::kw_only(), "matrix"_a = py::none(),
        "offset"_a = py::none(), "noise"_a = py::none(), "observation_noise"_a = py::none(),
        R"doc(
The norm-only bound (eq 2, |M (b - o)| = F) of a design: `design` a Dataset of
noise-free readings of the sensor (turntable steps, or free-rotation samples),
e.g. simulate_turntable(..., noise=0). matrix W, offset o: the sensor; noise
the noise of one sample (a number or (3,)), divided by sqrt(count) for a
step, or observation_noise the noise of one observation directly. Raises
ValueError for an empty design, a singular W or no noise.
)doc");
  m.def("crlb_known_angle", &KnownAngleArgs, "design"_a, py::kw_only(),
        "matrix"_a = py::none(), "offset"_a = py::none(), "noise"_a = py::none(),
        "field"_a = 48.5, "inclination_deg"_a = 64.0, "azimuth_deg"_a = 90.0,
        "angle_zero_deg"_a = 0.0, "estimate_angle_zeros"_a = true, "estimate_field"_a = true,
        "observation_noise"_a = py::none(), R"doc(
The known-angle bound of turntable data (b = W R_k(-theta) C_k f + o): the
design's steps give sweeps, angles and counts; the sensor (matrix, offset,
noise) and the field (field, inclination_deg, azimuth_deg) the truth.
estimate_angle_zeros: the encoder's zeros are unknown (angle_zero_deg their
truth); estimate_field: the field's direction is estimated. Raises
ValueError for data that are not turntable data or no noise.
)doc");
}

}  // namespace magcal::python
