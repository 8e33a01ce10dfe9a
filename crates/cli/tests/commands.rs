//! The `gtd` subcommands end to end: mask, presets, config, eval, simulate → detect --rig,
//! render and view.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn gtd(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_gtd"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "gtd {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-cmd-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn mask_json_for_the_three_presets() {
    // (gripper, voxel size, side, height, solid) — SCAR-E at 1 cm as in docs/METHOD.md (half 13, H 9);
    // solid = sum of the per-layer counts derived in crates/mask/tests/counts.rs.
    let scar_e_layers = [49, 729, 729, 729, 700, 680, 660, 660, 648];
    let v = json(&gtd(&[
        "mask",
        "--gripper",
        "scar-e",
        "--voxel-size",
        "0.01",
        "--h-add",
        "1",
        "--format",
        "json",
    ]));
    assert_eq!(v["side"], 27);
    assert_eq!(v["height"], 9);
    assert_eq!(v["h_add"], 1);
    let layers: Vec<u64> = v["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(layers, scar_e_layers);
    assert_eq!(v["solid"], scar_e_layers.iter().sum::<u64>());
    for (gripper, size) in [("hubrobo", "0.002"), ("limbero", "0.005")] {
        let v = json(&gtd(&[
            "mask",
            "--gripper",
            gripper,
            "--voxel-size",
            size,
            "--format",
            "json",
        ]));
        let layers = v["layers"].as_array().unwrap();
        assert_eq!(layers.len() as u64, v["height"].as_u64().unwrap());
        assert_eq!(
            layers.iter().map(|x| x.as_u64().unwrap()).sum::<u64>(),
            v["solid"].as_u64().unwrap()
        );
        assert_eq!(v["side"].as_u64().unwrap() % 2, 1);
    }
    let csv = String::from_utf8(gtd(&["mask", "--format", "csv"]).stdout).unwrap();
    assert_eq!(
        csv.lines()
            .filter(|l| !l.starts_with('#') && !l.is_empty() && *l != "x,y,d")
            .count(),
        5584
    );
    let text = String::from_utf8(gtd(&["mask"]).stdout).unwrap();
    assert!(text.contains("side 27") && text.contains("d = 0"), "{text}");
}

#[test]
fn presets_and_config() {
    let out = String::from_utf8(gtd(&["presets"]).stdout).unwrap();
    for name in gtd_pipeline::PRESET_NAMES {
        assert!(out.contains(name), "{out}");
    }
    let toml = String::from_utf8(gtd(&["config", "--preset", "scenario2"]).stdout).unwrap();
    let c = gtd_pipeline::Config::from_toml(&toml).unwrap();
    assert_eq!(c, gtd_pipeline::preset("scenario2").unwrap());
}

#[test]
fn eval_of_a_score_table_as_json() {
    let dir = temp("eval");
    let table = dir.join("t.csv");
    std::fs::write(
        &table,
        "id,ok,score\n1,1,0.9\n2,0,0.3\n3,1,\n4,0,0.85\n5,1,0.7\n",
    )
    .unwrap();
    let v = json(&gtd(&[
        "eval",
        "--scores",
        table.to_str().unwrap(),
        "--label-column",
        "ok",
        "--score-column",
        "score",
        "--cutoff",
        "0.8",
        "--format",
        "json",
    ]));
    assert_eq!(v["not_visible"], 1);
    assert_eq!(v["roc"].as_array().unwrap().len(), 10);
    let at = &v["at_cutoff"];
    assert_eq!(
        (
            at["tp"].as_u64(),
            at["fp"].as_u64(),
            at["tn"].as_u64(),
            at["fn"].as_u64()
        ),
        (Some(1), Some(1), Some(1), Some(1))
    );
    assert_eq!(at["ppv"], 0.5);
    // AUC: positives {0.9, 0.7} vs negatives {0.3, 0.85}: 3 of 4 pairs ranked right.
    assert!((v["auc"].as_f64().unwrap() - 0.75).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulated_rig_depth_images_feed_detect() {
    let dir = temp("rig");
    let frames = dir.join("frames");
    gtd(&[
        "simulate",
        "--scene",
        "primitives",
        "--rig",
        "scar-e",
        "--pose",
        "0,-0.6,0.3,0,0,0",
        "-o",
        frames.to_str().unwrap(),
    ]);
    for cam in 0..6 {
        assert!(frames.join(format!("cam{cam}.png")).is_file());
    }
    let out = dir.join("out");
    gtd(&[
        "detect",
        "--rig",
        frames.join("rig.toml").to_str().unwrap(),
        "--depth",
        frames.to_str().unwrap(),
        "--preset",
        "scenario4-realtime",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(report["pivots"].as_u64().unwrap() > 1000, "{report}");
    assert!(report["times_ms"]["merge"].as_f64().is_some());
    // Render and view the map directory.
    gtd(&["render", out.to_str().unwrap(), "--size", "400"]);
    gtd(&["view", out.to_str().unwrap()]);
    for f in [
        "graspability_top.png",
        "graspability_oblique.png",
        "curvature_top.png",
        "view.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sampled_cloud_round_trips_through_pcd() {
    let dir = temp("sample");
    let pcd = dir.join("slopes.pcd");
    gtd(&[
        "simulate",
        "--scene",
        "slopes",
        "--density",
        "2000",
        "--noise",
        "0.002",
        "-o",
        pcd.to_str().unwrap(),
    ]);
    let cloud = gtd_io::read_cloud_file(&pcd).unwrap();
    assert!(cloud.points.len() > 15_000, "{}", cloud.points.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gtd_targets_carry_a_pose_in_json_and_csv() {
    let dir = temp("pose");
    let pcd = dir.join("rocks.pcd");
    gtd(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--density",
        "6000",
        "--noise",
        "0.001",
        "-o",
        pcd.to_str().unwrap(),
    ]);
    for method in ["gtd", "thesis"] {
        let out = dir.join(method);
        gtd(&[
            "detect",
            pcd.to_str().unwrap(),
            "--preset",
            "scenario4-prescan",
            "--method",
            method,
            "-q",
            "-o",
            out.to_str().unwrap(),
        ]);
        let t: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("targets.json")).unwrap())
                .unwrap();
        let targets = t["targets"].as_array().unwrap();
        let csv = std::fs::read_to_string(out.join("targets.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        if method == "thesis" {
            assert!(targets.iter().all(|v| v.get("pose").is_none()));
            assert!(!header.contains("approach_x"), "{header}");
            continue;
        }
        assert!(!targets.is_empty(), "no gtd target on rocks:3");
        assert!(header.ends_with("approach_x,approach_y,approach_z,xaxis_x,xaxis_y,xaxis_z,yaxis_x,yaxis_y,yaxis_z,fit_free,fit_wrap,fit_contact"), "{header}");
        for v in targets {
            let a = &v["pose"]["input"]["approach"];
            let (x, y, z) = (
                a["x"].as_f64().unwrap(),
                a["y"].as_f64().unwrap(),
                a["z"].as_f64().unwrap(),
            );
            assert!(((x * x + y * y + z * z).sqrt() - 1.0).abs() < 1e-9, "{v}");
            assert!(z > 0.0, "approach into free space (up): {v}");
            assert!(v["pose"]["fit"]["free"].as_f64().is_some());
        }
        for line in csv.lines().skip(1) {
            assert_eq!(line.split(',').count(), header.split(',').count(), "{line}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
