//! Micro-check of `voxel_downsample` speed on a SCAR-E-sized cloud (1.2 M points).
//! Run: `cargo run --release -p gtd-merge --example voxel_timing`. Prints timings; no assertions
//! on them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use std::time::Instant;

fn main() {
    // A bumpy 3 m × 3 m surface with a pseudo-random sampling order, 1.2 M points.
    let n = 1_200_000u64;
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let cloud: Vec<DVec3> = (0..n)
        .map(|_| {
            let (x, y) = (next() * 3.0 - 1.5, next() * 3.0 - 1.5);
            DVec3::new(
                x,
                y,
                0.1 * (3.0 * x).sin() * (2.0 * y).cos() + 0.002 * next(),
            )
        })
        .collect();
    // The same surface sampled in scan order (like a merged depth-image cloud): 1000 × 1200.
    let scan: Vec<DVec3> = (0..n)
        .map(|i| {
            let (x, y) = (
                (i % 1000) as f64 * 0.003 - 1.5,
                (i / 1000) as f64 * 0.0025 - 1.5,
            );
            DVec3::new(
                x,
                y,
                0.1 * (3.0 * x).sin() * (2.0 * y).cos() + 0.002 * next(),
            )
        })
        .collect();
    // Context for the numbers below on a shared machine: one plain copy of the cloud.
    let mut best_copy = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        let copy = cloud.to_vec();
        best_copy = best_copy.min(start.elapsed().as_secs_f64());
        assert_eq!(copy.len(), cloud.len());
    }
    println!(
        "baseline: copying the {n}-point cloud takes {:.1} ms",
        best_copy * 1e3
    );
    // Merging six full SCAR-E depth images (6 × 640 × 360 returns).
    let rig = gtd_merge::Rig::scar_e();
    let images: Vec<gtd_camera::DepthImage> = (0..6u32)
        .map(|k| {
            let data = (0..640 * 360u32)
                .map(|i| 300 + ((i * 7 + k * 13) % 1200) as u16)
                .collect();
            gtd_camera::DepthImage::new(640, 360, data).unwrap()
        })
        .collect();
    let mut best_merge = f64::INFINITY;
    let mut merged = 0;
    for _ in 0..5 {
        let start = Instant::now();
        merged = gtd_merge::merge(&rig, &images).unwrap().len();
        best_merge = best_merge.min(start.elapsed().as_secs_f64());
    }
    println!(
        "merge: 6 images -> {merged} points, best of 5: {:.1} ms",
        best_merge * 1e3
    );
    // The real-time front end, merge → finite check → downsample at 1 cm, against the fused
    // scan (every buffer dropped inside the timed span).
    let (mut best_steps, mut best_fused) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..10 {
        let start = Instant::now();
        let merged = gtd_merge::merge(&rig, &images).unwrap();
        assert!(merged.iter().all(|p| p.is_finite()));
        let steps = gtd_merge::voxel_downsample(&merged, 0.01).unwrap();
        drop(merged);
        best_steps = best_steps.min(start.elapsed().as_secs_f64());
        let start = Instant::now();
        let fused = gtd_merge::merge_downsample(&rig, &images, 0.01).unwrap();
        best_fused = best_fused.min(start.elapsed().as_secs_f64());
        assert_eq!(fused.points, steps);
    }
    println!(
        "merge + downsample 1 cm, best of 10: {:.1} ms in steps, {:.1} ms fused",
        best_steps * 1e3,
        best_fused * 1e3
    );
    for (order, cloud) in [("random order", &cloud), ("scan order", &scan)] {
        for leaf in [0.005, 0.01, 0.02] {
            let mut best = f64::INFINITY;
            let mut count = 0;
            for _ in 0..5 {
                let start = Instant::now();
                count = gtd_merge::voxel_downsample(cloud, leaf).unwrap().len();
                best = best.min(start.elapsed().as_secs_f64());
            }
            println!(
                "{order}, leaf {leaf} m: {n} -> {count} points, best of 5: {:.1} ms",
                best * 1e3
            );
        }
    }
}
