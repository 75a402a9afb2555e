"""The simulators, the Allan deviation and the Cramer-Rao bounds: the
program's numbers and the theory's."""

import json
import math

import numpy as np
import pytest

import magcal
from conftest import FIELD, OFFSET, W, run_program


def csv_list(v):
    return ",".join(repr(float(x)) for x in np.ravel(v))


def test_simulate_turntable_is_the_programs(program, tmp_path):
    path = tmp_path / "sim.csv"
    run_program(program, "simulate", "-o", path, "--matrix", csv_list(W), "--offset",
                csv_list(OFFSET), "--noise", 0.05, "--k2", "0.001,0,-0.002", "--field", 50.2,
                "--inclination", 58.5, "--azimuth", 70, "--sweeps", "zx", "--sweep-deg", 90,
                "--step-deg", 3, "--samples-per-step", 5, "--seed", 7, "--quiet")
    ours = magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.05,
                                     k2=np.array([0.001, 0.0, -0.002]), field=50.2,
                                     inclination_deg=58.5, azimuth_deg=70.0, sweeps="zx",
                                     sweep_deg=90.0, step_deg=3.0, samples_per_step=5,
                                     seed=7)
    theirs = magcal.Dataset.from_csv(path)
    assert ours.kind == theirs.kind == "turntable" and ours.source == "simulated"
    # 17 significant digits in the file: the same doubles.
    np.testing.assert_array_equal(ours.step_means, theirs.step_means)
    np.testing.assert_array_equal(ours.step_angles_deg, theirs.step_angles_deg)
    np.testing.assert_array_equal(ours.step_sweeps, theirs.step_sweeps)
    assert ours.step_sweeps[0] == "z" and len(ours.step_means) == 2 * 30


def test_simulate_free_is_the_programs(program, tmp_path):
    path = tmp_path / "free.csv"
    run_program(program, "simulate", "-o", path, "--free", 250, "--matrix", csv_list(W),
                "--offset", csv_list(OFFSET), "--noise", 0.2, "--field", 48.5,
                "--seed", 12, "--quiet")
    ours = magcal.simulate_free(250, matrix=W, offset=OFFSET, noise=0.2, field=48.5, seed=12)
    np.testing.assert_array_equal(ours.samples, magcal.Dataset.from_csv(path).samples)
    # Noise-free, every reading is W B + o with |B| = F.
    clean = magcal.simulate_free(250, matrix=W, offset=OFFSET, field=48.5, seed=12).samples
    B = (clean - OFFSET) @ np.linalg.inv(W).T
    np.testing.assert_allclose(np.linalg.norm(B, axis=1), 48.5, rtol=1e-12)


def test_allan_is_the_programs(program, tmp_path):
    rng = np.random.default_rng(21)
    sigma = np.array([0.04, 0.06, 0.05])
    n = 20000
    b = rng.normal(0.0, 1.0, (n, 3)) * sigma + OFFSET
    path = tmp_path / "static.csv"
    with open(path, "w") as f:
        f.write("bx,by,bz\n")
        for row in b:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    out = tmp_path / "allan.json"
    run_program(program, "allan", path, "--rate", 50, "--json", out, "--quiet")
    expected = json.load(open(out))
    r = magcal.allan(b, 50.0)
    np.testing.assert_allclose(r.tau_s, expected["tau_s"], rtol=1e-15)
    np.testing.assert_array_equal(r.m, expected["m"])
    np.testing.assert_allclose(r.oadev, expected["oadev"], rtol=1e-12)
    np.testing.assert_allclose(r.adev, expected["adev"], rtol=1e-12)
    np.testing.assert_allclose(r.white_noise, expected["white_noise"], rtol=1e-12)
    assert r.recommended_samples_per_step == expected["recommended_samples_per_step"]
    assert r.samples == n and r.rate_hz == 50.0
    # White noise: the overlapping deviation at tau0 is sigma. Its variance
    # estimate, the mean of (y_{k+1} - y_k)^2 / 2 over n - 1 lag-1
    # correlated differences, has relative standard deviation sqrt(3 / n),
    # so the deviation sqrt(3 / n) / 2 = 0.61 % here: 5 of them.
    tol = 5 * math.sqrt(3.0 / n) / 2
    np.testing.assert_allclose(r.white_noise, sigma, rtol=tol)
    np.testing.assert_allclose(r.white_noise_density, sigma * math.sqrt(1 / 50.0), rtol=tol)
    # The taus given are rounded to multiples of 1 / rate.
    r = magcal.allan(b, 50.0, taus=[0.02, 0.1, 0.52])
    np.testing.assert_allclose(r.tau_s, [0.02, 0.1, 0.52], rtol=1e-12)
    np.testing.assert_array_equal(r.m, [1, 5, 26])
    with pytest.raises(ValueError, match="rate"):
        magcal.allan(b, 0.0)


def test_crlb_norm_only_on_the_sphere():
    """Identity sensor, F known, N uniformly random directions: the offset's
    information is sum u u^T / sigma^2 ~ N / (3 sigma^2) I, uncoupled from
    M's (odd against even moments of u), so its bound is sigma sqrt(3 / N).
    The sample moments of N = 3000 directions differ from 1/3 by about
    sqrt((1/5 - 1/9) / N) = 0.54 % (relative 1.6 %), coupling terms by as
    much: 8 % (5 of them) covers both."""
    n, sigma = 3000, 0.25
    design = magcal.simulate_free(n, field=FIELD, seed=4)
    bound = magcal.crlb_norm_only(design, noise=sigma)
    assert bound.usable and bound.status == "success" and bound.observations == n
    np.testing.assert_allclose(bound.offset_std, sigma * math.sqrt(3.0 / n), rtol=0.08)
    assert np.all(np.isnan(bound.misalignment_std_deg))
    assert bound.covariance.shape == (15, 15)
    # Linear in the noise.
    double = magcal.crlb_norm_only(design, noise=2 * sigma)
    np.testing.assert_allclose(double.offset_std, 2 * bound.offset_std, rtol=1e-12)
    np.testing.assert_allclose(double.nonorthogonality_std_deg,
                               2 * bound.nonorthogonality_std_deg, rtol=1e-12)
    with pytest.raises(ValueError):
        magcal.crlb_norm_only(design)  # no noise


def test_crlb_known_angle_is_the_fits_standard_error():
    """The known-angle fit is efficient: on 3 x 120 steps of 20 samples at
    sigma = 0.3, its standard errors (the information at the estimate, the
    noise pooled from 6,840 degrees of freedom: 1 / sqrt(2 dof) = 0.86 %)
    equal the bound at the truth within 5 % (5 of those, plus the
    O(sigma / F) change of the information between estimate and truth)."""
    kwargs = dict(matrix=W, offset=OFFSET, field=FIELD, step_deg=3.0, samples_per_step=20)
    design = magcal.simulate_turntable(noise=0.0, **kwargs)
    bound = magcal.crlb_known_angle(design, matrix=W, offset=OFFSET, noise=0.3, field=FIELD)
    assert bound.usable, bound.message
    assert "zero_x_rad" in bound.chart and "field_elevation_rad" in bound.chart
    data = magcal.simulate_turntable(noise=0.3, seed=8, **kwargs)
    r = magcal.calibrate(data, method="turntable", field=FIELD, weighting="pooled")
    np.testing.assert_allclose(r.turntable.offset_std, bound.offset_std, rtol=0.05)
    np.testing.assert_allclose(r.turntable.misalignment_std_deg, bound.misalignment_std_deg,
                               rtol=0.05)
    with pytest.raises(ValueError):
        magcal.crlb_known_angle(magcal.simulate_free(100), noise=0.1)
