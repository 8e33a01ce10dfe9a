//! The defects of issue 15 as reproducers, end to end through the `gtd` binary: outputs never
//! overwrite inputs, survey coordinates survive the maps, presets in configs, all-or-nothing
//! commits (failures, kills, concurrency, stale files, old pictures), budgets, FIFOs, messages.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use glam::DVec3;
use serde_json::Value;

fn gtd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gtd"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A bumpy 0.6 m patch, 3600 points at SplitMix-random positions (a regular 1 cm lattice
/// would put every point on a downsampling cell boundary, where the last bit decides).
fn patch(offset: DVec3) -> Vec<DVec3> {
    let mut rng = gtd_test_support::SplitMix64::new(7);
    let mut next = || rng.uniform();
    (0..3600)
        .map(|_| {
            let (x, y) = (0.6 * next(), 0.6 * next());
            offset + DVec3::new(x, y, 0.03 * (x * 9.0).sin() * (y * 7.0).cos())
        })
        .collect()
}

fn write_pcd(path: &Path, points: &[DVec3], f64_xyz: bool) {
    let mut bytes = Vec::new();
    gtd_io::write_pcd_with(&mut bytes, points, &[], gtd_io::PcdFormat::Binary, f64_xyz).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

/// Visible file names of a folder.
fn listing(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect()
}

fn detect_ok(args: &[&str]) {
    let mut all = vec!["detect", "-q"];
    all.extend_from_slice(args);
    let o = gtd(&all);
    assert!(o.status.success(), "{}", stderr(&o));
}

// Defect 1 -----------------------------------------------------------------------------------

#[test]
fn view_and_render_refuse_to_overwrite_their_inputs() {
    let d = temp("view-input");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let maps = d.join("maps");
    detect_ok(&[s(&cloud), "-o", s(&maps)]);
    for name in ["graspability_map.ply", "report.json", "targets.json"] {
        let path = maps.join(name);
        let before = std::fs::read(&path).unwrap();
        let o = gtd(&["view", s(&maps), "-o", s(&path)]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains("overwrite"), "{}", stderr(&o));
        assert_eq!(std::fs::read(&path).unwrap(), before, "{name} changed");
    }
    // The default target is fine.
    let o = gtd(&["view", s(&maps)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(maps.join("view.html").is_file());
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 2 -----------------------------------------------------------------------------------

#[test]
fn survey_coordinates_keep_every_voxel_apart_in_the_map() {
    let d = temp("survey");
    let offset = DVec3::new(5.0e5, 4.0e6, 100.0);
    let cloud = d.join("survey.pcd");
    write_pcd(&cloud, &patch(offset), true);
    let out = d.join("out");
    detect_ok(&[s(&cloud), "-o", s(&out)]);
    let table =
        gtd_io::read_ply(&std::fs::read(out.join("graspability_map.ply")).unwrap()).unwrap();
    let x = table.column("x").unwrap();
    assert_eq!(x.scalar_type(), gtd_io::ScalarType::F64);
    let (y, z) = (table.column("y").unwrap(), table.column("z").unwrap());
    let distinct: BTreeSet<[u64; 3]> = (0..table.len())
        .map(|i| [x, y, z].map(|c| c.get_f64(i).unwrap().to_bits()))
        .collect();
    assert!(table.len() > 300, "{} voxels", table.len());
    assert_eq!(distinct.len(), table.len(), "voxels merged in the map");
    // The same voxels as the unshifted cloud (same orientation rule).
    let plain = d.join("plain.pcd");
    write_pcd(&plain, &patch(DVec3::ZERO), true);
    let out0 = d.join("out0");
    detect_ok(&[s(&plain), "-o", s(&out0), "--up", "0,0,1"]);
    let t0 = gtd_io::read_ply(&std::fs::read(out0.join("graspability_map.ply")).unwrap()).unwrap();
    assert_eq!(t0.len(), table.len());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn float32_input_too_coarse_for_the_voxel_size_is_refused_with_the_figures() {
    let d = temp("survey-f32");
    let cloud = d.join("survey32.pcd");
    write_pcd(&cloud, &patch(DVec3::new(5.0e5, 4.0e6, 100.0)), false);
    let out = d.join("out");
    let o = gtd(&["detect", "-q", s(&cloud), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    for needle in ["survey32.pcd", "float32", "0.25 m", "0.01 m", "4000000"] {
        assert!(e.contains(needle), "lacks {needle}: {e}");
    }
    assert!(!out.exists(), "outputs of a refused run");
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 3 -----------------------------------------------------------------------------------

#[test]
fn a_preset_in_a_config_file_starts_from_that_preset() {
    let d = temp("preset");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let only = d.join("only.toml");
    std::fs::write(&only, "preset = \"scenario1\"\n").unwrap();
    let out = d.join("a");
    detect_ok(&[s(&cloud), "--config", s(&only), "-o", s(&out)]);
    let c = &report(&out)["config"];
    assert_eq!(c["preset"], "scenario1");
    assert_eq!(c["grid"]["voxel_size"], 0.005);
    assert_eq!(c["gripper"]["h_add"], 5);
    assert_eq!(c["preprocess"]["interpolate"], true);
    assert_eq!(report(&out)["grid"]["voxel_size"], 0.005);

    // --preset with --config: the preset, then the file's keys.
    let any = d.join("any.toml");
    std::fs::write(&any, "[matching]\ntsv = 90\n").unwrap();
    let out = d.join("b");
    detect_ok(&[
        s(&cloud),
        "--preset",
        "scenario1",
        "--config",
        s(&any),
        "-o",
        s(&out),
    ]);
    let c = &report(&out)["config"];
    assert_eq!(c["preset"], "scenario1");
    assert_eq!(c["grid"]["voxel_size"], 0.005);
    assert_eq!(c["matching"]["tsv"], 90);
    assert_eq!(c["gripper"]["h_add"], 5);

    // Two different presets are a conflict, not a silent choice.
    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "--preset",
        "scenario2",
        "--config",
        s(&only),
        "-o",
        s(&d.join("c")),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("scenario1") && stderr(&o).contains("scenario2"));
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 4 -----------------------------------------------------------------------------------

#[test]
fn a_bad_png_size_writes_nothing() {
    let d = temp("png0");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let out = d.join("out");
    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "-o",
        s(&out),
        "--png",
        "--png-size",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("png-size"), "{}", stderr(&o));
    assert!(!out.exists(), "files left by a refused run");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_folder_holds_exactly_the_current_runs_outputs() {
    let d = temp("exact");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let out = d.join("out");
    detect_ok(&[
        s(&cloud),
        "-o",
        s(&out),
        "--png",
        "--png-size",
        "256",
        "--html",
    ]);
    let with_png = listing(&out);
    assert!(with_png.contains("graspability_top.png") && with_png.contains("view.html"));
    // Leftovers of killed runs of old and new versions, and an unrelated user file.
    for stale in [
        ".report.json.tmp-99999",
        ".graspability_map.ply.gtd-tmp-4242",
    ] {
        std::fs::write(out.join(stale), b"half").unwrap();
    }
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    detect_ok(&[s(&cloud), "-o", s(&out)]);
    let names = listing(&out);
    for gone in ["graspability_top.png", "curvature_top.png", "view.html"] {
        assert!(!names.contains(gone), "{gone} of the earlier run survived");
    }
    assert!(names.contains("notes.txt"), "a user's file was removed");
    assert!(names.contains("graspability_map.ply"));
    let hidden: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert_eq!(hidden, [".gtd-manifest"], "stale files left: {hidden:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_second_run_into_a_locked_folder_is_refused() {
    let d = temp("locked");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let out = d.join("out");
    detect_ok(&[s(&cloud), "-o", s(&out)]);
    let before = std::fs::read(out.join("graspability_map.ply")).unwrap();
    let held = gtd_report::OutputDir::lock(&out).unwrap();
    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "-o",
        s(&out),
        "--threshold",
        "0.5",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("another gtd run") && e.contains("pid"), "{e}");
    assert_eq!(
        std::fs::read(out.join("graspability_map.ply")).unwrap(),
        before
    );
    drop(held);
    detect_ok(&[s(&cloud), "-o", s(&out), "--threshold", "0.5"]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// The files of a complete set, without report.json's wall times.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    listing(dir)
        .into_iter()
        .map(|n| {
            let bytes = if n == "report.json" {
                let mut v: Value =
                    serde_json::from_slice(&std::fs::read(dir.join(&n)).unwrap()).unwrap();
                v["times_ms"] = Value::Null;
                serde_json::to_vec(&v).unwrap()
            } else {
                std::fs::read(dir.join(&n)).unwrap()
            };
            (n, bytes)
        })
        .collect()
}

/// Kills a detection at spread-out points of its run, over and over: afterwards (once the
/// next command has locked the folder) it holds the complete old set or the complete new one.
#[test]
fn a_run_killed_at_any_point_leaves_the_old_or_the_new_set() {
    let d = temp("kill");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let args_a = ["--threshold", "0.8", "--png", "--png-size", "256"];
    let args_b = ["--threshold", "0.5", "--html"];
    let reference = |name: &str, extra: &[&str]| {
        let dir = d.join(name);
        let mut a = vec![s(&cloud), "-o", s(&dir)];
        a.extend_from_slice(extra);
        detect_ok(&a);
        snapshot(&dir)
    };
    let set_a = reference("ref-a", &args_a);
    let set_b = reference("ref-b", &args_b);
    assert_ne!(set_a, set_b);

    // How long a run takes, to spread the kills over it.
    let out = d.join("out");
    let start = std::time::Instant::now();
    detect_ok(&[
        s(&cloud),
        "-o",
        s(&out),
        args_a[0],
        args_a[1],
        args_a[2],
        args_a[3],
        args_a[4],
    ]);
    let run = start.elapsed();
    let mut delays = gtd_test_support::SplitMix64::new(0x5EED);
    let (mut killed, mut finished) = (0, 0);
    for trial in 0..24 {
        let extra: &[&str] = if trial % 2 == 0 { &args_b } else { &args_a };
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_gtd"));
        cmd.args(["detect", "-q", s(&cloud), "-o", s(&out)])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        let mut child = cmd.spawn().unwrap();
        // 0 … 1.2 × the run time.
        let fraction = delays.uniform();
        std::thread::sleep(run.mul_f64(1.2 * fraction));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            killed += 1;
        } else {
            finished += 1;
        }
        child.wait().unwrap();
        // The next command on the folder finishes or discards the interrupted commit.
        drop(gtd_report::OutputDir::lock(&out).unwrap());
        let now = snapshot(&out);
        assert!(
            now == set_a || now == set_b,
            "trial {trial}: a mixed folder: {:?}",
            now.keys().collect::<Vec<_>>()
        );
        let hidden: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.') && n != ".gtd-manifest")
            .collect();
        assert!(hidden.is_empty(), "trial {trial}: left {hidden:?}");
    }
    assert!(
        killed > 0 && finished > 0,
        "killed {killed}, finished {finished}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 5 -----------------------------------------------------------------------------------

#[test]
fn the_point_budget_is_checked_from_the_header() {
    let d = temp("budget");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let out = d.join("out");
    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "-o",
        s(&out),
        "--max-points",
        "1000",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("c.pcd") && e.contains("3600") && e.contains("max_points"),
        "{e}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_pixel_budget_of_a_rig_is_checked_before_decoding() {
    let d = temp("pixels");
    let rig = d.join("rig.toml");
    let o = gtd(&["simulate", "--rig", "scar-e", "-o", s(&d)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(rig.is_file());
    let out = d.join("out");
    let o = gtd(&[
        "detect",
        "-q",
        "--rig",
        s(&rig),
        "--depth",
        s(&d),
        "-o",
        s(&out),
        "--max-points",
        "1000",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("depth pixels") && stderr(&o).contains("max_points"));
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 7 -----------------------------------------------------------------------------------

#[test]
fn a_fifo_as_cloud_or_rig_image_is_refused_at_once() {
    let d = temp("fifo");
    let fifo = d.join("cloud.pcd");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let out = d.join("out");
    let o = gtd(&["detect", "-q", s(&fifo), "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("FIFO") && stderr(&o).contains("cloud.pcd"));
    let o = gtd(&["detect", "-q", "/dev/zero", "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("character device"), "{}", stderr(&o));

    // A rig whose first image is a FIFO.
    let o = gtd(&["simulate", "--rig", "scar-e", "-o", s(&d)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rig_text = std::fs::read_to_string(d.join("rig.toml")).unwrap();
    let first = rig_text
        .lines()
        .find_map(|l| l.strip_prefix("image = \""))
        .map(|l| l.trim_end_matches('"').to_string())
        .unwrap_or_else(|| {
            let name = rig_text
                .lines()
                .find_map(|l| l.strip_prefix("name = \""))
                .unwrap()
                .trim_end_matches('"')
                .to_string();
            format!("{name}.png")
        });
    std::fs::remove_file(d.join(&first)).unwrap();
    assert!(Command::new("mkfifo")
        .arg(d.join(&first))
        .status()
        .unwrap()
        .success());
    let o = gtd(&[
        "detect",
        "-q",
        "--rig",
        s(&d.join("rig.toml")),
        "--depth",
        s(&d),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("FIFO") && stderr(&o).contains(&first),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

// Defect 8 -----------------------------------------------------------------------------------

#[test]
fn messages_name_what_is_at_fault() {
    let d = temp("messages");
    let cloud = d.join("c.pcd");
    write_pcd(&cloud, &patch(DVec3::ZERO), false);
    let out = d.join("out");

    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "-o",
        s(&out),
        "--voxel-size",
        "1e-9",
    ]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("grid.voxel_size"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("`gripper`"), "{}", stderr(&o));

    let o = gtd(&[
        "detect",
        "-q",
        s(&cloud),
        "-o",
        s(&out),
        "--interpolate",
        "on",
        "--config",
        s(&{
            let p = d.join("edge.toml");
            std::fs::write(&p, "[preprocess]\ninterp_max_edge = 1e-6\n").unwrap();
            p
        }),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("interp_max_edge"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("cloud is empty"), "{}", stderr(&o));

    // The summary counts the non-finite points the reader dropped.
    let mut pts = patch(DVec3::ZERO);
    pts.extend([DVec3::NAN; 4]);
    let nan_cloud = d.join("nan.pcd");
    write_pcd(&nan_cloud, &pts, false);
    let o = gtd(&["detect", s(&nan_cloud), "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("3604 points (4 non-finite dropped)"),
        "{summary}"
    );
    assert_eq!(report(&out)["points"]["non_finite_dropped"], 4);

    // A config file with a UTF-8 byte order mark.
    let bom = d.join("bom.toml");
    std::fs::write(&bom, "\u{feff}# comment\n[matching]\ntsv = 100\n").unwrap();
    detect_ok(&[s(&cloud), "--config", s(&bom), "-o", s(&out)]);
    assert_eq!(report(&out)["config"]["matching"]["tsv"], 100);

    // An extra value in an ASCII PLY row.
    let ply = d.join("extra.ply");
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 3600\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    );
    for (i, p) in patch(DVec3::ZERO).iter().enumerate() {
        text.push_str(&format!(
            "{} {} {}{}\n",
            p.x,
            p.y,
            p.z,
            if i == 7 { " 1" } else { "" }
        ));
    }
    std::fs::write(&ply, text).unwrap();
    let o = gtd(&["detect", "-q", s(&ply), "-o", s(&d.join("ply-out"))]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("extra.ply") && stderr(&o).contains("row 7"),
        "{}",
        stderr(&o)
    );

    // `render` on a corrupt map names the file.
    let maps = d.join("maps");
    detect_ok(&[s(&cloud), "-o", s(&maps)]);
    std::fs::write(
        maps.join("graspability_map.ply"),
        b"ply\nformat ascii 1.0\nend_",
    )
    .unwrap();
    let o = gtd(&["render", s(&maps)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("graspability_map.ply"),
        "{}",
        stderr(&o)
    );

    // A negative radius is a value error, not an unknown argument.
    let labels = d.join("labels.csv");
    std::fs::write(&labels, "x,y,z,label\n0.1,0.1,0,1\n").unwrap();
    let o = gtd(&[
        "eval",
        "--map",
        s(&out.join("graspability_map.ply")),
        "--labels",
        s(&labels),
        "--radius",
        "-1",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--radius must be a positive length"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}
