"""Detect grasp targets in a point cloud with gtd, then rerun single stages by hand.

    python crates/python/examples/detect_cloud.py [CLOUD.pcd|CLOUD.ply] [--preset NAME]

Without a file it makes a synthetic field of domes (the kind of array Open3D's
`np.asarray(cloud.points)` gives: float64, shape (N, 3), read without a copy).
"""

import argparse
import time

import numpy as np

import gtd


def synthetic_domes(seed=0):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.0, 1.0, size=(120_000, 2))
    z = np.zeros(len(xy))
    for cx, cy, r in [(-0.5, -0.4, 0.18), (0.3, 0.5, 0.12), (0.5, -0.3, 0.22)]:
        d2 = (xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2
        z = np.maximum(z, np.sqrt(np.clip(r * r - d2, 0.0, None)))
    return np.column_stack([xy, z + 0.001 * rng.standard_normal(len(xy))])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cloud", nargs="?", help=".pcd or .ply file (default: synthetic domes)")
    ap.add_argument("--preset", default="scenario4-prescan", choices=gtd.PRESETS)
    ap.add_argument("--gripper", default="scar-e", choices=gtd.GRIPPER_PRESETS)
    args = ap.parse_args()

    points = gtd.read_cloud(args.cloud) if args.cloud else synthetic_domes()
    t = time.perf_counter()
    det = gtd.detect(points, preset=args.preset, gripper=args.gripper)
    ms = (time.perf_counter() - t) * 1e3
    print(f"{det!r} in {ms:.0f} ms")

    m = det.map
    graspable = m[(m["graspability"] >= det.config["matching"]["graspability_threshold"]) & ~m["ground"]]
    print(f"{len(m)} voxels scored, {len(graspable)} graspable; grid {det.report['grid']['dimensions']}")
    for t in det.targets[:5]:
        x, y, z = t.position
        print(f"  target {t.rank}: G_P {t.score:.3f} at ({x:.3f}, {y:.3f}, {z:.3f}) [{t.members} voxels]")

    # The same scores from the stages alone, on the detector's own terrain-frame surface.
    voxel = det.config["grid"]["voxel_size"]
    h_add = det.config["gripper"]["h_add"]
    grid = gtd.voxelize(det.surface_cloud, voxel)
    mask = gtd.gripper_mask(args.gripper, voxel, h_add=h_add)
    scores = gtd.match(grid, mask, h_add=h_add, tsv=det.config["matching"]["tsv"])
    same = len(scores) == len(m) and np.array_equal(scores["graspability"], m["graspability"])
    print(f"stages alone: {grid!r}, mask {mask.shape}, {len(scores)} pivots, "
          f"{'the same scores as the detector' if same else 'scores differ from the detector'}")

    # Terrain-frame target positions back to the input frame with the 4x4 transform.
    T = det.terrain_frame
    if det.targets:
        p = np.array(det.targets[0].position_terrain)
        assert np.allclose(T[:3, :3] @ p + T[:3, 3], det.targets[0].position)


if __name__ == "__main__":
    main()
