"""Arrays in and out: shapes, dtypes, non-finite values, layouts."""

import math

import numpy as np
import pytest

import magcal
from conftest import FIELD, OFFSET, W


@pytest.fixture(scope="module")
def calibration():
    return magcal.Calibration(np.linalg.inv(W), OFFSET)


def test_apply_is_m_times_b_minus_o(calibration):
    rng = np.random.default_rng(1)
    b = rng.normal(0.0, 50.0, (1000, 3))
    expected = (b - OFFSET) @ np.linalg.inv(W).T
    np.testing.assert_allclose(calibration.apply(b), expected, rtol=1e-13, atol=1e-12)
    # One reading (3,) gives (3,); any strides give the same rows.
    np.testing.assert_allclose(calibration.apply(b[7]), expected[7], rtol=1e-13)
    assert calibration.apply(b[7]).shape == (3,)
    np.testing.assert_array_equal(calibration.apply(b[::3]), calibration.apply(b)[::3])
    np.testing.assert_array_equal(calibration.apply(np.asfortranarray(b)),
                                  calibration.apply(b))
    assert calibration.apply(np.empty((0, 3))).shape == (0, 3)
    # A list is converted.
    np.testing.assert_allclose(calibration.apply(b[:2].tolist()), expected[:2], rtol=1e-13)


def test_calibration_properties(calibration):
    np.testing.assert_allclose(calibration.sensor_matrix, W, rtol=1e-12)
    np.testing.assert_allclose(calibration.bias, -np.linalg.inv(W) @ OFFSET, rtol=1e-13)
    identity = magcal.Calibration()
    np.testing.assert_array_equal(identity.matrix, np.eye(3))
    np.testing.assert_array_equal(identity.offset, np.zeros(3))
    # The properties are copies: the calibration does not change.
    calibration.matrix[0, 0] = 7.0
    assert calibration.matrix[0, 0] != 7.0


@pytest.mark.parametrize("bad, message", [
    (np.zeros((5, 2)), r"b must have shape \(n, 3\); got shape \(5, 2\)"),
    (np.zeros((5, 3, 1)), r"b must have shape \(n, 3\); got shape \(5, 3, 1\)"),
    (np.zeros(6), r"b must have shape \(n, 3\); got shape \(6,\)"),
    (np.zeros((5, 3), dtype=np.float32), r"b must be a float64 array; got dtype float32"),
    (np.zeros((5, 3), dtype=np.int64), r"b must be a float64 array; got dtype int64"),
    (np.zeros((5, 3), dtype=complex), r"b must be a float64 array; got dtype complex128"),
    ("bx,by,bz", r"b must be a float64 array of shape \(n, 3\); got <class 'str'>"),
    (np.zeros((0, 3)), r"b has no rows"),
])
def test_free_rejects_bad_arrays(bad, message):
    with pytest.raises(ValueError, match=message):
        magcal.Dataset.free(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_rejected(value, calibration):
    b = np.ones((6, 3))
    b[4, 1] = value
    text = repr(float(value))
    with pytest.raises(ValueError, match=rf"b\[4, 1\] is {text}: expected finite values"):
        magcal.Dataset.free(b)
    with pytest.raises(ValueError, match=r"b\[4, 1\]"):
        calibration.apply(b)
    with pytest.raises(ValueError, match=r"b\[4, 1\]"):
        magcal.allan(np.vstack([b] * 10), 10.0)
    angle = np.arange(6.0)
    angle[2] = value
    with pytest.raises(ValueError, match=r"angle_deg\[2\] is .*: expected finite values"):
        magcal.Dataset.turntable("x", angle, np.ones((6, 3)))
    with pytest.raises(ValueError, match="field"):
        magcal.calibrate(magcal.Dataset.free(np.ones((6, 3))), field=value)
    with pytest.raises(ValueError, match="offset"):
        magcal.Calibration(np.eye(3), [0.0, value, 0.0])
    with pytest.raises(ValueError, match="noise"):
        magcal.simulate_free(10, noise=value)


def test_turntable_rejects_bad_inputs():
    b = np.ones((6, 3))
    with pytest.raises(ValueError, match=r"angle_deg must have shape \(6,\)"):
        magcal.Dataset.turntable("x", np.arange(5.0), b)
    with pytest.raises(ValueError, match=r"sweep must have shape \(6,\)"):
        magcal.Dataset.turntable(["x", "y"], np.arange(6.0), b)
    with pytest.raises(ValueError, match=r"sweep\[3\] is 'w': expected 'x', 'y' or 'z'"):
        magcal.Dataset.turntable(["x", "x", "x", "w", "y", "y"], np.arange(6.0), b)
    with pytest.raises(ValueError, match=r"sweep\[1\] is 3"):
        magcal.Dataset.turntable(np.array([0, 3, 0, 0, 0, 0]), np.arange(6.0), b)
    with pytest.raises(ValueError, match="sweep='q' is not one of x, y, z"):
        magcal.Dataset.turntable("q", np.arange(6.0), b)
    with pytest.raises(ValueError, match="sweep x has 2 distinct angles: expected at least 3"):
        magcal.Dataset.turntable("x", np.array([0.0, 0, 0, 1, 1, 1]), b)
    with pytest.raises(ValueError, match="float64"):
        magcal.Dataset.turntable("x", np.arange(6, dtype=np.float32), b)


def test_free_time_stamps():
    b = np.ones((4, 3))
    d = magcal.Dataset.free(b, t_s=np.array([0.0, 0.1, 0.2, 0.3]), units="uT")
    np.testing.assert_array_equal(d.t_s, [0.0, 0.1, 0.2, 0.3])
    assert d.units == "uT" and d.kind == "free_rotation" and d.sample_count == 4
    with pytest.raises(ValueError, match=r"t_s\[2\] does not follow t_s\[1\]"):
        magcal.Dataset.free(b, t_s=np.array([0.0, 0.1, 0.1, 0.3]))
    with pytest.raises(ValueError, match=r"t_s must have shape \(4,\)"):
        magcal.Dataset.free(b, t_s=np.arange(3.0))


def test_matrix_and_vector_shapes():
    with pytest.raises(ValueError, match=r"matrix must have shape \(3, 3\); got shape \(2, 3\)"):
        magcal.Calibration(np.eye(3)[:2])
    with pytest.raises(ValueError, match=r"offset must have shape \(3,\)"):
        magcal.Calibration(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"matrix must have shape \(3, 3\); got shape \(4, 4\)"):
        magcal.simulate_turntable(matrix=np.eye(4))


def test_dataset_views(sample):
    n = len(sample.step_means)
    assert sample.step_means.shape == (n, 3) == sample.step_stddev.shape
    assert sample.step_angles_deg.shape == (n,) and sample.step_counts.shape == (n,)
    assert set(sample.step_sweeps.tolist()) == {"x", "y", "z"}
    assert sample.step_counts.sum() == sample.sample_count
    assert sample.samples.shape == (0, 3)  # turntable: kept only with keep_samples
    assert "turntable" in repr(sample)
    kept = magcal.simulate_turntable(sweeps="xy", step_deg=30.0, samples_per_step=4,
                                     keep_samples=True)
    assert kept.samples.shape == (2 * 12 * 4, 3)
    np.testing.assert_allclose(kept.samples.reshape(-1, 4, 3).mean(axis=1),
                               kept.step_means, rtol=1e-13, atol=1e-12 * FIELD)
