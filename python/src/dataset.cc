// magcal.Dataset: a recording read from a CSV file or a flight log, or made
// from numpy arrays.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bindings.h"
#include "magcal/csv.h"
#include "magcal/flight_log.h"
#include "magcal/sweep_data.h"

namespace magcal::python {

using namespace pybind11::literals;

namespace {

std::string Path(py::handle path) {
  return py::module_::import("os").attr("fspath")(path).cast<std::string>();
}

FieldUnits UnitsArg(const std::string& text) {
  return ParseEnum<FieldUnits>("units", text, FieldUnitsFromString,
                               {FieldUnits::kRaw, FieldUnits::kGauss, FieldUnits::kMilligauss,
                                FieldUnits::kMicrotesla, FieldUnits::kNanotesla});
}

// The label of row i: 'x', 'y', 'z' (either case) or 0, 1, 2.
Sweep SweepLabel(py::handle item, py::ssize_t i) {
  Sweep s = Sweep::kNone;
  if (py::isinstance<py::str>(item) || py::isinstance<py::bytes>(item)) {
    const std::string text = py::isinstance<py::bytes>(item)
                                 ? item.cast<std::string>()
                                 : py::str(item).cast<std::string>();
    if (SweepFromString(text, &s)) return s;
  } else if (py::isinstance<py::int_>(item) ||
             py::isinstance(item, py::module_::import("numpy").attr("integer"))) {
    const long long k = item.cast<long long>();
    if (k >= 0 && k <= 2) return kAllSweeps[k];
  }
  throw py::value_error("sweep[" + std::to_string(i) + "] is " +
                        py::repr(item).cast<std::string>() +
                        ": expected 'x', 'y' or 'z' (or 0, 1, 2)");
}

// The sweep labels of n rows: one label for all, or a sequence of n.
std::vector<Sweep> SweepLabels(py::handle sweep, py::ssize_t n) {
  if (py::isinstance<py::str>(sweep)) {
    Sweep s = Sweep::kNone;
    if (!SweepFromString(sweep.cast<std::string>(), &s)) {
      throw py::value_error("sweep='" + sweep.cast<std::string>() +
                            "' is not one of x, y, z");
    }
    return std::vector<Sweep>(static_cast<std::size_t>(n), s);
  }
  py::array a = py::module_::import("numpy").attr("asarray")(sweep);
  if (a.ndim() != 1 || a.shape(0) != n) {
    throw py::value_error("sweep must have shape (" + std::to_string(n) +
                          ",), one label a row of b; got " +
                          py::str(a.attr("shape")).cast<std::string>());
  }
  std::vector<Sweep> labels(static_cast<std::size_t>(n));
  const char kind = a.dtype().kind();
  if (kind == 'i' || kind == 'u') {
    py::array_t<long long> k = py::array_t<long long, py::array::forcecast>::ensure(a);
    auto r = k.unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) {
      if (r(i) < 0 || r(i) > 2) SweepLabel(py::int_(r(i)), i);  // raises
      labels[static_cast<std::size_t>(i)] = kAllSweeps[r(i)];
    }
  } else if (kind == 'U' || kind == 'S') {
    // numpy str (UCS-4) or bytes arrays, read in place: an item is its
    // characters padded with zeros to the item size.
    const py::ssize_t char_size = kind == 'U' ? 4 : 1;
    const py::ssize_t chars = a.itemsize() / char_size;
    const auto* base = static_cast<const unsigned char*>(a.data());
    const py::ssize_t stride = a.strides(0);
    const py::ssize_t item_size = a.itemsize();
    // Consecutive rows mostly share their label: an item equal to the one
    // before it is not parsed again.
    const unsigned char* previous = nullptr;
    for (py::ssize_t i = 0; i < n; ++i) {
      const unsigned char* item = base + i * stride;
      if (previous != nullptr && std::equal(item, item + item_size, previous)) {
        labels[static_cast<std::size_t>(i)] = labels[static_cast<std::size_t>(i - 1)];
        continue;
      }
      previous = item;
      std::string text;
      bool ascii = true;
      for (py::ssize_t c = 0; c < chars; ++c) {
        std::uint32_t code = 0;
        if (kind == 'U') {
          std::memcpy(&code, item + 4 * c, 4);
        } else {
          code = item[c];
        }
        if (code == 0) break;
        if (code > 127) ascii = false;
        text.push_back(static_cast<char>(code & 0x7f));
      }
      Sweep label = Sweep::kNone;
      if (!ascii || !SweepFromString(text, &label)) label = SweepLabel(a[py::int_(i)], i);
      labels[static_cast<std::size_t>(i)] = label;
    }
  } else {
    // Python objects (an object array or a list of str): one at a time.
    for (py::ssize_t i = 0; i < n; ++i) {
      labels[static_cast<std::size_t>(i)] = SweepLabel(a[py::int_(i)], i);
    }
  }
  return labels;
}

void CheckDistinctAngles(const Dataset& data, int min_angles) {
  for (Sweep k : data.SweepsPresent()) {
    std::vector<double> angles;
    for (const Step& st : data.steps) {
      if (st.sweep == k) angles.push_back(st.angle_deg);
    }
    std::sort(angles.begin(), angles.end());
    const auto distinct =
        static_cast<int>(std::unique(angles.begin(), angles.end()) - angles.begin());
    if (distinct < min_angles) {
      throw py::value_error("sweep " + std::string(ToString(k)) + " has " +
                            std::to_string(distinct) + " distinct angle" +
                            (distinct == 1 ? "" : "s") + ": expected at least " +
                            std::to_string(min_angles));
    }
  }
}

Dataset Turntable(py::handle sweep, py::handle angle_deg, py::handle b,
                  const std::string& units, const std::string& source,
                  int min_angles_per_sweep, bool keep_samples) {
  const py::array_t<double> field = FieldArray(b, "b");
  const py::ssize_t n = field.shape(0);
  const py::array_t<double> angles = FloatArray(angle_deg, "angle_deg", 1, 0);
  if (angles.shape(0) != n) {
    throw py::value_error("angle_deg must have shape (" + std::to_string(n) +
                          ",), one angle a row of b; got (" +
                          std::to_string(angles.shape(0)) + ",)");
  }
  const std::vector<Sweep> labels = SweepLabels(sweep, n);
  Dataset data;
  data.kind = DataKind::kTurntable;
  data.source = source;
  data.units = UnitsArg(units);
  {
    py::gil_scoped_release release;
    auto f = field.unchecked<2>();
    auto a = angles.unchecked<1>();
    StepAccumulator acc;
    if (keep_samples) data.samples.reserve(static_cast<std::size_t>(n));
    // The rows copied a block at a time, then added: with each row written
    // just before Add read it back, the loop took 3.3 ms instead of 2.2 ms
    // on the paper-sized 135,000 rows (bench/README.md, "Python binding").
    constexpr py::ssize_t kBlock = 512;
    std::vector<Eigen::Vector3d> rows(static_cast<std::size_t>(std::min(n, kBlock)));
    for (py::ssize_t begin = 0; begin < n; begin += kBlock) {
      const py::ssize_t end = std::min(n, begin + kBlock);
      for (py::ssize_t i = begin; i < end; ++i) {
        rows[static_cast<std::size_t>(i - begin)] = Row(f, i);
      }
      for (py::ssize_t i = begin; i < end; ++i) {
        const Eigen::Vector3d& row = rows[static_cast<std::size_t>(i - begin)];
        const Sweep sweep = labels[static_cast<std::size_t>(i)];
        acc.Add(sweep, a(i), row, 0);
        if (keep_samples) {
          Sample s;
          s.sweep = sweep;
          s.angle_deg = a(i);
          s.b = row;
          data.samples.push_back(s);
        }
      }
    }
    data.steps = acc.Finish();
  }
  for (const Step& st : data.steps) {
    if (!st.mean.allFinite() || !st.stddev.allFinite()) {
      throw py::value_error("the step of sweep " + std::string(ToString(st.sweep)) +
                            " at " + std::to_string(st.angle_deg) +
                            " deg overflows when averaged: expected readings "
                            "below 1e308 in magnitude");
    }
  }
  CheckDistinctAngles(data, min_angles_per_sweep);
  return data;
}

Dataset Free(py::handle b, py::handle t_s, const std::string& units,
             const std::string& source) {
  const py::array_t<double> field = FieldArray(b, "b");
  const py::ssize_t n = field.shape(0);
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = source;
  data.units = UnitsArg(units);
  py::array_t<double> times;
  if (!t_s.is_none()) {
    times = FloatArray(t_s, "t_s", 1, 0);
    if (times.shape(0) != n) {
      throw py::value_error("t_s must have shape (" + std::to_string(n) +
                            ",), one time a row of b; got (" +
                            std::to_string(times.shape(0)) + ",)");
    }
    auto t = times.unchecked<1>();
    for (py::ssize_t i = 1; i < n; ++i) {
      if (!(t(i) > t(i - 1))) {
        throw py::value_error("t_s[" + std::to_string(i) + "] does not follow t_s[" +
                              std::to_string(i - 1) +
                              "]: expected times that increase from row to row");
      }
    }
  }
  py::gil_scoped_release release;
  auto f = field.unchecked<2>();
  data.samples.resize(static_cast<std::size_t>(n));
  for (py::ssize_t i = 0; i < n; ++i) {
    data.samples[static_cast<std::size_t>(i)].b = Row(f, i);
  }
  if (times) {
    auto t = times.unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) data.samples[static_cast<std::size_t>(i)].t_s = t(i);
  }
  return data;
}

ReadOptions CsvOptions(py::handle columns, py::handle delimiter, bool no_header,
                       py::handle units, std::size_t skip_lines, std::size_t skip_rows,
                       const std::string& sweep_column, const std::string& angle_column,
                       const std::string& time_column, bool keep_samples,
                       const std::string& binning, int min_angles_per_sweep) {
  ReadOptions r;
  if (!columns.is_none()) {
    const py::sequence seq = py::reinterpret_borrow<py::sequence>(columns);
    if (py::isinstance<py::str>(columns) || py::len(seq) != 3) {
      throw py::value_error(
          "columns must be three column names ('mx', 'my', 'mz') or three 1-based "
          "positions (1, 2, 3)");
    }
    const bool names = py::isinstance<py::str>(seq[0]) && py::isinstance<py::str>(seq[1]) &&
                       py::isinstance<py::str>(seq[2]);
    const bool positions = py::isinstance<py::int_>(seq[0]) &&
                           py::isinstance<py::int_>(seq[1]) && py::isinstance<py::int_>(seq[2]);
    if (names) {
      for (int i = 0; i < 3; ++i) r.field_columns[i] = seq[i].cast<std::string>();
    } else if (positions) {
      for (int i = 0; i < 3; ++i) {
        r.field_positions[i] = seq[i].cast<int>();
        if (r.field_positions[i] < 1) {
          throw py::value_error("columns: positions are 1-based; got " +
                                std::to_string(r.field_positions[i]));
        }
      }
    } else {
      throw py::value_error(
          "columns must be three column names ('mx', 'my', 'mz') or three 1-based "
          "positions (1, 2, 3), not a mix");
    }
  }
  if (!delimiter.is_none()) {
    const std::string d = delimiter.cast<std::string>();
    if (d == "," || d == "comma") {
      r.delimiter = ',';
    } else if (d == ";" || d == "semicolon") {
      r.delimiter = ';';
    } else if (d == "\t" || d == "tab") {
      r.delimiter = '\t';
    } else if (d == " " || d == "space") {
      r.delimiter = ' ';
    } else {
      throw py::value_error("delimiter='" + d +
                            "' is not one of ',', ';', '\\t', ' ' (comma, semicolon, "
                            "tab, space: runs of spaces and tabs)");
    }
  }
  r.no_header = no_header;
  if (!units.is_none()) r.units = UnitsArg(units.cast<std::string>());
  r.skip_lines = skip_lines;
  r.skip_rows = skip_rows;
  r.sweep_column = sweep_column;
  r.angle_column = angle_column;
  r.time_column = time_column;
  r.keep_samples = keep_samples;
  r.binning = ParseEnum<Binning>("binning", binning, BinningFromString,
                                 {Binning::kAuto, Binning::kOn, Binning::kOff});
  if (min_angles_per_sweep < 1) {
    throw py::value_error("min_angles_per_sweep must be at least 1");
  }
  r.min_angles_per_sweep = min_angles_per_sweep;
  return r;
}

py::array StepSweeps(const Dataset& d) {
  py::list labels;
  for (const Step& s : d.steps) labels.append(ToString(s.sweep));
  return py::module_::import("numpy").attr("array")(labels, "dtype"_a = "<U1");
}

}  // namespace

void BindDataset(py::module_& m) {
  py::class_<Dataset>(m, "Dataset", R"doc(
A recording: turntable data (step means of sweeps about the sensor's x, y
and z axes, each at known table angles) or free-rotation data (samples in
many orientations). Made by Dataset.from_csv, Dataset.from_log,
Dataset.turntable, Dataset.free or the simulators; read-only.
)doc")
      .def_static(
          "from_csv",
          [](py::handle path, py::handle columns, py::handle delimiter,
             bool no_header, py::handle units, std::size_t skip_lines,
             std::size_t skip_rows, const std::string& sweep_column,
             const std::string& angle_column, const std::string& time_column,
             bool keep_samples, const std::string& binning,
             int min_angles_per_sweep) {
            const std::string p = Path(path);
            const ReadOptions r =
                CsvOptions(columns, delimiter, no_header, units, skip_lines, skip_rows,
                           sweep_column, angle_column, time_column, keep_samples, binning,
                           min_angles_per_sweep);
            py::gil_scoped_release release;
            return ReadCsv(p, r);
          },
          "path"_a, py::kw_only(), "columns"_a = py::none(),
          "delimiter"_a = py::none(), "no_header"_a = false,
          "units"_a = py::none(), "skip_lines"_a = 0, "skip_rows"_a = 0,
          "sweep_column"_a = "sweep", "angle_column"_a = "angle_deg",
          "time_column"_a = "t_s", "keep_samples"_a = false,
          "binning"_a = "auto", "min_angles_per_sweep"_a = 3,
          R"doc(
Reads a CSV file as `magcal calibrate` does (docs/cli.md, "Input CSV"):
turntable data with columns sweep,angle_deg,bx,by,bz, free rotation with
bx,by,bz (any order; units suffixes such as bx_ut set the units).

The keywords are the program's input options: columns (three names such as
('mx', 'my', 'mz'), or three 1-based positions for a file without a header),
delimiter (',', ';', '\t', ' ' or comma, semicolon, tab, space; default:
detected), no_header, units ('gauss', 'mG', 'uT', 'nT', 'raw'), skip_lines
(before the header), skip_rows (data rows after it), sweep_column,
angle_column, time_column, keep_samples (turntable: keep the raw samples
too), binning ('auto', 'on', 'off': free rotation, direction cells above
262,144 rows), min_angles_per_sweep.

Raises magcal.InputError (a ValueError with file, line and column) for a
file that cannot be read or used, ValueError for a bad option. The GIL is
released while the file is read.
)doc")
      .def_static(
          "from_log",
          [](py::handle path, int instance) {
            const std::string p = Path(path);
            if (instance < 0)
              throw py::value_error("instance must not be negative");
            py::gil_scoped_release release;
            return DatasetFromLog(ReadFlightLog(p), instance);
          },
          "path"_a, "instance"_a = 0,
          R"doc(
Reads the magnetometer series `instance` (the index `magcal calibrate
LOG --list` shows) of a PX4 ULog or ArduPilot DataFlash log as free-rotation
data with time stamps. Raises magcal.InputError. The GIL is released while
the log is read.
)doc")
      .def_static("turntable", &Turntable, "sweep"_a, "angle_deg"_a, "b"_a,
                  py::kw_only(), "units"_a = "raw", "source"_a = "array",
                  "min_angles_per_sweep"_a = 3, "keep_samples"_a = false,
                  R"doc(
Turntable data from arrays, one row a sample: sweep (the sensor axis along
the table axis: 'x', 'y', 'z' or 0, 1, 2 a row, or one label for all rows),
angle_deg (n,) the table angle, b (n, 3) float64 the raw readings.
Consecutive rows of the same sweep and angle form one step (their mean and
spread), as in a CSV file. b and angle_deg are read in place (any strides).

Raises ValueError for arrays of the wrong shape or dtype, a non-finite
value, an unknown label or a sweep with fewer than min_angles_per_sweep
distinct angles.
)doc")
      .def_static("free", &Free, "b"_a, py::kw_only(), "t_s"_a = py::none(),
                  "units"_a = "raw", "source"_a = "array",
                  R"doc(
Free-rotation data from an (n, 3) float64 array of raw readings in recording
order, with optional time stamps t_s (n,) in seconds, increasing. Raises
ValueError for the wrong shape or dtype or a non-finite value.
)doc")
      .def_property_readonly(
          "kind",
          [](const Dataset& d) { return std::string(ToString(d.kind)); },
          "'turntable' or 'free_rotation'.")
      .def_property_readonly(
          "source", [](const Dataset& d) { return d.source; },
          "Where the data came from (the file, 'simulated', or the source "
          "given).")
      .def_property_readonly(
          "units",
          [](const Dataset& d) { return std::string(ToString(d.units)); },
          "The readings' units: 'raw', 'gauss', 'mG', 'uT' or 'nT'.")
      .def_property_readonly(
          "warnings",
          [](const Dataset& d) {
            std::vector<std::string> out;
            for (const Warning& w : d.warnings) out.push_back(w.message);
            return out;
          },
          "Remarks made while reading.")
      .def_property_readonly(
          "warning_codes",
          [](const Dataset& d) {
            std::vector<std::string> out;
            for (const Warning& w : d.warnings) out.push_back(ToString(w.code));
            return out;
          },
          "Each warning's stable code, in the order of warnings.")
      .def_property_readonly(
          "sample_count", &Dataset::SampleCount,
          "Samples behind the steps, the cells or the samples.")
      .def_property_readonly(
          "samples",
          [](const Dataset& d) {
            py::array_t<double> a({static_cast<py::ssize_t>(d.samples.size()), py::ssize_t{3}});
            auto w = a.mutable_unchecked<2>();
            for (std::size_t i = 0; i < d.samples.size(); ++i) {
              for (int j = 0; j < 3; ++j)
                w(static_cast<py::ssize_t>(i), j) = d.samples[i].b(j);
            }
            return a;
          },
          "The kept raw samples, (n, 3) (a copy): every sample of free "
          "rotation "
          "(decimated above 262,144 rows read binned), turntable samples only "
          "with "
          "keep_samples.")
      .def_property_readonly(
          "t_s",
          [](const Dataset& d) {
            std::vector<double> t;
            for (const Sample& s : d.samples) t.push_back(s.t_s);
            return ToArray(t);
          },
          "The samples' time stamps, s (NaN where there are none).")
      .def_property_readonly(
          "step_means",
          [](const Dataset& d) {
            Eigen::MatrixXd a(d.steps.size(), 3);
            for (std::size_t i = 0; i < d.steps.size(); ++i)
              a.row(i) = d.steps[i].mean;
            return ToArray(a);
          },
          "Turntable: the mean reading of each step, (n, 3).")
      .def_property_readonly(
          "step_stddev",
          [](const Dataset& d) {
            Eigen::MatrixXd a(d.steps.size(), 3);
            for (std::size_t i = 0; i < d.steps.size(); ++i)
              a.row(i) = d.steps[i].stddev;
            return ToArray(a);
          },
          "Turntable: the sample standard deviation within each step, (n, 3).")
      .def_property_readonly(
          "step_angles_deg",
          [](const Dataset& d) {
            std::vector<double> a;
            for (const Step& s : d.steps) a.push_back(s.angle_deg);
            return ToArray(a);
          },
          "Turntable: each step's table angle, degrees.")
      .def_property_readonly(
          "step_counts",
          [](const Dataset& d) {
            py::array_t<long long> a(static_cast<py::ssize_t>(d.steps.size()));
            auto w = a.mutable_unchecked<1>();
            for (std::size_t i = 0; i < d.steps.size(); ++i) {
              w(static_cast<py::ssize_t>(i)) = d.steps[i].count;
            }
            return a;
          },
          "Turntable: the samples averaged in each step.")
      .def_property_readonly("step_sweeps", &StepSweeps,
                             "Turntable: each step's sweep, 'x', 'y' or 'z'.")
      .def("__repr__", [](const Dataset& d) {
        std::string s = "<magcal.Dataset " + std::string(ToString(d.kind)) + ", ";
        if (d.kind == DataKind::kTurntable)
          s += std::to_string(d.steps.size()) + " steps, ";
        s += std::to_string(d.SampleCount()) + " samples, units " + ToString(d.units) +
             ", source '" + d.source + "'>";
        return s;
      });
}

}  // namespace magcal::python
