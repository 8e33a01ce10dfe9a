//! `gtd detect --tile`: the map streamed from its file in passes (docs/METHOD.md "Tiles"):
//! 1. a bounded frame sample ([`gtd_pipeline::FrameSample`]) → the terrain frame;
//! 2. the map's extent in that frame → [`gtd_pipeline::MapContext`], the [`TilePlan`];
//! 3. the points spilled to one temporary file per tile read box (f64 little-endian x, y, z),
//!    at most [`SPILL_FILES`] tiles per pass;
//! 4. tile by tile: its file read back, [`Pipeline::run_tile`], the file removed;
//!
//! then [`Pipeline::stitch`]. Peak memory: one read chunk, the frame sample, one tile's points
//! and stages, and the stitched results (interior pivots and points of every tile).

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_pipeline::{
    Detection, ExtentAccumulator, FrameSample, MapContext, Pipeline, PipelineError, Tile, TilePlan,
    TileResult,
};

use crate::CliError;

/// Points per read chunk.
pub const CHUNK_POINTS: usize = 1 << 16;
/// Most spill files open at once (one per tile); more tiles take more spill passes.
pub const SPILL_FILES: usize = 256;

/// Removes the spill directory however the run ends.
struct SpillDir(PathBuf);

impl Drop for SpillDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn io_err(path: &Path, e: std::io::Error) -> CliError {
    CliError::Input(format!("{}: {e}", path.display()))
}

/// The map context of a streamed map: passes 1 and 2.
pub fn stream_context(
    pipeline: &Pipeline,
    source: &mut dyn gtd_io::PointSource,
) -> Result<MapContext, CliError> {
    let mut chunk = Vec::with_capacity(CHUNK_POINTS);
    let mut sample = FrameSample::new(FrameSample::DEFAULT_LEAF);
    while source
        .read_chunk(CHUNK_POINTS, &mut chunk)
        .map_err(CliError::io)?
        > 0
    {
        sample.add(&chunk);
        chunk.clear();
    }
    let (frame, diagnostics) = pipeline.frame_from_sample(&sample.points())?;
    drop(sample);
    source.rewind().map_err(CliError::io)?;
    let mut extent = ExtentAccumulator::default();
    while source
        .read_chunk(CHUNK_POINTS, &mut chunk)
        .map_err(CliError::io)?
        > 0
    {
        extent.add(&frame, &chunk);
        chunk.clear();
    }
    let mut ctx = MapContext::new(
        frame,
        diagnostics,
        pipeline.config().grid.voxel_size,
        &extent,
    )?;
    // The reader drops non-finite points; count them as the input's.
    ctx.dropped_non_finite += source.dropped_non_finite();
    ctx.input_points += source.dropped_non_finite();
    Ok(ctx)
}

/// Runs every tile of `plan` on the streamed map (passes 3 and 4, in groups of
/// [`SPILL_FILES`] tiles) and returns their results in plan order.
pub fn stream_tiles(
    pipeline: &Pipeline,
    ctx: &MapContext,
    plan: &TilePlan,
    source: &mut dyn gtd_io::PointSource,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<TileResult>, CliError> {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!("gtd-tiles-{}-{stamp}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    let _guard = SpillDir(dir.clone());
    let index: std::collections::HashMap<Tile, usize> = plan
        .tiles
        .iter()
        .enumerate()
        .map(|(i, t)| (*t, i))
        .collect();
    let mut results = Vec::with_capacity(plan.tiles.len());
    let mut chunk = Vec::with_capacity(CHUNK_POINTS);
    let (n, h) = (plan.side, plan.halo);
    let mut done = 0usize;
    for group in plan.tiles.chunks(SPILL_FILES) {
        let first = index.get(&group[0]).copied().unwrap_or(0);
        let path_of = |i: usize| dir.join(format!("tile-{i}.bin"));
        let mut writers = Vec::with_capacity(group.len());
        for i in first..first + group.len() {
            let p = path_of(i);
            let f = std::fs::File::create(&p).map_err(|e| io_err(&p, e))?;
            writers.push(BufWriter::with_capacity(1 << 16, f));
        }
        source.rewind().map_err(CliError::io)?;
        while source
            .read_chunk(CHUNK_POINTS, &mut chunk)
            .map_err(CliError::io)?
            > 0
        {
            for &p in &chunk {
                let g = ctx.lattice_of(ctx.frame.to_terrain(p));
                // Tiles whose read box [i·n − h, (i+1)·n − 1 + h] holds the cell.
                let range = |v: i64| (v - h).div_euclid(n)..=(v + h).div_euclid(n);
                for iy in range(g[1]) {
                    for ix in range(g[0]) {
                        let Some(&i) = index.get(&Tile { ix, iy }) else {
                            continue;
                        };
                        let Some(w) = i.checked_sub(first).and_then(|k| writers.get_mut(k)) else {
                            continue;
                        };
                        let mut rec = [0u8; 24];
                        for (a, v) in p.to_array().iter().enumerate() {
                            rec[8 * a..8 * a + 8].copy_from_slice(&v.to_le_bytes());
                        }
                        w.write_all(&rec).map_err(|e| io_err(&path_of(i), e))?;
                    }
                }
            }
            chunk.clear();
        }
        for (k, w) in writers.into_iter().enumerate() {
            w.into_inner()
                .map_err(|e| io_err(&path_of(first + k), e.into_error()))?;
        }
        for (k, &t) in group.iter().enumerate() {
            done += 1;
            progress(done, plan.tiles.len());
            let p = path_of(first + k);
            let points = read_spill(&p)?;
            std::fs::remove_file(&p).map_err(|e| io_err(&p, e))?;
            if points.is_empty() {
                continue;
            }
            match pipeline.run_tile(ctx, plan, t, &points) {
                Ok(r) => results.push(r),
                // A box whose points all lie outside it after rounding adds nothing.
                Err(PipelineError::Stage { stage: "tiles", .. }) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }
    Ok(results)
}

fn read_spill(path: &Path) -> Result<Vec<DVec3>, CliError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| io_err(path, e))?;
    Ok(bytes
        .chunks_exact(24)
        .map(|r| {
            let v = |a: usize| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&r[8 * a..8 * a + 8]);
                f64::from_le_bytes(b)
            };
            DVec3::new(v(0), v(1), v(2))
        })
        .collect())
}

/// The whole streamed tiled run of `path`.
pub fn run_streamed(
    pipeline: &Pipeline,
    path: &Path,
    limits: &gtd_io::ReadLimits,
    tile: f64,
    halo: f64,
    max_memory: Option<u64>,
    progress: &crate::progress::Progress,
) -> Result<Detection, CliError> {
    let mut source = gtd_io::open_point_source(path, limits).map_err(CliError::io)?;
    progress.set("terrain frame (pass 1/3)");
    let ctx = stream_context(pipeline, source.as_mut())?;
    let plan = TilePlan::new(&ctx, tile, halo)
        .map_err(|e| CliError::Usage(format!("--tile/--halo: {e}")))?;
    if let Some(limit) = max_memory {
        check_memory(&ctx, &plan, limit)?;
    }
    let results = stream_tiles(pipeline, &ctx, &plan, source.as_mut(), |i, n| {
        progress.set(&format!("tile {i}/{n}"));
    })?;
    progress.set("stitching");
    Ok(pipeline.stitch(&ctx, results)?)
}

/// Refuses a tile whose estimated working set exceeds `limit` bytes.
pub fn check_memory(ctx: &MapContext, plan: &TilePlan, limit: u64) -> Result<(), CliError> {
    let cs = ctx.voxel_size;
    let extent = |k: usize| (ctx.hi[k] - ctx.lo[k] + 1) as f64;
    let side = (plan.side + 2 * plan.halo) as f64;
    let share = (side.min(extent(0)) * side.min(extent(1)) / (extent(0) * extent(1))).min(1.0);
    let box_points = (ctx.input_points as f64 * share).ceil();
    let grid_bytes = side * side * extent(2) / 8.0;
    let need = box_points * crate::detect::TILE_BYTES_PER_POINT as f64 + grid_bytes;
    if need > limit as f64 {
        return Err(CliError::Usage(format!(
            "--max-memory {limit} B: a tile of {:.2} m with a halo of {:.2} m reads ~{box_points:.0} points and needs ~{need:.0} B; use a smaller --tile",
            plan.side as f64 * cs,
            plan.halo as f64 * cs
        )));
    }
    Ok(())
}
