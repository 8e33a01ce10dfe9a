//! Tile results on a shared filesystem: each written once, atomically, and reused when valid.
//!
//! A worker running tile `t` of a [`TileJob`] first looks for `t`'s result file: a complete
//! file with `t`'s key ([`TileJob::tile_key`]) is the result, nothing is recomputed (a re-run,
//! a retried task, a task rescheduled after its worker died). Otherwise it reads the tile's
//! spill file, runs the tile, writes the encoded result to a hidden temporary name beside the
//! final one (unique per process and call), syncs it and renames it into place. A rename is
//! atomic on POSIX filesystems: a reader sees no file or the complete one, never a torn one,
//! and a worker killed mid-write leaves only its temporary. Two attempts racing on one tile
//! (speculative execution) both rename complete files with the same result (they differ only
//! in the recorded stage times).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use gtd_pipeline::{Pipeline, Tile, TilePlan, TileResult};

use crate::codec::{decode_result, encode_result, TileJob};
use crate::stream::{read_spill, run_points};
use crate::TilesError;

/// What [`run_job_tile`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TileOutcome {
    /// A valid result was already there.
    Reused,
    /// The tile ran and its result was written.
    Computed,
}

/// File name of a tile's result inside the work folder.
pub fn result_name(tile: Tile) -> String {
    format!("tile_{}_{}.gtdtile", tile.ix, tile.iy)
}

/// File name of a tile's spill file inside the spill folder.
pub fn spill_name(tile: Tile) -> String {
    format!("tile_{}_{}.bin", tile.ix, tile.iy)
}

/// The result at `path` if it is a complete result of `tile` under `key`.
///
/// # Errors
/// [`TilesError::Io`] for an unreadable file (a missing one is `Ok(None)`), the decoding
/// errors of [`decode_result`] for an invalid one.
pub fn load_result(
    path: &Path,
    key: [u8; 16],
    tile: Tile,
) -> Result<Option<Option<TileResult>>, TilesError> {
    match std::fs::read(path) {
        Ok(bytes) => decode_result(&bytes, key, tile).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(TilesError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Whether `path` holds a valid result of `tile` under `key` (unreadable or invalid: no).
pub fn has_valid_result(path: &Path, key: [u8; 16], tile: Tile) -> bool {
    matches!(load_result(path, key, tile), Ok(Some(_)))
}

/// Writes `bytes` to `path` through a synced temporary and a rename.
///
/// # Errors
/// [`TilesError::Io`] naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), TilesError> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = path.with_file_name(format!(
        ".{name}.tmp-{}-{}",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| TilesError::Io { path: p, source }
    };
    let written = std::fs::File::create(&temp)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.sync_all()))
        .map_err(io(&temp));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    std::fs::rename(&temp, path).map_err(|e| {
        let _ = std::fs::remove_file(&temp);
        io(path)(e)
    })
}

/// Runs `tile` of `job` on a worker: reuses a valid result at `result`, else reads `spill`,
/// runs the tile and writes its result atomically (module documentation).
///
/// # Errors
/// [`TilesError::Pipeline`] for a config the pipeline refuses or a stage's failure; the I/O
/// and decoding errors of the spill file; [`TilesError::Io`] writing the result.
pub fn run_job_tile(
    job: &TileJob,
    tile: Tile,
    spill: &Path,
    result: &Path,
) -> Result<TileOutcome, TilesError> {
    let key = job.tile_key(tile)?;
    if has_valid_result(result, key, tile) {
        return Ok(TileOutcome::Reused);
    }
    let pipeline = Pipeline::new(job.config.clone())?;
    let ctx = job.context();
    let plan = TilePlan::new(&ctx, job.tile, job.halo)?;
    if !plan.tiles.contains(&tile) {
        return Err(TilesError::Parameter {
            name: "tile",
            why: format!(
                "({}, {}) is not a tile of this job's plan",
                tile.ix, tile.iy
            ),
        });
    }
    let points = read_spill(spill)?;
    let r = run_points(&pipeline, &ctx, &plan, tile, &points)?;
    write_atomic(result, &encode_result(key, r.as_ref(), tile))?;
    Ok(TileOutcome::Computed)
}

/// The results of `tiles` from the work folder `dir` (each must be valid), the empty tiles
/// left out: what [`Pipeline::stitch`] takes.
///
/// # Errors
/// [`TilesError::MissingResult`] for a tile without a valid result; [`TilesError::Io`].
pub fn collect_results(
    job: &TileJob,
    dir: &Path,
    tiles: &[Tile],
) -> Result<Vec<TileResult>, TilesError> {
    let mut out = Vec::with_capacity(tiles.len());
    for &t in tiles {
        let path: PathBuf = dir.join(result_name(t));
        match load_result(&path, job.tile_key(t)?, t) {
            Ok(Some(Some(r))) => out.push(r),
            Ok(Some(None)) => {}
            Ok(None) | Err(TilesError::Corrupt { .. } | TilesError::StaleResult { .. }) => {
                return Err(TilesError::MissingResult {
                    tile: (t.ix, t.iy),
                    path,
                })
            }
            Err(e) => return Err(e),
        }
    }
    Ok(out)
}
