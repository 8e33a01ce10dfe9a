//! `cargo xtask realdata`: everything that needs `../shared/data`.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

use crate::{cargo, data_dir, run_cmd, workspace_root};

/// Each real file and the preset that suits it.
pub const FILES: [(&str, &str); 8] = [
    ("artificial_rocks.pcd", "scenario4-prescan"),
    ("primitive_shapes_scan.pcd", "scenario1"),
    ("slopes_and_bumps_prescan.pcd", "scenario2"),
    ("leaning_bouldering_holds.pcd", "scenario3-prescan"),
    ("limbero_testfield_quarter.pcd", "scenario3-prescan"),
    ("mid360_trimmed.pcd", "scenario4-prescan"),
    ("tilted_support.pcd", "scenario3-prescan"),
    ("realsense_octree.pcd", "scenario3-prescan"),
];

/// Runs the suite.
pub fn run(_args: &[String]) -> Result<(), String> {
    let data = data_dir();
    if !data.join("README.md").exists() {
        if std::env::var_os("CI").is_some() {
            return Err(format!(
                "real data missing at {} (required when CI is set)",
                data.display()
            ));
        }
        println!(
            "realdata: SKIPPED — no real data at {} (set GTD_DATA_DIR)",
            data.display()
        );
        return Ok(());
    }
    let data = data
        .canonicalize()
        .map_err(|e| format!("{}: {e}", data.display()))?;
    // 1. The ignored real-data tests of every crate.
    run_cmd(
        cargo()
            .args(["test", "--workspace", "--", "--ignored"])
            .env("GTD_DATA_DIR", &data),
    )?;
    // 2. `gtd detect` on every file, then checks of its outputs.
    run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
    let gtd = workspace_root().join("target/release/gtd");
    let out_root = std::env::temp_dir().join(format!("gtd-realdata-{}", std::process::id()));
    let mut failures = Vec::new();
    for (file, preset) in FILES {
        let input = data.join(file);
        let out = out_root.join(file.trim_end_matches(".pcd"));
        let status = Command::new(&gtd)
            .arg("detect")
            .arg(&input)
            .args(["--preset", preset, "-q", "--export-voxels", "-o"])
            .arg(&out)
            .status()
            .map_err(|e| format!("{}: {e}", gtd.display()))?;
        if !status.success() {
            failures.push(format!("{file}: gtd detect failed with {status}"));
            continue;
        }
        match check_outputs(file, &out) {
            Ok(summary) => println!("realdata: {file:<32} {preset:<19} ok  {summary}"),
            Err(e) => failures.push(format!("{file}: {e}")),
        }
    }
    let _ = std::fs::remove_dir_all(&out_root);
    if failures.is_empty() {
        println!("realdata: {} passed, 0 failed", FILES.len());
        Ok(())
    } else {
        for f in &failures {
            eprintln!("realdata: FAILED {f}");
        }
        Err(format!(
            "{} of {} real-data runs failed",
            failures.len(),
            FILES.len()
        ))
    }
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn check_outputs(file: &str, out: &Path) -> Result<String, String> {
    for name in [
        "graspability_map.ply",
        "graspable_points.csv",
        "report.json",
        "curvature_map.ply",
        "targets.csv",
        "targets.json",
        "voxels.csv",
        "voxels.json",
    ] {
        if !out.join(name).is_file() {
            return Err(format!("missing output {name}"));
        }
    }
    let report = read_json(&out.join("report.json"))?;
    let map_bytes = std::fs::read(out.join("graspability_map.ply")).map_err(|e| e.to_string())?;
    let map = gtd_io::read_ply(&map_bytes).map_err(|e| format!("graspability_map.ply: {e}"))?;
    let col = |name: &str| -> Result<Vec<f64>, String> {
        let c = map
            .column(name)
            .ok_or_else(|| format!("graspability_map.ply lacks `{name}`"))?;
        Ok((0..c.len()).filter_map(|i| c.get_f64(i)).collect())
    };
    let gp = col("graspability")?;
    let ground = col("ground")?;
    let pivots = report["pivots"].as_u64().unwrap_or(0) as usize;
    if gp.len() != pivots || pivots == 0 {
        return Err(format!(
            "map has {} vertices, report says {pivots} pivots",
            gp.len()
        ));
    }
    if gp.iter().any(|g| !(0.0..=1.0).contains(g)) {
        return Err("a G_P outside [0, 1]".into());
    }
    let targets = read_json(&out.join("targets.json"))?;
    let n_targets = targets["targets"].as_array().map_or(0, Vec::len);
    let tilt = report["terrain_frame"]["tilt_from_input_z_deg"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let rule = report["terrain_frame"]["orientation_rule"]
        .as_str()
        .unwrap_or("?")
        .to_string();
    let graspable = report["graspable"].as_u64().unwrap_or(0);

    if file == "artificial_rocks.pcd" {
        // World frame, z up, origin on the ground: the up hint decides, z_T ≈ +z.
        if tilt.is_nan() || tilt >= 5.0 {
            return Err(format!(
                "z_T is {tilt:.2}° from the input +z (must be < 5°)"
            ));
        }
        if rule != "uphint" {
            return Err(format!("orientation rule `{rule}`, expected the up hint"));
        }
        let mut ground_gp: Vec<f64> = gp
            .iter()
            .zip(&ground)
            .filter(|(_, g)| **g > 0.5)
            .map(|(v, _)| *v)
            .collect();
        if ground_gp.is_empty() {
            return Err("no ground voxels".into());
        }
        ground_gp.sort_by(f64::total_cmp);
        let median = ground_gp[ground_gp.len() / 2];
        if median.is_nan() || median >= 0.2 {
            return Err(format!(
                "median G_P of ground voxels is {median:.3} (must be < 0.2)"
            ));
        }
        let z = col("z")?;
        let rocks_graspable = gp
            .iter()
            .zip(&ground)
            .zip(&z)
            .filter(|((g, gr), _)| **g >= 0.8 && **gr < 0.5)
            .count();
        if rocks_graspable == 0 || graspable == 0 {
            return Err("no graspable points on the rocks".into());
        }
        if n_targets == 0 {
            return Err("no targets on artificial_rocks".into());
        }
    }
    Ok(format!(
        "{pivots} pivots, {graspable} graspable, {n_targets} targets, rule {rule}, tilt {tilt:.1}°"
    ))
}
