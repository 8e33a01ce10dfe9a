//! Interpolation of real clouds from `../shared/data` (run by `cargo xtask realdata`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gtd_interp::{interpolate, InterpOptions};
use gtd_plane::{terrain_frame, OrientationPolicy};
use gtd_test_support::data_file;
use std::time::Instant;

fn check(name: &str) {
    let cloud = gtd_io::read_cloud_file(&data_file(name)).expect("readable cloud");
    let (frame, _) = terrain_frame(&cloud.points, &OrientationPolicy::default()).unwrap();
    let terrain = frame.to_terrain_all(&cloud.points);
    let start = Instant::now();
    let result = interpolate(&terrain, &InterpOptions::default()).unwrap();
    let elapsed = start.elapsed();
    let (nx, ny) = result.grid_dims;
    eprintln!(
        "{name}: {} points -> {} nodes ({nx} x {ny}, GS {:.4} m, {} outside) in {elapsed:?}",
        terrain.len(),
        result.points.len(),
        result.spacing,
        result.nodes_outside
    );
    // Eq. 3-5 targets 5/3 N nodes over the bounding box; the hull covers most of it.
    let nodes = (nx * ny) as f64;
    assert!((nodes / terrain.len() as f64 - 5.0 / 3.0).abs() < 0.1);
    assert!(result.points.len() as f64 > 0.4 * nodes);
    // Interpolated heights stay within the input's height range.
    let (lo, hi) = terrain
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        });
    assert!(result
        .points
        .iter()
        .all(|p| p.z >= lo - 1e-9 && p.z <= hi + 1e-9));
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn artificial_rocks_interpolates() {
    check("artificial_rocks.pcd");
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn primitive_shapes_scan_interpolates() {
    check("primitive_shapes_scan.pcd");
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn slopes_and_bumps_interpolates() {
    check("slopes_and_bumps_prescan.pcd");
}
