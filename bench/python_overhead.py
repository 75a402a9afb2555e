#!/usr/bin/env python3
"""The Python binding's overhead: magcal.calibrate on the paper-sized
experiment (3 sweeps of 450 one-degree steps, 100 samples a step: 135,000
samples; the sensor, noise and seed of bench/bench_pipeline.cc) against the
C++ call (BM_CalibratePaperSized, BM_CalibratePaperSizedFromSamples).

    PYTHONPATH=build/python python3 bench/python_overhead.py \\
        --bench build/bin/magcal_bench

Rounds of the C++ benchmarks (--repetitions each) and the Python calls
(--repetitions of the mean of 20 calls each), interleaved so that a change
of the machine's load meets both; the median and the minimum of each, of
the wall time and of the CPU time of the calling thread (Python
time.thread_time, Google Benchmark's CPU time: the calls here run on one
thread):
  calibrate          magcal.calibrate(data, field=48.5) on a Dataset made
                     from the numpy arrays: against BM_CalibratePaperSized
                     (Calibrate + the JSON view);
  from_numpy         Dataset.turntable(sweep, angle_deg, b) from the
                     (135000, 3) float64 array, then magcal.calibrate:
                     against BM_CalibratePaperSizedFromSamples.
  turntable_only     Dataset.turntable alone (averaging the samples into steps).
Without --bench only the Python side is timed. --quick: one call each and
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


def python_ms(fn, repetitions, inner):
    """Per repetition, the mean wall time and the mean CPU time of this
    thread (the calls run on it) of `inner` calls, ms."""
    fn()  # warm up
    wall, cpu = [], []
    for _ in range(repetitions):
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(inner):
            fn()
        wall.append(1e3 * (time.perf_counter() - t0) / inner)
        cpu.append(1e3 * (time.thread_time() - c0) / inner)
    return wall, cpu


def cpp_ms(bench, repetitions):
    """Per repetition, the wall time per iteration of each C++ benchmark, ms."""
    out = subprocess.run(
        [bench, "--benchmark_filter=BM_CalibratePaperSized",
         f"--benchmark_repetitions={repetitions}", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    times = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type", "iteration") == "iteration":
            scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b["time_unit"]]
            wall, cpu = times.setdefault(b["run_name"], ([], []))
            wall.append(b["real_time"] * scale)
            cpu.append(b["cpu_time"] * scale)
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", help="build/bin/magcal_bench, for the C++ figures")
    parser.add_argument("--rounds", type=int, default=6,
                        help="rounds of C++ then Python runs, interleaved (default 6)")
    parser.add_argument("--repetitions", type=int, default=5,
                        help="repetitions of each side per round (default 5)")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    rounds, reps, inner = (1, 1, 1) if args.quick else (args.rounds, args.repetitions, 20)

    sweep, angle, b, sim = paper_sized_arrays()
    assert b.shape == (135000, 3) and b.dtype == np.float64
    data = magcal.Dataset.turntable(sweep, angle, b)
    np.testing.assert_array_equal(data.step_means, sim.step_means)
    r = magcal.calibrate(data, field=48.5)
    assert r.calibration is not None, r.no_calibration_reason

    cases = {
        "calibrate": lambda: magcal.calibrate(data, field=48.5),
        "from_numpy": lambda: magcal.calibrate(magcal.Dataset.turntable(sweep, angle, b),
                                               field=48.5),
        "turntable_only": lambda: magcal.Dataset.turntable(sweep, angle, b),
    }
    pairs = {"calibrate": "BM_CalibratePaperSized",
             "from_numpy": "BM_CalibratePaperSizedFromSamples"}
    py = {name: ([], []) for name in cases}
    cpp = {name: ([], []) for name in pairs.values()}
    compare = args.bench and not args.quick
    for _ in range(rounds):
        # Interleaved, so that a change of the machine's load meets both.
        if compare:
            for name, (wall, cpu) in cpp_ms(args.bench, reps).items():
                cpp[name][0].extend(wall)
                cpp[name][1].extend(cpu)
        for name, fn in cases.items():
            wall, cpu = python_ms(fn, reps, inner)
            py[name][0].extend(wall)
            py[name][1].extend(cpu)

    def summary(t):
        return (f"wall median {statistics.median(t[0]):.3f} ms, min {min(t[0]):.3f} ms; "
                f"CPU median {statistics.median(t[1]):.3f} ms, min {min(t[1]):.3f} ms")

    def overhead(p, c):
        return ", ".join(
            f"{what} median {100 * (statistics.median(p[k]) / statistics.median(c[k]) - 1):+.1f} %"
            f" min {100 * (min(p[k]) / min(c[k]) - 1):+.1f} %"
            for k, what in ((0, "wall"), (1, "CPU")))

    n = rounds * reps
    for name, t in py.items():
        print(f"python {name}: {summary(t)} ({n} repetitions of {inner} calls)")
    if compare:
        for name, bench_name in pairs.items():
            c, p = cpp[bench_name], py[name]
            print(f"C++ {bench_name}: {summary(c)} ({len(c[0])} repetitions)")
            print(f"overhead of {name}: {overhead(p, c)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
