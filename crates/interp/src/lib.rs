//! Interpolation of occluded terrain and homogenisation onto a regular grid (SRL-GTD stage 4).
//!
//! Implements Sec. 2.5.3 and Sec. 3.2.2 of the thesis (Eq. 3-5, Listing A.3): the terrain-frame
//! points are Delaunay-triangulated in x-y (spade), a regular grid is laid over their x-y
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
//! * **Zero.** A node interpolated to z = 0 is kept (the reference code drops it; SPEC calls
//!   that a bug).
//! * **Coincident x-y.** Points sharing an exact x-y position are merged before triangulation,
//!   keeping the highest z, which does not depend on the input order.
//! * **Long triangles.** Optionally ([`InterpOptions::max_edge`]), triangles with an edge longer
//!   than a limit are not used, so large holes are not bridged.
//!
//! Nodes are rasterised triangle by triangle, each node taken by the first triangle in spade's
//! face order that contains it (edges and vertices inclusive, exact orientation predicates), so
//! every node inside the hull is assigned exactly once and the output is bit-reproducible.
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
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// Options of [`interpolate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterpOptions {
    /// Grid spacing in metres; `None` uses Eq. 3-5.
    pub spacing: Option<f64>,
    /// Maximum triangle edge length in metres; triangles with a longer edge are not used.
    /// `None` (the default) uses every triangle, as the thesis does.
    pub max_edge: Option<f64>,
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
    /// [`InterpOptions::max_edge`]. `points.len() + nodes_outside == n_x · n_y`.
    pub nodes_outside: usize,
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
        /// The limit (spade's `MAX_ALLOWED_VALUE`).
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

/// A triangulation vertex: x-y position and the z to interpolate.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    position: Point2<f64>,
    z: f64,
}

impl HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.position
    }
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

    let triangulation: DelaunayTriangulation<Vertex> =
        DelaunayTriangulation::bulk_load(vertices)
            .map_err(|e| InterpError::Triangulation(e.to_string()))?;
    if triangulation.num_inner_faces() == 0 {
        return Err(InterpError::Collinear { distinct });
    }

    let grid = Grid {
        origin_x: min.x,
        origin_y: min.y,
        spacing,
        nx,
        ny,
    };
    let max_edge_sq = options.max_edge.map(|e| e * e);
    // NaN marks "no value yet": every interpolated z is finite, and z = 0 is a value.
    let mut z_values = vec![f64::NAN; total];
    for face in triangulation.inner_faces() {
        let [a, b, c] = face.vertices().map(|v| *v.data());
        if let Some(limit_sq) = max_edge_sq {
            let too_long = [(a, b), (b, c), (c, a)]
                .iter()
                .any(|(p, q)| distance_sq(p.position, q.position) > limit_sq);
            if too_long {
                continue;
            }
        }
        rasterize_triangle(&grid, [a, b, c], &mut z_values);
    }

    let mut nodes = Vec::with_capacity(total.min(points.len().saturating_mul(2)));
    for (j, row) in z_values.chunks_exact(nx).enumerate() {
        let y = grid_coordinate(min.y, spacing, j);
        for (i, &z) in row.iter().enumerate() {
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
    })
}

/// Eq. 3-5: GS = 1 / sqrt(N/(w_x·w_y) · 5/3), evaluated as sqrt(w_x)·sqrt(w_y)·sqrt(3/(5N))
/// (the same value) so that w_x·w_y cannot overflow.
pub fn eq_3_5_spacing(point_count: usize, width_x: f64, width_y: f64) -> f64 {
    let n = point_count as f64;
    width_x.sqrt() * width_y.sqrt() * (3.0 / (5.0 * n)).sqrt()
}

/// Coordinate of grid index `index` along one axis. The single place that defines node
/// positions, so the rasteriser's range search and the output agree bit for bit.
fn grid_coordinate(origin: f64, spacing: f64, index: usize) -> f64 {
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
    let mut count = estimate as usize;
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
    origin_x: f64,
    origin_y: f64,
    spacing: f64,
    nx: usize,
    ny: usize,
}

impl Grid {
    /// Indices of the nodes along one axis whose coordinate lies in [lo, hi], or `None`.
    fn index_range(
        origin: f64,
        spacing: f64,
        count: usize,
        lo: f64,
        hi: f64,
    ) -> Option<(usize, usize)> {
        let last = count.checked_sub(1)?;
        // Estimate from the quotient, then correct against the exact node coordinates.
        let mut first = ((lo - origin) / spacing).ceil().max(0.0).min(last as f64) as usize;
        while first > 0 && grid_coordinate(origin, spacing, first - 1) >= lo {
            first -= 1;
        }
        while first <= last && grid_coordinate(origin, spacing, first) < lo {
            first += 1;
        }
        let mut end = ((hi - origin) / spacing).floor().max(0.0).min(last as f64) as usize;
        while end < last && grid_coordinate(origin, spacing, end + 1) <= hi {
            end += 1;
        }
        while grid_coordinate(origin, spacing, end) > hi {
            end = end.checked_sub(1)?;
        }
        (first <= end).then_some((first, end))
    }
}

/// Assigns the barycentric z of triangle `[a, b, c]` (counter-clockwise, as spade returns
/// inner faces) to every still unassigned node inside it, edges inclusive.
fn rasterize_triangle(grid: &Grid, [a, b, c]: [Vertex; 3], z_values: &mut [f64]) {
    let (pa, pb, pc) = (a.position, b.position, c.position);
    let x_lo = pa.x.min(pb.x).min(pc.x);
    let x_hi = pa.x.max(pb.x).max(pc.x);
    let y_lo = pa.y.min(pb.y).min(pc.y);
    let y_hi = pa.y.max(pb.y).max(pc.y);
    let Some((j0, j1)) = Grid::index_range(grid.origin_y, grid.spacing, grid.ny, y_lo, y_hi) else {
        return;
    };
    let (ra, rb, rc) = (robust_coord(pa), robust_coord(pb), robust_coord(pc));
    // Rounding bound for the row spans below (a few ulps of the coordinates, generously).
    let margin = 1e-12 * ((x_hi - x_lo) + x_lo.abs() + x_hi.abs());
    for j in j0..=j1 {
        let y = grid_coordinate(grid.origin_y, grid.spacing, j);
        // Only the nodes of this row near the triangle's span are tested (exactly) below.
        let Some((span_lo, span_hi)) = row_span([pa, pb, pc], y) else {
            continue;
        };
        let Some((i0, i1)) = Grid::index_range(
            grid.origin_x,
            grid.spacing,
            grid.nx,
            (span_lo - margin).max(x_lo),
            (span_hi + margin).min(x_hi),
        ) else {
            continue;
        };
        let row_start = j * grid.nx;
        for i in i0..=i1 {
            let Some(slot) = z_values.get_mut(row_start + i) else {
                continue;
            };
            if !slot.is_nan() {
                continue; // taken by an earlier triangle
            }
            let p = robust::Coord {
                x: grid_coordinate(grid.origin_x, grid.spacing, i),
                y,
            };
            // Exact-sign orientations: twice the signed areas of the sub-triangles opposite
            // each vertex, i.e. unnormalised barycentric weights (≥ 0 inside, edges inclusive).
            let weight_a = robust::orient2d(rb, rc, p);
            let weight_b = robust::orient2d(rc, ra, p);
            let weight_c = robust::orient2d(ra, rb, p);
            if weight_a < 0.0 || weight_b < 0.0 || weight_c < 0.0 {
                continue;
            }
            let sum = weight_a + weight_b + weight_c;
            if sum > 0.0 {
                *slot = (weight_a * a.z + weight_b * b.z + weight_c * c.z) / sum;
            }
        }
    }
}

/// The x interval where the horizontal line at `y` meets the triangle, up to rounding: each
/// edge crossing is clamped to its edge's x extent, so the error stays within a few ulps of
/// the coordinates. `None` when the line misses the triangle.
fn row_span(corners: [Point2<f64>; 3], y: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (p, q) in [
        (corners[0], corners[1]),
        (corners[1], corners[2]),
        (corners[2], corners[0]),
    ] {
        let (y_min, y_max) = if p.y <= q.y { (p.y, q.y) } else { (q.y, p.y) };
        if y < y_min || y > y_max {
            continue;
        }
        let (x_min, x_max) = if p.x <= q.x { (p.x, q.x) } else { (q.x, p.x) };
        if p.y == q.y {
            lo = lo.min(x_min);
            hi = hi.max(x_max);
        } else {
            let x = (p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y)).clamp(x_min, x_max);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

fn robust_coord(p: Point2<f64>) -> robust::Coord<f64> {
    robust::Coord { x: p.x, y: p.y }
}

fn distance_sq(p: Point2<f64>, q: Point2<f64>) -> f64 {
    let (dx, dy) = (p.x - q.x, p.y - q.y);
    dx * dx + dy * dy
}

fn validate_options(options: &InterpOptions) -> Result<(), InterpError> {
    for (field, value) in [("spacing", options.spacing), ("max_edge", options.max_edge)] {
        if let Some(value) = value {
            if !(value.is_finite() && value > 0.0) {
                return Err(InterpError::InvalidOption { field, value });
            }
        }
    }
    Ok(())
}

/// Validates the points and merges exact x-y duplicates, keeping the highest z (an
/// order-independent choice). The result is sorted by (x, y), so the triangulation input — and
/// with it the face order — does not depend on the input order either.
fn distinct_vertices(points: &[DVec3]) -> Result<Vec<Vertex>, InterpError> {
    let mut vertices = Vec::with_capacity(points.len());
    for (index, &point) in points.iter().enumerate() {
        if !point.is_finite() {
            return Err(InterpError::NonFinite { index, point });
        }
        if point.x.abs() > spade::MAX_ALLOWED_VALUE || point.y.abs() > spade::MAX_ALLOWED_VALUE {
            return Err(InterpError::CoordinateTooLarge {
                index,
                limit: spade::MAX_ALLOWED_VALUE,
            });
        }
        vertices.push(Vertex {
            position: Point2::new(flush_tiny(point.x), flush_tiny(point.y)),
            z: point.z,
        });
    }
    vertices.sort_unstable_by(|p, q| {
        p.position
            .x
            .total_cmp(&q.position.x)
            .then(p.position.y.total_cmp(&q.position.y))
            .then(q.z.total_cmp(&p.z)) // highest z first within an x-y position
    });
    vertices.dedup_by(|later, kept| later.position == kept.position);
    Ok(vertices)
}

/// Maps values too small for the exact predicates (|v| < 2⁻¹⁴², spade's `MIN_ALLOWED_VALUE`)
/// and −0 to +0, so such inputs neither fail nor form distinct duplicates.
fn flush_tiny(value: f64) -> f64 {
    if value.abs() < spade::MIN_ALLOWED_VALUE {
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
        let count = axis_node_count(0.0, 0.3, 0.1).unwrap() as usize;
        assert!(grid_coordinate(0.0, 0.1, count - 1) <= 0.3);
        assert!(grid_coordinate(0.0, 0.1, count) > 0.3);
    }

    #[test]
    fn index_range_is_exact() {
        assert_eq!(Grid::index_range(0.0, 0.5, 5, 0.5, 1.0), Some((1, 2)));
        assert_eq!(Grid::index_range(0.0, 0.5, 5, 0.6, 0.9), None);
        assert_eq!(Grid::index_range(0.0, 0.5, 5, -3.0, 9.0), Some((0, 4)));
        assert_eq!(Grid::index_range(0.0, 0.5, 5, 2.1, 9.0), None);
        assert_eq!(Grid::index_range(0.0, 0.5, 5, -3.0, -1.0), None);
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
