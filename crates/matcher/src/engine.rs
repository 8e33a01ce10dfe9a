//! The fast matching loop: bit-row windows, per-layer box counts, rayon.
//!
//! Everything here counts integers; the floating-point score is formed once per pivot from the
//! two counts, so the result cannot depend on the thread count.

use gtd_mask::GripperMask;
use gtd_voxel::VoxelGrid;
use rayon::prelude::*;

use crate::{score_from_counts, MatchError, MatchParams, PivotScore};

/// The 64 bits starting at bit `offset` of a little-endian bit array; bits past the end read as
/// zero.
#[inline(always)]
fn bits_at(words: &[u64], offset: usize) -> u64 {
    let w = offset >> 6;
    let shift = (offset & 63) as u32;
    let lo = words.get(w).copied().unwrap_or(0);
    let hi = words.get(w + 1).copied().unwrap_or(0);
    // `(hi << 1) << (63 − shift)` is `hi << (64 − shift)` without the shift-by-64 at shift 0.
    (lo >> shift) | ((hi << 1) << (63 - shift))
}

/// A word with the low `n` bits set (`n ≥ 64` gives all ones).
#[inline(always)]
fn low_bits(n: usize) -> u64 {
    if n >= 64 {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// Calls `f(x)` for every solid `x` in `[x_start, x_end)` of the grid row starting at `row_bit`.
fn for_each_solid_in_row(
    words: &[u64],
    row_bit: usize,
    x_start: usize,
    x_end: usize,
    mut f: impl FnMut(usize),
) {
    let mut x = x_start;
    while x < x_end {
        let mut chunk = bits_at(words, row_bit + x) & low_bits(x_end - x);
        while chunk != 0 {
            f(x + chunk.trailing_zeros() as usize);
            chunk &= chunk - 1;
        }
        x += 64;
    }
}

/// Solid voxels with `half ≤ i < nx − half` and `half ≤ j < ny − half`, in increasing linear
/// index. Layers are scanned in parallel and concatenated in order.
pub(crate) fn pivots(grid: &VoxelGrid, half: usize) -> Vec<[usize; 3]> {
    let [nx, ny, nz] = grid.dims();
    if nx <= 2 * half || ny <= 2 * half {
        return Vec::new();
    }
    let words = grid.words();
    let per_layer: Vec<Vec<[usize; 3]>> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut layer = Vec::new();
            for j in half..ny - half {
                let row_bit = nx * (j + ny * k);
                for_each_solid_in_row(words, row_bit, half, nx - half, |i| layer.push([i, j, k]));
            }
            layer
        })
        .collect();
    per_layer.concat()
}

/// Per-layer summed-area tables of the grid: entry `(x, y)` of layer `z` (both running from 0 to
/// `nx` / `ny` inclusive) is the number of solid cells with `x' < x`, `y' < y` in layer `z`.
/// Only the layers some pivot needs are filled; the others stay zero and are never read.
struct LayerSums {
    sums: Vec<u32>,
    /// `nx + 1`.
    row_stride: usize,
    /// `(nx + 1)·(ny + 1)`.
    layer_stride: usize,
}

/// Largest table [`LayerSums`] may allocate (entries; 4 bytes each): beyond it the matcher
/// falls back to row windows only, which need no extra memory.
const MAX_LAYER_SUM_ENTRIES: usize = 1 << 26;

impl LayerSums {
    /// `None` when the table would exceed [`MAX_LAYER_SUM_ENTRIES`] (which also keeps every
    /// count below `u32::MAX`).
    fn new(grid: &VoxelGrid, needed: &[bool]) -> Option<Self> {
        let [nx, ny, nz] = grid.dims();
        let row_stride = nx + 1;
        let layer_stride = row_stride.checked_mul(ny + 1)?;
        let entries = layer_stride.checked_mul(nz)?;
        if entries > MAX_LAYER_SUM_ENTRIES {
            return None;
        }
        // Zeroed pages come lazily from the allocator: layers never filled cost nothing.
        let mut sums = vec![0u32; entries];
        let words = grid.words();
        sums.par_chunks_mut(layer_stride)
            .enumerate()
            .for_each(|(z, layer)| {
                if !needed.get(z).copied().unwrap_or(false) {
                    return;
                }
                for y in 0..ny {
                    // Row y + 1 = row y + running prefix count of grid row (y, z).
                    let (head, tail) = layer.split_at_mut((y + 1) * row_stride);
                    let prev = head.get(y * row_stride + 1..).unwrap_or(&[]);
                    let cur = tail.get_mut(1..row_stride).unwrap_or(&mut []);
                    let row_bit = nx * (y + ny * z);
                    let mut running = 0u32;
                    for (x0, (cur, prev)) in cur
                        .chunks_mut(64)
                        .zip(prev.chunks(64))
                        .enumerate()
                        .map(|(c, v)| (c * 64, v))
                    {
                        let cells = bits_at(words, row_bit + x0);
                        for (b, (out, above)) in cur.iter_mut().zip(prev).enumerate() {
                            running += ((cells >> b) & 1) as u32;
                            *out = *above + running;
                        }
                    }
                }
            });
        Some(Self {
            sums,
            row_stride,
            layer_stride,
        })
    }

    /// Solid cells of layer `z` in `x ∈ [x0, x0 + side)`, `y ∈ [y0, y0 + side)`.
    #[inline(always)]
    fn box_count(&self, x0: usize, y0: usize, z: usize, side: usize) -> u32 {
        let base = z * self.layer_stride;
        let at = |x: usize, y: usize| {
            self.sums
                .get(base + y * self.row_stride + x)
                .copied()
                .unwrap_or(0)
        };
        let (x1, y1) = (x0 + side, y0 + side);
        // Wrapping is exact: the true value is a non-negative count below u32::MAX.
        at(x1, y1)
            .wrapping_sub(at(x0, y1))
            .wrapping_sub(at(x1, y0))
            .wrapping_add(at(x0, y0))
    }
}

/// Which popcounts a row needs; constant per row, so the branch is well predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RowKind {
    /// Only the SSV pattern is non-zero.
    SsvOnly,
    /// Only the GSV pattern is non-zero.
    GsvOnly,
    /// Both patterns are equal: one popcount feeds both sums.
    Same,
    /// Two different patterns: two popcounts.
    Both,
}

/// One mask row that contributes to a row sum.
#[derive(Debug, Clone, Copy)]
struct RowOp {
    /// `dy · nx`: bit offset of this row's grid row from the subset's row `dy = 0`.
    fine_offset: usize,
    kind: RowKind,
    /// Index of the row's first word in `MaskRows::ssv_bits` / `MaskRows::gsv_bits`.
    word: usize,
}

/// How one mask layer is counted.
#[derive(Debug, Clone)]
struct LayerPlan {
    /// Rows of this layer in `MaskRows::ops`.
    rows: std::ops::Range<usize>,
    /// SSV of the layer is its box count (every cell counted); the rows carry no SSV bits.
    ssv_from_box: bool,
    /// GSV of the layer is its box count minus the row sum of the counted-but-void cells
    /// (fewer rows than summing the solid cells); otherwise GSV is the row sum of solid cells.
    gsv_from_box: bool,
}

/// The mask as bit rows, laid out for the matching loop. Layer `l = 0 … h_add + H − 1` is mask
/// layer `d = l − h_add` and grid layer `z = p.z + h_add − l`.
struct MaskRows {
    side: usize,
    half: usize,
    h_add: usize,
    words_per_row: usize,
    layers: Vec<LayerPlan>,
    ops: Vec<RowOp>,
    ssv_bits: Vec<u64>,
    gsv_bits: Vec<u64>,
}

/// One mask row as words: (counted, solid-and-counted).
fn mask_row(mask: &GripperMask, dy: usize, d: i64, words_per_row: usize) -> Vec<(u64, u64)> {
    let side = mask.side();
    (0..words_per_row)
        .map(|w| {
            let (mut counted, mut solid) = (0u64, 0u64);
            for bit in 0..64.min(side - 64 * w) {
                let x = (64 * w + bit) as i64;
                let is_counted = mask.is_counted(x, dy as i64, d);
                // GSV counts solid cells only where they are also counted.
                let is_solid = is_counted && mask.is_solid(x, dy as i64, d);
                counted |= u64::from(is_counted) << bit;
                solid |= u64::from(is_solid) << bit;
            }
            (counted, solid)
        })
        .collect()
}

impl MaskRows {
    /// `use_boxes`: whether box counts ([`LayerSums`]) will be available.
    fn new(mask: &GripperMask, nx: usize, use_boxes: bool) -> Self {
        let side = mask.side();
        let h_add = mask.h_add();
        let words_per_row = side.div_ceil(64);
        let mut rows = Self {
            side,
            half: mask.half(),
            h_add,
            words_per_row,
            layers: Vec::with_capacity(h_add + mask.height()),
            ops: Vec::new(),
            ssv_bits: Vec::new(),
            gsv_bits: Vec::new(),
        };
        for l in 0..h_add + mask.height() {
            let d = l as i64 - h_add as i64;
            let layer: Vec<Vec<(u64, u64)>> = (0..side)
                .map(|dy| mask_row(mask, dy, d, words_per_row))
                .collect();
            let full = |w: usize| low_bits(side - 64 * w);
            let all_counted = layer
                .iter()
                .all(|row| row.iter().enumerate().all(|(w, &(c, _))| c == full(w)));
            let rows_with = |f: &dyn Fn(u64, u64) -> u64| {
                layer
                    .iter()
                    .filter(|row| row.iter().any(|&(c, s)| f(c, s) != 0))
                    .count()
            };
            let solid_rows = rows_with(&|_, s| s);
            let void_rows = rows_with(&|c, s| c & !s);
            let ssv_from_box = use_boxes && all_counted;
            let gsv_from_box = ssv_from_box && void_rows < solid_rows;
            let start = rows.ops.len();
            for (dy, row) in layer.iter().enumerate() {
                let word = rows.ssv_bits.len();
                for &(c, s) in row {
                    rows.ssv_bits.push(if ssv_from_box { 0 } else { c });
                    rows.gsv_bits.push(if gsv_from_box { c & !s } else { s });
                }
                let ssv_row = rows.ssv_bits.get(word..).unwrap_or(&[]);
                let gsv_row = rows.gsv_bits.get(word..).unwrap_or(&[]);
                let kind = match (
                    ssv_row.iter().any(|&w| w != 0),
                    gsv_row.iter().any(|&w| w != 0),
                ) {
                    (false, false) => None,
                    (true, false) => Some(RowKind::SsvOnly),
                    (false, true) => Some(RowKind::GsvOnly),
                    (true, true) if ssv_row == gsv_row => Some(RowKind::Same),
                    (true, true) => Some(RowKind::Both),
                };
                match kind {
                    // A row with nothing to count is dropped.
                    None => {
                        rows.ssv_bits.truncate(word);
                        rows.gsv_bits.truncate(word);
                    }
                    Some(kind) => rows.ops.push(RowOp {
                        fine_offset: dy * nx,
                        kind,
                        word,
                    }),
                }
            }
            rows.layers.push(LayerPlan {
                rows: start..rows.ops.len(),
                ssv_from_box,
                gsv_from_box,
            });
        }
        rows
    }

    /// Whether any layer uses box counts.
    fn uses_boxes(&self) -> bool {
        self.layers.iter().any(|l| l.ssv_from_box)
    }
}

/// Scores pivots already known to lie in the clipped region (x-y window inside the grid,
/// `k < nz`).
pub(crate) fn score_pivots(
    grid: &VoxelGrid,
    mask: &GripperMask,
    params: &MatchParams,
    pivots: &[[usize; 3]],
) -> Result<Vec<PivotScore>, MatchError> {
    let layer_count = mask.height() + mask.h_add();
    let cells = (mask.side() as u64)
        .checked_mul(mask.side() as u64)
        .and_then(|c| c.checked_mul(layer_count as u64));
    if !cells.is_some_and(|c| c <= u64::from(u32::MAX)) {
        return Err(MatchError::MaskTooLarge {
            side: mask.side(),
            layers: layer_count,
        });
    }
    if pivots.is_empty() {
        return Ok(Vec::new());
    }
    let [nx, ny, nz] = grid.dims();
    let with_boxes = MaskRows::new(mask, nx, true);
    let without_boxes = MaskRows::new(mask, nx, false);
    // Box counts pay off when the rows they save (per pivot) outweigh filling the tables
    // (about a quarter of a row window's cost per cell, measured).
    let saved_rows = without_boxes.ops.len().saturating_sub(with_boxes.ops.len());
    let mut needed = vec![false; nz];
    for &[_, _, k] in pivots {
        let lo = k.saturating_sub(mask.height() - 1);
        let hi = (k + mask.h_add()).min(nz.saturating_sub(1));
        for flag in needed.get_mut(lo..=hi).unwrap_or(&mut []) {
            *flag = true;
        }
    }
    let needed_cells = needed.iter().filter(|&&n| n).count() * nx * ny;
    let sums = if with_boxes.uses_boxes()
        && pivots.len().saturating_mul(saved_rows).saturating_mul(4) > needed_cells
    {
        LayerSums::new(grid, &needed)
    } else {
        None
    };
    let rows = if sums.is_some() {
        with_boxes
    } else {
        without_boxes
    };
    let params = *params;
    Ok(pivots
        .par_iter()
        .with_min_len(256)
        .map(|&index| {
            let (ssv, gsv) = count_pivot(grid, sums.as_ref(), &rows, index);
            score_from_counts(index, ssv, gsv, &params)
        })
        .collect())
}

/// SSV and GSV of one pivot. The caller guarantees the pivot's x-y window lies inside the grid,
/// so the `side` bits of every row window belong to that row.
#[inline]
fn count_pivot(
    grid: &VoxelGrid,
    sums: Option<&LayerSums>,
    rows: &MaskRows,
    p: [usize; 3],
) -> (u32, u32) {
    let words = grid.words();
    let [nx, ny, nz] = grid.dims();
    let [px, py, pz] = p;
    let x0 = px - rows.half;
    let y0 = py - rows.half;
    let (mut ssv, mut gsv) = (0u32, 0u32);
    for (l, layer) in rows.layers.iter().enumerate() {
        // z = p.z + h_add − l; below the grid ends the loop, above it skips the layer.
        let Some(z) = (pz + rows.h_add).checked_sub(l) else {
            break;
        };
        if z >= nz {
            continue;
        }
        let fine_base = x0 + nx * (y0 + ny * z);
        let (mut ssv_rows, mut gsv_rows) = (0u32, 0u32);
        let ops = rows.ops.get(layer.rows.clone()).unwrap_or(&[]);
        for op in ops {
            let row_bit = fine_base + op.fine_offset;
            for w in 0..rows.words_per_row {
                let window = bits_at(words, row_bit + 64 * w);
                let s = rows.ssv_bits.get(op.word + w).copied().unwrap_or(0);
                let g = rows.gsv_bits.get(op.word + w).copied().unwrap_or(0);
                match op.kind {
                    RowKind::SsvOnly => ssv_rows += (window & s).count_ones(),
                    RowKind::GsvOnly => gsv_rows += (window & g).count_ones(),
                    RowKind::Same => {
                        let n = (window & s).count_ones();
                        ssv_rows += n;
                        gsv_rows += n;
                    }
                    RowKind::Both => {
                        ssv_rows += (window & s).count_ones();
                        gsv_rows += (window & g).count_ones();
                    }
                }
            }
        }
        let in_box = match sums {
            Some(sums) if layer.ssv_from_box => sums.box_count(x0, y0, z, rows.side),
            _ => 0,
        };
        ssv += in_box + ssv_rows;
        gsv += if layer.gsv_from_box {
            in_box.saturating_sub(gsv_rows)
        } else {
            gsv_rows
        };
    }
    (ssv, gsv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn bits_at_reads_across_words_and_past_the_end() {
        let words = [0x8000_0000_0000_0001u64, 0x3];
        assert_eq!(bits_at(&words, 0), words[0]);
        assert_eq!(bits_at(&words, 63), 0b111);
        assert_eq!(bits_at(&words, 64), 0x3);
        assert_eq!(bits_at(&words, 65), 0x1);
        assert_eq!(bits_at(&words, 1000), 0);
    }

    #[test]
    fn layer_sums_count_boxes() {
        let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [70, 4, 2], 1000).unwrap();
        let cells = [
            (0, 0, 0),
            (7, 0, 0),
            (8, 1, 0),
            (69, 2, 1),
            (64, 2, 1),
            (65, 3, 1),
        ];
        for &(i, j, k) in &cells {
            grid.set(i, j, k, true).unwrap();
        }
        let sums = LayerSums::new(&grid, &[true, true]).unwrap();
        for z in 0..2 {
            for side in [1, 3, 4] {
                for y0 in 0..=4 - side {
                    for x0 in 0..=70 - side {
                        let want = cells
                            .iter()
                            .filter(|&&(i, j, k)| {
                                k == z
                                    && (x0..x0 + side).contains(&i)
                                    && (y0..y0 + side).contains(&j)
                            })
                            .count() as u32;
                        assert_eq!(
                            sums.box_count(x0, y0, z, side),
                            want,
                            "{x0} {y0} {z} {side}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn box_and_row_paths_agree() {
        // A flat-ish random surface and a mask with full, partial and void layers.
        let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [40, 33, 9], 1 << 20).unwrap();
        let mut state = 7u64;
        for j in 0..33 {
            for i in 0..40 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                grid.set(i, j, (state >> 60) as usize % 9, true).unwrap();
            }
        }
        let side = 11;
        let solid = (0..side * side * 4)
            .map(|n| n % 7 != 0 && n >= side * side)
            .collect();
        let mask = GripperMask::from_cells(side, 4, 2, solid, None).unwrap();
        let all = pivots(&grid, mask.half());
        let sums = LayerSums::new(&grid, &[true; 9]).unwrap();
        let with_boxes = MaskRows::new(&mask, 40, true);
        let without = MaskRows::new(&mask, 40, false);
        assert!(with_boxes.uses_boxes() && with_boxes.ops.len() < without.ops.len());
        for &p in &all {
            assert_eq!(
                count_pivot(&grid, Some(&sums), &with_boxes, p),
                count_pivot(&grid, None, &without, p)
            );
        }
    }
}
