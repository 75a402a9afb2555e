"""magcal.calibrate against the program (`magcal calibrate --json`) and the
truth of noise-free simulations."""

import numpy as np
import pytest

import magcal
from conftest import (FIELD, OFFSET, W, assert_json_close, program_json, run_program,
                      turntable_arrays)


@pytest.mark.parametrize("kwargs, args", [
    ({"field": 48.5}, ["--field", "48.5"]),
    ({"method": "all", "field": 48.5}, ["--method", "all", "--field", "48.5"]),
    ({"method": "all", "gauge": "symmetric"}, ["--method", "all", "--gauge", "symmetric"]),
    ({"method": "turntable", "field": 48.5, "weighting": "per_step"},
     ["--method", "turntable", "--field", "48.5", "--weighting", "per_step"]),
    ({"method": "literal", "field": 48.5, "robust": "huber", "bias_correction": "bootstrap"},
     ["--method", "literal", "--field", "48.5", "--robust", "huber",
      "--bias-correction", "bootstrap"]),
    ({"field": 48.5, "model": "diagonal"}, ["--field", "48.5", "--model", "diagonal"]),
])
def test_to_dict_is_the_programs_json(program, sample, sample_csv, tmp_path, kwargs, args):
    expected = program_json(program, tmp_path, "calibrate", sample_csv, *args)
    result = magcal.calibrate(sample, **kwargs)
    assert_json_close(result.to_dict(), expected, 1e-12)


def test_free_rotation_is_the_programs_json(program, tmp_path):
    csv = tmp_path / "free.csv"
    run_program(program, "simulate", "-o", csv, "--free", 3000, "--noise", 0.3,
                "--field", FIELD, "--offset", ",".join(map(repr, OFFSET)),
                "--matrix", ",".join(map(repr, W.ravel())), "--seed", 11, "--quiet")
    expected = program_json(program, tmp_path, "calibrate", csv, "--field", FIELD,
                            "--method", "all")
    result = magcal.calibrate(magcal.Dataset.from_csv(str(csv)), method="all", field=FIELD)
    assert_json_close(result.to_dict(), expected, 1e-12)
    assert result.coverage is not None and result.recording is not None
    assert result.closed_form is None and result.turntable is not None


def test_attributes_mirror_the_json(sample):
    result = magcal.calibrate(sample, method="all", field=48.5)
    d = result.to_dict()
    cal = result.calibration
    assert cal.matrix.shape == (3, 3) and cal.matrix.dtype == np.float64
    np.testing.assert_array_equal(cal.matrix, np.array(d["calibration"]["matrix"]))
    np.testing.assert_array_equal(cal.offset, d["calibration"]["offset"])
    np.testing.assert_array_equal(cal.bias, d["calibration"]["bias"])
    assert cal.method == d["calibration"]["method"] == "turntable"
    assert cal.reason == d["calibration"]["reason"]
    assert cal.field == 48.5 and cal.units == result.units == "raw"
    np.testing.assert_array_equal(result.fit.offset_std, d["fit"]["offset_std"])
    np.testing.assert_array_equal(result.fit.matrix, np.array(d["fit"]["matrix"]))
    assert result.fit.nonorthogonality_deg.xy == d["fit"]["nonorthogonality_deg"]["xy"]
    np.testing.assert_array_equal(result.turntable.misalignment_deg,
                                  d["turntable"]["misalignment_deg"])
    assert result.turntable.misalignment_deg.shape == (3,)
    assert result.nonlinearity.x.max_deviation == d["nonlinearity"]["x"]["max_deviation"]
    assert result.closed_form.sine_fit.status == "success"
    assert result.warnings == d["warnings"]
    assert result.warning_codes == d["warning_codes"]
    assert len(result.warning_codes) == len(result.warnings)
    assert result.no_calibration_reason is None
    assert result.fit.to_dict() == d["fit"]
    # A view is read-only and a copy: changing to_dict() or an array changes nothing.
    d["fit"]["offset"][0] = 1e9
    result.fit.offset[0] = 1e9
    assert result.fit.offset[0] == result.to_dict()["fit"]["offset"][0] != 1e9
    with pytest.raises(AttributeError):
        result.fit.offset = [0, 0, 0]
    with pytest.raises(AttributeError, match="the keys are"):
        result.fit.no_such_key
    assert set(result.timings) >= {"closed_forms", "norm_fit", "known_angle_fit"}
    assert result.ellipsoid is not None and result.allan is None


def test_arrays_give_the_files_result(sample, sample_arrays):
    """Dataset.turntable from numpy arrays (any layout) averages the same
    steps as the file: the same calibration, to the bit."""
    sweep, angle, b = sample_arrays
    from_file = magcal.calibrate(sample, field=48.5).to_dict()
    for layout in (b, np.asfortranarray(b), np.repeat(b, 2, axis=1)[:, ::2]):
        data = magcal.Dataset.turntable(sweep, angle, layout)
        assert data.kind == "turntable" and data.sample_count == len(b)
        np.testing.assert_array_equal(data.step_means, sample.step_means)
        assert magcal.calibrate(data, field=48.5).to_dict() == from_file
    # Sweep labels as 0, 1, 2, as bytes, as Python objects (a pandas column),
    # in upper case, and strided.
    codes = np.searchsorted(np.array(["x", "y", "z"]), sweep)
    wide = np.repeat(np.char.upper(sweep), 2)[::2]
    for labels in (codes, sweep.astype("S1"), sweep.astype(object), wide, list(sweep)):
        np.testing.assert_array_equal(
            magcal.Dataset.turntable(labels, angle, b).step_means, sample.step_means)


def test_noise_free_turntable_recovers_the_sensor():
    """Noise-free: the known-angle fit gives M = W^-1 and o; the norm fit
    M^T M = (W W^T)^-1 (its gauge) and o, to 1e-9."""
    data = magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.0, field=FIELD,
                                     step_deg=5.0, samples_per_step=1)
    r = magcal.calibrate(data, method="all", field=FIELD)
    assert r.calibration.method == "turntable"
    np.testing.assert_allclose(r.calibration.matrix, np.linalg.inv(W), rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.calibration.offset, OFFSET, rtol=0, atol=1e-9 * FIELD)
    m = r.fit.matrix
    np.testing.assert_allclose(m.T @ m, np.linalg.inv(W @ W.T), rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.fit.offset, OFFSET, rtol=0, atol=1e-9 * FIELD)
    assert np.allclose(np.tril(m, -1), 0.0)  # the triangular gauge
    # The calibrated step means lie on the sphere |B| = F.
    calibrated = r.calibration.apply(data.step_means)
    np.testing.assert_allclose(np.linalg.norm(calibrated, axis=1), FIELD, rtol=1e-9)


def test_noise_free_free_rotation_recovers_the_sensor():
    b = magcal.simulate_free(500, matrix=W, offset=OFFSET, field=FIELD, seed=3).samples
    r = magcal.calibrate(magcal.Dataset.free(b), field=FIELD, gauge="symmetric")
    m = r.calibration.matrix
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.T @ m, np.linalg.inv(W @ W.T), rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.calibration.offset, OFFSET, rtol=0, atol=1e-9 * FIELD)


def test_noisy_fit_is_within_its_standard_errors():
    """sigma = 0.2 per sample, 10 samples a step, 3 x 72 steps: the offset
    within 5 of the fit's own standard errors (which are about
    sigma / sqrt(10) sqrt(3 / 216) ~ 0.0074 here) of the truth."""
    data = magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.2, field=FIELD,
                                     step_deg=5.0, samples_per_step=10, seed=5)
    r = magcal.calibrate(data, field=FIELD, method="turntable")
    for section in (r.fit, r.turntable):
        err = np.abs(section.offset - OFFSET)
        assert np.all(err < 5 * section.offset_std), (err, section.offset_std)
        assert np.all(section.offset_std < 0.02)


def test_no_calibration_is_none_with_the_reason():
    # One sweep: the norm fit and the closed forms cannot determine M.
    data = magcal.simulate_turntable(matrix=W, offset=OFFSET, sweeps="x", step_deg=10.0,
                                     samples_per_step=1)
    r = magcal.calibrate(data, field=FIELD)
    assert r.calibration is None and r.to_dict()["calibration"] is None
    assert r.no_calibration_reason and r.nonlinearity is None
    assert "no calibration" in repr(r)
    # What no estimator produced is None, not an identity or zeros.
    d = magcal.calibrate(data, field=FIELD, method="all").to_dict()
    for key in ("matrix", "offset", "sensitivity", "residual_rms", "offset_std"):
        assert d["fit"][key] is None, key
    for key in ("matrix", "sensor_matrix", "offset", "offset_std"):
        assert d["turntable"][key] is None, key


def test_apply_matches_the_program(program, sample, sample_csv, tmp_path):
    """Calibration.apply on every raw sample against `magcal apply` (which
    writes 17 significant digits)."""
    cal_json = tmp_path / "cal.json"
    run_program(program, "calibrate", sample_csv, "--field", 48.5, "--json", cal_json,
                "--quiet")
    out = tmp_path / "applied.csv"
    run_program(program, "apply", cal_json, sample_csv, "-o", out, "--quiet")
    header = open(out).readline().strip().split(",")
    values = np.loadtxt(out, delimiter=",", skiprows=1,
                        usecols=[header.index(c) for c in ("Bx", "By", "Bz")])
    _, _, b = turntable_arrays(sample_csv)
    ours = magcal.calibrate(sample, field=48.5).calibration.apply(b)
    np.testing.assert_allclose(ours, values, rtol=1e-12, atol=1e-12 * 48.5)
