// magcal.Calibration and the pipeline call behind magcal.calibrate: the
// library's Calibrate and the program's JSON view of its results
// (src/cli/views/json_view.h), so that the result is the program's JSON.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "cli/views/json_view.h"
#include "magcal/calibration.h"
#include "magcal/pipeline.h"

namespace magcal::python {

using namespace pybind11::literals;

namespace {

// The JSON as Python objects: the values `magcal calibrate --json` writes
// and json.load reads back (NaN and infinities, written as null, are None).
py::object JsonToPython(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: {
      const double v = j.get<double>();
      return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none());
    }
    case nlohmann::json::value_t::string:
      return py::str(j.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const nlohmann::json& e : j) list.append(JsonToPython(e));
      return std::move(list);
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (auto it = j.begin(); it != j.end(); ++it) {
        dict[py::str(it.key())] = JsonToPython(it.value());
      }
      return std::move(dict);
    }
    default:
      return py::none();
  }
}

// A string option given as a Python object (robust may be None too).
std::string Text(py::handle obj, const char* name) {
  if (!py::isinstance<py::str>(obj)) {
    throw py::value_error(std::string(name) + " must be a string or None; got " +
                          py::repr(obj).cast<std::string>());
  }
  return obj.cast<std::string>();
}

Calibration MakeCalibration(py::handle matrix, py::handle offset) {
  Calibration c;
  if (!matrix.is_none()) c.matrix = Matrix3(matrix, "matrix");
  if (!offset.is_none()) c.offset = Vector3(offset, "offset", false);
  return c;
}

py::array Apply(const Calibration& c, py::handle b) {
  if (py::isinstance<py::array>(b) && py::reinterpret_borrow<py::array>(b).ndim() == 1) {
    return ToArray(c.Apply(Vector3(b, "b", false)));
  }
  const py::array_t<double> in = FieldArray(b, "b", true);
  const py::ssize_t n = in.shape(0);
  py::array_t<double> out({n, py::ssize_t{3}});
  auto r = in.unchecked<2>();
  auto w = out.mutable_unchecked<2>();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) {
      const Eigen::Vector3d v = c.Apply(Row(r, i));
      w(i, 0) = v(0);
      w(i, 1) = v(1);
      w(i, 2) = v(2);
    }
  }
  return std::move(out);
}

// The pipeline: options from the keywords (each enum by its FromString),
// Calibrate and ToJson with the GIL released. Returns (the JSON as a dict,
// the chosen calibration's M and o or None, the stage timings, the Allan
// deviation of the static record or None).
py::tuple RunCalibrate(const Dataset& data, const std::string& method, py::handle field,
                       const std::string& gauge, py::handle robust,
                       const std::string& bias_correction, const std::string& model,
                       bool fallback, const std::string& weighting,
                       const std::string& binning, bool reverse_angles, int threads,
                       py::handle static_record, py::handle static_rate_hz) {
  CalibrateOptions o;
  o.method = ParseEnum<CalibrationMethod>("method", method, CalibrationMethodFromString,
                                          {CalibrationMethod::kFit, CalibrationMethod::kSineFit,
                                           CalibrationMethod::kLiteral,
                                           CalibrationMethod::kEllipsoid,
                                           CalibrationMethod::kTurntable, CalibrationMethod::kAll});
  if (!field.is_none()) {
    o.field_magnitude = Finite(field, "field");
    if (!(o.field_magnitude > 0.0)) {
      throw py::value_error("field must be positive (the local field magnitude in the "
                            "readings' units), or None for F = 1");
    }
  }
  o.gauge = ParseEnum<Gauge>("gauge", gauge, GaugeFromString,
                             {Gauge::kUpperTriangular, Gauge::kSymmetric});
  o.robust = robust.is_none()
                 ? RobustLoss::kNone
                 : ParseEnum<RobustLoss>("robust", Text(robust, "robust"),
                                         RobustLossFromString,
                                         {RobustLoss::kNone, RobustLoss::kHuber,
                                          RobustLoss::kCauchy},
                                         " (or None)");
  o.fit.bias_correction = ParseEnum<BiasCorrection>("bias_correction", bias_correction,
                                                BiasCorrectionFromString,
                                                {BiasCorrection::kAuto, BiasCorrection::kAnalytic,
                                                 BiasCorrection::kBootstrap,
                                                 BiasCorrection::kNone});
  o.fit.model = ParseEnum<FitModel>("model", model, FitModelFromString,
                                    {FitModel::kFull, FitModel::kDiagonal, FitModel::kSphere,
                                     FitModel::kOffsetOnly});
  if (o.fit.model == FitModel::kOffsetOnly && !(o.field_magnitude > 0.0)) {
    throw py::value_error(
        "model='offset_only' holds M = I, the readings in the field's units, and needs "
        "the field they should have: give field=F");
  }
  o.fit.fallback = fallback;
  o.step_weighting = ParseEnum<StepWeighting>("weighting", weighting,
                                              StepWeightingFromString,
                                              {StepWeighting::kAuto, StepWeighting::kPooled,
                                               StepWeighting::kPerStep});
  o.fit.binning = ParseEnum<Binning>("binning", binning, BinningFromString,
                                 {Binning::kAuto, Binning::kOn, Binning::kOff});
  o.turntable.reverse_angles = reverse_angles;
  if (threads < 0) throw py::value_error("threads must not be negative (0: every core)");
  o.num_threads = threads;
  if (!static_record.is_none()) {
    const py::array_t<double> rec = FieldArray(static_record, "static_record");
    if (static_rate_hz.is_none()) {
      throw py::value_error("static_record needs static_rate_hz, its sample rate in Hz");
    }
    o.static_rate_hz = Finite(static_rate_hz, "static_rate_hz");
    if (!(o.static_rate_hz > 0.0)) throw py::value_error("static_rate_hz must be positive");
    auto r = rec.unchecked<2>();
    o.static_record.reserve(static_cast<std::size_t>(r.shape(0)));
    for (py::ssize_t i = 0; i < r.shape(0); ++i) o.static_record.push_back(Row(r, i));
  }

  CalibrateResults results;
  nlohmann::json json;
  {
    py::gil_scoped_release release;
    results = Calibrate(data, o);
    json = cli::ToJson(results);
  }
  py::object matrix = py::none(), offset = py::none();
  if (results.calibration) {
    matrix = ToArray(results.calibration->calibration.matrix);
    offset = ToArray(results.calibration->calibration.offset);
  }
  py::dict timings;
  for (const auto& [stage, seconds] : results.timings) timings[py::str(stage)] = seconds;
  py::object allan = py::none();
  if (results.allan) allan = py::cast(std::move(*results.allan));
  return py::make_tuple(JsonToPython(json), matrix, offset, timings, allan);
}

}  // namespace

void BindCalibrate(py::module_& m) {
  py::class_<Calibration>(m, "Calibration", R"doc(
The calibration of docs/MATH.md section 1: the true field is B = M (b - o)
for a raw reading b, M = W^-1 the inverse of the sensor matrix, o the
offset in raw units; the paper's eq 1 B = M b + b0 holds with b0 = -M o
(`bias`).
)doc")
      .def(py::init(&MakeCalibration), "matrix"_a = py::none(), "offset"_a = py::none(),
           "A calibration from M ((3, 3), identity when None) and o ((3,), zero when None).")
      .def_property_readonly(
          "matrix", [](const Calibration& c) { return ToArray(c.matrix); },
          "M, (3, 3) (a copy).")
      .def_property_readonly(
          "offset", [](const Calibration& c) { return ToArray(c.offset); },
          "o, (3,), raw units (a copy).")
      .def_property_readonly(
          "bias", [](const Calibration& c) { return ToArray(c.Bias()); },
          "b0 = -M o, (3,), the additive constant of eq 1.")
      .def_property_readonly(
          "sensor_matrix", [](const Calibration& c) { return ToArray(c.SensorMatrix()); },
          "W = M^-1, (3, 3).")
      .def("apply", &Apply, "b"_a, R"doc(
The calibrated field M (b - o) of raw readings: b of shape (n, 3) gives
(n, 3), b of shape (3,) gives (3,). b must be float64 (read in place, any
strides) and finite; ValueError otherwise. The GIL is released over the rows.
)doc")
      .def("__repr__", [](const Calibration& c) {
        std::string s = "<magcal.Calibration matrix ";
        s += py::str(ToArray(c.matrix).attr("tolist")()).cast<std::string>();
        s += ", offset " + py::str(ToArray(c.offset).attr("tolist")()).cast<std::string>() + ">";
        return s;
      });

  m.def("_calibrate", &RunCalibrate, "data"_a, "method"_a, "field"_a, "gauge"_a, "robust"_a,
        "bias_correction"_a, "model"_a, "fallback"_a, "weighting"_a, "binning"_a,
        "reverse_angles"_a, "threads"_a, "static_record"_a, "static_rate_hz"_a,
        "The pipeline behind magcal.calibrate: (JSON dict, M or None, o or None, timings, "
        "AllanResult or None).");
}

}  // namespace magcal::python
