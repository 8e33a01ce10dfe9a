"""gtd.tiles.detect: the tiled run mapped over an engine writes byte for byte the files of
`gtd detect --tile` (report.json: all but its wall times), on a local Dask cluster of 2 worker
processes, in-process and on an Executor; a worker killed mid-run and a task that raises are
survived with identical outputs; a re-run reuses the tile results."""

import json
import os
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import gtd
import gtd.tiles
from conftest import write_ascii_pcd

try:
    import distributed
except ImportError:
    if os.environ.get("CI"):
        raise  # dask[distributed] is installed by the CI block (required when CI is set)
    pytest.skip("dask.distributed is not installed", allow_module_level=True)

FILES = ["graspability_map.ply", "graspable_points.csv", "curvature_map.ply", "targets.csv",
         "targets.json", ".gtd-manifest"]
# The generated field's config: 2 cm voxels, a small ground window (keeps the halo small).
OVERRIDES = {"grid.voxel_size": 0.02, "ground.window": 0.2}
# Tiles of 0.8 m over the field in its terrain frame (4 x 3).
TILES = 12
CONFIG_TOML = 'preset = "scenario4-prescan"\n[grid]\nvoxel_size = 0.02\n[ground]\nwindow = 0.2\n'


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    """A 2.4 m x 1.8 m field at ~2 cm with 8 domes (ascii PCD) and its CLI config."""
    d = tmp_path_factory.mktemp("field")
    rng = np.random.default_rng(7)
    domes = np.column_stack([rng.uniform(0.2, 2.2, 8), rng.uniform(0.2, 1.6, 8), rng.uniform(0.08, 0.2, 8)])
    i, j = np.meshgrid(np.arange(120), np.arange(90), indexing="ij")
    x = (i.ravel() + rng.uniform(size=i.size)) * 0.02
    y = (j.ravel() + rng.uniform(size=i.size)) * 0.02
    top = np.zeros_like(x)
    for cx, cy, r in domes:
        top = np.maximum(top, np.sqrt(np.maximum(r * r - (x - cx) ** 2 - (y - cy) ** 2, 0.0)))
    z = 0.02 * x + top + 0.001 * rng.uniform(size=x.size)
    cloud = d / "field.pcd"
    write_ascii_pcd(cloud, np.column_stack([x, y, z]))
    config = d / "tiles.toml"
    config.write_text(CONFIG_TOML)
    return cloud, config


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def assert_same_outputs(ours, cli_out):
    for f in FILES:
        assert (ours / f).read_bytes() == (cli_out / f).read_bytes(), f
    a = json.loads((ours / "report.json").read_text())
    b = json.loads((cli_out / "report.json").read_text())
    assert set(a["times_ms"]) == set(b["times_ms"])
    a.pop("times_ms"), b.pop("times_ms")
    # Where values came from names the interface (CLI flag or keyword); `config` is compared.
    a.pop("config_sources", None), b.pop("config_sources", None)
    assert a == b
    names = {p.name for p in ours.iterdir() if p.name != ".gtd-tiles"}
    assert names == {p.name for p in cli_out.iterdir()}


@pytest.fixture(scope="module")
def cli_field(cli, field, tmp_path_factory):
    cloud, config = field
    out = tmp_path_factory.mktemp("cli") / "out"
    cli("detect", cloud, "--config", config, "--tile", "0.8", "-o", out, "-q")
    return out


def test_dask_in_process_and_executor_runs_equal_the_cli(field, cli_field, client, tmp_path):
    cloud, _ = field
    for name, engine in [("dask", client), ("local", None), ("threads", ThreadPoolExecutor(2))]:
        out = tmp_path / name
        run = gtd.tiles.detect(str(cloud), tile=0.8, out=out, client=engine, **OVERRIDES)
        assert run.tiles == TILES and run.computed == TILES and run.reused == 0, run
        assert_same_outputs(out, cli_field)
        assert not (out / ".gtd-tiles" / "spill").exists()
    assert len(json.loads((cli_field / "targets.json").read_text())["targets"]) > 2


def test_real_field_on_the_cluster_equals_the_cli(cli, data_dir, client, tmp_path):
    cloud = str(data_dir / "artificial_rocks.pcd")
    cli("detect", cloud, "--preset", "scenario4-prescan", "--tile", "1.0", "-o", tmp_path / "cli", "-q")
    run = gtd.tiles.detect(cloud, tile=1.0, out=tmp_path / "dask", client=client)
    assert run.tiles == 16 and run.computed == 16
    assert_same_outputs(tmp_path / "dask", tmp_path / "cli")


def _die_once_then(marker, fn, *args):
    """Kills its own worker process the first time any task runs it (the marker file is
    created exclusively), then behaves as fn."""
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return fn(*args)
    os._exit(1)


def _raise_once_then(marker, fn, *args):
    """Raises the first time any task runs it, then behaves as fn."""
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return fn(*args)
    raise RuntimeError("injected failure")


class Wrapped(gtd.tiles.Engine):
    """The Dask engine with every tile task wrapped by `wrapper` (fault injection)."""

    def __init__(self, client, wrapper, marker):
        self.client, self.wrapper, self.marker = client, wrapper, str(marker)

    def submit(self, fn, *args, key, retries):
        return self.client.submit(self.wrapper, self.marker, fn, *args, key=key, retries=retries, pure=False)

    def results(self, handles):
        return self.client.gather(list(handles))


def test_a_killed_worker_and_a_failing_task_do_not_change_the_outputs(field, cli_field, client, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cloud, _ = field
    killed = tmp_path / "killed"
    run = gtd.tiles.detect(str(cloud), tile=0.8, out=killed, client=Wrapped(client, _die_once_then, tmp_path / "kill"),
                           **OVERRIDES)
    assert (tmp_path / "kill").exists() and run.computed + run.reused == TILES
    assert_same_outputs(killed, cli_field)
    client.wait_for_workers(2, timeout=60)

    raised = tmp_path / "raised"
    run = gtd.tiles.detect(str(cloud), tile=0.8, out=raised, client=Wrapped(client, _raise_once_then, tmp_path / "raise"),
                           retries=1, **OVERRIDES)
    assert (tmp_path / "raise").exists() and run.computed == TILES
    assert_same_outputs(raised, cli_field)
    # Without retries the injected failure reaches the caller, and no output is written.
    with pytest.raises(RuntimeError, match="injected"):
        gtd.tiles.detect(str(cloud), tile=0.8, out=tmp_path / "failed", client=Wrapped(client, _raise_once_then, tmp_path / "raise2"),
                         retries=0, **OVERRIDES)
    assert not (tmp_path / "failed" / "targets.csv").exists()
    assert not (tmp_path / "failed" / ".gtd-tiles" / "spill").exists()


def test_a_rerun_reuses_the_tile_results(field, cli_field, client, tmp_path):
    cloud, _ = field
    out = tmp_path / "out"
    first = gtd.tiles.detect(str(cloud), tile=0.8, out=out, client=client, **OVERRIDES)
    assert first.computed == TILES
    again = gtd.tiles.detect(str(cloud), tile=0.8, out=out, client=client, **OVERRIDES)
    assert (again.computed, again.reused) == (0, TILES)
    assert_same_outputs(out, cli_field)
    # A torn result is recomputed, alone.
    results = sorted((out / ".gtd-tiles").glob("*.gtdtile"))
    assert len(results) == TILES
    results[4].write_bytes(results[4].read_bytes()[:100])
    third = gtd.tiles.detect(str(cloud), tile=0.8, out=out, client=client, **OVERRIDES)
    assert (third.computed, third.reused) == (1, TILES - 1)
    assert_same_outputs(out, cli_field)
    # Another config does not reuse them; keep_results=False removes the work folder.
    other = gtd.tiles.detect(str(cloud), tile=0.8, out=tmp_path / "other", client=None,
                             work_dir=out / ".gtd-tiles", keep_results=False,
                             **{**OVERRIDES, "matching.tsv": 100})
    assert other.computed == TILES and not (out / ".gtd-tiles").exists()


def test_bad_arguments_are_refused_before_any_work(field, tmp_path):
    cloud, _ = field
    with pytest.raises(TypeError, match="client"):
        gtd.tiles.detect(str(cloud), tile=0.8, out=tmp_path / "a", client=42, **OVERRIDES)
    with pytest.raises(ValueError, match="max-memory"):
        gtd.tiles.detect(str(cloud), tile=0.8, out=tmp_path / "b", max_memory=65536, **OVERRIDES)
    with pytest.raises(ValueError, match="tile"):
        gtd.tiles.detect(str(cloud), tile=0.001, out=tmp_path / "c", **OVERRIDES)
    with pytest.raises(ValueError, match="interpolate"):
        gtd.tiles.detect(str(cloud), tile=0.8, out=tmp_path / "d", interpolate=True, **OVERRIDES)
    assert not (tmp_path / "b" / "targets.csv").exists()
