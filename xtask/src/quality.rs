//! `cargo xtask quality [--scenes N] [--hold-scenes N] [--holds-only] [--write]` — the labelled
//! quality benchmark (issue 14).
//!
//! Runs both methods on the seeded labelled scenes of `gtd_scene::labelled_scene`
//! (`LabelledSceneSpec::benchmark(0 … N−1)`, N = 12 by default) and reports per method:
//! AUC of G_P against the point labels (each labelled point scored by the nearest map voxel
//! within 1.5 voxels, ground voxels scored 0; rock flanks left out), TPR/FPR at the
//! graspability threshold, target precision (targets whose best voxel lies on a graspable
//! rock), rock recall (graspable rocks with a target), and the targets on floor or planar
//! patches. Fails when method `gtd` misses the goals (precision ≥ 0.9, recall ≥ 0.95, no
//! target on floor/planar patches, AUC ≥ 0.99). `--write` regenerates `docs/QUALITY.md` and
//! its pictures in `docs/quality/`.

use std::fmt::Write as _;

use glam::DVec3;
use gtd_eval::{auc, label_map_points, Confusion, Sample};
use gtd_pipeline::{preset, Detection, Method, Pipeline};
use gtd_scene::{labelled_scene, LabelledScene, LabelledSceneSpec, SurfaceLabel};

/// The goals of method `gtd` (issue 14).
pub const GOAL_PRECISION: f64 = 0.9;
/// Rock recall goal.
pub const GOAL_RECALL: f64 = 0.95;
/// AUC goal.
pub const GOAL_AUC: f64 = 0.99;

/// Counts of one method on one or more scenes.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    /// Labelled samples with their map score.
    pub samples: Vec<Sample>,
    /// Targets.
    pub targets: usize,
    /// Targets on a graspable rock.
    pub targets_on_rock: usize,
    /// Targets on the floor or a planar patch (floor, foot).
    pub targets_on_floor: usize,
    /// Graspable rocks.
    pub rocks: usize,
    /// Graspable rocks with a target.
    pub rocks_found: usize,
    /// Threshold used for TPR/FPR.
    pub threshold: f64,
}

impl Metrics {
    /// Adds `other`'s counts and samples.
    pub(crate) fn add(&mut self, other: &Metrics) {
        self.samples.extend_from_slice(&other.samples);
        self.targets += other.targets;
        self.targets_on_rock += other.targets_on_rock;
        self.targets_on_floor += other.targets_on_floor;
        self.rocks += other.rocks;
        self.rocks_found += other.rocks_found;
        self.threshold = other.threshold;
    }
    /// AUC of G_P against the labels.
    pub fn auc(&self) -> f64 {
        auc(&self.samples).unwrap_or(f64::NAN)
    }
    /// Confusion at the threshold.
    pub fn confusion(&self) -> Confusion {
        Confusion::at_cutoff(&self.samples, self.threshold)
    }
    /// Target precision (1 when there are no targets).
    pub fn precision(&self) -> f64 {
        if self.targets == 0 {
            1.0
        } else {
            self.targets_on_rock as f64 / self.targets as f64
        }
    }
    /// Rock recall (1 when there are no rocks).
    pub fn recall(&self) -> f64 {
        if self.rocks == 0 {
            1.0
        } else {
            self.rocks_found as f64 / self.rocks as f64
        }
    }
    /// Whether the goals of method `gtd` hold.
    pub fn meets_goals(&self) -> bool {
        self.precision() >= GOAL_PRECISION
            && self.recall() >= GOAL_RECALL
            && self.targets_on_floor == 0
            && self.auc() >= GOAL_AUC
    }
    /// A table row: `name` (its own cells) and the figures.
    pub(crate) fn row(&self, name: &str) -> String {
        let c = self.confusion();
        format!(
            "| {name} | {:.4} | {:.3} | {:.3} | {} | {:.3} | {}/{} = {:.3} | {} |",
            self.auc(),
            c.tpr().unwrap_or(f64::NAN),
            c.fpr().unwrap_or(f64::NAN),
            self.targets,
            self.precision(),
            self.rocks_found,
            self.rocks,
            self.recall(),
            self.targets_on_floor
        )
    }
}

/// The pipeline config of the benchmark: preset `scenario4-prescan` (1 cm voxels, no
/// interpolation, SCAR-E) with `method`.
pub fn config(method: Method) -> gtd_pipeline::Config {
    let mut c = preset("scenario4-prescan").unwrap_or_default();
    c.method = method;
    c
}

/// Each labelled point (input frame, graspable or not) scored by the nearest map voxel of `d`
/// within 1.5 voxels of edge `cs` (ground voxels score 0): the samples of the AUC and TPR/FPR.
pub(crate) fn score_labels(
    d: &Detection,
    labels: &[([f64; 3], bool)],
    cs: f64,
) -> Result<Vec<Sample>, String> {
    let positions: Vec<[f64; 3]> = d
        .scores
        .iter()
        .map(|s| d.frame.to_input(d.grid.centre(s.index)).to_array())
        .collect();
    let scores: Vec<f64> = d
        .scores
        .iter()
        .zip(&d.ground)
        .map(|(s, g)| if *g { 0.0 } else { s.graspability })
        .collect();
    label_map_points(&positions, &scores, labels, 1.5 * cs).map_err(|e| e.to_string())
}

/// The label of the labelled point nearest `p` within `reach`, if any.
pub(crate) fn nearest_label<L: Copy>(
    points: &[DVec3],
    labels: &[L],
    p: DVec3,
    reach: f64,
) -> Option<L> {
    points
        .iter()
        .zip(labels)
        .map(|(q, l)| ((*q - p).length_squared(), *l))
        .filter(|(d2, _)| *d2 <= reach * reach)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, l)| l)
}

/// Runs `method` on `scene` and scores it against the labels.
pub fn evaluate(scene: &LabelledScene, method: Method) -> Result<(Metrics, Detection), String> {
    let c = config(method);
    let threshold = c.matching.graspability_threshold;
    let cs = c.grid.voxel_size;
    let pipeline = Pipeline::new(c).map_err(|e| e.to_string())?;
    let d = pipeline.run(&scene.points).map_err(|e| e.to_string())?;
    let labels: Vec<([f64; 3], bool)> = scene
        .points
        .iter()
        .zip(&scene.labels)
        .filter_map(|(p, l)| l.graspable().map(|g| (p.to_array(), g)))
        .collect();
    let samples = score_labels(&d, &labels, cs)?;

    let nearest_label = |p: DVec3| nearest_label(&scene.points, &scene.labels, p, 0.05);
    let mut m = Metrics {
        samples,
        threshold,
        ..Metrics::default()
    };
    let mut found = vec![false; scene.features.len()];
    for t in &d.targets {
        m.targets += 1;
        let label = nearest_label(t.best_input);
        match label {
            Some(SurfaceLabel::RockTop | SurfaceLabel::RockFlank) => {
                m.targets_on_rock += 1;
                for (k, f) in scene.features.iter().enumerate() {
                    if f.is_graspable()
                        && (t.best_input.truncate() - f.top.truncate()).length() <= f.base_radius
                    {
                        if let Some(slot) = found.get_mut(k) {
                            *slot = true;
                        }
                    }
                }
            }
            Some(l) if l.is_floor_or_planar() => m.targets_on_floor += 1,
            _ => {}
        }
    }
    m.rocks = scene.features.iter().filter(|f| f.is_graspable()).count();
    m.rocks_found = found.iter().filter(|f| **f).count();
    Ok((m, d))
}

/// Pictures: the graspability top view of `d` (terrain frame) as PNG bytes.
pub(crate) fn picture(d: &Detection) -> Result<Vec<u8>, String> {
    let points: Vec<gtd_render::MapPoint> = d
        .scores
        .iter()
        .zip(&d.ground)
        .map(|(s, g)| gtd_render::MapPoint {
            terrain: d.grid.centre(s.index),
            graspability: s.graspability as f32,
            ground: *g,
            curvature_class: 0,
        })
        .collect();
    let marks: Vec<gtd_render::TargetMark> = d
        .targets
        .iter()
        .map(|t| gtd_render::TargetMark {
            rank: t.rank,
            terrain: t.best_terrain,
            score: t.score,
            approach: t.pose.map(|p| p.terrain.approach),
        })
        .collect();
    let image = gtd_render::render_top(
        &points,
        d.grid.voxel_size(),
        &marks,
        gtd_render::MapKind::Graspability,
        900,
    )
    .map_err(|e| e.to_string())?;
    gtd_render::encode_png(&image).map_err(|e| e.to_string())
}

/// The benchmark over scenes `0 … n−1`: per scene rows and the totals, per method.
pub struct Report {
    /// Markdown table.
    pub table: String,
    /// Totals per method.
    pub totals: Vec<(Method, Metrics)>,
    /// Pictures (file name, PNG bytes) of two scenes, both methods.
    pub pictures: Vec<(String, Vec<u8>)>,
}

/// Runs the benchmark on `specs`.
pub fn benchmark(specs: &[LabelledSceneSpec], pictures_of: &[usize]) -> Result<Report, String> {
    let methods = [Method::Thesis, Method::Gtd];
    let mut totals: Vec<(Method, Metrics)> =
        methods.iter().map(|m| (*m, Metrics::default())).collect();
    let mut table = String::from(
        "| scene | method | AUC | TPR | FPR | targets | precision | rocks found | on floor/planar |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut pictures = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let scene = labelled_scene(spec).map_err(|e| e.to_string())?;
        let describe = format!(
            "{i}: tilt {:.0}°{}{}",
            spec.tilt_deg,
            if spec.second_view { ", 2 views" } else { "" },
            if spec.mound { ", mound" } else { "" }
        );
        for (method, total) in totals.iter_mut() {
            let (m, d) = evaluate(&scene, *method)?;
            eprintln!(
                "quality: scene {describe}, {}: {} targets, precision {:.3}, recall {:.3}, \
                 AUC {:.4}, on floor {}",
                method.name(),
                m.targets,
                m.precision(),
                m.recall(),
                m.auc(),
                m.targets_on_floor
            );
            let _ = writeln!(
                table,
                "{}",
                m.row(&format!("{describe} | {}", method.name()))
            );
            if pictures_of.contains(&i) {
                pictures.push((format!("scene{i:02}-{}.png", method.name()), picture(&d)?));
            }
            total.add(&m);
        }
    }
    for (method, total) in &totals {
        let _ = writeln!(
            table,
            "{}",
            total.row(&format!("**all** | **{}**", method.name()))
        );
    }
    Ok(Report {
        table,
        totals,
        pictures,
    })
}

/// `cargo xtask quality`.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut n = 12u64;
    let mut hold_scenes = crate::quality_holds::SCENES;
    let mut write = false;
    let mut holds_only = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--scenes" => {
                n = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--scenes needs a number")?
            }
            "--hold-scenes" => {
                hold_scenes = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--hold-scenes needs a number")?
            }
            "--write" => write = true,
            "--holds-only" => holds_only = true,
            other => return Err(format!("quality: unknown argument `{other}`")),
        }
    }
    if holds_only {
        // Only the hold scenes (no --write: the other tables would be left stale).
        if write {
            return Err("quality: --holds-only cannot be combined with --write".into());
        }
        let (table, misses, _) = crate::quality_holds::run(hold_scenes)?;
        println!("{table}");
        return if misses.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "method gtd misses the goals: {}",
                misses.join("; ")
            ))
        };
    }
    let specs: Vec<LabelledSceneSpec> = (0..n).map(LabelledSceneSpec::benchmark).collect();
    let report = benchmark(&specs, &[1, 11])?;
    println!("{}", report.table);
    // Bouldering holds at HubRobo's and LIMBERO's scale, each gripper with its own settings.
    let (holds_table, holds_misses, holds_pictures) = crate::quality_holds::run(hold_scenes)?;
    println!("{holds_table}");
    // The real clouds, each with its own gripper (needs ../shared/data; required on CI).
    let data = crate::data_dir();
    let real = if data.join("README.md").exists() {
        let labels = crate::workspace_root().join("fixtures/labels");
        let (table, misses, pictures) = crate::quality_real::run(&data, &labels)?;
        println!("{table}");
        Some((table, misses, pictures))
    } else if std::env::var_os("CI").is_some() {
        return Err(format!(
            "real data missing at {} (required when CI is set)",
            data.display()
        ));
    } else {
        println!(
            "quality: real clouds SKIPPED — no real data at {}",
            data.display()
        );
        None
    };
    if write {
        let root = crate::workspace_root();
        let dir = root.join("docs/quality");
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let real_pictures = real.iter().flat_map(|(_, _, p)| p.iter());
        for (name, bytes) in report
            .pictures
            .iter()
            .chain(&holds_pictures)
            .chain(real_pictures)
        {
            let path = dir.join(name);
            std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let path = root.join("docs/QUALITY.md");
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let start = "<!-- quality-table:start -->";
        let end = "<!-- quality-table:end -->";
        let (Some(a), Some(b)) = (text.find(start), text.find(end)) else {
            return Err(format!(
                "{}: markers {start} … {end} not found",
                path.display()
            ));
        };
        let mut new = format!("{}{start}\n{}{}", &text[..a], report.table, &text[b..]);
        let (start, end) = ("<!-- holds-table:start -->", "<!-- holds-table:end -->");
        let (Some(a), Some(b)) = (new.find(start), new.find(end)) else {
            return Err(format!(
                "{}: markers {start} … {end} not found",
                path.display()
            ));
        };
        new = format!("{}{start}\n{holds_table}{}", &new[..a], &new[b..]);
        if let Some((table, _, _)) = &real {
            let (start, end) = ("<!-- real-table:start -->", "<!-- real-table:end -->");
            let (Some(a), Some(b)) = (new.find(start), new.find(end)) else {
                return Err(format!(
                    "{}: markers {start} … {end} not found",
                    path.display()
                ));
            };
            new = format!("{}{start}\n{table}{}", &new[..a], &new[b..]);
        }
        std::fs::write(&path, new).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("quality: wrote {} and {}", path.display(), dir.display());
    }
    let gtd = report
        .totals
        .iter()
        .find(|(m, _)| *m == Method::Gtd)
        .map(|(_, t)| t)
        .ok_or("no gtd totals")?;
    let real_misses = real.map(|(_, m, _)| m).unwrap_or_default();
    let mut misses = Vec::new();
    if !gtd.meets_goals() {
        misses.push(format!(
            "SCAR-E scenes: precision {:.3} (≥ {GOAL_PRECISION}), recall {:.3} (≥ {GOAL_RECALL}), \
             {} targets on floor/planar (0), AUC {:.4} (≥ {GOAL_AUC})",
            gtd.precision(),
            gtd.recall(),
            gtd.targets_on_floor,
            gtd.auc()
        ));
    }
    misses.extend(holds_misses);
    misses.extend(real_misses);
    if misses.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "method gtd misses the goals: {}",
            misses.join("; ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression on fixed seeds (small scenes, so it runs in `cargo test --workspace`): method
    /// `gtd` meets the goals.
    #[test]
    fn gtd_meets_the_goals_on_small_fixed_scenes() {
        let specs: Vec<LabelledSceneSpec> = [1u64, 6, 11]
            .into_iter()
            .map(|i| LabelledSceneSpec {
                half_extent: 0.85,
                spacing: 0.01,
                ..LabelledSceneSpec::benchmark(i)
            })
            .collect();
        let mut total = Metrics::default();
        for spec in &specs {
            let scene = labelled_scene(spec).unwrap();
            let (m, _) = evaluate(&scene, Method::Gtd).unwrap();
            total.add(&m);
        }
        assert!(total.rocks >= 3, "{} rocks", total.rocks);
        assert!(
            total.precision() >= GOAL_PRECISION,
            "precision {}",
            total.precision()
        );
        assert!(total.recall() >= GOAL_RECALL, "recall {}", total.recall());
        assert_eq!(total.targets_on_floor, 0);
        assert!(total.auc() >= GOAL_AUC, "AUC {}", total.auc());
    }
}
