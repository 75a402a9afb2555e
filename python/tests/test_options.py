"""Options as strings, checked by the library; input errors as
magcal.InputError with file, line and column."""

import numpy as np
import pytest

import magcal
from conftest import FIELD, OFFSET, W, run_program

# Each option, the values the message lists (each of them accepted).
ACCEPTED = {
    "method": ["fit", "sine_fit", "literal", "ellipsoid", "turntable", "all"],
    "gauge": ["triangular", "symmetric"],
    "robust": ["none", "huber", "cauchy"],
    "bias_correction": ["auto", "analytic", "bootstrap", "none"],
    "model": ["full", "diagonal", "sphere", "offset_only"],
    "weighting": ["auto", "pooled", "per_step"],
    "binning": ["auto", "on", "off"],
}


@pytest.fixture(scope="module")
def small():
    return magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.1, field=FIELD,
                                     step_deg=15.0, samples_per_step=4, seed=2)


@pytest.mark.parametrize("option", sorted(ACCEPTED))
def test_a_bad_value_names_the_accepted_ones(small, option):
    with pytest.raises(ValueError) as e:
        magcal.calibrate(small, field=FIELD, **{option: "bogus"})
    text = str(e.value)
    assert f"{option}='bogus' is not one of" in text
    for value in ACCEPTED[option]:
        assert value in text


@pytest.mark.parametrize("option, value",
                         [(o, v) for o in sorted(ACCEPTED) for v in ACCEPTED[o]])
def test_every_listed_value_is_accepted(small, option, value):
    kwargs = {"field": FIELD, "bias_correction": "none"}  # quick: no bootstrap
    kwargs[option] = value
    r = magcal.calibrate(small, **kwargs)
    assert r.calibration is not None, r.no_calibration_reason


def test_other_checks(small):
    with pytest.raises(ValueError, match="model='offset_only' .* give field=F"):
        magcal.calibrate(small, model="offset_only")
    with pytest.raises(ValueError, match="field must be positive"):
        magcal.calibrate(small, field=-1.0)
    with pytest.raises(ValueError, match="threads must not be negative"):
        magcal.calibrate(small, threads=-1)
    with pytest.raises(TypeError, match="data must be a magcal.Dataset"):
        magcal.calibrate(np.ones((10, 3)))
    with pytest.raises(ValueError, match="static_record needs static_rate_hz"):
        magcal.calibrate(small, static_record=np.ones((20, 3)))
    with pytest.raises(ValueError, match="units='furlong' is not one of raw, gauss, mG, uT, nT"):
        magcal.Dataset.free(np.ones((3, 3)), units="furlong")
    assert magcal.calibrate(small, robust=None).fit.robust == "none"


def test_static_record_gives_the_allan_deviation(small):
    rng = np.random.default_rng(4)
    record = rng.normal(0.0, 0.05, (4000, 3)) + OFFSET
    r = magcal.calibrate(small, field=FIELD, static_record=record, static_rate_hz=50.0)
    direct = magcal.allan(record, 50.0)
    np.testing.assert_array_equal(r.allan.oadev, direct.oadev)
    np.testing.assert_array_equal(r.allan.tau_s, direct.tau_s)


def test_input_error_carries_the_location(program, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,1,1,abc,3\n")
    with pytest.raises(magcal.InputError) as e:
        magcal.Dataset.from_csv(path)
    err = e.value
    assert isinstance(err, ValueError)
    # Line 3 "x,1,1,abc,3": the number expected at character 7.
    assert err.file == str(path) and err.line == 3 and err.column == 7
    assert str(err) == f"{path}:3:7: {err.message}"
    # The program's message for the same file.
    r = run_program(program, "calibrate", path, ok=(1,))
    assert str(err) in r.stderr


def test_input_errors_of_files_and_options(tmp_path):
    with pytest.raises(magcal.InputError, match="No such file or directory") as e:
        magcal.Dataset.from_csv(tmp_path / "missing.csv")
    assert e.value.file == str(tmp_path / "missing.csv")
    path = tmp_path / "mag.csv"
    path.write_text("t,mx,my,mz\n0,1,2,3\n1,2,3,4\n")
    with pytest.raises(magcal.InputError, match="mx,my,mz"):
        magcal.Dataset.from_csv(path)
    d = magcal.Dataset.from_csv(path, columns=("mx", "my", "mz"), units="uT")
    np.testing.assert_array_equal(d.samples, [[1, 2, 3], [2, 3, 4]])
    assert d.units == "uT" and d.kind == "free_rotation"
    d = magcal.Dataset.from_csv(path, columns=(2, 3, 4), skip_lines=1, no_header=True)
    np.testing.assert_array_equal(d.samples, [[1, 2, 3], [2, 3, 4]])
    with pytest.raises(ValueError, match="delimiter='x' is not one of"):
        magcal.Dataset.from_csv(path, delimiter="x")
    with pytest.raises(ValueError, match="columns must be three column names"):
        magcal.Dataset.from_csv(path, columns=("mx", "my"))
    with pytest.raises(ValueError, match="binning='maybe' is not one of auto, on, off"):
        magcal.Dataset.from_csv(path, binning="maybe")
    with pytest.raises(magcal.InputError):
        magcal.Dataset.from_log(path)
