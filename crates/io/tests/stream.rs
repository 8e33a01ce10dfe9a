//! Chunked reading ([`gtd_io::PointSource`]): every chunk size gives exactly the points of the
//! whole-file reader, in order, for PCD ascii / binary / binary_compressed and PLY ascii /
//! binary, over several passes; non-finite points are dropped and counted.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use glam::DVec3;
use gtd_io::{
    open_point_source, write_pcd_with_options, write_ply, Column, ColumnData, PcdFormat,
    PcdWriteOptions, PlyFormat, PlyTable, ReadLimits,
};
use proptest::prelude::*;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-stream-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn cloud(n: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = gtd_test_support::SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(-1.0, 1.0),
            )
        })
        .collect()
}

fn streamed(path: &std::path::Path, chunk: usize) -> Vec<DVec3> {
    let mut source = open_point_source(path, &ReadLimits::default()).unwrap();
    let mut all = Vec::new();
    for pass in 0..2 {
        let mut points = Vec::new();
        while source.read_chunk(chunk, &mut points).unwrap() > 0 {}
        if pass == 0 {
            all = points;
            source.rewind().unwrap();
        } else {
            assert_eq!(points, all, "second pass");
        }
    }
    all
}

fn write_pcd(name: &str, points: &[DVec3], format: PcdFormat, xyz_f64: bool) -> PathBuf {
    let path = temp(name);
    let intensity = Column {
        name: "intensity".into(),
        data: ColumnData::U16((0..points.len()).map(|i| i as u16).collect()),
    };
    let mut bytes = Vec::new();
    let options = PcdWriteOptions {
        format,
        xyz_f64,
        ..PcdWriteOptions::default()
    };
    write_pcd_with_options(&mut bytes, points, &[intensity], &options).unwrap();
    std::fs::write(&path, bytes).unwrap();
    path
}

fn write_ply_file(name: &str, points: &[DVec3], format: PlyFormat) -> PathBuf {
    let path = temp(name);
    let col = |n: &str, f: fn(&DVec3) -> f64| Column {
        name: n.into(),
        data: ColumnData::F64(points.iter().map(f).collect()),
    };
    let table = PlyTable {
        columns: vec![
            Column {
                name: "intensity".into(),
                data: ColumnData::U8(vec![7; points.len()]),
            },
            col("x", |p| p.x),
            col("y", |p| p.y),
            col("z", |p| p.z),
        ],
        comments: Vec::new(),
    };
    let mut bytes = Vec::new();
    write_ply(&mut bytes, &table, format).unwrap();
    std::fs::write(&path, bytes).unwrap();
    path
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn chunks_give_the_whole_files_points(n in 1usize..400, chunk in 1usize..97, seed in 1u64..1000, f64_xyz: bool) {
        let points = cloud(n, seed);
        let files = [
            write_pcd(&format!("a{seed}.pcd"), &points, PcdFormat::Ascii, f64_xyz),
            write_pcd(&format!("b{seed}.pcd"), &points, PcdFormat::Binary, f64_xyz),
            write_pcd(&format!("c{seed}.pcd"), &points, PcdFormat::BinaryCompressed, f64_xyz),
            write_ply_file(&format!("a{seed}.ply"), &points, PlyFormat::Ascii),
            write_ply_file(&format!("b{seed}.ply"), &points, PlyFormat::BinaryLittleEndian),
        ];
        for path in &files {
            let whole = gtd_io::read_cloud_file(path).unwrap().points;
            prop_assert_eq!(streamed(path, chunk), whole, "{}", path.display());
            std::fs::remove_file(path).unwrap();
        }
    }
}

#[test]
fn non_finite_points_are_dropped_and_counted() {
    let mut points = cloud(50, 3);
    points[10] = DVec3::new(f64::NAN, 0.0, 0.0);
    points[20].z = f64::INFINITY;
    let path = write_pcd("nan.pcd", &points, PcdFormat::Binary, true);
    let mut source = open_point_source(&path, &ReadLimits::default()).unwrap();
    let mut got = Vec::new();
    while source.read_chunk(8, &mut got).unwrap() > 0 {}
    assert_eq!(got.len(), 48);
    assert_eq!(source.dropped_non_finite(), 2);
    assert_eq!(source.declared_points(), Some(50));
}

#[test]
fn truncated_binary_data_is_an_error_naming_the_file() {
    let path = write_pcd("cut.pcd", &cloud(100, 4), PcdFormat::Binary, false);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 30]).unwrap();
    let mut source = open_point_source(&path, &ReadLimits::default()).unwrap();
    let mut got = Vec::new();
    let err = loop {
        match source.read_chunk(16, &mut got) {
            Ok(0) => panic!("no error"),
            Ok(_) => {}
            Err(e) => break e.to_string(),
        }
    };
    assert!(
        err.contains("cut.pcd") && err.contains("truncated"),
        "{err}"
    );
}

#[test]
fn too_many_points_are_refused_from_the_header() {
    let path = write_pcd("big.pcd", &cloud(100, 5), PcdFormat::Binary, false);
    let limits = ReadLimits { max_points: 10 };
    assert!(open_point_source(&path, &limits).is_err());
}
