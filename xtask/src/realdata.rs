//! `cargo xtask realdata`: everything that needs `../shared/data`.

use std::collections::HashMap;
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
    // 1. `gtd detect` on every file (artificial_rocks also with --png --html), then checks.
    run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
    let gtd = workspace_root().join("target/release/gtd");
    let out_root = std::env::temp_dir().join(format!("gtd-realdata-{}", std::process::id()));
    let mut failures = Vec::new();
    let mut pages = Vec::new();
    for (file, preset) in FILES {
        let input = data.join(file);
        let out = out_root.join(file.trim_end_matches(".pcd"));
        let pictures = file == "artificial_rocks.pcd";
        let mut cmd = Command::new(&gtd);
        cmd.arg("detect")
            .arg(&input)
            .args(["--preset", preset, "-q", "--export-voxels", "-o"])
            .arg(&out);
        if pictures {
            cmd.args(["--png", "--html"]);
        }
        let status = cmd
            .status()
            .map_err(|e| format!("{}: {e}", gtd.display()))?;
        if !status.success() {
            failures.push(format!("{file}: gtd detect failed with {status}"));
            continue;
        }
        let checked = check_outputs(file, &out).and_then(|summary| {
            if pictures {
                check_pictures(&out)?;
                pages.push(out.join("view.html"));
            }
            Ok(summary)
        });
        match checked {
            Ok(summary) => println!("realdata: {file:<32} {preset:<19} ok  {summary}"),
            Err(e) => failures.push(format!("{file}: {e}")),
        }
    }
    // The demo scene's pictures and viewer too.
    let demo = out_root.join("demo");
    let status = Command::new(&gtd)
        .args(["demo", "-q", "-o"])
        .arg(&demo)
        .status()
        .map_err(|e| e.to_string())?;
    if status.success() {
        match check_pictures(&demo) {
            Ok(()) => println!("realdata: demo pictures ok"),
            Err(e) => failures.push(format!("demo: {e}")),
        }
        pages.push(demo.join("view.html"));
    } else {
        failures.push(format!("gtd demo failed with {status}"));
    }
    // 2. The ignored real-data tests of every crate, and the browser test of the viewers above.
    let joined = std::env::join_paths(&pages).map_err(|e| e.to_string())?;
    let tests = run_cmd(
        cargo()
            .args(["test", "--workspace", "--", "--ignored"])
            .env("GTD_DATA_DIR", &data)
            .env("GTD_VIEWER_PAGES", &joined),
    );
    if let Err(e) = tests {
        failures.push(e);
    }
    let _ = std::fs::remove_dir_all(&out_root);
    if failures.is_empty() {
        println!("realdata: {} passed, 0 failed", FILES.len() + 2);
        Ok(())
    } else {
        for f in &failures {
            eprintln!("realdata: FAILED {f}");
        }
        Err(format!("{} real-data checks failed", failures.len()))
    }
}

/// The PNGs: expected size, and every legend class with enough voxels in the map is drawn in
/// the map area (more pixels of its colour than its legend swatch holds).
fn check_pictures(dir: &Path) -> Result<(), String> {
    let map_bytes = std::fs::read(dir.join("graspability_map.ply")).map_err(|e| e.to_string())?;
    let map = gtd_io::read_ply(&map_bytes).map_err(|e| format!("graspability_map.ply: {e}"))?;
    let gp = map.column("graspability").ok_or("no graspability")?;
    let ground = map.column("ground").ok_or("no ground")?;
    let mut per_class = [0usize; 6];
    for i in 0..map.len() {
        if ground.get_f64(i).unwrap_or(0.0) < 0.5 {
            per_class[gtd_render::graspability_class(gp.get_f64(i).unwrap_or(0.0)).min(5)] += 1;
        }
    }
    for name in [
        "graspability_top.png",
        "graspability_oblique.png",
        "curvature_top.png",
    ] {
        let path = dir.join(name);
        let file = std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .map_err(|e| format!("{name}: {e}"))?;
        let mut buf = vec![0; reader.output_buffer_size().ok_or("png size")?];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("{name}: {e}"))?;
        if info.width.max(info.height) != gtd_render::DEFAULT_LONG_SIDE_PX {
            return Err(format!(
                "{name} is {}x{}, expected long side {}",
                info.width,
                info.height,
                gtd_render::DEFAULT_LONG_SIDE_PX
            ));
        }
        if name != "graspability_top.png" {
            continue;
        }
        let channels = info.color_type.samples();
        for (class, legend) in gtd_render::GRASPABILITY_CLASSES.iter().enumerate() {
            if per_class[class] < 300 {
                continue;
            }
            let pixels = buf
                .chunks_exact(channels)
                .filter(|px| px[..3] == legend.colour)
                .count();
            if pixels < 2000 {
                return Err(format!(
                    "{name}: class {} has {} voxels but only {pixels} pixels of its colour",
                    legend.label, per_class[class]
                ));
            }
        }
    }
    Ok(())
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
        // Flat ground: ground voxels with no map voxel more than 3 cm above them within the
        // mask's footprint (±13 voxels = ±0.135 m), i.e. away from the rocks.
        let (x, y, z) = (col("x")?, col("y")?, col("z")?);
        let cell = |v: f64| (v / 0.135).floor() as i64;
        let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for i in 0..gp.len() {
            buckets.entry((cell(x[i]), cell(y[i]))).or_default().push(i);
        }
        let near_higher = |i: usize, q: usize| {
            (x[q] - x[i]).abs() <= 0.135 && (y[q] - y[i]).abs() <= 0.135 && z[q] > z[i] + 0.03
        };
        let flat = |i: usize| {
            let (cx, cy) = (cell(x[i]), cell(y[i]));
            (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    buckets
                        .get(&(cx + dx, cy + dy))
                        .is_none_or(|b| b.iter().all(|&q| !near_higher(i, q)))
                })
            })
        };
        let mut ground_gp: Vec<f64> = (0..gp.len())
            .filter(|&i| ground[i] > 0.5 && flat(i))
            .map(|i| gp[i])
            .collect();
        if ground_gp.len() < 100 {
            return Err(format!("only {} flat ground voxels", ground_gp.len()));
        }
        ground_gp.sort_by(f64::total_cmp);
        let median = ground_gp[ground_gp.len() / 2];
        if median.is_nan() || median >= 0.2 {
            return Err(format!(
                "median G_P of {} flat ground voxels is {median:.3} (must be < 0.2)",
                ground_gp.len()
            ));
        }
        let rocks_graspable = (0..gp.len())
            .filter(|&i| gp[i] >= 0.8 && ground[i] < 0.5)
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
