"""The GIL is released while the detector runs: while one thread detects, another thread keeps
running Python code (this holds on any core count and any load).

A timed check (a detecting and a Python thread in parallel taking clearly less than the two in
sequence) was removed: it measured speed in a test, failed on a loaded machine, and the project
keeps speed to benchmarks."""

import threading
import time

import numpy as np

import gtd


def bumpy_cloud(n=300, seed=1):
    rng = np.random.default_rng(seed)
    g = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(g, g)
    z = 0.12 * np.sin(5 * x) * np.cos(4 * y) + 0.002 * rng.standard_normal(x.shape)
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def test_other_threads_run_during_detection():
    points = bumpy_cloud()
    done = threading.Event()
    result = {}

    def work():
        result["det"] = gtd.detect(points)
        done.set()

    worker = threading.Thread(target=work)
    ticks = 0
    worker.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert len(result["det"].map) > 0
    # With the GIL held for the whole run the main thread would get at most a handful of
    # switch intervals (5 ms each) in; released, it ticks throughout the run.
    assert ticks >= 20, ticks
