//! The synthetic per-gripper part of `cargo xtask quality` (issue 27, items 5–6): both methods
//! on the labelled bouldering-hold scenes of `gtd_scene::hold_scene` at HubRobo's and LIMBERO's
//! scale (`HoldSceneSpec::benchmark(gripper, 0 … 5)`), each with the gripper's own settings
//! (preset `scenario4-prescan`, `Config::select_gripper`).
//!
//! Per scene and method: AUC of G_P against the point labels and TPR/FPR at the graspability
//! threshold (as the SCAR-E part: each labelled point scored by the nearest map voxel within
//! 1.5 voxels, ground voxels 0, hold flanks left out); targets; precision (targets whose best
//! voxel lies within [`TOP_DISTANCE`] of a hold's top (a bar's crest), or whose nearest labelled point within
//! [`LABEL_REACH`] is on a hold); hold recall (holds with a target's best voxel within
//! [`TOP_DISTANCE`] of their top); targets on the board or a hold's foot (nearest labelled point
//! within [`LABEL_REACH`]). The goals of method `gtd` are the SCAR-E part's, on the totals per
//! gripper.

use std::fmt::Write as _;

use glam::{DVec2, DVec3};
use gtd_eval::{auc, Sample};
use gtd_pipeline::{preset, Detection, Method, Pipeline};
use gtd_scene::{hold_scene, HoldGripper, HoldLabel, HoldScene, HoldSceneSpec};

use crate::quality::{nearest_label, score_labels, Metrics};

/// A target finds a hold when its best voxel lies this close to the hold's top (3-D; to a bar's
/// crest segment).
pub const TOP_DISTANCE: f64 = 0.02;
/// A target's best voxel takes the label of the nearest labelled point within this distance.
pub const LABEL_REACH: f64 = 0.02;
/// Scenes per gripper in `cargo xtask quality`.
pub const SCENES: u64 = 6;
/// The scene of each gripper drawn in docs/quality/ (`synthetic-GRIPPER-METHOD.png`).
pub const PICTURE_SCENE: usize = 3;

/// The pipeline config of the hold benchmark: preset `scenario4-prescan` with `gripper`'s own
/// settings (voxel size, TSV, H_add; docs/METHOD.md "Per-gripper defaults") and `method`.
pub fn config(gripper: HoldGripper, method: Method) -> Result<gtd_pipeline::Config, String> {
    let mut c = preset("scenario4-prescan").map_err(|e| e.to_string())?;
    c.select_gripper(gripper.name(), |_| false);
    c.method = method;
    Ok(c)
}

/// One method's figures on hold scenes: the SCAR-E part's, and the AUC with the positives
/// narrowed to the palm's inner half (within Ø_P/4 of the top; the rest of the top left out).
#[derive(Debug, Clone, Default)]
pub struct HoldMetrics {
    /// The figures of the SCAR-E part (rocks = holds).
    pub metrics: Metrics,
    /// Samples with the positives within Ø_P/4 of the top only.
    pub core_samples: Vec<Sample>,
}

impl HoldMetrics {
    fn add(&mut self, other: &HoldMetrics) {
        self.metrics.add(&other.metrics);
        self.core_samples.extend_from_slice(&other.core_samples);
    }
    /// AUC with the positives within Ø_P/4 of the top.
    pub fn core_auc(&self) -> f64 {
        auc(&self.core_samples).unwrap_or(f64::NAN)
    }
    fn row(&self, name: &str) -> String {
        format!("{} {:.4} |", self.metrics.row(name), self.core_auc())
    }
}

/// Distance along the board from board point `xy` to the nearest hold's top (a bar's crest).
fn board_distance_to_top(scene: &HoldScene, xy: DVec2) -> f64 {
    scene
        .features
        .iter()
        .filter(|f| f.is_graspable())
        .map(|f| {
            let [a, b] = f.crest.map(|c| scene.to_board(c).truncate());
            let ab = b - a;
            let t = if ab.length_squared() > 0.0 {
                ((xy - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (xy - (a + ab * t)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Runs `method` on `scene` with its gripper and scores it against the labels.
pub fn evaluate(scene: &HoldScene, method: Method) -> Result<(HoldMetrics, Detection), String> {
    let c = config(scene.spec.gripper, method)?;
    let threshold = c.matching.graspability_threshold;
    let cs = c.grid.voxel_size;
    let d = Pipeline::new(c)
        .and_then(|p| p.run(&scene.points))
        .map_err(|e| e.to_string())?;
    let labels: Vec<([f64; 3], bool)> = scene
        .points
        .iter()
        .zip(&scene.labels)
        .filter_map(|(p, l)| l.graspable().map(|g| (p.to_array(), g)))
        .collect();
    let samples = score_labels(&d, &labels, cs)?;
    let core_radius = 0.5 * scene.spec.gripper.scale().palm_radius;
    let core_labels: Vec<([f64; 3], bool)> = scene
        .points
        .iter()
        .zip(&scene.labels)
        .filter_map(|(p, l)| match l.graspable() {
            Some(true) => (board_distance_to_top(scene, scene.to_board(*p).truncate())
                <= core_radius)
                .then_some((p.to_array(), true)),
            Some(false) => Some((p.to_array(), false)),
            None => None,
        })
        .collect();
    let core_samples = score_labels(&d, &core_labels, cs)?;

    let nearest_label = |p: DVec3| nearest_label(&scene.points, &scene.labels, p, LABEL_REACH);
    let mut m = Metrics {
        samples,
        threshold,
        ..Metrics::default()
    };
    let mut found = vec![false; scene.features.len()];
    for t in &d.targets {
        m.targets += 1;
        let p = t.best_input;
        let mut at_top = false;
        for (f, slot) in scene.features.iter().zip(found.iter_mut()) {
            if f.is_graspable() && f.distance_to_top(p) <= TOP_DISTANCE {
                *slot = true;
                at_top = true;
            }
        }
        let label = nearest_label(p);
        if at_top || label.is_some_and(HoldLabel::is_on_hold) {
            m.targets_on_rock += 1;
        } else if label.is_some_and(HoldLabel::is_floor_or_planar) {
            m.targets_on_floor += 1;
        }
    }
    m.rocks = scene.features.iter().filter(|f| f.is_graspable()).count();
    m.rocks_found = found.iter().filter(|f| **f).count();
    Ok((
        HoldMetrics {
            metrics: m,
            core_samples,
        },
        d,
    ))
}

/// The hold benchmark's table, the goals method `gtd` misses (per gripper, on its totals) and
/// the pictures (file name, PNG bytes).
pub type HoldReport = (String, Vec<String>, Vec<(String, Vec<u8>)>);

/// Runs both methods on scenes `0 … scenes−1` of both grippers.
pub fn run(scenes: u64) -> Result<HoldReport, String> {
    let methods = [Method::Thesis, Method::Gtd];
    let mut table = String::from(
        "| gripper | scene | method | AUC | TPR | FPR | targets | precision | holds found | on board/planar | AUC, tops ≤ Ø_P/4 |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut misses = Vec::new();
    let mut pictures = Vec::new();
    for gripper in HoldGripper::ALL {
        let mut totals: Vec<(Method, HoldMetrics)> = methods
            .iter()
            .map(|m| (*m, HoldMetrics::default()))
            .collect();
        for index in 0..scenes {
            let spec = HoldSceneSpec::benchmark(gripper, index);
            let scene = hold_scene(&spec).map_err(|e| e.to_string())?;
            let describe = format!("{index}: {}", spec.describe());
            for (method, total) in totals.iter_mut() {
                let start = std::time::Instant::now();
                let (hm, d) = evaluate(&scene, *method)?;
                let m = &hm.metrics;
                eprintln!(
                    "quality: {} scene {describe} ({} points, {:.1} s), {}: {} targets, \
                     precision {:.3}, holds {}/{}, AUC {:.4}, on board/planar {}",
                    gripper.name(),
                    scene.points.len(),
                    start.elapsed().as_secs_f64(),
                    method.name(),
                    m.targets,
                    m.precision(),
                    m.rocks_found,
                    m.rocks,
                    m.auc(),
                    m.targets_on_floor
                );
                let _ = writeln!(
                    table,
                    "{}",
                    hm.row(&format!(
                        "{} | {describe} | {}",
                        gripper.name(),
                        method.name()
                    ))
                );
                if index as usize == PICTURE_SCENE {
                    pictures.push((
                        format!("synthetic-{}-{}.png", gripper.name(), method.name()),
                        crate::quality::picture(&d)?,
                    ));
                }
                total.add(&hm);
            }
        }
        for (method, total) in &totals {
            let _ = writeln!(
                table,
                "{}",
                total.row(&format!(
                    "**{}** | **all** | **{}**",
                    gripper.name(),
                    method.name()
                ))
            );
            let t = &total.metrics;
            if *method == Method::Gtd && !t.meets_goals() {
                misses.push(format!(
                    "{} hold scenes: precision {:.3} (≥ {}), recall {:.3} (≥ {}), {} targets \
                     on board/planar (0), AUC {:.4} (≥ {})",
                    gripper.name(),
                    t.precision(),
                    crate::quality::GOAL_PRECISION,
                    t.recall(),
                    crate::quality::GOAL_RECALL,
                    t.targets_on_floor,
                    t.auc(),
                    crate::quality::GOAL_AUC
                ));
            }
        }
    }
    Ok((table, misses, pictures))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::{GOAL_AUC, GOAL_PRECISION, GOAL_RECALL};

    /// The scene figures copied into gtd-scene are the gripper presets'.
    #[test]
    fn hold_scales_are_the_presets() {
        for gripper in HoldGripper::ALL {
            let p = gtd_mask::GripperParams::preset(gripper.name()).unwrap();
            let s = gripper.scale();
            let mm = |v: f64| v * 1000.0;
            assert!((mm(s.palm_radius) - p.palm_diameter / 2.0).abs() < 1e-9);
            assert!((mm(s.open_radius) - p.opening_spine_radius).abs() < 1e-9);
            assert!((mm(s.open_depth) - p.opening_spine_depth).abs() < 1e-9);
            assert!((mm(s.spine_length) - p.spine_length).abs() < 1e-9);
            assert!((mm(s.closed_depth) - p.grasp_height).abs() < 1e-9);
            let r_b =
                p.palm_diameter / 2.0 + p.grasp_height * p.closing_angle_deg.to_radians().tan();
            assert!((mm(s.closed_radius) - r_b).abs() < 1e-9);
        }
    }

    /// Regression on small fixed hold scenes (so it runs in `cargo test --workspace`): method
    /// `gtd` meets every goal (precision, recall, no target on the board, AUC) with each
    /// gripper.
    #[test]
    fn gtd_meets_the_goals_on_small_hold_scenes() {
        for (gripper, half) in [(HoldGripper::HubRobo, 0.17), (HoldGripper::Limbero, 0.32)] {
            let mut total = HoldMetrics::default();
            for index in [1u64, 3] {
                let spec = HoldSceneSpec {
                    board_half_extent: half,
                    holds: 2,
                    nubs: 2,
                    mound: false,
                    ..HoldSceneSpec::benchmark(gripper, index)
                };
                let scene = hold_scene(&spec).unwrap();
                let (m, _) = evaluate(&scene, Method::Gtd).unwrap();
                total.add(&m);
            }
            let core = total.core_auc();
            let total = total.metrics;
            eprintln!(
                "{gripper:?}: precision {} recall {} on board {} AUC {} core {core}",
                total.precision(),
                total.recall(),
                total.targets_on_floor,
                total.auc(),
            );
            assert_eq!(total.rocks, 4);
            assert!(
                total.precision() >= GOAL_PRECISION,
                "{gripper:?}: precision {}",
                total.precision()
            );
            assert!(
                total.recall() >= GOAL_RECALL,
                "{gripper:?}: recall {}",
                total.recall()
            );
            assert_eq!(total.targets_on_floor, 0, "{gripper:?}");
            assert!(total.auc() >= GOAL_AUC, "{gripper:?}: AUC {}", total.auc());
        }
    }
}
