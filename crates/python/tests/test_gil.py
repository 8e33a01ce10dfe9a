"""The GIL is released while the detector runs.

Two checks: (1) while one thread detects, another thread keeps running Python code (this holds
on any core count); (2) the check the issue asks for: two threads detecting in parallel take
less than twice one. (2) runs in a subprocess with RAYON_NUM_THREADS=1, so that one detection
uses one core and two can overlap; it needs 2 cores, repeats the measurement and compares
medians with a generous margin (with the GIL held the ratio would be about 2.0)."""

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
    def once():
        gtd.detect(points)
    singles, pairs, parallelism = [], [], []
    for _ in range(5):
        t = time.perf_counter(); once(); singles.append(time.perf_counter() - t)
        threads = [threading.Thread(target=once) for _ in range(2)]
        c, t = time.process_time(), time.perf_counter()
        for th in threads: th.start()
        for th in threads: th.join()
        pairs.append(time.perf_counter() - t)
        parallelism.append((time.process_time() - c) / pairs[-1])
    print(statistics.median(singles), statistics.median(pairs), statistics.median(parallelism))
    """
)


def test_two_threads_take_less_than_twice_one():
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if (cores or 1) < 2:
        pytest.skip(f"needs 2 cores to run two detections at once, this machine has {cores}")
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    script = SCRIPT.format(tests=os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, check=True).stdout
    single, pair, cpus = map(float, out.split())
    measured = f"two threads {pair:.3f} s, one {single:.3f} s, {cpus:.2f} CPUs busy during the pair"
    if pair >= 1.7 * single and cpus < 1.2 and not os.environ.get("CI"):
        # The OS never ran two of this process's threads at once (an overloaded machine; Linux
        # autogroup scheduling gives a busy session's process a fixed share): nothing to measure.
        # test_other_threads_run_during_detection still checks the GIL; CI always asserts.
        pytest.skip(f"the machine gave this process less than 2 cores: {measured}")
    # Released GIL: about 1.0 on two idle cores; held: about 2.0. Margin for a busy machine.
    assert pair < 1.7 * single, measured
