//! Stage 8: normals, signed principal curvatures and convex-peak classification.

use glam::DVec3;
use rayon::prelude::*;

use crate::eigen::symmetric_eigen3;
use crate::grid::Grid;
use crate::{validate_points, ConvexError};

/// Unknowns of the quadric h = a·u² + b·u·v + c·v² + d·u + e·v + f.
const QUADRIC_UNKNOWNS: usize = 6;

/// Relative pivot below which the (equilibrated) quadric normal equations count as singular.
///
/// After equilibration the matrix has a unit diagonal, so a Cholesky pivot of 1e-10 means the
/// condition number exceeds ~1e10: the fitted coefficients would be dominated by rounding.
const SINGULAR_PIVOT: f64 = 1e-10;

/// Relative size of the middle PCA eigenvalue below which the neighbourhood is a line (or a
/// point) and has no defined normal.
const DEGENERATE_SPREAD: f64 = 1e-12;

/// Parameters of the curvature estimation (docs/METHOD.md stage 8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureParams {
    /// Neighbourhood radius in metres (thesis Sec. 3.2.6: 0.09 m for SCAR-E, roughly the mean
    /// radius of the gripping extent; 0.03 m for HubRobo). Must be finite and > 0.
    pub radius: f64,
    /// Fewest neighbours (the point itself included) for which a point is classified; points with
    /// fewer are [`SurfaceClass::Unclassified`]. Values below 6 (the quadric's unknowns) act as 6.
    ///
    /// Default 12: twice the six unknowns of the quadric, so that every fit is over-determined by
    /// at least as many equations as it has unknowns and a single outlier cannot be interpolated
    /// exactly. At the thesis's 1 cm voxels and 0.09 m radius a surface point has ~250
    /// neighbours, so the floor only bites at cloud borders and on isolated specks.
    pub min_neighbors: usize,
    /// Floor of the Gaussian curvature K = k1·k2 in 1/m² above which an elliptic point counts as
    /// a convex peak. Must be finite and ≥ 0.
    ///
    /// Default 1.0 1/m², i.e. a geometric-mean curvature radius of 1 m: far above the noise of a
    /// plane with σ = 1 mm sampled at 1 cm and fitted over 0.09 m (|K| ≲ 0.05 1/m², checked by a
    /// unit test), and far below any graspable dome (a hemisphere of radius 0.25 m has
    /// K = 16 1/m²). The thesis used K > 0, which lets noise on flat ground through.
    pub k_min: f64,
}

impl Default for CurvatureParams {
    fn default() -> Self {
        Self {
            radius: 0.09,
            min_neighbors: 12,
            k_min: 1.0,
        }
    }
}

impl CurvatureParams {
    /// Checks the parameters; the error names the field at fault.
    pub fn validate(&self) -> Result<(), ConvexError> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(ConvexError::InvalidParameter {
                name: "radius",
                reason: format!("must be finite and > 0, got {}", self.radius),
            });
        }
        if !(self.k_min.is_finite() && self.k_min >= 0.0) {
            return Err(ConvexError::InvalidParameter {
                name: "k_min",
                reason: format!("must be finite and >= 0, got {}", self.k_min),
            });
        }
        Ok(())
    }
}

/// Classification of one point of the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SurfaceClass {
    /// Elliptic point bending away from its sky-facing normal: K > k_min, k1 ≥ k2 > 0, n_z > 0.
    ConvexPeak,
    /// Curvature was estimated, but the point is not a convex peak (plane, bowl, saddle, ridge,
    /// weak dome with K ≤ k_min, or a normal without a positive z component).
    NotPeak,
    /// Too few neighbours, a degenerate (collinear) neighbourhood or a singular quadric fit:
    /// nothing is guessed.
    Unclassified,
}

/// Normal and signed principal curvatures of one point.
///
/// Sign convention: curvatures are positive where the surface bends *away* from its outward,
/// sky-facing normal `normal` — a sphere of radius R seen from outside (a dome) has
/// k1 = k2 = +1/R, a bowl has k1, k2 < 0, a saddle k1 > 0 > k2, a cylinder lying on the ground
/// k1 = 1/R, k2 = 0, a plane k1 = k2 = 0. Always k1 ≥ k2.
///
/// For [`SurfaceClass::Unclassified`] points `normal`, `k1` and `k2` are NaN (so that they cannot
/// be mistaken for a plane); `neighbors` is still the number of neighbours found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointCurvature {
    /// Unit surface normal from local PCA, oriented so that n_z ≥ 0 in the terrain frame.
    pub normal: DVec3,
    /// Larger signed principal curvature in 1/m.
    pub k1: f64,
    /// Smaller signed principal curvature in 1/m.
    pub k2: f64,
    /// Peak classification.
    pub class: SurfaceClass,
    /// Number of neighbours within the radius, the point itself included.
    pub neighbors: u32,
}

impl PointCurvature {
    /// Gaussian curvature K = k1·k2 in 1/m² (Eq. 3-19).
    pub fn gaussian(&self) -> f64 {
        self.k1 * self.k2
    }

    /// Mean curvature (k1 + k2)/2 in 1/m, positive for domes.
    pub fn mean(&self) -> f64 {
        0.5 * (self.k1 + self.k2)
    }

    /// Whether the point is a convex peak.
    pub fn is_peak(&self) -> bool {
        self.class == SurfaceClass::ConvexPeak
    }

    fn unclassified(neighbors: u32) -> Self {
        Self {
            normal: DVec3::NAN,
            k1: f64::NAN,
            k2: f64::NAN,
            class: SurfaceClass::Unclassified,
            neighbors,
        }
    }
}

/// Estimates the normal and signed principal curvatures of every point and classifies convex
/// peaks (docs/METHOD.md stage 8, thesis Sec. 3.2.6, Listing 3.2).
///
/// `points` must be in the terrain frame (z up = sky). For each point:
/// 1. all neighbours within `params.radius` (inclusive), from a uniform grid (see `grid.rs`);
/// 2. normal = eigenvector of the smallest eigenvalue of the neighbourhood covariance, oriented to
///    +z_T (not toward the map origin, which loses every convex point facing away from it — the
///    defect of the thesis's Fig. 4-8c and A2-2);
/// 3. least-squares quadric h = a·u² + b·u·v + c·v² + d·u + e·v + f of the neighbours' heights
///    along the normal in the tangent frame (u, v, n) centred at the point, scaled by the radius;
/// 4. principal curvatures of that graph at (0, 0) from its first and second fundamental forms,
///    signed as documented on [`PointCurvature`];
/// 5. convex peak ⇔ K > `k_min`, k2 > 0 (hence k1 > 0) and n_z > 0.
///
/// The output has one entry per input point, in input order; it is bit-identical for any rayon
/// thread count (each point is computed independently, and the grid — hence the order in which
/// neighbours are summed — is built serially and depends only on the input).
///
/// # Errors
/// [`ConvexError::InvalidParameter`] for a radius that is not finite and positive or a negative /
/// non-finite `k_min`; [`ConvexError::NonFinite`] / [`ConvexError::CoordinateOutOfRange`] for a
/// bad point; [`ConvexError::TooManyPoints`] beyond `u32::MAX` points.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::{compute_curvature, CurvatureParams, SurfaceClass};
///
/// // A dome: sphere of radius 0.5 m seen from above, sampled on a 1 cm grid.
/// let r = 0.5_f64;
/// let mut points = Vec::new();
/// for i in -15..=15 {
///     for j in -15..=15 {
///         let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
///         points.push(DVec3::new(x, y, (r * r - x * x - y * y).sqrt()));
///     }
/// }
/// let params = CurvatureParams { radius: 0.05, ..CurvatureParams::default() };
/// let curvature = compute_curvature(&points, &params)?;
/// let top = &curvature[points.len() / 2]; // the grid centre (0, 0)
/// assert_eq!(top.class, SurfaceClass::ConvexPeak);
/// assert!((top.k1 - 2.0).abs() < 0.05 && (top.k2 - 2.0).abs() < 0.05);
/// assert!(top.normal.z > 0.999);
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn compute_curvature(
    points: &[DVec3],
    params: &CurvatureParams,
) -> Result<Vec<PointCurvature>, ConvexError> {
    curvature_of(points, Selection::All, params)
}

/// Like [`compute_curvature`], but evaluates only the points `points[q]` for `q` in `queries`,
/// returning one entry per query in the order given (duplicates allowed).
///
/// Neighbours are still taken from *all* of `points`, through the same grid, radius test and
/// summation order, so each entry is bit-identical to `compute_curvature(points, params)?[q]`;
/// only the per-point work (the bulk of the cost) is restricted. Deterministic for any rayon
/// thread count. The pipeline uses it with [`crate::points_near`] to estimate curvature only
/// near graspable voxels.
///
/// # Errors
/// Everything [`compute_curvature`] reports, and [`ConvexError::IndexOutOfRange`] (field
/// `queries`) for a query index ≥ `points.len()`.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::{compute_curvature, compute_curvature_at, CurvatureParams};
///
/// // A dome of radius 0.5 m sampled on a 1 cm grid; evaluate its top and one corner only.
/// let mut points = Vec::new();
/// for i in -15..=15 {
///     for j in -15..=15 {
///         let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
///         points.push(DVec3::new(x, y, (0.25 - x * x - y * y).sqrt()));
///     }
/// }
/// let params = CurvatureParams { radius: 0.05, ..CurvatureParams::default() };
/// let queries = [points.len() / 2, 0];
/// let some = compute_curvature_at(&points, &queries, &params)?;
/// let all = compute_curvature(&points, &params)?;
/// assert!(some[0].is_peak());
/// assert_eq!(some[0].k1.to_bits(), all[queries[0]].k1.to_bits());
/// assert_eq!(some[1].neighbors, all[0].neighbors);
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn compute_curvature_at(
    points: &[DVec3],
    queries: &[usize],
    params: &CurvatureParams,
) -> Result<Vec<PointCurvature>, ConvexError> {
    curvature_of(points, Selection::Only(queries), params)
}

/// The points a curvature call evaluates.
#[derive(Clone, Copy)]
enum Selection<'a> {
    /// Every point, output in input order.
    All,
    /// `points[q]` for each `q`, output in the order of the slice.
    Only(&'a [usize]),
}

/// The one implementation behind [`compute_curvature`] and [`compute_curvature_at`].
fn curvature_of(
    points: &[DVec3],
    selection: Selection<'_>,
    params: &CurvatureParams,
) -> Result<Vec<PointCurvature>, ConvexError> {
    params.validate()?;
    validate_points("points", points)?;
    if let Selection::Only(queries) = selection {
        if let Some(&index) = queries.iter().find(|&&q| q >= points.len()) {
            return Err(ConvexError::IndexOutOfRange {
                field: "queries",
                index,
                len: points.len(),
            });
        }
    }
    if u32::try_from(points.len()).is_err() {
        return Err(ConvexError::TooManyPoints {
            field: "points",
            len: points.len(),
            max: u32::MAX as usize,
        });
    }
    // (No points implies no valid queries.)
    let nothing_asked = matches!(selection, Selection::Only(queries) if queries.is_empty());
    if points.is_empty() || nothing_asked {
        return Ok(Vec::new());
    }
    let grid = Grid::new(points, params.radius);
    let estimator = Estimator {
        grid: &grid,
        radius: params.radius,
        radius_squared: params.radius * params.radius,
        min_neighbors: params.min_neighbors.max(QUADRIC_UNKNOWNS),
        k_min: params.k_min,
    };
    // Points are processed in grid order, so that consecutive queries scan the same memory, and
    // then put back into output order. The result of a point depends only on its position and
    // the grid, so which other points are evaluated changes nothing.
    match selection {
        Selection::All => {
            let in_grid_order = estimator.estimate_each(grid.sorted().par_iter().copied());
            let destinations = grid.order().iter().map(|&index| index as usize);
            Ok(scatter(in_grid_order, destinations, points.len()))
        }
        Selection::Only(queries) => {
            let mut slot_of = vec![0u32; points.len()];
            for (slot, &index) in (0u32..).zip(grid.order()) {
                if let Some(entry) = slot_of.get_mut(index as usize) {
                    *entry = slot;
                }
            }
            // (slot, position in `queries`): all pairs distinct, so the order is deterministic.
            let mut jobs: Vec<(u32, usize)> = queries
                .iter()
                .enumerate()
                .map(|(at, &q)| (slot_of.get(q).copied().unwrap_or(0), at))
                .collect();
            jobs.sort_unstable();
            let sorted = grid.sorted();
            let in_grid_order =
                estimator
                    .estimate_each(jobs.par_iter().map(|&(slot, _)| {
                        sorted.get(slot as usize).copied().unwrap_or(DVec3::NAN)
                    }));
            let destinations = jobs.iter().map(|&(_, at)| at);
            Ok(scatter(in_grid_order, destinations, queries.len()))
        }
    }
}

/// Puts `results[i]` at `destinations[i]` of an output of length `len`; `destinations` is a
/// permutation of `0..len`.
fn scatter(
    results: Vec<PointCurvature>,
    destinations: impl Iterator<Item = usize>,
    len: usize,
) -> Vec<PointCurvature> {
    let mut output = vec![PointCurvature::unclassified(0); len];
    for (destination, result) in destinations.zip(results) {
        if let Some(slot) = output.get_mut(destination) {
            *slot = result;
        }
    }
    output
}

/// Shared, read-only state of one curvature call.
struct Estimator<'a> {
    grid: &'a Grid,
    radius: f64,
    radius_squared: f64,
    min_neighbors: usize,
    k_min: f64,
}

impl Estimator<'_> {
    /// Curvature at each of `positions`, in the same order, in parallel (an ordered collect:
    /// deterministic for any thread count).
    fn estimate_each(
        &self,
        positions: impl IndexedParallelIterator<Item = DVec3>,
    ) -> Vec<PointCurvature> {
        positions
            .map_init(Offsets::default, |offsets, point| {
                self.estimate(point, offsets)
            })
            .collect()
    }

    /// Curvature of one point; `offsets` is a reusable per-thread buffer.
    fn estimate(&self, point: DVec3, offsets: &mut Offsets) -> PointCurvature {
        // Offsets from the query point in units of the radius: every component lies in [-1, 1],
        // which keeps the covariance and the quadric normal equations well scaled, and lets the
        // covariance be accumulated in one pass without cancellation.
        let inv_radius = 1.0 / self.radius;
        offsets.gather(self.grid, point, self.radius_squared, inv_radius);
        let count = u32::try_from(offsets.len).unwrap_or(u32::MAX);
        if offsets.len < self.min_neighbors {
            return PointCurvature::unclassified(count);
        }
        let Some(normal) = pca_normal(offsets) else {
            return PointCurvature::unclassified(count);
        };
        let (tangent_u, tangent_v) = normal.any_orthonormal_pair();
        let Some([a, b, c, d, e, _f]) = fit_quadric(offsets, tangent_u, tangent_v, normal) else {
            return PointCurvature::unclassified(count);
        };

        // Back to metres: h = r·ĥ(u/r, v/r), so second derivatives gain a factor 1/r and first
        // derivatives are unchanged.
        let h_uu = 2.0 * a * inv_radius;
        let h_uv = b * inv_radius;
        let h_vv = 2.0 * c * inv_radius;
        let (k1, k2) = signed_principal_curvatures(d, e, h_uu, h_uv, h_vv);
        if !(k1.is_finite() && k2.is_finite()) {
            return PointCurvature::unclassified(count);
        }
        let class = if k1 * k2 > self.k_min && k2 > 0.0 && normal.z > 0.0 {
            SurfaceClass::ConvexPeak
        } else {
            SurfaceClass::NotPeak
        };
        PointCurvature {
            normal,
            k1,
            k2,
            class,
            neighbors: count,
        }
    }
}

/// Independent running sums per moment (see [`lane_sums`]). Two lanes let the compiler pack
/// the PCA moments two per SSE2 register; for the quadric it packs only part of the work (1 and 2
/// lanes measured the same there).
const LANES: usize = 2;

/// The neighbour offsets of one point in units of the radius, as structure of arrays, zero-padded
/// to a multiple of [`LANES`] (a zero offset adds exactly nothing to any moment sum). A reusable,
/// per-thread buffer.
#[derive(Default)]
struct Offsets {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// Number of neighbours; entries `len..` up to the next multiple of LANES are zero.
    len: usize,
}

impl Offsets {
    /// Collects every point within `radius_squared` of `point` (the point itself included) as
    /// `(q − point)·inv_radius`.
    fn gather(&mut self, grid: &Grid, point: DVec3, radius_squared: f64, inv_radius: f64) {
        let mut candidates = 0;
        grid.for_each_candidate_run(point, |slots| candidates += slots.len());
        let capacity = candidates + LANES;
        if self.x.len() < capacity {
            self.x.resize(capacity, 0.0);
            self.y.resize(capacity, 0.0);
            self.z.resize(capacity, 0.0);
        }
        let (xs, ys, zs) = (&mut self.x, &mut self.y, &mut self.z);
        let mut len = 0;
        // Hot loop 1 of 2 (`lane_sums` is the other). Branch-free compaction: every
        // candidate is written, and kept by advancing `len` only if it lies within the radius;
        // the test is too unpredictable (about half the candidates pass) for a branch.
        let sorted = grid.sorted();
        grid.for_each_candidate_run(point, |slots| {
            for &q in sorted.get(slots).unwrap_or_default() {
                let offset = q - point;
                let scaled = offset * inv_radius;
                if let (Some(x), Some(y), Some(z)) =
                    (xs.get_mut(len), ys.get_mut(len), zs.get_mut(len))
                {
                    (*x, *y, *z) = (scaled.x, scaled.y, scaled.z);
                }
                len += usize::from(offset.length_squared() <= radius_squared);
            }
        });
        let padded = len.next_multiple_of(LANES);
        for buffer in [&mut self.x, &mut self.y, &mut self.z] {
            if let Some(tail) = buffer.get_mut(len..padded) {
                tail.fill(0.0);
            }
        }
        self.len = len;
    }

    /// The x, y and z buffers up to the last padded lane.
    fn padded(&self) -> (&[f64], &[f64], &[f64]) {
        let end = self.len.next_multiple_of(LANES);
        (
            &self.x[..end.min(self.x.len())],
            &self.y[..end.min(self.y.len())],
            &self.z[..end.min(self.z.len())],
        )
    }

    /// Replaces every offset by its coordinates (u, v, h) in the frame (`axis_u`, `axis_v`,
    /// `axis_h`). Padding stays zero.
    fn project(&mut self, axis_u: DVec3, axis_v: DVec3, axis_h: DVec3) {
        let end = self.len.next_multiple_of(LANES);
        for ((x, y), z) in self
            .x
            .iter_mut()
            .zip(&mut self.y)
            .zip(&mut self.z)
            .take(end)
        {
            let offset = DVec3::new(*x, *y, *z);
            (*x, *y, *z) = (offset.dot(axis_u), offset.dot(axis_v), offset.dot(axis_h));
        }
    }
}

/// Sums of `terms(x, y, z)` over all offsets, `N` sums at once.
///
/// Hot loop 2 of 2 (the neighbour gather is the other): every moment sum of the PCA and of the
/// quadric runs here. Neighbour i is summed into lane i mod LANES and the lanes are added at the
/// end: the lanes are independent and do identical work, which suits SIMD, and the fixed
/// assignment keeps the summation order — hence the result — deterministic. Keep `N` small
/// (≤ ~11) so that the running sums stay in the 16 SSE registers: one pass over all 20 quadric
/// sums spilled them to the stack and was measurably slower than two passes.
fn lane_sums<const N: usize>(
    (xs, ys, zs): (&[f64], &[f64], &[f64]),
    terms: impl Fn(f64, f64, f64) -> [f64; N],
) -> [f64; N] {
    let mut sums = [[0.0f64; LANES]; N];
    let chunks = xs
        .chunks_exact(LANES)
        .zip(ys.chunks_exact(LANES))
        .zip(zs.chunks_exact(LANES));
    for ((x, y), z) in chunks {
        for lane in 0..LANES {
            let values = terms(x[lane], y[lane], z[lane]);
            for (sum, value) in sums.iter_mut().zip(values) {
                sum[lane] += value;
            }
        }
    }
    sums.map(|lanes| lanes.iter().fold(0.0, |total, &lane| total + lane))
}

/// Least-squares quadric ĥ = a·u² + b·u·v + c·v² + d·u + e·v + f of the offsets' heights along
/// `normal` in the tangent frame; `None` if the normal equations are singular.
fn fit_quadric(
    offsets: &mut Offsets,
    tangent_u: DVec3,
    tangent_v: DVec3,
    normal: DVec3,
) -> Option<[f64; QUADRIC_UNKNOWNS]> {
    // The 6×6 normal matrix only holds 15 distinct monomial sums (u^i·v^j, i + j ≤ 4; the one of
    // degree 0 is the count) and the right-hand side 6 more (h·u^i·v^j, i + j ≤ 2). They are
    // summed in two passes of 9 and 11 sums, so that each pass keeps its sums in registers.
    offsets.project(tangent_u, tangent_v, normal);
    let [u4, u3v, u2v2, uv3, v4, u3, u2v, uv2, v3] = lane_sums(offsets.padded(), |u, v, _| {
        let (uu, uv, vv) = (u * u, u * v, v * v);
        [
            uu * uu,
            uu * uv,
            uu * vv,
            uv * vv,
            vv * vv,
            uu * u,
            uu * v,
            u * vv,
            v * vv,
        ]
    });
    let [u2, uv, v2, u1, v1, hu2, huv, hv2, hu, hv, h] = lane_sums(offsets.padded(), |u, v, h| {
        let (uu, uv, vv) = (u * u, u * v, v * v);
        [uu, uv, vv, u, v, h * uu, h * uv, h * vv, h * u, h * v, h]
    });
    let n = offsets.len as f64;
    let r = [hu2, huv, hv2, hu, hv, h];
    // Rows/columns in the order of the unknowns (a, b, c, d, e, f) ↔ (u², uv, v², u, v, 1).
    let normal_matrix = [
        [u4, u3v, u2v2, u3, u2v, u2],
        [u3v, u2v2, uv3, u2v, uv2, uv],
        [u2v2, uv3, v4, uv2, v3, v2],
        [u3, u2v, uv2, u2, uv, u1],
        [u2v, uv2, v3, uv, v2, v1],
        [u2, uv, v2, u1, v1, n],
    ];
    solve_spd(normal_matrix, r)
}

/// Unit normal of a neighbourhood by PCA, oriented to the sky (+z); `None` when the
/// neighbourhood is collinear or a single point.
fn pca_normal(offsets: &Offsets) -> Option<DVec3> {
    if offsets.len == 0 {
        return None;
    }
    // One pass over raw moments: the offsets are relative to the query point and bounded by 1,
    // so E[x·xᵀ] − E[x]·E[x]ᵀ loses nothing noticeable to cancellation.
    let [sx, sy, sz, xx, xy, xz, yy, yz, zz] = lane_sums(offsets.padded(), |x, y, z| {
        [x, y, z, x * x, x * y, x * z, y * y, y * z, z * z]
    });
    let sum = DVec3::new(sx, sy, sz);
    let count = offsets.len as f64;
    let mean = sum / count;
    let covariance = [
        [
            xx / count - mean.x * mean.x,
            xy / count - mean.x * mean.y,
            xz / count - mean.x * mean.z,
        ],
        [
            0.0,
            yy / count - mean.y * mean.y,
            yz / count - mean.y * mean.z,
        ],
        [0.0, 0.0, zz / count - mean.z * mean.z],
    ];
    let eigen = symmetric_eigen3(covariance);
    let [_, middle, largest] = eigen.values;
    if !(largest > 0.0 && middle > DEGENERATE_SPREAD * largest) {
        return None;
    }
    let normal = eigen.vectors[0].normalize_or_zero();
    if normal == DVec3::ZERO {
        return None;
    }
    Some(orient_to_sky(normal))
}

/// Flips `normal` into the upper half space; an exactly horizontal normal gets a fixed, documented
/// tie-break (first non-zero of x, y positive) so that the result stays deterministic.
fn orient_to_sky(normal: DVec3) -> DVec3 {
    let flip = if normal.z != 0.0 {
        normal.z < 0.0
    } else if normal.x != 0.0 {
        normal.x < 0.0
    } else {
        normal.y < 0.0
    };
    if flip {
        -normal
    } else {
        normal
    }
}

/// Solves the symmetric positive (semi)definite system `m·x = rhs` (upper triangle of `m` read)
/// by Jacobi equilibration and Cholesky; `None` if the system is numerically singular.
// Dense fixed-size linear algebra reads best with indices; every bound is the constant N.
#[allow(clippy::needless_range_loop)]
fn solve_spd(
    mut m: [[f64; QUADRIC_UNKNOWNS]; QUADRIC_UNKNOWNS],
    rhs: [f64; QUADRIC_UNKNOWNS],
) -> Option<[f64; QUADRIC_UNKNOWNS]> {
    const N: usize = QUADRIC_UNKNOWNS;
    // Mirror the upper triangle; all indices below are loop-bounded by N, the array size.
    for i in 0..N {
        for j in 0..i {
            m[i][j] = m[j][i];
        }
    }
    // Equilibrate to a unit diagonal so that the pivot threshold is scale free.
    let mut scale = [0.0f64; N];
    for i in 0..N {
        if !(m[i][i] > 0.0 && m[i][i].is_finite()) {
            return None;
        }
        scale[i] = 1.0 / m[i][i].sqrt();
    }
    for i in 0..N {
        for j in 0..N {
            m[i][j] *= scale[i] * scale[j];
        }
    }
    // In-place Cholesky: lower triangle of `m` becomes L with m = L·Lᵀ.
    for j in 0..N {
        let mut pivot = m[j][j];
        for k in 0..j {
            pivot -= m[j][k] * m[j][k];
        }
        if pivot.is_nan() || pivot <= SINGULAR_PIVOT {
            return None;
        }
        let diagonal = pivot.sqrt();
        m[j][j] = diagonal;
        for i in (j + 1)..N {
            let mut value = m[i][j];
            for k in 0..j {
                value -= m[i][k] * m[j][k];
            }
            m[i][j] = value / diagonal;
        }
    }
    // Forward then backward substitution on the scaled right-hand side.
    let mut y = [0.0f64; N];
    for i in 0..N {
        let mut value = rhs[i] * scale[i];
        for k in 0..i {
            value -= m[i][k] * y[k];
        }
        y[i] = value / m[i][i];
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        let mut value = y[i];
        for k in (i + 1)..N {
            value -= m[k][i] * x[k];
        }
        x[i] = value / m[i][i];
    }
    let solution = std::array::from_fn(|i| x[i] * scale[i]);
    Some(solution)
}

/// Signed principal curvatures (k1 ≥ k2) at the origin of the graph h(u, v) with gradient
/// (h_u, h_v) and Hessian (h_uu, h_uv, h_vv).
///
/// Exact formulas for a Monge patch: with W² = 1 + h_u² + h_v², the Gaussian curvature is
/// K = (h_uu·h_vv − h_uv²)/W⁴ and the mean curvature with respect to the upward normal is
/// H = ((1 + h_v²)·h_uu − 2·h_u·h_v·h_uv + (1 + h_u²)·h_vv)/(2·W³). The upward normal is the
/// sky-facing one, and a dome has H < 0 with respect to it, so the signed mean curvature is −H;
/// K is unchanged by the sign flip. The principal curvatures are −H ± √(H² − K).
fn signed_principal_curvatures(h_u: f64, h_v: f64, h_uu: f64, h_uv: f64, h_vv: f64) -> (f64, f64) {
    let w_squared = 1.0 + h_u * h_u + h_v * h_v;
    let gaussian = (h_uu * h_vv - h_uv * h_uv) / (w_squared * w_squared);
    let mean_upward = ((1.0 + h_v * h_v) * h_uu - 2.0 * h_u * h_v * h_uv
        + (1.0 + h_u * h_u) * h_vv)
        / (2.0 * w_squared * w_squared.sqrt());
    let mean = -mean_upward;
    // H² − K ≥ 0 analytically; clamp the rounding error.
    let spread = (mean * mean - gaussian).max(0.0).sqrt();
    (mean + spread, mean - spread)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graph_curvatures_of_paraboloids() {
        // h = -(u² + v²)/(2R): dome of radius R at its top.
        let (k1, k2) = signed_principal_curvatures(0.0, 0.0, -2.0, 0.0, -2.0);
        assert!((k1 - 2.0).abs() < 1e-12 && (k2 - 2.0).abs() < 1e-12);
        let (k1, k2) = signed_principal_curvatures(0.0, 0.0, 2.0, 0.0, 2.0);
        assert!((k1 + 2.0).abs() < 1e-12 && (k2 + 2.0).abs() < 1e-12);
        // Saddle h = u·v: principal curvatures ±1.
        let (k1, k2) = signed_principal_curvatures(0.0, 0.0, 0.0, 1.0, 0.0);
        assert!((k1 - 1.0).abs() < 1e-12 && (k2 + 1.0).abs() < 1e-12);
        // Tilted cylinder h = u·t − v²/2: the gradient shortens nothing along v.
        let (k1, k2) = signed_principal_curvatures(0.5, 0.0, 0.0, 0.0, -1.0);
        assert!(k2.abs() < 1e-12);
        assert!((k1 - 1.0 / 1.25f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn spd_solver_solves_and_detects_singularity() {
        let mut m = [[0.0; 6]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, entry) in row.iter_mut().enumerate() {
                *entry = if i == j { 4.0 + i as f64 } else { 0.5 };
            }
        }
        let x_true = [1.0, -2.0, 3.0, 0.5, -0.25, 7.0];
        let mut rhs = [0.0; 6];
        for i in 0..6 {
            rhs[i] = (0..6).map(|j| m[i][j] * x_true[j]).sum();
        }
        let x = solve_spd(m, rhs).unwrap();
        for i in 0..6 {
            assert!((x[i] - x_true[i]).abs() < 1e-12);
        }
        // Two identical columns: singular.
        let mut singular = [[1.0; 6]; 6];
        for (i, row) in singular.iter_mut().enumerate() {
            row[i] = 2.0;
        }
        for row in singular.iter_mut() {
            row[1] = row[0];
        }
        singular[1] = singular[0];
        assert!(solve_spd(singular, rhs).is_none());
    }

    #[test]
    fn horizontal_normal_tie_break() {
        assert_eq!(orient_to_sky(DVec3::new(-1.0, 0.0, 0.0)), DVec3::X);
        assert_eq!(orient_to_sky(DVec3::new(0.0, -1.0, 0.0)), DVec3::Y);
        assert_eq!(
            orient_to_sky(DVec3::new(0.0, 0.6, -0.8)),
            DVec3::new(0.0, -0.6, 0.8)
        );
    }
}
