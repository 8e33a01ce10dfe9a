//! Tiled runs over a COPC file read by its octree (docs/METHOD.md "Tiles", "COPC"): instead
//! of spilling the points into tile files (pass 3 of [`crate::stream`]), each tile decodes
//! only the octree nodes whose points reach its read box, and keeps the points inside it.
//!
//! 1. Passes 1–2 ([`copc_context`]) are those of [`crate::stream_context`] over the whole
//!    file, node by node in file order ([`gtd_io::CopcStream`]): the frame sample needs every
//!    point (its cube centroids are sums of all points, a coarse level alone would give
//!    another frame), so no level is skipped, and the context equals the plain LAZ reader's.
//!    Pass 2 also measures, per node, the terrain-frame x-y bounds of its points: the
//!    [`CopcIndex`].
//! 2. Each tile ([`read_copc_tile`]): the nodes whose measured lattice box meets the tile's
//!    read box, every level, in file order, each decoded on its own; its points in the box
//!    kept. The measured bounds are tighter than the octree cubes turned through the frame's
//!    rotation, and right even for a file whose points stray outside their node's cube.
//!
//! The tile's points are the points of the file inside its box, in file order: exactly what
//! the spill file of the same tile holds when the file is read as plain LAZ, so the tiled
//! result is byte-identical to the spilled run's. Memory of a tile's read: the decoded points of
//! the nodes it touches (and of the previous tile's, kept by [`CopcTileReader`] so that
//! neighbouring tiles decode their shared nodes once), plus one node's compressed chunk at a
//! time.

use glam::DVec3;
use gtd_io::{CopcFile, CopcStream};
use gtd_pipeline::{MapContext, Pipeline, Tile, TilePlan, TileResult};

use crate::stream::{context_passes, run_points};
use crate::TilesError;

/// Where each node's points lie on the map's lattice, x-y: per node (as
/// [`CopcFile::nodes`]), the inclusive lattice box of its points, `None` for a node without
/// finite points.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CopcIndex {
    boxes: Vec<Option<([i64; 2], [i64; 2])>>,
}

impl CopcIndex {
    /// The nodes (indices, ascending = file order) whose points reach the lattice box
    /// `[lo, hi]` (x-y).
    pub fn nodes_meeting(&self, lo: [i64; 3], hi: [i64; 3]) -> Vec<usize> {
        self.boxes
            .iter()
            .enumerate()
            .filter_map(|(i, b)| {
                let (a, z) = (*b)?;
                let meets = a[0] <= hi[0] && z[0] >= lo[0] && a[1] <= hi[1] && z[1] >= lo[1];
                meets.then_some(i)
            })
            .collect()
    }

    /// Nodes indexed.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// Whether the file has no node.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }
}

/// What one tile's read cost.
#[derive(Debug, Clone, PartialEq)]
pub struct TileRead {
    /// The points of the file inside the tile's read box, in file order.
    pub points: Vec<DVec3>,
    /// Nodes decoded.
    pub nodes: usize,
    /// Points decoded for this read (all of those nodes' points, less the nodes a
    /// [`CopcTileReader`] kept from the previous tile).
    pub decoded: u64,
}

/// The map context (as [`crate::stream_context`] gives it for the same file read as plain
/// LAZ), the digest of its points, and the node index.
///
/// # Errors
/// The reader's; the frame stages' ([`TilesError::Pipeline`]).
pub fn copc_context(
    pipeline: &Pipeline,
    stream: &mut CopcStream,
) -> Result<(MapContext, [u8; 16], CopcIndex), TilesError> {
    let mut bounds: Vec<Option<(DVec3, DVec3)>> = vec![None; stream.file().nodes().len()];
    let (ctx, digest) = context_passes(pipeline, stream, &mut |s, frame, chunk| {
        let Some(b) = s.current_node().and_then(|i| bounds.get_mut(i)) else {
            return;
        };
        for &p in chunk {
            let t = frame.to_terrain(p);
            *b = Some(b.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))));
        }
    })?;
    // The lattice index is monotone in each coordinate: the box of the bounds' cells holds
    // every point's cell.
    let boxes = bounds
        .into_iter()
        .map(|b| {
            b.map(|(lo, hi)| {
                let (a, z) = (ctx.lattice_of(lo), ctx.lattice_of(hi));
                ([a[0], a[1]], [z[0], z[1]])
            })
        })
        .collect();
    Ok((ctx, digest, CopcIndex { boxes }))
}

/// Reads the points of `tile`'s read box: the nodes of `index` that meet it, in file order,
/// each decoded and filtered to the box (no cache: see [`CopcTileReader`]).
///
/// # Errors
/// The reader's ([`TilesError::Read`]).
pub fn read_copc_tile(
    ctx: &MapContext,
    plan: &TilePlan,
    file: &mut CopcFile,
    index: &CopcIndex,
    tile: Tile,
) -> Result<TileRead, TilesError> {
    CopcTileReader::default().read(ctx, plan, file, index, tile)
}

/// Reads tiles one after the other, keeping the decoded points of the nodes the previous tile
/// touched: neighbouring tiles (the plan's row order) share most of their nodes (the halo, and
/// the coarse levels every tile meets), which are then decoded once. Memory: the decoded
/// points of the nodes of two tiles.
#[derive(Debug, Default)]
pub struct CopcTileReader {
    kept: std::collections::HashMap<usize, Vec<DVec3>>,
}

impl CopcTileReader {
    /// The points of `tile`'s read box, as [`read_copc_tile`]; [`TileRead::decoded`] counts
    /// the points decoded for this tile (nodes kept from the previous tile cost none).
    ///
    /// # Errors
    /// The reader's ([`TilesError::Read`]).
    pub fn read(
        &mut self,
        ctx: &MapContext,
        plan: &TilePlan,
        file: &mut CopcFile,
        index: &CopcIndex,
        tile: Tile,
    ) -> Result<TileRead, TilesError> {
        let (lo, hi) = plan.read_box(tile);
        let nodes = index.nodes_meeting(lo, hi);
        let before = file.decoded_points();
        let mut kept = std::collections::HashMap::with_capacity(nodes.len());
        let mut points = Vec::new();
        for &i in &nodes {
            let node_points = match self.kept.remove(&i) {
                Some(p) => p,
                None => {
                    let mut p = Vec::new();
                    file.read_node(i, &mut p)?;
                    p
                }
            };
            points.extend(node_points.iter().copied().filter(|&p| {
                let g = ctx.lattice_of(ctx.frame.to_terrain(p));
                g[0] >= lo[0] && g[0] <= hi[0] && g[1] >= lo[1] && g[1] <= hi[1]
            }));
            kept.insert(i, node_points);
        }
        self.kept = kept;
        Ok(TileRead {
            points,
            nodes: nodes.len(),
            decoded: file.decoded_points() - before,
        })
    }
}

/// Runs every tile of `plan` from the COPC file (each tile's nodes only, no spill files) and
/// returns their results in plan order: `gtd detect COPC.laz --tile`.
///
/// # Errors
/// Those of [`read_copc_tile`] and [`run_points`].
pub fn run_copc_tiles(
    pipeline: &Pipeline,
    ctx: &MapContext,
    plan: &TilePlan,
    file: &mut CopcFile,
    index: &CopcIndex,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<TileResult>, TilesError> {
    let mut results = Vec::with_capacity(plan.tiles.len());
    let mut reader = CopcTileReader::default();
    for (i, &t) in plan.tiles.iter().enumerate() {
        progress(i + 1, plan.tiles.len());
        let read = reader.read(ctx, plan, file, index, t)?;
        if let Some(r) = run_points(pipeline, ctx, plan, t, &read.points)? {
            results.push(r);
        }
    }
    Ok(results)
}
