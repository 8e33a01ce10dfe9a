//! Matching on the real `artificial_rocks.pcd` scan (needs `../shared/data`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gtd_mask::{GripperMask, GripperParams, MaskModel};
use gtd_matcher::{match_grid, MatchParams};
use gtd_voxel::{VoxelGrid, DEFAULT_CELL_BUDGET};

mod common;
use common::{assert_same, reference_at};
use gtd_test_support::data_file;

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn artificial_rocks_matches_reference_and_is_thread_independent() {
    let cloud = gtd_io::read_cloud_file(&data_file("artificial_rocks.pcd")).unwrap();
    let grid = VoxelGrid::from_points(&cloud.points, 0.01, DEFAULT_CELL_BUDGET).unwrap();
    // Voxelization round trip on real data: every point's voxel is solid.
    for &p in &cloud.points {
        let [i, j, k] = grid.index_of(p).unwrap();
        assert!(grid.get(i, j, k));
    }
    assert!(grid.solid_count() <= cloud.points.len());

    let mask = GripperMask::generate(&GripperParams::scar_e(), 0.01, MaskModel::Thesis, 1).unwrap();
    let params = MatchParams::default();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| match_grid(&grid, &mask, &params).unwrap())
    };
    let scores = run(2);
    assert!(scores.len() > 50_000, "{} pivots", scores.len());
    assert_same(&scores, &run(1));
    // The reference is slow: check every 97th pivot.
    let sample: Vec<_> = scores.iter().step_by(97).copied().collect();
    let pivots: Vec<_> = sample.iter().map(|s| s.index).collect();
    assert_same(&sample, &reference_at(&grid, &mask, params.tsv, &pivots));
}
