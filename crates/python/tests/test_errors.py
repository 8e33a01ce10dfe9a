"""Bad input raises the documented exception, with the message the CLI prints."""

import numpy as np
import pytest

import gtd
from conftest import write_ascii_pcd

PREFIX = "gtd: error: "


def cli_error(cli, *args):
    proc = cli(*args, check=False)
    assert proc.returncode != 0
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith(PREFIX), proc.stderr
    return line[len(PREFIX):]


def small_cloud():
    g = np.linspace(-0.3, 0.3, 61)
    x, y = np.meshgrid(g, g)
    return np.column_stack([x.ravel(), y.ravel(), 0.05 * np.cos(4 * x.ravel())])


def test_invalid_parameter_has_the_cli_message(cli, tmp_path):
    cloud = tmp_path / "c.pcd"
    write_ascii_pcd(cloud, small_cloud())
    for flag, key, value in [
        ("--voxel-size", "voxel_size", -1.0),
        ("--threshold", "graspability_threshold", 1.5),
        ("--tsv", "tsv", -3),
        ("--h-add", "h_add", 5000),
    ]:
        message = cli_error(cli, "detect", cloud, flag, value, "-o", tmp_path / "o")
        with pytest.raises(ValueError) as e:
            gtd.detect(small_cloud(), **{key: value})
        assert str(e.value) == message


def test_unknown_preset_and_gripper_have_the_cli_message(cli, tmp_path):
    cloud = tmp_path / "c.pcd"
    write_ascii_pcd(cloud, small_cloud())
    message = cli_error(cli, "detect", cloud, "--preset", "scenario9")
    with pytest.raises(ValueError) as e:
        gtd.detect(small_cloud(), preset="scenario9")
    assert message.endswith(str(e.value))  # the CLI adds `--preset: `
    message = cli_error(cli, "detect", cloud, "--gripper", "octopus", "-o", tmp_path / "o")
    with pytest.raises(ValueError) as e:
        gtd.detect(small_cloud(), gripper="octopus")
    assert str(e.value) == message


def test_stage_failure_has_the_cli_message(cli, tmp_path):
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [3.0, 3.0, 3.0]])
    cloud = tmp_path / "line.pcd"
    write_ascii_pcd(cloud, pts)
    message = cli_error(cli, "detect", cloud, "-o", tmp_path / "o")
    with pytest.raises(ValueError) as e:
        gtd.detect(pts)
    assert message == f"{cloud}: {e.value}"  # the CLI names the file first


def test_bad_files_have_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.pcd"
    bad.write_text("VERSION .7\nFIELDS x y z\nPOINTS banana\n")
    message = cli_error(cli, "detect", bad, "-o", tmp_path / "o")
    with pytest.raises(ValueError) as e:
        gtd.read_cloud(bad)
    assert str(e.value) == message
    # Unreadable files are OSError, as documented; a missing one FileNotFoundError, as `open`.
    with pytest.raises(FileNotFoundError):
        gtd.read_cloud(tmp_path / "missing.pcd")
    with pytest.raises(OSError):
        gtd.read_cloud(tmp_path)  # a directory


@pytest.mark.parametrize(
    "points,needle",
    [
        (np.zeros((10, 2)), "points: expected an array of shape (N, 3), got shape (10, 2)"),
        (np.zeros(9), "points: expected an array of shape (N, 3)"),
        ([["a", "b", "c"]], "points: not convertible to a float64 array"),
        (np.array([[1, 2, 3]], dtype=object), "points: "),
        (np.full((100, 3), np.nan), "input: no finite points (of 100 given)"),
        (np.zeros((0, 3)), "input: no finite points (of 0 given)"),
    ],
)
def test_bad_points_raise_value_error(points, needle):
    with pytest.raises(ValueError) as e:
        gtd.detect(points)
    assert needle in str(e.value)


def test_bad_keys_and_values_raise_value_error():
    cases = [
        ({"voxelsize": 0.01}, "unknown parameter `voxelsize`; valid parameters: "),
        ({"grid.voxel_sise": 0.01}, "unknown parameter `grid.voxel_sise`"),
        ({"tsv": "many"}, "parameter `matching.tsv`: invalid type"),
        ({"mode": "sideways"}, "parameter `orientation.mode`: unknown variant `sideways`"),
        ({"up": [0, 0, 0]}, "parameter `orientation.up`: must not be the zero vector"),
        ({"gripper": 3}, "gripper: expected a preset name"),
        ({"voxel_size": object()}, "parameter `voxel_size`: unsupported value of type object"),
    ]
    for kwargs, needle in cases:
        with pytest.raises(ValueError) as e:
            gtd.config(**kwargs)
        assert needle in str(e.value), (kwargs, str(e.value))


def test_stage_functions_raise_value_error():
    with pytest.raises(ValueError, match=r"plane fit: points: a plane needs at least 3 points, got 2"):
        gtd.fit_plane(np.zeros((2, 3)))
    # Each message starts with the function that failed, said once ("voxelize: voxel grid of …").
    with pytest.raises(ValueError, match=r"^voxelize: voxel_size must be finite and > 0"):
        gtd.voxelize(small_cloud(), 0.0)
    with pytest.raises(ValueError, match=r"^voxelize: voxel grid of .*budget") as e:
        gtd.voxelize(small_cloud(), 1e-4, cell_budget=1000)
    assert "voxel grid: voxel grid" not in str(e.value)
    with pytest.raises(ValueError, match=r"^VoxelGrid.from_occupancy: voxel_size"):
        gtd.VoxelGrid.from_occupancy(np.zeros((2, 2, 2), dtype=bool), (0.0, 0.0, 0.0), -1.0)
    with pytest.raises(ValueError, match=r"mask: invalid voxel size"):
        gtd.gripper_mask("scar-e", -0.01)
    with pytest.raises(ValueError, match=r"gripper: unknown gripper preset `octopus`"):
        gtd.gripper_mask("octopus", 0.01)
    with pytest.raises(ValueError, match=r"model: unknown mask model `round`"):
        gtd.gripper_mask("scar-e", 0.01, model="round")
    with pytest.raises(ValueError, match=r"gripper.params: invalid gripper parameter"):
        gtd.GripperParams.preset("scar-e").replace(palm_diameter=-5.0)
    with pytest.raises(ValueError, match=r"GripperParams has no parameter `palm`"):
        gtd.GripperParams.preset("scar-e").replace(palm=5.0)
    grid = gtd.voxelize(small_cloud(), 0.01)
    mask = gtd.gripper_mask("scar-e", 0.01, h_add=1)
    with pytest.raises(ValueError, match=r"mask: the first 2 layers"):
        gtd.match(grid, mask, h_add=2)
    with pytest.raises(ValueError, match=r"mask: expected a 3-D boolean array"):
        gtd.match(grid, mask[:, :, 0], h_add=0)
    with pytest.raises(ValueError, match=r"mask: expected a boolean array, got dtype"):
        gtd.match(grid, mask.astype(np.uint8), h_add=1)
    with pytest.raises(ValueError, match=r"mask: invalid mask shape: side must be odd"):
        gtd.match(grid, mask[:-1, :-1, :], h_add=1)
    with pytest.raises(ValueError, match=r"counted: shape"):
        gtd.match(grid, mask, h_add=1, counted=mask[:, :, 1:])
    with pytest.raises(ValueError, match=r"curvature: .*radius"):
        gtd.curvature(small_cloud(), radius=-1.0)
