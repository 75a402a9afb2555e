#!/usr/bin/env python3
"""Would a nonlinear magnetometer term in the joint fit meet issue 30's roll
target on the SAP5 instruments? A side study, not a test: the joint fit has
no nonlinear term, so this one puts it outside, around the fit.

    PYTHONPATH=build/python python3 bench/sap5_nonlinear_probe.py \\
        DATA_DIR [--devices ab,ai,...]

DATA_DIR holds the nine devices' <device>.json (24 shots: 8 spread, then two
rolls of 8 about the laser, +y). For each device it prints the azimuth
spread (circular std, deg) of the fitted laser within each roll:

  stored        the device's own calibration, A (raw + b), its matrix and
                offset only (the table issue 30 names);
  stored_nl     the same with the device's nine nonlinear terms applied as
                its library applies them (three gaussians a magnetometer
                axis, centres -1, 0, 1 and width 0.5 of the centred reading
                times A's first entry);
  linear        magcal.fit_imu with both rolls held (pointing_groups);
  poly          the same fit of the readings corrected by
                x + s (c2 (x/s)^2 + c3 (x/s)^3) per axis (s = 50 uT), the
                six c found by Nelder-Mead on the fit's magnetometer noise
                (its profile likelihood), the fit redone at each step;
  held-out      each roll under a fit on the 8 spread shots and the other
                roll: linear / poly.

The Nelder-Mead is a plain one (no SciPy on the target machines); each
device takes about 15 s.
"""
import argparse
import json
import math
import os
import re
import sys

import numpy as np

import magcal

ROLLS = [list(range(8, 16)), list(range(16, 24))]
SCALE = 50.0  # uT, the nonlinear term's unit reading


def load(path):
    # The files write NaN, which JSON does not have.
    with open(path, encoding="utf-8") as f:
        j = json.loads(re.sub(r"\bNaN\b", "null", f.read()))

    def first(flat):
        return np.array([x for x in flat if x is not None][:72]).reshape(24, 3)

    # shots.grav is the gravity vector; the fit wants the specific force.
    return first(j["shots"]["mag"]), -first(j["shots"]["grav"]), j["conf"]["calib"]


def circular_std_deg(rad):
    r = math.hypot(np.mean(np.cos(rad)), np.mean(np.sin(rad)))
    return math.degrees(math.sqrt(-2.0 * math.log(r)))


def stored_spreads(b, a, calib, nonlinear):
    """Each roll's +y azimuth spread under the device's calibration."""
    cm, ca = calib["mag"], calib["accel"]
    m = np.array(cm[:9]).reshape(3, 3)
    d = b + np.array(cm[9:12])
    if nonlinear:
        p = np.array(cm[12:21]).reshape(3, 3)
        s = m[0, 0]
        centres = np.array([-1.0, 0.0, 1.0])
        for k in range(3):
            g = np.exp(-(((d[:, k:k + 1] * s - centres) / 0.5) ** 2))
            d[:, k] += g @ p[k] / s
    field = d @ m.T
    # The stored accelerometer calibrates the gravity vector: negate back.
    grav = (-a + np.array(ca[9:12])) @ np.array(ca[:9]).reshape(3, 3).T
    out = []
    for roll in ROLLS:
        bn = field[roll] / np.linalg.norm(field[roll], axis=1)[:, None]
        gn = grav[roll] / np.linalg.norm(grav[roll], axis=1)[:, None]
        east = np.cross(bn, gn)
        east /= np.linalg.norm(east, axis=1)[:, None]
        north = np.cross(gn, east)
        out.append(circular_std_deg(np.arctan2(east[:, 1], north[:, 1])))
    return out


def corrected(b, c):
    if c is None:
        return b
    c = np.asarray(c).reshape(3, 2)
    x = b / SCALE
    return b + SCALE * (c[:, 0] * x**2 + c[:, 1] * x**3)


def fit(b, a, groups, c=None):
    return magcal.fit_imu(corrected(b, c), a, pointing_groups=groups,
                          pointing_axis=[0.0, 1.0, 0.0])


def roll_spread(r, b, a, roll, c=None):
    d = r.directions(corrected(b[roll], c), a[roll], r.pointing_axis)
    return circular_std_deg(np.radians(d[:, 0]))


def nelder_mead(f, x0, step=0.01, iterations=400):
    xs = [np.array(x0, float)]
    for i in range(len(x0)):
        x = np.array(x0, float)
        x[i] += step
        xs.append(x)
    fs = [f(x) for x in xs]
    for _ in range(iterations):
        order = np.argsort(fs)
        xs = [xs[i] for i in order]
        fs = [fs[i] for i in order]
        c = np.mean(xs[:-1], axis=0)
        xr = c + (c - xs[-1])
        fr = f(xr)
        if fr < fs[0]:
            xe = c + 2.0 * (c - xs[-1])
            fe = f(xe)
            xs[-1], fs[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < fs[-2]:
            xs[-1], fs[-1] = xr, fr
        else:
            xc = c + 0.5 * (xs[-1] - c)
            fc = f(xc)
            if fc < fs[-1]:
                xs[-1], fs[-1] = xc, fc
            else:
                xs = [xs[0]] + [xs[0] + 0.5 * (x - xs[0]) for x in xs[1:]]
                fs = [fs[0]] + [f(x) for x in xs[1:]]
    return xs[int(np.argmin(fs))]


def fit_poly(b, a, groups):
    def cost(c):
        r = fit(b, a, groups, c)
        return 2.0 * math.log(r.mag_noise) if r.usable else 1e9

    return nelder_mead(cost, np.zeros(6))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data_dir")
    ap.add_argument("--devices", default="ab,ai,bh,bi,ee,fb,hj,hj2,jd")
    args = ap.parse_args()
    print("device | stored | stored_nl | linear | poly | held-out linear / poly"
          " | mag noise linear, poly (uT)")
    for name in args.devices.split(","):
        b, a, calib = load(os.path.join(args.data_dir, name + ".json"))
        st = stored_spreads(b, a, calib, False)
        sn = stored_spreads(b, a, calib, True)
        r0 = fit(b, a, ROLLS)
        lin = [roll_spread(r0, b, a, roll) for roll in ROLLS]
        c = fit_poly(b, a, ROLLS)
        r1 = fit(b, a, ROLLS, c)
        poly = [roll_spread(r1, b, a, roll, c) for roll in ROLLS]
        held = []
        for k in range(2):
            idx = list(range(8)) + ROLLS[1 - k]
            group = [list(range(8, 16))]
            rl = fit(b[idx], a[idx], group)
            ck = fit_poly(b[idx], a[idx], group)
            rp = fit(b[idx], a[idx], group, ck)
            held.append((roll_spread(rl, b, a, ROLLS[k]),
                         roll_spread(rp, b, a, ROLLS[k], ck)))
        print(f"{name} | {st[0]:.2f} {st[1]:.2f} | {sn[0]:.2f} {sn[1]:.2f} | "
              f"{lin[0]:.2f} {lin[1]:.2f} | {poly[0]:.2f} {poly[1]:.2f} | "
              f"{held[0][0]:.2f}/{held[0][1]:.2f} {held[1][0]:.2f}/"
              f"{held[1][1]:.2f} | {r0.mag_noise:.3f}, {r1.mag_noise:.3f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
