//! Hostile and broken input to the `gtd` binary: every case exits 1 (input) or 2 (usage) with
//! one clear message naming the file, field or parameter, no panic, and no output files.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("gtd-bad-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self { dir }
    }
    fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }
    fn out(&self) -> PathBuf {
        self.dir.join("out")
    }
    fn gtd(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_gtd"))
            .args(args)
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap()
    }
    /// Runs `gtd detect <input> -o out -q <extra>` and checks the failure contract.
    fn detect_fails(&self, input: &Path, extra: &[&str], code: i32, needles: &[&str]) {
        let out = self.out();
        let mut args = vec![
            "detect",
            input.to_str().unwrap(),
            "-q",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = self.gtd(&args);
        check_failure(&o, code, needles);
        assert_no_outputs(&out);
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn check_failure(o: &Output, code: i32, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(code),
        "exit status; stderr:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert!(!stderr.contains("stack backtrace"), "backtrace: {stderr}");
    assert!(!stderr.trim().is_empty(), "no message");
    for n in needles {
        assert!(
            stderr.to_lowercase().contains(&n.to_lowercase()),
            "message lacks `{n}`:\n{stderr}"
        );
    }
}

fn assert_no_outputs(out: &Path) {
    if let Ok(entries) = std::fs::read_dir(out) {
        let names: Vec<_> = entries.map(|e| e.unwrap().file_name()).collect();
        assert!(names.is_empty(), "partial outputs left behind: {names:?}");
    }
}

fn ascii_pcd(points: &[[f32; 3]]) -> Vec<u8> {
    let mut s = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n",
        n = points.len()
    );
    for p in points {
        s.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    s.into_bytes()
}

fn binary_header(n: u64, data: &str) -> String {
    format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
}

/// A small bumpy patch that the detector accepts.
fn good_cloud() -> Vec<[f32; 3]> {
    let mut v = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            let (x, y) = (i as f32 * 0.01, j as f32 * 0.01);
            v.push([x, y, 0.02 * (x * 9.0).sin() * (y * 7.0).cos()]);
        }
    }
    v
}

#[test]
fn truncated_header() {
    let c = Case::new("trunc-header");
    let f = c.file(
        "a.pcd",
        b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n",
    );
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
}

#[test]
fn truncated_data() {
    let c = Case::new("trunc-data");
    let mut bytes = binary_header(100, "binary").into_bytes();
    bytes.extend(std::iter::repeat_n(0u8, 12 * 50));
    let f = c.file("a.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
}

#[test]
fn points_disagree_with_width_height() {
    let c = Case::new("points-mismatch");
    let text = String::from_utf8(ascii_pcd(&good_cloud()))
        .unwrap()
        .replace("POINTS 3600", "POINTS 3500");
    let f = c.file("a.pcd", text.as_bytes());
    c.detect_fails(&f, &[], 1, &["a.pcd", "POINTS"]);
}

#[test]
fn four_billion_points_in_a_small_file() {
    let c = Case::new("huge-count");
    let mut bytes = binary_header(4_000_000_000, "binary").into_bytes();
    bytes.extend([0u8; 120]);
    let f = c.file("a.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
    let mut bytes = binary_header(4_000_000_000, "binary_compressed").into_bytes();
    bytes.extend(8u32.to_le_bytes());
    bytes.extend(u32::MAX.to_le_bytes());
    bytes.extend([0u8; 8]);
    let f = c.file("b.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["b.pcd"]);
}

#[test]
fn unknown_data_kind() {
    let c = Case::new("data-kind");
    let text = String::from_utf8(ascii_pcd(&good_cloud()))
        .unwrap()
        .replace("DATA ascii", "DATA zipped");
    let f = c.file("a.pcd", text.as_bytes());
    c.detect_fails(&f, &[], 1, &["a.pcd", "DATA"]);
}

#[test]
fn unsupported_type_size() {
    let c = Case::new("type-size");
    let text = String::from_utf8(ascii_pcd(&good_cloud()))
        .unwrap()
        .replace("SIZE 4 4 4", "SIZE 4 4 2");
    let f = c.file("a.pcd", text.as_bytes());
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
    let text = String::from_utf8(ascii_pcd(&good_cloud()))
        .unwrap()
        .replace("SIZE 4 4 4", "SIZE 4 4 3")
        .replace("TYPE F F F", "TYPE F F I");
    let f = c.file("b.pcd", text.as_bytes());
    c.detect_fails(&f, &[], 1, &["b.pcd"]);
}

#[test]
fn missing_xyz_field() {
    let c = Case::new("missing-z");
    let text = String::from_utf8(ascii_pcd(&good_cloud()))
        .unwrap()
        .replace("FIELDS x y z", "FIELDS x y w");
    let f = c.file("a.pcd", text.as_bytes());
    c.detect_fails(&f, &[], 1, &["a.pcd", "z"]);
}

#[test]
fn corrupt_lzf_payload_and_wrong_sizes() {
    let c = Case::new("lzf");
    let n = 10u64;
    // A payload that is not valid LZF (a back-reference before the start of the output).
    let mut bytes = binary_header(n, "binary_compressed").into_bytes();
    let payload = [0xE0u8, 0xFF, 0xFF, 0x01, 0x02, 0x03];
    bytes.extend((payload.len() as u32).to_le_bytes());
    bytes.extend(((n * 12) as u32).to_le_bytes());
    bytes.extend(payload);
    let f = c.file("a.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
    // Uncompressed size disagreeing with POINTS × point size.
    let mut bytes = binary_header(n, "binary_compressed").into_bytes();
    bytes.extend(4u32.to_le_bytes());
    bytes.extend(7u32.to_le_bytes());
    bytes.extend([0u8; 4]);
    let f = c.file("b.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["b.pcd"]);
    // Compressed size larger than the file.
    let mut bytes = binary_header(n, "binary_compressed").into_bytes();
    bytes.extend(1000u32.to_le_bytes());
    bytes.extend(((n * 12) as u32).to_le_bytes());
    bytes.extend([0u8; 4]);
    let f = c.file("c.pcd", &bytes);
    c.detect_fails(&f, &[], 1, &["c.pcd"]);
}

#[test]
fn all_points_nan() {
    let c = Case::new("nan");
    let f = c.file("a.pcd", &ascii_pcd(&[[f32::NAN; 3]; 50]));
    c.detect_fails(&f, &[], 1, &["a.pcd"]);
}

#[test]
fn degenerate_clouds() {
    let c = Case::new("degenerate");
    let f = c.file("single.pcd", &ascii_pcd(&[[1.0, 2.0, 3.0]]));
    c.detect_fails(&f, &[], 1, &["single.pcd"]);
    let line: Vec<[f32; 3]> = (0..100)
        .map(|i| [i as f32 * 0.01, i as f32 * 0.02, 0.5])
        .collect();
    let f = c.file("collinear.pcd", &ascii_pcd(&line));
    c.detect_fails(&f, &[], 1, &["collinear.pcd"]);
    let f = c.file("same.pcd", &ascii_pcd(&[[0.5, 0.5, 0.5]; 100]));
    c.detect_fails(&f, &[], 1, &["same.pcd"]);
}

#[test]
fn kilometre_cloud_at_millimetre_voxels_exceeds_the_cell_budget() {
    let c = Case::new("budget");
    let mut pts = good_cloud();
    pts.push([1000.0, 1000.0, 5.0]);
    pts.push([-0.5, 1000.0, 3.0]);
    let f = c.file("a.pcd", &ascii_pcd(&pts));
    c.detect_fails(
        &f,
        &["--voxel-size", "0.001", "--interpolate", "off"],
        1,
        &["a.pcd", "budget"],
    );
}

#[test]
fn bad_parameters_are_usage_errors() {
    let c = Case::new("params");
    let f = c.file("a.pcd", &ascii_pcd(&good_cloud()));
    c.detect_fails(&f, &["--voxel-size", "0"], 2, &["voxel_size"]);
    c.detect_fails(&f, &["--voxel-size", "-0.01"], 2, &["voxel_size"]);
    c.detect_fails(&f, &["--tsv", "-5"], 2, &["tsv"]);
    c.detect_fails(&f, &["--preset", "scenario9"], 2, &["scenario9"]);
    c.detect_fails(&f, &["--gripper", "octopus"], 2, &["octopus"]);
}

fn gripper_config(opening: f64, closing: f64) -> String {
    format!(
        "[gripper.params]\npalm_diameter = 71\nfinger_joint_diameter = 92\nfinger_length = 40\nspine_length = 41\n\
spine_depth = 5\nopening_angle_deg = {opening}\nclosing_angle_deg = {closing}\nopening_spine_radius = 136\n\
opening_spine_depth = 5\ngrasp_height = 90\n"
    )
}

#[test]
fn bad_gripper_angles_in_a_config_file() {
    let c = Case::new("angles");
    let f = c.file("a.pcd", &ascii_pcd(&good_cloud()));
    let cfg = c.file("open.toml", gripper_config(90.0, 10.0).as_bytes());
    c.detect_fails(
        &f,
        &["--config", cfg.to_str().unwrap()],
        1,
        &["open.toml", "opening"],
    );
    let cfg = c.file("close.toml", gripper_config(60.0, 60.0).as_bytes());
    c.detect_fails(
        &f,
        &["--config", cfg.to_str().unwrap()],
        1,
        &["close.toml", "closing"],
    );
    let cfg = c.file("typo.toml", b"[matching]\ntvs = 100\n");
    c.detect_fails(
        &f,
        &["--config", cfg.to_str().unwrap()],
        1,
        &["typo.toml", "tvs"],
    );
}

#[test]
fn missing_and_unreadable_files() {
    let c = Case::new("missing");
    let missing = c.dir.join("nope.pcd");
    c.detect_fails(&missing, &[], 1, &["nope.pcd"]);
    // A directory where a file is expected cannot be read as a cloud.
    let d = c.dir.join("adir.pcd");
    std::fs::create_dir_all(&d).unwrap();
    c.detect_fails(&d, &[], 1, &["adir.pcd"]);
}

#[test]
fn output_directory_not_writable() {
    let c = Case::new("outdir");
    let f = c.file("a.pcd", &ascii_pcd(&good_cloud()));
    let blocker = c.file("blocker", b"a file, not a directory");
    let out = blocker.join("out");
    let o = c.gtd(&[
        "detect",
        f.to_str().unwrap(),
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    check_failure(&o, 1, &["blocker"]);
}

#[test]
fn output_equal_to_input_is_refused_and_the_input_kept() {
    let c = Case::new("same-path");
    let sub = c.dir.join("maps");
    std::fs::create_dir_all(&sub).unwrap();
    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    let input = sub.join("graspability_map.ply");
    std::fs::write(&input, ply).unwrap();
    let o = c.gtd(&[
        "detect",
        input.to_str().unwrap(),
        "-q",
        "-o",
        sub.to_str().unwrap(),
    ]);
    // Either refused as overwriting the input, or refused as a degenerate cloud: never overwritten.
    assert!(o.status.code() == Some(1) || o.status.code() == Some(2));
    assert_eq!(std::fs::read(&input).unwrap(), ply);
    // With a real cloud the refusal must be about the output path.
    let big = c.dir.join("maps2");
    std::fs::create_dir_all(&big).unwrap();
    let cloud = big.join("report.json");
    std::fs::write(&cloud, ascii_pcd(&good_cloud())).unwrap();
    let o = c.gtd(&[
        "detect",
        cloud.to_str().unwrap(),
        "-q",
        "-o",
        big.to_str().unwrap(),
    ]);
    check_failure(&o, 2, &["overwrite", "report.json"]);
    assert_eq!(std::fs::read(&cloud).unwrap(), ascii_pcd(&good_cloud()));
    let left: Vec<_> = std::fs::read_dir(&big)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "outputs written beside the input: {left:?}");
}

#[test]
fn a_good_cloud_succeeds() {
    let c = Case::new("good");
    let f = c.file("a.pcd", &ascii_pcd(&good_cloud()));
    let out = c.out();
    let o = c.gtd(&[
        "detect",
        f.to_str().unwrap(),
        "-q",
        "-o",
        out.to_str().unwrap(),
        "--export-voxels",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "graspability_map.ply",
        "graspable_points.csv",
        "report.json",
        "voxels.csv",
        "voxels.json",
    ] {
        assert!(out.join(name).is_file(), "{name} missing");
    }
}
