//! The Rust half of `gtd.tiles` (the pure-Python runner in `python/gtd/tiles.py`): a map
//! opened for a tiled run on the client (`_tiles_open` → `_TiledMap`: passes 1–2, the plan,
//! the tile job, the spill passes, stitching and the outputs) and one tile on a worker
//! (`_tiles_run`). Everything is gtd-tiles, gtd-pipeline and gtd-report: the same code as
//! `gtd detect --tile`.

use std::path::PathBuf;

use gtd_pipeline::{MapContext, Pipeline, Tile, TilePlan};
use gtd_report::{CommitMode, MapData, MapFrame, OutputDir, RunInfo};
use gtd_tiles::{TileJob, TilesError};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::detect::build_config;

fn tiles_error(e: TilesError) -> PyErr {
    match &e {
        TilesError::Io { .. } => PyOSError::new_err(e.to_string()),
        TilesError::Read(gtd_io::IoError::Io(_)) => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn report_error(e: gtd_report::ReportError) -> PyErr {
    use gtd_report::ReportError as R;
    match e {
        R::Io { .. } | R::Locked { .. } | R::NotADirectory { .. } => {
            PyOSError::new_err(e.to_string())
        }
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A map opened for a tiled run: its context, plan and job, and the output folder, locked.
#[pyclass(name = "_TiledMap", module = "gtd")]
pub struct TiledMap {
    path: PathBuf,
    limits: gtd_io::ReadLimits,
    pipeline: Pipeline,
    ctx: MapContext,
    plan: TilePlan,
    job: TileJob,
    job_bytes: Vec<u8>,
    out: Option<OutputDir>,
    /// The tiling as report.json records it (the CLI's `--tile` writes the same).
    tiling: gtd_report::TilingReport,
}

/// Opens `path` for a tiled run: locks `out` (refusing an output over the input), streams the
/// map twice for its context, plans the tiles, checks `max_memory`.
#[pyfunction]
#[pyo3(signature = (path, out, tile, halo, preset, gripper, max_points, max_memory, overrides))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _tiles_open(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    tile: f64,
    halo: Option<f64>,
    preset: &str,
    gripper: Option<&Bound<'_, PyAny>>,
    max_points: Option<usize>,
    max_memory: Option<u64>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<TiledMap> {
    let config = build_config(preset, gripper, overrides)?;
    let limits = gtd_io::ReadLimits {
        max_points: max_points.unwrap_or(gtd_io::DEFAULT_MAX_POINTS),
    };
    py.detach(|| {
        let pipeline = Pipeline::new(config).map_err(|e| tiles_error(e.into()))?;
        gtd_report::output::check_not_inputs(
            &out,
            gtd_report::output::KNOWN_OUTPUTS,
            &[path.as_path()],
        )
        .map_err(report_error)?;
        let dir = OutputDir::lock(&out).map_err(report_error)?;
        let mut source =
            gtd_io::open_point_source(&path, &limits).map_err(|e| tiles_error(e.into()))?;
        let (ctx, digest) =
            gtd_tiles::stream_context(&pipeline, source.as_mut()).map_err(tiles_error)?;
        let halo_auto = halo.is_none();
        let halo = halo.unwrap_or_else(|| pipeline.auto_halo());
        let plan = TilePlan::new(&ctx, tile, halo)
            .map_err(|e| PyValueError::new_err(format!("tile/halo: {e}")))?;
        if let Some(limit) = max_memory {
            gtd_tiles::check_memory(&ctx, &plan, limit).map_err(tiles_error)?;
        }
        let job = TileJob::new(pipeline.config().clone(), &ctx, tile, halo, digest);
        let job_bytes = job.encode().map_err(tiles_error)?;
        let tiling =
            gtd_report::TilingReport::new(&plan, pipeline.config().grid.voxel_size, halo_auto);
        Ok(TiledMap {
            path,
            limits,
            pipeline,
            ctx,
            plan,
            job,
            job_bytes,
            out: Some(dir),
            tiling,
        })
    })
}

fn tile_of(t: (i64, i64)) -> Tile {
    Tile { ix: t.0, iy: t.1 }
}

#[pymethods]
impl TiledMap {
    /// The tiles of the plan, row by row, as `(ix, iy)`.
    #[getter]
    fn tiles(&self) -> Vec<(i64, i64)> {
        self.plan.tiles.iter().map(|t| (t.ix, t.iy)).collect()
    }

    /// The tile job every worker gets (bytes).
    #[getter]
    fn job<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.job_bytes)
    }

    /// Hex digest of the job (names the run's tasks).
    #[getter]
    fn job_id(&self) -> String {
        gtd_tiles::codec::hex(&gtd_tiles::Digest::of(&self.job_bytes))
    }

    /// The halo in metres (derived when `auto`).
    #[getter]
    fn halo(&self) -> f64 {
        self.job.halo
    }

    /// File name of a tile's result in the work folder.
    fn result_name(&self, tile: (i64, i64)) -> String {
        gtd_tiles::result_name(tile_of(tile))
    }

    /// File name of a tile's spill file in the spill folder.
    fn spill_name(&self, tile: (i64, i64)) -> String {
        gtd_tiles::spill_name(tile_of(tile))
    }

    /// Whether `path` holds a valid result of `tile` for this job.
    fn has_result(&self, py: Python<'_>, tile: (i64, i64), path: PathBuf) -> PyResult<bool> {
        let t = tile_of(tile);
        let key = self.job.tile_key(t).map_err(tiles_error)?;
        Ok(py.detach(|| gtd_tiles::has_valid_result(&path, key, t)))
    }

    /// One pass over the map writing the spill files of `tiles` (at most 256) into `dir`.
    fn spill(&self, py: Python<'_>, tiles: Vec<(i64, i64)>, dir: PathBuf) -> PyResult<()> {
        py.detach(|| {
            std::fs::create_dir_all(&dir).map_err(|source| {
                tiles_error(TilesError::Io {
                    path: dir.clone(),
                    source,
                })
            })?;
            let mut source = gtd_io::open_point_source(&self.path, &self.limits)
                .map_err(|e| tiles_error(e.into()))?;
            let tiles: Vec<Tile> = tiles.into_iter().map(tile_of).collect();
            gtd_tiles::spill_group(&self.ctx, &self.plan, source.as_mut(), &tiles, &|t| {
                dir.join(gtd_tiles::spill_name(t))
            })
            .map_err(tiles_error)
        })
    }

    /// Stitches the results in `work_dir` and commits the outputs of `gtd detect --tile` into
    /// the locked output folder; returns the written paths. Releases the folder.
    #[pyo3(signature = (work_dir, frame, export_voxels, png_size, html, read_ms))]
    #[allow(clippy::too_many_arguments)]
    fn write(
        &mut self,
        py: Python<'_>,
        work_dir: PathBuf,
        frame: &str,
        export_voxels: bool,
        png_size: Option<u32>,
        html: bool,
        read_ms: f64,
    ) -> PyResult<Vec<String>> {
        let frame = match frame {
            "input" => MapFrame::Input,
            "terrain" => MapFrame::Terrain,
            other => {
                return Err(PyValueError::new_err(format!(
                    "frame: `{other}` is neither input nor terrain"
                )))
            }
        };
        if let Some(size) = png_size {
            gtd_report::pictures::check_png_size(size)
                .map_err(|e| PyValueError::new_err(format!("png_size: {e}")))?;
        }
        let Some(out) = self.out.as_ref() else {
            return Err(PyValueError::new_err(
                "this tiled map's outputs were already written",
            ));
        };
        let written = py.detach(|| -> PyResult<Vec<PathBuf>> {
            let results = gtd_tiles::collect_results(&self.job, &work_dir, &self.plan.tiles)
                .map_err(tiles_error)?;
            let detection = self
                .pipeline
                .stitch(&self.ctx, results)
                .map_err(|e| tiles_error(e.into()))?;
            let info = RunInfo {
                input_label: self.path.display().to_string(),
                input_frame_id: None,
                reader_dropped_non_finite: 0,
                read_ms,
                frame,
                warnings: gtd_report::frame_warning(&detection).into_iter().collect(),
                tiling: Some(self.tiling.clone()),
                ..RunInfo::default()
            };
            let data = MapData::new(&self.pipeline, &detection, &info, export_voxels);
            let mut set = data.outputs().map_err(report_error)?;
            set.extend(
                gtd_report::pictures::pictures(&data, png_size, html).map_err(report_error)?,
            );
            out.commit(&set, CommitMode::Replace, &[self.path.as_path()])
                .map_err(report_error)
        })?;
        self.out = None;
        Ok(written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>())
    }

    /// Releases the output folder without writing (after a failed run).
    fn close(&mut self) {
        self.out = None;
    }
}

/// Runs one tile of a job on a worker (reusing a valid result): `"computed"` or `"reused"`.
#[pyfunction]
pub(crate) fn _tiles_run(
    py: Python<'_>,
    job: &[u8],
    tile: (i64, i64),
    spill: PathBuf,
    result: PathBuf,
) -> PyResult<&'static str> {
    let job = job.to_vec();
    py.detach(|| {
        let job = TileJob::decode(&job).map_err(tiles_error)?;
        let outcome =
            gtd_tiles::run_job_tile(&job, tile_of(tile), &spill, &result).map_err(tiles_error)?;
        Ok(match outcome {
            gtd_tiles::TileOutcome::Reused => "reused",
            gtd_tiles::TileOutcome::Computed => "computed",
        })
    })
}
