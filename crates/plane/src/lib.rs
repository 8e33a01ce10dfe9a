//! Regression plane and terrain frame Σ_T (SRL-GTD stage 3).
//!
//! This stage fits the least-squares regression plane of a point cloud and builds the terrain
//! frame on it, as in Sec. 2.5.2 of the thesis (Eq. 2-13 … 2-21, Listings A.1–A.2):
//!
//! * the centroid r_CT is the mean of the points (Eq. 2-14) and becomes the frame origin;
//! * the deviation matrix X holds the points minus the centroid (Eq. 2-15); the normal n_T is
//!   the eigenvector of the symmetric 3×3 scatter matrix X·Xᵀ with the smallest eigenvalue,
//!   computed in f64 with cyclic Jacobi rotations ([`fit_plane`]);
//! * z_T is ±n_T, oriented by the viewpoint rule of Eq. 2-16 (z_T = n_T if r_CT·n_T < 0, so z_T
//!   points from the plane toward the side the viewpoint is on — the sky for a sensor looking
//!   down), or by an "up" hint when the viewpoint rule is ill-conditioned ([`OrientationPolicy`]:
//!   the viewpoint lies nearly in the plane, as docs/METHOD.md says, or inside the cloud's slab, which
//!   docs/METHOD.md's angle test misses for world-frame maps whose origin is right under the centroid);
//! * y_T = (r_CT × z_T)/‖r_CT × z_T‖ (Eq. 2-17) and x_T = y_T × z_T. The thesis writes
//!   x_T = z_T × y_T (Eq. 2-18), which gives a left-handed frame; docs/METHOD.md requires a right-handed
//!   one, so this crate uses y_T × z_T. When r_CT is nearly parallel to z_T the input x axis
//!   projected onto the plane is used instead;
//! * points are mapped with P_T = Rᵀ(P − r_CT) (Eq. 2-20/2-21, [`TerrainFrame::to_terrain`]).
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_plane::{terrain_frame, OrientationPolicy, OrientationRule};
//!
//! // A flat patch 1 m below a sensor whose z axis points down at it (camera-like frame).
//! let points: Vec<DVec3> = (0..100)
//!     .map(|i| DVec3::new(f64::from(i % 10) * 0.1, f64::from(i / 10) * 0.1 + 0.3, 1.0))
//!     .collect();
//! let (frame, diagnostics) = terrain_frame(&points, &OrientationPolicy::default())?;
//! assert_eq!(diagnostics.orientation_rule, OrientationRule::Viewpoint);
//! // z_T points back at the sensor (the sky).
//! assert!((frame.z_axis() - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-9);
//! // The cloud lies in the terrain x-y plane.
//! assert!(frame.to_terrain_all(&points).iter().all(|p| p.z.abs() < 1e-9));
//! # Ok::<(), gtd_plane::PlaneError>(())
//! ```

use glam::{DMat3, DVec3};

mod gtd;
pub use gtd::tilt_rotation;
pub use gtd::{
    classify, lower_envelope_plane, terrain_frame_gtd, CloudKind, EnvelopePlane, GtdFramePolicy,
    KindChoice, KindDecision, KindEvidence, ENVELOPE_KEEP_SIGMAS, ENVELOPE_MAX_ITERATIONS,
    ENVELOPE_MIN_FRACTION, FAR_ORIGIN_RATIO, GRAZING_ELEVATION, INSIDE_SLAB_FRACTION,
    MAX_VIEW_CONE_DEG, MOMENT_CONDITION_MIN, UP_CONDITION_MIN,
};

/// Relative eigenvalue tolerance for collinearity: the cloud is refused as collinear when the
/// middle eigenvalue of the scatter matrix is at most this fraction of the largest one, i.e.
/// when its RMS width across the line is below about 1e-5 of its RMS length. Rounding noise of
/// truly collinear f64 points sits near 1e-32, real thin strips (1 mm × 1 m: 1e-6) pass.
pub const COLLINEAR_EIGENVALUE_RATIO: f64 = 1e-10;

/// Below this |r̂_CT·n_T| the viewpoint rule of Eq. 2-16 is considered ill-conditioned
/// (the viewpoint lies nearly in the plane) and [`OrientationMode::Auto`] uses the up hint.
pub const VIEWPOINT_CONDITION_MIN: f64 = 0.1;

/// [`OrientationMode::Auto`] also refuses the viewpoint rule when more than this fraction of the
/// points lies beyond the viewpoint along the normal, i.e. when the viewpoint sits inside the
/// cloud's slab instead of seeing the surface from one side. A sensor's own cloud has none
/// there (0 in all eight reference clouds recorded from a sensor or robot), while world-frame
/// maps with the origin on the ground have 5–45 % — and can still pass the angle test, e.g.
/// `artificial_rocks.pcd` (|r̂_CT·n_T| = 0.85, origin 15 cm below the centroid, inside the rocks).
pub const VIEWPOINT_MAX_FRACTION_BEYOND: f64 = 0.01;

/// Below this ‖r̂_CT × z_T‖ Eq. 2-17 is considered ill-conditioned (the viewpoint lies nearly on
/// the normal through the centroid) and the input x axis is projected onto the plane instead.
pub const CROSS_CONDITION_MIN: f64 = 0.1;

/// Least-squares regression plane of a point cloud (Eq. 2-14, 2-15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Centroid r_CT of the points (Eq. 2-14), in the input frame.
    pub centroid: DVec3,
    /// Unit normal n_T: eigenvector of X·Xᵀ with the smallest eigenvalue. Its sign is canonical
    /// (largest-magnitude component positive), not oriented; see [`terrain_frame`] for that.
    pub normal: DVec3,
    /// Eigenvalues of the scatter matrix X·Xᵀ, ascending (m²). `eigenvalues[0]` is the sum of
    /// squared point–plane distances.
    pub eigenvalues: [f64; 3],
}

/// Why a plane or terrain frame could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaneError {
    /// The cloud has no points.
    #[error("points: the cloud is empty, a plane needs at least 3 points")]
    Empty,
    /// The cloud has fewer than 3 points.
    #[error("points: a plane needs at least 3 points, got {count}")]
    TooFewPoints {
        /// Number of points given.
        count: usize,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("points[{index}]: coordinate is not finite ({point})")]
    NonFinite {
        /// Index of the first offending point.
        index: usize,
        /// The offending point.
        point: DVec3,
    },
    /// All points coincide, no plane is defined.
    #[error("points: all {count} points are identical, no plane is defined")]
    AllIdentical {
        /// Number of points given.
        count: usize,
    },
    /// The points lie on one line (see [`COLLINEAR_EIGENVALUE_RATIO`]).
    #[error(
        "points: the points are collinear (middle/largest scatter eigenvalue {ratio:e} <= {})",
        COLLINEAR_EIGENVALUE_RATIO
    )]
    Collinear {
        /// Ratio of the middle to the largest eigenvalue of the scatter matrix.
        ratio: f64,
    },
    /// The coordinates are so large that the centroid or the scatter matrix overflows f64.
    #[error("points: coordinates too large, the scatter matrix overflows f64")]
    Overflow,
    /// A field of the [`OrientationPolicy`] is unusable.
    #[error("policy.{field}: {reason}")]
    InvalidPolicy {
        /// Name of the offending field.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// Fits the least-squares regression plane of `points` (Eq. 2-14, 2-15, Listing A.1).
///
/// The centroid is subtracted before the scatter matrix is formed (two-pass mean) and the
/// deviations are scaled to unit magnitude, so precision does not depend on where the cloud
/// lies; the symmetric eigenproblem is solved with cyclic Jacobi rotations in f64.
///
/// ```rust
/// use glam::DVec3;
/// let points = [
///     DVec3::new(0.0, 0.0, 1.0),
///     DVec3::new(1.0, 0.0, 1.0),
///     DVec3::new(0.0, 1.0, 1.0),
///     DVec3::new(1.0, 1.0, 1.0),
/// ];
/// let plane = gtd_plane::fit_plane(&points)?;
/// assert!((plane.normal - DVec3::Z).length() < 1e-12);
/// assert_eq!(plane.centroid, DVec3::new(0.5, 0.5, 1.0));
/// # Ok::<(), gtd_plane::PlaneError>(())
/// ```
///
/// # Errors
/// [`PlaneError::Empty`], [`PlaneError::TooFewPoints`] (< 3), [`PlaneError::NonFinite`],
/// [`PlaneError::AllIdentical`], [`PlaneError::Collinear`], [`PlaneError::Overflow`].
pub fn fit_plane(points: &[DVec3]) -> Result<Plane, PlaneError> {
    let Some(&first) = points.first() else {
        return Err(PlaneError::Empty);
    };
    if points.len() < 3 {
        return Err(PlaneError::TooFewPoints {
            count: points.len(),
        });
    }
    if let Some((index, &point)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(PlaneError::NonFinite { index, point });
    }
    if points.iter().all(|&p| p == first) {
        return Err(PlaneError::AllIdentical {
            count: points.len(),
        });
    }

    let centroid = mean(points)?;
    // Scale the deviations by their largest component so the scatter neither overflows nor
    // underflows; eigenvectors are scale-invariant, eigenvalues are scaled back.
    let scale = points
        .iter()
        .map(|&p| (p - centroid).abs().max_element())
        .fold(0.0_f64, f64::max);
    if !scale.is_finite() {
        return Err(PlaneError::Overflow);
    }
    if scale == 0.0 {
        // Distinct points but zero deviation cannot happen (the mean cannot equal every point);
        // treat it as identical points to stay panic-free.
        return Err(PlaneError::AllIdentical {
            count: points.len(),
        });
    }
    let inv_scale = 1.0 / scale;
    let mut scatter = [[0.0_f64; 3]; 3];
    for &p in points {
        let d = ((p - centroid) * inv_scale).to_array();
        for (row, &dr) in scatter.iter_mut().zip(d.iter()) {
            for (cell, &dc) in row.iter_mut().zip(d.iter()) {
                *cell += dr * dc;
            }
        }
    }
    let (values, vectors) = symmetric_eigen_3x3(scatter);
    let scale_sq = scale * scale;
    let eigenvalues = values.map(|v| (v * scale_sq).max(0.0));
    if eigenvalues.iter().any(|v| !v.is_finite()) {
        return Err(PlaneError::Overflow);
    }
    let [_, middle, largest] = values;
    let ratio = if largest > 0.0 { middle / largest } else { 0.0 };
    if ratio <= COLLINEAR_EIGENVALUE_RATIO {
        return Err(PlaneError::Collinear { ratio });
    }
    let normal = canonical_sign(vectors[0].normalize());
    // The solver's smallest eigenvalue carries an absolute error of ~1e-16·λ_max; recompute it
    // as nᵀ(X·Xᵀ)n = Σ((p − c)·n)², exact up to the rounding of the points themselves.
    let smallest = points
        .iter()
        .map(|&p| {
            let d = (p - centroid).dot(normal);
            d * d
        })
        .sum::<f64>()
        .min(eigenvalues[1]);
    Ok(Plane {
        centroid,
        normal,
        eigenvalues: [smallest, eigenvalues[1], eigenvalues[2]],
    })
}

/// Two-pass mean: a first estimate, then the mean of the residuals, for full f64 precision even
/// when the cloud lies far from the origin.
pub(crate) fn mean(points: &[DVec3]) -> Result<DVec3, PlaneError> {
    let inv_n = 1.0 / points.len() as f64;
    // Summing p·(1/N) instead of p avoids overflow for coordinates near f64::MAX.
    let estimate = points.iter().fold(DVec3::ZERO, |acc, &p| acc + p * inv_n);
    let correction = points
        .iter()
        .fold(DVec3::ZERO, |acc, &p| acc + (p - estimate) * inv_n);
    let centroid = estimate + correction;
    if centroid.is_finite() {
        Ok(centroid)
    } else {
        Err(PlaneError::Overflow)
    }
}

/// Flips `v` so that its largest-magnitude component (first on ties) is positive, making the
/// solver's arbitrary eigenvector sign reproducible and documented.
fn canonical_sign(v: DVec3) -> DVec3 {
    let a = v.abs();
    let dominant = if a.x >= a.y && a.x >= a.z {
        v.x
    } else if a.y >= a.z {
        v.y
    } else {
        v.z
    };
    if dominant < 0.0 {
        -v
    } else {
        v
    }
}

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations.
///
/// Returns the eigenvalues ascending and the matching unit eigenvectors. Jacobi is chosen over
/// the analytic (trigonometric) method because its eigenvectors stay accurate to machine
/// precision relative to the largest eigenvalue, also for the near-zero smallest eigenvalue
/// of a flat cloud.
fn symmetric_eigen_3x3(matrix: [[f64; 3]; 3]) -> ([f64; 3], [DVec3; 3]) {
    let mut a = matrix;
    // Columns of v are the eigenvector estimates.
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];
    for _sweep in 0..64 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        // Converged when the off-diagonal part is negligible at f64 precision.
        if off == 0.0 || off <= diag * 1e-36 {
            break;
        }
        for &(p, q) in &PAIRS {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            // Smaller root of t² + 2θt − 1 = 0 (rotation angle ≤ π/4); guard θ² overflow.
            let t = if theta.abs() > 1e150 {
                0.5 / theta
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with J the rotation in the (p, q) plane.
            for row in &mut a {
                let akp = row[p];
                let akq = row[q];
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            for (k, (&apk, &aqk)) in row_p.iter().zip(row_q.iter()).enumerate() {
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0_usize, 1, 2];
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let values = order.map(|i| a[i][i]);
    let vectors = order.map(|i| DVec3::new(v[0][i], v[1][i], v[2][i]));
    (values, vectors)
}

/// Which rule [`terrain_frame`] uses to orient z_T.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrientationMode {
    /// docs/METHOD.md default: the viewpoint rule of Eq. 2-16, falling back to the up hint when it is
    /// ill-conditioned — typical for pre-scanned maps in a world frame whose origin lies on the
    /// ground: when |r̂_CT·n_T| < [`VIEWPOINT_CONDITION_MIN`] (r_CT relative to the viewpoint),
    /// as docs/METHOD.md says, and also when more than [`VIEWPOINT_MAX_FRACTION_BEYOND`] of the points
    /// lie beyond the viewpoint along the normal (the viewpoint is inside the terrain slab).
    #[default]
    Auto,
    /// Always the viewpoint rule of Eq. 2-16, however ill-conditioned.
    Viewpoint,
    /// Always the up hint: z_T = ±n_T with z_T·up > 0.
    UpHint,
}

/// How [`terrain_frame`] orients the terrain frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationPolicy {
    /// Rule selection.
    pub mode: OrientationMode,
    /// Viewpoint (sensor or robot position) in the input frame, for Eq. 2-16 and 2-17.
    pub viewpoint: DVec3,
    /// "Up" direction in the input frame (any length > 0), for the up-hint rule.
    pub up: DVec3,
}

impl Default for OrientationPolicy {
    /// Auto mode, viewpoint at the input origin, up = input +z.
    fn default() -> Self {
        Self {
            mode: OrientationMode::Auto,
            viewpoint: DVec3::ZERO,
            up: DVec3::Z,
        }
    }
}

/// The rule that actually oriented z_T.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrientationRule {
    /// Eq. 2-16: z_T = n_T if r_CT·n_T < 0, else −n_T.
    Viewpoint,
    /// Up hint: z_T·up > 0.
    UpHint,
    /// Method `gtd`, world frame with an ill-conditioned up hint (a wall): z_T toward the side
    /// the terrain's protrusions point to (positive skewness of the offsets).
    FreeSide,
}

/// The rule that actually chose x_T and y_T.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisRule {
    /// Eq. 2-17: y_T ∥ r_CT × z_T, x_T = y_T × z_T.
    CentroidCross,
    /// x_T = input x (or input y when x is nearly parallel to z_T) projected onto the plane,
    /// y_T = z_T × x_T; used when ‖r̂_CT × z_T‖ < [`CROSS_CONDITION_MIN`], and whenever the up
    /// hint oriented z_T (the viewpoint is then not a sensor and must not choose the yaw).
    InputAxisProjection,
    /// Method `gtd`, world frame: x_T along a side of the smallest-area rectangle around the
    /// cloud's footprint, the one of the four directions nearest the in-plane third moment
    /// Σ q·|q|² about the centroid: directions that turn with the cloud (yaw invariance).
    CloudMoment,
}

/// The terrain frame Σ_T expressed in the input frame (Eq. 2-19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainFrame {
    /// Origin of Σ_T (the centroid r_CT) in the input frame.
    pub origin: DVec3,
    /// Rotation T_CT whose columns are x_T, y_T, z_T in the input frame (orthonormal, det +1).
    pub rotation: DMat3,
}

impl TerrainFrame {
    /// The identity frame (terrain = input), handy for tests and already-aligned clouds.
    pub const IDENTITY: Self = Self {
        origin: DVec3::ZERO,
        rotation: DMat3::IDENTITY,
    };

    /// Maps an input-frame point into the terrain frame: Rᵀ(p − origin) (Eq. 2-21).
    pub fn to_terrain(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.origin)
    }

    /// Maps a terrain-frame point back into the input frame: R·p + origin.
    pub fn to_input(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.origin
    }

    /// Maps every input-frame point into the terrain frame, keeping the order.
    pub fn to_terrain_all(&self, points: &[DVec3]) -> Vec<DVec3> {
        let inverse = self.rotation.transpose();
        points
            .iter()
            .map(|&p| inverse * (p - self.origin))
            .collect()
    }

    /// Maps every terrain-frame point back into the input frame, keeping the order.
    pub fn to_input_all(&self, points: &[DVec3]) -> Vec<DVec3> {
        points.iter().map(|&p| self.to_input(p)).collect()
    }

    /// x_T in the input frame.
    pub fn x_axis(&self) -> DVec3 {
        self.rotation.x_axis
    }

    /// y_T in the input frame.
    pub fn y_axis(&self) -> DVec3 {
        self.rotation.y_axis
    }

    /// z_T (the sky-pointing plane normal) in the input frame.
    pub fn z_axis(&self) -> DVec3 {
        self.rotation.z_axis
    }
}

/// How the terrain frame was obtained, for reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDiagnostics {
    /// The fitted regression plane.
    pub plane: Plane,
    /// The rule that oriented z_T.
    pub orientation_rule: OrientationRule,
    /// The rule that chose x_T / y_T.
    pub axis_rule: AxisRule,
    /// RMS distance of the points to the plane (m).
    pub rms_distance: f64,
    /// Angle between z_T and the input +z axis (rad, 0 … π).
    pub tilt_from_input_z_rad: f64,
    /// Fraction of the points lying beyond the viewpoint along the normal (0 for a sensor's
    /// own cloud); see [`VIEWPOINT_MAX_FRACTION_BEYOND`].
    pub fraction_beyond_viewpoint: f64,
    /// Method `gtd`: the cloud kind the frame was built for (`None`: method `thesis`).
    pub kind: Option<CloudKind>,
    /// Method `gtd`: why that kind (`"forced"` when it was given).
    pub kind_reason: &'static str,
    /// Method `gtd`: the evidence for the kind or the orientation was weak.
    pub weak_evidence: bool,
    /// Method `gtd`, kind decided automatically: the figures it was decided on.
    pub evidence: Option<KindEvidence>,
    /// Method `gtd`: skewness of the offsets along z_T (positive: protrusions point to the sky).
    pub skewness: Option<f64>,
    /// Method `gtd`: the lower-envelope refit, once applied.
    pub envelope: Option<EnvelopePlane>,
}

/// Fits the regression plane of `points` and builds the right-handed terrain frame on it
/// (Eq. 2-14 … 2-19), oriented by `policy`.
///
/// ```rust
/// use glam::DVec3;
/// use gtd_plane::{terrain_frame, OrientationPolicy, OrientationRule};
///
/// // World-frame map with the origin on the ground: the viewpoint rule is ill-conditioned,
/// // Auto falls back to the up hint (+z).
/// let points: Vec<DVec3> = (0..400)
///     .map(|i| {
///         let (x, y) = (f64::from(i % 20) * 0.1 - 1.0, f64::from(i / 20) * 0.1 - 1.0);
///         DVec3::new(x, y, 0.02 * (3.0 * x).sin() * y)
///     })
///     .collect();
/// let (frame, diagnostics) = terrain_frame(&points, &OrientationPolicy::default())?;
/// assert_eq!(diagnostics.orientation_rule, OrientationRule::UpHint);
/// assert!(frame.z_axis().z > 0.99);
/// # Ok::<(), gtd_plane::PlaneError>(())
/// ```
///
/// # Errors
/// Those of [`fit_plane`], and [`PlaneError::InvalidPolicy`] for a non-finite viewpoint or a
/// non-finite or zero up vector.
pub fn terrain_frame(
    points: &[DVec3],
    policy: &OrientationPolicy,
) -> Result<(TerrainFrame, FrameDiagnostics), PlaneError> {
    validate_policy(policy)?;
    let plane = fit_plane(points)?;
    let normal = plane.normal;
    let to_centroid = plane.centroid - policy.viewpoint;
    let distance = to_centroid.length();

    let viewpoint_offset = to_centroid.dot(normal);
    let fraction_beyond_viewpoint =
        fraction_beyond(points, policy.viewpoint, normal, viewpoint_offset);
    let viewpoint_well_conditioned = distance > 0.0
        && distance.is_finite()
        && (viewpoint_offset / distance).abs() >= VIEWPOINT_CONDITION_MIN
        && fraction_beyond_viewpoint <= VIEWPOINT_MAX_FRACTION_BEYOND;
    let orientation_rule = match policy.mode {
        OrientationMode::Viewpoint => OrientationRule::Viewpoint,
        OrientationMode::UpHint => OrientationRule::UpHint,
        OrientationMode::Auto if viewpoint_well_conditioned => OrientationRule::Viewpoint,
        OrientationMode::Auto => OrientationRule::UpHint,
    };
    let z_axis = match orientation_rule {
        // Eq. 2-16.
        OrientationRule::Viewpoint if viewpoint_offset < 0.0 => normal,
        OrientationRule::Viewpoint => -normal,
        // A plane exactly parallel to `up` keeps the canonical normal sign.
        OrientationRule::UpHint | OrientationRule::FreeSide if normal.dot(policy.up) < 0.0 => {
            -normal
        }
        OrientationRule::UpHint | OrientationRule::FreeSide => normal,
    };

    let cross = to_centroid.cross(z_axis);
    let cross_length = cross.length();
    // With the up hint the viewpoint did not decide the frame (typically a world-frame map whose
    // origin is no sensor), so neither should it pick the yaw: keep x_T along the input x axis,
    // as a user looking at a world-frame map expects.
    let cross_well_conditioned = orientation_rule == OrientationRule::Viewpoint
        && distance > 0.0
        && cross_length.is_finite()
        && cross_length / distance >= CROSS_CONDITION_MIN;
    let (x_seed, axis_rule) = if cross_well_conditioned {
        // Eq. 2-17 and x_T = y_T × z_T (right-handed, unlike Eq. 2-18's z_T × y_T).
        let y_axis = cross / cross_length;
        (y_axis.cross(z_axis), AxisRule::CentroidCross)
    } else {
        let project = |axis: DVec3| axis - axis.dot(z_axis) * z_axis;
        let projected_x = project(DVec3::X);
        let seed = if projected_x.length() >= CROSS_CONDITION_MIN {
            projected_x
        } else {
            project(DVec3::Y)
        };
        (seed, AxisRule::InputAxisProjection)
    };
    // Re-orthonormalise (Gram–Schmidt against z_T) so the frame is orthonormal to f64 precision.
    let x_axis = (x_seed - x_seed.dot(z_axis) * z_axis).normalize();
    let y_axis = z_axis.cross(x_axis).normalize();
    let frame = TerrainFrame {
        origin: plane.centroid,
        rotation: DMat3::from_cols(x_axis, y_axis, z_axis),
    };

    let diagnostics = FrameDiagnostics {
        plane,
        orientation_rule,
        axis_rule,
        rms_distance: (plane.eigenvalues[0] / points.len() as f64).sqrt(),
        tilt_from_input_z_rad: z_axis.z.clamp(-1.0, 1.0).acos(),
        fraction_beyond_viewpoint,
        kind: None,
        kind_reason: "",
        weak_evidence: false,
        evidence: None,
        skewness: None,
        envelope: None,
    };
    Ok((frame, diagnostics))
}

/// Fraction of `points` farther from the plane (normal `normal`) than `viewpoint`, on the
/// viewpoint's side of it; `offset` is (centroid − viewpoint)·normal, so the viewpoint lies on
/// the −offset side of the centroid. 0 for a sensor's own cloud.
pub(crate) fn fraction_beyond(
    points: &[DVec3],
    viewpoint: DVec3,
    normal: DVec3,
    offset: f64,
) -> f64 {
    let beyond = points
        .iter()
        .filter(|&&p| {
            let b = (p - viewpoint).dot(normal);
            if offset < 0.0 {
                b > 0.0
            } else {
                b < 0.0
            }
        })
        .count();
    beyond as f64 / points.len() as f64
}

pub(crate) fn validate_policy(policy: &OrientationPolicy) -> Result<(), PlaneError> {
    if !policy.viewpoint.is_finite() {
        return Err(PlaneError::InvalidPolicy {
            field: "viewpoint",
            reason: "must be finite",
        });
    }
    if !policy.up.is_finite() {
        return Err(PlaneError::InvalidPolicy {
            field: "up",
            reason: "must be finite",
        });
    }
    if policy.up == DVec3::ZERO {
        return Err(PlaneError::InvalidPolicy {
            field: "up",
            reason: "must not be the zero vector",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_diagonalises_known_matrix() {
        let m = [[4.0, 1.0, 2.0], [1.0, 3.0, 0.5], [2.0, 0.5, 1.0]];
        let (values, vectors) = symmetric_eigen_3x3(m);
        assert!(values[0] <= values[1] && values[1] <= values[2]);
        let mat = DMat3::from_cols_array_2d(&m); // symmetric: row/column order irrelevant
        for (value, vector) in values.iter().zip(vectors.iter()) {
            assert!((mat * *vector - *vector * *value).length() < 1e-12);
            assert!((vector.length() - 1.0).abs() < 1e-12);
        }
        let trace: f64 = values.iter().sum();
        assert!((trace - 8.0).abs() < 1e-12);
    }

    #[test]
    fn jacobi_handles_diagonal_and_repeated_eigenvalues() {
        let (values, _) = symmetric_eigen_3x3([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(values, [1.0, 2.0, 2.0]);
    }

    #[test]
    fn errors_name_the_fault() {
        assert_eq!(fit_plane(&[]), Err(PlaneError::Empty));
        assert_eq!(
            fit_plane(&[DVec3::ZERO, DVec3::X]),
            Err(PlaneError::TooFewPoints { count: 2 })
        );
        let bad = [DVec3::ZERO, DVec3::X, DVec3::new(0.0, f64::NAN, 0.0)];
        assert!(matches!(
            fit_plane(&bad),
            Err(PlaneError::NonFinite { index: 2, .. })
        ));
        assert_eq!(
            fit_plane(&[DVec3::splat(0.1); 5]),
            Err(PlaneError::AllIdentical { count: 5 })
        );
        let line: Vec<DVec3> = (0..10)
            .map(|i| DVec3::new(0.1, 0.2, 0.3) * f64::from(i) + DVec3::ONE)
            .collect();
        assert!(matches!(
            fit_plane(&line),
            Err(PlaneError::Collinear { .. })
        ));
        let err = fit_plane(&bad).unwrap_err().to_string();
        assert!(err.contains("points[2]"), "{err}");
        let policy = OrientationPolicy {
            up: DVec3::ZERO,
            ..OrientationPolicy::default()
        };
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!(terrain_frame(&tri, &policy)
            .unwrap_err()
            .to_string()
            .contains("policy.up"));
    }

    #[test]
    fn huge_coordinates_do_not_panic() {
        let big = [
            DVec3::new(f64::MAX, 0.0, 0.0),
            DVec3::new(-f64::MAX, 0.0, 0.0),
            DVec3::new(0.0, f64::MAX, 1.0),
        ];
        // Either a plane or an overflow error, never a panic or NaN normal.
        if let Ok(plane) = fit_plane(&big) {
            assert!(plane.normal.is_finite());
        }
    }

    #[test]
    fn thin_strip_is_a_plane_not_a_line() {
        // 1 m × 1 mm strip: λ_mid/λ_max ≈ 1e-6, well above the collinear tolerance.
        let strip: Vec<DVec3> = (0..200)
            .map(|i| DVec3::new(f64::from(i / 2) * 0.01, f64::from(i % 2) * 0.001, 0.0))
            .collect();
        let plane = fit_plane(&strip).unwrap();
        assert!((plane.normal - DVec3::Z).length() < 1e-9);
    }

    #[test]
    fn sensor_directly_above_uses_input_axis_projection() {
        let points: Vec<DVec3> = (0..25)
            .map(|i| DVec3::new(f64::from(i % 5) - 2.0, f64::from(i / 5) - 2.0, -1.0))
            .collect();
        let (frame, diag) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
        assert_eq!(diag.orientation_rule, OrientationRule::Viewpoint);
        assert_eq!(diag.axis_rule, AxisRule::InputAxisProjection);
        assert!((frame.z_axis() - DVec3::Z).length() < 1e-12);
        assert!((frame.x_axis() - DVec3::X).length() < 1e-12);
        assert!(diag.tilt_from_input_z_rad.abs() < 1e-6);
        assert!(diag.rms_distance < 1e-12);
    }

    #[test]
    fn round_trip_terrain_input() {
        let frame = TerrainFrame {
            origin: DVec3::new(1.0, 2.0, 3.0),
            rotation: DMat3::from_rotation_y(0.3) * DMat3::from_rotation_z(1.1),
        };
        let p = DVec3::new(-0.4, 0.7, 2.5);
        assert!((frame.to_input(frame.to_terrain(p)) - p).length() < 1e-12);
        assert_eq!(TerrainFrame::IDENTITY.to_terrain(p), p);
    }
}
