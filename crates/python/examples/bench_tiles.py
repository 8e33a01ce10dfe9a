"""Tiled-run throughput of gtd.tiles.detect on a local Dask cluster: points per second per core,
and the scaling from 1 to 2 worker processes (docs/PERFORMANCE.md "Distributed tiles").

    python bench_tiles.py [--side 1000] [--tile 1.0]

Writes a generated field of side x side points at 5 mm (binary PCD, f32), then runs it on a
LocalCluster of 1 and of 2 workers (threads_per_worker=1, RAYON_NUM_THREADS=1: one core per
worker), each into a fresh output folder, and prints wall time, points/s and points/s/core.
"""

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ["RAYON_NUM_THREADS"] = "1"  # inherited by the worker processes

import numpy as np  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

import gtd.tiles  # noqa: E402


def field(path, side):
    rng = np.random.default_rng(20)
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    x = (i.ravel() + rng.uniform(size=i.size)) * 0.005
    y = (j.ravel() + rng.uniform(size=i.size)) * 0.005
    extent = side * 0.005
    top = np.zeros_like(x)
    for cx, cy, r in zip(rng.uniform(0, extent, side // 100), rng.uniform(0, extent, side // 100),
                         rng.uniform(0.08, 0.22, side // 100)):
        top = np.maximum(top, np.sqrt(np.maximum(r * r - (x - cx) ** 2 - (y - cy) ** 2, 0.0)))
    z = 0.02 * x + 0.05 * np.sin(0.3 * y) + top + 0.001 * rng.uniform(size=x.size)
    pts = np.column_stack([x, y, z]).astype("<f4")
    n = len(pts)
    header = (f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
              f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n")
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(pts.tobytes())
    return n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--side", type=int, default=1000)
    ap.add_argument("--tile", type=float, default=1.0)
    a = ap.parse_args()
    d = Path(tempfile.mkdtemp(prefix="gtd-bench-tiles-"))
    try:
        cloud = d / "field.pcd"
        n = field(cloud, a.side)
        print(f"{n} points, {a.side * 0.005:.1f} m square, tile {a.tile} m")
        outputs = []
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
                out = d / f"out{workers}"
                t = time.monotonic()
                run = gtd.tiles.detect(str(cloud), tile=a.tile, out=out, client=client)
                wall = time.monotonic() - t
                outputs.append((out / "graspability_map.ply").read_bytes())
                print(f"{workers} worker(s): {run.tiles} tiles, {wall:.1f} s, {n / wall:,.0f} points/s, "
                      f"{n / wall / workers:,.0f} points/s/core; phases "
                      + ", ".join(f"{k} {v:.1f} s" for k, v in run.seconds.items()))
        print("outputs identical:", outputs[0] == outputs[1])
    finally:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    main()
