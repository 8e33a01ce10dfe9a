#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Reads every cloud of `../shared/data` (run by `cargo xtask realdata`).
//!
//! Expected point counts are those of the data README. The bounding boxes were computed by an
//! independent reader written for this purpose in pure Python (its own header parser, struct
//! unpacking and LZF decompressor, not derived from this crate), rounded to 4 decimals.

use glam::DVec3;
use gtd_test_support::data_dir;

/// (file, points, min, max)
const EXPECTED: [(&str, usize, [f64; 3], [f64; 3]); 8] = [
    (
        "artificial_rocks.pcd",
        72_930,
        [-1.5558, -1.5365, 0.0036],
        [1.5247, 1.5278, 0.7018],
    ),
    (
        "leaning_bouldering_holds.pcd",
        18_401,
        [0.2664, -0.3194, -0.1061],
        [0.6908, 0.3773, 0.2710],
    ),
    (
        "limbero_testfield_quarter.pcd",
        54_905,
        [0.8401, -0.3849, 0.0975],
        [1.2032, 0.5066, 0.6862],
    ),
    (
        "mid360_trimmed.pcd",
        35_083,
        [0.1890, -0.1473, -0.7684],
        [1.7922, 1.4338, -0.6514],
    ),
    (
        "primitive_shapes_scan.pcd",
        193_904,
        [-1.4760, -1.4750, -0.0134],
        [1.4839, 1.4833, 0.2588],
    ),
    (
        "realsense_octree.pcd",
        131_366,
        [-0.7194, -0.4726, 0.3000],
        [0.8458, 0.1246, 1.2380],
    ),
    (
        "slopes_and_bumps_prescan.pcd",
        70_322,
        [-4.5750, -0.6107, -0.1557],
        [0.7932, 3.6273, 1.0473],
    ),
    (
        "tilted_support.pcd",
        15_285,
        [1.2900, -0.1290, -0.2860],
        [2.9530, 0.8580, 0.1570],
    ),
];

fn round4(v: DVec3) -> [f64; 3] {
    (v * 1e4).round().to_array().map(|x| x / 1e4)
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn every_file_reads_with_readme_counts_and_frozen_boxes() {
    for (name, count, min, max) in EXPECTED {
        let path = data_dir().join(name);
        assert!(path.is_file(), "missing data file {}", path.display());
        let cloud = gtd_io::read_cloud_file(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(cloud.points.len(), count, "{name}");
        assert_eq!(cloud.dropped_non_finite, 0, "{name}");
        assert_eq!((cloud.width as usize, cloud.height), (count, 1), "{name}");
        let lo = cloud
            .points
            .iter()
            .copied()
            .fold(DVec3::INFINITY, DVec3::min);
        let hi = cloud
            .points
            .iter()
            .copied()
            .fold(DVec3::NEG_INFINITY, DVec3::max);
        assert_eq!(round4(lo), min, "{name} min");
        assert_eq!(round4(hi), max, "{name} max");
        for (_, column) in &cloud.extra {
            assert_eq!(column.len(), count, "{name}");
        }
    }
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn extra_fields_and_padding_of_the_real_files() {
    let read = |name: &str| {
        gtd_io::read_pcd_file(&data_dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
    };
    let tilted = read("tilted_support.pcd");
    assert_eq!(
        tilted.fields,
        vec!["line", "tag", "intensity", "x", "y", "z", "_"]
    );
    let names: Vec<&str> = tilted.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, vec!["line", "tag", "intensity"]);

    let octree = read("realsense_octree.pcd");
    assert_eq!(octree.fields, vec!["rgb", "x", "y", "z", "_"]);
    let rgb = octree.extra("rgb").unwrap();
    assert!(rgb
        .iter()
        .all(|&c| c.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&c)));

    let rocks = read("artificial_rocks.pcd");
    assert!(rocks.extra("normal_z").is_some());
    assert_eq!(rocks.viewpoint, Some(gtd_io::Viewpoint::default()));
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn real_files_survive_a_write_read_cycle() {
    let cloud = gtd_io::read_pcd_file(&data_dir().join("primitive_shapes_scan.pcd")).unwrap();
    for format in [
        gtd_io::PcdFormat::Ascii,
        gtd_io::PcdFormat::Binary,
        gtd_io::PcdFormat::BinaryCompressed,
    ] {
        let mut out = Vec::new();
        // The source coordinates are f32, so F4 output is exact.
        gtd_io::write_pcd(&mut out, &cloud.points, &[], format).unwrap();
        assert_eq!(
            gtd_io::read_pcd(&out).unwrap().points,
            cloud.points,
            "{format:?}"
        );
    }
}
