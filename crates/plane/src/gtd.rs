//! The terrain frame of method `gtd` (docs/METHOD.md, "Method `gtd`: frame").
//!
//! The thesis orients z_T by the viewpoint rule (Eq. 2-16), which assumes the origin is the
//! sensor. Pre-scanned maps are in a world frame whose origin lies on, under or far from the
//! terrain, and there a pure translation of the input can flip the frame upside down. Method
//! `gtd` therefore first decides what kind of cloud it has ([`classify`]), then orients and
//! places the frame so that:
//!
//! * **world-frame** clouds get a frame that moves with the cloud under every rigid motion that
//!   keeps them world-frame (translations of any size, rotations about the vertical): z_T by
//!   the up hint (never upside down), the origin at a measured point (the one nearest the
//!   centroid, so translations are exact in floating point), the yaw from the cloud itself (the
//!   third in-plane moment, [`AxisRule::CloudMoment`]);
//! * **sensor-frame** clouds keep Eq. 2-16 (z_T toward the sensor) and Eq. 2-17;
//! * clouds of the robot's own rig ([`CloudKind::Robot`]) use the robot's up and its x axis.
//!
//! [`lower_envelope_plane`] then refits the plane to the terrain's lower envelope, so objects
//! standing on a floor do not tilt it.

use glam::{DMat3, DVec3};

use crate::{
    fit_plane, mean, validate_policy, AxisRule, FrameDiagnostics, OrientationPolicy,
    OrientationRule, Plane, PlaneError, TerrainFrame, CROSS_CONDITION_MIN,
};

/// Beyond this distance from the cloud, in units of its in-plane RMS radius, the origin is far
/// away (survey or map offsets): a world frame.
pub const FAR_ORIGIN_RATIO: f64 = 20.0;
/// Above this fraction of points beyond the origin along the normal, the origin sits inside the
/// terrain's slab: a world frame (as [`crate::VIEWPOINT_MAX_FRACTION_BEYOND`]).
pub const INSIDE_SLAB_FRACTION: f64 = 0.01;
/// Below this sine of the origin's elevation over the plane (seen from the centroid) the origin
/// lies nearly in the plane: a world frame (as [`crate::VIEWPOINT_CONDITION_MIN`]).
pub const GRAZING_ELEVATION: f64 = 0.1;
/// Above this 99th-percentile angle \[deg\] between the directions from the origin to the points
/// and their mean direction, the points surround the origin instead of lying in a sensor's field
/// of view: a world frame. The five sensor clouds of the reference data measure 27–42°.
pub const MAX_VIEW_CONE_DEG: f64 = 75.0;
/// Below this |up·n| the up hint is ill-conditioned (a vertical wall in a world frame): z_T
/// goes to the side the terrain's protrusions point to ([`OrientationRule::FreeSide`]).
pub const UP_CONDITION_MIN: f64 = 0.2;
/// The third in-plane moment decides the yaw only when its length is at least this fraction of
/// Σ|q|³; below it the cloud is too symmetric and the input x axis is used.
pub const MOMENT_CONDITION_MIN: f64 = 1e-6;

/// What kind of cloud a terrain frame was built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudKind {
    /// A pre-scanned map in a world frame: origin on, under or far from the terrain.
    World,
    /// A cloud in a sensor's own frame: the origin is the sensor, the terrain in front of it.
    Sensor,
    /// The robot's merged rig cloud: robot frame, z up (REP-103).
    Robot,
}

impl CloudKind {
    /// Lower-case name, as in reports.
    pub fn name(self) -> &'static str {
        match self {
            CloudKind::World => "world",
            CloudKind::Sensor => "sensor",
            CloudKind::Robot => "robot",
        }
    }
}

/// How [`terrain_frame_gtd`] decides the cloud kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KindChoice {
    /// Decided by [`classify`] from the cloud.
    #[default]
    Auto,
    /// Forced to one kind (command line `--cloud-kind`, `--up` = world, `--viewpoint` = sensor).
    Forced(CloudKind),
}

/// The figures [`classify`] decides on; all are invariant to rigid motions of the cloud and
/// origin together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindEvidence {
    /// Distance from the viewpoint to the centroid over the in-plane RMS radius of the cloud.
    pub distance_ratio: f64,
    /// Sine of the viewpoint's elevation over the plane, seen from the centroid (|r̂·n|).
    pub elevation: f64,
    /// Fraction of the points lying beyond the viewpoint along the normal.
    pub fraction_beyond: f64,
    /// 99th percentile of the angle between each point's direction from the viewpoint and the
    /// mean direction \[deg\]: small for a sensor's field of view, near or above 90° when the
    /// points surround the viewpoint.
    pub view_cone_deg: f64,
    /// |up·n| of the up hint and the regression-plane normal.
    pub up_alignment: f64,
}

/// The decision of [`classify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindDecision {
    /// The kind.
    pub kind: CloudKind,
    /// Why, in words (for reports).
    pub reason: &'static str,
    /// The evidence was close to a decision boundary.
    pub weak: bool,
}

/// Decides the kind of a cloud from its regression plane and the viewpoint (docs/METHOD.md,
/// "Frame"): world when the origin is far away, inside the terrain's slab, nearly in its plane
/// or surrounded by the points; sensor when the terrain lies on one side of it, within a field
/// of view.
pub fn classify(evidence: &KindEvidence) -> KindDecision {
    let e = evidence;
    let world = |reason, weak| KindDecision {
        kind: CloudKind::World,
        reason,
        weak,
    };
    if e.distance_ratio > FAR_ORIGIN_RATIO {
        return world("origin far from the cloud (map or survey offsets)", false);
    }
    if e.fraction_beyond > INSIDE_SLAB_FRACTION {
        return world(
            "origin inside the terrain's slab",
            e.fraction_beyond < 2.0 * INSIDE_SLAB_FRACTION,
        );
    }
    if e.elevation < GRAZING_ELEVATION {
        return world(
            "origin nearly in the terrain plane",
            e.elevation > 0.5 * GRAZING_ELEVATION,
        );
    }
    if e.view_cone_deg > MAX_VIEW_CONE_DEG {
        return world(
            "the points surround the origin (no sensor field of view)",
            e.view_cone_deg < MAX_VIEW_CONE_DEG + 10.0,
        );
    }
    KindDecision {
        kind: CloudKind::Sensor,
        reason: "terrain on one side of the origin, within a field of view",
        weak: e.view_cone_deg > MAX_VIEW_CONE_DEG - 15.0 || e.elevation < 2.0 * GRAZING_ELEVATION,
    }
}

/// Evidence of a cloud given in coordinates relative to some origin (`local`), its plane, and
/// the viewpoint in the same coordinates.
fn evidence(local: &[DVec3], plane: &Plane, viewpoint: DVec3, up: DVec3) -> KindEvidence {
    let n = plane.normal;
    let to_centroid = plane.centroid - viewpoint;
    let distance = to_centroid.length();
    let radius = ((plane.eigenvalues[1] + plane.eigenvalues[2]) / local.len() as f64).sqrt();
    let offset = to_centroid.dot(n);
    let directions = local
        .iter()
        .filter_map(|&p| (p - viewpoint).try_normalize())
        .fold(DVec3::ZERO, |acc, d| acc + d);
    let view_cone_deg = match directions.try_normalize() {
        Some(mean_direction) => {
            let mut angles: Vec<f64> = local
                .iter()
                .filter_map(|&p| (p - viewpoint).try_normalize())
                .map(|d| d.dot(mean_direction).clamp(-1.0, 1.0).acos().to_degrees())
                .collect();
            percentile(&mut angles, 0.99)
        }
        None => 180.0,
    };
    KindEvidence {
        distance_ratio: if radius > 0.0 {
            distance / radius
        } else {
            f64::INFINITY
        },
        elevation: if distance > 0.0 {
            (offset / distance).abs()
        } else {
            0.0
        },
        fraction_beyond: crate::fraction_beyond(local, viewpoint, n, offset),
        view_cone_deg,
        up_alignment: (up.normalize_or_zero().dot(n)).abs(),
    }
}

/// The `q`-quantile of `values` (reorders them); 0 for an empty slice.
fn percentile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    let (_, v, _) = values.select_nth_unstable_by(k.min(values.len() - 1), f64::total_cmp);
    *v
}

/// Third standardized moment of the offsets along `z` (positive: the tail, i.e. the terrain's
/// protrusions, points to +z).
fn skewness(local: &[DVec3], centroid: DVec3, z: DVec3) -> f64 {
    let n = local.len() as f64;
    let (m2, m3) = local.iter().fold((0.0, 0.0), |(m2, m3), &p| {
        let o = (p - centroid).dot(z);
        (m2 + o * o / n, m3 + o * o * o / n)
    });
    if m2 > 0.0 {
        m3 / m2.powf(1.5)
    } else {
        0.0
    }
}

/// How [`terrain_frame_gtd`] builds the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtdFramePolicy {
    /// Auto or a forced kind.
    pub kind: KindChoice,
    /// Sensor position in the input frame (the origin unless told otherwise).
    pub viewpoint: DVec3,
    /// Up direction in the input frame (any length > 0).
    pub up: DVec3,
}

impl Default for GtdFramePolicy {
    fn default() -> Self {
        Self {
            kind: KindChoice::Auto,
            viewpoint: DVec3::ZERO,
            up: DVec3::Z,
        }
    }
}

/// The method-`gtd` terrain frame of `points` (input frame): kind, orientation, origin and yaw
/// as described in the module docs. The plane is the least-squares one; refine it with
/// [`lower_envelope_plane`] and [`tilt_rotation`].
///
/// ```rust
/// use glam::DVec3;
/// use gtd_plane::{terrain_frame_gtd, CloudKind, GtdFramePolicy};
///
/// // A world-frame map whose origin lies 2 cm under a bumpy floor: never upside down.
/// let points: Vec<DVec3> = (0..900)
///     .map(|i| {
///         let (x, y) = (f64::from(i % 30) * 0.05 - 0.7, f64::from(i / 30) * 0.05 - 0.7);
///         DVec3::new(x, y, 0.02 + 0.1 * (-(x * x + y * y) * 20.0).exp())
///     })
///     .collect();
/// let (frame, diagnostics) = terrain_frame_gtd(&points, &GtdFramePolicy::default())?;
/// assert_eq!(diagnostics.kind, Some(CloudKind::World));
/// assert!(frame.z_axis().z > 0.99);
/// # Ok::<(), gtd_plane::PlaneError>(())
/// ```
///
/// # Errors
/// Those of [`crate::fit_plane`], and [`PlaneError::InvalidPolicy`] for a bad viewpoint or up.
pub fn terrain_frame_gtd(
    points: &[DVec3],
    policy: &GtdFramePolicy,
) -> Result<(TerrainFrame, FrameDiagnostics), PlaneError> {
    validate_policy(&OrientationPolicy {
        viewpoint: policy.viewpoint,
        up: policy.up,
        ..OrientationPolicy::default()
    })?;
    // Early errors (empty, too few, non-finite, identical, collinear) in the input's terms.
    if points.len() < 3 {
        fit_plane(points)?;
    }
    if let Some((index, &point)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(PlaneError::NonFinite { index, point });
    }
    let centroid = mean(points)?;
    // The origin is the measured point nearest the centroid (ties: smallest coordinates): a
    // translated cloud then has a translated origin exactly, and every later figure is computed
    // from coordinates relative to it, bit-identical under exact translations.
    let origin = points
        .iter()
        .copied()
        .min_by(|a, b| {
            a.distance_squared(centroid)
                .total_cmp(&b.distance_squared(centroid))
                .then(a.x.total_cmp(&b.x))
                .then(a.y.total_cmp(&b.y))
                .then(a.z.total_cmp(&b.z))
        })
        .ok_or(PlaneError::Empty)?;
    // Sorted, so that every sum below runs in an order that depends on the point set alone:
    // the frame is the same bits whatever the order of the input, and it stays a continuous
    // function of the points (a rotated cloud gives the rotated frame to rounding).
    let mut local: Vec<DVec3> = points.iter().map(|&p| p - origin).collect();
    local.sort_unstable_by(|a, b| {
        a.x.total_cmp(&b.x)
            .then(a.y.total_cmp(&b.y))
            .then(a.z.total_cmp(&b.z))
    });
    let plane_local = fit_plane(&local)?;
    let n = plane_local.normal;
    let viewpoint = policy.viewpoint - origin;
    let up = policy.up;

    let (kind, reason, mut weak, evidence) = match policy.kind {
        KindChoice::Forced(kind) => (kind, "forced", false, None),
        KindChoice::Auto => {
            let e = evidence(&local, &plane_local, viewpoint, up);
            let d = classify(&e);
            (d.kind, d.reason, d.weak, Some(e))
        }
    };
    let up_alignment = up.normalize_or_zero().dot(n);
    let toward_viewpoint = if (plane_local.centroid - viewpoint).dot(n) < 0.0 {
        n
    } else {
        -n
    };
    let (z_axis, orientation_rule) = match kind {
        CloudKind::Sensor => (toward_viewpoint, OrientationRule::Viewpoint),
        CloudKind::World | CloudKind::Robot if up_alignment.abs() >= UP_CONDITION_MIN => (
            if up_alignment < 0.0 { -n } else { n },
            OrientationRule::UpHint,
        ),
        CloudKind::World | CloudKind::Robot => {
            weak = true;
            let s = skewness(&local, plane_local.centroid, n);
            (if s < 0.0 { -n } else { n }, OrientationRule::FreeSide)
        }
    };
    // The terrain's protrusions (rocks, holds) point to free space: a frame whose z_T disagrees
    // clearly is suspicious.
    let skew = skewness(&local, plane_local.centroid, z_axis);
    if skew < -0.5 {
        weak = true;
    }

    let (x_seed, axis_rule) = match kind {
        CloudKind::Sensor => {
            let to_centroid = plane_local.centroid - viewpoint;
            let cross = to_centroid.cross(z_axis);
            let distance = to_centroid.length();
            if distance > 0.0 && cross.length() / distance >= CROSS_CONDITION_MIN {
                (
                    (cross / cross.length()).cross(z_axis),
                    AxisRule::CentroidCross,
                )
            } else {
                (input_axis_seed(z_axis), AxisRule::InputAxisProjection)
            }
        }
        CloudKind::World => match world_yaw(&local, plane_local.centroid, z_axis) {
            Some(d) => (d, AxisRule::CloudMoment),
            None => (input_axis_seed(z_axis), AxisRule::InputAxisProjection),
        },
        CloudKind::Robot => (input_axis_seed(z_axis), AxisRule::InputAxisProjection),
    };
    let x_axis = (x_seed - x_seed.dot(z_axis) * z_axis).normalize();
    let y_axis = z_axis.cross(x_axis).normalize();
    let frame = TerrainFrame {
        origin,
        rotation: DMat3::from_cols(x_axis, y_axis, z_axis),
    };
    let plane = Plane {
        centroid: plane_local.centroid + origin,
        ..plane_local
    };
    let diagnostics = FrameDiagnostics {
        plane,
        orientation_rule,
        axis_rule,
        rms_distance: (plane.eigenvalues[0] / points.len() as f64).sqrt(),
        tilt_from_input_z_rad: z_axis.z.clamp(-1.0, 1.0).acos(),
        fraction_beyond_viewpoint: evidence.map_or(f64::NAN, |e| e.fraction_beyond),
        kind: Some(kind),
        kind_reason: reason,
        weak_evidence: weak,
        evidence,
        skewness: Some(skew),
        envelope: None,
    };
    Ok((frame, diagnostics))
}

/// Input x (or y when x is nearly along z_T), the seed of [`AxisRule::InputAxisProjection`].
fn input_axis_seed(z_axis: DVec3) -> DVec3 {
    let project = |axis: DVec3| axis - axis.dot(z_axis) * z_axis;
    let x = project(DVec3::X);
    if x.length() >= CROSS_CONDITION_MIN {
        x
    } else {
        project(DVec3::Y)
    }
}

/// The yaw of a world-frame map: x_T along a side of the smallest-area rectangle around the
/// cloud's footprint (so a rectangular field keeps its own axes and the grids stay tight),
/// the side among the four directions that is nearest the in-plane third moment (so the choice
/// turns with the cloud). `None` when the cloud is too symmetric for the moment to decide.
fn world_yaw(local: &[DVec3], centroid: DVec3, z_axis: DVec3) -> Option<DVec3> {
    let moment = moment_direction(local, centroid, z_axis)?;
    let e1 = input_axis_seed(z_axis).normalize();
    let e2 = z_axis.cross(e1);
    let hull = convex_hull(local.iter().map(|&p| {
        let d = p - centroid;
        (d.dot(e1), d.dot(e2))
    }));
    let side = min_area_side(&hull).map_or(moment, |(u, v)| e1 * u + e2 * v);
    let perpendicular = z_axis.cross(side);
    [side, perpendicular, -side, -perpendicular]
        .into_iter()
        .max_by(|a, b| a.dot(moment).total_cmp(&b.dot(moment)))
}

/// Convex hull (counter-clockwise, monotone chain) of 2-D points.
fn convex_hull(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut xy: Vec<(f64, f64)> = points.collect();
    xy.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    xy.dedup();
    if xy.len() < 3 {
        return xy;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * xy.len());
    for pass in 0..2 {
        let start = hull.len();
        let push = |p: (f64, f64), hull: &mut Vec<(f64, f64)>| {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        };
        if pass == 0 {
            for &p in &xy {
                push(p, &mut hull);
            }
        } else {
            for &p in xy.iter().rev() {
                push(p, &mut hull);
            }
        }
        hull.pop();
    }
    hull
}

/// Unit direction of the hull edge whose bounding rectangle has the smallest area.
fn min_area_side(hull: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = hull.len();
    if n < 3 {
        return None;
    }
    let mut best: Option<(f64, (f64, f64))> = None;
    for k in 0..n {
        let (a, b) = (hull[k], hull[(k + 1) % n]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let length = dx.hypot(dy);
        if length == 0.0 {
            continue;
        }
        let (ux, uy) = (dx / length, dy / length);
        let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in hull {
            let (u, v) = (x * ux + y * uy, -x * uy + y * ux);
            lo_u = lo_u.min(u);
            hi_u = hi_u.max(u);
            lo_v = lo_v.min(v);
            hi_v = hi_v.max(v);
        }
        let area = (hi_u - lo_u) * (hi_v - lo_v);
        if !matches!(best, Some((a, _)) if a <= area) {
            best = Some((area, (ux, uy)));
        }
    }
    best.map(|(_, d)| d)
}

/// The in-plane third moment Σ q·|q|² of the points about their centroid (q = in-plane part):
/// a direction that turns with the cloud, `None` for clouds too symmetric to have one.
fn moment_direction(local: &[DVec3], centroid: DVec3, z_axis: DVec3) -> Option<DVec3> {
    let (sum, norm) = local.iter().fold((DVec3::ZERO, 0.0), |(sum, norm), &p| {
        let d = p - centroid;
        let q = d - d.dot(z_axis) * z_axis;
        let q2 = q.length_squared();
        (sum + q * q2, norm + q2.sqrt() * q2)
    });
    (norm > 0.0 && sum.length() >= MOMENT_CONDITION_MIN * norm).then(|| sum / sum.length())
}

/// Iterations of [`lower_envelope_plane`] at most.
pub const ENVELOPE_MAX_ITERATIONS: usize = 30;
/// [`lower_envelope_plane`] keeps points up to this many robust standard deviations (of the
/// points below the plane) above it.
pub const ENVELOPE_KEEP_SIGMAS: f64 = 2.5;
/// [`lower_envelope_plane`] stops before keeping fewer than this fraction of the points.
pub const ENVELOPE_MIN_FRACTION: f64 = 0.2;

/// Result of [`lower_envelope_plane`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopePlane {
    /// The plane of the lower envelope, its normal oriented along the `up` given.
    pub plane: Plane,
    /// Fraction of the points it was fitted to.
    pub kept_fraction: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Angle between it and the least-squares plane of all points \[rad\].
    pub tilt_from_least_squares_rad: f64,
}

/// Fits the plane of the terrain's lower envelope along `up` (docs/METHOD.md, "Frame"):
/// least squares, then repeatedly only the points at most [`ENVELOPE_KEEP_SIGMAS`] robust
/// standard deviations above the current plane (σ from the points below it), until the set no
/// longer changes. Objects on a floor are thereby left out and do not tilt it.
///
/// ```rust
/// use glam::DVec3;
/// // A floor z = 0 with a tall box on one side: least squares tilts, the envelope does not.
/// let mut points: Vec<DVec3> = (0..400)
///     .map(|i| DVec3::new(f64::from(i % 20) * 0.1, f64::from(i / 20) * 0.1, 0.0))
///     .collect();
/// points.extend((0..40).map(|i| DVec3::new(1.6 + f64::from(i % 4) * 0.1, f64::from(i / 4) * 0.1, 0.5)));
/// let e = gtd_plane::lower_envelope_plane(&points, DVec3::Z)?;
/// assert!(e.plane.normal.z > 1.0 - 1e-9);
/// assert!(e.tilt_from_least_squares_rad > 0.01);
/// # Ok::<(), gtd_plane::PlaneError>(())
/// ```
///
/// # Errors
/// Those of [`crate::fit_plane`] on `points`.
pub fn lower_envelope_plane(points: &[DVec3], up: DVec3) -> Result<EnvelopePlane, PlaneError> {
    let orient = |p: Plane| {
        if p.normal.dot(up) < 0.0 {
            Plane {
                normal: -p.normal,
                ..p
            }
        } else {
            p
        }
    };
    let least_squares = orient(fit_plane(points)?);
    let mut plane = least_squares;
    let mut kept: Vec<bool> = vec![true; points.len()];
    let mut kept_count = points.len();
    let mut iterations = 0;
    let mut below = Vec::new();
    let mut subset = Vec::new();
    while iterations < ENVELOPE_MAX_ITERATIONS {
        iterations += 1;
        let residual = |p: DVec3| (p - plane.centroid).dot(plane.normal);
        below.clear();
        below.extend(
            points
                .iter()
                .zip(&kept)
                .filter(|(_, &k)| k)
                .map(|(&p, _)| residual(p))
                .filter(|&r| r < 0.0)
                .map(f64::abs),
        );
        let sigma = 1.4826 * percentile(&mut below, 0.5);
        let limit = (ENVELOPE_KEEP_SIGMAS * sigma).max(1e-9 * plane.eigenvalues[2].sqrt());
        let next: Vec<bool> = points.iter().map(|&p| residual(p) <= limit).collect();
        let next_count = next.iter().filter(|&&k| k).count();
        if next == kept
            || (next_count as f64) < ENVELOPE_MIN_FRACTION * points.len() as f64
            || next_count < 3
        {
            break;
        }
        subset.clear();
        subset.extend(
            points
                .iter()
                .zip(&next)
                .filter(|(_, &k)| k)
                .map(|(&p, _)| p),
        );
        match fit_plane(&subset) {
            Ok(p) => plane = orient(p),
            Err(_) => break,
        }
        kept = next;
        kept_count = next_count;
    }
    Ok(EnvelopePlane {
        plane,
        kept_fraction: kept_count as f64 / points.len() as f64,
        iterations,
        tilt_from_least_squares_rad: plane
            .normal
            .dot(least_squares.normal)
            .clamp(-1.0, 1.0)
            .acos(),
    })
}

/// The rotation, in a frame's own coordinates, that turns its z axis onto `normal` by the
/// smallest rotation and keeps its x axis as far as possible: the columns of the new axes.
/// `frame.rotation * tilt_rotation(n)` is the tilted frame; points turn with its transpose.
pub fn tilt_rotation(normal: DVec3) -> DMat3 {
    let z = normal.normalize();
    let x = (DVec3::X - DVec3::X.dot(z) * z).normalize();
    DMat3::from_cols(x, z.cross(x), z)
}
