#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Hostile inputs found by testing as an attacker would (issue 15, defects 5–8): point budgets
//! checked from the header, non-regular files, long headers, byte order marks, ASCII PLY rows.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_io::{
    read_cloud, read_cloud_file, read_cloud_with, read_pcd, read_ply, read_ply_cloud,
    read_regular_file, write_pcd, IoError, PcdFormat, ReadLimits,
};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gtd-io-hostile-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn grid_points(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| DVec3::new(i as f64 * 0.01, (i % 7) as f64 * 0.02, 1.0))
        .collect()
}

#[test]
fn a_compressed_pcd_over_the_point_budget_is_refused_from_the_header() {
    let mut file = Vec::new();
    write_pcd(
        &mut file,
        &grid_points(2000),
        &[],
        PcdFormat::BinaryCompressed,
    )
    .unwrap();
    let limits = ReadLimits { max_points: 1000 };
    let err = read_cloud_with(&file, &limits).unwrap_err();
    assert!(
        matches!(
            err,
            IoError::OverBudget {
                declared: 2000,
                limit: 1000,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("max_points"), "{err}");
    // At the limit it reads.
    assert_eq!(
        read_cloud_with(&file, &ReadLimits { max_points: 2000 })
            .unwrap()
            .len(),
        2000
    );
}

#[test]
fn a_header_declaring_150_million_points_is_refused_by_the_default_budget() {
    // 150 M points × 12 bytes: a valid LZF stream of this size is ~20 MB; the header alone
    // must be enough to refuse it.
    let header = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
                  WIDTH 150000000\nHEIGHT 1\nPOINTS 150000000\nDATA binary_compressed\n";
    let mut file = header.as_bytes().to_vec();
    file.extend_from_slice(&20_000_000u32.to_le_bytes());
    file.extend_from_slice(&1_800_000_000u32.to_le_bytes());
    let err = read_pcd(&file).unwrap_err();
    assert!(
        matches!(
            err,
            IoError::OverBudget {
                declared: 150_000_000,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_ply_vertex_count_over_the_budget_is_refused_from_the_header() {
    let ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\n\
                property float y\nproperty float z\nend_header\n";
    let mut file = ply.to_vec();
    file.extend(std::iter::repeat_n(0u8, 5 * 12));
    let err = read_cloud_with(&file, &ReadLimits { max_points: 4 }).unwrap_err();
    assert!(
        matches!(err, IoError::OverBudget { declared: 5, .. }),
        "{err}"
    );
    assert_eq!(read_cloud(&file).unwrap().len(), 5);
}

#[test]
fn fifos_devices_and_directories_are_refused_before_reading() {
    let dir = temp_dir("fifo");
    let fifo = dir.join("cloud.pcd");
    let status = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(status.success());
    // Opening a FIFO without a writer blocks forever: this must return at once.
    let err = read_cloud_file(&fifo).unwrap_err();
    assert!(
        matches!(err.root(), IoError::NotRegularFile { kind } if kind == "FIFO"),
        "{err}"
    );
    assert_eq!(err.path(), Some(fifo.as_path()));
    let err = read_regular_file(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(
        matches!(err.root(), IoError::NotRegularFile { kind } if kind == "character device"),
        "{err}"
    );
    let err = read_cloud_file(&dir).unwrap_err();
    assert!(
        matches!(err.root(), IoError::NotRegularFile { kind } if kind == "directory"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// 100k header lines: the old duplicate checks compared each line with every earlier one
/// (5·10⁹ comparisons, 44–53 s); linear parsing reads these in well under a second.
#[test]
fn headers_with_100k_lines_parse() {
    const N: usize = 100_000;
    let mut ply = String::from("ply\nformat ascii 1.0\n");
    for i in 0..N {
        let _ = writeln!(ply, "element e{i} 0");
    }
    ply.push_str("element vertex 1\nproperty float x\nproperty float y\nproperty float z\n");
    ply.push_str("end_header\n1 2 3\n");
    assert_eq!(
        read_ply_cloud(ply.as_bytes()).unwrap().points,
        vec![DVec3::new(1.0, 2.0, 3.0)]
    );

    let mut fields = String::from("FIELDS x y z");
    let mut size = String::from("SIZE 4 4 4");
    let mut ty = String::from("TYPE F F F");
    let mut row = String::from("1 2 3");
    for i in 0..N {
        let _ = write!(fields, " f{i}");
        size.push_str(" 4");
        ty.push_str(" F");
        row.push_str(" 0");
    }
    let pcd = format!("{fields}\n{size}\n{ty}\nWIDTH 1\nDATA ascii\n{row}\n");
    let cloud = read_pcd(pcd.as_bytes()).unwrap();
    assert_eq!(cloud.points, vec![DVec3::new(1.0, 2.0, 3.0)]);
    assert_eq!(cloud.extra.len(), N);
}

#[test]
fn a_byte_order_mark_is_ignored() {
    let pcd =
        "\u{feff}# .PCD v0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n";
    assert_eq!(
        read_cloud(pcd.as_bytes()).unwrap().points,
        vec![DVec3::new(1.0, 2.0, 3.0)]
    );
    assert_eq!(read_pcd(pcd.as_bytes()).unwrap().len(), 1);
    let ply = "\u{feff}ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n\
               property float y\nproperty float z\nend_header\n1 2 3\n";
    assert_eq!(read_cloud(ply.as_bytes()).unwrap().len(), 1);
    assert_eq!(read_ply(ply.as_bytes()).unwrap().len(), 1);
}

const PLY_HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
                        property float y\nproperty float z\nend_header\n";

#[test]
fn an_extra_token_in_an_ascii_ply_row_is_an_error_naming_the_row() {
    let file = format!("{PLY_HEAD}0 0 0\n1 1 1 7\n2 2 2\n");
    let err = read_ply(file.as_bytes()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, IoError::PlyData { .. }), "{text}");
    assert!(
        text.contains("row 1") && text.contains("4 values"),
        "{text}"
    );
    // A missing value is an error too, not a value taken from the next line.
    let file = format!("{PLY_HEAD}0 0 0\n1 1\n2 2 2\n");
    let err = read_ply(file.as_bytes()).unwrap_err();
    assert!(err.to_string().contains("row 1"), "{err}");
}

#[test]
fn rows_beyond_the_declared_count_are_an_error() {
    let file = format!("{PLY_HEAD}0 0 0\n1 1 1\n2 2 2\n3 3 3\n");
    let err = read_ply(file.as_bytes()).unwrap_err();
    assert!(err.to_string().contains("more rows"), "{err}");
    // Trailing blank lines are fine.
    let file = format!("{PLY_HEAD}0 0 0\n1 1 1\n2 2 2\n\n\n");
    assert_eq!(read_ply(file.as_bytes()).unwrap().len(), 3);
    // A face element after the vertices is read row by row too.
    let file = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                property float z\nelement face 1\nproperty list uchar int idx\nend_header\n\
                1 2 3\n3 0 0 0\n";
    assert_eq!(read_ply(file.as_bytes()).unwrap().len(), 1);
    let bad_face = file.replace("3 0 0 0", "3 0 0 0 0");
    assert!(read_ply(bad_face.as_bytes()).is_err());
}

#[test]
fn the_reader_tells_whether_coordinates_were_f32() {
    let mut f32_file = Vec::new();
    write_pcd(&mut f32_file, &grid_points(3), &[], PcdFormat::Binary).unwrap();
    assert!(read_cloud(&f32_file).unwrap().f32_coordinates);
    let mut f64_file = Vec::new();
    gtd_io::write_pcd_with(&mut f64_file, &grid_points(3), &[], PcdFormat::Binary, true).unwrap();
    assert!(!read_cloud(&f64_file).unwrap().f32_coordinates);
    let ply = PLY_HEAD.replace("element vertex 3", "element vertex 1");
    assert!(
        read_cloud(format!("{ply}1 2 3\n").as_bytes())
            .unwrap()
            .f32_coordinates
    );
    assert!(
        !read_cloud(format!("{}1 2 3\n", ply.replace("float", "double")).as_bytes())
            .unwrap()
            .f32_coordinates
    );
}

/// Inputs the `las_reader` fuzz target found (fuzz/fuzz_targets/las_reader.rs): each is an
/// error naming what failed, never a panic, in every reader that accepts the file's kind.
#[test]
fn fuzzer_findings_in_laz_files_are_errors() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    // Variable-size chunks, more of them in the data than the chunk table lists: `laz` 0.13
    // indexed the table past its end (a panic, now caught); the layer check refuses this one
    // before that.
    let path = dir.join("laz-chunk-table-short.laz");
    let bytes = std::fs::read(&path).unwrap();
    let e = gtd_io::read_las(bytes).unwrap_err().to_string();
    assert!(
        e.contains("malformed LAZ data") || e.contains("layers declare"),
        "{e}"
    );
    let streamed =
        gtd_io::LasStream::open(&path, &gtd_io::ReadLimits::default()).and_then(|mut s| {
            use gtd_io::PointSource;
            let mut out = Vec::new();
            while s.read_chunk(4096, &mut out)? > 0 {}
            Ok(out.len())
        });
    let e = streamed.unwrap_err();
    assert_eq!(e.path(), Some(path.as_path()), "{e}");
}
