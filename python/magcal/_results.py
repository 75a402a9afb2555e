"""The result of magcal.calibrate: attribute views of the program's JSON."""

import copy
import numbers

import numpy as np

from ._magcal import Calibration


def _is_number(v):
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _value(v):
    """A JSON value as an attribute: objects as Sections, lists of numbers
    (or of lists of numbers) as float64 arrays, anything else as it is."""
    if isinstance(v, dict):
        return Section(v)
    if isinstance(v, list) and v:
        if all(_is_number(e) for e in v):
            return np.array(v, dtype=np.float64)
        if all(isinstance(e, list) and e and all(_is_number(x) for x in e) for e in v):
            if len({len(e) for e in v}) == 1:
                return np.array(v, dtype=np.float64)
    return v


class Section:
    """One object of the JSON contract (docs/json.md): each key an
    attribute, nested objects Sections, vectors and matrices float64 arrays
    (a copy each time), null None. ``to_dict()`` gives the JSON object."""

    __slots__ = ("_d",)

    def __init__(self, d):
        object.__setattr__(self, "_d", d)

    def __getattr__(self, name):
        if name.startswith("__") or name == "_d":
            raise AttributeError(name)
        try:
            return _value(self._d[name])
        except KeyError:
            raise AttributeError(
                f"no '{name}' here; the keys are: {', '.join(sorted(self._d))}") from None

    def __setattr__(self, name, value):
        raise AttributeError("magcal results are read-only")

    def __getitem__(self, name):
        return _value(self._d[name])

    def __contains__(self, name):
        return name in self._d

    def __dir__(self):
        return sorted(self._d)

    def keys(self):
        """The JSON keys, sorted."""
        return sorted(self._d)

    def to_dict(self):
        """The JSON object as plain Python values (a deep copy)."""
        return copy.deepcopy(self._d)

    def __repr__(self):
        return f"<magcal.Section {', '.join(sorted(self._d))}>"


class ChosenCalibration(Calibration):
    """The calibration magcal.calibrate chose: a Calibration (matrix M,
    offset o, bias b0 = -M o, apply) with the JSON's method (the estimator),
    reason, units and field (the magnitude it maps onto; None where none was
    given, the magnitudes then relative)."""

    def __init__(self, matrix, offset, d):
        Calibration.__init__(self, matrix, offset)
        self._d = d

    method = property(lambda self: self._d["method"], doc="The estimator chosen.")
    reason = property(lambda self: self._d["reason"], doc="Why it was chosen.")
    units = property(lambda self: self._d["units"], doc="The readings' units.")
    field = property(lambda self: self._d["field"],
                     doc="The field magnitude given, or None (F = 1).")

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        d = self.__dict__.get("_d", {})
        if name in d:
            return _value(d[name])
        raise AttributeError(name)

    def to_dict(self):
        """The JSON object "calibration" (a deep copy)."""
        return copy.deepcopy(self._d)

    def __repr__(self):
        return (f"<magcal.ChosenCalibration method {self.method}, matrix "
                f"{self.matrix.tolist()}, offset {self.offset.tolist()}>")


def _optional_section(key, doc):
    def get(self):
        v = self._d.get(key)
        return None if v is None else Section(v)
    return property(get, doc=doc)


class Result(Section):
    """What magcal.calibrate returns: the program's JSON (`magcal calibrate
    --json`, docs/json.md) as attributes, ``to_dict()`` equal
    to it. ``calibration`` is a ChosenCalibration (None when the data
    determine none; then ``no_calibration_reason`` says why); the sections
    an estimator fills (``closed_form``, ``ellipsoid``, ``fit``,
    ``turntable``, ``coverage``, ``recording``) are None where it did not
    run; ``allan`` the AllanResult of the static record (or None),
    ``timings`` the wall time of each stage, s."""

    __slots__ = ("_calibration", "_timings", "_allan")

    def __init__(self, d, matrix, offset, timings, allan=None):
        Section.__init__(self, d)
        cal = None
        if matrix is not None:
            cal = ChosenCalibration(matrix, offset, d["calibration"])
        object.__setattr__(self, "_calibration", cal)
        object.__setattr__(self, "_timings", timings)
        object.__setattr__(self, "_allan", allan)

    @property
    def calibration(self):
        """The chosen calibration (ChosenCalibration), or None."""
        return self._calibration

    closed_form = _optional_section(
        "closed_form", "The paper's closed forms (literal, sine_fit): turntable data.")
    ellipsoid = _optional_section("ellipsoid", "The algebraic ellipsoid fit, where run.")
    fit = _optional_section("fit", "The norm fit, where run.")
    turntable = _optional_section("turntable", "The known-angle fit, where run.")
    coverage = _optional_section("coverage", "Free rotation: the sphere's coverage.")
    recording = _optional_section("recording", "Free rotation: rest and motion.")
    nonlinearity = _optional_section(
        "nonlinearity", "The circles and the sphere under the calibration, or None.")
    noise = _optional_section("noise", "The pooled within-step noise.")

    @property
    def warnings(self):
        """The warnings (list of str)."""
        return list(self._d["warnings"])

    @property
    def warning_codes(self):
        """Each warning's stable code, in the order of warnings (list of str):
        'weak_design', 'coverage_gap', ... (docs/json.md lists them)."""
        return list(self._d["warning_codes"])

    @property
    def units(self):
        """The readings' units: 'raw', 'gauss', 'mG', 'uT' or 'nT'."""
        return self._d["units"]

    @property
    def no_calibration_reason(self):
        """None, or why no estimator gave a calibration."""
        return self._d["no_calibration_reason"]

    @property
    def allan(self):
        """The AllanResult of calibrate's static_record, or None."""
        return self._allan

    @property
    def timings(self):
        """{stage: seconds} of the stages the pipeline ran, in order."""
        return dict(self._timings)

    def __repr__(self):
        cal = self._calibration
        what = f"calibration by {cal.method}" if cal else "no calibration"
        return f"<magcal.Result {what}, {len(self._d['warnings'])} warnings>"
