"""Tiled runs of gtd on an existing engine: ``gtd.tiles.detect`` (docs/METHOD.md "Tiles",
"Distributed runner").

The same passes as ``gtd detect MAP --tile T -o DIR``, with the per-tile work mapped over an
engine:

1. the client streams the map twice (frame sample, extent: Rust, ``gtd-tiles``) and plans the
   tiles; it locks the output folder as the CLI does;
2. it writes each tile's read box to a spill file in the work folder (one pass over the map per
   256 tiles) and submits one task per tile that has no valid result yet;
3. a task (any worker that sees the work folder) runs the tile from its spill file and writes
   its result once: to a temporary name, then an atomic rename; a valid result already there
   (a re-run, a retried task, a task rescheduled after its worker died) is reused;
4. the client stitches the results and commits the CLI's outputs, byte for byte the CLI's.

The engine is anything with submit/gather semantics: ``None`` (in this process, one tile after
another), a ``dask.distributed.Client``, a ``concurrent.futures.Executor``, or an object with
``submit(fn, *args, retries=...)`` and ``results(handles)`` (see ``Engine``), which is how another
engine (Ray) plugs in.
"""

from __future__ import annotations

import shutil
import time
import uuid
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

from . import gtd as _native

__all__ = ["detect", "TiledRun", "Engine", "SPILL_FILES"]

#: Tiles spilled per pass over the map (files open at once).
SPILL_FILES = 256


@dataclass(frozen=True)
class TiledRun:
    """What a tiled run did."""

    #: Paths of the committed output files.
    outputs: List[str]
    #: Tiles of the plan.
    tiles: int
    #: Tiles computed by this run.
    computed: int
    #: Tiles whose valid result was reused (found before submitting, or by a task).
    reused: int
    #: Halo in metres.
    halo: float
    #: The work folder (spill files while running, tile results after).
    work_dir: str
    #: Wall seconds of the phases: ``context`` (passes 1-2 and the plan, client), ``spill``
    #: (pass 3, client), ``tiles`` (submitting and waiting for the tasks, spilling excluded),
    #: ``write`` (stitching and the outputs, client).
    seconds: Dict[str, float] = field(default_factory=dict)


def _run_tile(job: bytes, tile: Tuple[int, int], spill: str, result: str) -> str:
    """One tile on a worker: ``"computed"`` or ``"reused"`` (module-level, so it pickles by
    reference)."""
    return _native._tiles_run(job, tuple(tile), spill, result)


class Engine:
    """The interface ``detect`` maps tiles over. ``submit`` starts ``fn(*args)`` somewhere and
    returns a handle; ``results`` waits for the handles and returns their values in order,
    retrying a failed call up to its ``retries``. Subclass it (or duck-type it) for an engine not
    built in, e.g. Ray: ``submit`` → ``ray.remote(fn).options(max_retries=0, retry_exceptions=
    retries)``, ``results`` → ``ray.get``."""

    def submit(self, fn: Callable[..., Any], *args: Any, key: str, retries: int) -> Any:
        raise NotImplementedError

    def results(self, handles: Sequence[Any]) -> List[Any]:
        raise NotImplementedError


class _InProcess(Engine):
    def submit(self, fn, *args, key, retries):
        return (fn, args, retries)

    def results(self, handles):
        out = []
        for fn, args, retries in handles:
            for attempt in range(retries + 1):
                try:
                    out.append(fn(*args))
                    break
                except Exception:
                    if attempt == retries:
                        raise
        return out


class _Executor(Engine):
    def __init__(self, executor):
        self.executor = executor

    def submit(self, fn, *args, key, retries):
        return [fn, args, retries, self.executor.submit(fn, *args)]

    def results(self, handles):
        out = []
        for h in handles:
            while True:
                fn, args, retries, future = h
                try:
                    out.append(future.result())
                    break
                except Exception:
                    if retries <= 0:
                        raise
                    h[2] = retries - 1
                    h[3] = self.executor.submit(fn, *args)
        return out


class _Dask(Engine):
    def __init__(self, client):
        self.client = client

    def submit(self, fn, *args, key, retries):
        # pure=False: a tile task has an effect (its result file); retries: a task that
        # raises runs again; a task whose worker dies is rescheduled by the scheduler
        # (distributed.scheduler.allowed-failures).
        return self.client.submit(fn, *args, key=key, retries=retries, pure=False)

    def results(self, handles):
        return self.client.gather(list(handles))


def _engine(client: Any) -> Engine:
    if client is None:
        return _InProcess()
    if isinstance(client, Engine) or (hasattr(client, "submit") and hasattr(client, "results")):
        return client
    if hasattr(client, "gather") and hasattr(client, "submit"):
        return _Dask(client)
    if isinstance(client, Executor):
        return _Executor(client)
    raise TypeError(
        f"client: expected None, a dask.distributed.Client, a concurrent.futures.Executor or a "
        f"gtd.tiles.Engine, got {type(client).__name__}"
    )


def detect(
    path: Union[str, Path],
    tile: float,
    halo: Union[str, float] = "auto",
    out: Union[str, Path] = "gtd-out",
    client: Any = None,
    preset: str = "scenario4-prescan",
    gripper: Any = None,
    *,
    work_dir: Optional[Union[str, Path]] = None,
    retries: int = 2,
    keep_results: bool = True,
    max_memory: Optional[int] = None,
    max_points: Optional[int] = None,
    frame: str = "input",
    export_voxels: bool = False,
    png: bool = False,
    png_size: int = 1600,
    html: bool = False,
    **overrides: Any,
) -> TiledRun:
    """Runs the map file ``path`` (.pcd or .ply) in square tiles of ``tile`` metres and writes
    into ``out`` exactly the files ``gtd detect PATH --tile TILE -o OUT`` writes (same options:
    ``halo``, ``preset``, ``gripper``, config ``overrides`` as in ``gtd.detect``, ``frame``,
    ``export_voxels``, ``png``/``png_size``, ``html``, ``max_memory`` in bytes, ``max_points``).

    ``client``: the engine the tiles run on (``None``: this process; a ``dask.distributed.Client``;
    a ``concurrent.futures.Executor``; a ``gtd.tiles.Engine``). Its workers must see
    ``work_dir`` (default ``OUT/.gtd-tiles``) and the Python package. ``retries``: reruns of a
    tile task that raised. Tile results stay in ``work_dir`` (``keep_results``), so a re-run
    of the same map, config and tiling reuses them; spill files are removed at the end.
    Deterministic: the outputs do not depend on the engine, the worker count or the order in
    which tiles finish."""
    start = time.monotonic()
    halo_m = None if (isinstance(halo, str) and halo.strip() == "auto") else float(halo)
    engine = _engine(client)
    m = _native._tiles_open(
        str(path), str(out), float(tile), halo_m, preset, gripper, max_points, max_memory, overrides
    )
    seconds = {"context": time.monotonic() - start, "spill": 0.0}
    work = Path(work_dir) if work_dir is not None else Path(out) / ".gtd-tiles"
    spill = work / "spill"
    try:
        work.mkdir(parents=True, exist_ok=True)
        tiles = m.tiles
        todo = [t for t in tiles if not m.has_result(t, str(work / m.result_name(t)))]
        reused = len(tiles) - len(todo)
        job, run = m.job, uuid.uuid4().hex[:8]
        handles = []
        for i in range(0, len(todo), SPILL_FILES):
            group = todo[i : i + SPILL_FILES]
            t_spill = time.monotonic()
            m.spill(group, str(spill))
            seconds["spill"] += time.monotonic() - t_spill
            for t in group:
                handles.append(
                    engine.submit(
                        _run_tile,
                        job,
                        t,
                        str(spill / m.spill_name(t)),
                        str(work / m.result_name(t)),
                        key=f"gtd-tile-{t[0]}-{t[1]}-{m.job_id[:12]}-{run}",
                        retries=retries,
                    )
                )
        outcomes = engine.results(handles)
        t_write = time.monotonic()
        seconds["tiles"] = t_write - start - seconds["context"] - seconds["spill"]
        computed = sum(1 for o in outcomes if o == "computed")
        reused += len(outcomes) - computed
        read_ms = (time.monotonic() - start) * 1e3
        written = m.write(str(work), frame, export_voxels, png_size if png else None, html, read_ms)
        seconds["write"] = time.monotonic() - t_write
    finally:
        # Spill files are inputs of this run only (a failed run leaves its valid results).
        shutil.rmtree(spill, ignore_errors=True)
        m.close()
    if not keep_results:
        shutil.rmtree(work, ignore_errors=True)
    return TiledRun(
        outputs=written,
        tiles=len(tiles),
        computed=computed,
        reused=reused,
        halo=m.halo,
        work_dir=str(work),
        seconds=seconds,
    )
