//! `gtd detect --tile` (docs/METHOD.md "Tiles"): one stitched map and target list whose
//! bytes do not depend on the tile size (every tiling equals the untiled run in the map's
//! context), and `--max-memory` refusing a tile that cannot fit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gtd_test_support::SplitMix64;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-tiles-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 4 m × 3 m field at ~2 cm with 24 domes, as ASCII PCD.
fn field_pcd(path: &Path) {
    let mut rng = SplitMix64::new(5);
    let domes: Vec<(f64, f64, f64)> = (0..24)
        .map(|_| {
            (
                rng.range(0.2, 3.8),
                rng.range(0.2, 2.8),
                rng.range(0.08, 0.2),
            )
        })
        .collect();
    let mut body = String::new();
    let mut n = 0;
    for i in 0..200 {
        for j in 0..150 {
            let x = (f64::from(i) + rng.uniform()) * 0.02;
            let y = (f64::from(j) + rng.uniform()) * 0.02;
            let top = domes
                .iter()
                .map(|&(cx, cy, r)| {
                    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
                        .max(0.0)
                        .sqrt()
                })
                .fold(0.0, f64::max);
            let z = 0.02 * x + top + 0.001 * rng.uniform();
            body.push_str(&format!("{x:.5} {y:.5} {z:.5}\n"));
            n += 1;
        }
    }
    let header = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n"
    );
    std::fs::write(path, header + &body).unwrap();
}

fn gtd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gtd"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn tiled_outputs_do_not_depend_on_the_tile_size() {
    let d = dir("sizes");
    let cloud = d.join("field.pcd");
    field_pcd(&cloud);
    let config = d.join("tiles.toml");
    std::fs::write(
        &config,
        "preset = \"scenario4-prescan\"\n[grid]\nvoxel_size = 0.02\n[ground]\nwindow = 0.2\n",
    )
    .unwrap();
    let run = |tile: &str, out: &str| {
        let out = d.join(out);
        let o = gtd(&[
            "detect",
            cloud.to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
            "--tile",
            tile,
            "--halo",
            "auto",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let small = run("1.5", "small");
    let large = run("6", "large");
    for file in [
        "targets.csv",
        "targets.json",
        "graspability_map.ply",
        "graspable_points.csv",
    ] {
        let a = std::fs::read(small.join(file)).unwrap();
        let b = std::fs::read(large.join(file)).unwrap();
        assert!(a == b, "{file} differs between tiles of 1.5 m and 6 m");
    }
    let targets = std::fs::read_to_string(small.join("targets.csv")).unwrap();
    assert!(targets.lines().count() > 3, "{targets}");
    let report = std::fs::read_to_string(small.join("report.json")).unwrap();
    assert!(report.contains("local ground surface"));
    // report.json records how the run was tiled (the tile rounded to whole 0.02 m voxels).
    let tiling = |out: &Path| -> serde_json::Value {
        let text = std::fs::read_to_string(out.join("report.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["tiling"].clone()
    };
    let (t_small, t_large) = (tiling(&small), tiling(&large));
    assert_eq!(t_small["tile_voxels"], 75, "{t_small}");
    assert!(
        (t_small["tile"].as_f64().unwrap() - 1.5).abs() < 1e-9,
        "{t_small}"
    );
    assert_eq!(t_small["halo_auto"], true);
    assert!(t_small["halo_voxels"].as_i64().unwrap() > 0, "{t_small}");
    assert_eq!(t_small["halo"], t_large["halo"]);
    assert!(
        t_small["tiles"].as_u64().unwrap() > t_large["tiles"].as_u64().unwrap(),
        "{t_small} {t_large}"
    );

    // A tile that cannot fit is refused before any output is written.
    let refused = d.join("refused");
    let o = gtd(&[
        "detect",
        cloud.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--tile",
        "1.5",
        "--max-memory",
        "64K",
        "-q",
        "-o",
        refused.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--max-memory"));
    assert!(!refused.join("targets.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `gtd detect X.copc.laz --tile` reads the COPC file by its octree; its outputs are those of
/// the spilled tiled run over the same points in the same order (here as f64 binary PCD).
#[test]
fn a_copc_input_read_by_its_octree_gives_the_outputs_of_the_same_points_spilled() {
    let d = dir("copc");
    let mut rng = SplitMix64::new(9);
    let domes: Vec<(f64, f64, f64)> = (0..10)
        .map(|_| {
            (
                rng.range(0.2, 2.8),
                rng.range(0.2, 1.8),
                rng.range(0.08, 0.2),
            )
        })
        .collect();
    let mut points = Vec::new();
    for i in 0..150 {
        for j in 0..100 {
            let x = (f64::from(i) + rng.uniform()) * 0.02;
            let y = (f64::from(j) + rng.uniform()) * 0.02;
            let top = domes
                .iter()
                .map(|&(cx, cy, r)| {
                    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
                        .max(0.0)
                        .sqrt()
                })
                .fold(0.0, f64::max);
            points.push([x, y, 0.05 * x + top + 0.001 * rng.uniform()]);
        }
    }
    let written = gtd_test_support::copc::write_copc(&points, 1e-4, 1000, true).unwrap();
    let copc = d.join("field.copc.laz");
    std::fs::write(&copc, &written.bytes).unwrap();
    let same: Vec<glam::DVec3> = written
        .points
        .iter()
        .map(|p| glam::DVec3::from_array(*p))
        .collect();
    let pcd = d.join("same.pcd");
    let mut bytes = Vec::new();
    gtd_io::write_pcd_with(&mut bytes, &same, &[], gtd_io::PcdFormat::Binary, true).unwrap();
    std::fs::write(&pcd, bytes).unwrap();
    let config = d.join("tiles.toml");
    std::fs::write(
        &config,
        "preset = \"scenario4-prescan\"\n[grid]\nvoxel_size = 0.02\n[ground]\nwindow = 0.2\n",
    )
    .unwrap();
    let run = |input: &Path, out: &str| {
        let out = d.join(out);
        let o = gtd(&[
            "detect",
            input.to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
            "--tile",
            "1",
            "-q",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let a = run(&copc, "copc");
    let b = run(&pcd, "pcd");
    for file in [
        "targets.csv",
        "targets.json",
        "graspability_map.ply",
        "graspable_points.csv",
    ] {
        let x = std::fs::read(a.join(file)).unwrap();
        let y = std::fs::read(b.join(file)).unwrap();
        assert!(
            x == y,
            "{file} differs between the COPC and the PCD tiled run"
        );
    }
    let targets = std::fs::read_to_string(a.join("targets.csv")).unwrap();
    assert!(targets.lines().count() > 2, "{targets}");
    let _ = std::fs::remove_dir_all(&d);
}
