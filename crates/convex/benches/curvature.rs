//! Curvature speed on a synthetic terrain-frame cloud of ~100 k points at 1 cm (the size of a
//! voxelized real-time map): flat ground with hemispheres of radius 0.10 … 0.25 m, default
//! parameters (radius 0.09 m, ~250 neighbours per point). Also the combined criterion and the
//! target clustering on the result.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{DVec2, DVec3};
use gtd_convex::{
    cluster_targets, combined_points, compute_curvature, compute_curvature_at, peak_positions,
    points_near, CurvatureParams,
};

fn terrain() -> Vec<DVec3> {
    let shapes: Vec<(DVec2, f64)> = (0..4)
        .flat_map(|i| (0..4).map(move |j| (i, j)))
        .map(|(i, j)| {
            let centre = DVec2::new(-1.2 + 0.8 * f64::from(i), -1.2 + 0.8 * f64::from(j));
            (centre, 0.10 + 0.05 * f64::from((i + j) % 4))
        })
        .collect();
    let half = 160;
    let mut points = Vec::new();
    for j in -half..=half {
        for i in -half..=half {
            let xy = DVec2::new(f64::from(i), f64::from(j)) * 0.01;
            let z = shapes
                .iter()
                .map(|&(c, r)| (r * r - (xy - c).length_squared()).max(0.0).sqrt())
                .fold(0.0, f64::max);
            points.push(xy.extend(z));
        }
    }
    points
}

fn bench(c: &mut Criterion) {
    let points = terrain();
    let params = CurvatureParams::default();
    let mut group = c.benchmark_group("convex");
    group.sample_size(10);
    group.bench_function(format!("compute_curvature_{}_points", points.len()), |b| {
        b.iter(|| compute_curvature(black_box(&points), &params).unwrap())
    });
    let curvature = compute_curvature(&points, &params).unwrap();
    let peaks = peak_positions(&points, &curvature);
    let scores: Vec<f64> = points
        .iter()
        .map(|p| if p.z > 0.005 { 0.9 } else { 0.0 })
        .collect();
    let ground: Vec<bool> = points.iter().map(|p| p.z <= 0.005).collect();
    // The restricted path: curvature only within the combined-criterion distance of the
    // graspable points.
    let graspable: Vec<DVec3> = points.iter().copied().filter(|p| p.z > 0.005).collect();
    group.bench_function("points_near", |b| {
        b.iter(|| points_near(&points, black_box(&graspable), 0.015).unwrap())
    });
    let queries = points_near(&points, &graspable, 0.015).unwrap();
    group.bench_function(
        format!("compute_curvature_at_{}_points", queries.len()),
        |b| b.iter(|| compute_curvature_at(black_box(&points), &queries, &params).unwrap()),
    );
    group.bench_function("combined_points", |b| {
        b.iter(|| {
            combined_points(&points, &scores, &ground, black_box(&peaks), 0.8, 0.015).unwrap()
        })
    });
    let combined = combined_points(&points, &scores, &ground, &peaks, 0.8, 0.015).unwrap();
    group.bench_function("cluster_targets", |b| {
        b.iter(|| cluster_targets(&points, &scores, black_box(&combined), 0.071).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
