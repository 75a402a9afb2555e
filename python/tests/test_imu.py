"""magcal.fit_imu: the magnetometer calibrated with its accelerometer, the same
numbers as the library's (noise-free truths recovered), and errors named."""

import math

import numpy as np
import pytest

import magcal


def rotation(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return rotation(np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis]))


WA = np.array([[1.0213, 0.0127, -0.0084], [0.0, 0.9871, 0.0153], [0.0, 0.0, 1.0042]])
OA = np.array([0.0213, -0.0137, 0.0311])
WM0 = np.array([[1.037, 0.021, -0.013], [0.0, 0.962, 0.028], [0.0, 0.0, 1.011]])
R = axis_angle([0.36, -0.48, 0.8], math.radians(2.0))
OM = np.array([31.7, -18.2, 45.3])
F, DIP = 48.5, math.radians(66.6)


def poses(n, seed):
    rng = np.random.default_rng(seed)
    up = np.array([0.0, 0.0, 1.0])
    m = F * np.array([math.cos(DIP), 0.0, -math.sin(DIP)])
    wm = WM0 @ R.T
    a = np.array([WA @ (rotation(q) @ up) + OA for q in rng.normal(size=(n, 4))])
    rng = np.random.default_rng(seed)
    b = np.array([wm @ (rotation(q) @ m) + OM for q in rng.normal(size=(n, 4))])
    return b, a


def test_noise_free_poses_give_both_sensors_and_their_rotation():
    b, a = poses(24, 3)
    r = magcal.fit_imu(b, a, field=F)
    assert r.usable and r.status == "success", r.message
    np.testing.assert_allclose(r.accelerometer.matrix, np.linalg.inv(WA), atol=1e-9)
    np.testing.assert_allclose(r.accelerometer.offset, OA, atol=1e-9)
    np.testing.assert_allclose(r.magnetometer.matrix, np.linalg.inv(WM0 @ R.T), atol=1e-9)
    np.testing.assert_allclose(r.magnetometer.offset, OM, atol=1e-9)
    np.testing.assert_allclose(r.alignment, R, atol=1e-9)
    assert abs(np.linalg.norm(r.alignment_deg) - 2.0) < 1e-9
    assert abs(r.dip_deg - math.degrees(DIP)) < 1e-9
    assert r.alignment_std_deg.shape == (3,)
    e = r.heading_error_by_heading_deg
    assert e.shape == (360,)
    assert abs(e.max() - r.heading_error_max_deg) < 1e-15
    assert abs(math.sqrt((e ** 2).mean()) - r.heading_error_rms_deg) < 1e-12
    assert repr(r) == "<magcal.ImuResult success>"


def test_too_few_poses_is_a_status_and_bad_arrays_raise():
    b, a = poses(9, 3)
    r = magcal.fit_imu(b, a, field=F)
    assert r.status == "too_few_poses" and not r.usable
    assert "9 poses; at least 10" in r.message
    with pytest.raises(ValueError, match="same number of rows"):
        magcal.fit_imu(b, a[:5])
    with pytest.raises(ValueError, match="gravity must be positive"):
        magcal.fit_imu(b, a, gravity=0.0)
    with pytest.raises(ValueError, match="mag_noise must be positive"):
        magcal.fit_imu(b, a, mag_noise=-1.0)


def rolled_shots():
    """8 poses spread over the sphere, then two rolls of 8 pointing a laser
    0.7 deg off +y at a target (azimuth 30 and 250 deg, inclination 10 and
    -25), 45 deg a shot: noise-free readings, the groups and the laser."""
    laser = axis_angle([0.6, 0.0, 0.8], math.radians(0.7)) @ np.array([0.0, 1.0, 0.0])
    rng = np.random.default_rng(11)
    attitudes = [rotation(q) for q in rng.normal(size=(8, 4))]
    groups = []
    for az, inc in ((30.0, 10.0), (250.0, -25.0)):
        az, inc = math.radians(az), math.radians(inc)
        w = np.array([math.cos(inc) * math.cos(az), -math.cos(inc) * math.sin(az), math.sin(inc)])
        # The rotation taking w (world) to the laser (body), about w x laser.
        c = np.cross(w, laser)
        r0 = axis_angle(c, math.atan2(np.linalg.norm(c), w @ laser))
        groups.append(list(range(len(attitudes), len(attitudes) + 8)))
        attitudes += [axis_angle(laser, 0.25 * math.pi * k + 0.1) @ r0 for k in range(8)]
    up = np.array([0.0, 0.0, 1.0])
    m = F * np.array([math.cos(DIP), 0.0, -math.sin(DIP)])
    a = np.array([WA @ (r @ up) + OA for r in attitudes])
    b = np.array([WM0 @ R.T @ (r @ m) + OM for r in attitudes])
    return b, a, groups, laser


def test_pointing_groups_hold_each_target():
    b, a, groups, laser = rolled_shots()
    r = magcal.fit_imu(b, a, field=F, pointing_axis=(0, 1, 0), pointing_groups=groups)
    assert r.usable, r.message
    np.testing.assert_allclose(r.pointing_axis, laser, atol=1e-9)
    assert abs(r.pointing_axis_angle_deg - 0.7) < 1e-9
    assert r.pointing_axis_std_deg > 0
    np.testing.assert_allclose(r.targets, [(30.0, 10.0), (250.0, -25.0)], atol=1e-9)
    d = r.directions(b, a, r.pointing_axis)
    assert d.shape == (24, 2)
    np.testing.assert_allclose(d[8:16], [(30.0, 10.0)] * 8, atol=1e-9)
    np.testing.assert_allclose(d[16:], [(250.0, -25.0)] * 8, atol=1e-9)
    free = magcal.fit_imu(b, a, field=F)
    assert math.isnan(free.pointing_axis[0]) and free.targets == []
    with pytest.raises(ValueError, match="both or neither"):
        magcal.fit_imu(b, a, pointing_groups=groups)
    with pytest.raises(ValueError, match="not among the 24 poses"):
        magcal.fit_imu(b, a, pointing_axis=(0, 1, 0), pointing_groups=[[0, 30]])
    with pytest.raises(ValueError, match="in two pointing groups"):
        magcal.fit_imu(b, a, pointing_axis=(0, 1, 0), pointing_groups=[[0, 1], [1, 2]])
    with pytest.raises(ValueError, match="at least two poses"):
        magcal.fit_imu(b, a, pointing_axis=(0, 1, 0), pointing_groups=[[3]])
    with pytest.raises(ValueError, match="must be an int"):
        magcal.fit_imu(b, a, pointing_axis=(0, 1, 0), pointing_groups=[[0, 1.5]])
    with pytest.raises(ValueError, match="lists of pose indices"):
        magcal.fit_imu(b, a, pointing_axis=(0, 1, 0), pointing_groups=3)
    with pytest.raises(ValueError, match="3 numbers"):
        magcal.fit_imu(b, a, pointing_axis="010", pointing_groups=groups)
    with pytest.raises(ValueError, match="pointing_axis is zero"):
        magcal.fit_imu(b, a, pointing_axis=(0, 0, 0), pointing_groups=groups)


def test_calibrate_method_imu_is_fit_imu():
    """magcal.calibrate(b, method="imu", a=a) is the joint fit, as the
    program's --method imu; with noise, the same numbers as fit_imu."""
    b, a = poses(30, 11)
    rng = np.random.default_rng(12)
    b = b + 0.05 * rng.normal(size=b.shape)
    a = a + 0.001 * rng.normal(size=a.shape)
    r = magcal.calibrate(b, method="imu", a=a, field=F)
    f = magcal.fit_imu(b, a, field=F)
    assert r.usable, r.message
    np.testing.assert_array_equal(r.magnetometer.matrix, f.magnetometer.matrix)
    np.testing.assert_array_equal(r.accelerometer.offset, f.accelerometer.offset)
    assert r.dip_deg == f.dip_deg
    with pytest.raises(ValueError, match="needs a="):
        magcal.calibrate(b, method="imu", field=F)
    with pytest.raises(ValueError, match="gauge, robust: not options of method='imu'"):
        magcal.calibrate(b, method="imu", a=a, gauge="symmetric", robust="huber")
    with pytest.raises(ValueError, match="a: options of method='imu' only"):
        magcal.calibrate(magcal.simulate_free(100), a=a)


def test_weights_are_poses_repeated():
    """A pose of weight k is k copies of it (the noises given): one
    calibration, to the solver's tolerance."""
    b, a = poses(16, 5)
    rng = np.random.default_rng(6)
    b = b + 0.05 * rng.normal(size=b.shape)
    a = a + 0.001 * rng.normal(size=a.shape)
    k = 1 + np.arange(16) % 3
    w = magcal.fit_imu(b, a, field=F, mag_noise=0.05, accel_noise=0.001, weights=k)
    r = magcal.fit_imu(np.repeat(b, k, axis=0), np.repeat(a, k, axis=0), field=F,
                       mag_noise=0.05, accel_noise=0.001)
    assert w.usable and r.usable
    np.testing.assert_allclose(w.magnetometer.matrix, r.magnetometer.matrix, atol=1e-7)
    assert abs(w.dip_deg - r.dip_deg) < 1e-7
    with pytest.raises(ValueError, match="weights must be 16 positive numbers"):
        magcal.fit_imu(b, a, weights=k[:5])
    with pytest.raises(ValueError, match="weights must be positive"):
        magcal.fit_imu(b, a, weights=np.zeros(16))


def test_the_predicted_azimuth_error_at_each_pose():
    """One value a pose, for the axis asked (the body's x by default)."""
    b, a = poses(24, 3)
    rng = np.random.default_rng(4)
    b = b + 0.05 * rng.normal(size=b.shape)
    a = a + 0.001 * rng.normal(size=a.shape)
    x = magcal.fit_imu(b, a, field=F)
    y = magcal.fit_imu(b, a, field=F, azimuth_axis=(0, 2, 0))
    assert x.azimuth_error_per_pose_deg.shape == (24,)
    np.testing.assert_array_equal(x.azimuth_axis, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(y.azimuth_axis, [0.0, 1.0, 0.0])
    assert np.all(y.azimuth_error_per_pose_deg > 0)
    assert not np.array_equal(x.azimuth_error_per_pose_deg, y.azimuth_error_per_pose_deg)
    with pytest.raises(ValueError, match="azimuth_axis"):
        magcal.fit_imu(b, a, azimuth_axis=(0, 0))
