#!/usr/bin/env python3
"""Calibrate a recording from Python, notebook style: read it, calibrate it
as `magcal calibrate` does, apply the calibration to the readings and plot
|B| before and after (with matplotlib where it is installed).

    PYTHONPATH=build/python python3 examples/python/calibrate_recording.py \\
        examples/data/hmc2003_turntable.csv --field 48.5 --plot calibrated.png
"""

import argparse
import sys

import numpy as np

import magcal


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", help="a turntable or free-rotation CSV file")
    parser.add_argument("--field", type=float, default=None,
                        help="the local field magnitude in the readings' units")
    parser.add_argument("--method", default="fit", help="fit, turntable, all, ...")
    parser.add_argument("--plot", help="write the figure to this PNG file")
    args = parser.parse_args()

    data = magcal.Dataset.from_csv(args.csv)
    print(data)
    result = magcal.calibrate(data, method=args.method, field=args.field)
    cal = result.calibration
    if cal is None:
        print("no calibration:", result.no_calibration_reason)
        return 3
    np.set_printoptions(precision=6, suppress=True)
    print(f"calibration by {cal.method}: {cal.reason}")
    print("M =\n", cal.matrix)
    print("o =", cal.offset, " b0 = -M o =", cal.bias)
    if result.fit is not None and result.fit.offset_std is not None:
        print("offset standard errors (norm fit):", result.fit.offset_std)
    for code, w in zip(result.warning_codes, result.warnings):
        print(f"warning ({code}):", w)

    # The readings: step means of turntable data, samples of free rotation.
    raw = data.step_means if data.kind == "turntable" else data.samples
    calibrated = cal.apply(raw)
    before = np.linalg.norm(raw - raw.mean(axis=0), axis=1)
    after = np.linalg.norm(calibrated, axis=1)
    target = args.field if args.field else 1.0
    print(f"|B| over {len(raw)} readings: {after.mean():.6f} +- {after.std():.6f} "
          f"(target {target}); raw |b - mean| spread {before.std():.4f}")

    if args.plot:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: no plot")
            return 0
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(before / before.mean() * target, ".", ms=2, label="raw |b - mean|, scaled")
        ax.plot(after, ".", ms=2, label="calibrated |M (b - o)|")
        ax.axhline(target, color="k", lw=0.8)
        ax.set_xlabel("reading")
        ax.set_ylabel("field magnitude")
        ax.set_title(f"{data.source}: calibration by {cal.method}")
        ax.legend()
        fig.savefig(args.plot, dpi=100)
        print("plot:", args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
