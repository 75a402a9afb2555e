"""Type stubs of the magcal package (the extension magcal._magcal and the
pure-Python result views)."""

import os
from typing import Any, Dict, Iterator, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Floats = npt.ArrayLike
_Vector3 = Union[float, npt.ArrayLike]

Method = Literal["fit", "sine_fit", "literal", "ellipsoid", "turntable", "all"]
GaugeName = Literal["triangular", "symmetric"]
Robust = Literal["none", "huber", "cauchy"]
BiasCorrection = Literal["auto", "bootstrap", "none"]
Model = Literal["full", "diagonal", "sphere", "offset_only"]
Weighting = Literal["auto", "pooled", "per_step"]
BinningName = Literal["auto", "on", "off"]
Units = Literal["raw", "gauss", "mG", "uT", "nT"]
SweepLabel = Literal["x", "y", "z"]

__all__: List[str]


class InputError(ValueError):
    """Input that cannot be used: str() is 'FILE:LINE:COLUMN: MESSAGE'."""
    file: str
    line: int
    column: int
    message: str


class Dataset:
    """A turntable or free-rotation recording (read-only)."""

    @staticmethod
    def from_csv(path: _Path, *, columns: Optional[Union[Tuple[str, str, str],
                                                         Tuple[int, int, int],
                                                         Sequence[Union[str, int]]]] = ...,
                 delimiter: Optional[str] = ..., no_header: bool = ...,
                 units: Optional[Units] = ..., skip_lines: int = ..., skip_rows: int = ...,
                 sweep_column: str = ..., angle_column: str = ..., time_column: str = ...,
                 keep_samples: bool = ..., binning: BinningName = ...,
                 min_angles_per_sweep: int = ...) -> "Dataset":
        """Reads a CSV file as `magcal calibrate` does; raises InputError."""
    @staticmethod
    def from_log(path: _Path, instance: int = ...) -> "Dataset":
        """Reads a magnetometer series of a PX4 ULog or ArduPilot DataFlash log."""
    @staticmethod
    def turntable(sweep: Union[SweepLabel, npt.ArrayLike], angle_deg: _Floats, b: _Floats, *,
                  units: Units = ..., source: str = ..., min_angles_per_sweep: int = ...,
                  keep_samples: bool = ...) -> "Dataset":
        """Turntable data from arrays: sweep labels, angles (n,), readings (n, 3) float64."""
    @staticmethod
    def free(b: _Floats, *, t_s: Optional[_Floats] = ..., units: Units = ...,
             source: str = ...) -> "Dataset":
        """Free-rotation data from readings (n, 3) float64 and optional times (n,)."""
    @property
    def kind(self) -> Literal["turntable", "free_rotation"]: ...
    @property
    def source(self) -> str: ...
    @property
    def units(self) -> Units: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def warning_codes(self) -> List[str]: ...
    @property
    def sample_count(self) -> int: ...
    @property
    def samples(self) -> npt.NDArray[np.float64]:
        """(n, 3), a copy."""
    @property
    def t_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def step_means(self) -> npt.NDArray[np.float64]:
        """(steps, 3)."""
    @property
    def step_stddev(self) -> npt.NDArray[np.float64]: ...
    @property
    def step_angles_deg(self) -> npt.NDArray[np.float64]: ...
    @property
    def step_counts(self) -> npt.NDArray[np.int64]: ...
    @property
    def step_sweeps(self) -> npt.NDArray[np.str_]: ...


class Calibration:
    """B = M (b - o)."""

    def __init__(self, matrix: Optional[_Floats] = ..., offset: Optional[_Floats] = ...) -> None: ...
    @property
    def matrix(self) -> npt.NDArray[np.float64]:
        """M, (3, 3)."""
    @property
    def offset(self) -> npt.NDArray[np.float64]:
        """o, (3,)."""
    @property
    def bias(self) -> npt.NDArray[np.float64]:
        """b0 = -M o, (3,)."""
    @property
    def sensor_matrix(self) -> npt.NDArray[np.float64]:
        """W = M^-1, (3, 3)."""
    def apply(self, b: _Floats) -> npt.NDArray[np.float64]:
        """M (b - o) for b of shape (n, 3) or (3,)."""


class ChosenCalibration(Calibration):
    """The calibration magcal.calibrate chose, with the JSON's method and reason."""

    def __init__(self, matrix: _Floats, offset: _Floats, d: Dict[str, Any]) -> None: ...
    @property
    def method(self) -> Literal["fit", "sine_fit", "literal", "ellipsoid", "turntable"]: ...
    @property
    def reason(self) -> str: ...
    @property
    def units(self) -> Units: ...
    @property
    def field(self) -> Optional[float]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __getattr__(self, name: str) -> Any: ...


class Section:
    """One object of the JSON contract: keys as attributes (numbers, str,
    None, float64 arrays for vectors and matrices, Sections for objects)."""

    def __init__(self, d: Dict[str, Any]) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __getitem__(self, name: str) -> Any: ...
    def __contains__(self, name: object) -> bool: ...
    def keys(self) -> List[str]: ...
    def to_dict(self) -> Dict[str, Any]: ...


class Result(Section):
    """What calibrate returns: the JSON of `magcal calibrate --json`."""

    def __init__(self, d: Dict[str, Any], matrix: Optional[_Floats],
                 offset: Optional[_Floats], timings: Dict[str, float],
                 allan: Optional["AllanResult"] = ...) -> None: ...
    @property
    def calibration(self) -> Optional[ChosenCalibration]: ...
    @property
    def closed_form(self) -> Optional[Section]: ...
    @property
    def ellipsoid(self) -> Optional[Section]: ...
    @property
    def fit(self) -> Optional[Section]: ...
    @property
    def turntable(self) -> Optional[Section]: ...
    @property
    def coverage(self) -> Optional[Section]: ...
    @property
    def recording(self) -> Optional[Section]: ...
    @property
    def nonlinearity(self) -> Optional[Section]: ...
    @property
    def noise(self) -> Optional[Section]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def warning_codes(self) -> List[str]: ...
    @property
    def units(self) -> Units: ...
    @property
    def no_calibration_reason(self) -> Optional[str]: ...
    @property
    def allan(self) -> Optional["AllanResult"]: ...
    @property
    def timings(self) -> Dict[str, float]: ...


def calibrate(data: Union[Dataset, _Floats],
              method: Union[Method, Literal["imu"]] = ..., field: Optional[float] = ...,
              gauge: GaugeName = ..., robust: Optional[Robust] = ...,
              bias_correction: BiasCorrection = ..., *, model: Model = ...,
              fallback: bool = ..., weighting: Weighting = ..., binning: BinningName = ...,
              reverse_angles: bool = ..., threads: int = ...,
              static_record: Optional[_Floats] = ...,
              static_rate_hz: Optional[float] = ...,
              a: Optional[_Floats] = ..., gravity: float = ...,
              mag_noise: Optional[float] = ..., accel_noise: Optional[float] = ...,
              pointing_axis: Optional[Sequence[float]] = ...,
              pointing_groups: Optional[Sequence[Sequence[int]]] = ...,
              weights: Optional[Sequence[float]] = ...,
              azimuth_axis: Optional[Sequence[float]] = ...) -> Union[Result, ImuResult]:
    """Calibrates data as `magcal calibrate` does (a Result); with
    method="imu", data the magnetometer's (n, 3) poses and a the
    accelerometer's, the joint fit (an ImuResult, as fit_imu)."""


class AllanResult:
    """The Allan deviation of a static record per channel."""

    @property
    def tau_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def m(self) -> npt.NDArray[np.int64]: ...
    @property
    def oadev(self) -> npt.NDArray[np.float64]:
        """(3, K)."""
    @property
    def adev(self) -> npt.NDArray[np.float64]:
        """(3, K)."""
    @property
    def white_noise(self) -> npt.NDArray[np.float64]: ...
    @property
    def white_noise_density(self) -> npt.NDArray[np.float64]: ...
    @property
    def index_at_min(self) -> Tuple[int, int, int]: ...
    @property
    def recommended_samples_per_step(self) -> int: ...
    @property
    def minimum_found(self) -> bool: ...
    @property
    def samples(self) -> int: ...
    @property
    def rate_hz(self) -> float: ...


def allan(b: _Floats, rate_hz: float, taus: Optional[_Floats] = ..., *,
          min_clusters: int = ...) -> AllanResult:
    """The overlapping and non-overlapping Allan deviation of (n, 3) readings."""


class CramerRaoBound:
    """A Cramer-Rao bound: one standard deviation per gauge-free quantity."""

    @property
    def offset_std(self) -> npt.NDArray[np.float64]: ...
    @property
    def sensitivity_std(self) -> npt.NDArray[np.float64]: ...
    @property
    def nonorthogonality_std_deg(self) -> npt.NDArray[np.float64]: ...
    @property
    def relative_sensitivity_std(self) -> npt.NDArray[np.float64]: ...
    @property
    def misalignment_std_deg(self) -> npt.NDArray[np.float64]: ...
    @property
    def covariance(self) -> npt.NDArray[np.float64]:
        """(15, 15)."""
    @property
    def information(self) -> npt.NDArray[np.float64]: ...
    @property
    def chart(self) -> List[str]: ...
    @property
    def observations(self) -> int: ...
    @property
    def status(self) -> Literal["success", "singular", "not_run"]: ...
    @property
    def message(self) -> str: ...
    @property
    def usable(self) -> bool: ...


def crlb_norm_only(design: Dataset, *, matrix: Optional[_Floats] = ...,
                   offset: Optional[_Floats] = ..., noise: Optional[_Vector3] = ...,
                   observation_noise: Optional[_Vector3] = ...) -> CramerRaoBound:
    """The norm-only bound of a noise-free design."""


def crlb_known_angle(design: Dataset, *, matrix: Optional[_Floats] = ...,
                     offset: Optional[_Floats] = ..., noise: Optional[_Vector3] = ...,
                     field: float = ..., inclination_deg: float = ...,
                     azimuth_deg: float = ..., angle_zero_deg: _Vector3 = ...,
                     estimate_angle_zeros: bool = ..., estimate_field: bool = ...,
                     observation_noise: Optional[_Vector3] = ...) -> CramerRaoBound:
    """The known-angle bound of turntable data."""


def simulate_turntable(*, matrix: Optional[_Floats] = ..., offset: Optional[_Floats] = ...,
                       noise: _Vector3 = ..., k2: Optional[_Vector3] = ...,
                       k3: Optional[_Vector3] = ..., field: float = ...,
                       inclination_deg: float = ..., azimuth_deg: float = ...,
                       sweeps: str = ..., sweep_deg: float = ..., step_deg: float = ...,
                       start_deg: float = ..., repeat_end_point: bool = ...,
                       samples_per_step: int = ..., angle_zero_deg: _Vector3 = ...,
                       keep_samples: bool = ..., seed: int = ...) -> Dataset:
    """The multi-position turntable test (`magcal simulate`)."""


def simulate_free(count: int, *, matrix: Optional[_Floats] = ...,
                  offset: Optional[_Floats] = ..., noise: _Vector3 = ...,
                  k2: Optional[_Vector3] = ..., k3: Optional[_Vector3] = ...,
                  field: float = ..., seed: int = ...) -> Dataset:
    """Free rotation (`magcal simulate --free N`)."""
class ImuResult:
    """The magnetometer calibrated with its accelerometer."""

    @property
    def status(self) -> Literal["success", "too_few_poses", "too_many_poses", "start_failed",
                                "no_convergence", "unobservable"]: ...
    @property
    def message(self) -> str: ...
    @property
    def usable(self) -> bool: ...
    @property
    def magnetometer(self) -> Calibration: ...
    @property
    def accelerometer(self) -> Calibration: ...
    @property
    def alignment(self) -> npt.NDArray[np.float64]:
        """(3, 3)."""
    @property
    def alignment_deg(self) -> npt.NDArray[np.float64]:
        """(3,)."""
    @property
    def alignment_std_deg(self) -> npt.NDArray[np.float64]:
        """(3,)."""
    @property
    def dip_deg(self) -> float: ...
    @property
    def dip_std_deg(self) -> float: ...
    @property
    def heading_error_rms_deg(self) -> float: ...
    @property
    def heading_error_max_deg(self) -> float: ...
    @property
    def alignment_angle_std_deg(self) -> float: ...
    @property
    def heading_error_by_heading_deg(self) -> npt.NDArray[np.float64]:
        """(360,): at headings 0, 1, ..., 359 deg."""
    @property
    def mag_noise(self) -> float: ...
    @property
    def accel_noise(self) -> float: ...
    @property
    def pointing_axis(self) -> npt.NDArray[np.float64]:
        """(3,); NaN without pointing groups."""
    @property
    def information_ratio(self) -> float: ...
    @property
    def azimuth_error_per_pose_deg(self) -> npt.NDArray[np.float64]:
        """(n,): the predicted azimuth error of azimuth_axis at each pose."""
    @property
    def azimuth_axis(self) -> npt.NDArray[np.float64]: ...
    @property
    def pointing_axis_angle_deg(self) -> float: ...
    @property
    def pointing_axis_std_deg(self) -> float: ...
    @property
    def targets(self) -> List[Tuple[float, float]]:
        """Each pointing group's (azimuth_deg, inclination_deg)."""
    def directions(self, b: _Floats, a: _Floats,
                   axis: Sequence[float]) -> npt.NDArray[np.float64]:
        """(n, 2): each pose's azimuth and inclination of `axis`, deg."""

def fit_imu(b: _Floats, a: _Floats, *, field: Optional[float] = ..., gravity: float = ...,
            mag_noise: Optional[float] = ..., accel_noise: Optional[float] = ...,
            pointing_axis: Optional[Sequence[float]] = ...,
            pointing_groups: Optional[Sequence[Sequence[int]]] = ...,
            weights: Optional[Sequence[float]] = ...,
            azimuth_axis: Optional[Sequence[float]] = ...) -> ImuResult:
    """Calibrates a magnetometer with its accelerometer from static poses."""
