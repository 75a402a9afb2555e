#!/usr/bin/env python3
"""The Python binding's overhead: magcal.calibrate on the paper-sized
experiment (3 sweeps of 450 one-degree steps, 100 samples a step: 135,000
samples; the sensor, noise and seed of bench/bench_pipeline.cc) against the
C++ call (BM_CalibratePaperSized, BM_CalibratePaperSizedFromSamples).

    PYTHONPATH=build/python python3 bench/python_overhead.py \\
        --bench build/bin/magcal_bench --repetitions 30

Times, each the median of --repetitions runs:
  calibrate          magcal.calibrate(data, field=48.5) on a Dataset made
                     from the numpy arrays: against BM_CalibratePaperSized
                     (Calibrate + the JSON view);
  from_numpy         Dataset.turntable(sweep, angle_deg, b) from the
                     (135000, 3) float64 array, then magcal.calibrate:
                     against BM_CalibratePaperSizedFromSamples.
Without --bench only the Python side is timed. --quick: one repetition and
no comparison (the ctest smoke run).
"""

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np

import magcal

W = np.array([[1.0731, 0.0213, -0.0147],
              [0.0089, 0.9418, 0.0311],
              [-0.0262, 0.0175, 1.1123]])
OFFSET = np.array([3.719, -1.284, 0.4517])


def paper_sized_arrays():
    sim = magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.406, sweep_deg=450.0,
                                    samples_per_step=100, keep_samples=True, seed=42)
    counts = sim.step_counts
    sweep = np.repeat(sim.step_sweeps, counts)
    angle = np.repeat(sim.step_angles_deg, counts)
    return sweep, angle, sim.samples, sim


def median_ms(fn, repetitions):
    fn()  # warm up
    times = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def cpp_ms(bench, repetitions):
    out = subprocess.run(
        [bench, "--benchmark_filter=BM_CalibratePaperSized",
         f"--benchmark_repetitions={repetitions}", "--benchmark_format=json",
         "--benchmark_report_aggregates_only=true"],
        check=True, capture_output=True, text=True).stdout
    medians = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b["time_unit"]]
            medians[b["run_name"]] = b["real_time"] * scale
    return medians


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", help="build/bin/magcal_bench, for the C++ figures")
    parser.add_argument("--repetitions", type=int, default=30)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    reps = 1 if args.quick else args.repetitions

    sweep, angle, b, sim = paper_sized_arrays()
    assert b.shape == (135000, 3) and b.dtype == np.float64
    data = magcal.Dataset.turntable(sweep, angle, b)
    np.testing.assert_array_equal(data.step_means, sim.step_means)
    r = magcal.calibrate(data, field=48.5)
    assert r.calibration is not None, r.no_calibration_reason

    py = {
        "calibrate": median_ms(lambda: magcal.calibrate(data, field=48.5), reps),
        "from_numpy": median_ms(
            lambda: magcal.calibrate(magcal.Dataset.turntable(sweep, angle, b), field=48.5),
            reps),
        "turntable_only": median_ms(lambda: magcal.Dataset.turntable(sweep, angle, b), reps),
    }
    print(f"python: calibrate {py['calibrate']:.3f} ms, Dataset.turntable + calibrate "
          f"{py['from_numpy']:.3f} ms (Dataset.turntable alone {py['turntable_only']:.3f} ms); "
          f"median of {reps}")
    if args.bench and not args.quick:
        cpp = cpp_ms(args.bench, reps)
        pairs = [("calibrate", "BM_CalibratePaperSized"),
                 ("from_numpy", "BM_CalibratePaperSizedFromSamples")]
        for name, bench_name in pairs:
            c = cpp[bench_name]
            print(f"{name}: python {py[name]:.3f} ms, C++ {bench_name} {c:.3f} ms, "
                  f"overhead {100 * (py[name] / c - 1):+.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
