//! COPC (Cloud Optimized Point Cloud, <https://copc.io>, spec 1.0) read by its octree, on top
//! of the `laz` decompressor (the `copc-rs` crate was checked and not used: it pins `las` 0.9
//! and `laz` 0.9, a third copy of each, and reads the hierarchy without bounds checks).
//!
//! A COPC file is a LAZ 1.4 file (point formats 6–8, variable-size LAZ chunks) whose first VLR
//! is the COPC info (user `copc`, record 1: the octree's root cube and the root hierarchy
//! page), and whose hierarchy EVLR (user `copc`, record 1000) lists, page by page, every
//! octree node: its key (level, x, y, z), and the file offset, byte size and point count of
//! the one LAZ chunk that holds its points. The full-resolution cloud is the union of the
//! nodes of every level.
//!
//! [`CopcFile`] parses the header and the hierarchy and decodes any single node
//! ([`CopcFile::read_node`]): its chunk's bytes are read at their offset and decompressed on
//! their own (the x y z layers only), so reading a part of the map costs the nodes it touches (memory: one node's
//! compressed bytes and one batch of [`crate::LAS_BATCH_POINTS`] records), not the file.
//! [`CopcStream`] is the whole cloud as a [`crate::PointSource`], node by node in file order
//! (the order a plain LAZ reader decodes the same file in), and says which node each chunk
//! came from, so a tiled run can index the nodes by where their points lie.
//!
//! Hostile files: the LAS header is checked as for LAS / LAZ ([`crate::LasStream`]); then
//! the info VLR's size and cube, every hierarchy page's offset and size against the file
//! (pages read entry by entry, each page once, their total size at most the file's), every
//! node's key, offset and byte size against the point data, chunks that overlap, duplicate
//! keys, and the nodes' point total against the header's count (which the read limits
//! bound), all before a point is decoded. Errors are [`IoError::Copc`], naming the field and
//! its byte offset, with the file's path.

use std::collections::HashSet;
use std::io::{Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::las::{
    check_header_in, fetch_8, find_laszip_vlr, las_err, open_with_prefix, LAS_HEADER_MAX,
    VLR_HEADER_BYTES,
};
use crate::{IoError, ReadLimits, WithPath, LAS_BATCH_BYTES, LAS_BATCH_POINTS};

/// Bytes of the COPC info VLR's payload.
pub const COPC_INFO_BYTES: u64 = 160;
/// Bytes of one hierarchy entry (key 4 × i32, offset u64, byte size i32, point count i32).
pub const COPC_ENTRY_BYTES: u64 = 32;
/// Deepest octree level accepted (node indices must fit an i32 at that level).
pub const COPC_MAX_LEVEL: i32 = 30;

fn copc_err(field: impl Into<String>, offset: u64, message: impl Into<String>) -> IoError {
    IoError::Copc {
        field: field.into(),
        offset,
        message: message.into(),
    }
}

/// The key of an octree node: its level (0 = the root cube) and its cell `(x, y, z)` among
/// the `2^level` cells per axis of that level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VoxelKey {
    /// Octree level.
    pub level: i32,
    /// Cell along x.
    pub x: i32,
    /// Cell along y.
    pub y: i32,
    /// Cell along z.
    pub z: i32,
}

/// One octree node that holds points: one LAZ chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CopcNode {
    /// The node's key.
    pub key: VoxelKey,
    /// File offset of its LAZ chunk.
    pub offset: u64,
    /// Bytes of the chunk.
    pub byte_size: u64,
    /// Points of the node.
    pub point_count: u64,
}

/// The COPC info VLR: the octree's root cube.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CopcInfo {
    /// Centre of the root cube.
    pub center: DVec3,
    /// Half the root cube's side.
    pub halfsize: f64,
    /// Point spacing at the root level.
    pub spacing: f64,
    /// File offset of the root hierarchy page.
    pub root_hier_offset: u64,
    /// Bytes of the root hierarchy page.
    pub root_hier_size: u64,
}

impl CopcInfo {
    /// The cube of node `key`: `(min, max)`, input frame.
    pub fn bounds(&self, key: VoxelKey) -> (DVec3, DVec3) {
        let side = 2.0 * self.halfsize / f64::from(key.level.clamp(0, COPC_MAX_LEVEL)).exp2();
        let min = self.center - DVec3::splat(self.halfsize)
            + DVec3::new(f64::from(key.x), f64::from(key.y), f64::from(key.z)) * side;
        (min, min + DVec3::splat(side))
    }
}

/// Whether `path` is a COPC file: a LAS 1.4 header whose first VLR is the COPC info (user
/// `copc`, record 1). Reads the first 429 bytes only; `false` for anything but a regular
/// file (not opened: a FIFO would block), which the readers then refuse.
///
/// # Errors
/// I/O errors, naming the file.
pub fn is_copc(path: &Path) -> Result<bool, IoError> {
    if !std::fs::metadata(path).with_path(path)?.is_file() {
        return Ok(false);
    }
    let mut prefix = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| {
            f.take(LAS_HEADER_MAX + VLR_HEADER_BYTES)
                .read_to_end(&mut prefix)
        })
        .with_path(path)?;
    Ok(copc_vlr_at(&prefix).is_some())
}

/// The offset of the COPC info payload when `prefix` (the file's first bytes) is a LAS 1.4
/// header followed by the COPC info VLR.
fn copc_vlr_at(prefix: &[u8]) -> Option<u64> {
    if !prefix.starts_with(b"LASF") || prefix.get(24..26) != Some(&[1, 4]) {
        return None;
    }
    let header_size = u64::from(u16::from_le_bytes([*prefix.get(94)?, *prefix.get(95)?]));
    let at = usize::try_from(header_size).ok()?;
    let vlr = prefix.get(at..at + VLR_HEADER_BYTES as usize)?;
    let user = &vlr[2..18];
    let record = u16::from_le_bytes([vlr[18], vlr[19]]);
    let user_ok = user.starts_with(b"copc") && user[4..].iter().all(|&b| b == 0);
    (user_ok && record == 1).then_some(header_size + VLR_HEADER_BYTES)
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

fn le_f64(b: &[u8], at: usize) -> f64 {
    f64::from_bits(le_u64(b, at))
}

fn le_i32(b: &[u8], at: usize) -> i32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    i32::from_le_bytes(a)
}

/// A COPC file opened for reading by node: header, info and hierarchy parsed and checked.
pub struct CopcFile {
    path: PathBuf,
    file: std::fs::File,
    info: CopcInfo,
    nodes: Vec<CopcNode>,
    declared: u64,
    record_len: usize,
    scale: [f64; 3],
    offset: [f64; 3],
    laz: laz::LazVlr,
    decoded: u64,
}

impl std::fmt::Debug for CopcFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CopcFile")
            .field("path", &self.path)
            .field("info", &self.info)
            .field("nodes", &self.nodes.len())
            .field("declared", &self.declared)
            .finish_non_exhaustive()
    }
}

impl CopcFile {
    /// Opens `path` and checks its LAS header (against `limits`), COPC info and hierarchy.
    ///
    /// # Errors
    /// [`IoError::OverBudget`], [`IoError::Las`] for the LAS header and LASzip VLR,
    /// [`IoError::Copc`] for the COPC structures; naming the file.
    pub fn open(path: &Path, limits: &ReadLimits) -> Result<Self, IoError> {
        Self::open_inner(path, limits).with_path(path)
    }

    fn open_inner(path: &Path, limits: &ReadLimits) -> Result<Self, IoError> {
        let (mut file, len, prefix) = open_with_prefix(path, LAS_HEADER_MAX + VLR_HEADER_BYTES)?;
        let fetch = |at: u64| fetch_8(path, at);
        let (raw, declared) = check_header_in(&prefix, len, &fetch, limits)?;
        let info_at = copc_vlr_at(&prefix).ok_or_else(|| {
            copc_err(
                "info VLR",
                u64::from(raw.header_size),
                "not a COPC file: the first VLR after a LAS 1.4 header is not user `copc`, record 1",
            )
        })?;
        let vlr_len = u64::from(u16::from_le_bytes([
            prefix[info_at as usize - 34],
            prefix[info_at as usize - 33],
        ]));
        if vlr_len < COPC_INFO_BYTES {
            return Err(copc_err(
                "info VLR",
                info_at,
                format!("{vlr_len} bytes, the COPC info needs {COPC_INFO_BYTES}"),
            ));
        }
        let data_start = u64::from(raw.offset_to_point_data);
        if info_at + COPC_INFO_BYTES > data_start.min(len) {
            return Err(copc_err(
                "info VLR",
                info_at,
                format!("runs past the point data at {data_start} or the file's {len} bytes"),
            ));
        }
        let mut b = [0u8; COPC_INFO_BYTES as usize];
        file.seek(SeekFrom::Start(info_at))?;
        file.read_exact(&mut b)?;
        let info = CopcInfo {
            center: DVec3::new(le_f64(&b, 0), le_f64(&b, 8), le_f64(&b, 16)),
            halfsize: le_f64(&b, 24),
            spacing: le_f64(&b, 32),
            root_hier_offset: le_u64(&b, 40),
            root_hier_size: le_u64(&b, 48),
        };
        if !(info.center.is_finite() && info.halfsize.is_finite() && info.halfsize > 0.0) {
            return Err(copc_err(
                "info VLR (center, halfsize)",
                info_at,
                format!(
                    "the root cube must be finite with a positive half size, got {} ± {}",
                    info.center, info.halfsize
                ),
            ));
        }
        if raw.point_data_record_format & 0x80 == 0 {
            return Err(copc_err(
                "point data record format",
                104,
                "a COPC file's points are LAZ-compressed",
            ));
        }
        let laz = find_laszip_vlr(&mut file, &raw, data_start)?;
        if !laz.uses_variable_size_chunks() {
            return Err(copc_err(
                "LASzip VLR",
                u64::from(raw.header_size),
                "COPC needs variable-size LAZ chunks (one per octree node)",
            ));
        }
        let record_len = usize::try_from(laz.items_size()).unwrap_or(usize::MAX);
        if !(12..=usize::from(u16::MAX)).contains(&record_len) {
            return Err(las_err(format!(
                "point record of {record_len} bytes (x, y, z need 12, at most 65535)"
            )));
        }
        // Point data: after the 8-byte chunk table offset, up to the first EVLR.
        let data_end = raw
            .evlr
            .filter(|e| e.number_of_evlrs > 0 && e.start_of_first_evlr > 0)
            .map_or(len, |e| e.start_of_first_evlr.min(len));
        let nodes = read_hierarchy(&mut file, len, &info, data_start + 8, data_end, declared)?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            info,
            nodes,
            declared,
            record_len,
            scale: [raw.x_scale_factor, raw.y_scale_factor, raw.z_scale_factor],
            offset: [raw.x_offset, raw.y_offset, raw.z_offset],
            laz,
            decoded: 0,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The COPC info (root cube).
    pub fn info(&self) -> &CopcInfo {
        &self.info
    }

    /// The nodes that hold points, in file order (by chunk offset).
    pub fn nodes(&self) -> &[CopcNode] {
        &self.nodes
    }

    /// Points the header declares (the sum over the nodes).
    pub fn declared_points(&self) -> u64 {
        self.declared
    }

    /// Points decoded so far by [`CopcFile::read_node`] (a measure of a read's cost).
    pub fn decoded_points(&self) -> u64 {
        self.decoded
    }

    /// Indices (into [`CopcFile::nodes`], ascending = file order) of the nodes whose cube
    /// meets the closed box `[min, max]` (input frame), every level.
    pub fn nodes_intersecting(&self, min: DVec3, max: DVec3) -> Vec<usize> {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| {
                let (lo, hi) = self.info.bounds(n.key);
                lo.cmple(max).all() && hi.cmpge(min).all()
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// The finite points of node `index`, in chunk order, appended to `out`, through `f` in
    /// batches (memory: the chunk's bytes and one batch). Returns the number of non-finite
    /// points dropped.
    ///
    /// # Errors
    /// [`IoError::InvalidArgument`] for an index out of range; [`IoError::Copc`] for a chunk
    /// that does not decode to its point count; naming the file.
    pub fn read_node(&mut self, index: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError> {
        let mut dropped = 0;
        let mut reader = self.node_reader(index).with_path(&self.path)?;
        while let Some(n) = reader.next_batch(out).with_path(&self.path)? {
            dropped += n;
        }
        self.decoded += reader.done;
        Ok(dropped)
    }

    fn node_reader(&mut self, index: usize) -> Result<NodeReader, IoError> {
        let node = *self.nodes.get(index).ok_or_else(|| {
            IoError::invalid(
                "node",
                format!("index {index} of {} nodes", self.nodes.len()),
            )
        })?;
        NodeReader::new(self, node)
    }
}

/// One node's chunk being decoded.
struct NodeReader {
    node: CopcNode,
    decoder: Box<laz::LasZipDecompressor<'static, Cursor<Vec<u8>>>>,
    record_len: usize,
    scale: [f64; 3],
    offset: [f64; 3],
    done: u64,
    buf: Vec<u8>,
}

impl NodeReader {
    fn new(file: &mut CopcFile, node: CopcNode) -> Result<Self, IoError> {
        let field = || format!("node {:?}", node.key);
        let chunk = usize::try_from(node.byte_size)
            .map_err(|_| copc_err(field(), node.offset, "chunk larger than memory"))?;
        // The chunk on its own, as the `laz` decompressor reads a point stream: the offset
        // of the chunk table, the chunk, a one-entry chunk table.
        let mut bytes = Vec::with_capacity(chunk + 64);
        bytes.extend_from_slice(&(8 + node.byte_size).to_le_bytes());
        bytes.resize(8 + chunk, 0);
        file.file.seek(SeekFrom::Start(node.offset))?;
        file.file
            .read_exact(&mut bytes[8..])
            .map_err(|e| copc_err(field(), node.offset, format!("chunk: {e}")))?;
        // The layer sizes the chunk declares must fit in it (`laz` sizes buffers by them).
        let chunk_bytes = |at: u64| {
            let a = usize::try_from(at).ok()?;
            bytes
                .get(a..a.checked_add(8)?)
                .and_then(|b| <[u8; 8]>::try_from(b).ok())
        };
        let end = 8 + node.byte_size;
        if let Some(o) = crate::las::oversized_layered_chunk(3, &file.laz, 8, end, &chunk_bytes) {
            return Err(copc_err(
                field(),
                node.offset,
                format!(
                    "chunk: its layers declare {} bytes, the node's chunk has {} for them",
                    o.declared, o.room
                ),
            ));
        }
        let mut table = laz::laszip::ChunkTable::with_capacity(1);
        table.push(laz::laszip::ChunkTableEntry {
            point_count: node.point_count,
            byte_count: node.byte_size,
        });
        table
            .write_to(&mut bytes, &file.laz)
            .map_err(|e| copc_err(field(), node.offset, format!("chunk table: {e}")))?;
        // Only the layers x y z need (point formats 6–10 are layered: the other fields'
        // layers are skipped, not decoded; their bytes in the records are left unset).
        let xyz = laz::DecompressionSelection::xy_returns_channel().decompress_z();
        let decoder = crate::las::guarded("COPC node", || {
            laz::LasZipDecompressor::selective(Cursor::new(bytes), file.laz.clone(), xyz)
                .map_err(|e| copc_err(field(), node.offset, format!("LAZ chunk: {e}")))
        })?;
        Ok(Self {
            node,
            decoder: Box::new(decoder),
            record_len: file.record_len,
            scale: file.scale,
            offset: file.offset,
            done: 0,
            buf: Vec::new(),
        })
    }

    /// Decodes the next batch, appends its finite points to `out`; the number of non-finite
    /// ones dropped, `None` at the end of the node.
    fn next_batch(&mut self, out: &mut Vec<DVec3>) -> Result<Option<usize>, IoError> {
        self.next_batch_max(usize::MAX, out)
    }

    fn next_batch_max(
        &mut self,
        max: usize,
        out: &mut Vec<DVec3>,
    ) -> Result<Option<usize>, IoError> {
        if self.done >= self.node.point_count {
            return Ok(None);
        }
        let per_batch = (LAS_BATCH_BYTES / self.record_len as u64).clamp(1, LAS_BATCH_POINTS);
        let want = (self.node.point_count - self.done)
            .min(per_batch)
            .min(max.max(1) as u64) as usize;
        self.buf.resize(want * self.record_len, 0);
        let (key, at, done) = (self.node.key, self.node.offset, self.done);
        let (decoder, buf, declared) = (&mut self.decoder, &mut self.buf, self.node.point_count);
        crate::las::guarded(&format!("COPC node {key:?}"), || {
            decoder.decompress_many(buf).map_err(|e| {
                copc_err(
                    format!("node {key:?}"),
                    at,
                    format!("point {done} of the {declared} the hierarchy declares: {e}"),
                )
            })
        })?;
        self.done += want as u64;
        let mut dropped = 0;
        for rec in self.buf.chunks_exact(self.record_len) {
            let c = |a: usize| {
                let mut b = [0u8; 4];
                b.copy_from_slice(&rec[4 * a..4 * a + 4]);
                // The `las` crate's transform: scale · n + offset.
                self.scale[a] * f64::from(i32::from_le_bytes(b)) + self.offset[a]
            };
            let v = DVec3::new(c(0), c(1), c(2));
            if v.is_finite() {
                out.push(v);
            } else {
                dropped += 1;
            }
        }
        Ok(Some(dropped))
    }
}

/// Reads every hierarchy page from the root, entry by entry; returns the nodes holding
/// points, sorted by offset, checked (see the module doc).
fn read_hierarchy(
    file: &mut std::fs::File,
    len: u64,
    info: &CopcInfo,
    chunks_start: u64,
    chunks_end: u64,
    declared: u64,
) -> Result<Vec<CopcNode>, IoError> {
    let page_ok = |offset: u64, size: u64| {
        size % COPC_ENTRY_BYTES == 0 && offset.checked_add(size).is_some_and(|e| e <= len)
    };
    if !page_ok(info.root_hier_offset, info.root_hier_size) {
        return Err(copc_err(
            "root hierarchy page",
            info.root_hier_offset,
            format!(
                "{} bytes (a multiple of {COPC_ENTRY_BYTES}) do not fit in the file's {len} bytes",
                info.root_hier_size
            ),
        ));
    }
    let mut pages = vec![(info.root_hier_offset, info.root_hier_size)];
    let mut seen: HashSet<u64> = HashSet::from([info.root_hier_offset]);
    let mut page_bytes = info.root_hier_size;
    let mut nodes: Vec<CopcNode> = Vec::new();
    let mut total = 0u64;
    while let Some((page_at, page_size)) = pages.pop() {
        file.seek(SeekFrom::Start(page_at))?;
        let mut reader = std::io::BufReader::with_capacity(1 << 16, &mut *file);
        for i in 0..page_size / COPC_ENTRY_BYTES {
            let at = page_at + i * COPC_ENTRY_BYTES;
            let mut e = [0u8; COPC_ENTRY_BYTES as usize];
            reader
                .read_exact(&mut e)
                .map_err(|err| copc_err("hierarchy entry", at, err.to_string()))?;
            let key = VoxelKey {
                level: le_i32(&e, 0),
                x: le_i32(&e, 4),
                y: le_i32(&e, 8),
                z: le_i32(&e, 12),
            };
            let offset = le_u64(&e, 16);
            let byte_size = le_i32(&e, 24);
            let count = le_i32(&e, 28);
            let field = format!(
                "hierarchy entry (level {} x {} y {} z {})",
                key.level, key.x, key.y, key.z
            );
            let cells = if (0..=COPC_MAX_LEVEL).contains(&key.level) {
                1i64 << key.level
            } else {
                0
            };
            let in_level = |v: i32| (0..cells).contains(&i64::from(v));
            if !(in_level(key.x) && in_level(key.y) && in_level(key.z)) {
                return Err(copc_err(
                    field,
                    at,
                    format!("not a node of an octree of at most {COPC_MAX_LEVEL} levels"),
                ));
            }
            match count {
                -1 => {
                    let size = u64::try_from(byte_size).unwrap_or(u64::MAX);
                    if !page_ok(offset, size) {
                        return Err(copc_err(
                            field,
                            at,
                            format!(
                                "child page of {byte_size} bytes at {offset}: not a whole \
                                 number of entries inside the file's {len} bytes"
                            ),
                        ));
                    }
                    if !seen.insert(offset) {
                        return Err(copc_err(
                            field,
                            at,
                            format!("child page at {offset} is listed twice"),
                        ));
                    }
                    page_bytes = page_bytes.saturating_add(size);
                    if page_bytes > len {
                        return Err(copc_err(
                            field,
                            at,
                            format!("hierarchy pages total more than the file's {len} bytes"),
                        ));
                    }
                    pages.push((offset, size));
                }
                0 => {}
                c if c < -1 => {
                    return Err(copc_err(field, at, format!("point count {c}")));
                }
                c => {
                    let size = u64::try_from(byte_size).unwrap_or(0);
                    let end = offset.checked_add(size);
                    if size == 0 || offset < chunks_start || !end.is_some_and(|e| e <= chunks_end) {
                        return Err(copc_err(
                            field,
                            at,
                            format!(
                                "chunk of {byte_size} bytes at {offset} is not inside the point \
                                 data [{chunks_start}, {chunks_end})"
                            ),
                        ));
                    }
                    total = total.saturating_add(c as u64);
                    if total > declared {
                        return Err(copc_err(
                            field,
                            at,
                            format!(
                                "the nodes hold more points than the {declared} the header \
                                 declares"
                            ),
                        ));
                    }
                    nodes.push(CopcNode {
                        key,
                        offset,
                        byte_size: size,
                        point_count: c as u64,
                    });
                }
            }
        }
    }
    if total != declared {
        return Err(copc_err(
            "hierarchy",
            info.root_hier_offset,
            format!("the nodes hold {total} points, the header declares {declared}"),
        ));
    }
    let mut keys: Vec<VoxelKey> = nodes.iter().map(|n| n.key).collect();
    keys.sort_unstable();
    if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
        return Err(copc_err(
            format!("hierarchy entry {:?}", w[0]),
            info.root_hier_offset,
            "the node is listed twice",
        ));
    }
    nodes.sort_by_key(|n| n.offset);
    if let Some(w) = nodes
        .windows(2)
        .find(|w| w[0].offset + w[0].byte_size > w[1].offset)
    {
        return Err(copc_err(
            format!("hierarchy entry {:?}", w[1].key),
            w[1].offset,
            format!("its chunk overlaps the chunk of node {:?}", w[0].key),
        ));
    }
    Ok(nodes)
}

/// A COPC file as a [`crate::PointSource`]: every node in file order, each chunk from one
/// node only ([`CopcStream::current_node`]), the points a plain LAZ reader gives for the
/// same file, in the same order.
#[derive(Debug)]
pub struct CopcStream {
    file: CopcFile,
    next: usize,
    current: Option<(usize, NodeReaderBox)>,
    last: Option<usize>,
    dropped: usize,
}

/// [`NodeReader`] behind a box, with a `Debug` that names the node only.
struct NodeReaderBox(Box<NodeReader>);

impl std::fmt::Debug for NodeReaderBox {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NodeReader({:?})", self.0.node.key)
    }
}

impl CopcStream {
    /// Opens `path` as [`CopcFile::open`] does.
    ///
    /// # Errors
    /// Those of [`CopcFile::open`].
    pub fn open(path: &Path, limits: &ReadLimits) -> Result<Self, IoError> {
        Ok(Self::new(CopcFile::open(path, limits)?))
    }

    /// Streams an opened file from its first node.
    pub fn new(file: CopcFile) -> Self {
        Self {
            file,
            next: 0,
            current: None,
            last: None,
            dropped: 0,
        }
    }

    /// The node (index into [`CopcFile::nodes`]) the last non-empty chunk came from.
    pub fn current_node(&self) -> Option<usize> {
        self.last
    }

    /// The file, e.g. to read single nodes after the passes.
    pub fn file_mut(&mut self) -> &mut CopcFile {
        &mut self.file
    }

    /// The file.
    pub fn file(&self) -> &CopcFile {
        &self.file
    }

    fn fill(&mut self, max: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError> {
        loop {
            if self.current.is_none() {
                if self.next >= self.file.nodes.len() {
                    return Ok(0);
                }
                let r = self.file.node_reader(self.next)?;
                self.current = Some((self.next, NodeReaderBox(Box::new(r))));
                self.next += 1;
            }
            let Some((index, reader)) = self.current.as_mut() else {
                continue;
            };
            let before = out.len();
            match reader.0.next_batch_max(max, out)? {
                Some(dropped) => {
                    self.dropped += dropped;
                    let added = out.len() - before;
                    if added > 0 {
                        self.last = Some(*index);
                        return Ok(added);
                    }
                }
                None => {
                    self.file.decoded += reader.0.done;
                    self.current = None;
                }
            }
        }
    }
}

impl crate::PointSource for CopcStream {
    fn declared_points(&self) -> Option<u64> {
        Some(self.file.declared)
    }

    fn read_chunk(&mut self, max: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError> {
        let path = self.file.path.clone();
        self.fill(max, out).with_path(&path)
    }

    fn rewind(&mut self) -> Result<(), IoError> {
        self.next = 0;
        self.current = None;
        self.last = None;
        self.dropped = 0;
        Ok(())
    }

    fn dropped_non_finite(&self) -> usize {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::PointSource;
    use gtd_test_support::copc::{write_copc, CopcWritten};
    use gtd_test_support::SplitMix64;
    use proptest::prelude::*;

    fn field(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                let (x, y) = (rng.range(0.0, 8.0), rng.range(-2.0, 2.0));
                [
                    x,
                    y,
                    0.1 * x + 0.05 * (3.0 * y).sin() + rng.range(0.0, 0.01),
                ]
            })
            .collect()
    }

    fn temp(name: &str, bytes: &[u8]) -> PathBuf {
        let p =
            std::env::temp_dir().join(format!("gtd-copc-{}-{name}.copc.laz", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn all_points(path: &Path) -> (Vec<DVec3>, Vec<Option<usize>>) {
        let mut s = CopcStream::open(path, &ReadLimits::default()).unwrap();
        let (mut points, mut nodes) = (Vec::new(), Vec::new());
        let mut chunk = Vec::new();
        while s.read_chunk(500, &mut chunk).unwrap() > 0 {
            nodes.extend(std::iter::repeat(s.current_node()).take(chunk.len()));
            points.append(&mut chunk);
        }
        (points, nodes)
    }

    fn written(n: usize, sub_pages: bool) -> CopcWritten {
        write_copc(&field(n, 3), 0.001, 400, sub_pages).unwrap()
    }

    #[test]
    fn the_stream_is_the_plain_laz_read_in_file_order() {
        for sub_pages in [false, true] {
            let w = written(6000, sub_pages);
            assert!(w.nodes > 8, "{} nodes", w.nodes);
            let path = temp(&format!("stream-{sub_pages}"), &w.bytes);
            assert!(is_copc(&path).unwrap());
            let (points, nodes) = all_points(&path);
            let expected: Vec<DVec3> = w.points.iter().map(|p| DVec3::from_array(*p)).collect();
            assert_eq!(points, expected);
            // The plain LAZ readers (the `las` crate and the chunked one) agree.
            let whole = crate::read_las_file(&path).unwrap().points;
            assert_eq!(whole, expected);
            let mut plain = crate::LasStream::open(&path, &ReadLimits::default()).unwrap();
            let mut streamed = Vec::new();
            while plain.read_chunk(777, &mut streamed).unwrap() > 0 {}
            assert_eq!(streamed, expected);
            // Each chunk from one node, nodes in file order, each point inside its node's cube.
            let f = CopcFile::open(&path, &ReadLimits::default()).unwrap();
            assert!(nodes.windows(2).all(|w| w[0] <= w[1]));
            for (p, n) in points.iter().zip(&nodes) {
                let (lo, hi) = f.info().bounds(f.nodes()[n.unwrap()].key);
                assert!(p.cmpge(lo).all() && p.cmple(hi).all(), "{p} in {lo}..{hi}");
            }
            std::fs::remove_file(&path).ok();
        }
    }

    #[test]
    fn a_box_decodes_only_the_nodes_it_meets() {
        let w = written(20_000, true);
        let path = temp("box", &w.bytes);
        let mut f = CopcFile::open(&path, &ReadLimits::default()).unwrap();
        let (min, max) = (DVec3::new(1.0, -0.5, -10.0), DVec3::new(1.5, 0.0, 10.0));
        let chosen = f.nodes_intersecting(min, max);
        let mut got = Vec::new();
        for &i in &chosen {
            f.read_node(i, &mut got).unwrap();
        }
        let decoded = f.decoded_points();
        assert_eq!(decoded, got.len() as u64);
        assert!(
            decoded * 5 < f.declared_points(),
            "{decoded} of {}",
            f.declared_points()
        );
        // Every point of the box is among the selected nodes' points.
        let inside = |p: &DVec3| p.cmpge(min).all() && p.cmple(max).all();
        let mut want: Vec<DVec3> = w
            .points
            .iter()
            .map(|p| DVec3::from_array(*p))
            .filter(inside)
            .collect();
        let mut have: Vec<DVec3> = got.into_iter().filter(inside).collect();
        let key = |p: &DVec3| p.to_array().map(f64::to_bits);
        want.sort_by_key(key);
        have.sort_by_key(key);
        assert!(!want.is_empty());
        assert_eq!(have, want);
        std::fs::remove_file(&path).ok();
    }

    /// Byte offsets inside a written file, for the hostile edits.
    struct Layout {
        info: usize,
        evlr: usize,
        root: usize,
    }

    fn layout(bytes: &[u8]) -> Layout {
        let info = 375 + 54;
        let evlr = le_u64(bytes, 235) as usize;
        let root = le_u64(bytes, info + 40) as usize;
        Layout { info, evlr, root }
    }

    fn open_err(name: &str, bytes: &[u8]) -> String {
        let path = temp(name, bytes);
        let e = CopcFile::open(&path, &ReadLimits::default()).unwrap_err();
        std::fs::remove_file(&path).ok();
        assert_eq!(e.path(), Some(path.as_path()), "{e}");
        e.to_string()
    }

    #[test]
    fn hostile_info_vlrs_are_refused() {
        let w = written(3000, false);
        let l = layout(&w.bytes);
        let mut b = w.bytes.clone();
        b[l.info - 34..l.info - 32].copy_from_slice(&100u16.to_le_bytes());
        assert!(open_err("info-len", &b).contains("info VLR at byte 429: 100 bytes"));
        let mut b = w.bytes.clone();
        b[l.info + 24..l.info + 32].copy_from_slice(&(-1.0f64).to_le_bytes());
        assert!(open_err("info-half", &b).contains("positive half size"));
        let mut b = w.bytes.clone();
        b[l.info + 24..l.info + 32].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(open_err("info-nan", &b).contains("info VLR (center, halfsize)"));
        let mut b = w.bytes.clone();
        b[l.info - 54 + 2..l.info - 54 + 6].copy_from_slice(b"copd");
        assert!(open_err("not-copc", &b).contains("not a COPC file"));
        let not = temp("not-copc2", &b);
        assert!(!is_copc(&not).unwrap());
        std::fs::remove_file(&not).ok();
        assert!(
            !is_copc(&std::env::temp_dir()).unwrap(),
            "a directory is not opened"
        );
    }

    #[test]
    fn hostile_hierarchy_pages_are_refused() {
        let w = written(3000, true);
        let l = layout(&w.bytes);
        let len = w.bytes.len() as u64;
        // Root page past the end of the file, or not whole entries.
        let mut b = w.bytes.clone();
        b[l.info + 40..l.info + 48].copy_from_slice(&(len - 16).to_le_bytes());
        let e = open_err("root-past", &b);
        assert!(
            e.contains(&format!("root hierarchy page at byte {}", len - 16)),
            "{e}"
        );
        let mut b = w.bytes.clone();
        b[l.info + 48..l.info + 56].copy_from_slice(&33u64.to_le_bytes());
        assert!(open_err("root-odd", &b).contains("a multiple of 32"));
        // A child page entry (the root page's last entry) pointing outside, or at the root.
        let root_size = le_u64(&w.bytes, l.info + 48) as usize;
        let last = l.root + root_size - 32;
        assert_eq!(le_i32(&w.bytes, last + 28), -1);
        let mut b = w.bytes.clone();
        b[last + 16..last + 24].copy_from_slice(&(len - 8).to_le_bytes());
        let e = open_err("child-past", &b);
        assert!(
            e.contains(&format!("at byte {last}")) && e.contains("child page"),
            "{e}"
        );
        let mut b = w.bytes.clone();
        b[last + 16..last + 24].copy_from_slice(&(l.root as u64).to_le_bytes());
        b[last + 24..last + 28].copy_from_slice(&(root_size as i32).to_le_bytes());
        assert!(open_err("child-cycle", &b).contains("listed twice"));
        let _ = l.evlr;
    }

    #[test]
    fn hostile_node_entries_are_refused() {
        let w = written(3000, false);
        let l = layout(&w.bytes);
        let first = l.root;
        let edit = |at: usize, v: &[u8]| {
            let mut b = w.bytes.clone();
            b[first + at..first + at + v.len()].copy_from_slice(v);
            b
        };
        let e = open_err("level", &edit(0, &31i32.to_le_bytes()));
        assert!(
            e.contains(&format!("at byte {first}")) && e.contains("not a node"),
            "{e}"
        );
        assert!(open_err("cell", &edit(4, &1i32.to_le_bytes())).contains("not a node"));
        let e = open_err("offset", &edit(16, &10u64.to_le_bytes()));
        assert!(e.contains("is not inside the point data"), "{e}");
        let e = open_err("size", &edit(24, &i32::MAX.to_le_bytes()));
        assert!(e.contains("is not inside the point data"), "{e}");
        let e = open_err("negative", &edit(28, &(-7i32).to_le_bytes()));
        assert!(e.contains("point count -7"), "{e}");
        let e = open_err("count", &edit(28, &i32::MAX.to_le_bytes()));
        assert!(e.contains("more points than the 3000"), "{e}");
        let e = open_err("fewer", &edit(28, &1i32.to_le_bytes()));
        assert!(e.contains("the header declares 3000"), "{e}");
        // A second entry whose chunk starts inside the first's.
        let second = first + 32;
        let mut b = w.bytes.clone();
        let entry: Vec<u8> = b[first..first + 32].to_vec();
        b[second + 16..second + 24].copy_from_slice(&entry[16..24]);
        let e = open_err("overlap", &b);
        assert!(e.contains("overlaps"), "{e}");
        // A duplicate key.
        let mut b = w.bytes.clone();
        b[second..second + 16].copy_from_slice(&entry[..16]);
        assert!(open_err("dup", &b).contains("listed twice"));
    }

    #[test]
    fn hostile_headers_and_page_totals_are_refused() {
        let w = written(3000, false);
        let l = layout(&w.bytes);
        // The point data offset inside the COPC info.
        let mut b = w.bytes.clone();
        b[96..100].copy_from_slice(&((l.info + 100) as u32).to_le_bytes());
        assert!(open_err("info-past", &b).contains("runs past the point data"));
        // Uncompressed points (the file padded so the LAS size check passes).
        let mut b = w.bytes.clone();
        b[104] &= 0x7f;
        b.extend(std::iter::repeat(0u8).take(3000 * 30));
        let e = open_err("plain", &b);
        assert!(e.contains("point data record format at byte 104"), "{e}");
        // Fixed-size LAZ chunks (chunk size at byte 12 of the LASzip VLR's data).
        let laszip = l.info + COPC_INFO_BYTES as usize + VLR_HEADER_BYTES as usize;
        let mut b = w.bytes.clone();
        b[laszip + 12..laszip + 16].copy_from_slice(&50_000u32.to_le_bytes());
        assert!(open_err("fixed", &b).contains("variable-size LAZ chunks"));
        // Child pages at distinct offsets that together exceed the file.
        let len = w.bytes.len();
        let mut b = w.bytes.clone();
        for i in 0..4 {
            let at = l.root + 32 * i;
            let size = ((len - 32 * i) / 32 * 32) as i32;
            b[at + 16..at + 24].copy_from_slice(&((32 * i) as u64).to_le_bytes());
            b[at + 24..at + 28].copy_from_slice(&size.to_le_bytes());
            b[at + 28..at + 32].copy_from_slice(&(-1i32).to_le_bytes());
        }
        assert!(open_err("pages", &b).contains("hierarchy pages total more than"));
    }

    #[test]
    fn a_corrupt_chunk_fails_naming_its_node() {
        let w = written(3000, false);
        let path_bytes = {
            let mut b = w.bytes.clone();
            let l = layout(&b);
            let size = le_i32(&b, l.root + 24) as usize;
            let at = le_u64(&b, l.root + 16) as usize;
            // Claim more points than the chunk holds: the decoder runs off its bytes.
            for v in &mut b[at..at + size.min(64)] {
                *v = 0xff;
            }
            b
        };
        let path = temp("chunk", &path_bytes);
        let mut f = CopcFile::open(&path, &ReadLimits::default()).unwrap();
        let mut out = Vec::new();
        let result = (0..f.nodes().len()).try_for_each(|i| f.read_node(i, &mut out).map(|_| ()));
        std::fs::remove_file(&path).ok();
        // A damaged layered chunk either fails (naming the node) or decodes other values.
        match result {
            Err(e) => assert!(e.to_string().contains("COPC node"), "{e}"),
            Ok(()) => assert_ne!(
                out,
                w.points
                    .iter()
                    .map(|p| DVec3::from_array(*p))
                    .collect::<Vec<_>>()
            ),
        }
        assert!(f.read_node(usize::MAX, &mut out).is_err());
    }

    #[test]
    fn the_header_budget_applies() {
        let w = written(3000, false);
        let path = temp("budget", &w.bytes);
        let e = CopcFile::open(&path, &ReadLimits { max_points: 100 }).unwrap_err();
        std::fs::remove_file(&path).ok();
        assert!(
            matches!(e.root(), IoError::OverBudget { declared: 3000, .. }),
            "{e}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// Any box: the nodes it meets hold every point inside it; the stream is the file's
        /// points in node order whatever the chunk size.
        #[test]
        fn boxes_and_chunks(
            n in 1usize..4000, seed: u64, cap in 1usize..600, sub_pages: bool,
            x in 0.0f64..8.0, y in -2.0f64..2.0, dx in 0.0f64..3.0, dy in 0.0f64..3.0,
            chunk in 1usize..900,
        ) {
            let w = write_copc(&field(n, seed), 0.001, cap, sub_pages).unwrap();
            let path = temp(&format!("prop-{n}-{seed}-{chunk}"), &w.bytes);
            let mut f = CopcFile::open(&path, &ReadLimits::default()).unwrap();
            let (min, max) = (DVec3::new(x, y, -1e9), DVec3::new(x + dx, y + dy, 1e9));
            let mut got = Vec::new();
            for i in f.nodes_intersecting(min, max) {
                f.read_node(i, &mut got).unwrap();
            }
            let inside = |p: &DVec3| p.cmpge(min).all() && p.cmple(max).all();
            let want: Vec<DVec3> = w.points.iter().map(|p| DVec3::from_array(*p)).filter(inside).collect();
            let have: Vec<DVec3> = got.into_iter().filter(inside).collect();
            let mut s = CopcStream::new(f);
            let mut all = Vec::new();
            while s.read_chunk(chunk, &mut all).unwrap() > 0 {}
            std::fs::remove_file(&path).ok();
            // Nodes are read in file order, so the box's points keep the file's order.
            prop_assert_eq!(have, want);
            prop_assert_eq!(all.len(), n);
        }
    }
}
