//! `gtd` for Python: the SRL-GTD detector and each of its stages on numpy arrays.
//!
//! A PyO3 extension module, built into an abi3 wheel (CPython ≥ 3.9) by maturin and imported as
//! `gtd`. It is a thin wrapper: every number comes from the Rust stage crates through
//! [`gtd_pipeline`], nothing is reimplemented. The detector is thesis Sec. 3.2 (Fig. 3-2), the
//! stages are Sec. 2.5.2 (plane), 2.5.4 (voxels), 2.5.5 / 3.2.4 (mask), 2.5.6 / 3.2.5
//! (matching) and 3.2.6 (curvature), as `../shared/SPEC.md` fixes them.
//!
//! ```python
//! import numpy as np, gtd
//!
//! points = gtd.read_cloud("../shared/data/artificial_rocks.pcd")   # (N, 3) float64
//! det = gtd.detect(points, preset="scenario4-prescan", voxel_size=0.01)
//! m = det.map                                   # structured: x y z graspability g_raw ssv gsv ground i j k
//! good = m[(m["graspability"] >= 0.8) & ~m["ground"]]
//! print(len(good), det.targets[0].position, det.report["grid"]["dimensions"])
//!
//! grid = gtd.voxelize(det.surface_cloud, 0.01)  # the stages alone
//! mask = gtd.gripper_mask("scar-e", 0.01, h_add=1)
//! scores = gtd.match(grid, mask, h_add=1)
//! ```
//!
//! # The Python API
//!
//! - `detect(points, preset="scenario4-prescan", gripper=None, **overrides) -> Detection`:
//!   `overrides` are config keys, by dotted path (`**{"grid.voxel_size": 0.005}`) or by their
//!   last component when that is unique (`voxel_size=0.005`); they are mapped generically onto
//!   the serde form of [`gtd_pipeline::Config`] ([`overrides`]), so a new config key works
//!   without a change here. `gripper` is a preset name or a `GripperParams`.
//! - `Detection`: `map` (numpy structured array, the rows of `graspability_map.ply`, input
//!   frame), `targets` (list of `Target`: rank, score, members, position / centroid in both
//!   frames), `report` (the dict of `report.json`), `terrain_frame` (4×4, terrain → input),
//!   `surface_cloud` (the voxelized cloud, terrain frame), `curvature` (per surface point),
//!   `combined` (map rows passing the combined criterion), `config`.
//! - `read_cloud(path)`, `config(preset, gripper, **overrides)`; the stages `fit_plane`,
//!   `voxelize` → `VoxelGrid`, `gripper_mask` (boolean array `[x, y, l]`, `l < h_add` the void
//!   layers), `match(grid, mask, h_add, tsv)`, `curvature(points, radius)`; `GripperParams`.
//!
//! - `gtd.tiles.detect(path, tile, halo="auto", out, client=None, …)`: maps larger than memory,
//!   tile by tile on an engine (a Dask `Client`, a `concurrent.futures.Executor`, or in-process),
//!   writing the files of `gtd detect --tile` byte for byte. Pure Python (`python/gtd/tiles.py`)
//!   over the private `_tiles_open` / `_TiledMap` / `_tiles_run` of this module ([`tiles`]),
//!   which are gtd-tiles, gtd-pipeline and gtd-report (README "Maps larger than memory").
//!
//! The package is mixed: `python/gtd/` holds `__init__.py` (re-exports this extension, which
//! maturin installs as `gtd.gtd`), `tiles.py`, the type stubs `__init__.pyi` and `py.typed`.
//!
//! # Design choices
//!
//! - **Zero-copy in.** A C-contiguous, native-endian float64 `(N, 3)` array is read in place:
//!   its buffer is reinterpreted as `&[DVec3]` (glam's `bytemuck` feature, no `unsafe` here).
//!   float32, strided or integer arrays and plain sequences are converted first. Do not write
//!   to an array from another thread while a call reads it.
//! - **The GIL is released** (`Python::detach`) around every computation, so threads detecting
//!   on different clouds run in parallel, and the stages use rayon inside as in Rust.
//! - **Errors** are `ValueError` carrying the message the CLI prints after `gtd: error:`
//!   (`parameter `grid.voxel_size`: must be a positive length in metres, got -1`);
//!   `read_cloud` raises `OSError` when the file cannot be read (`FileNotFoundError` when it does
//!   not exist, as `open` does) and `ValueError` when its content is not a cloud.
//! - **The report** is built by gtd-report's `Report`, as the CLI builds it, so it is the CLI's `report.json`
//!   (with `input` naming the array instead of a file).
//!
//! # Why its own workspace
//!
//! A PyO3 extension module does not link into an ordinary executable (its Python symbols are
//! resolved by the interpreter that loads it), so it cannot be part of the root workspace's
//! `cargo test --workspace` / `clippy --all-targets` / `doc` runs. The crate therefore has its
//! own `[workspace]` (the root excludes `crates/python`), is built by maturin, which turns on the
//! `extension-module` feature, and carries a release profile tuned for build time (thin LTO,
//! parallel codegen units) so that the CI wheel build stays within a few minutes on 2 cores.
//! Without that feature (`cargo test` in this directory) the crate links libpython and its
//! unit tests and doc tests run as usual.

#![forbid(unsafe_code)]

mod convert;
mod detect;
pub mod overrides;
mod stages;
pub mod tiles;

use pyo3::prelude::*;

/// The `gtd` Python module.
#[pymodule]
fn gtd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PRESETS", gtd_pipeline::PRESET_NAMES.to_vec())?;
    m.add("GRIPPER_PRESETS", gtd_mask::PRESET_NAMES.to_vec())?;
    m.add("CLASS_PEAK", stages::CLASS_PEAK)?;
    m.add("CLASS_NOT_PEAK", stages::CLASS_NOT_PEAK)?;
    m.add("CLASS_UNCLASSIFIED", stages::CLASS_UNCLASSIFIED)?;
    m.add_class::<detect::Detection>()?;
    m.add_class::<detect::Target>()?;
    m.add_class::<stages::GripperParams>()?;
    m.add_class::<stages::Plane>()?;
    m.add_class::<stages::VoxelGrid>()?;
    m.add_function(wrap_pyfunction!(detect::detect, m)?)?;
    m.add_function(wrap_pyfunction!(detect::config, m)?)?;
    m.add_function(wrap_pyfunction!(detect::read_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(stages::fit_plane, m)?)?;
    m.add_function(wrap_pyfunction!(stages::voxelize, m)?)?;
    m.add_function(wrap_pyfunction!(stages::gripper_mask, m)?)?;
    m.add_function(wrap_pyfunction!(stages::match_, m)?)?;
    m.add_function(wrap_pyfunction!(stages::curvature, m)?)?;
    // `gtd.tiles` (python/gtd/tiles.py) runs on these.
    m.add_class::<tiles::TiledMap>()?;
    m.add_function(wrap_pyfunction!(tiles::_tiles_open, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::_tiles_run, m)?)?;
    Ok(())
}
