//! The local ground surface of a terrain point cloud (method `gtd`, docs/METHOD.md "Ground").
//!
//! The thesis calls ground whatever lies below a fixed height in the terrain frame (the
//! "zero-plane threshold" of Tab. 2-1). A floor that is slightly tilted against the regression
//! plane, undulates or slopes is then partly "not ground", and the parts of it that stand out
//! get scored as holds. This crate estimates the ground as a *surface* that follows slopes and
//! gentle undulation but not the rocks on it, so that "ground" can mean "within a clearance of
//! the local ground":
//!
//! 1. **Lower envelope on a grid.** The x-y extent of the cloud (terrain frame, z up) is cut
//!    into square cells; each cell keeps a low quantile of its points' z
//!    ([`GroundParams::quantile`], robust to single low outliers).
//! 2. **Rolling paraboloid.** A morphological opening of that height field with a paraboloid
//!    z = −d²/(2R) ([`GroundParams::radius`] R) over a square footprint of half-width
//!    [`GroundParams::window`]: the ground is the highest surface that a paraboloid pushed up
//!    from below can reach. Planes of any slope and bumps curved less than R are reproduced
//!    exactly; anything narrower than twice the window or curved more tightly than R (rocks,
//!    holds, boxes) is cut off, down to the floor around it. The opening is separable (rows,
//!    then columns; erosion, then dilation): O(cells · window / cell).
//! 3. **Fill.** Cells with no data within the footprint take the value of the nearest filled
//!    cell (breadth-first, in index order).
//!
//! [`GroundSurface::height_at`] interpolates bilinearly between cell centres;
//! [`GroundSurface::flags`] marks the points at most a clearance above the surface.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_ground::{GroundParams, GroundSurface};
//!
//! // A floor sloping 10 % with a 20 cm-high box in the middle.
//! let mut points = Vec::new();
//! for i in 0..60 {
//!     for j in 0..60 {
//!         let (x, y) = (f64::from(i) * 0.02, f64::from(j) * 0.02);
//!         let on_box = (0.5..0.7).contains(&x) && (0.5..0.7).contains(&y);
//!         points.push(DVec3::new(x, y, 0.1 * x + if on_box { 0.2 } else { 0.0 }));
//!     }
//! }
//! let ground = GroundSurface::estimate(&points, &GroundParams::default())?;
//! // The floor is followed, the box is not.
//! assert!((ground.height_at(0.1, 0.1) - 0.01).abs() < 0.005);
//! assert!((ground.height_at(0.6, 0.6) - 0.06).abs() < 0.005);
//! let flags = ground.flags(&points, 0.03);
//! let box_flagged = points.iter().zip(&flags).any(|(p, &g)| g && p.z > 0.1 * p.x + 0.1);
//! assert!(!box_flagged);
//! # Ok::<(), gtd_ground::GroundError>(())
//! ```

use std::collections::VecDeque;

use glam::{DVec2, DVec3};

/// Parameters of [`GroundSurface::estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundParams {
    /// Cell size of the height grid \[m\].
    pub cell: f64,
    /// Curvature radius R of the rolling paraboloid \[m\]: bumps curved more tightly are objects.
    pub radius: f64,
    /// Half-width of the paraboloid's square footprint \[m\]: objects narrower than twice this are
    /// lifted off the ground.
    pub window: f64,
    /// Quantile of the points' z kept per cell (0 = the minimum).
    pub quantile: f64,
    /// Largest grid accepted, in cells (checked before allocation).
    pub max_cells: usize,
}

impl Default for GroundParams {
    /// 4 cm cells, R = 1 m, a 0.5 m footprint, the 10 % quantile, 50 M cells.
    fn default() -> Self {
        Self {
            cell: 0.04,
            radius: 1.0,
            window: 0.5,
            quantile: 0.1,
            max_cells: 50_000_000,
        }
    }
}

/// Why no ground surface could be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundError {
    /// No points.
    #[error("points: the cloud is empty")]
    Empty,
    /// A point with a NaN or infinite coordinate.
    #[error("points[{index}]: coordinate is not finite")]
    NonFinite {
        /// Index of the first such point.
        index: usize,
    },
    /// A parameter out of range.
    #[error("ground.{name}: {why}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        why: String,
    },
    /// The grid would exceed [`GroundParams::max_cells`].
    #[error("ground grid of {cells} cells exceeds the budget of {budget} (increase ground.cell)")]
    TooManyCells {
        /// Cells the cloud's extent needs.
        cells: u128,
        /// The budget.
        budget: usize,
    },
}

/// A ground height field over the x-y extent of a cloud (terrain frame, z up).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundSurface {
    /// Lattice anchor: cell `(0, 0)`'s corner is `min + offset·cell`.
    min: DVec2,
    /// Lattice index of cell `(0, 0)` (zero except for [`GroundSurface::estimate_in`]).
    offset: [i64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Ground height per cell, row-major (y outer).
    heights: Vec<f64>,
}

impl GroundSurface {
    /// Estimates the ground of `points` (terrain frame: x-y along the terrain, z up).
    ///
    /// # Errors
    /// [`GroundError`] for an empty cloud, a non-finite point, an invalid parameter or a grid
    /// over budget.
    pub fn estimate(points: &[DVec3], params: &GroundParams) -> Result<Self, GroundError> {
        validate(params)?;
        if points.is_empty() {
            return Err(GroundError::Empty);
        }
        if let Some(index) = points.iter().position(|p| !p.is_finite()) {
            return Err(GroundError::NonFinite { index });
        }
        let (min, max) = points.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.truncate()), hi.max(p.truncate())),
        );
        let cell = params.cell;
        let span = |lo: f64, hi: f64| ((hi - lo) / cell).floor() + 1.0;
        let (fx, fy) = (span(min.x, max.x), span(min.y, max.y));
        let cells = fx * fy;
        if !(cells.is_finite() && cells <= params.max_cells as f64) {
            return Err(GroundError::TooManyCells {
                cells: if cells.is_finite() {
                    cells as u128
                } else {
                    u128::MAX
                },
                budget: params.max_cells,
            });
        }
        let (nx, ny) = (fx as usize, fy as usize);
        let index_of = |p: &DVec3| {
            let i = (((p.x - min.x) / cell) as usize).min(nx - 1);
            let j = (((p.y - min.y) / cell) as usize).min(ny - 1);
            Some(j * nx + i)
        };
        Ok(Self::build(points, params, min, [0; 2], nx, ny, index_of))
    }

    /// [`GroundSurface::estimate`] on the lattice of cells `anchor + (g + [0, 1))·cell`,
    /// restricted to the lattice cells `lo ≤ g ≤ hi` (per axis, inclusive) whatever the
    /// points' extent; points outside the box are left out. A point lies in cell
    /// `floor((p − anchor)/cell)`. The height of a cell depends only on the points of the cells
    /// within the opening's reach of it (twice `window`) and on the box's edges within that
    /// reach, so surfaces of different boxes of one lattice agree, bit for bit, on points
    /// farther than that reach plus a cell from the edges of the smaller box that are not the
    /// larger's (the tiles of a large map, docs/METHOD.md "Tiles"), up to the nearest-cell fill
    /// of empty cells.
    ///
    /// ```rust
    /// use glam::{DVec2, DVec3};
    /// use gtd_ground::{GroundParams, GroundSurface};
    /// let points: Vec<DVec3> = (0..400)
    ///     .map(|k| DVec3::new((k % 20) as f64 * 0.1, (k / 20) as f64 * 0.1, 0.0))
    ///     .collect();
    /// let params = GroundParams { cell: 0.1, window: 0.2, ..GroundParams::default() };
    /// let g = GroundSurface::estimate_in(&points, &params, DVec2::ZERO, [0, 0], [19, 19])?;
    /// assert_eq!(g.dims(), (20, 20));
    /// assert!(g.height_at(1.0, 1.0).abs() < 1e-12);
    /// # Ok::<(), gtd_ground::GroundError>(())
    /// ```
    ///
    /// # Errors
    /// As [`GroundSurface::estimate`]; [`GroundError::TooManyCells`] also for `hi < lo`.
    pub fn estimate_in(
        points: &[DVec3],
        params: &GroundParams,
        anchor: DVec2,
        lo: [i64; 2],
        hi: [i64; 2],
    ) -> Result<Self, GroundError> {
        validate(params)?;
        if points.is_empty() {
            return Err(GroundError::Empty);
        }
        if let Some(index) = points.iter().position(|p| !p.is_finite()) {
            return Err(GroundError::NonFinite { index });
        }
        let span = |a: usize| hi[a].checked_sub(lo[a]).and_then(|d| d.checked_add(1));
        let (Some(sx), Some(sy)) = (span(0), span(1)) else {
            return Err(GroundError::TooManyCells {
                cells: u128::MAX,
                budget: params.max_cells,
            });
        };
        let cells = i128::from(sx) * i128::from(sy);
        if sx <= 0 || sy <= 0 || cells > params.max_cells as i128 || !anchor.is_finite() {
            return Err(GroundError::TooManyCells {
                cells: cells.max(0) as u128,
                budget: params.max_cells,
            });
        }
        let (nx, ny) = (sx as usize, sy as usize);
        let cell = params.cell;
        let index_of = |p: &DVec3| {
            let gi = ((p.x - anchor.x) / cell).floor() as i64 - lo[0];
            let gj = ((p.y - anchor.y) / cell).floor() as i64 - lo[1];
            let i = usize::try_from(gi).ok().filter(|&i| i < nx)?;
            let j = usize::try_from(gj).ok().filter(|&j| j < ny)?;
            Some(j * nx + i)
        };
        Ok(Self::build(points, params, anchor, lo, nx, ny, index_of))
    }

    /// The cell quantiles, the opening and the fill over an `nx × ny` grid whose cell of a
    /// point is `index_of` (`None`: not on the grid).
    fn build(
        points: &[DVec3],
        params: &GroundParams,
        min: DVec2,
        offset: [i64; 2],
        nx: usize,
        ny: usize,
        index_of: impl Fn(&DVec3) -> Option<usize>,
    ) -> Self {
        let cell = params.cell;
        // Counting sort of the z values by cell, then one quantile per cell.
        let mut starts = vec![0usize; nx * ny + 1];
        let mut kept = 0usize;
        for p in points {
            if let Some(slot) = index_of(p).and_then(|c| starts.get_mut(c + 1)) {
                *slot += 1;
                kept += 1;
            }
        }
        for k in 1..starts.len() {
            starts[k] += starts[k - 1];
        }
        let mut fill = starts.clone();
        let mut zs = vec![0.0; kept];
        for p in points {
            if let Some(c) = index_of(p) {
                if let (Some(f), true) = (fill.get_mut(c), c < nx * ny) {
                    if let Some(z) = zs.get_mut(*f) {
                        *z = p.z;
                    }
                    *f += 1;
                }
            }
        }
        let low: Vec<f64> = starts
            .windows(2)
            .map(|w| {
                let slice = &mut zs[w[0]..w[1]];
                if slice.is_empty() {
                    return f64::INFINITY;
                }
                let k = ((slice.len() - 1) as f64 * params.quantile).floor() as usize;
                let (_, v, _) = slice.select_nth_unstable_by(k, f64::total_cmp);
                *v
            })
            .collect();

        let reach = ((params.window / cell).ceil() as usize).max(1);
        // Paraboloid drop per squared cell offset: a·d² with a = cell²/(2R).
        let a = cell * cell / (2.0 * params.radius);
        // Pad by the reach with empty cells, so that paraboloids may have their apex beyond the
        // cloud's edge: a slope that rises to the edge is then reproduced, not cut like a crest.
        let (px, py) = (nx + 2 * reach, ny + 2 * reach);
        let mut padded = vec![f64::INFINITY; px * py];
        for (j, row) in low.chunks_exact(nx).enumerate() {
            let start = (j + reach) * px + reach;
            padded[start..start + nx].copy_from_slice(row);
        }
        let eroded = morph_2d(&padded, px, py, reach, a, Morph::Erode);
        let opened = morph_2d(&eroded, px, py, reach, a, Morph::Dilate);
        let mut heights: Vec<f64> = (0..ny)
            .flat_map(|j| {
                let start = (j + reach) * px + reach;
                opened[start..start + nx].iter().copied()
            })
            .collect();
        // Cells with data keep at most their own low value (the opening is anti-extensive).
        for (h, l) in heights.iter_mut().zip(&low) {
            if *l != f64::INFINITY && *h > *l {
                *h = *l;
            }
        }
        fill_nearest(&mut heights, nx, ny);
        Self {
            min,
            offset,
            cell,
            nx,
            ny,
            heights,
        }
    }

    /// Ground height at (x, y): bilinear between cell centres, extended linearly over the half
    /// cell beyond the outer centres (so slopes stay exact up to the cloud's edge), constant
    /// farther out.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        // Continuous cell coordinate of the point, and the pair of centres to interpolate from.
        // The lattice offset is subtracted after the division: exact, so a cell's coordinate
        // is the same in every box of one lattice.
        let axis = |v: f64, lo: f64, off: i64, n: usize| {
            let f = ((v - lo) / self.cell - 0.5 - off as f64).clamp(-0.5, n as f64 - 0.5);
            let i0 = (f.floor().max(0.0) as usize).min(n.saturating_sub(2));
            (i0, (i0 + 1).min(n - 1), f - i0 as f64)
        };
        if !(x.is_finite() && y.is_finite()) {
            return f64::NAN;
        }
        let (i0, i1, tx) = axis(x, self.min.x, self.offset[0], self.nx);
        let (j0, j1, ty) = axis(y, self.min.y, self.offset[1], self.ny);
        let h = |i: usize, j: usize| self.heights[j * self.nx + i];
        // a + (b − a)·t: exact where the heights are equal.
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let bottom = lerp(h(i0, j0), h(i1, j0), tx);
        let top = lerp(h(i0, j1), h(i1, j1), tx);
        lerp(bottom, top, ty)
    }

    /// Height of `p` above the ground surface.
    pub fn height_above(&self, p: DVec3) -> f64 {
        p.z - self.height_at(p.x, p.y)
    }

    /// Per point: at most `clearance` above the ground surface.
    pub fn flags(&self, points: &[DVec3], clearance: f64) -> Vec<bool> {
        points
            .iter()
            .map(|&p| self.height_above(p) <= clearance)
            .collect()
    }

    /// Grid size in cells (x, y).
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Cell size \[m\].
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// x-y of the grid's minimum corner.
    pub fn min_corner(&self) -> DVec2 {
        self.min + DVec2::new(self.offset[0] as f64, self.offset[1] as f64) * self.cell
    }

    /// Lattice index of cell `(0, 0)`: zero except for [`GroundSurface::estimate_in`].
    pub fn offset(&self) -> [i64; 2] {
        self.offset
    }

    /// Ground height per cell, row-major (y outer, x inner).
    pub fn heights(&self) -> &[f64] {
        &self.heights
    }
}

fn validate(p: &GroundParams) -> Result<(), GroundError> {
    let positive = |name, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(GroundError::Parameter {
                name,
                why: format!("must be a positive length in metres, got {v}"),
            })
        }
    };
    positive("cell", p.cell)?;
    positive("radius", p.radius)?;
    positive("window", p.window)?;
    if !(0.0..=1.0).contains(&p.quantile) {
        return Err(GroundError::Parameter {
            name: "quantile",
            why: format!("must be in [0, 1], got {}", p.quantile),
        });
    }
    if p.window / p.cell > 1e6 {
        return Err(GroundError::Parameter {
            name: "window",
            why: format!(
                "{} m is more than a million cells of {} m",
                p.window, p.cell
            ),
        });
    }
    Ok(())
}

#[derive(Clone, Copy, PartialEq)]
enum Morph {
    /// min over the footprint of f(x + d) + a·d² (empty cells, +∞, are ignored).
    Erode,
    /// max over the footprint of g(x − d) − a·d² (cells without a value, +∞, are ignored).
    Dilate,
}

/// The separable 2-D paraboloid erosion or dilation: rows, then columns.
fn morph_2d(values: &[f64], nx: usize, ny: usize, reach: usize, a: f64, op: Morph) -> Vec<f64> {
    let mut rows = vec![f64::INFINITY; values.len()];
    for (src, dst) in values.chunks_exact(nx).zip(rows.chunks_exact_mut(nx)) {
        morph_1d(src, dst, reach, a, op);
    }
    let mut out = vec![f64::INFINITY; values.len()];
    let mut column = vec![0.0; ny];
    let mut result = vec![0.0; ny];
    for i in 0..nx {
        for (j, c) in column.iter_mut().enumerate() {
            *c = rows[j * nx + i];
        }
        morph_1d(&column, &mut result, reach, a, op);
        for (j, r) in result.iter().enumerate() {
            out[j * nx + i] = *r;
        }
    }
    out
}

/// One line of [`morph_2d`]; `+∞` marks "no value" in input and output.
///
/// Each output is the extremum of the candidates `v ± a·d²` in its window, scanned left to
/// right (a candidate replaces the best only if strictly better). The scan is cut to the
/// offsets that can still win: two candidates bound the result (the centre's own and that of
/// the window's most extreme value `m`, found by a sliding-window pass), and a candidate at
/// offset d is at best `fl(m ± fl(fl(a·d)·d))` (rounding is monotone), so the offsets where that
/// is strictly worse than the bound are skipped. What remains is reduced in independent lanes
/// (min and max of numbers do not depend on the order; only a zero's sign can, and a zero
/// result is rescanned in order). The result is bit for bit the definition's scan
/// (property-tested against it, ties and signed zeros included).
fn morph_1d(src: &[f64], dst: &mut [f64], reach: usize, a: f64, op: Morph) {
    let n = src.len();
    let extremes = window_extremes(src, reach, op);
    // The drop a·d·d per offset d = 0 ..= reach (as the definition rounds it), and reversed,
    // so that both halves of a window are plain slices side by side with their drops.
    let drops: Vec<f64> = (0..=reach)
        .map(|d| candidate(0.0, d, a, Morph::Erode))
        .collect();
    let reversed: Vec<f64> = drops.iter().rev().copied().collect();
    for (i, (d, (bound, at))) in dst.iter_mut().zip(extremes).enumerate() {
        if !bound.is_finite() {
            // No valued cell in the window (erosion: +∞; dilation: −∞): no value.
            *d = f64::INFINITY;
            continue;
        }
        // Two candidates the result is at least as good as: the centre's own and the one of
        // the window's extreme value.
        let centre = src.get(i).copied().unwrap_or(f64::INFINITY);
        let reached = candidate(bound, at.abs_diff(i), a, op);
        let own = match op {
            Morph::Erode => candidate(centre, 0, a, op).min(reached),
            Morph::Dilate if centre == f64::INFINITY => reached,
            Morph::Dilate => candidate(centre, 0, a, op).max(reached),
        };
        let cut = useful_reach(own, bound, reach, a, op);
        let (lo, hi) = (i.saturating_sub(cut), (i + cut).min(n - 1));
        // Left half k = lo .. i (offsets i − lo down to 1), right half k = i ..= hi (0 up).
        let left = src.get(lo..i).unwrap_or(&[]);
        let left_drops = reversed.get(reach - (i - lo)..reach).unwrap_or(&[]);
        let right = src.get(i..=hi).unwrap_or(&[]);
        let right_drops = drops.get(..=hi - i).unwrap_or(&[]);
        let best = better_of(
            extreme_in_lanes(left, left_drops, op),
            extreme_in_lanes(right, right_drops, op),
            op,
        );
        *d = if best == 0.0 {
            // ±0: equal as numbers, not as bits; the left-to-right scan decides the sign.
            scan_in_order(src.get(lo..=hi).unwrap_or(&[]), lo, i, a, op)
        } else if best == f64::NEG_INFINITY {
            f64::INFINITY
        } else {
            best
        };
    }
}

/// The extreme candidate of `values` with their `drops` (erosion: min of v + drop; dilation:
/// max of v − drop over valued cells, −∞ if none), in independent lanes the compiler can
/// vectorise. Its value equals the in-order scan's (min and max of numbers are order-free);
/// only the sign of a zero result may differ, which the caller settles.
fn extreme_in_lanes(values: &[f64], drops: &[f64], op: Morph) -> f64 {
    const LANES: usize = 4;
    let start = match op {
        Morph::Erode => f64::INFINITY,
        Morph::Dilate => f64::NEG_INFINITY,
    };
    let mut acc = [start; LANES];
    let whole = values.chunks_exact(LANES).zip(drops.chunks_exact(LANES));
    let rest = values
        .chunks_exact(LANES)
        .remainder()
        .iter()
        .zip(drops.chunks_exact(LANES).remainder());
    match op {
        Morph::Erode => {
            for (v, d) in whole {
                for l in 0..LANES {
                    let c = v[l] + d[l];
                    acc[l] = if c < acc[l] { c } else { acc[l] };
                }
            }
            for (v, d) in rest {
                let c = v + d;
                acc[0] = if c < acc[0] { c } else { acc[0] };
            }
        }
        Morph::Dilate => {
            for (v, d) in whole {
                for l in 0..LANES {
                    // A missing value (+∞) is no candidate.
                    let c = if v[l] == f64::INFINITY {
                        f64::NEG_INFINITY
                    } else {
                        v[l] - d[l]
                    };
                    acc[l] = if c > acc[l] { c } else { acc[l] };
                }
            }
            for (v, d) in rest {
                if *v != f64::INFINITY {
                    let c = v - d;
                    acc[0] = if c > acc[0] { c } else { acc[0] };
                }
            }
        }
    }
    acc.iter().fold(start, |b, &c| better_of(b, c, op))
}

/// The definition's scan over `window` (cells `lo ..`) for the cell `i`: left to right, a
/// candidate replaces the best only if strictly better.
fn scan_in_order(window: &[f64], lo: usize, i: usize, a: f64, op: Morph) -> f64 {
    let mut best = match op {
        Morph::Erode => f64::INFINITY,
        Morph::Dilate => f64::NEG_INFINITY,
    };
    for (k, &v) in (lo..).zip(window) {
        if op == Morph::Dilate && v == f64::INFINITY {
            continue;
        }
        let c = candidate(v, k.abs_diff(i), a, op);
        let better = match op {
            Morph::Erode => c < best,
            Morph::Dilate => c > best,
        };
        if better {
            best = c;
        }
    }
    if best == f64::NEG_INFINITY {
        f64::INFINITY
    } else {
        best
    }
}

/// The better of two candidates: the smaller (erosion) or larger (dilation); `a` on a tie.
fn better_of(a: f64, b: f64, op: Morph) -> f64 {
    match op {
        Morph::Erode if b < a => b,
        Morph::Dilate if b > a => b,
        _ => a,
    }
}

/// The candidate of value `v` at `offset`, rounded as the scan forms it.
fn candidate(v: f64, offset: usize, a: f64, op: Morph) -> f64 {
    let d = offset as f64;
    match op {
        Morph::Erode => v + a * d * d,
        Morph::Dilate => v - a * d * d,
    }
}

/// The largest offset (≤ `reach`) at which a candidate can still equal or beat `own`, a
/// candidate of the window, given the window's most extreme value `bound`: beyond it every
/// candidate is strictly worse than one already in the scan, so cutting there changes nothing.
fn useful_reach(own: f64, bound: f64, reach: usize, a: f64, op: Morph) -> usize {
    if !own.is_finite() || a <= 0.0 {
        return reach;
    }
    let hopeless = |d: usize| {
        let best_possible = candidate(bound, d, a, op);
        match op {
            Morph::Erode => best_possible > own,
            Morph::Dilate => best_possible < own,
        }
    };
    // A guess from the real-valued bound, then exact checks of the rounded one around it
    // (`hopeless` is monotone in d: once true, true beyond).
    let guess = ((own - bound).abs() / a).sqrt().floor();
    let mut cut = if guess.is_finite() && guess < reach as f64 {
        guess as usize
    } else {
        return reach;
    };
    while cut > 0 && hopeless(cut) {
        cut -= 1;
    }
    while cut < reach && !hopeless(cut + 1) {
        cut += 1;
    }
    cut
}

/// Per position, the most extreme value the window `i − reach ..= i + reach` holds and where:
/// its minimum for erosion (+∞ if it holds none), its maximum over valued cells for dilation
/// (−∞ if none).
/// A monotone deque: O(n) whatever the reach.
fn window_extremes(src: &[f64], reach: usize, op: Morph) -> Vec<(f64, usize)> {
    let n = src.len();
    let valued = |v: f64| op == Morph::Erode || v != f64::INFINITY;
    // `dominates(a, b)`: a is at least as extreme as b, so b can never be a window's extreme
    // while a is in the window.
    let dominates = |a: f64, b: f64| match op {
        Morph::Erode => a <= b,
        Morph::Dilate => a >= b,
    };
    let empty = match op {
        Morph::Erode => f64::INFINITY,
        Morph::Dilate => f64::NEG_INFINITY,
    };
    let mut out = Vec::with_capacity(n);
    let mut deque: VecDeque<usize> = VecDeque::new();
    let mut next = 0; // the next index to enter the deque
    for i in 0..n {
        let hi = (i + reach).min(n - 1);
        while next <= hi {
            let v = src.get(next).copied().unwrap_or(empty);
            if valued(v) {
                while deque
                    .back()
                    .is_some_and(|&b| dominates(v, src.get(b).copied().unwrap_or(empty)))
                {
                    deque.pop_back();
                }
                deque.push_back(next);
            }
            next += 1;
        }
        let lo = i.saturating_sub(reach);
        while deque.front().is_some_and(|&f| f < lo) {
            deque.pop_front();
        }
        out.push(
            deque
                .front()
                .and_then(|&f| src.get(f).map(|v| (*v, f)))
                .unwrap_or((empty, i)),
        );
    }
    out
}

/// Gives every cell without a value (+∞) the value of its nearest valued cell (4-neighbour
/// breadth-first search from all valued cells, seeded in index order: deterministic).
fn fill_nearest(values: &mut [f64], nx: usize, ny: usize) {
    let mut queue: VecDeque<usize> = (0..values.len())
        .filter(|&k| values[k] != f64::INFINITY)
        .collect();
    while let Some(k) = queue.pop_front() {
        let (i, j) = (k % nx, k / nx);
        let v = values[k];
        let mut visit = |n: usize| {
            if values[n] == f64::INFINITY {
                values[n] = v;
                queue.push_back(n);
            }
        };
        if i > 0 {
            visit(k - 1);
        }
        if i + 1 < nx {
            visit(k + 1);
        }
        if j > 0 {
            visit(k - nx);
        }
        if j + 1 < ny {
            visit(k + nx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The definition, candidate by candidate: the reference `morph_1d` must equal bit for bit.
    fn morph_1d_reference(src: &[f64], reach: usize, a: f64, op: Morph) -> Vec<f64> {
        (0..src.len())
            .map(|i| {
                let (lo, hi) = (i.saturating_sub(reach), (i + reach).min(src.len() - 1));
                let candidates = (lo..=hi).filter(|&k| src[k] != f64::INFINITY).map(|k| {
                    let offset = k.abs_diff(i) as f64;
                    match op {
                        Morph::Erode => src[k] + a * offset * offset,
                        Morph::Dilate => src[k] - a * offset * offset,
                    }
                });
                // Left to right, a candidate replaces the best only if strictly better: of
                // equal ones (±0) the leftmost stays.
                let better = |c: f64, b: f64| match op {
                    Morph::Erode => c < b,
                    Morph::Dilate => c > b,
                };
                candidates
                    .fold(None, |b: Option<f64>, c| match b {
                        Some(b) if !better(c, b) => Some(b),
                        _ => Some(c),
                    })
                    .unwrap_or(f64::INFINITY)
            })
            .collect()
    }

    proptest! {
        #[test]
        fn morph_1d_equals_its_definition(
            // Exact ties and signed zeros included: equal candidates must resolve as the
            // left-to-right definition does.
            values in proptest::collection::vec(
                prop_oneof![Just(f64::INFINITY), Just(0.0), Just(-0.0), Just(1.0), -5.0f64..5.0],
                1..80,
            ),
            reach in 0usize..40,
            a in prop_oneof![Just(0.0), Just(0.25), 0.0f64..3.0],
        ) {
            for op in [Morph::Erode, Morph::Dilate] {
                let mut out = vec![0.0; values.len()];
                morph_1d(&values, &mut out, reach, a, op);
                let expected = morph_1d_reference(&values, reach, a, op);
                prop_assert_eq!(
                    out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    expected.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                );
            }
        }
    }

    #[test]
    fn errors_name_the_fault() {
        let p = GroundParams::default();
        assert_eq!(GroundSurface::estimate(&[], &p), Err(GroundError::Empty));
        let bad = [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0)];
        assert_eq!(
            GroundSurface::estimate(&bad, &p),
            Err(GroundError::NonFinite { index: 1 })
        );
        let e =
            GroundSurface::estimate(&[DVec3::ZERO], &GroundParams { cell: -1.0, ..p }).unwrap_err();
        assert!(e.to_string().contains("ground.cell"), "{e}");
        let far = [DVec3::ZERO, DVec3::new(1e9, 1e9, 0.0)];
        assert!(matches!(
            GroundSurface::estimate(&far, &p),
            Err(GroundError::TooManyCells { .. })
        ));
    }

    #[test]
    fn single_point_gives_a_flat_ground_at_its_height() {
        let g = GroundSurface::estimate(&[DVec3::new(1.0, 2.0, 0.3)], &GroundParams::default())
            .unwrap();
        assert_eq!(g.dims(), (1, 1));
        assert_eq!(g.height_at(5.0, -3.0), 0.3);
    }

    #[test]
    fn holes_are_filled_from_the_nearest_cell() {
        let mut v = vec![f64::INFINITY; 9];
        v[0] = 1.0;
        v[8] = 2.0;
        fill_nearest(&mut v, 3, 3);
        assert!(v.iter().all(|x| x.is_finite()));
        assert_eq!(v[1], 1.0);
        assert_eq!(v[7], 2.0);
    }

    #[test]
    fn one_dimensional_opening_reproduces_a_line_and_cuts_a_spike() {
        let line: Vec<f64> = (0..20).map(|i| 0.3 * f64::from(i)).collect();
        let mut eroded = vec![0.0; 20];
        let mut opened = vec![0.0; 20];
        morph_1d(&line, &mut eroded, 4, 0.01, Morph::Erode);
        morph_1d(&eroded, &mut opened, 4, 0.01, Morph::Dilate);
        // Away from the ends (within the reach of an end the line looks like a crest: the
        // estimator pads the grid for that reason).
        for (a, b) in line.iter().zip(&opened).skip(4).take(12) {
            assert!((a - b).abs() < 1e-12);
        }
        let mut spike = vec![0.0; 20];
        spike[10] = 5.0;
        morph_1d(&spike, &mut eroded, 4, 0.01, Morph::Erode);
        morph_1d(&eroded, &mut opened, 4, 0.01, Morph::Dilate);
        assert!(opened[10] < 0.1);
    }
}
