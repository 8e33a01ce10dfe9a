"""Each stage function against its Rust counterpart, through the numbers the CLI writes:
`gtd mask` for the gripper mask, and one `gtd detect --frame terrain --export-voxels` run
(downsampling off, so the plane is fitted to the file's points) for the plane, the voxel
grid, the matching scores and the curvature."""

import json
import re

import numpy as np
import pytest

import gtd
from conftest import read_ply


# The stages are compared within the thesis pipeline (SPEC.md), whose composition is the stages
# one after the other; a build whose config has a `method` key is pinned to it.
THESIS = {"method": "thesis"} if "method" in gtd.config() else {}


@pytest.fixture(scope="module")
def run(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("stages")
    cloud = d / "primitives.pcd"
    cli("simulate", "--scene", "primitives", "--density", "6000", "-o", cloud)
    toml = cli("config", "--preset", "scenario4-prescan").stdout
    assert "downsample = true" in toml
    toml = toml.replace("downsample = true", "downsample = false")
    if THESIS:
        toml = re.sub(r'(?m)^method = ".*"$', 'method = "thesis"', toml)
    (d / "config.toml").write_text(toml)
    out = d / "out"
    cli("detect", cloud, "--config", d / "config.toml", "--frame", "terrain",
        "--export-voxels", "-o", out, "--quiet")
    points = gtd.read_cloud(cloud)
    det = gtd.detect(points, downsample=False, **THESIS)
    return {
        "points": points,
        "det": det,
        "report": json.loads((out / "report.json").read_text()),
        "voxels_json": json.loads((out / "voxels.json").read_text()),
        "voxels_csv": np.loadtxt(out / "voxels.csv", delimiter=",", skiprows=1, dtype=np.int64),
        "map": read_ply(out / "graspability_map.ply")[0],
        "curvature": read_ply(out / "curvature_map.ply")[0],
    }


def test_fit_plane_is_the_cli_terrain_frame(run):
    plane = gtd.fit_plane(run["points"])
    frame = run["report"]["terrain_frame"]
    np.testing.assert_array_equal(plane.centroid, frame["origin"])
    z_t = np.array(frame["rotation_columns"]["z_t"])
    # The terrain frame orients the canonical normal to the sky: the same axis, maybe flipped.
    sign = np.sign(plane.normal @ z_t)
    np.testing.assert_allclose(sign * plane.normal, z_t, rtol=0, atol=1e-12)
    assert plane.eigenvalues[0] <= plane.eigenvalues[1] <= plane.eigenvalues[2]
    # rms distance to the plane = sqrt(smallest eigenvalue / N)
    np.testing.assert_allclose(
        np.sqrt(plane.eigenvalues[0] / len(run["points"])),
        frame["rms_distance_to_plane"], rtol=1e-9)


def test_voxelize_is_the_cli_grid(run):
    grid = gtd.voxelize(run["det"].surface_cloud, 0.01)
    vj = run["voxels_json"]
    assert list(grid.dims) == vj["dimensions"]
    np.testing.assert_array_equal(grid.origin, vj["origin"])
    assert grid.voxel_size == vj["voxel_size"]
    assert grid.solid_count == vj["solid"] == len(run["voxels_csv"])
    # voxels.csv lists the solid voxels in linear order, as solid_indices does.
    np.testing.assert_array_equal(grid.solid_indices(), run["voxels_csv"])
    occ = grid.occupancy()
    assert occ.shape == grid.dims and occ.sum() == grid.solid_count
    ijk = run["voxels_csv"]
    assert occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]].all()
    # A grid rebuilt from its occupancy array is the same grid.
    again = gtd.VoxelGrid.from_occupancy(occ, tuple(grid.origin), grid.voxel_size)
    np.testing.assert_array_equal(again.solid_indices(), grid.solid_indices())
    np.testing.assert_allclose(grid.centres(), (ijk + 0.5) * 0.01 + grid.origin, atol=1e-12)


def test_match_is_the_cli_graspability_map(run):
    grid = gtd.voxelize(run["det"].surface_cloud, 0.01)
    mask = gtd.gripper_mask("scar-e", 0.01, h_add=1)
    scores = gtd.match(grid, mask, h_add=1, tsv=120)
    ply = run["map"]
    assert len(scores) == len(ply) > 0
    for f in ["i", "j", "k", "ssv", "gsv"]:
        np.testing.assert_array_equal(scores[f], ply[f].astype(scores[f].dtype), err_msg=f)
    for f in ["x", "y", "z"]:
        np.testing.assert_array_equal(scores[f], ply[f], err_msg=f)
    for f in ["graspability", "g_raw"]:
        np.testing.assert_array_equal(scores[f].astype(np.float32), ply[f], err_msg=f)
    # and the detector's own map holds the same scores
    det_map = run["det"].map
    np.testing.assert_array_equal(scores["graspability"], det_map["graspability"])


def test_curvature_is_the_cli_curvature_map(run):
    cloud = run["det"].surface_cloud
    k = gtd.curvature(cloud, radius=0.09)
    ply = run["curvature"]
    assert len(k) == len(ply) == len(cloud)
    np.testing.assert_array_equal(cloud, np.column_stack([ply["x"], ply["y"], ply["z"]]))
    for f in ["k1", "k2", "nx", "ny", "nz"]:
        np.testing.assert_array_equal(k[f].astype(np.float32), ply[f], err_msg=f)  # NaN == NaN here
    # gtd-render's one palette: convex peaks blue (30, 90, 220), combined points green (0, 100, 30).
    blue = (ply["red"] == 30) & (ply["green"] == 90) & (ply["blue"] == 220)
    green = (ply["red"] == 0) & (ply["green"] == 100) & (ply["blue"] == 30)
    assert blue.sum() > 0
    assert k["peak"][blue].all()                      # blue: a convex peak
    assert (blue | green)[k["peak"]].all()            # a peak is blue unless drawn as combined
    assert (k["class"][k["peak"]] == gtd.CLASS_PEAK).all()
    assert np.isnan(k["k1"][k["class"] == gtd.CLASS_UNCLASSIFIED]).all()
    assert run["report"]["curvature"]["peaks"] == int(k["peak"].sum())
    # The detector's own curvature is the stage's, bit for bit.
    np.testing.assert_array_equal(run["det"].curvature, k)
    combined = run["det"].combined
    assert len(combined) == run["report"]["curvature"]["combined"] > 0
    m = run["det"].map
    assert (m["graspability"][combined] >= 0.8).all() and not m["ground"][combined].any()


@pytest.mark.parametrize(
    "gripper,voxel,h_add,model",
    [("scar-e", 0.01, 1, "thesis"), ("hubrobo", 0.005, 5, "thesis"),
     ("limbero", 0.01, 0, "cylindrical"), ("scar-e", 0.02, 2, "cylindrical")],
)
def test_gripper_mask_is_the_cli_mask(cli, gripper, voxel, h_add, model):
    mask = gtd.gripper_mask(gripper, voxel, h_add=h_add, model=model)
    info = json.loads(cli("mask", "--gripper", gripper, "--voxel-size", voxel,
                          "--h-add", h_add, "--model", model, "--format", "json").stdout)
    assert mask.dtype == np.bool_
    assert mask.shape == (info["side"], info["side"], h_add + info["height"])
    assert not mask[:, :, :h_add].any()                       # the void layers
    assert mask.sum() == info["solid"]
    assert mask[:, :, h_add:].sum(axis=(0, 1)).tolist() == info["layers"]
    csv = cli("mask", "--gripper", gripper, "--voxel-size", voxel, "--h-add", h_add,
              "--model", model, "--format", "csv").stdout
    cells = {tuple(int(v) for v in line.split(",")[:3])
             for line in csv.splitlines() if line and line[0].isdigit()}
    ours = {(int(x), int(y), int(l) - h_add) for x, y, l in zip(*np.nonzero(mask))}
    assert ours == cells


def test_gripper_mask_of_custom_params_and_counted_cells():
    p = gtd.GripperParams.preset("scar-e")
    assert gtd.GripperParams(**p.as_dict()) == p
    np.testing.assert_array_equal(gtd.gripper_mask(p, 0.01), gtd.gripper_mask("scar-e", 0.01))
    wider = p.replace(palm_diameter=90.0)
    assert wider.palm_diameter == 90.0 and p.palm_diameter == 71.0
    assert gtd.gripper_mask(wider, 0.01)[:, :, 1].sum() > gtd.gripper_mask(p, 0.01)[:, :, 1].sum()
    counted = gtd.gripper_mask(p, 0.01, model="cylindrical", exclude_outside=True, counted=True)
    assert counted[:, :, :1].all() and not counted.all()
    assert gtd.gripper_mask(p, 0.01, counted=True).all()  # thesis model: every cell counts


def test_match_with_counted_cells_is_the_detector_with_exclude_outside():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.6, 0.6, size=(40000, 2))
    z = 0.15 * np.exp(-12 * (xy ** 2).sum(axis=1))
    det = gtd.detect(np.column_stack([xy, z]), model="cylindrical", exclude_outside=True,
                     enabled=False, **THESIS)
    grid = gtd.voxelize(det.surface_cloud, 0.01)
    solid = gtd.gripper_mask("scar-e", 0.01, 1, model="cylindrical", exclude_outside=True)
    counted = gtd.gripper_mask("scar-e", 0.01, 1, model="cylindrical", exclude_outside=True,
                               counted=True)
    scores = gtd.match(grid, solid, h_add=1, counted=counted)
    np.testing.assert_array_equal(scores["ssv"], det.map["ssv"])
    np.testing.assert_array_equal(scores["graspability"], det.map["graspability"])
    plain = gtd.match(grid, solid, h_add=1)
    assert (plain["ssv"] >= scores["ssv"]).all() and (plain["ssv"] > scores["ssv"]).any()
