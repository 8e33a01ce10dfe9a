//! Per-shape summary of a detection on a synthetic scene (thesis Sec. 4.2.1): what the
//! detector made of each object, for `gtd demo`'s table and the golden fixtures. The detection
//! comes in as plain values (this crate does not know the pipeline): its pivots, convex peaks
//! and target centroids, in the scene's world frame.

use std::fmt::Write as _;

use glam::DVec3;

use crate::Scene;

/// What the detector made of one shape of a synthetic scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeSummary {
    /// Object name, e.g. `hemisphere-2`.
    pub name: String,
    /// Kind, e.g. `hemisphere`.
    pub kind: String,
    /// Size, e.g. `radius 0.2000 m`.
    pub size: String,
    /// Highest G_P of a non-ground pivot over the shape's footprint (0 when none).
    pub max_graspability: f64,
    /// Input-frame centre of that voxel.
    pub max_at: DVec3,
    /// Its height above the shape's base, as a fraction of the shape's height (0 base … 1 top).
    pub max_relative_height: f64,
    /// Non-ground pivots over the footprint with G_P ≥ 0.8.
    pub graspable_voxels: usize,
    /// Non-ground pivots over the footprint.
    pub voxels: usize,
    /// Convex peaks over the footprint (when the curvature stage ran).
    pub peaks: usize,
    /// Targets whose centroid lies over the footprint.
    pub targets: usize,
}

impl ShapeSummary {
    /// One word for the table.
    pub fn verdict(&self, threshold: f64) -> &'static str {
        if self.max_graspability >= threshold {
            "graspable"
        } else if self.max_graspability >= 0.5 {
            "marginal"
        } else {
            "not graspable"
        }
    }
}

/// Summarises a detection per object of `scene`: its `pivots` as (voxel centre, G_P, flagged
/// ground), its convex `peaks` and its targets' centroids, all in the scene's world frame (as
/// `gtd_pipeline::Detection::pivots_input`, `convex_peaks_input` and `target_centroids_input`
/// give them). A pivot
/// belongs to an object when its x-y lies in the object's footprint box.
///
/// ```
/// use glam::DVec3;
/// use gtd_scene::{shape_summaries, Scene};
///
/// let scene = Scene::primitives();
/// let first = &scene.objects()[0];
/// let (lo, hi) = first.shape.bounds();
/// let top = DVec3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, hi.z);
/// let rows = shape_summaries(&scene, &[(top, 0.9, false)], &[], &[]);
/// assert_eq!(rows[0].graspable_voxels, 1);
/// assert_eq!(rows[0].verdict(0.8), "graspable");
/// ```
pub fn shape_summaries(
    scene: &Scene,
    pivots: &[(DVec3, f64, bool)],
    peaks: &[DVec3],
    target_centroids: &[DVec3],
) -> Vec<ShapeSummary> {
    scene
        .objects()
        .iter()
        .map(|o| {
            let (lo, hi) = o.shape.bounds();
            let inside = |p: DVec3| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
            let mut best = (0.0f64, DVec3::ZERO);
            let (mut graspable, mut voxels) = (0, 0);
            for &(p, gp, ground) in pivots {
                if ground || !inside(p) {
                    continue;
                }
                voxels += 1;
                if gp >= 0.8 {
                    graspable += 1;
                }
                if gp > best.0 || voxels == 1 {
                    best = (gp, p);
                }
            }
            let height = (hi.z - lo.z).max(1e-9);
            ShapeSummary {
                name: o.name.clone(),
                kind: o.shape.kind().to_string(),
                size: o.shape.size_description(),
                max_graspability: best.0,
                max_at: best.1,
                max_relative_height: ((best.1.z - lo.z) / height).clamp(0.0, 1.5),
                graspable_voxels: graspable,
                voxels,
                peaks: peaks.iter().filter(|p| inside(**p)).count(),
                targets: target_centroids.iter().filter(|c| inside(**c)).count(),
            }
        })
        .collect()
}

/// The per-shape table the demo prints.
pub fn format_table(summaries: &[ShapeSummary], threshold: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:<38} {:>6}  {:<26} {:>8} {:>7} {:>7}  verdict",
        "shape", "size", "max GP", "where (x, y, z) [m]", "GP>=0.8", "peaks", "targets"
    );
    for r in summaries {
        let _ = writeln!(
            s,
            "{:<15} {:<38} {:>6.3}  ({:+.3}, {:+.3}, {:.3}) {:>6} {:>8} {:>7}  {} ({})",
            r.name,
            r.size,
            r.max_graspability,
            r.max_at.x,
            r.max_at.y,
            r.max_at.z,
            r.graspable_voxels,
            r.peaks,
            r.targets,
            r.verdict(threshold),
            if r.max_relative_height > 0.8 {
                "at the top"
            } else if r.max_relative_height > 0.3 {
                "on the side"
            } else {
                "near the base"
            },
        );
    }
    s
}
