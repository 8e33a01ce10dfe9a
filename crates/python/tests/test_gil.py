"""The GIL is released while the detector runs.

Two checks: (1) while one thread detects, another thread keeps running Python code (this holds
on any core count); (2) a detecting thread and a Python thread in parallel take clearly less
than the two one after the other (a subprocess with RAYON_NUM_THREADS=1, so that a detection
uses one core; median of three, generous margin; with the GIL held the ratio would be 1.0)."""

import os
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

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


SCRIPT = textwrap.dedent(
    """
    import statistics, threading, time, sys
    import numpy as np
    import gtd
    sys.path.insert(0, {tests!r})
    from test_gil import bumpy_cloud
    points = bumpy_cloud()
    gtd.detect(points)  # warm-up
    def detect():
        gtd.detect(points)
    t = time.perf_counter(); detect(); d = time.perf_counter() - t
    # Pure-Python work of about the same length: it needs the GIL all the time.
    def python_work(n):
        s = 0
        for i in range(n):
            s += i * i
        return s
    n = 200_000
    t = time.perf_counter(); python_work(n); per = (time.perf_counter() - t) / n
    n = int(d / per)
    ratios = []
    for _ in range(3):
        t = time.perf_counter(); detect(); single_detect = time.perf_counter() - t
        t = time.perf_counter(); python_work(n); single_python = time.perf_counter() - t
        threads = [threading.Thread(target=detect), threading.Thread(target=python_work, args=(n,))]
        t = time.perf_counter()
        for th in threads: th.start()
        for th in threads: th.join()
        ratios.append((time.perf_counter() - t) / (single_detect + single_python))
    print(statistics.median(ratios))
    """
)


def test_two_threads_take_less_than_twice_one():
    # One thread detects (one core: RAYON_NUM_THREADS=1), the other runs Python code of the same
    # length. With the GIL released during detection they overlap: the pair takes about half
    # the sum of the two alone; with the GIL held, the whole sum. (Two detecting threads would
    # not show it: with one rayon worker both queue on it, with two each already fills both
    # cores.)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if (cores or 1) < 2:
        pytest.skip(f"needs 2 cores to overlap two threads, this machine has {cores}")
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    script = SCRIPT.format(tests=os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, check=True).stdout
    ratio = float(out.split()[0])
    # Released: about 0.5 on two idle cores; held: about 1.0. Margin for a busy machine.
    assert ratio < 0.8, f"the pair took {ratio:.2f} of the two runs' sum"
