//! LAS 1.2, LAS 1.4 and LAZ written by the independent Python `laspy` (tests/fixtures/las/
//! make_las.py) read back as exactly the points of the PCD they were made from.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

#[test]
fn laspy_files_give_the_pcd_points() {
    let pcd = gtd_io::read_cloud_file(&fixture("../ros/tests/fixtures/cloud.pcd")).unwrap();
    assert_eq!(pcd.points.len(), 256);
    for name in ["cloud_v12.las", "cloud_v14.las", "cloud.laz"] {
        let path = fixture(&format!("tests/fixtures/las/{name}"));
        let cloud = gtd_io::read_cloud_file(&path).unwrap();
        assert_eq!(cloud.points, pcd.points, "{name}");
        let intensity = cloud.extra("intensity").unwrap();
        assert_eq!(intensity[255], 255.0, "{name}");
        // By content too (no extension).
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(
            gtd_io::read_cloud(&bytes).unwrap().points,
            pcd.points,
            "{name}"
        );
        // A cut file is an error naming the file.
        let cut = std::env::temp_dir().join(format!("gtd-io-cut-{}-{name}", std::process::id()));
        std::fs::write(&cut, &bytes[..bytes.len() - 40]).unwrap();
        let err = gtd_io::read_cloud_file(&cut).unwrap_err();
        assert_eq!(err.path(), Some(cut.as_path()), "{name}: {err}");
        std::fs::remove_file(&cut).ok();
    }
}
