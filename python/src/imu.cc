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

// A unit-less 3-vector from a sequence of three finite numbers.
Eigen::Vector3d VectorOf(py::handle obj, const char* name) {
  const py::sequence seq = py::reinterpret_borrow<py::sequence>(obj);
  if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj) ||
      py::len(seq) != 3) {
    throw py::value_error(std::string(name) + " must be 3 numbers");
  }
  Eigen::Vector3d v;
  for (int j = 0; j < 3; ++j) v(j) = Finite(seq[j], name);
  if (!(v.norm() > 0.0)) throw py::value_error(std::string(name) + " is zero");
  return v;
}

ImuFitResult FitImuArgs(py::handle b, py::handle a, py::handle field,
                        py::handle gravity, py::handle mag_noise,
                        py::handle accel_noise, py::handle pointing_axis,
                        py::handle pointing_groups, py::handle weights,
                        py::handle azimuth_axis) {
  std::vector<ImuPose> poses = PosesOf(b, a);
  if (!weights.is_none()) {
    // A sequence of n finite positive numbers: each pose's weight.
    if (!py::isinstance<py::iterable>(weights) ||
        py::isinstance<py::str>(weights) || py::len(weights) != poses.size()) {
      throw py::value_error("weights must be " + std::to_string(poses.size()) +
                            " positive numbers, one a pose");
    }
    std::size_t i = 0;
    for (py::handle w : weights) {
      const double v = Finite(w, "weights");
      if (!(v > 0.0)) throw py::value_error("weights must be positive");
      poses[i++].weight = v;
    }
  }
  ImuFitOptions o;
  if (pointing_groups.is_none() != pointing_axis.is_none()) {
    throw py::value_error(
        "pointing_groups and pointing_axis go together: both or neither");
  }
  if (!pointing_groups.is_none()) {
    o.pointing_axis = VectorOf(pointing_axis, "pointing_axis");
    if (!py::isinstance<py::iterable>(pointing_groups)) {
      throw py::value_error(
          "pointing_groups must be a list of lists of pose indices");
    }
    for (py::handle g : pointing_groups) {
      if (!py::isinstance<py::iterable>(g) || py::isinstance<py::str>(g)) {
        throw py::value_error(
            "pointing_groups must be a list of lists of pose indices");
      }
      std::vector<std::size_t> group;
      for (py::handle i : g) {
        if (!py::isinstance<py::int_>(i)) {
          throw py::value_error("a pointing group's pose index must be an int");
        }
        const long index = py::cast<long>(i);
        if (index < 0 || static_cast<std::size_t>(index) >= poses.size()) {
          throw py::value_error("pointing group pose " + std::to_string(index) +
                                " is not among the " +
                                std::to_string(poses.size()) + " poses");
        }
        group.push_back(static_cast<std::size_t>(index));
      }
      o.pointing_groups.push_back(group);
    }
    std::vector<bool> seen(poses.size(), false);
    for (const std::vector<std::size_t>& g : o.pointing_groups) {
      for (std::size_t i : g) {
        if (seen[i]) {
          throw py::value_error("pose " + std::to_string(i) +
                                " is in two pointing groups");
        }
        seen[i] = true;
      }
    }
  }
  if (!azimuth_axis.is_none())
    o.azimuth_axis = VectorOf(azimuth_axis, "azimuth_axis");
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
      .def_readonly("alignment_angle_std_deg",
                    &ImuFitResult::alignment_angle_std_deg,
                    "The rotation angle's standard error, degrees.")
      .def_readonly("dip_std_deg", &ImuFitResult::dip_std_deg,
                    "Its standard error, degrees.")
      .def_readonly(
          "heading_error_rms_deg", &ImuFitResult::heading_error_rms_deg,
          "The predicted heading error of a level vehicle, RMS over headings, "
          "degrees (1 sigma).")
      .def_readonly("heading_error_max_deg",
                    &ImuFitResult::heading_error_max_deg,
                    "Its largest over the headings, degrees.")
      .def_property_readonly(
          "heading_error_by_heading_deg",
          [](const ImuFitResult& r) {
            return ToArray(r.heading_error_by_heading_deg);
          },
          "The predicted heading error at headings 0, 1, ..., 359 deg, (360,).")
      .def_property_readonly(
          "pointing_axis",
          [](const ImuFitResult& r) { return ToArray(r.pointing_axis); },
          "With pointing_groups: the fitted pointing axis in the body, (3,), "
          "unit; NaN without.")
      .def_readonly("pointing_axis_angle_deg",
                    &ImuFitResult::pointing_axis_angle_deg,
                    "Its angle from the nominal pointing_axis, degrees.")
      .def_readonly("pointing_axis_std_deg",
                    &ImuFitResult::pointing_axis_std_deg,
                    "Its standard error (the 1-sigma cone), degrees.")
      .def_property_readonly(
          "targets",
          [](const ImuFitResult& r) {
            py::list out;
            for (const AxisDirection& d : r.targets)
              out.append(py::make_tuple(d.azimuth_deg, d.inclination_deg));
            return out;
          },
          "Each pointing group's target: (azimuth_deg, inclination_deg).")
      .def(
          "directions",
          [](const ImuFitResult& r, py::handle b, py::handle a,
             py::handle axis) {
            const std::vector<ImuPose> poses = PosesOf(b, a);
            const Eigen::Vector3d e = VectorOf(axis, "axis");
            Eigen::MatrixXd out(static_cast<Eigen::Index>(poses.size()), 2);
            for (std::size_t i = 0; i < poses.size(); ++i) {
              const AxisDirection d = AxisDirectionOf(
                  r.accelerometer, r.magnetometer, poses[i].a, poses[i].b, e);
              out(static_cast<Eigen::Index>(i), 0) = d.azimuth_deg;
              out(static_cast<Eigen::Index>(i), 1) = d.inclination_deg;
            }
            return ToArray(out);
          },
          "b"_a, "a"_a, "axis"_a,
          "Where a body axis points at each pose, from the pose's own "
          "readings under the two calibrations: an (n, 2) array of azimuth "
          "(deg east of magnetic north) and inclination (deg above the "
          "horizontal).")
      .def_property_readonly(
          "azimuth_error_per_pose_deg",
          [](const ImuFitResult& r) {
            return ToArray(r.azimuth_error_per_pose_deg);
          },
          "At each pose, the predicted error (1 sigma, deg) of azimuth_axis' "
          "azimuth computed from the pose's readings, (n,).")
      .def_property_readonly(
          "azimuth_axis",
          [](const ImuFitResult& r) { return ToArray(r.azimuth_axis); },
          "The body axis of azimuth_error_per_pose_deg, (3,), unit.")
      .def_readonly("information_ratio", &ImuFitResult::information_ratio,
                    "The unit-free information's smallest over largest "
                    "eigenvalue (how well the poses determine the model).")
      .def_readonly("mag_noise", &ImuFitResult::mag_noise,
                    "The magnetometer's per-axis noise the fit used.")
      .def_readonly("accel_noise", &ImuFitResult::accel_noise,
                    "The accelerometer's per-axis noise the fit used.")
      .def("__repr__", [](const ImuFitResult& r) {
        return "<magcal.ImuResult " + std::string(ToString(r.status)) + ">";
      });

  m.def("fit_imu", &FitImuArgs, "b"_a, "a"_a, py::kw_only(),
        "field"_a = py::none(), "gravity"_a = 1.0, "mag_noise"_a = py::none(),
        "accel_noise"_a = py::none(), "pointing_axis"_a = py::none(),
        "pointing_groups"_a = py::none(), "weights"_a = py::none(),
        "azimuth_axis"_a = py::none(), R"doc(
Calibrates a magnetometer with its accelerometer from static poses: b the
field readings and a the accelerometer's, (n, 3) each, row i one pose (n >=
10, spread over the sphere); field F (None: relative), gravity |g| in a's
units (1 for g, 9.80665 for m/s^2); mag_noise, accel_noise the per-axis
noise of a pose (None: from the residuals). pointing_groups, lists of
0-based pose indices that each point the body axis pointing_axis (3
numbers, e.g. (0, 1, 0)) at one target while rolling about it (a survey
instrument's laser shots), make the fit hold each group's target and fit
the axis (docs/MATH.md section 10.5). weights: n positive numbers, each
pose's weight (a mean of w samples: its noise over sqrt(w); the noises are
then those of a pose of weight 1). azimuth_axis: the body axis (3 numbers)
whose azimuth's predicted error at every pose the result holds
(azimuth_error_per_pose_deg; default the body's x, the fitted pointing
axis with pointing_groups). Returns an ImuResult. Raises
ValueError for arrays of other shapes, non-finite values, bad numbers or
groups.
)doc");
}

}  // namespace magcal::python
