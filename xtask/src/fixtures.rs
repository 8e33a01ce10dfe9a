//! `cargo xtask fixtures check|regen`: golden fixtures of the primitive-shape scenario
//! (thesis Sec. 4.2.1) in two cases — a pre-scanned map (surface sampling, fixed seed and
//! density) and a real-time view (the SCAR-E rig at a fixed pose among the shapes) — for each
//! method: `prescan/`, `realtime/` are method `thesis` (bit for bit the thesis's algorithm),
//! `gtd-prescan/`, `gtd-realtime/` method `gtd`.
//!
//! Per case, `fixtures/<case>/summary.json` holds a reviewable per-shape summary and
//! `fixtures/<case>/map.txt.gz` the full Graspability Map quantized to 1/1000 (`i j k q g`
//! lines: voxel index, round(1000·G_P), ground flag; `zcat` to read). `check` recomputes both
//! and fails with an account of what changed; `regen` rewrites them.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{Read, Write};
use std::path::PathBuf;

use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use gtd_pipeline::{Detection, Method, Pipeline};
use gtd_scene::Scene;
use gtd_scene::{shape_summaries, ShapeSummary};
use serde_json::{json, Value};

use crate::workspace_root;

/// The fixed inputs of the two cases.
pub const PRESCAN_DENSITY: f64 = 20_000.0;
/// Seed of the pre-scan sampling.
pub const PRESCAN_SEED: u64 = 7;
/// Robot pose of the real-time case: x, y, z \[m\], roll, pitch, yaw \[rad\] — between the
/// hemisphere and capsule rows, 0.3 m above the ground, facing +x.
pub const REALTIME_POSE: [f64; 6] = [-0.75, -0.5, 0.3, 0.0, 0.0, 0.0];

/// Quantized map: voxel index → (round(1000·G_P), ground).
pub type QuantizedMap = BTreeMap<[usize; 3], (i64, bool)>;

/// One computed case.
pub struct CaseResult {
    /// Case name (directory under `fixtures/`).
    pub name: &'static str,
    /// Per-shape summary as stored.
    pub summary: Value,
    /// Quantized map: voxel index → (round(1000·G_P), ground).
    pub map: QuantizedMap,
}

fn summary_json(name: &str, input: &str, d: &Detection, shapes: &[ShapeSummary]) -> Value {
    let r3 = |x: f64| (x * 1000.0).round() / 1000.0;
    json!({
        "case": name,
        "input": input,
        "preset": "scenario1",
        "pivots": d.scores.len(),
        "targets": d.targets.len(),
        "shapes": shapes.iter().map(|s| json!({
            "name": s.name,
            "size": s.size,
            "max_graspability": r3(s.max_graspability),
            "max_at": [r3(s.max_at.x), r3(s.max_at.y), r3(s.max_at.z)],
            "graspable_voxels": s.graspable_voxels,
            "voxels": s.voxels,
            "peaks": s.peaks,
            "targets": s.targets,
        })).collect::<Vec<_>>(),
    })
}

fn quantize(d: &Detection) -> QuantizedMap {
    d.scores
        .iter()
        .zip(&d.ground)
        .map(|(s, g)| (s.index, ((s.graspability * 1000.0).round() as i64, *g)))
        .collect()
}

fn detect(cloud: &[glam::DVec3], method: Method) -> Result<Detection, String> {
    let mut config = gtd_pipeline::preset("scenario1").map_err(|e| e.to_string())?;
    config.method = method;
    Pipeline::new(config)
        .and_then(|p| p.run(cloud))
        .map_err(|e| e.to_string())
}

/// The cases: (directory, method).
pub const CASES: [(&str, Method); 4] = [
    ("prescan", Method::Thesis),
    ("realtime", Method::Thesis),
    ("gtd-prescan", Method::Gtd),
    ("gtd-realtime", Method::Gtd),
];

/// Computes every case.
pub fn compute() -> Result<Vec<CaseResult>, String> {
    let scene = Scene::primitives();
    let prescan_cloud = scene
        .sample_surface(PRESCAN_DENSITY, 0.0, PRESCAN_SEED)
        .map_err(|e| e.to_string())?;
    let prescan_input =
        format!("primitives sampled at {PRESCAN_DENSITY} points/m², seed {PRESCAN_SEED}, no noise");

    let rig = gtd_merge::Rig::scar_e();
    let [x, y, z, roll, pitch, yaw] = REALTIME_POSE;
    let pose = gtd_scene::robot_pose(x, y, z, roll, pitch, yaw);
    let images = gtd_scene::render_depth(&scene, &rig, &pose).map_err(|e| e.to_string())?;
    let robot_cloud = gtd_merge::merge(&rig, &images).map_err(|e| e.to_string())?;
    // Into the scene's world frame so shapes can be located.
    let world: Vec<glam::DVec3> = robot_cloud
        .iter()
        .map(|p| pose.transform_point(*p))
        .collect();
    let realtime_input = format!(
        "primitives seen by the scar-e rig at pose {REALTIME_POSE:?} (x, y, z, roll, pitch, yaw)"
    );

    let mut out = Vec::new();
    for (name, method) in CASES {
        let (cloud, input) = if name.ends_with("prescan") {
            (&prescan_cloud, &prescan_input)
        } else {
            (&world, &realtime_input)
        };
        let d = detect(cloud, method)?;
        out.push(CaseResult {
            name,
            summary: summary_json(
                name,
                input,
                &d,
                &shape_summaries(
                    &scene,
                    &d.pivots_input(),
                    &d.convex_peaks_input(),
                    &d.target_centroids_input(),
                ),
            ),
            map: quantize(&d),
        });
    }
    Ok(out)
}

fn dir(case: &str) -> PathBuf {
    workspace_root().join("fixtures").join(case)
}

/// The map as gzip'd text.
pub fn encode_map(map: &QuantizedMap) -> Result<Vec<u8>, String> {
    let mut text = String::with_capacity(map.len() * 16);
    for ([i, j, k], (q, g)) in map {
        let _ = writeln!(text, "{i} {j} {k} {q} {}", u8::from(*g));
    }
    let mut enc = GzEncoder::new(Vec::new(), flate2::Compression::best());
    enc.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
    enc.finish().map_err(|e| e.to_string())
}

/// Parses gzip'd map text.
pub fn decode_map(bytes: &[u8]) -> Result<QuantizedMap, String> {
    let mut text = String::new();
    GzDecoder::new(bytes)
        .read_to_string(&mut text)
        .map_err(|e| format!("map.txt.gz: {e}"))?;
    let mut map = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let f: Vec<i64> = line
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .collect();
        let [i, j, k, q, g] =
            <[i64; 5]>::try_from(f).map_err(|_| format!("map.txt.gz line {}: `{line}`", n + 1))?;
        let idx = |v: i64| {
            usize::try_from(v).map_err(|_| format!("map.txt.gz line {}: negative index", n + 1))
        };
        map.insert([idx(i)?, idx(j)?, idx(k)?], (q, g != 0));
    }
    Ok(map)
}

/// Differences between a stored and a computed case, as readable lines (empty = equal).
pub fn compare(
    case: &str,
    stored_summary: &Value,
    stored_map: &QuantizedMap,
    now: &CaseResult,
) -> Vec<String> {
    let mut diffs = Vec::new();
    for key in ["pivots", "targets"] {
        if stored_summary[key] != now.summary[key] {
            diffs.push(format!(
                "{case}: {key} {} -> {}",
                stored_summary[key], now.summary[key]
            ));
        }
    }
    let empty = Vec::new();
    let old_shapes = stored_summary["shapes"].as_array().unwrap_or(&empty);
    let new_shapes = now.summary["shapes"].as_array().unwrap_or(&empty);
    if old_shapes.len() != new_shapes.len() {
        diffs.push(format!(
            "{case}: {} shapes -> {}",
            old_shapes.len(),
            new_shapes.len()
        ));
    }
    for (o, n) in old_shapes.iter().zip(new_shapes) {
        let name = n["name"].as_str().unwrap_or("?");
        for key in [
            "max_graspability",
            "max_at",
            "graspable_voxels",
            "voxels",
            "peaks",
            "targets",
        ] {
            if o[key] != n[key] {
                let delta = match (o[key].as_f64(), n[key].as_f64()) {
                    (Some(a), Some(b)) => format!(" (Δ {:+.3})", b - a),
                    _ => String::new(),
                };
                diffs.push(format!(
                    "{case}: {name}: {key} {} -> {}{delta}",
                    o[key], n[key]
                ));
            }
        }
    }
    let (mut added, mut removed, mut changed, mut worst) =
        (0usize, 0usize, 0usize, (0i64, [0usize; 3]));
    for (idx, (q, g)) in &now.map {
        match stored_map.get(idx) {
            None => added += 1,
            Some((q0, g0)) if q0 != q || g0 != g => {
                changed += 1;
                if (q - q0).abs() > worst.0.abs() {
                    worst = (q - q0, *idx);
                }
            }
            Some(_) => {}
        }
    }
    for idx in stored_map.keys() {
        if !now.map.contains_key(idx) {
            removed += 1;
        }
    }
    if added + removed + changed > 0 {
        diffs.push(format!(
            "{case}: map: {changed} voxels changed score (largest {:+.3} at voxel {:?}), {added} new, {removed} gone (of {})",
            worst.0 as f64 / 1000.0,
            worst.1,
            stored_map.len()
        ));
    }
    diffs
}

fn read_stored(case: &str) -> Result<(Value, QuantizedMap), String> {
    let d = dir(case);
    let text = std::fs::read_to_string(d.join("summary.json"))
        .map_err(|e| format!("{}: {e}", d.join("summary.json").display()))?;
    let summary = serde_json::from_str(&text).map_err(|e| format!("{case}/summary.json: {e}"))?;
    let bytes = std::fs::read(d.join("map.txt.gz"))
        .map_err(|e| format!("{}: {e}", d.join("map.txt.gz").display()))?;
    Ok((summary, decode_map(&bytes)?))
}

fn write_case(c: &CaseResult) -> Result<(), String> {
    let d = dir(c.name);
    std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    let mut s = serde_json::to_string_pretty(&c.summary).map_err(|e| e.to_string())?;
    s.push('\n');
    std::fs::write(d.join("summary.json"), s).map_err(|e| e.to_string())?;
    std::fs::write(d.join("map.txt.gz"), encode_map(&c.map)?).map_err(|e| e.to_string())?;
    Ok(())
}

/// Runs `fixtures check` or `fixtures regen`.
pub fn run(args: &[String]) -> Result<(), String> {
    let mode = args.first().map(String::as_str);
    if !matches!(mode, Some("check" | "regen")) {
        return Err("usage: cargo xtask fixtures check|regen".into());
    }
    let cases = compute()?;
    if mode == Some("regen") {
        for c in &cases {
            write_case(c)?;
            println!(
                "fixtures: wrote fixtures/{}/ ({} voxels)",
                c.name,
                c.map.len()
            );
        }
        println!("fixtures: regenerated; review `git diff fixtures/` and explain the change in the commit");
        return Ok(());
    }
    let mut all = Vec::new();
    for c in &cases {
        let (summary, map) = read_stored(c.name)?;
        let diffs = compare(c.name, &summary, &map, c);
        if diffs.is_empty() {
            println!("fixtures: {} unchanged ({} voxels)", c.name, map.len());
        }
        all.extend(diffs);
    }
    if all.is_empty() {
        println!("fixtures: {} passed, 0 failed", cases.len());
        Ok(())
    } else {
        for d in &all {
            eprintln!("fixtures: CHANGED {d}");
        }
        Err(format!(
            "{} differences from the golden fixtures; if intended, run `cargo xtask fixtures regen` and explain the diff",
            all.len()
        ))
    }
}

/// Total size of `fixtures/` in bytes.
#[cfg(test)]
fn fixtures_size() -> u64 {
    fn walk(p: &std::path::Path) -> u64 {
        std::fs::read_dir(p)
            .map(|rd| {
                rd.filter_map(Result::ok)
                    .map(|e| {
                        let p = e.path();
                        if p.is_dir() {
                            walk(&p)
                        } else {
                            e.metadata().map_or(0, |m| m.len())
                        }
                    })
                    .sum()
            })
            .unwrap_or(0)
    }
    walk(&workspace_root().join("fixtures"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_fixtures_are_small_and_a_perturbed_score_is_detected() {
        assert!(
            fixtures_size() < 5 * 1024 * 1024,
            "fixtures/ is {} bytes",
            fixtures_size()
        );
        for (case, _) in CASES {
            let (summary, map) = read_stored(case).unwrap();
            let same = CaseResult {
                name: "x",
                summary: summary.clone(),
                map: map.clone(),
            };
            assert!(compare(case, &summary, &map, &same).is_empty());
            // Perturb one score of the map.
            let mut perturbed = same.map.clone();
            let key = *perturbed.keys().nth(perturbed.len() / 2).unwrap();
            perturbed.entry(key).and_modify(|v| v.0 += 7);
            let now = CaseResult {
                name: "x",
                summary: summary.clone(),
                map: perturbed,
            };
            let diffs = compare(case, &summary, &map, &now);
            assert_eq!(diffs.len(), 1, "{diffs:?}");
            assert!(
                diffs[0].contains("1 voxels changed") && diffs[0].contains("+0.007"),
                "{diffs:?}"
            );
            // Perturb one shape's maximum in the summary.
            let mut s2 = summary.clone();
            s2["shapes"][1]["max_graspability"] = json!(0.123);
            let now = CaseResult {
                name: "x",
                summary: s2,
                map: map.clone(),
            };
            let diffs = compare(case, &summary, &map, &now);
            assert!(
                diffs.iter().any(|d| d.contains("max_graspability")),
                "{diffs:?}"
            );
        }
    }

    #[test]
    fn map_encoding_round_trips() {
        let mut m = BTreeMap::new();
        m.insert([1, 2, 3], (800, false));
        m.insert([4, 5, 6], (0, true));
        assert_eq!(decode_map(&encode_map(&m).unwrap()).unwrap(), m);
    }
}
