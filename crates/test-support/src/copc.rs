//! A small COPC writer for the Rust tests (the independent check is against the Python
//! `copclib` writer and `laspy` reader, `cargo xtask copc`): the points quantized to a scale,
//! LAS 1.4 point format 6, an octree built by filling each node up to a capacity before
//! descending (so every non-root node has its parent), one LAZ chunk per node compressed by
//! the `laz` crate, the COPC info VLR, the LASzip VLR and the hierarchy EVLR written by hand
//! after the COPC 1.0 spec. Optionally the hierarchy in sub-pages (one per level-1 node).

use std::collections::BTreeMap;
use std::io::{Cursor, Write};

/// A written COPC file.
#[derive(Debug, Clone)]
pub struct CopcWritten {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// Its points in file order (node by node), as a reader decodes them: integer × scale +
    /// offset.
    pub points: Vec<[f64; 3]>,
    /// The same points as the integers stored.
    pub raw: Vec<[i32; 3]>,
    /// Scale of every axis.
    pub scale: f64,
    /// Offset per axis.
    pub offset: [f64; 3],
    /// Nodes written (each one LAZ chunk).
    pub nodes: usize,
}

/// One hierarchy entry: key (level, x, y, z), offset, byte size, point count (−1: a page).
type Entry = ([i32; 4], u64, i32, i32);

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn vlr_header(user: &str, record: u16, length: u16) -> Vec<u8> {
    let mut h = vec![0u8; 54];
    h[2..2 + user.len()].copy_from_slice(user.as_bytes());
    h[18..20].copy_from_slice(&record.to_le_bytes());
    h[20..22].copy_from_slice(&length.to_le_bytes());
    h
}

/// Writes `points` (any order, finite) as COPC: at most `node_cap` points per node above the
/// deepest level (8), the hierarchy in one page or in sub-pages.
///
/// # Errors
/// A message for an empty cloud or a failure of the LAZ compressor.
pub fn write_copc(
    points: &[[f64; 3]],
    scale: f64,
    node_cap: usize,
    sub_pages: bool,
) -> Result<CopcWritten, String> {
    const MAX_LEVEL: i32 = 8;
    let first = points.first().ok_or("no points")?;
    let (mut lo, mut hi) = (*first, *first);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let offset = lo;
    let raw: Vec<[i32; 3]> = points
        .iter()
        .map(|p| [0, 1, 2].map(|a| ((p[a] - offset[a]) / scale).round() as i32))
        .collect();
    let value = |r: &[i32; 3]| [0, 1, 2].map(|a| scale * f64::from(r[a]) + offset[a]);
    let half = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max) / 2.0 + 2.0 * scale;
    let center = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
    let cube_min = center.map(|c| c - half);
    // Octree: each point in the first node on its path from the root with room.
    let mut nodes: BTreeMap<[i32; 4], Vec<usize>> = BTreeMap::new();
    for (i, r) in raw.iter().enumerate() {
        let v = value(r);
        for level in 0..=MAX_LEVEL {
            let cells = 1i32 << level;
            let side = 2.0 * half / f64::from(cells);
            let c = [0, 1, 2]
                .map(|a| (((v[a] - cube_min[a]) / side).floor() as i32).clamp(0, cells - 1));
            let node = nodes.entry([level, c[0], c[1], c[2]]).or_default();
            if node.len() < node_cap || level == MAX_LEVEL {
                node.push(i);
                break;
            }
        }
    }
    // Point data: one LAZ chunk per node, in key order.
    let vlr = laz::LazVlrBuilder::default()
        .with_point_format(6, 0)
        .map_err(err)?
        .with_variable_chunk_size()
        .build();
    let mut compressor =
        laz::LasZipCompressor::new(Cursor::new(Vec::new()), vlr.clone()).map_err(err)?;
    let mut order = Vec::with_capacity(points.len());
    let mut counts = Vec::new();
    for (key, members) in &nodes {
        let mut records = Vec::with_capacity(members.len() * 30);
        for &i in members {
            let mut rec = [0u8; 30];
            for a in 0..3 {
                rec[4 * a..4 * a + 4].copy_from_slice(&raw[i][a].to_le_bytes());
            }
            rec[14] = 0x11; // return 1 of 1
            records.extend_from_slice(&rec);
            order.push(i);
        }
        compressor.compress_many(&records).map_err(err)?;
        compressor.finish_current_chunk().map_err(err)?;
        counts.push((*key, members.len()));
    }
    compressor.done().map_err(err)?;
    let mut data = compressor.into_inner().into_inner();
    let table = laz::laszip::ChunkTable::read_from(Cursor::new(&data), &vlr).map_err(err)?;
    let mut laz_vlr = Vec::new();
    vlr.write_to(&mut laz_vlr).map_err(err)?;
    let laz_len = u16::try_from(laz_vlr.len()).map_err(err)?;
    let data_start = 375 + 54 + 160 + 54 + u64::from(laz_len);
    // The chunk table offset is relative to the point data in the compressor's buffer.
    let mut rel = [0u8; 8];
    rel.copy_from_slice(&data[..8]);
    let abs = i64::from_le_bytes(rel) + data_start as i64;
    data[..8].copy_from_slice(&abs.to_le_bytes());
    let evlr_start = data_start + data.len() as u64;
    // Hierarchy entries: offsets of the chunks.
    let mut at = data_start + 8;
    let mut entries: Vec<Entry> = Vec::new();
    for ((key, n), chunk) in counts.iter().zip(table.as_ref()) {
        entries.push((*key, at, chunk.byte_count as i32, *n as i32));
        at += chunk.byte_count;
    }
    let entry_bytes = |e: &Entry| {
        let mut b = Vec::with_capacity(32);
        for k in e.0 {
            b.extend_from_slice(&k.to_le_bytes());
        }
        b.extend_from_slice(&e.1.to_le_bytes());
        b.extend_from_slice(&e.2.to_le_bytes());
        b.extend_from_slice(&e.3.to_le_bytes());
        b
    };
    let root_at = evlr_start + 60;
    let mut pages: Vec<u8> = Vec::new();
    let root_size = if sub_pages {
        // Root page: the root node and one page entry per level-1 subtree.
        let mut subtrees: BTreeMap<[i32; 3], Vec<Entry>> = BTreeMap::new();
        let mut root = Vec::new();
        for e in &entries {
            let [level, x, y, z] = e.0;
            if level == 0 {
                root.push(*e);
            } else {
                let s = level - 1;
                subtrees
                    .entry([x >> s, y >> s, z >> s])
                    .or_default()
                    .push(*e);
            }
        }
        let root_size = 32 * (root.len() + subtrees.len()) as u64;
        let mut sub_at = root_at + root_size;
        let mut subs = Vec::new();
        for (k, list) in &subtrees {
            let size = 32 * list.len() as u64;
            root.push(([1, k[0], k[1], k[2]], sub_at, size as i32, -1));
            sub_at += size;
            for e in list {
                subs.extend_from_slice(&entry_bytes(e));
            }
        }
        for e in &root {
            pages.extend_from_slice(&entry_bytes(e));
        }
        pages.extend_from_slice(&subs);
        root_size
    } else {
        for e in &entries {
            pages.extend_from_slice(&entry_bytes(e));
        }
        pages.len() as u64
    };
    finish(
        data_start,
        evlr_start,
        root_at,
        root_size,
        pages,
        data,
        laz_vlr,
        &raw,
        &order,
        lo,
        hi,
        center,
        half,
        scale,
        offset,
        points.len(),
        nodes.len(),
    )
}

#[allow(clippy::too_many_arguments)]
fn finish(
    data_start: u64,
    evlr_start: u64,
    root_at: u64,
    root_size: u64,
    pages: Vec<u8>,
    data: Vec<u8>,
    laz_vlr: Vec<u8>,
    raw: &[[i32; 3]],
    order: &[usize],
    lo: [f64; 3],
    hi: [f64; 3],
    center: [f64; 3],
    half: f64,
    scale: f64,
    offset: [f64; 3],
    n: usize,
    nodes: usize,
) -> Result<CopcWritten, String> {
    // Header bounds of the stored (quantized) values.
    let (mut lo, mut hi) = (lo, hi);
    for r in raw {
        for a in 0..3 {
            let v = scale * f64::from(r[a]) + offset[a];
            lo[a] = lo[a].min(v);
            hi[a] = hi[a].max(v);
        }
    }
    let mut header = las::raw::Header {
        version: las::Version::new(1, 4),
        header_size: 375,
        global_encoding: 0x10,
        offset_to_point_data: u32::try_from(data_start).map_err(err)?,
        number_of_variable_length_records: 2,
        point_data_record_format: 6 | 0x80,
        point_data_record_length: 30,
        x_scale_factor: scale,
        y_scale_factor: scale,
        z_scale_factor: scale,
        x_offset: offset[0],
        y_offset: offset[1],
        z_offset: offset[2],
        min_x: lo[0],
        max_x: hi[0],
        min_y: lo[1],
        max_y: hi[1],
        min_z: lo[2],
        max_z: hi[2],
        start_of_waveform_data_packet_record: Some(0),
        evlr: Some(las::raw::header::Evlr {
            start_of_first_evlr: evlr_start,
            number_of_evlrs: 1,
        }),
        large_file: Some(las::raw::header::LargeFile {
            number_of_point_records: n as u64,
            number_of_points_by_return: [0; 15],
        }),
        ..Default::default()
    };
    if let Some(l) = header.large_file.as_mut() {
        l.number_of_points_by_return[0] = n as u64;
    }
    let mut out = Vec::new();
    header.write_to(&mut out).map_err(err)?;
    out.extend_from_slice(&vlr_header("copc", 1, 160));
    for v in center {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&half.to_le_bytes());
    out.extend_from_slice(&(half / 64.0).to_le_bytes()); // spacing
    out.extend_from_slice(&root_at.to_le_bytes());
    out.extend_from_slice(&root_size.to_le_bytes());
    out.extend_from_slice(&[0u8; 16 + 88]); // gps time range, reserved
    out.extend_from_slice(&vlr_header("laszip encoded", 22204, laz_vlr.len() as u16));
    out.extend_from_slice(&laz_vlr);
    if out.len() as u64 != data_start {
        return Err(format!(
            "header and VLRs: {} bytes, expected {data_start}",
            out.len()
        ));
    }
    out.extend_from_slice(&data);
    // The hierarchy EVLR.
    let mut evlr = vec![0u8; 60];
    evlr[2..6].copy_from_slice(b"copc");
    evlr[18..20].copy_from_slice(&1000u16.to_le_bytes());
    evlr[20..28].copy_from_slice(&(pages.len() as u64).to_le_bytes());
    out.write_all(&evlr).map_err(err)?;
    out.extend_from_slice(&pages);
    let raw_order: Vec<[i32; 3]> = order.iter().map(|&i| raw[i]).collect();
    let points = raw_order
        .iter()
        .map(|r| [0, 1, 2].map(|a| scale * f64::from(r[a]) + offset[a]))
        .collect();
    Ok(CopcWritten {
        bytes: out,
        points,
        raw: raw_order,
        scale,
        offset,
        nodes,
    })
}
