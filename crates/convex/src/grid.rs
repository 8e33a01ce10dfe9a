//! Fixed-radius neighbour search on a uniform grid, for the curvature stage.
//!
//! Every point of the curvature stage asks for *all* neighbours within one fixed radius, and there
//! are ~250 of them at the thesis's parameters. A k-d tree answers that in ~3–5 µs per point; a
//! uniform grid whose points are stored sorted by cell (counting sort) answers it by scanning a
//! few contiguous runs of memory with a squared-distance test, which is several times cheaper and
//! needs no tree traversal at all.
//!
//! Cells are `radius / CELLS_PER_RADIUS` wide, so the neighbours of a point lie in the
//! `(2·CELLS_PER_RADIUS + 1)³` cells around its own. Cells are numbered x fastest, so the cells
//! of one (y, z) row are adjacent in the sorted array: a query scans `(2·CELLS_PER_RADIUS + 1)²`
//! contiguous runs.

use std::ops::Range;

use glam::DVec3;

/// Cells per neighbourhood radius: cells of r/2, at most 5×5 rows of 5 cells scanned. 1 and 3
/// measured within noise of 2 on the bench terrain.
const CELLS_PER_RADIUS: usize = 2;

/// Relative widening of the cells beyond `radius / CELLS_PER_RADIUS`.
///
/// Cell indices are `floor((p − min)·(1/cell))` in floating point. Two points at most `radius`
/// apart must land at most `CELLS_PER_RADIUS` cells apart even after rounding; the widening
/// leaves a gap of ~2⁻¹² cells, far more than the rounding error of the index (≤ ~2⁻¹⁶ cells for
/// the largest grid [`MAX_CELLS_PER_POINT`] allows; `p − min` is exact or off by at most
/// ~2⁻⁵² of the extent), so no neighbour can be missed.
const CELL_MARGIN: f64 = 1.0 / 4096.0;

/// Largest number of grid cells per point (plus [`MIN_CELL_BUDGET`]) before the cells are made
/// coarser. A terrain map fills its bounding box sparsely (a surface in a volume); a huge, sparse
/// cloud with a tiny radius would otherwise allocate an unbounded dense grid. Coarser cells keep
/// the search exact, only slower.
const MAX_CELLS_PER_POINT: usize = 8;

/// Cell budget that any cloud may use, however small.
const MIN_CELL_BUDGET: usize = 1 << 16;

/// Points sorted by grid cell, with the cell boundaries.
pub(crate) struct Grid {
    /// Minimum corner of the bounding box.
    origin: DVec3,
    /// Reciprocal cell width.
    inv_cell: f64,
    /// Cells along x, y, z.
    dims: [usize; 3],
    /// Cells scanned on either side of a point's own cell along each axis.
    reach: usize,
    /// `starts[c]..starts[c + 1]` are the slots of cell `c` in `sorted`; `cells + 1` entries.
    starts: Vec<u32>,
    /// The positions, sorted by cell; within a cell in input order.
    sorted: Vec<DVec3>,
    /// Input index of each slot of `sorted`.
    order: Vec<u32>,
}

impl Grid {
    /// Builds the grid for neighbour queries within `radius` (> 0, finite). The points must be
    /// finite and bounded and at most `u32::MAX` many (checked by the caller).
    pub(crate) fn new(points: &[DVec3], radius: f64) -> Self {
        let (min, max) = points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let budget = points
            .len()
            .saturating_mul(MAX_CELLS_PER_POINT)
            .saturating_add(MIN_CELL_BUDGET);
        let mut cell = radius / CELLS_PER_RADIUS as f64 * (1.0 + CELL_MARGIN);
        let mut reach = CELLS_PER_RADIUS;
        let mut dims = axis_cells(min, max, cell);
        // Too many cells for the points: double the cells until the grid fits. At cells of ≥ r a
        // reach of one cell suffices.
        while dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
            .map_or(true, |n| n > budget)
        {
            cell *= 2.0;
            reach = reach.div_ceil(2);
            dims = axis_cells(min, max, cell);
        }
        let inv_cell = 1.0 / cell;
        let [nx, ny, nz] = dims;
        let cell_of = |p: DVec3| -> usize {
            let [x, y, z] = index3(p, min, inv_cell, dims);
            (z * ny + y) * nx + x
        };

        // Counting sort by cell: stable, so each cell keeps input order and the layout (hence
        // every floating-point sum over neighbours) is deterministic.
        let cells = nx * ny * nz;
        let mut starts = vec![0u32; cells + 1];
        let ids: Vec<usize> = points.iter().map(|&p| cell_of(p)).collect();
        for &id in &ids {
            starts[id + 1] += 1;
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        let mut next: Vec<u32> = starts[..cells].to_vec();
        let mut sorted = vec![DVec3::ZERO; points.len()];
        let mut order = vec![0u32; points.len()];
        for (index, (&id, &p)) in ids.iter().zip(points).enumerate() {
            let slot = next[id] as usize;
            next[id] += 1;
            sorted[slot] = p;
            // The caller guarantees at most u32::MAX points.
            order[slot] = index as u32;
        }
        Self {
            origin: min,
            inv_cell,
            dims,
            reach,
            starts,
            sorted,
            order,
        }
    }

    /// The positions in cell order.
    pub(crate) fn sorted(&self) -> &[DVec3] {
        &self.sorted
    }

    /// Input index of each slot of [`Grid::sorted`].
    pub(crate) fn order(&self) -> &[u32] {
        &self.order
    }

    /// Calls `scan` with every contiguous run of slots of [`Grid::sorted`] that may hold
    /// neighbours of `point` (within the radius the grid was built for); the caller applies the
    /// exact distance test. Runs come in a fixed order, so results are deterministic.
    ///
    /// (Trimming each row to the ball's chord and skipping rows the ball misses was tried: ~1 %
    /// fewer instructions on the bench terrain and slower in wall time, so the scan stays simple.)
    pub(crate) fn for_each_candidate_run(&self, point: DVec3, mut scan: impl FnMut(Range<usize>)) {
        let [nx, ny, nz] = self.dims;
        let [x, y, z] = index3(point, self.origin, self.inv_cell, self.dims);
        let r = self.reach;
        let (x0, x1) = (x.saturating_sub(r), (x + r).min(nx - 1));
        for cz in z.saturating_sub(r)..=(z + r).min(nz - 1) {
            for cy in y.saturating_sub(r)..=(y + r).min(ny - 1) {
                let row = (cz * ny + cy) * nx;
                let begin = self.starts[row + x0] as usize;
                let end = self.starts[row + x1 + 1] as usize;
                scan(begin..end);
            }
        }
    }
}

/// Number of cells along each axis for a bounding box and a cell width (at least 1 each).
fn axis_cells(min: DVec3, max: DVec3, cell: f64) -> [usize; 3] {
    let inv_cell = 1.0 / cell;
    // `as usize` saturates; the budget check rejects absurd sizes.
    ((max - min) * inv_cell)
        .floor()
        .to_array()
        .map(|n| (n as usize).saturating_add(1))
}

/// Cell coordinates of `p`, clamped into the grid.
fn index3(p: DVec3, origin: DVec3, inv_cell: f64, dims: [usize; 3]) -> [usize; 3] {
    let local = (p - origin).to_array();
    std::array::from_fn(|axis| axis_index(local[axis], inv_cell, dims[axis]))
}

/// Cell index along one axis of a coordinate relative to the grid origin, clamped to `0..cells`.
/// Monotone in `local`, which the neighbour search relies on (see [`CELL_MARGIN`]).
fn axis_index(local: f64, inv_cell: f64, cells: usize) -> usize {
    // Points inside the bounding box give 0 ≤ index ≤ cells − 1; clamping only guards rounding.
    ((local * inv_cell).floor().max(0.0) as usize).min(cells - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Input indices of the points within `radius` of `point`, through the grid, sorted.
    fn grid_neighbours(grid: &Grid, point: DVec3, radius: f64) -> Vec<u32> {
        let mut found = Vec::new();
        grid.for_each_candidate_run(point, |slots| {
            for slot in slots {
                if (grid.sorted()[slot] - point).length_squared() <= radius * radius {
                    found.push(grid.order()[slot]);
                }
            }
        });
        found.sort_unstable();
        found
    }

    fn brute_force(points: &[DVec3], point: DVec3, radius: f64) -> Vec<u32> {
        (0..points.len() as u32)
            .filter(|&i| (points[i as usize] - point).length_squared() <= radius * radius)
            .collect()
    }

    /// Deterministic pseudo-random cloud (xorshift), clustered on a few cell boundaries.
    fn cloud(count: usize, extent: f64, seed: u64) -> Vec<DVec3> {
        let mut state = seed;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..count)
            .map(|_| DVec3::new(next(), next(), next() * 0.3) * extent)
            .collect()
    }

    #[test]
    fn finds_exactly_the_brute_force_neighbours() {
        for (radius, extent) in [(0.09, 1.0), (0.05, 0.3), (0.5, 0.4), (0.01, 2.0)] {
            let points = cloud(2000, extent, 0x9e37_79b9_7f4a_7c15);
            let grid = Grid::new(&points, radius);
            for &p in points.iter().step_by(7) {
                assert_eq!(
                    grid_neighbours(&grid, p, radius),
                    brute_force(&points, p, radius)
                );
            }
        }
    }

    #[test]
    fn neighbours_exactly_at_the_radius_are_found() {
        // A 1 cm lattice queried at exactly 3 cm: grid distances hit the radius exactly, and the
        // cell boundaries (r/2 = 1.5 cm) fall between lattice points and on them.
        let points: Vec<DVec3> = (0..20)
            .flat_map(|i| (0..20).map(move |j| DVec3::new(f64::from(i), f64::from(j), 0.0) * 0.01))
            .collect();
        let grid = Grid::new(&points, 0.03);
        for &p in &points {
            assert_eq!(
                grid_neighbours(&grid, p, 0.03),
                brute_force(&points, p, 0.03)
            );
        }
    }

    #[test]
    fn huge_sparse_cloud_coarsens_the_grid_and_stays_exact() {
        // Two clusters 1e6 m apart with a 1 cm radius: a dense grid would need ~10^24 cells.
        let mut points = cloud(300, 0.05, 7);
        points.extend(cloud(300, 0.05, 11).iter().map(|&p| p + DVec3::splat(1e6)));
        let grid = Grid::new(&points, 0.01);
        assert!(grid.starts.len() <= points.len() * MAX_CELLS_PER_POINT + MIN_CELL_BUDGET + 1);
        for &p in &points {
            assert_eq!(
                grid_neighbours(&grid, p, 0.01),
                brute_force(&points, p, 0.01)
            );
        }
    }

    #[test]
    fn single_and_coincident_points() {
        let points = vec![DVec3::splat(-3.0); 5];
        let grid = Grid::new(&points, 0.1);
        assert_eq!(grid.order(), &[0, 1, 2, 3, 4]);
        assert_eq!(grid_neighbours(&grid, points[0], 0.1), vec![0, 1, 2, 3, 4]);
    }
}
