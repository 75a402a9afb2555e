// magcal.fit_imu: the magnetometer calibrated with its accelerometer
// (magcal/imu_fit.h), and its result, magcal.ImuResult.
#include <string>
#include <vector>

#include "bindings.h"
#include "magcal/imu_fit.h"

namespace magcal::python {

using namespace pybind11::literals;

namespace {

// The poses of (n, 3) arrays b and a, row i of each.
std::vector<ImuPose> PosesOf(py::handle b, py::handle a) {
  const py::array_t<double> bb = FieldArray(b, "b");
  const py::array_t<double> aa = FieldArray(a, "a");
  if (bb.shape(0) != aa.shape(0)) {
    throw py::value_error(
        "b and a must have the same number of rows (one a pose): " +
        std::to_string(bb.shape(0)) + " and " + std::to_string(aa.shape(0)));
  }
  const auto rb = bb.unchecked<2>();
  const auto ra = aa.unchecked<2>();
  std::vector<ImuPose> poses(static_cast<std::size_t>(bb.shape(0)));
  for (py::ssize_t i = 0; i < bb.shape(0); ++i) {
    poses[static_cast<std::size_t>(i)].b = Row(rb, i);
    poses[static_cast<std::size_t>(i)].a = Row(ra, i);
  }
  return poses;
}

// A positive number, or 0 for None.
double PositiveOrZero(py::handle obj, const char* name) {
  if (obj.is_none()) return 0.0;
  const double v = Finite(obj, name);
  if (!(v > 0.0))
    throw py::value_error(std::string(name) + " must be positive (or None)");
  return v;
}

ImuFitResult FitImuArgs(py::handle b, py::handle a, py::handle field,
                        py::handle gravity, py::handle mag_noise,
                        py::handle accel_noise) {
  const std::vector<ImuPose> poses = PosesOf(b, a);
  ImuFitOptions o;
  o.field_magnitude = PositiveOrZero(field, "field");
  o.gravity = Finite(gravity, "gravity");
  o.mag_noise = PositiveOrZero(mag_noise, "mag_noise");
  o.accel_noise = PositiveOrZero(accel_noise, "accel_noise");
  std::string why;
  if (!o.IsValid(&why)) throw py::value_error(why);
  py::gil_scoped_release release;
  return FitImu(poses, o);
}

}  // namespace

void BindImu(py::module_& m) {
  py::class_<ImuFitResult>(m, "ImuResult", R"doc(
The magnetometer calibrated with its accelerometer (docs/MATH.md section 10):
both sensors, the rotation between them and the dip, with standard errors,
and the predicted heading error; status says whether it is usable (when it
is not, the calibrations are identities and the estimates NaN).
)doc")
      .def_property_readonly(
          "status",
          [](const ImuFitResult& r) { return std::string(ToString(r.status)); },
          "'success', 'too_few_poses', 'too_many_poses', 'start_failed', "
          "'no_convergence' or "
          "'unobservable'.")
      .def_readonly("message", &ImuFitResult::message,
                    "Why, when not 'success'.")
      .def_property_readonly("usable", &ImuFitResult::IsSolutionUsable,
                             "True when status is 'success'.")
      .def_readonly("magnetometer", &ImuFitResult::magnetometer,
                    "The magnetometer into the accelerometer's (body) frame: a "
                    "Calibration.")
      .def_readonly("accelerometer", &ImuFitResult::accelerometer,
                    "The accelerometer, M upper triangular: a Calibration.")
      .def_property_readonly(
          "alignment",
          [](const ImuFitResult& r) { return ToArray(r.alignment); },
          "The rotation from the magnetometer's own frame to the body, (3, 3).")
      .def_property_readonly(
          "alignment_deg",
          [](const ImuFitResult& r) { return ToArray(r.alignment_deg); },
          "Its rotation vector, (3,), degrees.")
      .def_property_readonly(
          "alignment_std_deg",
          [](const ImuFitResult& r) { return ToArray(r.alignment_std_deg); },
          "The rotation vector's standard errors, (3,), degrees.")
      .def_readonly("dip_deg", &ImuFitResult::dip_deg, "The dip, degrees.")
      .def_readonly("dip_std_deg", &ImuFitResult::dip_std_deg,
                    "Its standard error, degrees.")
      .def_readonly(
          "heading_error_rms_deg", &ImuFitResult::heading_error_rms_deg,
          "The predicted heading error of a level vehicle, RMS over headings, "
          "degrees (1 sigma).")
      .def_readonly("heading_error_max_deg",
                    &ImuFitResult::heading_error_max_deg,
                    "Its largest over the headings, degrees.")
      .def_readonly("mag_noise", &ImuFitResult::mag_noise,
                    "The magnetometer's per-axis noise the fit used.")
      .def_readonly("accel_noise", &ImuFitResult::accel_noise,
                    "The accelerometer's per-axis noise the fit used.")
      .def("__repr__", [](const ImuFitResult& r) {
        return "<magcal.ImuResult " + std::string(ToString(r.status)) + ">";
      });

  m.def("fit_imu", &FitImuArgs, "b"_a, "a"_a, py::kw_only(),
        "field"_a = py::none(), "gravity"_a = 1.0, "mag_noise"_a = py::none(),
        "accel_noise"_a = py::none(), R"doc(
Calibrates a magnetometer with its accelerometer from static poses: b the
field readings and a the accelerometer's, (n, 3) each, row i one pose (n >=
10, spread over the sphere); field F (None: relative), gravity |g| in a's
units (1 for g, 9.80665 for m/s^2); mag_noise, accel_noise the per-axis
noise of a pose (None: from the residuals). Returns an ImuResult. Raises
ValueError for arrays of other shapes, non-finite values or bad numbers.
)doc");
}

}  // namespace magcal::python
