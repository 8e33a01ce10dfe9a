//! Tiles on real data (run by `cargo xtask realdata`): `artificial_rocks.pcd` repeated 4 × 4
//! with offsets (a ~1.2 M-point map, 2 cm voxels), tiled with the derived halo at 1.5, 3 and 6 m,
//! equals the untiled run in the same map context voxel for voxel and target for target.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_pipeline::{preset, Detection, MapContext, Method, Pipeline, TilePlan};

fn read(name: &str) -> Vec<DVec3> {
    let path = gtd_test_support::data_file(name);
    gtd_io::read_cloud_file(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .points
}

/// The field repeated `n × n` times, side by side (offsets of its x-y extent plus 5 cm).
fn repeated(points: &[DVec3], n: usize) -> Vec<DVec3> {
    let (lo, hi) = points
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let step = hi - lo + DVec3::splat(0.05);
    let mut out = Vec::with_capacity(points.len() * n * n);
    for i in 0..n {
        for j in 0..n {
            let offset = DVec3::new(step.x * i as f64, step.y * j as f64, 0.0);
            out.extend(points.iter().map(|p| *p + offset));
        }
    }
    out
}

fn tiled(p: &Pipeline, ctx: &MapContext, cloud: &[DVec3], tile: f64) -> Detection {
    let plan = TilePlan::new(ctx, tile, p.auto_halo()).unwrap();
    let results = plan
        .tiles
        .iter()
        .filter_map(|&t| match p.run_tile(ctx, &plan, t, cloud) {
            Ok(r) => Some(r),
            Err(gtd_pipeline::PipelineError::Stage { stage: "tiles", .. }) => None,
            Err(e) => panic!("tile {t:?}: {e}"),
        })
        .collect();
    p.stitch(ctx, results).unwrap()
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn repeated_artificial_rocks_tiled_equals_untiled() {
    let cloud = repeated(&read("artificial_rocks.pcd"), 4);
    let mut config = preset("scenario4-prescan").unwrap();
    config.method = Method::Gtd;
    config.preprocess.interpolate = false;
    // 2 cm voxels keep the suite's time down (~1.2 M points, 16 copies of the field).
    config.grid.voxel_size = 0.02;
    let p = Pipeline::new(config).unwrap();
    let ctx = p.map_context(&cloud).unwrap();
    let untiled = p.run_in_context(&ctx, &cloud).unwrap();
    assert!(
        untiled.targets.len() >= 16,
        "{} targets",
        untiled.targets.len()
    );
    let lattice = |d: &Detection| -> Vec<[i64; 3]> {
        d.scores
            .iter()
            .map(|s| d.grid.lattice_index(s.index))
            .collect()
    };
    let gp =
        |d: &Detection| -> Vec<u64> { d.scores.iter().map(|s| s.graspability.to_bits()).collect() };
    for tile in [1.5, 3.0, 6.0] {
        let d = tiled(&p, &ctx, &cloud, tile);
        assert_eq!(lattice(&d), lattice(&untiled), "tile {tile} m: pivots");
        assert_eq!(gp(&d), gp(&untiled), "tile {tile} m: G_P");
        assert_eq!(d.ground, untiled.ground, "tile {tile} m: ground");
        assert_eq!(d.grasp, untiled.grasp, "tile {tile} m: poses");
        assert_eq!(
            d.combined, untiled.combined,
            "tile {tile} m: combined points"
        );
        assert_eq!(d.targets, untiled.targets, "tile {tile} m: targets");
    }
}
