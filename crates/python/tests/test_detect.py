"""gtd.detect gives exactly what `gtd detect` writes: the real artificial-rocks field (scenario 4)
and the primitive-shape demo scene (scenario 1, cloud written by `gtd simulate`)."""

import json

import numpy as np
import pytest

import gtd
from conftest import read_ply

MAP_FIELDS = ["x", "y", "z", "graspability", "g_raw", "ssv", "gsv", "ground", "i", "j", "k"]


def assert_same_as_cli(det, out_dir):
    """det (gtd.detect) against the files of `gtd detect -o out_dir` (input frame)."""
    ply, comments = read_ply(out_dir / "graspability_map.ply")
    m = det.map
    assert m.dtype.names == tuple(MAP_FIELDS)
    assert len(m) == len(ply) > 0
    # The PLY stores coordinates as double (exact) and scores as float32 (the Python map rounds
    # to the same bits).
    for f in ["x", "y", "z"]:
        np.testing.assert_array_equal(m[f], ply[f], err_msg=f)
    for f in ["graspability", "g_raw"]:
        np.testing.assert_array_equal(m[f].astype(np.float32), ply[f], err_msg=f)
    for f in ["ssv", "gsv", "i", "j", "k"]:
        np.testing.assert_array_equal(m[f], ply[f].astype(m[f].dtype), err_msg=f)
    np.testing.assert_array_equal(m["ground"], ply["ground"] == 1)

    cli_targets = json.loads((out_dir / "targets.json").read_text())["targets"]
    assert len(det.targets) == len(cli_targets)
    for t, c in zip(det.targets, cli_targets):
        assert (t.rank, t.score, t.members) == (c["rank"], c["score"], c["members"])
        for ours, theirs in [
            (t.position, c["input"]["best"]),
            (t.centroid, c["input"]["centroid"]),
            (t.position_terrain, c["terrain"]["best"]),
            (t.centroid_terrain, c["terrain"]["centroid"]),
        ]:
            assert ours == (theirs["x"], theirs["y"], theirs["z"])
        row = m[t.map_index]
        assert row["graspability"] == t.score
        if "pose" in c:
            # Method gtd: the approach pose of targets.json, input frame.
            p = c["pose"]["input"]
            for ours, key in [
                (t.pose_position, "position"),
                (t.approach, "approach"),
                (t.x_axis, "x_axis"),
                (t.y_axis, "y_axis"),
            ]:
                assert ours == (p[key]["x"], p[key]["y"], p[key]["z"])
            a, x, y = (np.array(v) for v in (t.approach, t.x_axis, t.y_axis))
            assert abs(np.dot(np.cross(x, y), a) - 1.0) < 1e-9  # right-handed, orthonormal

    report = det.report
    cli_report = json.loads((out_dir / "report.json").read_text())
    # config_sources names the interface that set a value (`flag --voxel-size` against a
    # keyword), so it differs by design; every effective value is in `config`, compared.
    for key in ["input", "times_ms", "config_sources"]:
        report.pop(key)
        cli_report.pop(key)
    assert report == cli_report

    # terrain_frame is the report's frame as a 4x4 transform.
    frame = cli_report["terrain_frame"]
    T = det.terrain_frame
    np.testing.assert_array_equal(T[:3, 3], frame["origin"])
    for col, name in enumerate(["x_t", "y_t", "z_t"]):
        np.testing.assert_array_equal(T[:3, col], frame["rotation_columns"][name])
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


def test_artificial_rocks_identical_to_cli(cli, data_dir, tmp_path):
    cloud = data_dir / "artificial_rocks.pcd"
    cli("detect", cloud, "--preset", "scenario4-prescan", "-o", tmp_path, "--quiet")
    points = gtd.read_cloud(cloud)
    assert points.shape == (72930, 3) and points.dtype == np.float64
    det = gtd.detect(points, preset="scenario4-prescan")
    assert len(det.targets) > 0
    assert_same_as_cli(det, tmp_path)


def test_demo_scene_identical_to_cli(cli, tmp_path):
    cloud = tmp_path / "primitives.pcd"
    cli("simulate", "--scene", "primitives", "-o", cloud)
    out = tmp_path / "out"
    cli("detect", cloud, "--preset", "scenario1", "-o", out, "--quiet")
    det = gtd.detect(gtd.read_cloud(cloud), preset="scenario1")
    assert det.report["points"]["interpolated"] is True
    assert len(det.targets) > 0
    assert_same_as_cli(det, out)


def test_overrides_and_gripper_match_cli_flags(cli, tmp_path):
    cloud = tmp_path / "rocks.pcd"
    cli("simulate", "--scene", "rocks:3", "--density", "8000", "-o", cloud)
    out = tmp_path / "out"
    cli("detect", cloud, "--gripper", "hubrobo", "--voxel-size", "0.008", "--h-add", "2",
        "--criterion", "graspability", "-o", out, "--quiet")
    points = gtd.read_cloud(cloud)
    det = gtd.detect(points, gripper="hubrobo", voxel_size=0.008,
                     **{"gripper.h_add": 2, "criterion": "graspability"})
    assert det.config["gripper"]["preset"] == "hubrobo"
    assert det.config["grid"]["voxel_size"] == 0.008
    assert_same_as_cli(det, out)
    # The same gripper given as parameters detects the same.
    det2 = gtd.detect(points, gripper=gtd.GripperParams.preset("hubrobo"), voxel_size=0.008,
                      h_add=2, criterion="graspability")
    np.testing.assert_array_equal(det2.map, det.map)


def test_input_layouts_give_the_same_detection(tmp_path, cli):
    cloud = tmp_path / "rocks.pcd"
    cli("simulate", "--scene", "rocks:5", "--density", "6000", "-o", cloud)
    points = gtd.read_cloud(cloud)
    base = gtd.detect(points).map
    # float32 input (the PCD holds float32, so the values are exact), Fortran order, a strided
    # view and a plain list all give the same map.
    frozen = points.copy()
    frozen.flags.writeable = False  # read in place: a read-only array is fine
    for variant in [
        frozen,
        points.astype(np.float32),
        points.astype(">f8"),  # big-endian: converted
        np.asfortranarray(points),
        np.hstack([points, points])[:, :3],
        points.tolist(),
    ]:
        np.testing.assert_array_equal(gtd.detect(variant).map, base)


def test_non_finite_points_are_dropped():
    rng = np.random.default_rng(7)
    xy = rng.uniform(-0.5, 0.5, size=(20000, 2))
    z = 0.1 * np.exp(-20 * (xy ** 2).sum(axis=1))
    points = np.column_stack([xy, z])
    with_nan = np.vstack([points, [[np.nan, 0, 0], [0, np.inf, 0]]])
    a, b = gtd.detect(points), gtd.detect(with_nan)
    np.testing.assert_array_equal(a.map, b.map)
    assert b.report["points"]["non_finite_dropped"] == 2


def test_config_reports_the_effective_parameters():
    c = gtd.config("scenario2", gripper="limbero", tsv=90, peak_distance=0.02)
    assert c["preset"] == "scenario2"
    assert c["gripper"] == {**c["gripper"], "preset": "limbero", "params": None}
    assert c["matching"]["tsv"] == 90
    assert c["curvature"]["peak_distance"] == 0.02
    assert gtd.config("scenario1")["grid"]["voxel_size"] == 0.005
    assert set(gtd.PRESETS) >= {"scenario1", "scenario4-prescan"}
    assert gtd.GRIPPER_PRESETS == ["scar-e", "hubrobo", "limbero"]


def test_gripper_names_ignore_case():
    # As the CLI's --gripper: the README writes SCAR-E; the config keeps the canonical name.
    assert gtd.config("scenario1", gripper="SCAR-E")["gripper"]["preset"] == "scar-e"
    assert gtd.config("scenario1", gripper="HubRobo") == gtd.config("scenario1", gripper="hubrobo")
    assert gtd.GripperParams.preset("LIMBERO") == gtd.GripperParams.preset("limbero")
