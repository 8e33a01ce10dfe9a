//! Criterion benches of every stage on one synthetic terrain (no I/O), for regression
//! tracking: `cargo bench -p gtd-pipeline --bench stages`. End-to-end and real-data timings
//! are `cargo xtask bench`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use gtd_pipeline::{preset, Pipeline};

/// A 2 m × 2 m rock field sampled at 5 mm (~160 k points), deterministic.
fn terrain() -> Vec<DVec3> {
    let scene = gtd_scene::Scene::rocks(5);
    let mut v = Vec::new();
    for j in 0..400 {
        for i in 0..400 {
            let (x, y) = (f64::from(i) * 0.005 - 1.0, f64::from(j) * 0.005 - 1.0);
            v.push(DVec3::new(
                x,
                y,
                scene.height_at(x * 0.95, y * 0.95).unwrap_or(0.0),
            ));
        }
    }
    v
}

fn stages(c: &mut Criterion) {
    let cloud = terrain();
    let config = preset("scenario4-realtime").unwrap();
    let cs = config.grid.voxel_size;
    let down = gtd_merge::voxel_downsample(&cloud, cs).unwrap();
    let (frame, _) =
        gtd_plane::terrain_frame(&down, &gtd_plane::OrientationPolicy::default()).unwrap();
    let terrain = frame.to_terrain_all(&down);
    let surface = gtd_interp::interpolate(&terrain, &gtd_interp::InterpOptions::default())
        .unwrap()
        .points;
    let grid =
        gtd_voxel::VoxelGrid::from_points(&surface, cs, gtd_voxel::DEFAULT_CELL_BUDGET).unwrap();
    let pipeline = Pipeline::new(config.clone()).unwrap();
    let mask = pipeline.mask().clone();

    let mut g = c.benchmark_group("stages");
    g.sample_size(20);
    g.bench_function("downsample", |b| {
        b.iter(|| gtd_merge::voxel_downsample(&cloud, cs).unwrap())
    });
    g.bench_function("plane", |b| {
        b.iter(|| {
            gtd_plane::terrain_frame(&down, &gtd_plane::OrientationPolicy::default()).unwrap()
        })
    });
    g.bench_function("interpolate", |b| {
        b.iter(|| gtd_interp::interpolate(&terrain, &gtd_interp::InterpOptions::default()).unwrap())
    });
    g.bench_function("voxelize", |b| {
        b.iter(|| {
            gtd_voxel::VoxelGrid::from_points(&surface, cs, gtd_voxel::DEFAULT_CELL_BUDGET).unwrap()
        })
    });
    g.bench_function("matching", |b| {
        b.iter(|| {
            gtd_matcher::match_grid(&grid, &mask, &gtd_matcher::MatchParams { tsv: 120 }).unwrap()
        })
    });
    g.bench_function("curvature", |b| {
        b.iter(|| {
            gtd_convex::compute_curvature(&surface, &gtd_convex::CurvatureParams::default())
                .unwrap()
        })
    });
    g.bench_function("pipeline", |b| b.iter(|| pipeline.run(&cloud).unwrap()));
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
