//! Terrain frames of the real clouds in `../shared/data` (run by `cargo xtask realdata`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_plane::{terrain_frame, OrientationPolicy, OrientationRule};
use gtd_test_support::data_file;

fn read(name: &str) -> Vec<DVec3> {
    let cloud = gtd_io::read_cloud_file(&data_file(name)).expect("readable cloud");
    assert!(!cloud.points.is_empty());
    cloud.points
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn artificial_rocks_uses_the_up_hint_and_rocks_are_above_the_plane() {
    let points = read("artificial_rocks.pcd");
    let (frame, diagnostics) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    eprintln!(
        "artificial_rocks: {} points, centroid {}, z_T {}, tilt {:.3} deg, rms {:.4} m, {:?} / {:?}",
        points.len(),
        frame.origin,
        frame.z_axis(),
        diagnostics.tilt_from_input_z_rad.to_degrees(),
        diagnostics.rms_distance,
        diagnostics.orientation_rule,
        diagnostics.axis_rule,
    );
    assert_eq!(diagnostics.orientation_rule, OrientationRule::UpHint);
    assert!(
        frame.z_axis().z > 0.9,
        "z_T {} is not near the world up",
        frame.z_axis()
    );
    // Rock points: the upper part of the cloud in the world frame (≥ 5 cm above the median).
    let mut heights: Vec<f64> = points.iter().map(|p| p.z).collect();
    heights.sort_by(f64::total_cmp);
    let median = heights[heights.len() / 2];
    let terrain = frame.to_terrain_all(&points);
    let rocks: Vec<&DVec3> = points
        .iter()
        .zip(&terrain)
        .filter(|(input, _)| input.z > median + 0.05)
        .map(|(_, t)| t)
        .collect();
    assert!(
        rocks.len() > points.len() / 20,
        "too few rock points: {}",
        rocks.len()
    );
    let above = rocks.iter().filter(|t| t.z > 0.0).count();
    eprintln!(
        "rock points {} of which {} above the plane",
        rocks.len(),
        above
    );
    // The plane cuts through the rock bases (it sits above the ground), so not all of them.
    assert!(
        above * 10 >= rocks.len() * 8,
        "{above} of {} rock points above",
        rocks.len()
    );
    assert!(diagnostics.fraction_beyond_viewpoint > 0.01);
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn every_real_cloud_gets_a_valid_frame() {
    for name in [
        "primitive_shapes_scan.pcd",
        "artificial_rocks.pcd",
        "slopes_and_bumps_prescan.pcd",
        "leaning_bouldering_holds.pcd",
        "limbero_testfield_quarter.pcd",
        "mid360_trimmed.pcd",
        "tilted_support.pcd",
        "realsense_octree.pcd",
    ] {
        let points = read(name);
        let (frame, diagnostics) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
        eprintln!(
            "{name}: {} points, z_T {:.4}, tilt {:.2} deg, rms {:.4} m, {:?} / {:?}",
            points.len(),
            frame.z_axis(),
            diagnostics.tilt_from_input_z_rad.to_degrees(),
            diagnostics.rms_distance,
            diagnostics.orientation_rule,
            diagnostics.axis_rule
        );
        let r = frame.rotation;
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!(((r.transpose() * r) - glam::DMat3::IDENTITY).abs_diff_eq(glam::DMat3::ZERO, 1e-12));
    }
}
