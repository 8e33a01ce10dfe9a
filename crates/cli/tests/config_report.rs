//! `gtd config` prints every key with a comment and loads back as the config it printed;
//! report.json's `resolved` holds the values the run used for the keys `config` leaves unset
//! (issue 32), end to end through the `gtd` binary.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gtd_pipeline::{Config, Method, CONFIG_KEYS};
use serde_json::Value;

fn gtd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gtd"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> Output {
    let o = gtd(args);
    assert!(
        o.status.success(),
        "gtd {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-configrep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// A small built-in cloud: the `rocks:3` scene at 3000 points per m².
fn cloud(d: &Path) -> PathBuf {
    let cloud = d.join("rocks.pcd");
    ok(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--density",
        "3000",
        "-o",
        s(&cloud),
    ]);
    cloud
}

/// The key paths a `gtd config` text shows, set (`key = …` under `[table]`) or unset
/// (`# key = …` under `[table]` or `# [table]`).
fn printed_paths(text: &str) -> BTreeSet<String> {
    let mut section = String::new();
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let line = line.strip_prefix("# ").unwrap_or(line).trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_string();
        } else if let Some((key, _)) = line.split_once(" = ") {
            if key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                out.insert(if section.is_empty() {
                    key.to_string()
                } else {
                    format!("{section}.{key}")
                });
            }
        }
    }
    out
}

#[test]
fn gtd_config_prints_every_key_commented_and_detect_loads_it_back() {
    let d = temp("config");
    let cloud = cloud(&d);
    let every: BTreeSet<String> = CONFIG_KEYS.iter().map(|(p, _)| p.to_string()).collect();
    // The keys the issue found missing are among them.
    for key in [
        "ground.clearance",
        "ground.cell",
        "curvature.radius",
        "curvature.peak_distance",
        "curvature.cluster_tolerance",
        "preprocess.interp_max_edge",
        "preprocess.interp_max_gap",
        "preprocess.interp_spacing",
        "gripper.params.grasp_height",
    ] {
        assert!(every.contains(key), "{key}");
    }
    let cases: [(&[&str], Config); 3] = [
        (&[], Config::default()),
        (
            &["--preset", "scenario2"],
            gtd_pipeline::preset("scenario2").unwrap(),
        ),
        (
            &[
                "--preset",
                "scenario3-realtime",
                "--gripper",
                "LIMBERO",
                "--method",
                "thesis",
            ],
            {
                let mut c = gtd_pipeline::preset("scenario3-realtime").unwrap();
                c.select_gripper("limbero", |_| false);
                c.method = Method::Thesis;
                c
            },
        ),
    ];
    for (i, (args, expected)) in cases.into_iter().enumerate() {
        let mut argv = vec!["config"];
        argv.extend_from_slice(args);
        let text = String::from_utf8(ok(&argv).stdout).unwrap();
        assert_eq!(printed_paths(&text), every, "{args:?}:\n{text}");
        // Every key line has its comment: the line above, or beside an unset table's key.
        let lines: Vec<&str> = text.lines().collect();
        for (n, line) in lines.iter().enumerate() {
            let bare = line.strip_prefix("# ").unwrap_or(line);
            let Some((key, rest)) = bare.split_once(" = ") else {
                continue;
            };
            if key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                let documented = CONFIG_KEYS.iter().any(|(_, doc)| {
                    (n > 0 && lines[n - 1] == format!("# {doc}"))
                        || rest.ends_with(&format!("  # {doc}"))
                });
                assert!(documented, "{line}:\n{text}");
            }
        }
        // The loader of `gtd detect --config` reads it back as the printed config ...
        assert_eq!(Config::from_toml(&text).unwrap(), expected, "{args:?}");
        // ... and a run with it has it as its effective config.
        if i == 2 {
            continue; // LIMBERO at 2 mm on a 3 m scene: a large grid, for no further check
        }
        let file = d.join(format!("c{i}.toml"));
        std::fs::write(&file, &text).unwrap();
        let out = d.join(format!("out{i}"));
        ok(&[
            "detect",
            s(&cloud),
            "--config",
            s(&file),
            "-q",
            "-o",
            s(&out),
        ]);
        let effective: Config = serde_json::from_value(report(&out)["config"].clone()).unwrap();
        assert_eq!(effective, expected, "{args:?}");
    }
    let o = gtd(&["config", "--gripper", "octopus"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--gripper") && err.contains("octopus"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// `over` laid onto `base` key by key; `null`s of `base` stay out (TOML has none).
fn lay(base: &Value, over: &Value) -> Value {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            let mut out = serde_json::Map::new();
            for (k, v) in b {
                let merged = match o.get(k) {
                    Some(ov) => lay(v, ov),
                    None => v.clone(),
                };
                if !merged.is_null() {
                    out.insert(k.clone(), merged);
                }
            }
            for (k, v) in o {
                if !b.contains_key(k) {
                    out.insert(k.clone(), v.clone());
                }
            }
            Value::Object(out)
        }
        (_, o) => o.clone(),
    }
}

#[test]
fn report_json_resolves_what_the_config_leaves_unset() {
    let d = temp("resolved");
    let cloud = cloud(&d);
    let scar_e = serde_json::to_value(gtd_mask::GripperParams::scar_e()).unwrap();

    // Method gtd, the default preset: every derived value, and `config` keeps its nulls.
    let out = d.join("gtd");
    ok(&["detect", s(&cloud), "-q", "-o", s(&out)]);
    let r = report(&out);
    let (config, resolved) = (&r["config"], &r["resolved"]);
    for key in ["clearance", "cell"] {
        assert!(config["ground"][key].is_null(), "{config}");
    }
    assert!(config["curvature"]["radius"].is_null());
    assert_eq!(resolved["ground"]["clearance"], 0.03, "H_c / 3 of SCAR-E");
    assert_eq!(resolved["ground"]["cell"], 0.04, "4 voxels");
    assert_eq!(resolved["ground"]["clearance"], r["ground"]["clearance"]);
    assert_eq!(resolved["curvature"]["radius"], 0.09);
    assert_eq!(resolved["curvature"]["peak_distance"], 1.5 * 0.01);
    assert_eq!(resolved["curvature"]["cluster_tolerance"], 0.071, "Ø_P");
    assert_eq!(resolved["gripper"]["params"], scar_e);
    assert!(resolved.get("preprocess").is_none(), "no interpolation ran");
    // `config` is still a loadable config.
    let c: Config = serde_json::from_value(config.clone()).unwrap();
    assert_eq!(c, Config::default());

    // With interpolation and a clearance given: the interpolation's bounds as they ran, the
    // clearance as given.
    let interp = d.join("interp");
    ok(&[
        "detect",
        s(&cloud),
        "--interpolate",
        "on",
        "--ground-clearance",
        "0.02",
        "-q",
        "-o",
        s(&interp),
    ]);
    let r = report(&interp);
    let resolved = &r["resolved"];
    assert_eq!(
        resolved["preprocess"]["interp_spacing"],
        r["interpolation_spacing"]
    );
    let gap = resolved["preprocess"]["interp_max_gap"].as_f64().unwrap();
    assert!(gap > 0.0 && gap < 0.5, "{gap}");
    assert!(resolved["preprocess"].get("interp_max_edge").is_none());
    assert_eq!(resolved["ground"]["clearance"], 0.02);
    assert_eq!(
        r["config_sources"]["ground.clearance"],
        "flag --ground-clearance"
    );
    // `resolved` laid over `config` is a config with those values explicit, and running it
    // gives the same maps and targets: these are the values the run used.
    let explicit = lay(&r["config"], resolved);
    let text = toml::to_string(&explicit).unwrap();
    let c = Config::from_toml(&text).unwrap();
    assert_eq!(c.ground.clearance, Some(0.02));
    assert_eq!(c.curvature.radius, Some(0.09));
    assert_eq!(c.gripper.params, Some(gtd_mask::GripperParams::scar_e()));
    assert_eq!(c.preprocess.interp_max_gap, Some(gap));
    let file = d.join("explicit.toml");
    std::fs::write(&file, &text).unwrap();
    let again = d.join("again");
    ok(&[
        "detect",
        s(&cloud),
        "--config",
        s(&file),
        "-q",
        "-o",
        s(&again),
    ]);
    for f in [
        "graspability_map.ply",
        "curvature_map.ply",
        "targets.csv",
        "graspable_points.csv",
    ] {
        assert_eq!(
            std::fs::read(interp.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
    assert_eq!(report(&again)["resolved"], r["resolved"]);

    // Method thesis: no ground surface; the thesis's curvature radius.
    let thesis = d.join("thesis");
    ok(&[
        "detect",
        s(&cloud),
        "--method",
        "thesis",
        "-q",
        "-o",
        s(&thesis),
    ]);
    let resolved = &report(&thesis)["resolved"];
    assert!(resolved.get("ground").is_none(), "{resolved}");
    assert_eq!(resolved["curvature"]["radius"], 0.09);
    std::fs::remove_dir_all(&d).ok();
}
