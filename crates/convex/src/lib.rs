//! Convex peaks, combined criterion and graspable targets — SRL-GTD stages 8 and 9.
//!
//! This stage finds the dome-shaped parts of the terrain and intersects them with the gripper-mask
//! graspability, following thesis Sec. 3.2.6 ("Convex Shape Detection", Eq. 3-19, Listing 3.2)
//! and Sec. 3.2.6.2 ("Intersection Criterion", Listing 3.3), as fixed by docs/METHOD.md stages 8–9:
//!
//! * [`compute_curvature`] — per point of a terrain-frame cloud: neighbours within a radius
//!   (uniform grid), normal by local PCA oriented to the sky (+z_T), least-squares quadric in the
//!   tangent frame, signed principal curvatures k1 ≥ k2 and a [`SurfaceClass`]. A convex peak is
//!   an elliptic point (K = k1·k2 > K_min, Eq. 3-19) bending away from its outward normal, with
//!   n_z > 0. Signing the curvatures and orienting normals to +z_T (instead of unsigned
//!   curvatures and normals flipped toward the map origin) removes the defect of the thesis's
//!   Fig. 4-8c and A2-2, where every convex point whose normal faced away from the origin was
//!   lost.
//! * [`compute_curvature_at`] — the same, bit for bit, at selected points only (neighbours still
//!   from the whole cloud); with [`points_near`] the pipeline evaluates curvature only near
//!   graspable voxels.
//! * [`combined_points`] — pivots with G_P ≥ threshold, not ground, within a distance of a peak.
//! * [`cluster_targets`] — Euclidean clusters of the combined points, each a [`Target`] with
//!   centroid, best member and score, sorted best first.
//!
//! All positions are `glam::DVec3` in metres in the terrain frame; results are deterministic for
//! any rayon thread count.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_convex::{cluster_targets, combined_points, compute_curvature, peak_positions,
//!     CurvatureParams};
//!
//! // A hemisphere of radius 0.15 m on flat ground, sampled as a 1 cm height field.
//! let radius = 0.15_f64;
//! let mut points = Vec::new();
//! for i in -30..=30 {
//!     for j in -30..=30 {
//!         let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
//!         points.push(DVec3::new(x, y, (radius * radius - x * x - y * y).max(0.0).sqrt()));
//!     }
//! }
//! let curvature = compute_curvature(&points, &CurvatureParams::default())?;
//! let peaks = peak_positions(&points, &curvature);
//! // Pretend the gripper mask found everything above the ground fully graspable.
//! let scores: Vec<f64> = points.iter().map(|p| if p.z > 0.0 { 1.0 } else { 0.0 }).collect();
//! let ground: Vec<bool> = points.iter().map(|p| p.z <= 0.0).collect();
//! let combined = combined_points(&points, &scores, &ground, &peaks, 0.8, 0.015)?;
//! let targets = cluster_targets(&points, &scores, &combined, 0.071)?;
//! assert_eq!(targets.len(), 1);
//! assert!(targets[0].centroid.truncate().length() < 0.03);
//! # Ok::<(), gtd_convex::ConvexError>(())
//! ```

mod curvature;
mod grid;
mod targets;

pub use curvature::{
    compute_curvature, compute_curvature_at, CurvatureParams, PointCurvature, SurfaceClass,
};
pub use targets::{
    cluster_targets, combined_points, peak_positions, points_near, split_at_peaks, Target,
};

use glam::DVec3;
use kiddo::ImmutableKdTree;

/// Largest accepted coordinate magnitude in metres: far beyond any terrain map, and small enough
/// that squared distances cannot overflow.
pub const MAX_COORDINATE: f64 = 1e9;

/// Errors of the convex-peak and target stages; each names the parameter or field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvexError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An input value is NaN or infinite.
    #[error("non-finite value in `{field}` at index {index}")]
    NonFinite {
        /// Name of the input.
        field: &'static str,
        /// Index of the offending entry.
        index: usize,
    },
    /// A coordinate is finite but larger in magnitude than [`MAX_COORDINATE`].
    #[error("coordinate of `{field}` at index {index} exceeds {MAX_COORDINATE} m in magnitude")]
    CoordinateOutOfRange {
        /// Name of the input.
        field: &'static str,
        /// Index of the offending entry.
        index: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("length mismatch: `{field}` has {actual} entries, expected {expected}")]
    LengthMismatch {
        /// Name of the input whose length is wrong.
        field: &'static str,
        /// Required length.
        expected: usize,
        /// Actual length.
        actual: usize,
    },
    /// An index refers past the end of the indexed inputs.
    #[error("index {index} in `{field}` is out of range (len {len})")]
    IndexOutOfRange {
        /// Name of the index list.
        field: &'static str,
        /// The offending index.
        index: usize,
        /// Length of the indexed inputs.
        len: usize,
    },
    /// More points than the `u32` point indices of the neighbour searches can address.
    #[error("`{field}` has {len} points, more than the supported {max}")]
    TooManyPoints {
        /// Name of the input.
        field: &'static str,
        /// Number of points given.
        len: usize,
        /// Largest supported number.
        max: usize,
    },
}

/// Checks one position.
fn validate_point(field: &'static str, index: usize, point: DVec3) -> Result<(), ConvexError> {
    if !point.is_finite() {
        return Err(ConvexError::NonFinite { field, index });
    }
    if point.abs().max_element() > MAX_COORDINATE {
        return Err(ConvexError::CoordinateOutOfRange { field, index });
    }
    Ok(())
}

/// Checks every position of a slice.
fn validate_points(field: &'static str, points: &[DVec3]) -> Result<(), ConvexError> {
    points
        .iter()
        .enumerate()
        .try_for_each(|(index, &point)| validate_point(field, index, point))
}

/// Builds a k-d tree whose items are the slice indices. Serial construction: its layout (and so
/// the neighbour visiting order, and so the floating-point sums) must not depend on threads.
fn build_tree(
    field: &'static str,
    points: &[DVec3],
) -> Result<ImmutableKdTree<f64, 3>, ConvexError> {
    let max = u32::MAX as usize;
    let too_many = || ConvexError::TooManyPoints {
        field,
        len: points.len(),
        max,
    };
    if points.len() > max {
        return Err(too_many());
    }
    let coordinates: Vec<[f64; 3]> = points.iter().map(|p| p.to_array()).collect();
    ImmutableKdTree::<f64, 3>::builder()
        .with_serial_construction()
        .build_from_slice(&coordinates)
        .map_err(|_| too_many())
}
