//! The fast matching loop: bit-row windows, sliding-window box counts, rayon.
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

/// [`bits_at`] for the hot loop: one bounds check for both words and a double-width shift
/// (`shrd`); only a window whose second word is past the end takes the checked path.
#[inline(always)]
fn window_at(words: &[u64], offset: usize) -> u64 {
    let w = offset >> 6;
    match words.get(w..w.wrapping_add(2)) {
        Some(&[lo, hi]) => (((u128::from(hi) << 64) | u128::from(lo)) >> (offset & 63)) as u64,
        _ => bits_at(words, offset),
    }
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

/// Box counts for one y-window of the grid: for the `side` grid rows `y ∈ [y0, y0 + side)`,
/// entry `x` of layer `z` is the number of solid cells with `x' < x` in those rows of layer `z`.
/// The count of a `side × side` box of layer `z` at `x0` is then two lookups.
///
/// Why this shape: pivots are processed in increasing `j`, so the window slides by one row at a
/// time (add the entering slab `y0 + side`, subtract the leaving slab `y0`), and only grid rows
/// that hold a solid cell cost anything — a terrain surface crosses few layers per row. The
/// table is `nz · (nx + 1)` entries (tens of KiB), so it stays in cache, unlike a full
/// summed-area table of the grid.
struct WindowSums<'g> {
    words: &'g [u64],
    nx: usize,
    ny: usize,
    side: usize,
    /// `xp[z · (nx + 1) + x]`. Counts wrap modulo 2¹⁶, which keeps every box difference exact
    /// because a box holds at most `side² < 2¹⁶` cells ([`MAX_BOX_SIDE`]); 16-bit entries halve
    /// the table and double the lanes of the update loop.
    xp: Vec<u16>,
    /// First grid row of the window.
    y0: usize,
}

impl<'g> WindowSums<'g> {
    /// The window starting at row `y0`; the caller guarantees `y0 + side ≤ ny`.
    fn new(grid: &'g VoxelGrid, side: usize, y0: usize) -> Self {
        let [nx, ny, nz] = grid.dims();
        let mut sums = Self {
            words: grid.words(),
            nx,
            ny,
            side,
            xp: vec![0; nz * (nx + 1)],
            y0,
        };
        for y in y0..y0 + side {
            sums.update(Some(y), None);
        }
        sums
    }

    /// Moves the window to start at `y0` (`≥` the current start, `y0 + side ≤ ny`).
    fn slide_to(&mut self, y0: usize) {
        if y0 >= self.y0 + self.side {
            // No row in common: starting afresh is cheaper than sliding.
            self.xp.fill(0);
            for y in y0..y0 + self.side {
                self.update(Some(y), None);
            }
        } else {
            for y in self.y0..y0 {
                self.update(Some(y + self.side), Some(y));
            }
        }
        self.y0 = y0;
    }

    /// Adds the x-prefix counts of every row of slab `enter` and subtracts those of slab
    /// `leave`, in one pass per layer. The change of a row's prefix is a step function that
    /// moves only where exactly one of the two rows is solid, so walk those bits and add each
    /// constant run with a plain (vectorised) slice loop: a layer costs its few solid cells plus
    /// at most one pass, and two empty rows only their word tests.
    fn update(&mut self, enter: Option<usize>, leave: Option<usize>) {
        let (nx, ny, words) = (self.nx, self.ny, self.words);
        let add_run = |run: &mut [u16], n: u16| {
            for o in run {
                *o = o.wrapping_add(n);
            }
        };
        for (z, row) in self.xp.chunks_exact_mut(nx + 1).enumerate() {
            let cells_of = |y: Option<usize>, c: usize| match y {
                Some(y) => bits_at(words, nx * (y + ny * z) + 64 * c) & low_bits(nx - 64 * c),
                None => 0,
            };
            // Entries `from ..= x` (prefix ends after cells `< x + 1`) change by `running`.
            let (mut running, mut from) = (0u16, 0usize);
            for c in 0..nx.div_ceil(64) {
                let entering = cells_of(enter, c);
                let mut moves = entering ^ cells_of(leave, c);
                while moves != 0 {
                    let bit = moves.trailing_zeros() as usize;
                    moves &= moves - 1;
                    let x = 64 * c + bit;
                    if running != 0 {
                        add_run(row.get_mut(from..=x).unwrap_or(&mut []), running);
                    }
                    running = if (entering >> bit) & 1 == 1 {
                        running.wrapping_add(1)
                    } else {
                        running.wrapping_sub(1)
                    };
                    from = x + 1;
                }
            }
            if running != 0 {
                add_run(row.get_mut(from..).unwrap_or(&mut []), running);
            }
        }
    }

    /// Solid cells of layer `z` in `x ∈ [x0, x0 + side)` over the window's rows; `0` for a layer
    /// outside the grid, including a "negative" `z` that wrapped (its index is out of range).
    #[inline(always)]
    fn box_count(&self, x0: usize, z: usize) -> u32 {
        let row = z.wrapping_mul(self.nx + 1);
        let at = |x: usize| self.xp.get(row.wrapping_add(x)).copied().unwrap_or(0);
        u32::from(at(x0 + self.side).wrapping_sub(at(x0)))
    }
}

/// A 64-bit piece of one mask row: the grid bits starting `offset` bits from the pivot's base
/// bit, ANDed with `bits`. `offset` may be negative (layers below the pivot); rows outside the
/// grid then fall on wrapped, out-of-range bit offsets and read as zero (see [`bits_at`]).
#[derive(Debug, Clone, Copy)]
struct RowOp {
    offset: isize,
    bits: u64,
}

/// The mask flattened for the matching loop: per pivot, every box-counted layer is two table
/// lookups and every remaining mask row piece one window + AND + popcount, with no per-layer
/// branching. Mask layer `l = 0 … h_add + H − 1` is mask layer `d = l − h_add`, grid layer
/// `z = p.z + h_add − l`.
#[derive(Debug, Clone, Default)]
struct Plan {
    half: usize,
    /// Box-counted layers (every cell counted): `z − p.z`, and whether GSV takes the box too
    /// (then the layer's void cells are in `gsv_void_rows`).
    boxes: Vec<(isize, bool)>,
    /// Pieces whose counted and solid bits are equal: add to SSV and GSV.
    same_rows: Vec<RowOp>,
    /// Pieces with counted bits only (SSV); the solid bits, a different non-empty subset, are
    /// in `gsv_rows` at the same offset.
    ssv_rows: Vec<RowOp>,
    /// Solid-and-counted bits (GSV).
    gsv_rows: Vec<RowOp>,
    /// Counted-but-void bits of a box layer whose GSV is its box count minus these.
    gsv_void_rows: Vec<RowOp>,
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

impl Plan {
    /// `use_boxes`: whether box counts ([`WindowSums`]) will be available.
    fn new(mask: &GripperMask, dims: [usize; 3], use_boxes: bool) -> Self {
        let [nx, ny, _] = dims;
        let side = mask.side();
        let h_add = mask.h_add();
        let words_per_row = side.div_ceil(64);
        let mut plan = Self {
            half: mask.half(),
            ..Self::default()
        };
        for l in 0..h_add + mask.height() {
            let d = l as i64 - h_add as i64;
            let dz = h_add as isize - l as isize;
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
            // GSV as box minus void cells when that needs fewer rows than the solid cells.
            let gsv_from_box = ssv_from_box && void_rows < solid_rows;
            if ssv_from_box {
                plan.boxes.push((dz, gsv_from_box));
            }
            for (dy, row) in layer.iter().enumerate() {
                for (w, &(c, s)) in row.iter().enumerate() {
                    let offset = (nx * dy + 64 * w) as isize + dz * (nx * ny) as isize;
                    let op = |bits| RowOp { offset, bits };
                    let void = c & !s;
                    if ssv_from_box {
                        match (gsv_from_box, s, void) {
                            (true, _, 0) | (false, 0, _) => {}
                            (true, _, void) => plan.gsv_void_rows.push(op(void)),
                            (false, s, _) => plan.gsv_rows.push(op(s)),
                        }
                    } else if c == 0 {
                        // Nothing counted (and solid ⊆ counted): no piece.
                    } else if s == c {
                        plan.same_rows.push(op(c));
                    } else {
                        plan.ssv_rows.push(op(c));
                        if s != 0 {
                            plan.gsv_rows.push(op(s));
                        }
                    }
                }
            }
        }
        plan
    }

    /// Row pieces popcounted per pivot.
    fn row_ops(&self) -> usize {
        self.same_rows.len() + self.ssv_rows.len() + self.gsv_rows.len() + self.gsv_void_rows.len()
    }
}

/// Largest mask side whose boxes [`WindowSums`] can count (`side² < 2¹⁶`); wider masks use rows
/// only.
const MAX_BOX_SIDE: usize = 255;

/// Target pivots per window chunk: enough to amortise building a chunk's first window (`side`
/// slabs), small enough that rayon can balance a few chunks per thread.
const PIVOTS_PER_CHUNK: usize = 4096;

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
    let side = mask.side();
    let with_boxes = Plan::new(mask, grid.dims(), true);
    // Pivots grouped by row j (counting sort, stable): `by_j[starts[j]..starts[j + 1]]` are the
    // positions of the pivots of row j, in input order.
    let mut starts = vec![0usize; ny + 1];
    for &[_, j, _] in pivots {
        if let Some(s) = starts.get_mut(j + 1) {
            *s += 1;
        }
    }
    for j in 0..ny {
        let before = starts.get(j).copied().unwrap_or(0);
        if let Some(s) = starts.get_mut(j + 1) {
            *s += before;
        }
    }
    let mut by_j = vec![0usize; pivots.len()];
    let mut next = starts.clone();
    for (position, &[_, j, _]) in pivots.iter().enumerate() {
        if let Some(n) = next.get_mut(j) {
            if let Some(slot) = by_j.get_mut(*n) {
                *slot = position;
            }
            *n += 1;
        }
    }
    // Chunks of consecutive rows with about equal pivot counts; fixed by the input alone, so
    // the work split (not that it could change integer counts) ignores the thread count.
    let j_lo = pivots.iter().map(|p| p[1]).min().unwrap_or(0);
    let j_hi = pivots.iter().map(|p| p[1]).max().unwrap_or(0) + 1;
    let n_chunks = (pivots.len() / PIVOTS_PER_CHUNK)
        .min((j_hi - j_lo) / (2 * side).max(1))
        .clamp(1, 64);
    let mut bounds = vec![j_lo];
    for c in 1..n_chunks {
        let target = pivots.len() * c / n_chunks;
        let j = (j_lo..j_hi)
            .find(|&j| starts.get(j).copied().unwrap_or(0) >= target)
            .unwrap_or(j_hi);
        bounds.push(j.max(bounds.last().copied().unwrap_or(j_lo)));
    }
    bounds.push(j_hi);
    // Box counts pay off when the rows they save (per pivot) outweigh sliding the windows: each
    // chunk adds `side` slabs to start and two slabs per row after that (a slab costs about
    // `nx·nz/64` word tests plus a prefix pass over its non-empty rows; ~`nx·nz/8` is a safe
    // upper estimate in row-window units).
    let without_boxes = Plan::new(mask, grid.dims(), false);
    let saved_rows = without_boxes.row_ops().saturating_sub(with_boxes.row_ops());
    let slabs = n_chunks * side + 2 * (j_hi - j_lo);
    let use_boxes = !with_boxes.boxes.is_empty()
        && side <= MAX_BOX_SIDE
        && pivots.len().saturating_mul(saved_rows) > slabs.saturating_mul(nx * nz / 8);
    let plan = if use_boxes { with_boxes } else { without_boxes };
    let half = plan.half;

    let counts: Vec<Vec<(u32, u32)>> = bounds
        .windows(2)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|w| {
            let (a, b) = (
                w.first().copied().unwrap_or(0),
                w.get(1).copied().unwrap_or(0),
            );
            let group = |j: usize| {
                let s = starts.get(j).copied().unwrap_or(0);
                let e = starts.get(j + 1).copied().unwrap_or(s);
                by_j.get(s..e).unwrap_or(&[])
            };
            let mut out = Vec::with_capacity(
                starts.get(b).copied().unwrap_or(0) - starts.get(a).copied().unwrap_or(0),
            );
            let mut window: Option<WindowSums> = None;
            for j in a..b {
                let positions = group(j);
                if positions.is_empty() {
                    continue;
                }
                let y0 = j - half;
                let sums = if use_boxes {
                    let w = window.get_or_insert_with(|| WindowSums::new(grid, side, y0));
                    w.slide_to(y0);
                    Some(&*w)
                } else {
                    None
                };
                for &position in positions {
                    let p = pivots.get(position).copied().unwrap_or([0; 3]);
                    out.push(count_pivot(grid, sums, &plan, p));
                }
            }
            out
        })
        .collect();
    // Back to input order: `by_j` lists the positions in the order the chunks produced them.
    let mut ordered = vec![(0u32, 0u32); pivots.len()];
    for (&position, &c) in by_j.iter().zip(counts.iter().flatten()) {
        if let Some(slot) = ordered.get_mut(position) {
            *slot = c;
        }
    }
    let params = *params;
    Ok(pivots
        .par_iter()
        .zip(ordered.par_iter())
        .with_min_len(4096)
        .map(|(&index, &(ssv, gsv))| score_from_counts(index, ssv, gsv, &params))
        .collect())
}

/// THE INNER LOOP of voxel matching: SSV and GSV of one pivot. The caller guarantees the pivot's x-y window lies
/// inside the grid, so the `side` bits of every row window belong to that row, and that `sums`
/// is the window of the pivot's rows whenever `plan` has boxes. Layers above or below the grid
/// need no test: their bit offsets and table indices are past the end (or wrapped below zero)
/// and read as zero.
#[inline]
fn count_pivot(
    grid: &VoxelGrid,
    sums: Option<&WindowSums>,
    plan: &Plan,
    p: [usize; 3],
) -> (u32, u32) {
    let words = grid.words();
    let [nx, ny, _] = grid.dims();
    let [px, py, pz] = p;
    let x0 = px - plan.half;
    let base = x0 + nx * (py - plan.half + ny * pz);
    let window = |op: &RowOp| window_at(words, base.wrapping_add_signed(op.offset)) & op.bits;
    // Wrapping sums: every partial result is an exact count below u32::MAX except GSV's
    // "box minus void" terms, whose final value is again exact.
    let (mut ssv, mut gsv) = (0u32, 0u32);
    if let Some(sums) = sums {
        for &(dz, to_gsv) in &plan.boxes {
            let n = sums.box_count(x0, pz.wrapping_add_signed(dz));
            ssv = ssv.wrapping_add(n);
            gsv = gsv.wrapping_add(if to_gsv { n } else { 0 });
        }
    }
    for op in &plan.same_rows {
        let n = window(op).count_ones();
        ssv = ssv.wrapping_add(n);
        gsv = gsv.wrapping_add(n);
    }
    for op in &plan.ssv_rows {
        ssv = ssv.wrapping_add(window(op).count_ones());
    }
    for op in &plan.gsv_rows {
        gsv = gsv.wrapping_add(window(op).count_ones());
    }
    for op in &plan.gsv_void_rows {
        gsv = gsv.wrapping_sub(window(op).count_ones());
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
        for offset in [0, 1, 63, 64, 65, 127, 128, 1000, usize::MAX - 70] {
            assert_eq!(
                window_at(&words, offset),
                bits_at(&words, offset),
                "{offset}"
            );
        }
    }

    #[test]
    fn window_sums_count_boxes_fresh_and_sliding() {
        let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [70, 6, 2], 1000).unwrap();
        let cells = [
            (0, 0, 0),
            (7, 0, 0),
            (8, 1, 0),
            (69, 2, 1),
            (64, 2, 1),
            (65, 3, 1),
            (63, 5, 0),
        ];
        for &(i, j, k) in &cells {
            grid.set(i, j, k, true).unwrap();
        }
        for side in [1, 3, 4] {
            // One window slid by single rows, one jumping by two (fresh rebuild when
            // `side ≤ 2`), one built afresh at every start.
            let mut sliding = WindowSums::new(&grid, side, 0);
            let mut jumping = WindowSums::new(&grid, side, 0);
            for y0 in 0..=6 - side {
                sliding.slide_to(y0);
                if y0 % 2 == 0 {
                    jumping.slide_to(y0);
                }
                let fresh = WindowSums::new(&grid, side, y0);
                for z in 0..2 {
                    for x0 in 0..=70 - side {
                        let want = cells
                            .iter()
                            .filter(|&&(i, j, k)| {
                                k == z
                                    && (x0..x0 + side).contains(&i)
                                    && (y0..y0 + side).contains(&j)
                            })
                            .count() as u32;
                        let at = format!("{x0} {y0} {z} {side}");
                        assert_eq!(fresh.box_count(x0, z), want, "{at}");
                        assert_eq!(sliding.box_count(x0, z), want, "{at}");
                        if y0 % 2 == 0 {
                            assert_eq!(jumping.box_count(x0, z), want, "{at}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn box_and_row_paths_agree() {
        // A flat-ish random surface and a mask with full, partial and void layers; pivots reach
        // the top and bottom layers, so mask layers outside the grid are exercised. Side 67
        // makes every row two words.
        for (side, [nx, ny]) in [(11, [40, 33]), (67, [90, 70])] {
            let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [nx, ny, 9], 1 << 20).unwrap();
            let mut state = 7u64;
            for j in 0..ny {
                for i in 0..nx {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    grid.set(i, j, (state >> 60) as usize % 9, true).unwrap();
                }
            }
            let solid = (0..side * side * 4)
                .map(|n| n % 7 != 0 && n >= side * side)
                .collect();
            let mask = GripperMask::from_cells(side, 4, 2, solid, None).unwrap();
            let all = pivots(&grid, mask.half());
            assert!(!all.is_empty());
            let with_boxes = Plan::new(&mask, grid.dims(), true);
            let without = Plan::new(&mask, grid.dims(), false);
            assert!(!with_boxes.boxes.is_empty() && with_boxes.row_ops() < without.row_ops());
            for &p in &all {
                let sums = WindowSums::new(&grid, side, p[1] - mask.half());
                assert_eq!(
                    count_pivot(&grid, Some(&sums), &with_boxes, p),
                    count_pivot(&grid, None, &without, p),
                    "side {side} pivot {p:?}"
                );
            }
        }
    }
}
