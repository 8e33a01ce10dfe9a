//! Surface-based graspability for method `gtd` (SPEC.md "Two methods", items 4–6): per pivot,
//! whether the gripper, as [`gtd_mask::GripperParams`] describes it, can close around the
//! terrain there — scored from the measured points (sub-voxel heights), in a local surface frame,
//! with the gripper's own dimensions — and the grasp pose a planner needs.
//!
//! The thesis's voxel matching (Sec. 2.5.6, 3.2.5; crate `gtd-matcher`) counts occupied voxels
//! inside and outside a gripper mask. Where a plane crosses voxel layers this produces contour
//! bands, and it has no notion of the gripper's size, so pebbles, broad mounds and planar slopes
//! score as highly as real holds. This crate replaces it in method `gtd`; the thesis's own
//! future work (Sec. 6.2) asks for scoring in a frame that follows the local surface.
//!
//! # The model (docs/METHOD.md, "Method `gtd`", "Scoring and gripper fit", has the derivation)
//! For a pivot p:
//! 1. **Local frame, two approach axes.** PCA of the points within the finger reach
//!    L_GM/2 = Ø_FJ/2 + L_F + L_S gives the gripper-scale normal n (oriented to the sky, `up`).
//!    The pivot is scored along two approach axes: n, and the terrain's `up` (the floor or wall
//!    a feature stands on). Each axis passes through p's projection onto the plane of the
//!    neighbourhood's centroid; tangents t1 (the neighbourhood's major axis projected), t2.
//!    A normal tilted beyond [`MAX_APPROACH_TILT_DEG`] (60°) from `up` is turned toward it to
//!    that tilt (a leg does not reach a face steeper than that).
//! 2. **Height profile.** Every point within R_os of the axis gets a height h along it and a
//!    polar position (r, φ); per sector (12, about 30° each) and ring (R_os / 32) the highest h is kept
//!    (the upper envelope, what a spine touches first). The palm height h0 is the highest point
//!    within Ø_P/4 of the axis; depths δ = h0 − h. A pivot more than Ø_P/4 below h0 (a wall
//!    under a hold's top) is not the palm's seat: G_P = 0.
//! 3. **Terms**, each a smoothstep of a margin:
//!    * *free*: nothing within R_os rises above the palm by more than D_os (the open spines'
//!      depth), nothing within the palm's radius by more than D_os/2 (the palm's seat);
//!    * *wrap* (per sector): the surface drops by the spine length L_S within R_os (below the
//!      highest of three adjacent rings, so a gap in a noisy upper layer is no drop) —
//!      smoothstep(L_S/2, L_S, drop). For a sphere of radius R this is
//!      R ≤ R_max = (R_os² + L_S²)/(2·L_S) (SCAR-E 0.246 m): broad mounds and planes fail;
//!    * *contact* (per sector): walking the spine-tip path from open (R_os, D_os) to closed
//!      (R_B, H_c) inwards, the first ring where the surface is at or above the path is the
//!      contact; there the surface (a least-squares line over ±Ø_P/4 of the profile) must
//!      slope by at least 15° (ramp 10°–20°), or the spine
//!      slides (the floor beside a pebble, a plane). No contact at all, or one inside a wide
//!      gap of the profile (a shadow): the fingers close in the air. A dome on flat ground is
//!      met before the ground for
//!      R ≥ R_min = (R_os + k·D_os)/(1 + k), k = (R_os − R_B)/(H_c − D_os) (SCAR-E 0.071 m).
//! 4. **Closure.** Along n the gripper must close all around: G = free · min over the seen
//!    sectors of wrap · contact. Along `up` the spines must hold from two opposite sides:
//!    G = free · max over pairs of opposite sectors of (min over the pair's seen sides) — a bar
//!    pinched across, a hold seen from one side pinched between its flanks. G_P is the better of
//!    the two (the straight approach wins by more than [`AXIS_MARGIN`]). A sector with fewer
//!    than half its rings measured is *unseen* (the far side of a
//!    rock seen by one sensor, the edge of the data) and does not constrain the score; with fewer
//!    than `min_seen_sectors` (default half of them) seen, G_P = 0. In a pair, an unseen side
//!    counts only as a shadow (the cloud continues beyond it), not at the data's end.
//! 5. **Centring** (graded G_P): G is scaled by 1 − [`CENTRING_DEPTH`] · τ, τ growing linearly
//!    with the approach's tilt and the surface's rise under the palm — highest at a feature's
//!    top, falling with the gripper's offset from it.
//!
//! A plane scores 0 at any tilt and any sub-voxel position (no drop); nothing depends on voxel
//! layers. The [`GraspPose`] is the chosen axis's frame: approach = the axis (out of the surface
//! into free space), x = t1, y = approach × t1 (right-handed), at the palm contact point; [`GraspFit`] carries the
//! figures.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_grasp::{GraspParams, GraspScorer};
//! use gtd_mask::GripperParams;
//!
//! // A hemisphere of radius 0.15 m on flat ground, a 5 mm height field.
//! let mut points = Vec::new();
//! for i in -80..=80 {
//!     for j in -80..=80 {
//!         let (x, y) = (i as f64 * 0.005, j as f64 * 0.005);
//!         points.push(DVec3::new(x, y, (0.0225 - x * x - y * y).max(0.0).sqrt()));
//!     }
//! }
//! let params = GraspParams::from_gripper(&GripperParams::scar_e(), 0.005)?;
//! let scorer = GraspScorer::new(&points, params)?;
//! let top = scorer.score(DVec3::new(0.0, 0.0, 0.15));
//! assert!(top.graspability > 0.8);
//! let pose = top.pose.unwrap();
//! assert!(pose.approach.z > 0.99);
//! // The flat ground beside it is not graspable.
//! assert!(scorer.score(DVec3::new(0.3, 0.3, 0.0)).graspability < 0.3);
//! # Ok::<(), gtd_grasp::GraspError>(())
//! ```
//!
//! # Speed and determinism
//! Two radius queries per pivot through a uniform grid (O(points near the pivot)): the normal's
//! ball, then the profile's, each gathered into a per-thread buffer (runs wholly inside the
//! ball copied whole) so that the sums run in tight loops; rayon across pivots
//! ([`GraspScorer::score_all`]). Every neighbourhood is gathered in a fixed order (cells in key
//! order, points sorted within a cell), so the scores are bit-identical for any thread count.
#![forbid(unsafe_code)]

mod grid;
mod params;
mod reach;
mod score;

pub use params::{
    GraspParams, CONTACT_SLOPE_RAMP_DEG, DEFAULT_MIN_SEEN_SECTORS, DEFAULT_SECTORS,
    MAX_APPROACH_TILT_DEG, MAX_RINGS, MIN_CONTACT_SLOPE_DEG, RINGS_PER_OPEN_RADIUS,
};
pub use reach::spread_over_palm;
pub use score::{
    smoothstep, GraspFit, GraspPose, GraspScore, GraspScorer, AXIS_MARGIN, CENTRING_DEPTH,
    MIN_NORMAL_POINTS,
};

use glam::DVec3;

/// Errors of the grasp scorer; each names the parameter or input at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraspError {
    /// The gripper parameters are invalid (the message of `GripperParams::validate`).
    #[error("gripper: {0}")]
    Gripper(String),
    /// A scoring parameter is out of its domain.
    #[error("grasp parameter `{name}`: {reason}")]
    Parameter {
        /// The [`GraspParams`] field (or argument) at fault.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The derived gripper geometry is inconsistent.
    #[error("gripper geometry: {0}")]
    Geometry(String),
    /// A point of the cloud cannot be indexed.
    #[error("point {index}: {reason}")]
    Points {
        /// Index of the point in the input.
        index: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Scores `pivots` against the measured `points` (one call: index, then
/// [`GraspScorer::score_all`]).
///
/// # Errors
/// As [`GraspScorer::new`].
pub fn score_pivots(
    points: &[DVec3],
    pivots: &[DVec3],
    params: GraspParams,
) -> Result<Vec<GraspScore>, GraspError> {
    Ok(GraspScorer::new(points, params)?.score_all(pivots))
}
