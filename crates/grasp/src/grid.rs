//! A uniform 3-D grid for fixed-radius neighbour queries: points sorted by cell, an index from
//! cell to its run. Queries visit the cells in a fixed order and the points of a cell in sorted
//! order, so every sum over a neighbourhood is computed in the same order on every run.
//!
//! The index is a dense array over the cells' bounding box when that box is small (a terrain
//! patch: a few cells per point), else the sorted cell keys searched by bisection (hostile or
//! very sparse extents cannot make it allocate more than the points do).

use glam::DVec3;

use crate::GraspError;

/// Largest |coordinate / cell| the grid accepts (keeps cell keys far inside `i64`).
const MAX_CELL_INDEX: f64 = 1e15;
/// Cells per query radius: 2 visits 5³ cells of half the radius, a third less volume than 3³
/// cells of the full radius.
const CELLS_PER_RADIUS: i64 = 2;
/// The dense index may have this many cells per point (plus [`DENSE_MIN_CELLS`]).
const DENSE_CELLS_PER_POINT: usize = 8;
/// Cells a dense index may always have.
const DENSE_MIN_CELLS: usize = 1 << 16;
/// Marks an empty cell of the dense index.
const EMPTY: u32 = u32::MAX;

/// The points of one cell: a range of `sorted` and their bounding box.
#[derive(Debug, Clone, Copy)]
struct Run {
    start: usize,
    end: usize,
    lo: DVec3,
    hi: DVec3,
}

#[derive(Debug, Clone)]
enum CellIndex {
    /// Run number per cell of the box `origin + [0, dims)`, x fastest.
    Dense {
        origin: [i64; 3],
        dims: [i64; 3],
        cells: Vec<u32>,
    },
    /// The run's cell keys, ascending (runs are in key order).
    Sparse { keys: Vec<[i64; 3]> },
}

#[derive(Debug, Clone)]
pub(crate) struct NeighbourGrid {
    cell: f64,
    /// Points sorted by cell key.
    sorted: Vec<DVec3>,
    /// One run per occupied cell, in key order.
    runs: Vec<Run>,
    index: CellIndex,
}

fn key(p: DVec3, cell: f64) -> Option<[i64; 3]> {
    let k = (p / cell).floor();
    if k.is_finite() && k.abs().max_element() <= MAX_CELL_INDEX {
        // In range by the check above: the casts are exact.
        Some([k.x as i64, k.y as i64, k.z as i64])
    } else {
        None
    }
}

/// The cloud's footprint across an `up` direction: the occupied cells of a square lattice in
/// the plane perpendicular to `up` (one grid cell edge wide), from the grid's occupied cells.
/// Tells a shadow (unseen surface with measured surface beyond it) from the end of the data.
#[derive(Debug, Clone)]
pub(crate) struct Footprint {
    cell: f64,
    e1: DVec3,
    e2: DVec3,
    /// Occupied cells, ascending.
    keys: Vec<[i64; 2]>,
}

impl Footprint {
    /// The footprint of `grid` across `up` (unit).
    pub(crate) fn new(grid: &NeighbourGrid, up: DVec3) -> Self {
        let seed = if up.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let e1 = (seed - seed.dot(up) * up).normalize();
        let e2 = up.cross(e1);
        let cell = grid.cell;
        let mut keys: Vec<[i64; 2]> = grid
            .runs
            .iter()
            .filter_map(|run| Self::key_of(cell, e1, e2, (run.lo + run.hi) / 2.0))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        Self { cell, e1, e2, keys }
    }

    fn key_of(cell: f64, e1: DVec3, e2: DVec3, p: DVec3) -> Option<[i64; 2]> {
        let (a, b) = ((p.dot(e1) / cell).floor(), (p.dot(e2) / cell).floor());
        (a.is_finite() && b.is_finite() && a.abs().max(b.abs()) <= MAX_CELL_INDEX)
            .then_some([a as i64, b as i64])
    }

    /// Whether the cloud has points in the footprint cell of `p`.
    pub(crate) fn covers(&self, p: DVec3) -> bool {
        Self::key_of(self.cell, self.e1, self.e2, p)
            .is_some_and(|k| self.keys.binary_search(&k).is_ok())
    }
}

impl NeighbourGrid {
    /// Builds the grid for queries up to `radius`, with cell edge `radius / CELLS_PER_RADIUS`
    /// (a query looks at the (2·CELLS_PER_RADIUS + 1)³ cells around its centre).
    pub(crate) fn new(points: &[DVec3], radius: f64) -> Result<Self, GraspError> {
        let radius = radius / CELLS_PER_RADIUS as f64;
        let mut keyed = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            let k = key(*p, radius).ok_or_else(|| GraspError::Points {
                index: i,
                reason: format!("coordinate {p} is not finite or too large"),
            })?;
            keyed.push((k, i));
        }
        // Within a cell, order by position (not input index), so that the visiting order, and
        // with it every floating-point sum, does not depend on the order of the input.
        keyed.sort_unstable_by(|(ka, ia), (kb, ib)| {
            let pa = points.get(*ia).copied().unwrap_or(DVec3::ZERO);
            let pb = points.get(*ib).copied().unwrap_or(DVec3::ZERO);
            ka.cmp(kb)
                .then(pa.x.total_cmp(&pb.x))
                .then(pa.y.total_cmp(&pb.y))
                .then(pa.z.total_cmp(&pb.z))
                .then(ia.cmp(ib))
        });
        let mut sorted = Vec::with_capacity(points.len());
        let mut runs = Vec::new();
        let mut keys = Vec::new();
        let mut start = 0;
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for (n, (k, i)) in keyed.iter().enumerate() {
            if let Some(p) = points.get(*i) {
                sorted.push(*p);
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            let next = keyed.get(n + 1).map(|(k2, _)| k2);
            if next != Some(k) {
                runs.push(Run {
                    start,
                    end: n + 1,
                    lo,
                    hi,
                });
                keys.push(*k);
                start = n + 1;
                (lo, hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            }
        }
        let index = Self::dense_index(&keys, points.len()).unwrap_or(CellIndex::Sparse { keys });
        Ok(Self {
            cell: radius,
            sorted,
            runs,
            index,
        })
    }

    /// The dense index, when the keys' bounding box has few enough cells.
    fn dense_index(keys: &[[i64; 3]], points: usize) -> Option<CellIndex> {
        let first = keys.first()?;
        let (mut lo, mut hi) = (*first, *first);
        for k in keys {
            for a in 0..3 {
                lo[a] = lo[a].min(k[a]);
                hi[a] = hi[a].max(k[a]);
            }
        }
        let budget = points
            .saturating_mul(DENSE_CELLS_PER_POINT)
            .saturating_add(DENSE_MIN_CELLS);
        let dims = [hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1];
        let total = dims.iter().try_fold(1usize, |acc, d| {
            acc.checked_mul(usize::try_from(*d).ok()?)
                .filter(|t| *t <= budget)
        })?;
        let mut cells = vec![EMPTY; total];
        for (run, k) in keys.iter().enumerate() {
            let id = (k[0] - lo[0]) + dims[0] * ((k[1] - lo[1]) + dims[1] * (k[2] - lo[2]));
            let slot = cells.get_mut(usize::try_from(id).ok()?)?;
            *slot = u32::try_from(run).ok()?;
        }
        Some(CellIndex::Dense {
            origin: lo,
            dims,
            cells,
        })
    }

    /// A lower bound of `(q − origin)·direction` over every point q within `radius` of
    /// `centre` (from the bounding boxes of the cells in reach; +∞ when there are none).
    pub(crate) fn lower_bound_along(
        &self,
        centre: DVec3,
        radius: f64,
        origin: DVec3,
        direction: DVec3,
    ) -> f64 {
        let Some(k) = key(centre, self.cell) else {
            return f64::INFINITY;
        };
        let reach = ((radius / self.cell).ceil() as i64).clamp(0, CELLS_PER_RADIUS);
        let offset = origin.dot(direction);
        let mut bound = f64::INFINITY;
        let block = [
            [k[0] - reach, k[1] - reach, k[2] - reach],
            [k[0] + reach, k[1] + reach, k[2] + reach],
        ];
        self.for_each_run_in_box(block, |run| {
            let a = run.lo * direction;
            let b = run.hi * direction;
            bound = bound.min(a.min(b).element_sum() - offset);
        });
        bound
    }

    /// Appends to `out` every point within `radius` (≤ twice the cell edge) of `centre`,
    /// inclusive, in a deterministic order (cells in key order, points in sorted order).
    /// A centre outside the grid's key range finds nothing.
    ///
    /// Gathering into a buffer, rather than calling back per point, lets the caller's sums run
    /// in a tight loop over a slice with the accumulators in registers, and copies the runs
    /// wholly inside the ball in one `memcpy`.
    pub(crate) fn gather_within(&self, centre: DVec3, radius: f64, out: &mut Vec<DVec3>) {
        let Some(cells) = self.key_box(centre, radius) else {
            return;
        };
        let r2 = radius * radius;
        let margin = radius + 1e-9 * (radius + centre.x.abs());
        let (x_lo, x_hi) = (centre.x - margin, centre.x + margin);
        self.for_each_run_in_box(cells, |run| {
            // The run's bounding box decides for all its points when it lies wholly outside
            // or inside the ball (exact: the per-point test would agree).
            let nearest = centre.clamp(run.lo, run.hi) - centre;
            if nearest.length_squared() > r2 {
                return;
            }
            let farthest = (run.lo - centre).abs().max((run.hi - centre).abs());
            let points = self.sorted.get(run.start..run.end).unwrap_or(&[]);
            if farthest.length_squared() <= r2 {
                out.extend_from_slice(points);
                return;
            }
            // A run is sorted by x first: only its slice within the ball's x extent can pass
            // (the margin keeps the cut exact: beyond it the per-point test fails by far more
            // than its rounding).
            let first = points.partition_point(|p| p.x < x_lo);
            let points = points.get(first..).unwrap_or(&[]);
            let end = points.partition_point(|p| p.x <= x_hi);
            let points = points.get(..end).unwrap_or(&[]);
            out.reserve(points.len());
            for p in points {
                if (*p - centre).length_squared() <= r2 {
                    out.push(*p);
                }
            }
        });
    }

    /// Calls `f` on the run of every occupied cell of the inclusive key box `[lo, hi]`, in key
    /// order (z, then y, then x ascending). The dense index reads each row of the box as one
    /// slice.
    #[inline]
    fn for_each_run_in_box(&self, [lo, hi]: [[i64; 3]; 2], mut f: impl FnMut(&Run)) {
        match &self.index {
            CellIndex::Dense {
                origin,
                dims,
                cells,
            } => {
                // The box in the index's coordinates, clipped to it.
                let clip = |axis: usize| {
                    let a = (lo[axis] - origin[axis]).max(0);
                    let b = (hi[axis] - origin[axis]).min(dims[axis] - 1);
                    (a, b)
                };
                let ((x0, x1), (y0, y1), (z0, z1)) = (clip(0), clip(1), clip(2));
                if x0 > x1 {
                    return;
                }
                for z in z0..=z1 {
                    for y in y0..=y1 {
                        let base = x0 + dims[0] * (y + dims[1] * z);
                        let (Ok(start), Ok(len)) =
                            (usize::try_from(base), usize::try_from(x1 - x0 + 1))
                        else {
                            continue;
                        };
                        let row = cells.get(start..start + len).unwrap_or(&[]);
                        for &r in row {
                            if r != EMPTY {
                                if let Some(run) = self.runs.get(r as usize) {
                                    f(run);
                                }
                            }
                        }
                    }
                }
            }
            CellIndex::Sparse { keys } => {
                for z in lo[2]..=hi[2] {
                    for y in lo[1]..=hi[1] {
                        for x in lo[0]..=hi[0] {
                            let found = keys.binary_search(&[x, y, z]).ok();
                            if let Some(run) = found.and_then(|r| self.runs.get(r)) {
                                f(run);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The cell keys (inclusive box) that can hold points within `radius` of `centre`: the
    /// cells the ball's bounding box, widened by a rounding margin, touches, within the
    /// (2·CELLS_PER_RADIUS + 1)³ block around the centre's cell. `None` for a centre outside
    /// the key range.
    fn key_box(&self, centre: DVec3, radius: f64) -> Option<[[i64; 3]; 2]> {
        let k = key(centre, self.cell)?;
        let reach = ((radius / self.cell).ceil() as i64).clamp(0, CELLS_PER_RADIUS);
        // The margin keeps the cut exact: a point of a cell beyond it is farther than the
        // radius by far more than the rounding of its distance.
        let margin = DVec3::splat(radius + 1e-9 * (radius + centre.abs().max_element()));
        // `as` saturates; the clamp to the block keeps the keys in range.
        let a = ((centre - margin) / self.cell).floor().to_array();
        let b = ((centre + margin) / self.cell).floor().to_array();
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for axis in 0..3 {
            lo[axis] = (a[axis] as i64).max(k[axis] - reach);
            hi[axis] = (b[axis] as i64).min(k[axis] + reach);
        }
        Some([lo, hi])
    }

    /// Calls `f` on every point within `radius` of `centre`, in [`NeighbourGrid::gather_within`]'s
    /// order (the tests' reference form).
    #[cfg(test)]
    pub(crate) fn for_each_within(&self, centre: DVec3, radius: f64, f: impl FnMut(DVec3)) {
        let mut found = Vec::new();
        self.gather_within(centre, radius, &mut found);
        found.into_iter().for_each(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_points_within_the_radius() {
        let points: Vec<DVec3> = (0..1000)
            .map(|i| {
                let f = i as f64;
                DVec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin() * 0.5)
            })
            .collect();
        let grid = NeighbourGrid::new(&points, 0.3).unwrap();
        for c in [DVec3::ZERO, DVec3::new(0.5, -0.2, 0.1), DVec3::splat(3.0)] {
            let mut found = Vec::new();
            grid.for_each_within(c, 0.3, |p| found.push(p));
            let expected = points
                .iter()
                .filter(|p| (**p - c).length_squared() <= 0.09)
                .count();
            assert_eq!(found.len(), expected);
        }
    }

    #[test]
    fn lower_bound_is_below_every_point() {
        let points: Vec<DVec3> = (0..500)
            .map(|i| {
                let f = i as f64;
                DVec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin() * 0.5)
            })
            .collect();
        let grid = NeighbourGrid::new(&points, 0.4).unwrap();
        let n = DVec3::new(0.3, -0.2, 0.9).normalize();
        let o = DVec3::new(0.1, 0.2, -0.1);
        let c = DVec3::new(0.2, 0.1, 0.0);
        let bound = grid.lower_bound_along(c, 0.4, o, n);
        let mut lowest = f64::INFINITY;
        grid.for_each_within(c, 0.4, |p| lowest = lowest.min((p - o).dot(n)));
        assert!(bound <= lowest && bound.is_finite());
    }

    #[test]
    fn sparse_and_dense_indexes_agree() {
        // Two clusters 10⁹ cells apart force the sparse index; each cluster alone is dense.
        let cluster: Vec<DVec3> = (0..400)
            .map(|i| {
                let f = i as f64;
                DVec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin() * 0.5)
            })
            .collect();
        let far = DVec3::new(1e8, -3e8, 2e7);
        let mut both = cluster.clone();
        both.extend(cluster.iter().map(|p| *p + far));
        let dense = NeighbourGrid::new(&cluster, 0.3).unwrap();
        let sparse = NeighbourGrid::new(&both, 0.3).unwrap();
        assert!(matches!(dense.index, CellIndex::Dense { .. }));
        assert!(matches!(sparse.index, CellIndex::Sparse { .. }));
        for c in [DVec3::ZERO, DVec3::new(0.5, -0.2, 0.1)] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            dense.for_each_within(c, 0.3, |p| a.push(p));
            sparse.for_each_within(c, 0.3, |p| b.push(p));
            assert_eq!(a, b);
            let n = DVec3::new(0.3, -0.2, 0.9).normalize();
            assert_eq!(
                dense.lower_bound_along(c, 0.3, c, n),
                sparse.lower_bound_along(c, 0.3, c, n)
            );
        }
    }

    proptest::proptest! {
        /// The gather finds exactly the points within the radius, each once, in key order and
        /// sorted order within a cell: the order every neighbourhood sum is computed in.
        #[test]
        fn gather_equals_brute_force_in_key_order(
            raw in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -0.3f64..0.3), 1..300),
            centre in (-1.2f64..1.2, -1.2f64..1.2, -0.5f64..0.5),
            radius in 0.01f64..0.4,
            grid_radius in 0.4f64..0.8,
        ) {
            let points: Vec<DVec3> = raw.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
            let centre = DVec3::new(centre.0, centre.1, centre.2);
            let grid = NeighbourGrid::new(&points, grid_radius).unwrap();
            let mut found = Vec::new();
            grid.gather_within(centre, radius, &mut found);
            let mut expected: Vec<DVec3> = points
                .iter()
                .copied()
                .filter(|p| (*p - centre).length_squared() <= radius * radius)
                .collect();
            let cell = grid_radius / CELLS_PER_RADIUS as f64;
            expected.sort_by(|a, b| {
                let (ka, kb) = (key(*a, cell).unwrap(), key(*b, cell).unwrap());
                [ka[2], ka[1], ka[0]]
                    .cmp(&[kb[2], kb[1], kb[0]])
                    .then(a.x.total_cmp(&b.x))
                    .then(a.y.total_cmp(&b.y))
                    .then(a.z.total_cmp(&b.z))
            });
            proptest::prop_assert_eq!(found, expected);
        }
    }

    #[test]
    fn refuses_non_finite_points() {
        let err = NeighbourGrid::new(&[DVec3::ZERO, DVec3::NAN], 0.1).unwrap_err();
        assert!(err.to_string().contains("point 1"), "{err}");
    }
}
