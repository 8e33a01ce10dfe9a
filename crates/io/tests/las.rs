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
    assert_eq!(pcd.points.len(), 1600);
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

#[test]
fn laspy_files_honour_the_point_budget() {
    for name in ["cloud_v12.las", "cloud_v14.las", "cloud.laz"] {
        let path = fixture(&format!("tests/fixtures/las/{name}"));
        let fits = gtd_io::ReadLimits { max_points: 1600 };
        assert_eq!(
            gtd_io::read_cloud_file_with(&path, &fits).unwrap().len(),
            1600
        );
        let small = gtd_io::ReadLimits { max_points: 1599 };
        let err = gtd_io::read_cloud_file_with(&path, &small).unwrap_err();
        assert!(
            matches!(
                err.root(),
                gtd_io::IoError::OverBudget {
                    declared: 1600,
                    limit: 1599,
                    ..
                }
            ),
            "{name}: {err}"
        );
        assert_eq!(err.path(), Some(path.as_path()), "{name}");
        // By content, the same check.
        let bytes = std::fs::read(&path).unwrap();
        assert!(gtd_io::read_cloud_with(&bytes, &small).is_err(), "{name}");
    }
}

#[test]
fn non_regular_las_paths_are_refused_before_opening() {
    let dir = std::env::temp_dir().join(format!("gtd-io-las-nonregular-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("folder.laz")).unwrap();
    let err = gtd_io::read_cloud_file(&dir.join("folder.laz")).unwrap_err();
    assert!(
        matches!(err.root(), gtd_io::IoError::NotRegularFile { .. }),
        "{err}"
    );
    #[cfg(unix)]
    {
        let zero = dir.join("zero.las");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        let err = gtd_io::read_cloud_file(&zero).unwrap_err();
        assert!(
            matches!(err.root(), gtd_io::IoError::NotRegularFile { .. }),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn laspy_files_stream_in_chunks_as_the_whole_file_reads() {
    use gtd_io::{open_point_source, ReadLimits};
    for name in ["cloud_v12.las", "cloud_v14.las", "cloud.laz"] {
        let path = fixture(&format!("tests/fixtures/las/{name}"));
        let whole = gtd_io::read_cloud_file(&path).unwrap().points;
        let mut source = open_point_source(&path, &ReadLimits::default()).unwrap();
        assert_eq!(source.declared_points(), Some(whole.len() as u64), "{name}");
        for pass in 0..2 {
            let mut points = Vec::new();
            let mut chunks = 0;
            while source.read_chunk(333, &mut points).unwrap() > 0 {
                chunks += 1;
            }
            assert_eq!(points, whole, "{name}, pass {pass}");
            assert_eq!(chunks, whole.len().div_ceil(333), "{name}");
            source.rewind().unwrap();
        }
        // The budget is checked from the header, before any point is decoded.
        let small = ReadLimits {
            max_points: whole.len() - 1,
        };
        assert!(open_point_source(&path, &small).is_err(), "{name}");
    }
}
