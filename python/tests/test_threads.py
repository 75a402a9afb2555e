"""The GIL is released while data are read and fitted: two threads
calibrate at once, and other Python threads run meanwhile."""

import sys
import threading
import time

import numpy as np

import magcal
from conftest import FIELD, OFFSET, W


def test_two_threads_give_the_sequential_results(sample_csv):
    datasets = [
        magcal.simulate_turntable(matrix=W, offset=OFFSET, noise=0.3, field=FIELD,
                                  step_deg=2.0, samples_per_step=20, seed=s)
        for s in (1, 2)
    ]
    sequential = [magcal.calibrate(d, method="all", field=FIELD).to_dict() for d in datasets]
    results = [None, None]
    files = [None, None]

    def work(i):
        files[i] = magcal.Dataset.from_csv(sample_csv)
        results[i] = magcal.calibrate(datasets[i], method="all", field=FIELD).to_dict()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == sequential
    np.testing.assert_array_equal(files[0].step_means, files[1].step_means)


def test_other_threads_run_during_a_fit():
    """A bootstrap-corrected fit of 40,000 samples on one thread (a few
    tenths of a second): while it runs, this thread keeps running. Held, the
    GIL would stop it for the whole call: one gap as long as the call."""
    data = magcal.simulate_free(40000, matrix=W, offset=OFFSET, noise=1.0, field=FIELD,
                                seed=9)
    span = {}

    def work():
        span["t0"] = time.perf_counter()
        span["result"] = magcal.calibrate(data, field=FIELD, bias_correction="bootstrap",
                                          threads=1, binning="off")
        span["t1"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    t0, t1 = span["t0"], span["t1"]
    duration = t1 - t0
    assert span["result"].fit.bias_correction is not None
    # The call must be long against the interpreter's switch interval (5 ms)
    # for the test to tell the two cases apart.
    assert duration > 20 * sys.getswitchinterval(), duration
    inside = [t0] + [t for t in ticks if t0 < t < t1] + [t1]
    largest_gap = max(b - a for a, b in zip(inside, inside[1:]))
    assert largest_gap < 0.5 * duration, (largest_gap, duration, len(inside))
