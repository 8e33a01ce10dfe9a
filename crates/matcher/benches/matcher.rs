//! Matching speed: a synthetic 5 mm bumpy surface, and `artificial_rocks.pcd` at 1 cm, both with
//! the SCAR-E mask at 1 cm (27 × 27 × 9, H_add 1). Grids and masks are built outside the timed
//! loop; only `match_grid` is measured (plus voxelization, separately, for the real cloud).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use gtd_mask::{GripperMask, GripperParams, MaskModel};
use gtd_matcher::{match_grid, MatchParams};
use gtd_voxel::{VoxelGrid, DEFAULT_CELL_BUDGET};

fn scar_e_mask() -> GripperMask {
    GripperMask::generate(&GripperParams::scar_e(), 0.01, MaskModel::Thesis, 1).unwrap()
}

/// A deterministic 2 m × 2 m bumpy surface (sum of sines, ±0.1 m), sampled at 2.5 mm so that the
/// 5 mm voxel surface has no holes.
fn bumpy_surface() -> Vec<DVec3> {
    let n = 800;
    let step = 2.0 / n as f64;
    let mut points = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * step, j as f64 * step);
            let z = 0.05 * (x * 7.0).sin() * (y * 5.0).cos() + 0.05 * (x * 2.3 + y * 3.1).sin();
            points.push(DVec3::new(x, y, z));
        }
    }
    points
}

fn data_dir() -> PathBuf {
    std::env::var_os("GTD_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
}

fn bench(c: &mut Criterion) {
    let mask = scar_e_mask();
    let params = MatchParams::default();

    let grid = VoxelGrid::from_points(&bumpy_surface(), 0.005, DEFAULT_CELL_BUDGET).unwrap();
    let pivots = match_grid(&grid, &mask, &params).unwrap().len();
    println!(
        "synthetic 5 mm: dims {:?}, {} solid, {pivots} pivots",
        grid.dims(),
        grid.solid_count()
    );
    c.bench_function(
        "match_grid synthetic 2m x 2m at 5 mm, SCAR-E 1 cm mask",
        |b| b.iter(|| match_grid(black_box(&grid), black_box(&mask), &params).unwrap()),
    );

    let path = data_dir().join("artificial_rocks.pcd");
    match gtd_io::read_cloud_file(&path) {
        Ok(cloud) => {
            let grid = VoxelGrid::from_points(&cloud.points, 0.01, DEFAULT_CELL_BUDGET).unwrap();
            let pivots = match_grid(&grid, &mask, &params).unwrap().len();
            println!(
                "artificial_rocks 1 cm: {} points, dims {:?}, {} solid, {pivots} pivots",
                cloud.points.len(),
                grid.dims(),
                grid.solid_count()
            );
            c.bench_function("match_grid artificial_rocks at 1 cm, SCAR-E", |b| {
                b.iter(|| match_grid(black_box(&grid), black_box(&mask), &params).unwrap())
            });
            c.bench_function("voxelize artificial_rocks at 1 cm", |b| {
                b.iter(|| {
                    VoxelGrid::from_points(black_box(&cloud.points), 0.01, DEFAULT_CELL_BUDGET)
                        .unwrap()
                })
            });
        }
        Err(e) => println!(
            "skipping artificial_rocks benchmark: {} ({e})",
            path.display()
        ),
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
