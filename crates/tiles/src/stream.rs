//! The passes of a streamed tiled run over a [`gtd_io::PointSource`] (docs/METHOD.md "Tiles"):
//! 1. a bounded frame sample ([`gtd_pipeline::FrameSample`]) → the terrain frame (and the
//!    digest of the input's points);
//! 2. the map's extent in that frame → [`MapContext`], then the [`TilePlan`];
//! 3. the points spilled to one file per tile read box ([`spill_group`]: f64 little-endian
//!    x, y, z, at most [`SPILL_FILES`] tiles per pass over the source);
//! 4. tile by tile: its spill file read back ([`read_spill`]), [`Pipeline::run_tile`].

use std::collections::HashMap;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_io::PointSource;
use gtd_pipeline::{
    ExtentAccumulator, FrameSample, MapContext, Pipeline, PipelineError, Tile, TilePlan, TileResult,
};

use crate::codec::Digest;
use crate::TilesError;

/// Points per read chunk.
pub const CHUNK_POINTS: usize = 1 << 16;
/// Most spill files open at once (one per tile); more tiles take more spill passes.
pub const SPILL_FILES: usize = 256;
/// Bytes of one spilled point (f64 x, y, z).
pub const SPILL_RECORD: usize = 24;
/// Bytes a tile needs per point of its read box (input and terrain copies, downsampled cloud,
/// grasp score and pose per pivot, curvature per point, search grids): an estimate, measured
/// against VmHWM on the synthetic fields (docs/METHOD.md "Tiles").
pub const TILE_BYTES_PER_POINT: u64 = 400;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> TilesError + '_ {
    move |source| TilesError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The map context of a streamed map (passes 1 and 2) and the digest of its finite points in
/// file order (what identifies the input of a [`crate::TileJob`]).
///
/// # Errors
/// The reader's errors; the frame stages' ([`TilesError::Pipeline`]).
pub fn stream_context(
    pipeline: &Pipeline,
    source: &mut dyn PointSource,
) -> Result<(MapContext, [u8; 16]), TilesError> {
    context_passes(pipeline, source, &mut |_, _, _| {})
}

/// Passes 1 and 2 of [`stream_context`]; `on_extent(source, frame, chunk)` sees every chunk
/// of pass 2 with the terrain frame (e.g. to index where a COPC node's points lie).
pub(crate) fn context_passes<S: PointSource + ?Sized>(
    pipeline: &Pipeline,
    source: &mut S,
    on_extent: &mut dyn FnMut(&S, &gtd_pipeline::TerrainFrame, &[DVec3]),
) -> Result<(MapContext, [u8; 16]), TilesError> {
    let mut chunk = Vec::with_capacity(CHUNK_POINTS);
    let mut sample = FrameSample::new(FrameSample::DEFAULT_LEAF);
    let mut digest = Digest::new();
    while source.read_chunk(CHUNK_POINTS, &mut chunk)? > 0 {
        sample.add(&chunk);
        digest.update_points(&chunk);
        chunk.clear();
    }
    let (frame, diagnostics) = pipeline.frame_from_sample(&sample.points())?;
    drop(sample);
    source.rewind()?;
    let mut extent = ExtentAccumulator::default();
    while source.read_chunk(CHUNK_POINTS, &mut chunk)? > 0 {
        extent.add(&frame, &chunk);
        on_extent(source, &frame, &chunk);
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
    digest.update(&(source.dropped_non_finite() as u64).to_le_bytes());
    Ok((ctx, digest.finish()))
}

/// Refuses a tile whose estimated working set (points of its read box from the map's mean
/// density × [`TILE_BYTES_PER_POINT`], plus its voxel grid's bits) exceeds `limit` bytes.
///
/// # Errors
/// [`TilesError::MaxMemory`] with the figures.
pub fn check_memory(ctx: &MapContext, plan: &TilePlan, limit: u64) -> Result<(), TilesError> {
    let cs = ctx.voxel_size;
    let extent = |k: usize| (ctx.hi[k] - ctx.lo[k] + 1) as f64;
    let side = (plan.side + 2 * plan.halo) as f64;
    let share = (side.min(extent(0)) * side.min(extent(1)) / (extent(0) * extent(1))).min(1.0);
    let box_points = (ctx.input_points as f64 * share).ceil();
    let grid_bytes = side * side * extent(2) / 8.0;
    let need = box_points * TILE_BYTES_PER_POINT as f64 + grid_bytes;
    if need > limit as f64 {
        return Err(TilesError::MaxMemory {
            limit,
            tile: plan.side as f64 * cs,
            halo: plan.halo as f64 * cs,
            points: box_points,
            need,
        });
    }
    Ok(())
}

/// One pass over `source` writing, for each tile of `tiles` (at most [`SPILL_FILES`]), the
/// points of its read box to `path_of(tile)` (created or truncated; f64 LE x, y, z, in file
/// order). A point lands in every tile whose read box holds its lattice cell.
///
/// # Errors
/// [`TilesError::Parameter`] (`tiles`) for more than [`SPILL_FILES`] tiles; the reader's and
/// the files' I/O errors.
pub fn spill_group(
    ctx: &MapContext,
    plan: &TilePlan,
    source: &mut dyn PointSource,
    tiles: &[Tile],
    path_of: &dyn Fn(Tile) -> PathBuf,
) -> Result<(), TilesError> {
    if tiles.len() > SPILL_FILES {
        return Err(TilesError::Parameter {
            name: "tiles",
            why: format!(
                "{} tiles in one spill pass (at most {SPILL_FILES})",
                tiles.len()
            ),
        });
    }
    let index: HashMap<Tile, usize> = tiles.iter().enumerate().map(|(i, t)| (*t, i)).collect();
    let paths: Vec<PathBuf> = tiles.iter().map(|t| path_of(*t)).collect();
    let mut writers = Vec::with_capacity(tiles.len());
    for p in &paths {
        let f = std::fs::File::create(p).map_err(io_err(p))?;
        writers.push(BufWriter::with_capacity(1 << 16, f));
    }
    source.rewind()?;
    let mut chunk = Vec::with_capacity(CHUNK_POINTS);
    let (n, h) = (plan.side, plan.halo);
    while source.read_chunk(CHUNK_POINTS, &mut chunk)? > 0 {
        for &p in &chunk {
            let g = ctx.lattice_of(ctx.frame.to_terrain(p));
            // Tiles whose read box [i·n − h, (i+1)·n − 1 + h] holds the cell.
            let range = |v: i64| (v - h).div_euclid(n)..=(v + h).div_euclid(n);
            for iy in range(g[1]) {
                for ix in range(g[0]) {
                    let Some(&i) = index.get(&Tile { ix, iy }) else {
                        continue;
                    };
                    let (Some(w), Some(path)) = (writers.get_mut(i), paths.get(i)) else {
                        continue;
                    };
                    let mut rec = [0u8; SPILL_RECORD];
                    for (a, v) in p.to_array().iter().enumerate() {
                        rec[8 * a..8 * a + 8].copy_from_slice(&v.to_le_bytes());
                    }
                    w.write_all(&rec).map_err(io_err(path))?;
                }
            }
        }
        chunk.clear();
    }
    for (w, p) in writers.into_iter().zip(&paths) {
        w.into_inner().map_err(|e| io_err(p)(e.into_error()))?;
    }
    Ok(())
}

/// The points of a spill file.
///
/// # Errors
/// [`TilesError::Io`]; [`TilesError::Corrupt`] for a length that is not a whole number of
/// records.
pub fn read_spill(path: &Path) -> Result<Vec<DVec3>, TilesError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(io_err(path))?;
    if bytes.len() % SPILL_RECORD != 0 {
        return Err(TilesError::Corrupt {
            what: "spill file",
            why: format!(
                "{}: {} bytes is not a whole number of {SPILL_RECORD}-byte points",
                path.display(),
                bytes.len()
            ),
        });
    }
    Ok(bytes
        .chunks_exact(SPILL_RECORD)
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

/// Runs one tile on its points; `None` when the box holds no point (after rounding, every
/// point may lie outside it): such a tile adds nothing to the map.
///
/// # Errors
/// Any stage's error.
pub fn run_points(
    pipeline: &Pipeline,
    ctx: &MapContext,
    plan: &TilePlan,
    tile: Tile,
    points: &[DVec3],
) -> Result<Option<TileResult>, TilesError> {
    if points.is_empty() {
        return Ok(None);
    }
    match pipeline.run_tile(ctx, plan, tile, points) {
        Ok(r) => Ok(Some(r)),
        Err(PipelineError::Stage { stage: "tiles", .. }) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// Removes a directory however the run ends.
struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs every tile of `plan` in this process (passes 3 and 4, in groups of [`SPILL_FILES`]
/// tiles, spill files in a fresh folder under the system's temporary directory, removed at
/// the end) and returns their results in plan order: `gtd detect --tile`.
///
/// # Errors
/// Those of [`spill_group`], [`read_spill`] and [`run_points`].
pub fn run_streamed_tiles(
    pipeline: &Pipeline,
    ctx: &MapContext,
    plan: &TilePlan,
    source: &mut dyn PointSource,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<TileResult>, TilesError> {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!("gtd-tiles-{}-{stamp}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let _guard = RemoveOnDrop(dir.clone());
    let path_of = |t: Tile| dir.join(format!("tile_{}_{}.bin", t.ix, t.iy));
    let mut results = Vec::with_capacity(plan.tiles.len());
    let mut done = 0usize;
    for group in plan.tiles.chunks(SPILL_FILES) {
        spill_group(ctx, plan, source, group, &path_of)?;
        for &t in group {
            done += 1;
            progress(done, plan.tiles.len());
            let p = path_of(t);
            let points = read_spill(&p)?;
            std::fs::remove_file(&p).map_err(io_err(&p))?;
            if let Some(r) = run_points(pipeline, ctx, plan, t, &points)? {
                results.push(r);
            }
        }
    }
    Ok(results)
}
