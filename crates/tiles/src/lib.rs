//! Tiled runs of gtd over map files: the streamed passes of `gtd detect --tile`, and the files
//! a distributed runner (`gtd.tiles.detect` of the Python package) exchanges between its
//! client and its workers (docs/METHOD.md "Tiles", "Distributed runner").
//!
//! [`gtd_pipeline::tiles`] holds the method: one [`gtd_pipeline::MapContext`] per map, the
//! [`gtd_pipeline::TilePlan`], `Pipeline::run_tile` for one tile and `Pipeline::stitch`. This
//! crate feeds it from a file that need not fit in memory, and moves tiles between processes:
//!
//! - [`stream_context`]: passes 1–2 over a [`gtd_io::PointSource`] (frame sample, extent) →
//!   the map context and the digest of the input's points;
//! - [`spill_group`] / [`read_spill`]: pass 3, each tile's read box to its own file;
//! - [`run_streamed_tiles`]: passes 3–4 in this process (the CLI);
//! - [`copc_context`] / [`run_copc_tiles`]: a COPC file read by its octree, each tile
//!   decoding only the nodes whose points reach its box (no spill files; [`copc`]);
//! - [`TileJob`]: everything a worker needs to run any tile of the map, as bytes;
//!   [`run_job_tile`]: one tile on a worker, its result written once ([`store`]);
//!   [`collect_results`]: the results back for stitching, on the client.
//!
//! The thesis runs one cloud at a time (Sec. 3.2); tiles are gtd's extension for maps larger
//! than one run, specified in docs/METHOD.md "Tiles" and proven equal to the untiled run there.
//!
//! This crate reads and writes files (the map through gtd-io, spill and result files); it does
//! not write the outputs (gtd-report does) and holds no algorithm.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_pipeline::{Config, Pipeline, TilePlan};
//! use gtd_tiles::{decode_result, encode_result, run_points, TileJob};
//!
//! // A 1.2 m × 1.2 m field with a dome, at 2 cm.
//! let points: Vec<DVec3> = (0..3600)
//!     .map(|i| {
//!         let (x, y) = (f64::from(i % 60) * 0.02, f64::from(i / 60) * 0.02);
//!         let r2 = (x - 0.6).powi(2) + (y - 0.6).powi(2);
//!         DVec3::new(x, y, (0.04 - r2).max(0.0).sqrt())
//!     })
//!     .collect();
//! let mut config = gtd_pipeline::preset("scenario4-prescan")?;
//! config.grid.voxel_size = 0.02;
//! config.ground.window = 0.2;
//! let pipeline = Pipeline::new(config.clone())?;
//! let ctx = pipeline.map_context(&points)?;
//! let plan = TilePlan::new(&ctx, 0.6, pipeline.auto_halo())?;
//!
//! // The client describes the job; a worker decodes it and runs a tile in the job's context.
//! let job = TileJob::new(config, &ctx, 0.6, pipeline.auto_halo(), [0; 16]);
//! let worker_job = TileJob::decode(&job.encode()?)?;
//! let tile = plan.tiles[0];
//! let untimed = |r: Option<gtd_pipeline::TileResult>| {
//!     r.map(|mut r| { r.timings.clear(); r })
//! };
//! let here = untimed(run_points(&pipeline, &ctx, &plan, tile, &points)?);
//! let there = untimed(run_points(&pipeline, &worker_job.context(), &plan, tile, &points)?);
//! // The result travels as bytes, bit for bit (compared as bytes: curvature of points not
//! // evaluated is NaN); stage times aside, it is the same wherever it ran.
//! let key = job.tile_key(tile)?;
//! let bytes = encode_result(key, there.as_ref(), tile);
//! let back = decode_result(&bytes, key, tile)?;
//! assert!(back.is_some());
//! assert!(encode_result(key, back.as_ref(), tile) == encode_result(key, here.as_ref(), tile));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! **Architecture Invariant:** a tile's result depends only on the [`TileJob`] and the tile,
//! never on which process, worker or thread count ran it, nor on the order of tiles; its file
//! is keyed by [`TileJob::tile_key`] (config, frame, lattice, tile size, halo, the digest of
//! the input's points), so a result is reused only for the job that computed it.

pub mod codec;
pub mod copc;
pub mod store;
pub mod stream;

use std::path::PathBuf;

pub use codec::{decode_result, encode_result, Digest, TileJob};
pub use copc::{copc_context, read_copc_tile, run_copc_tiles, CopcIndex, CopcTileReader, TileRead};
pub use store::{
    collect_results, has_valid_result, result_name, run_job_tile, spill_name, TileOutcome,
};
pub use stream::{
    check_memory, read_spill, run_points, run_streamed_tiles, spill_group, stream_context,
    CHUNK_POINTS, SPILL_FILES, SPILL_RECORD, TILE_BYTES_PER_POINT,
};

/// Errors of tiled runs; each names the file, tile or parameter at fault.
#[derive(Debug, thiserror::Error)]
pub enum TilesError {
    /// The map's reader failed (the message names the file).
    #[error(transparent)]
    Read(#[from] gtd_io::IoError),
    /// A spill, result or work file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The pipeline refused the config or a stage failed.
    #[error(transparent)]
    Pipeline(#[from] gtd_pipeline::PipelineError),
    /// A job's config did not serialize or parse.
    #[error("tile job config: {0}")]
    Config(String),
    /// A truncated, torn or foreign job, result or spill file.
    #[error("{what}: {why}")]
    Corrupt {
        /// Which kind of file.
        what: &'static str,
        /// What is wrong.
        why: String,
    },
    /// A complete result file of another job or tile.
    #[error("the result file of tile ({}, {}) belongs to another job", tile.0, tile.1)]
    StaleResult {
        /// The tile asked for.
        tile: (i64, i64),
    },
    /// No valid result for a tile when stitching.
    #[error("tile ({}, {}): no valid result at {}", tile.0, tile.1, path.display())]
    MissingResult {
        /// The tile.
        tile: (i64, i64),
        /// Where it was looked for.
        path: PathBuf,
    },
    /// A bad argument.
    #[error("{name}: {why}")]
    Parameter {
        /// The argument.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// A tile's estimated working set exceeds the memory limit.
    #[error("--max-memory {limit} B: a tile of {tile:.2} m with a halo of {halo:.2} m reads ~{points:.0} points and needs ~{need:.0} B; use a smaller --tile")]
    MaxMemory {
        /// The limit \[B\].
        limit: u64,
        /// Tile side \[m\].
        tile: f64,
        /// Halo \[m\].
        halo: f64,
        /// Estimated points of the read box.
        points: f64,
        /// Estimated bytes.
        need: f64,
    },
}
