//! What a new user meets following the README (issue 32), end to end through the `gtd` binary:
//! the rig flow as written, `simulate`'s output formats and folders, gripper names in any case,
//! messages that name the right thing, the viewer's target list in the input frame, report.json
//! saying whether the run was tiled.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-newuser-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The README's "Using it" lines: `gtd simulate … --rig scar-e -o frames/`, then
/// `gtd detect --depth frames/` (the rig file is the one simulate wrote beside the images).
#[test]
fn the_readme_rig_flow_runs_as_written() {
    let d = temp("rig");
    let frames = format!("{}/", d.join("frames").display());
    ok(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--rig",
        "SCAR-E",
        "--pose",
        "0,0,0.35,0,0,0",
        "-o",
        &frames,
    ]);
    let (a, b) = (d.join("a"), d.join("b"));
    ok(&["detect", "--depth", &frames, "-q", "-o", s(&a)]);
    let rig = format!("{frames}rig.toml");
    ok(&[
        "detect",
        "--rig",
        &rig,
        "--depth",
        &frames,
        "-q",
        "-o",
        s(&b),
    ]);
    assert_eq!(
        json(&a.join("report.json"))["pivots"],
        json(&b.join("report.json"))["pivots"]
    );
    assert!(json(&a.join("report.json"))["pivots"].as_u64().unwrap() > 100);

    // A folder without rig.toml: the message names the file it looked for.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = gtd(&["detect", "--depth", s(&empty), "-q", "-o", s(&d.join("c"))]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("rig.toml"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("<CLOUD"), "{}", stderr(&o));
    // --rig alone is a usage error that asks for --depth.
    let o = gtd(&["detect", "--rig", &rig, "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--depth"), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn simulate_writes_the_format_its_extension_names() {
    let d = temp("formats");
    let sample = |out: &str| {
        gtd(&[
            "simulate",
            "--scene",
            "slopes",
            "--density",
            "500",
            "-o",
            out,
        ])
    };
    let (pcd, ply, upper) = (d.join("c.pcd"), d.join("c.ply"), d.join("C.PLY"));
    for path in [&pcd, &ply, &upper] {
        assert!(sample(s(path)).status.success());
    }
    assert!(std::fs::read(&ply).unwrap().starts_with(b"ply\n"));
    assert!(std::fs::read(&upper).unwrap().starts_with(b"ply\n"));
    assert!(std::fs::read(&pcd).unwrap().starts_with(b"# .PCD"));
    // The same points either way, and `detect` reads both.
    let a = gtd_io::read_cloud_file(&pcd).unwrap().points;
    let b = gtd_io::read_cloud_file(&ply).unwrap().points;
    assert_eq!(a, b);
    ok(&["detect", s(&ply), "-q", "-o", s(&d.join("out"))]);

    // Any other extension is refused, and nothing is written.
    let txt = d.join("c.txt");
    let o = sample(s(&txt));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(".pcd or .ply"), "{}", stderr(&o));
    assert!(!txt.exists());

    // A trailing slash means a folder: DIR/cloud.pcd.
    let folder = d.join("frames2");
    let o = sample(&format!("{}/", folder.display()));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(folder.is_dir());
    assert!(folder.join("cloud.pcd").is_file());
    assert!(String::from_utf8_lossy(&o.stdout).contains("cloud.pcd"));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn gripper_names_ignore_case() {
    let d = temp("gripper");
    let cloud = d.join("c.pcd");
    ok(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--density",
        "3000",
        "-o",
        s(&cloud),
    ]);
    let out = d.join("out");
    ok(&[
        "detect",
        s(&cloud),
        "--gripper",
        "SCAR-E",
        "-q",
        "-o",
        s(&out),
    ]);
    assert_eq!(
        json(&out.join("report.json"))["config"]["gripper"]["preset"],
        "scar-e"
    );
    // In a config file too (the per-gripper defaults are keyed by the canonical name).
    let config = d.join("hubrobo.toml");
    std::fs::write(&config, "[gripper]\npreset = \"HubRobo\"\n").unwrap();
    let from_file = d.join("from-file");
    ok(&[
        "detect",
        s(&cloud),
        "--config",
        s(&config),
        "-q",
        "-o",
        s(&from_file),
    ]);
    assert_eq!(
        json(&from_file.join("report.json"))["config"]["gripper"]["preset"],
        "hubrobo"
    );
    let mask = |name: &str| -> Value {
        let o = ok(&[
            "mask",
            "--gripper",
            name,
            "--voxel-size",
            "0.005",
            "--format",
            "json",
        ]);
        serde_json::from_slice(&o.stdout).unwrap()
    };
    assert_eq!(mask("HubRobo"), mask("hubrobo"));
    assert_eq!(mask("HubRobo")["gripper"], "hubrobo");
    let o = gtd(&["mask", "--gripper", "octopus", "--voxel-size", "0.01"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("scar-e, hubrobo, limbero"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn messages_name_the_right_thing() {
    let d = temp("messages");
    let cloud = d.join("c.pcd");
    ok(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--density",
        "3000",
        "-o",
        s(&cloud),
    ]);
    let maps = d.join("maps");
    let o = ok(&["detect", s(&cloud), "-o", s(&maps)]);
    let summary = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        !summary.contains(" 1 targets") && !summary.contains("[1 voxels]"),
        "{summary}"
    );

    // `render` / `view` of a missing folder: named once, and not created.
    for cmd in ["render", "view"] {
        let missing = format!("{}/", d.join("nothere").display());
        let o = gtd(&[cmd, &missing]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.matches("nothere").count(), 1, "{e}");
        assert!(e.contains("no such map folder"), "{e}");
        assert!(!d.join("nothere").exists(), "{cmd} created the folder");
    }
    // `render FILE`: its input is a map folder, not "the output folder".
    let o = gtd(&["render", s(&cloud)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("a file, not a map folder"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("output folder"), "{}", stderr(&o));
    // A map folder missing a file: the file named once.
    std::fs::remove_file(maps.join("report.json")).unwrap();
    let o = gtd(&["render", s(&maps)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).matches("report.json").count(),
        1,
        "{}",
        stderr(&o)
    );

    // `eval --map DIR` asks for the map file in it.
    let labels = d.join("labels.csv");
    std::fs::write(&labels, "x,y,z,label\n0.1,0.1,0,1\n").unwrap();
    let o = gtd(&["eval", "--map", s(&maps), "--labels", s(&labels)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--map takes the map file"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("graspability_map.ply"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("image or config"), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).ok();
}

/// The JSON the viewer embeds (`<script type="application/json" id="gtd-meta">`).
fn viewer_meta(html: &str) -> Value {
    let open = "id=\"gtd-meta\">";
    let start = html.find(open).unwrap() + open.len();
    let len = html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..start + len]).unwrap()
}

#[test]
fn the_viewer_lists_targets_in_the_input_frame_and_reports_say_untiled() {
    let d = temp("viewer");
    let cloud = d.join("c.pcd");
    ok(&[
        "simulate",
        "--scene",
        "rocks:3",
        "--density",
        "6000",
        "-o",
        s(&cloud),
    ]);
    let out = d.join("out");
    ok(&["detect", s(&cloud), "--html", "-q", "-o", s(&out)]);
    let meta = viewer_meta(&std::fs::read_to_string(out.join("view.html")).unwrap());
    assert_eq!(meta["inputFrame"], true);
    let listed = meta["targets"].as_array().unwrap();
    let csv = std::fs::read_to_string(out.join("targets.csv")).unwrap();
    assert!(!listed.is_empty());
    assert_eq!(listed.len(), csv.lines().count() - 1);
    for (t, row) in listed.iter().zip(csv.lines().skip(1)) {
        let cols: Vec<f64> = row.split(',').map(|c| c.parse().unwrap()).collect();
        // targets.csv: rank, score, members, centroid xyz, best xyz (input frame), …
        for k in 0..3 {
            let v = t["input"][k].as_f64().unwrap();
            assert!((v - cols[6 + k]).abs() < 1e-5, "{t} vs {row}");
        }
    }
    // The terrain-frame position is still there for `?frame=terrain`, and differs.
    let gap: f64 = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(k, axis)| {
            (listed[0][*axis].as_f64().unwrap() - listed[0]["input"][k].as_f64().unwrap()).powi(2)
        })
        .sum();
    assert!(gap.sqrt() > 1e-3, "{}", listed[0]);
    assert!(json(&out.join("report.json"))["tiling"].is_null());
    std::fs::remove_dir_all(&d).ok();
}
