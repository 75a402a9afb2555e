"""magcal: calibration of 3-axis magnetometers, the C++ library from Python.

The same pipeline and the same answers as the `magcal` program::

    import magcal
    data = magcal.Dataset.from_csv("examples/data/hmc2003_turntable.csv")
    result = magcal.calibrate(data, field=48.5)
    result.calibration.matrix        # M, (3, 3) ndarray: B = M (b - o)
    result.fit.offset_std            # the fit's standard errors
    B = result.calibration.apply(data.step_means)
    result.to_dict()                 # == the JSON of `magcal calibrate --json`

Options are strings, checked by the library (a bad one raises ValueError
naming those accepted); bad input raises InputError (a ValueError with file,
line and column). The GIL is released while data are read and fitted, so
threads can calibrate several datasets at once. docs/MATH.md gives the model.
"""

try:
    import numpy as _numpy  # noqa: F401  (the extension's arrays are numpy's)
except ImportError as e:  # pragma: no cover
    import sys as _sys
    raise ImportError(
        f"magcal needs numpy, which {_sys.executable} cannot import: use the interpreter "
        "magcal was built for (the one CMake named; on Debian /usr/bin/python3, with "
        "python3-numpy)") from e

from ._magcal import (AllanResult, Calibration, CramerRaoBound, Dataset, ImuResult,
                      InputError, allan, crlb_known_angle, crlb_norm_only, fit_imu,
                      simulate_free, simulate_turntable)
from ._magcal import _calibrate
from ._results import ChosenCalibration, Result, Section

__all__ = [
    "AllanResult", "Calibration", "ChosenCalibration", "CramerRaoBound", "Dataset",
    "ImuResult", "InputError", "Result", "Section", "allan", "calibrate",
    "crlb_known_angle", "crlb_norm_only", "fit_imu", "simulate_free", "simulate_turntable",
]


def calibrate(data, method="fit", field=None, gauge="triangular", robust=None,
              bias_correction="auto", *, model="full", fallback=True,
              weighting="auto", binning="auto", reverse_angles=False, threads=0,
              static_record=None, static_rate_hz=None, a=None, gravity=1.0,
              mag_noise=None, accel_noise=None, pointing_axis=None,
              pointing_groups=None, weights=None, azimuth_axis=None):
    """Calibrates `data` (a Dataset) as `magcal calibrate` does and returns
    its Result, whose to_dict() is the program's JSON.

    With method="imu", as `magcal calibrate --method imu`: `data` is the
    magnetometer's readings, an (n, 3) array, one row a static pose, and `a`
    the accelerometer's; returns the ImuResult of fit_imu(data, a, ...) with
    field, gravity, mag_noise, accel_noise, pointing_axis, pointing_groups,
    weights and azimuth_axis as fit_imu takes them. The pipeline's options do not apply
    to it (ValueError).

    method: the estimator whose result becomes the calibration: "fit" (the
        norm fit, default), "sine_fit", "literal" (the paper's closed forms,
        turntable data), "ellipsoid", "turntable" (the known-angle fit, with
        the misalignment), "all".
    field: the local field magnitude in the readings' units; None: F = 1.
    gauge: "triangular" (upper-triangular M) or "symmetric".
    robust: None (or "none"), "huber", "cauchy".
    bias_correction: "auto", "analytic", "bootstrap", "none".
    model: the norm fit's model, "full", "diagonal", "sphere", "offset_only"
        (needs field); fallback: False fits that model only.
    weighting: turntable step weights, "auto", "pooled", "per_step".
    binning: free rotation, direction cells: "auto", "on", "off".
    reverse_angles: the table turns the other way (the known-angle fit).
    threads: threads of the bootstrap refits; 0: every core.
    static_record, static_rate_hz: a static record ((n, 3) float64, in time
        order, at least 16 samples) and its rate, Hz: its Allan deviation is
        result.allan.

    Raises ValueError for a bad option or array. The GIL is released while
    the pipeline runs.
    """
    imu_only = {"a": a is not None, "gravity": gravity != 1.0,
                "mag_noise": mag_noise is not None, "accel_noise": accel_noise is not None,
                "pointing_axis": pointing_axis is not None,
                "pointing_groups": pointing_groups is not None,
                "weights": weights is not None, "azimuth_axis": azimuth_axis is not None}
    if method == "imu":
        pipeline_only = {"gauge": gauge != "triangular", "robust": robust is not None,
                         "bias_correction": bias_correction != "auto",
                         "model": model != "full", "fallback": fallback is not True,
                         "weighting": weighting != "auto", "binning": binning != "auto",
                         "reverse_angles": bool(reverse_angles),
                         "static_record": static_record is not None,
                         "static_rate_hz": static_rate_hz is not None}
        given = [k for k, v in pipeline_only.items() if v]
        if given:
            raise ValueError(f"{', '.join(given)}: not options of method='imu' (the joint "
                             "fit with the accelerometer)")
        if a is None:
            raise ValueError("method='imu' needs a=, the accelerometer's readings (n, 3), "
                             "one row a pose beside data's")
        return fit_imu(data, a, field=field, gravity=gravity, mag_noise=mag_noise,
                       accel_noise=accel_noise, pointing_axis=pointing_axis,
                       pointing_groups=pointing_groups, weights=weights,
                       azimuth_axis=azimuth_axis)
    given = [k for k, v in imu_only.items() if v]
    if given:
        raise ValueError(f"{', '.join(given)}: options of method='imu' only")
    if not isinstance(data, Dataset):
        raise TypeError(f"data must be a magcal.Dataset; got {type(data).__name__}")
    d, matrix, offset, timings, allan_result = _calibrate(
        data, method, field, gauge, robust, bias_correction, model, fallback,
        weighting, binning, reverse_angles, threads, static_record, static_rate_hz)
    return Result(d, matrix, offset, timings, allan_result)
