//! `gtd detect --tile`: the map streamed from its file in passes by gtd-tiles
//! ([`gtd_tiles::stream_context`], [`gtd_tiles::run_streamed_tiles`]; docs/METHOD.md
//! "Tiles"), then [`Pipeline::stitch`]. Peak memory: one read chunk, the frame sample, one
//! tile's points and stages, and the stitched results (interior pivots and points of every
//! tile). A COPC input is read by its octree instead of spilled: each tile decodes only the
//! nodes whose points reach its box ([`gtd_tiles::run_copc_tiles`]); same result.

use std::path::Path;

use gtd_pipeline::{Detection, Pipeline, TilePlan};
use gtd_report::TilingReport;
use gtd_tiles::TilesError;

use crate::CliError;

impl From<TilesError> for CliError {
    fn from(e: TilesError) -> Self {
        match e {
            TilesError::MaxMemory { .. } => CliError::Usage(e.to_string()),
            TilesError::Read(e) => CliError::io(e),
            TilesError::Pipeline(e) => e.into(),
            other => CliError::Input(other.to_string()),
        }
    }
}

/// The whole streamed tiled run of `path`, and its tiling for report.json (`halo_auto`: the
/// halo was derived from the config).
#[allow(clippy::too_many_arguments)]
pub fn run_streamed(
    pipeline: &Pipeline,
    path: &Path,
    limits: &gtd_io::ReadLimits,
    tile: f64,
    halo: f64,
    halo_auto: bool,
    max_memory: Option<u64>,
    progress: &crate::progress::Progress,
) -> Result<(Detection, TilingReport), CliError> {
    let voxel_size = pipeline.config().grid.voxel_size;
    if gtd_io::is_copc(path).map_err(CliError::io)? {
        let mut stream = gtd_io::CopcStream::open(path, limits).map_err(CliError::io)?;
        progress.set("terrain frame (pass 1/2, COPC)");
        let (ctx, _digest, index) = gtd_tiles::copc_context(pipeline, &mut stream)?;
        let plan = TilePlan::new(&ctx, tile, halo)
            .map_err(|e| CliError::Usage(format!("--tile/--halo: {e}")))?;
        if let Some(limit) = max_memory {
            gtd_tiles::check_memory(&ctx, &plan, limit)?;
        }
        let results =
            gtd_tiles::run_copc_tiles(pipeline, &ctx, &plan, stream.file_mut(), &index, |i, n| {
                progress.set(&format!("tile {i}/{n} (COPC octree)"));
            })?;
        progress.set("stitching");
        let tiling = TilingReport::new(&plan, voxel_size, halo_auto);
        return Ok((pipeline.stitch(&ctx, results)?, tiling));
    }
    let mut source = gtd_io::open_point_source(path, limits).map_err(CliError::io)?;
    progress.set("terrain frame (pass 1/3)");
    let (ctx, _digest) = gtd_tiles::stream_context(pipeline, source.as_mut())?;
    let plan = TilePlan::new(&ctx, tile, halo)
        .map_err(|e| CliError::Usage(format!("--tile/--halo: {e}")))?;
    if let Some(limit) = max_memory {
        gtd_tiles::check_memory(&ctx, &plan, limit)?;
    }
    let results = gtd_tiles::run_streamed_tiles(pipeline, &ctx, &plan, source.as_mut(), |i, n| {
        progress.set(&format!("tile {i}/{n}"));
    })?;
    progress.set("stitching");
    let tiling = TilingReport::new(&plan, voxel_size, halo_auto);
    Ok((pipeline.stitch(&ctx, results)?, tiling))
}
