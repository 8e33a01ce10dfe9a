//! Interpolation of occluded terrain and homogenisation onto a regular grid (SRL-GTD stage 4).
//!
//! Implements Sec. 2.5.3 and Sec. 3.2.2 of the thesis (Eq. 3-5, Listing A.3): the terrain-frame
//! points are Delaunay-triangulated in x-y, a regular grid is laid over their x-y
//! bounding box, and each grid node gets the z of the plane through the triangle that contains
//! it (linear, barycentric interpolation). Nodes outside the convex hull get no value and are
//! dropped.
//!
//! * **Output.** As in the thesis (Listing A.3 returns the grid points only, Fig. 2-8b, and
//!   Sec. 4.2.4 notes that the vertical walls get "thinned out" because the points are
//!   redistributed on an x-y grid), the result is the set of grid nodes; it *replaces* the
//!   input cloud. It is emitted row-major: y index outer, x index inner, ascending.
//! * **Grid.** Spacing GS = 1 / sqrt(N/(w_x·w_y) · 5/3) (Eq. 3-5, in real arithmetic — the
//!   reference code's integer 5/3 = 1 is not copied), N = number of input points, w the x-y
//!   bounding-box widths; or a caller-given spacing. The grid is anchored at the bounding-box
//!   minimum: node (i, j) is (min_x + i·GS, min_y + j·GS) for every i, j with the coordinate
//!   ≤ the maximum, so the minimum corner is always a node and the far borders are reached
//!   within one GS.
//! * **Zero.** A node interpolated to z = 0 is kept (the reference code drops it; docs/METHOD.md calls
//!   that a bug).
//! * **Coincident x-y.** Points sharing an exact x-y position are merged before triangulation,
//!   keeping the highest z, which does not depend on the input order.
//! * **Vertex order.** The distinct points are sorted along a Hilbert curve (ties broken by x,
//!   then y): a function of the point set only, so the triangulation, its triangle order and
//!   the output do not depend on the input order, and neighbouring vertices sit close in memory.
//! * **Triangulation.** [delaunator](https://docs.rs/delaunator) (sweep-hull with exact
//!   orientation tests, flat `triangles` arrays); on points in general position it is the
//!   unique Delaunay triangulation, the same set of triangles as spade's incremental insertion
//!   that the crate used before (a property test compares the two). Each triangle is rotated to
//!   start at its lowest vertex index, so the barycentric sums are evaluated in an order that
//!   belongs to the triangle, not to a library's face bookkeeping. Two limits of delaunator:
//!   its in-circle test is plain floating point, so where four points are cocircular to within
//!   rounding it may keep the other diagonal (both are valid interpolations); and points closer
//!   than 2ε (absolute, in both x and y) to an already inserted one are left out.
//! * **Long triangles.** Optionally ([`InterpOptions::max_edge`]), triangles with an edge longer
//!   than a limit are not used, so large holes are not bridged.
//!
//! Nodes are rasterised triangle by triangle, each node taken by the first triangle in the
//! triangulation's order that contains it (edges and vertices inclusive, exact orientation
//! predicates), so every node inside the hull is assigned exactly once and the output is
//! bit-reproducible. A node exactly on an edge or at a vertex gets a value of that edge (linear
//! between its ends) or vertex (its z) alone, so it does not depend on which triangle sharing it
//! comes first.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_interp::{interpolate, InterpOptions};
//!
//! // A tilted plane z = 0.1·x − 0.2·y sampled at scattered points.
//! let points: Vec<DVec3> = (0..400)
//!     .map(|i| {
//!         let (x, y) = (f64::from(i % 20) * 0.05, f64::from(i / 20) * 0.05 + 0.013 * f64::from(i % 3));
//!         DVec3::new(x, y, 0.1 * x - 0.2 * y)
//!     })
//!     .collect();
//! let grid = interpolate(&points, &InterpOptions::default())?;
//! assert!(!grid.points.is_empty());
//! for node in &grid.points {
//!     assert!((node.z - (0.1 * node.x - 0.2 * node.y)).abs() < 1e-12);
//! }
//! # Ok::<(), gtd_interp::InterpError>(())
//! ```

use glam::DVec3;

/// Options of [`interpolate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpOptions {
    /// Grid spacing in metres; `None` uses Eq. 3-5.
    pub spacing: Option<f64>,
    /// Maximum triangle edge length in metres; triangles with a longer edge are not used.
    /// `None` (the default) uses every triangle, as the thesis does.
    pub max_edge: Option<f64>,
    /// Largest x-y distance in metres from a grid node to the nearest input point; farther
    /// nodes are not created (method `gtd`: interpolation never invents terrain far from the
    /// data, see [`point_spacing`] for the default the pipeline derives). `None` (the thesis):
    /// no limit.
    pub max_gap: Option<f64>,
    /// Largest number of grid nodes (inside and outside the hull) that may be allocated;
    /// a larger grid is refused with [`InterpError::NodeBudgetExceeded`].
    pub max_nodes: usize,
}

/// Default node budget: 50 million nodes (about 400 MB of working memory).
pub const DEFAULT_MAX_NODES: usize = 50_000_000;

impl Default for InterpOptions {
    /// Eq. 3-5 spacing, no edge limit, [`DEFAULT_MAX_NODES`].
    fn default() -> Self {
        Self {
            spacing: None,
            max_edge: None,
            max_gap: None,
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

/// The interpolated, homogenised cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Interpolation {
    /// Grid nodes inside the (optionally edge-limited) triangulation, in the terrain frame,
    /// row-major (y index outer, x index inner). These replace the input cloud.
    pub points: Vec<DVec3>,
    /// Grid spacing GS used (m).
    pub spacing: f64,
    /// Number of grid nodes along x and y, (n_x, n_y).
    pub grid_dims: (usize, usize),
    /// Grid nodes that got no value: outside the convex hull, or only in triangles refused by
    /// [`InterpOptions::max_edge`], or farther than [`InterpOptions::max_gap`] from every input
    /// point. `points.len() + nodes_outside == n_x · n_y`.
    pub nodes_outside: usize,
    /// Of `nodes_outside`, the nodes inside a usable triangle but dropped by
    /// [`InterpOptions::max_gap`].
    pub nodes_too_far: usize,
}

/// Why the interpolation could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InterpError {
    /// An option is out of range.
    #[error("options.{field}: must be finite and > 0, got {value}")]
    InvalidOption {
        /// Name of the offending field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("points[{index}]: coordinate is not finite ({point})")]
    NonFinite {
        /// Index of the first offending point.
        index: usize,
        /// The offending point.
        point: DVec3,
    },
    /// An x or y coordinate exceeds what the exact Delaunay predicates support.
    #[error("points[{index}]: |x| or |y| exceeds {limit:e}, the triangulation's coordinate limit")]
    CoordinateTooLarge {
        /// Index of the first offending point.
        index: usize,
        /// The limit (2²⁰¹).
        limit: f64,
    },
    /// Fewer than 3 distinct x-y positions.
    #[error("points: need at least 3 distinct x-y positions, got {distinct}")]
    TooFewDistinctPoints {
        /// Number of distinct x-y positions.
        distinct: usize,
    },
    /// The x-y bounding box has zero width in x or y.
    #[error("points: x-y bounding box has zero area (width x {width_x}, width y {width_y})")]
    ZeroAreaBoundingBox {
        /// Bounding-box width in x.
        width_x: f64,
        /// Bounding-box width in y.
        width_y: f64,
    },
    /// All x-y positions are collinear: the triangulation has no triangle.
    #[error("points: all {distinct} distinct x-y positions are collinear, no triangle exists")]
    Collinear {
        /// Number of distinct x-y positions.
        distinct: usize,
    },
    /// The grid spacing (Eq. 3-5 or the override) is not a positive finite number for this box.
    #[error(
        "spacing: grid spacing {spacing} is not usable for a bounding box of {width_x} × {width_y}"
    )]
    UnusableSpacing {
        /// The spacing.
        spacing: f64,
        /// Bounding-box width in x.
        width_x: f64,
        /// Bounding-box width in y.
        width_y: f64,
    },
    /// The grid would have more nodes than allowed; nothing was allocated.
    #[error(
        "grid of {nodes_x} × {nodes_y} nodes (spacing {spacing}) exceeds options.max_nodes = {max_nodes}"
    )]
    NodeBudgetExceeded {
        /// Nodes along x (as f64: it may not fit a usize).
        nodes_x: f64,
        /// Nodes along y.
        nodes_y: f64,
        /// The spacing.
        spacing: f64,
        /// The budget.
        max_nodes: usize,
    },
    /// The triangulation library refused the input (not expected after validation).
    #[error("points: triangulation failed: {0}")]
    Triangulation(String),
}

/// Largest |x| or |y| accepted: 2²⁰¹, the limit of spade's exact predicates, kept when the
/// crate moved to delaunator (whose `robust` predicates are exact well beyond it) so that the
/// accepted inputs did not change.
const MAX_ALLOWED_VALUE: f64 = 3.213_876_088_517_980_6e60;

/// Coordinates of smaller magnitude (< 2⁻¹⁴², spade's lower limit) are flushed to zero.
const MIN_ALLOWED_VALUE: f64 = 1.793_662_034_335_766e-43;

/// An x-y position.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point2 {
    x: f64,
    y: f64,
}

impl Point2 {
    fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
}

/// A triangulation vertex: x-y position and the z to interpolate.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    position: Point2,
    z: f64,
}

/// Interpolates terrain-frame `points` onto the regular grid of Eq. 3-5 (see the crate docs).
///
/// ```rust
/// use glam::DVec3;
/// use gtd_interp::{interpolate, InterpOptions};
///
/// let square = [
///     DVec3::new(0.0, 0.0, 0.0),
///     DVec3::new(1.0, 0.0, 0.0),
///     DVec3::new(0.0, 1.0, 1.0),
///     DVec3::new(1.0, 1.0, 1.0),
/// ];
/// let grid = interpolate(&square, &InterpOptions { spacing: Some(0.5), ..InterpOptions::default() })?;
/// assert_eq!(grid.grid_dims, (3, 3));
/// assert_eq!(grid.points.len(), 9);
/// // Row-major from the bounding-box minimum; z = y on this surface, z = 0 nodes are kept.
/// assert_eq!(grid.points[0], DVec3::new(0.0, 0.0, 0.0));
/// assert_eq!(grid.points[4], DVec3::new(0.5, 0.5, 0.5));
/// # Ok::<(), gtd_interp::InterpError>(())
/// ```
///
/// # Errors
/// [`InterpError::InvalidOption`], [`InterpError::NonFinite`],
/// [`InterpError::CoordinateTooLarge`], [`InterpError::TooFewDistinctPoints`],
/// [`InterpError::ZeroAreaBoundingBox`], [`InterpError::Collinear`],
/// [`InterpError::UnusableSpacing`], [`InterpError::NodeBudgetExceeded`].
pub fn interpolate(
    points: &[DVec3],
    options: &InterpOptions,
) -> Result<Interpolation, InterpError> {
    interpolate_with(points, options, triangulate)
}

/// The triangulation step of [`interpolate`]: the distinct, Hilbert-ordered vertices in, their
/// triangles (counter-clockwise index triples) out, empty when there is none.
type Triangulator = fn(&[Vertex]) -> Result<Vec<[usize; 3]>, InterpError>;

/// [`interpolate`] with the triangulation as a parameter (the tests' spade oracle goes in here).
fn interpolate_with(
    points: &[DVec3],
    options: &InterpOptions,
    triangulate: Triangulator,
) -> Result<Interpolation, InterpError> {
    validate_options(options)?;
    let vertices = distinct_vertices(points)?;
    let distinct = vertices.len();
    if distinct < 3 {
        return Err(InterpError::TooFewDistinctPoints { distinct });
    }

    let (min, max) = vertices.iter().fold(
        (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), v| {
            (
                Point2::new(lo.x.min(v.position.x), lo.y.min(v.position.y)),
                Point2::new(hi.x.max(v.position.x), hi.y.max(v.position.y)),
            )
        },
    );
    let (width_x, width_y) = (max.x - min.x, max.y - min.y);
    if !(width_x > 0.0 && width_y > 0.0) {
        return Err(InterpError::ZeroAreaBoundingBox { width_x, width_y });
    }

    let spacing = options
        .spacing
        .unwrap_or_else(|| eq_3_5_spacing(points.len(), width_x, width_y));
    let unusable = InterpError::UnusableSpacing {
        spacing,
        width_x,
        width_y,
    };
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(unusable);
    }
    let nodes_x = axis_node_count(min.x, max.x, spacing).ok_or_else(|| unusable.clone())?;
    let nodes_y = axis_node_count(min.y, max.y, spacing).ok_or(unusable)?;
    let budget_error = InterpError::NodeBudgetExceeded {
        nodes_x,
        nodes_y,
        spacing,
        max_nodes: options.max_nodes,
    };
    // Checked in f64 before any conversion or allocation.
    if nodes_x * nodes_y > options.max_nodes as f64 {
        return Err(budget_error);
    }
    // Both counts are ≥ 1 and their product ≤ max_nodes, so the casts are exact.
    let (nx, ny) = (nodes_x as usize, nodes_y as usize);
    let total = nx.checked_mul(ny).ok_or(budget_error)?;

    // Positions of the distinct points, for the max_gap fallback search below.
    let gap = options.max_gap.map(|gap| GapTest {
        gap_sq: gap * gap,
        positions: vertices.iter().map(|v| v.position).collect(),
    });

    let triangles = triangulate(&vertices)?;
    if triangles.is_empty() {
        return Err(InterpError::Collinear { distinct });
    }

    let grid = Grid {
        x: Axis::new(min.x, spacing, nx),
        y: Axis::new(min.y, spacing, ny),
        nx,
    };
    let max_edge_sq = options.max_edge.map(|e| e * e);
    // NaN marks "no value yet": every interpolated z is finite, and z = 0 is a value.
    let mut z_values = vec![f64::NAN; total];
    let gap_sq = gap.as_ref().map(|g| g.gap_sq);
    // Nodes that got a value but none of whose triangle's corners is within max_gap.
    let mut undecided = Vec::new();
    for &[a, b, c] in &triangles {
        // The indices come from the triangulation of `vertices`.
        let (Some(&a), Some(&b), Some(&c)) = (vertices.get(a), vertices.get(b), vertices.get(c))
        else {
            continue;
        };
        if let Some(limit_sq) = max_edge_sq {
            let too_long = [(a, b), (b, c), (c, a)]
                .iter()
                .any(|(p, q)| distance_sq(p.position, q.position) > limit_sq);
            if too_long {
                continue;
            }
        }
        rasterize_triangle(&grid, [a, b, c], gap_sq, &mut z_values, &mut undecided);
    }

    let mut nodes_too_far = 0;
    if let Some(gap) = &gap {
        nodes_too_far = gap.drop_far_nodes(&grid, &undecided, &mut z_values);
    }
    let mut nodes = Vec::with_capacity(total.min(points.len().saturating_mul(2)));
    for (j, row) in (0_i64..).zip(z_values.chunks_exact(nx)) {
        let y = grid_coordinate(min.y, spacing, j);
        for (i, &z) in (0_i64..).zip(row) {
            if !z.is_nan() {
                nodes.push(DVec3::new(grid_coordinate(min.x, spacing, i), y, z));
            }
        }
    }
    let nodes_outside = total - nodes.len();
    Ok(Interpolation {
        points: nodes,
        spacing,
        grid_dims: (nx, ny),
        nodes_outside,
        nodes_too_far,
    })
}

/// The x-y spacing of a cloud's points over the area they actually cover \[m\]: the points are
/// binned in square cells of the Eq. 3-5 spacing of their bounding box, and
/// s = sqrt(occupied cells · cell² / N). Unlike Eq. 3-5 itself it does not grow with holes in
/// the cloud (a blind area under a robot). Method `gtd` bounds interpolation at
/// [`GAP_SPACINGS`] · s. Returns `None` for fewer than 3 points or a degenerate extent.
///
/// ```rust
/// use glam::DVec3;
/// // A 1 cm lattice over two 0.5 m squares 1 m apart: the spacing stays 1 cm.
/// let points: Vec<DVec3> = (0..5000)
///     .map(|k| {
///         let (i, j) = (k % 50, k / 50);
///         let x = f64::from(i) * 0.01 + if j >= 50 { 1.5 } else { 0.0 };
///         DVec3::new(x, f64::from(j % 50) * 0.01, 0.0)
///     })
///     .collect();
/// let s = gtd_interp::point_spacing(&points).unwrap();
/// assert!((s - 0.01).abs() < 0.003, "{s}");
/// ```
pub fn point_spacing(points: &[DVec3]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let (min, max) = points.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let (wx, wy) = (max.x - min.x, max.y - min.y);
    let cell = eq_3_5_spacing(points.len(), wx, wy) * 2.0;
    if !(cell.is_finite() && cell > 0.0 && min.is_finite() && max.is_finite()) {
        return None;
    }
    let nx = (wx / cell).floor() as u64 + 1;
    let ny = (wy / cell).floor() as u64 + 1;
    let cell_of = |p: &DVec3| {
        let i = ((p.x - min.x) / cell) as u64;
        let j = ((p.y - min.y) / cell) as u64;
        j * nx + i
    };
    // Occupied cells counted in a bitmap when it is small (about N·5/12 cells on a compact
    // cloud), else by sorting the cell indices; both count the same distinct cells.
    let occupied = match usize::try_from(nx.saturating_mul(ny)) {
        Ok(cells) if cells <= 64 * points.len() => {
            let mut bits = vec![0_u64; cells / 64 + 1];
            for p in points {
                let k = cell_of(p);
                // k < nx·ny: the quotients are at most the floors that gave nx and ny.
                if let Some(word) = bits.get_mut((k / 64) as usize) {
                    *word |= 1 << (k % 64);
                }
            }
            bits.iter().map(|w| w.count_ones() as usize).sum::<usize>()
        }
        _ => {
            let mut cells: Vec<u64> = points.iter().map(cell_of).collect();
            cells.sort_unstable();
            cells.dedup();
            cells.len()
        }
    };
    Some((occupied as f64 * cell * cell / points.len() as f64).sqrt())
}

/// Method `gtd`: interpolation nodes farther than this many [`point_spacing`]s from every
/// measured point are not created (a gap up to twice that is still bridged).
pub const GAP_SPACINGS: f64 = 6.0;

/// Eq. 3-5: GS = 1 / sqrt(N/(w_x·w_y) · 5/3), evaluated as sqrt(w_x)·sqrt(w_y)·sqrt(3/(5N))
/// (the same value) so that w_x·w_y cannot overflow.
pub fn eq_3_5_spacing(point_count: usize, width_x: f64, width_y: f64) -> f64 {
    let n = point_count as f64;
    width_x.sqrt() * width_y.sqrt() * (3.0 / (5.0 * n)).sqrt()
}

/// Coordinate of grid index `index` along one axis. The single place that defines node
/// positions, so the rasteriser's range search and the output agree bit for bit. (`i64`, not
/// `usize`: x86-64 converts a signed integer in one instruction, an unsigned one in several,
/// and this runs a few times per triangle. Indices stay far below 2⁵³, so the value is the
/// same.)
fn grid_coordinate(origin: f64, spacing: f64, index: i64) -> f64 {
    origin + index as f64 * spacing
}

/// Number of nodes origin + i·spacing ≤ max (i ≥ 0), as f64; `None` when it is not a usable
/// finite count. Corrects the floor of the quotient for rounding, so the count matches
/// [`grid_coordinate`] exactly.
fn axis_node_count(origin: f64, max: f64, spacing: f64) -> Option<f64> {
    let estimate = ((max - origin) / spacing).floor() + 1.0;
    if !estimate.is_finite() || estimate < 1.0 {
        return None;
    }
    // Beyond 2^52 indices the grid is far over any budget; leave the count as estimated.
    if estimate > 4.0e15 {
        return Some(estimate);
    }
    let mut count = estimate as i64;
    while grid_coordinate(origin, spacing, count) <= max {
        count += 1;
    }
    while count > 1 && grid_coordinate(origin, spacing, count - 1) > max {
        count -= 1;
    }
    Some(count as f64)
}

/// The regular node grid.
struct Grid {
    x: Axis,
    y: Axis,
    /// Nodes per row (`x.last + 1`), for the row-major index.
    nx: usize,
}

/// One axis of the grid: nodes origin + i·spacing for i in 0..=last.
#[derive(Debug, Clone, Copy)]
struct Axis {
    origin: f64,
    spacing: f64,
    /// 1 / spacing, for the index estimates only (the node coordinates decide).
    inv_spacing: f64,
    last: i64,
}

impl Axis {
    /// `count` ≥ 1 and ≤ the node budget, so it fits an i64.
    fn new(origin: f64, spacing: f64, count: usize) -> Self {
        Self {
            origin,
            spacing,
            inv_spacing: 1.0 / spacing,
            last: i64::try_from(count).unwrap_or(i64::MAX) - 1,
        }
    }

    fn coordinate(&self, index: i64) -> f64 {
        grid_coordinate(self.origin, self.spacing, index)
    }

    /// Indices of the nodes whose coordinate lies in [lo, hi], as `first..=end` (empty when
    /// first > end). Exact: the quotient only estimates, the node coordinates decide; on any sane
    /// grid the estimate is off by at most one step, so each walk below is a test or two.
    fn range(&self, lo: f64, hi: f64) -> (i64, i64) {
        // `as i64` saturates (and maps NaN to 0); the clamps keep the walks in range.
        let mut first = (((lo - self.origin) * self.inv_spacing).ceil() as i64).clamp(0, self.last);
        while first > 0 && self.coordinate(first - 1) >= lo {
            first -= 1;
        }
        while first <= self.last && self.coordinate(first) < lo {
            first += 1;
        }
        let mut end = (((hi - self.origin) * self.inv_spacing).floor() as i64).clamp(0, self.last);
        while end < self.last && self.coordinate(end + 1) <= hi {
            end += 1;
        }
        while end >= first && self.coordinate(end) > hi {
            end -= 1;
        }
        (first, end)
    }
}

/// Assigns the barycentric z of triangle `[a, b, c]` (counter-clockwise) to every still
/// unassigned node inside it, edges inclusive.
///
/// The hot loop of the interpolation: it runs once per triangle (about two per input point), and
/// most triangles are about a grid cell in size and contain zero or one node, so the
/// per-triangle work is what counts. A triangle whose bounding box holds at most
/// [`SMALL_BOX_NODES`] nodes tests all of them; a larger one takes, per row, the candidates
/// between the row's crossings of its edges (widened by a rounding margin). Either way the
/// exact orientation test alone decides, so the result does not depend on the candidates.
///
/// With `gap_sq` (method `gtd`'s max_gap, squared), a node none of whose three corners lies
/// within the gap is pushed to `undecided` for [`GapTest::drop_far_nodes`]; a corner within it
/// already proves the node near (almost every node: the triangles are small where there is data).
fn rasterize_triangle(
    grid: &Grid,
    [a, b, c]: [Vertex; 3],
    gap_sq: Option<f64>,
    z_values: &mut [f64],
    undecided: &mut Vec<usize>,
) {
    let (pa, pb, pc) = (a.position, b.position, c.position);
    let (y_lo, y_hi) = (pa.y.min(pb.y).min(pc.y), pa.y.max(pb.y).max(pc.y));
    let (j0, j1) = grid.y.range(y_lo, y_hi);
    if j0 > j1 {
        return; // between two rows
    }
    let x_lo = pa.x.min(pb.x).min(pc.x);
    let x_hi = pa.x.max(pb.x).max(pc.x);
    let (ra, rb, rc) = (robust_coord(pa), robust_coord(pb), robust_coord(pc));
    // One candidate node: the exact test alone decides, so which candidates a triangle visits
    // (bounding box or row spans) cannot change the result.
    let mut visit = |i: i64, y: f64, index: usize, slot: &mut f64| {
        if !slot.is_nan() {
            return; // taken by an earlier triangle
        }
        let p = robust::Coord {
            x: grid.x.coordinate(i),
            y,
        };
        // Exact-sign orientations: twice the signed areas of the sub-triangles opposite each
        // vertex, i.e. unnormalised barycentric weights (≥ 0 inside, edges inclusive).
        let weight_a = robust::orient2d(rb, rc, p);
        if weight_a < 0.0 {
            return;
        }
        let weight_b = robust::orient2d(rc, ra, p);
        if weight_b < 0.0 {
            return;
        }
        let weight_c = robust::orient2d(ra, rb, p);
        if weight_c < 0.0 {
            return;
        }
        let sum = weight_a + weight_b + weight_c;
        if sum > 0.0 {
            *slot = if weight_a == 0.0 || weight_b == 0.0 || weight_c == 0.0 {
                boundary_z([a, b, c], [weight_a, weight_b, weight_c], p)
            } else {
                (weight_a * a.z + weight_b * b.z + weight_c * c.z) / sum
            };
            if let Some(gap_sq) = gap_sq {
                let near = [pa, pb, pc]
                    .iter()
                    .any(|q| within(q.x, q.y, p.x, p.y, gap_sq));
                if !near {
                    undecided.push(index);
                }
            }
        }
    };
    // Most triangles are about a grid cell in size: test every node of the bounding box.
    let (i0, i1) = grid.x.range(x_lo, x_hi);
    if i0 > i1 {
        return; // between two columns
    }
    if (i1 - i0 + 1) * (j1 - j0 + 1) <= SMALL_BOX_NODES {
        for j in j0..=j1 {
            let y = grid.y.coordinate(j);
            // 0 ≤ i0 ≤ i1 ≤ x.last and 0 ≤ j ≤ y.last, so the casts and the slice are in range.
            let row_start = j as usize * grid.nx;
            let first = row_start + i0 as usize;
            let Some(slots) = z_values.get_mut(first..=row_start + i1 as usize) else {
                continue;
            };
            for ((i, index), slot) in (i0..).zip(first..).zip(slots) {
                visit(i, y, index, slot);
            }
        }
        return;
    }
    // Larger ones (bridging holes): per row, the candidates come from where the row crosses the
    // long edge (lowest to highest vertex) and the short edge at that height, widened by a
    // rounding margin.
    let (mut bottom, mut middle, mut top) = (pa, pb, pc);
    if middle.y < bottom.y {
        std::mem::swap(&mut middle, &mut bottom);
    }
    if top.y < middle.y {
        std::mem::swap(&mut top, &mut middle);
        if middle.y < bottom.y {
            std::mem::swap(&mut middle, &mut bottom);
        }
    }
    // Rounding bound for the row spans below (a few ulps of the coordinates, generously).
    let margin = 1e-12 * ((x_hi - x_lo) + x_lo.abs() + x_hi.abs());
    for j in j0..=j1 {
        let y = grid.y.coordinate(j);
        // bottom.y ≤ y ≤ top.y exactly, so the long edge and one short edge cross this row.
        let (long_lo, long_hi) = edge_crossing(bottom, top, y);
        let (short_lo, short_hi) = if y <= middle.y {
            edge_crossing(bottom, middle, y)
        } else {
            edge_crossing(middle, top, y)
        };
        let lo = (long_lo.min(short_lo) - margin).max(x_lo);
        let hi = (long_hi.max(short_hi) + margin).min(x_hi);
        let (i0, i1) = grid.x.range(lo, hi);
        if i0 > i1 {
            continue;
        }
        // As above: in range.
        let row_start = j as usize * grid.nx;
        let first = row_start + i0 as usize;
        let Some(slots) = z_values.get_mut(first..=row_start + i1 as usize) else {
            continue;
        };
        for ((i, index), slot) in (i0..).zip(first..).zip(slots) {
            visit(i, y, index, slot);
        }
    }
}

/// The z of a node on the boundary of a triangle (some exact weight is 0): the vertex's own z
/// at a vertex, else linear along the edge between its ends taken in position order. Both
/// depend on the vertex or edge alone, so the value does not depend on which of the triangles
/// sharing it is rasterised first.
fn boundary_z(corners: [Vertex; 3], weights: [f64; 3], p: robust::Coord<f64>) -> f64 {
    let on: Vec<Vertex> = corners
        .iter()
        .zip(weights)
        .filter(|&(_, w)| w != 0.0)
        .map(|(&v, _)| v)
        .collect();
    match on.as_slice() {
        [v] => v.z,
        [u, v] => {
            let (u, v) = if (u.position.x, u.position.y) < (v.position.x, v.position.y) {
                (u, v)
            } else {
                (v, u)
            };
            let (dx, dy) = (v.position.x - u.position.x, v.position.y - u.position.y);
            let t = ((p.x - u.position.x) * dx + (p.y - u.position.y) * dy) / (dx * dx + dy * dy);
            u.z + t * (v.z - u.z)
        }
        // Not reached: the caller has a positive weight sum and at least one zero weight.
        _ => f64::NAN,
    }
}

/// Bounding boxes of at most this many grid nodes are tested node by node; larger triangles
/// get the row spans.
const SMALL_BOX_NODES: i64 = 12;

/// The max_gap test of one node (x, y) against one input point (px, py): the single place that
/// defines it, so the corner shortcut and the full search agree bit for bit.
fn within(px: f64, py: f64, x: f64, y: f64, gap_sq: f64) -> bool {
    let (dx, dy) = (x - px, y - py);
    dx * dx + dy * dy <= gap_sq
}

/// Method `gtd`'s max_gap: the input positions, searched only for the nodes that the
/// rasteriser's corner shortcut could not decide.
struct GapTest {
    gap_sq: f64,
    positions: Vec<Point2>,
}

impl GapTest {
    /// Clears the nodes of `undecided` that lie farther than the gap from every input point and
    /// returns how many. The points are binned in square cells of at least the gap (counting
    /// sort), so every point within the gap of a node lies in the node's cell or one of its
    /// eight neighbours.
    fn drop_far_nodes(&self, grid: &Grid, undecided: &[usize], z_values: &mut [f64]) -> usize {
        let Some(&first) = self.positions.first() else {
            return 0;
        };
        if undecided.is_empty() {
            return 0;
        }
        let (min, max) = self.positions.iter().fold((first, first), |(lo, hi), p| {
            (
                Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
                Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
            )
        });
        // At least the gap (with a margin for the rounding of the cell indices), and coarse
        // enough that the cells number at most about four per point and 1024 per side (a
        // coarser cell only lengthens the search, it cannot change its answer).
        let (width, height) = (max.x - min.x, max.y - min.y);
        let area_cell = (width.sqrt() * height.sqrt()) / (self.positions.len() as f64).sqrt();
        let cell = (self.gap_sq.sqrt() * (1.0 + 1e-9))
            .max(area_cell * 0.5)
            .max(width.max(height) / 1024.0);
        let cells_x = (width / cell).floor() as usize + 1;
        let cells_y = (height / cell).floor() as usize + 1;
        let cell_of = |x: f64, y: f64| -> (i64, i64) {
            (
                ((x - min.x) / cell).floor() as i64,
                ((y - min.y) / cell).floor() as i64,
            )
        };
        let count = cells_x.saturating_mul(cells_y);
        let mut starts = vec![0_usize; count + 1];
        let keys: Vec<usize> = self
            .positions
            .iter()
            .map(|p| {
                let (ci, cj) = cell_of(p.x, p.y);
                (cj as usize).min(cells_y - 1) * cells_x + (ci as usize).min(cells_x - 1)
            })
            .collect();
        for &key in &keys {
            starts[key + 1] += 1;
        }
        for k in 0..count {
            starts[k + 1] += starts[k];
        }
        let mut fill = starts.clone();
        let mut binned = vec![Point2::new(0.0, 0.0); self.positions.len()];
        for (&key, &p) in keys.iter().zip(&self.positions) {
            binned[fill[key]] = p;
            fill[key] += 1;
        }
        let mut dropped = 0;
        for &index in undecided {
            let (i, j) = (index % grid.nx, index / grid.nx);
            let (x, y) = (grid.x.coordinate(i as i64), grid.y.coordinate(j as i64));
            let (ci, cj) = cell_of(x, y);
            let near = (cj - 1..=cj + 1)
                .filter(|&cy| cy >= 0 && (cy as usize) < cells_y)
                .any(|cy| {
                    let row = cy as usize * cells_x;
                    let lo = (ci - 1).max(0) as usize;
                    let hi = ((ci + 1).max(-1) + 1).min(cells_x as i64);
                    if hi <= lo as i64 {
                        return false;
                    }
                    binned[starts[row + lo]..starts[row + hi as usize]]
                        .iter()
                        .any(|q| within(q.x, q.y, x, y, self.gap_sq))
                });
            if !near {
                z_values[index] = f64::NAN;
                dropped += 1;
            }
        }
        dropped
    }
}

/// Where the horizontal line at `y` (with p.y ≤ y ≤ q.y) meets edge p–q, as an x interval: the
/// whole edge when it is horizontal, else the crossing clamped to the edge's x extent, so the
/// rounding error stays within a few ulps of the coordinates.
fn edge_crossing(p: Point2, q: Point2, y: f64) -> (f64, f64) {
    let (x_min, x_max) = if p.x <= q.x { (p.x, q.x) } else { (q.x, p.x) };
    if p.y == q.y {
        return (x_min, x_max);
    }
    let x = (p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y)).clamp(x_min, x_max);
    (x, x)
}

/// Delaunay triangulation of the distinct vertices (delaunator's sweep-hull over flat arrays,
/// exact orientation tests), as index triples in [`canonical_triangle`] form, in delaunator's
/// order (a function of the vertex list, which is a function of the point set). Empty when all
/// vertices are collinear (tested exactly, so a near-collinear set's sliver triangles are not
/// mistaken for none).
fn triangulate(vertices: &[Vertex]) -> Result<Vec<[usize; 3]>, InterpError> {
    if all_collinear(vertices) {
        return Ok(Vec::new());
    }
    let points: Vec<delaunator::Point> = vertices
        .iter()
        .map(|v| delaunator::Point {
            x: v.position.x,
            y: v.position.y,
        })
        .collect();
    let triangulation = delaunator::triangulate(&points);
    if triangulation.triangles.is_empty() {
        return Err(InterpError::Triangulation(format!(
            "no triangle for {} distinct non-collinear positions",
            vertices.len()
        )));
    }
    // delaunator's triangles are clockwise in a y-up frame (its convention is y down).
    Ok(triangulation
        .triangles
        .chunks_exact(3)
        .map(|t| canonical_triangle([t[0], t[2], t[1]]))
        .collect())
}

/// A counter-clockwise triangle rotated to start at its lowest vertex index, so the rasteriser's
/// floating-point sums do not depend on where a triangulation library happens to start a face.
fn canonical_triangle([a, b, c]: [usize; 3]) -> [usize; 3] {
    if a < b && a < c {
        [a, b, c]
    } else if b < c {
        [b, c, a]
    } else {
        [c, a, b]
    }
}

/// Whether every vertex lies on the line through the first two (exact orientation tests).
fn all_collinear(vertices: &[Vertex]) -> bool {
    let (Some(first), Some(second)) = (vertices.first(), vertices.get(1)) else {
        return true;
    };
    let (p, q) = (robust_coord(first.position), robust_coord(second.position));
    vertices
        .iter()
        .all(|v| robust::orient2d(p, q, robust_coord(v.position)) == 0.0)
}

fn robust_coord(p: Point2) -> robust::Coord<f64> {
    robust::Coord { x: p.x, y: p.y }
}

fn distance_sq(p: Point2, q: Point2) -> f64 {
    let (dx, dy) = (p.x - q.x, p.y - q.y);
    dx * dx + dy * dy
}

fn validate_options(options: &InterpOptions) -> Result<(), InterpError> {
    for (field, value) in [
        ("spacing", options.spacing),
        ("max_edge", options.max_edge),
        ("max_gap", options.max_gap),
    ] {
        if let Some(value) = value {
            if !(value.is_finite() && value > 0.0) {
                return Err(InterpError::InvalidOption { field, value });
            }
        }
    }
    Ok(())
}

/// Validates the points and merges exact x-y duplicates, keeping the highest z (an
/// order-independent choice). The result is sorted along a Hilbert curve over the bounding box,
/// ties broken by x then y: a function of the point set alone, so the triangulation — and with
/// it the face order — does not depend on the input order either. The same sort brings exact
/// duplicates together (equal positions have equal keys), so merging them costs one pass.
fn distinct_vertices(points: &[DVec3]) -> Result<Vec<Vertex>, InterpError> {
    let mut vertices = Vec::with_capacity(points.len());
    let mut min = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut max = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (index, &point) in points.iter().enumerate() {
        if !point.is_finite() {
            return Err(InterpError::NonFinite { index, point });
        }
        if point.x.abs() > MAX_ALLOWED_VALUE || point.y.abs() > MAX_ALLOWED_VALUE {
            return Err(InterpError::CoordinateTooLarge {
                index,
                limit: MAX_ALLOWED_VALUE,
            });
        }
        let position = Point2::new(flush_tiny(point.x), flush_tiny(point.y));
        min = Point2::new(min.x.min(position.x), min.y.min(position.y));
        max = Point2::new(max.x.max(position.x), max.y.max(position.y));
        vertices.push(Vertex {
            position,
            z: point.z,
        });
    }
    let curve = HilbertCurve::new(min, max);
    // Sorted by the key alone (a radix sort of key·2³² + index, three 11-bit passes); only
    // the rare runs of equal keys are then ordered by position (highest z first within a
    // position), which makes the order a function of the point set.
    let keys: Vec<u64> = (0_u64..)
        .zip(&vertices)
        .map(|(index, v)| (u64::from(curve.key(v.position)) << 32) | index)
        .collect();
    let mut keyed: Vec<(u32, Vertex)> = radix_sort_high_half(keys)
        .into_iter()
        .filter_map(|k| {
            let vertex = *vertices.get((k & u64::from(u32::MAX)) as usize)?;
            Some(((k >> 32) as u32, vertex))
        })
        .collect();
    for run in keyed.chunk_by_mut(|p, q| p.0 == q.0) {
        if run.len() > 1 {
            run.sort_unstable_by(|(_, p), (_, q)| {
                p.position
                    .x
                    .total_cmp(&q.position.x)
                    .then(p.position.y.total_cmp(&q.position.y))
                    .then(q.z.total_cmp(&p.z))
            });
        }
    }
    // Equal positions have equal keys, so duplicates are adjacent now.
    keyed.dedup_by(|later, kept| later.1.position == kept.1.position);
    Ok(keyed.into_iter().map(|(_, v)| v).collect())
}

/// Sorts by the upper 32 bits, stably (LSD radix sort, three passes of 11, 11 and 10 bits).
fn radix_sort_high_half(mut values: Vec<u64>) -> Vec<u64> {
    let mut scratch = vec![0_u64; values.len()];
    for (shift, bits) in [(32, 11), (43, 11), (54, 10)] {
        let mask = (1_u64 << bits) - 1;
        let mut starts = [0_usize; 2049];
        for &v in &values {
            starts[((v >> shift) & mask) as usize + 1] += 1;
        }
        for d in 0..2048 {
            starts[d + 1] += starts[d];
        }
        for &v in &values {
            let digit = ((v >> shift) & mask) as usize;
            // starts[digit] < values.len() = scratch.len() for every value still to place.
            if let Some(slot) = scratch.get_mut(starts[digit]) {
                *slot = v;
            }
            starts[digit] += 1;
        }
        std::mem::swap(&mut values, &mut scratch);
    }
    values
}

/// Hilbert curve of order 16 over a bounding box: positions are quantised to a 65 536²
/// lattice (far finer than the point spacing, so key ties are rare and only cost the tie-break).
struct HilbertCurve {
    min: Point2,
    scale_x: f64,
    scale_y: f64,
}

impl HilbertCurve {
    const SIDE: u32 = 1 << 16;

    fn new(min: Point2, max: Point2) -> Self {
        let scale = |width: f64| {
            let scale = f64::from(Self::SIDE - 1) / width;
            if scale.is_finite() {
                scale
            } else {
                0.0
            }
        };
        Self {
            min,
            scale_x: scale(max.x - min.x),
            scale_y: scale(max.y - min.y),
        }
    }

    /// Index along the curve. `as u32` saturates, so rounding at the box edge cannot leave
    /// the lattice.
    fn key(&self, p: Point2) -> u32 {
        let x = (((p.x - self.min.x) * self.scale_x) as u32).min(Self::SIDE - 1);
        let y = (((p.y - self.min.y) * self.scale_y) as u32).min(Self::SIDE - 1);
        hilbert_index(x, y)
    }
}

/// Hilbert index of a cell of the 2¹⁶ × 2¹⁶ lattice, branch-free: the per-level quadrant
/// rotations are composed by a parallel prefix scan over the bits (F. Giesen's formulation of
/// the classic xy→d loop, which `tests::hilbert_matches_the_textbook_loop` checks it against).
/// Measured with callgrind: the loop took ~290 instructions per point (with unpredictable
/// branches), this ~100 including the quantisation.
fn hilbert_index(x: u32, y: u32) -> u32 {
    const MASK: u32 = 0xFFFF;
    let (mut a_, mut b_, mut c_, mut d_);
    {
        let a = x ^ y;
        let b = MASK ^ a;
        let c = MASK ^ (x | y);
        let d = x & (y ^ MASK);
        a_ = a | (b >> 1);
        b_ = (a >> 1) ^ a;
        c_ = ((c >> 1) ^ (b & (d >> 1))) ^ c;
        d_ = ((a & (c >> 1)) ^ (d >> 1)) ^ d;
    }
    for shift in [2, 4] {
        let (a, b, c, d) = (a_, b_, c_, d_);
        a_ = (a & (a >> shift)) ^ (b & (b >> shift));
        b_ = (a & (b >> shift)) ^ (b & ((a ^ b) >> shift));
        c_ = c ^ ((a & (c >> shift)) ^ (b & (d >> shift)));
        d_ = d ^ ((b & (c >> shift)) ^ ((a ^ b) & (d >> shift)));
    }
    {
        let (a, b, c, d) = (a_, b_, c_, d_);
        c_ = c ^ ((a & (c >> 8)) ^ (b & (d >> 8)));
        d_ = d ^ ((b & (c >> 8)) ^ ((a ^ b) & (d >> 8)));
    }
    let a = c_ ^ (c_ >> 1);
    let b = d_ ^ (d_ >> 1);
    let i0 = x ^ y;
    let i1 = b | (MASK ^ (i0 | a));
    (spread_bits(i1) << 1) | spread_bits(i0)
}

/// Moves bit k of a 16-bit value to bit 2k.
fn spread_bits(v: u32) -> u32 {
    let v = (v | (v << 8)) & 0x00FF_00FF;
    let v = (v | (v << 4)) & 0x0F0F_0F0F;
    let v = (v | (v << 2)) & 0x3333_3333;
    (v | (v << 1)) & 0x5555_5555
}

/// Maps values too small for the exact predicates (|v| < 2⁻¹⁴², spade's `MIN_ALLOWED_VALUE`)
/// and −0 to +0, so such inputs neither fail nor form distinct duplicates.
fn flush_tiny(value: f64) -> f64 {
    if value.abs() < MIN_ALLOWED_VALUE {
        0.0
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_count_includes_the_maximum_when_it_is_a_node() {
        assert_eq!(axis_node_count(0.0, 1.0, 0.25), Some(5.0));
        assert_eq!(axis_node_count(0.0, 0.99, 0.25), Some(4.0));
        // 0.1 steps: 0.1·3 = 0.30000000000000004 > 0.3, so the rounding decides, consistently.
        let count = axis_node_count(0.0, 0.3, 0.1).unwrap() as i64;
        assert!(grid_coordinate(0.0, 0.1, count - 1) <= 0.3);
        assert!(grid_coordinate(0.0, 0.1, count) > 0.3);
    }

    #[test]
    fn index_range_is_exact() {
        let axis = Axis::new(0.0, 0.5, 5);
        let range = |lo, hi| {
            let (first, end) = axis.range(lo, hi);
            (first <= end).then_some((first, end))
        };
        assert_eq!(range(0.5, 1.0), Some((1, 2)));
        assert_eq!(range(0.6, 0.9), None);
        assert_eq!(range(-3.0, 9.0), Some((0, 4)));
        assert_eq!(range(2.1, 9.0), None);
        assert_eq!(range(-3.0, -1.0), None);
        // 0.1 steps: the node coordinates, not the quotient, decide the boundaries.
        let tenth = Axis::new(0.0, 0.1, 10);
        let (first, end) = tenth.range(0.3, 0.7);
        assert!(tenth.coordinate(first) >= 0.3 && tenth.coordinate(first - 1) < 0.3);
        assert!(tenth.coordinate(end) <= 0.7 && tenth.coordinate(end + 1) > 0.7);
    }

    #[test]
    fn errors_name_the_fault() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let err = interpolate(
            &tri,
            &InterpOptions {
                spacing: Some(0.0),
                ..InterpOptions::default()
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("options.spacing"), "{err}");
        let err = interpolate(
            &tri,
            &InterpOptions {
                max_edge: Some(f64::NAN),
                ..InterpOptions::default()
            },
        )
        .unwrap_err();
        assert!(err.to_string().contains("options.max_edge"), "{err}");
        assert!(matches!(
            interpolate(
                &[DVec3::ZERO, DVec3::X, DVec3::new(f64::INFINITY, 0.0, 0.0)],
                &InterpOptions::default()
            ),
            Err(InterpError::NonFinite { index: 2, .. })
        ));
        assert_eq!(
            interpolate(
                &[DVec3::ZERO, DVec3::X, DVec3::new(1.0, 0.0, 5.0)],
                &InterpOptions::default()
            ),
            Err(InterpError::TooFewDistinctPoints { distinct: 2 })
        );
        assert!(matches!(
            interpolate(
                &[DVec3::ZERO, DVec3::X, DVec3::new(2.0, 0.0, 5.0)],
                &InterpOptions::default()
            ),
            Err(InterpError::ZeroAreaBoundingBox { .. })
        ));
        assert_eq!(
            interpolate(
                &[DVec3::ZERO, DVec3::ONE, DVec3::new(2.0, 2.0, 5.0)],
                &InterpOptions::default()
            ),
            Err(InterpError::Collinear { distinct: 3 })
        );
        let err = interpolate(
            &tri,
            &InterpOptions {
                spacing: Some(1e-9),
                ..InterpOptions::default()
            },
        )
        .unwrap_err();
        assert!(matches!(err, InterpError::NodeBudgetExceeded { .. }));
        assert!(err.to_string().contains("options.max_nodes"), "{err}");
        assert!(matches!(
            interpolate(
                &[DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1e200, 0.0)],
                &InterpOptions::default()
            ),
            Err(InterpError::CoordinateTooLarge { index: 2, .. })
                | Err(InterpError::NodeBudgetExceeded { .. })
        ));
    }

    /// The textbook xy→d loop (Wikipedia, "Hilbert curve").
    fn hilbert_reference(mut x: u32, mut y: u32) -> u32 {
        let side = 1_u32 << 16;
        let mut d = 0;
        let mut s = side / 2;
        while s > 0 {
            let rx = u32::from(x & s != 0);
            let ry = u32::from(y & s != 0);
            d += s * s * ((3 * rx) ^ ry);
            if ry == 0 {
                if rx == 1 {
                    x = side - 1 - x;
                    y = side - 1 - y;
                }
                std::mem::swap(&mut x, &mut y);
            }
            s /= 2;
        }
        d
    }

    #[test]
    fn hilbert_matches_the_textbook_loop() {
        let mut state = 7_u64;
        for k in 0..20_000_u32 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            let (x, y) = if k < 4096 {
                (k % 64, k / 64) // a full corner block
            } else {
                ((state >> 16) as u32 & 0xFFFF, (state >> 40) as u32 & 0xFFFF)
            };
            assert_eq!(hilbert_index(x, y), hilbert_reference(x, y), "({x}, {y})");
        }
        assert_eq!(hilbert_index(0xFFFF, 0), u32::MAX);
    }

    /// The test oracle: spade's incremental Delaunay triangulation, as the crate computed it
    /// before delaunator (vertices inserted in the given Hilbert order). `canonical`: each face
    /// in [`canonical_triangle`] form; otherwise as spade's face handle lists it (the previous
    /// implementation's rotation).
    fn spade_triangles(
        vertices: &[Vertex],
        canonical: bool,
    ) -> Result<Vec<[usize; 3]>, InterpError> {
        use spade::{DelaunayTriangulation, Triangulation};
        #[derive(Clone, Copy)]
        struct Position(f64, f64);
        impl spade::HasPosition for Position {
            type Scalar = f64;
            fn position(&self) -> spade::Point2<f64> {
                spade::Point2::new(self.0, self.1)
            }
        }
        let mut triangulation = DelaunayTriangulation::<Position>::new();
        for v in vertices {
            triangulation
                .insert(Position(v.position.x, v.position.y))
                .map_err(|e| InterpError::Triangulation(e.to_string()))?;
        }
        Ok(triangulation
            .inner_faces()
            .map(|face| {
                let t = face.vertices().map(|v| v.fix().index());
                if canonical {
                    canonical_triangle(t)
                } else {
                    t
                }
            })
            .collect())
    }

    fn spade_canonical(vertices: &[Vertex]) -> Result<Vec<[usize; 3]>, InterpError> {
        spade_triangles(vertices, true)
    }

    fn spade_as_before(vertices: &[Vertex]) -> Result<Vec<[usize; 3]>, InterpError> {
        spade_triangles(vertices, false)
    }

    /// Random points in general position: uniform doubles (exact collinear or cocircular
    /// quadruples have probability zero), optionally with a random z-surface.
    fn random_points() -> impl Strategy<Value = Vec<DVec3>> {
        (
            prop::collection::vec((-3.0..3.0_f64, -2.0..2.0_f64, -1.0..1.0_f64), 3..400),
            0.1..1000.0_f64,
        )
            .prop_map(|(points, scale)| {
                points
                    .into_iter()
                    .map(|(x, y, z)| DVec3::new(x * scale, y * scale, z * scale))
                    .collect()
            })
    }

    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// delaunator's triangulation equals spade's as a set of triangles.
        #[test]
        fn triangulation_equals_spade(points in random_points()) {
            let vertices = distinct_vertices(&points).unwrap();
            let mut ours = triangulate(&vertices).unwrap();
            let mut oracle = spade_canonical(&vertices).unwrap();
            ours.sort_unstable();
            oracle.sort_unstable();
            prop_assert_eq!(ours, oracle);
        }

        /// The interpolated grid equals the spade-based one bit for bit when the faces are
        /// rotated alike, and agrees with the previous implementation (spade's own rotation) to
        /// a few units in the last place: only the summation order of the barycentric sum
        /// differs.
        #[test]
        fn grid_equals_spade_based_one(
            points in random_points(),
            spacing_fraction in 0.002..0.05_f64,
            max_edge in prop::option::of(0.05..2.0_f64),
            max_gap in prop::option::of(0.02..1.0_f64),
        ) {
            let scale = points.iter().fold(0.0_f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
            let options = InterpOptions {
                spacing: Some(spacing_fraction * scale),
                max_edge: max_edge.map(|e| e * scale),
                max_gap: max_gap.map(|g| g * scale),
                ..InterpOptions::default()
            };
            let ours = interpolate(&points, &options);
            let oracle = interpolate_with(&points, &options, spade_canonical);
            prop_assert_eq!(&ours, &oracle);
            let before = interpolate_with(&points, &options, spade_as_before);
            if let (Ok(ours), Ok(before)) = (ours, before) {
                prop_assert_eq!(ours.points.len(), before.points.len());
                prop_assert_eq!(ours.nodes_too_far, before.nodes_too_far);
                let z_scale = points.iter().fold(0.0_f64, |m, p| m.max(p.z.abs()));
                for (a, b) in ours.points.iter().zip(&before.points) {
                    prop_assert_eq!((a.x, a.y), (b.x, b.y));
                    prop_assert!((a.z - b.z).abs() <= 8.0 * f64::EPSILON * z_scale, "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn radix_sort_is_a_stable_sort_by_the_high_half() {
        let mut state = 3_u64;
        let values: Vec<u64> = (0..5000_u64)
            .map(|index| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                // Few distinct keys in the low range too, so ties are common.
                let key = if index % 3 == 0 {
                    state >> 60
                } else {
                    state >> 32
                };
                (key << 32) | index
            })
            .collect();
        let mut expected = values.clone();
        expected.sort_by_key(|v| v >> 32); // stable
        assert_eq!(radix_sort_high_half(values), expected);
    }

    fn reversed_order(vertices: &[Vertex]) -> Result<Vec<[usize; 3]>, InterpError> {
        triangulate(vertices).map(|mut triangles| {
            triangles.reverse();
            triangles
        })
    }

    /// The bottom-left point is the grid origin, a node at a vertex shared by two triangles;
    /// nodes on shared edges are just as ambiguous. Their values must not depend on which
    /// triangle comes first (a proptest shrink found the origin node 1 ulp apart).
    #[test]
    fn boundary_nodes_do_not_depend_on_the_triangle_order() {
        let points = [
            DVec3::new(0.086_566_008_957_697_34, -0.155_136_195_869_718_58, 0.0),
            DVec3::new(0.112_405_052_824_613_1, 0.0, 0.0),
            DVec3::new(
                -0.277_181_883_305_762_9,
                -0.190_236_902_576_909_34,
                -0.051_667_832_284_734_33,
            ),
            DVec3::new(-0.132_980_076_560_291_62, -0.081_229_382_448_085_97, 0.0),
            DVec3::new(0.0, 0.065_966_607_353_356_8, 0.0),
        ];
        let options = InterpOptions {
            spacing: Some(0.002 * 0.277_181_883_305_762_9),
            ..InterpOptions::default()
        };
        let ours = interpolate(&points, &options).unwrap();
        assert_eq!(ours.points[0], points[2]);
        assert_eq!(
            interpolate_with(&points, &options, reversed_order).unwrap(),
            ours
        );
        assert_eq!(
            interpolate_with(&points, &options, spade_canonical).unwrap(),
            ours
        );
    }

    #[test]
    fn canonical_rotation_starts_at_the_lowest_index() {
        for t in [[3, 5, 9], [5, 9, 3], [9, 3, 5]] {
            assert_eq!(canonical_triangle(t), [3, 5, 9]);
        }
        assert_eq!(canonical_triangle([7, 2, 4]), [2, 4, 7]);
    }

    #[test]
    fn exactly_collinear_points_have_no_triangle() {
        // Exactly on the line y = x, with a non-degenerate bounding box.
        let points: Vec<DVec3> = (0..50)
            .map(|k| {
                let t = f64::from(k) * 0.1;
                DVec3::new(t, t, 0.0)
            })
            .collect();
        assert_eq!(
            interpolate(&points, &InterpOptions::default()),
            Err(InterpError::Collinear { distinct: 50 })
        );
    }

    #[test]
    fn tiny_coordinates_do_not_fail() {
        let pts = [
            DVec3::new(1e-300, 0.0, 1.0),
            DVec3::new(1.0, -0.0, 2.0),
            DVec3::new(0.0, 1.0, 3.0),
            DVec3::new(0.0, 0.0, 4.0), // merges with the first after flushing
        ];
        let grid = interpolate(&pts, &InterpOptions::default()).unwrap();
        assert!(!grid.points.is_empty());
        assert_eq!(grid.points[0], DVec3::new(0.0, 0.0, 4.0));
    }
}
