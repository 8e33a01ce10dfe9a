//! The fast matcher against a plain triple-loop reference, on random and hand-derived inputs.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_mask::GripperMask;
use gtd_matcher::{match_grid, match_pivots, MatchError, MatchParams, PivotScore};
use gtd_voxel::VoxelGrid;
use proptest::prelude::*;

mod common;
use common::{assert_same, reference};
use gtd_test_support::SplitMix64 as SplitMix;

fn random_grid(dims: [usize; 3], density: f64, seed: u64) -> VoxelGrid {
    let mut rng = SplitMix::new(seed);
    let mut grid = VoxelGrid::empty(DVec3::ZERO, 0.01, dims, 1 << 30).unwrap();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                if rng.chance(density) {
                    grid.set(i, j, k, true).unwrap();
                }
            }
        }
    }
    grid
}

fn random_mask(
    side: usize,
    height: usize,
    h_add: usize,
    p_solid: f64,
    p_counted: f64,
    seed: u64,
) -> GripperMask {
    let mut rng = SplitMix::new(seed ^ 0xA5A5_A5A5);
    let n = side * side * height;
    let solid = (0..n).map(|_| rng.chance(p_solid)).collect();
    let counted = (0..n).map(|_| rng.chance(p_counted)).collect();
    GripperMask::from_cells(side, height, h_add, solid, Some(counted)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn fast_matcher_equals_reference(
        dims in (1usize..=24, 1usize..=24, 1usize..=12),
        density in 0.0..1.0f64,
        half in 0usize..=7,
        height in 1usize..=8,
        h_add in 0usize..=5,
        p_solid in 0.0..1.0f64,
        p_counted in prop_oneof![Just(1.0), 0.0..1.0f64],
        tsv in 0u32..=200,
        seed in any::<u64>(),
    ) {
        let grid = random_grid([dims.0, dims.1, dims.2], density, seed);
        let mask = random_mask(2 * half + 1, height, h_add, p_solid, p_counted, seed);
        let fast = match_grid(&grid, &mask, &MatchParams { tsv }).unwrap();
        assert_same(&fast, &reference(&grid, &mask, tsv));
    }
}

#[test]
fn multi_word_rows_equal_reference() {
    // side 67 > 64: every mask row spans two words.
    for (seed, dims) in [(1u64, [80, 72, 5]), (2, [67, 67, 3]), (3, [131, 68, 2])] {
        let grid = random_grid(dims, 0.3, seed);
        let mask = random_mask(67, 3, 1, 0.5, 0.9, seed);
        let fast = match_grid(&grid, &mask, &MatchParams::default()).unwrap();
        assert!(!fast.is_empty());
        assert_same(&fast, &reference(&grid, &mask, 120));
    }
    // side 129: three words per row.
    let grid = random_grid([140, 130, 2], 0.2, 4);
    let mask = random_mask(129, 2, 0, 0.5, 1.0, 4);
    let fast = match_grid(&grid, &mask, &MatchParams::default()).unwrap();
    assert!(!fast.is_empty());
    assert_same(&fast, &reference(&grid, &mask, 120));
}

/// A small cone-and-ring mask, side 5 (half 2), H = 3, H_add = 1. With DC the distance of a cell
/// from the layer centre (in voxels):
/// * d = 0 (palm): solid iff DC ≤ 1 — the centre and its 4 neighbours, 5 cells;
/// * d = 1: solid iff DC ≤ 2 — 13 cells;
/// * d = 2: solid iff DC > 1 — the 25 − 5 = 20 cells outside the palm footprint;
/// * d = −1: void (counted, never solid). Every cell is counted.
fn cone_mask() -> GripperMask {
    let mut solid = Vec::new();
    for d in 0..3i64 {
        for y in -2..=2i64 {
            for x in -2..=2i64 {
                let dc2 = x * x + y * y;
                solid.push(match d {
                    0 => dc2 <= 1,
                    1 => dc2 <= 4,
                    _ => dc2 > 1,
                });
            }
        }
    }
    let mask = GripperMask::from_cells(5, 3, 1, solid, None).unwrap();
    assert_eq!(mask.layer_solid_counts(), vec![5, 13, 20]);
    mask
}

fn grid_with(dims: [usize; 3], cells: impl IntoIterator<Item = [usize; 3]>) -> VoxelGrid {
    let mut grid = VoxelGrid::empty(DVec3::ZERO, 0.01, dims, 1 << 20).unwrap();
    for [i, j, k] in cells {
        grid.set(i, j, k, true).unwrap();
    }
    grid
}

fn score_at(scores: &[PivotScore], index: [usize; 3]) -> PivotScore {
    *scores.iter().find(|s| s.index == index).unwrap()
}

#[test]
fn single_isolated_voxel() {
    // The pivot itself is the only solid cell of its subset; it sits under the palm centre
    // (solid), so SSV = GSV = 1 and G = 1. With TSV = 120: SSV ≤ TSV and G ≥ 0.6, so
    // G_P = 1 − (120 − 1)/120 = 1/120.
    let grid = grid_with([5, 5, 1], [[2, 2, 0]]);
    let mask = cone_mask();
    let s = match_grid(&grid, &mask, &MatchParams { tsv: 120 }).unwrap();
    assert_eq!(s.len(), 1);
    assert_eq!(
        (s[0].index, s[0].ssv, s[0].gsv, s[0].g_raw),
        ([2, 2, 0], 1, 1, 1.0)
    );
    assert_eq!(s[0].graspability, 1.0 - 119.0 / 120.0);
    // TSV = 0 disables the penalty (and must not divide by zero).
    let s = match_grid(&grid, &mask, &MatchParams { tsv: 0 }).unwrap();
    assert_eq!(s[0].graspability, 1.0);
    // Too close to the border (x < half): not a pivot at all.
    assert!(match_grid(
        &grid_with([5, 5, 1], [[1, 2, 0]]),
        &mask,
        &MatchParams::default()
    )
    .unwrap()
    .is_empty());
}

#[test]
fn infinite_plane() {
    // Ground fills layer k = 1 of a 9 × 9 × 4 grid. For every pivot the void layer above and the
    // layers below are empty; layer d = 0 holds side² = 25 solid cells of which the 5 under the
    // palm footprint are mask-solid: SSV = 25, GSV = 5, G = 5/25 = 0.2 (< 0.6: no penalty).
    let grid = grid_with([9, 9, 4], (0..81).map(|n| [n % 9, n / 9, 1]));
    let s = match_grid(&grid, &cone_mask(), &MatchParams::default()).unwrap();
    assert_eq!(s.len(), 25); // i, j ∈ [2, 6]
    for p in &s {
        assert_eq!((p.ssv, p.gsv, p.g_raw, p.graspability), (25, 5, 0.2, 0.2));
    }
}

#[test]
fn hemisphere() {
    // A filled voxel hemisphere of radius 2 centred on (3, 3) in a 7 × 7 × 3 grid:
    // layer 0 = disc DC ≤ 2 (13 cells), layer 1 = DC ≤ √3 (the 3 × 3 block, 9 cells),
    // layer 2 = the centre. Pivot at the top (3, 3, 2):
    //   d = −1 (z = 3): outside the grid, 0;
    //   d = 0 (z = 2): the centre, mask-solid: SSV 1, GSV 1;
    //   d = 1 (z = 1): the 3 × 3 block, all within mask DC ≤ 2: SSV 9, GSV 9;
    //   d = 2 (z = 0): the 13-cell disc; mask-solid where DC > 1, i.e. 13 − 5 = 8: SSV 13, GSV 8.
    // SSV = 23, GSV = 18, G = 18/23.
    let mut cells = Vec::new();
    for j in 0..7usize {
        for i in 0..7usize {
            let dc2 = (i as i64 - 3).pow(2) + (j as i64 - 3).pow(2);
            if dc2 <= 4 {
                cells.push([i, j, 0]);
            }
            if dc2 <= 2 {
                cells.push([i, j, 1]);
            }
            if dc2 == 0 {
                cells.push([i, j, 2]);
            }
        }
    }
    let grid = grid_with([7, 7, 3], cells);
    let mask = cone_mask();
    let top = score_at(
        &match_grid(&grid, &mask, &MatchParams { tsv: 20 }).unwrap(),
        [3, 3, 2],
    );
    assert_eq!((top.ssv, top.gsv), (23, 18));
    assert_eq!(top.g_raw, 18.0 / 23.0);
    assert_eq!(top.graspability, 18.0 / 23.0); // SSV 23 > TSV 20: no penalty
    let top = score_at(
        &match_grid(&grid, &mask, &MatchParams { tsv: 30 }).unwrap(),
        [3, 3, 2],
    );
    assert_eq!(top.graspability, 18.0 / 23.0 - 7.0 / 30.0); // penalised by (30 − 23)/30
    let top = score_at(
        &match_grid(&grid, &mask, &MatchParams { tsv: 120 }).unwrap(),
        [3, 3, 2],
    );
    assert_eq!(top.graspability, 0.0); // 18/23 − 97/120 < 0, clamped
}

#[test]
fn sharp_spike() {
    // Ground at k = 0 over 9 × 9, a one-voxel column at (4, 4) for k = 1 … 4, grid height 6.
    let mut cells: Vec<[usize; 3]> = (0..81).map(|n| [n % 9, n / 9, 0]).collect();
    cells.extend((1..=4).map(|k| [4, 4, k]));
    let grid = grid_with([9, 9, 6], cells);
    let s = match_grid(&grid, &cone_mask(), &MatchParams { tsv: 0 }).unwrap();
    // Tip (4, 4, 4): nothing above (d = −1); d = 0 and d = 1 hit the column under the solid
    // centre (+1/+1 each); d = 2 hits the column under the ring's empty centre (+1/+0).
    // The ground (z = 0) is d = 4, below the mask. SSV 3, GSV 2, G = 2/3.
    let tip = score_at(&s, [4, 4, 4]);
    assert_eq!((tip.ssv, tip.gsv, tip.g_raw), (3, 2, 2.0 / 3.0));
    // Mid column (4, 4, 2): d = −1 sees the column above (+1/+0), d = 0 and d = 1 the column
    // (+1/+1 each), d = 2 the whole ground layer (+25, of which the 20 ring cells are solid).
    // SSV 28, GSV 22.
    let mid = score_at(&s, [4, 4, 2]);
    assert_eq!((mid.ssv, mid.gsv, mid.g_raw), (28, 22, 22.0 / 28.0));
    // Ground pivot (2, 2, 0): its void layer d = −1 contains the column cell (4, 4, 1)
    // (+1/+0); d = 0 is 25 ground cells with 5 under the palm. SSV 26, GSV 5.
    let ground = score_at(&s, [2, 2, 0]);
    assert_eq!((ground.ssv, ground.gsv), (26, 5));
    // With the default TSV the tip (G = 2/3 ≥ 0.6, SSV 3 ≤ 120) is penalised to 0.
    let s = match_grid(&grid, &cone_mask(), &MatchParams::default()).unwrap();
    assert_eq!(score_at(&s, [4, 4, 4]).graspability, 0.0);
}

#[test]
fn uncounted_cells_are_left_out() {
    // The plane again, but the mask's layer-0 corners are not counted: SSV = 25 − 4 = 21.
    let mask = cone_mask();
    let mut counted = vec![true; 75];
    for n in [0, 4, 20, 24] {
        counted[n] = false;
    }
    let mask =
        GripperMask::from_cells(5, 3, 1, mask.solid_slice().to_vec(), Some(counted)).unwrap();
    let grid = grid_with([9, 9, 4], (0..81).map(|n| [n % 9, n / 9, 1]));
    let s = match_grid(&grid, &mask, &MatchParams::default()).unwrap();
    assert!(s.iter().all(|p| p.ssv == 21 && p.gsv == 5));
}

#[test]
fn grid_smaller_than_mask_has_no_pivots() {
    let grid = grid_with([4, 9, 2], [[2, 4, 0]]);
    assert!(match_grid(&grid, &cone_mask(), &MatchParams::default())
        .unwrap()
        .is_empty());
}

#[test]
fn match_pivots_checks_and_scores_given_voxels() {
    let grid = random_grid([12, 12, 6], 0.4, 9);
    let mask = random_mask(5, 3, 2, 0.6, 0.8, 9);
    let all = match_grid(&grid, &mask, &MatchParams::default()).unwrap();
    let indices: Vec<_> = all.iter().rev().map(|s| s.index).collect();
    let again = match_pivots(&grid, &mask, &MatchParams::default(), &indices).unwrap();
    let mut again_sorted = again.clone();
    again_sorted.reverse();
    assert_same(&again_sorted, &all);
    let err = match_pivots(
        &grid,
        &mask,
        &MatchParams::default(),
        &[[2, 2, 0], [1, 5, 0]],
    );
    assert!(matches!(
        err,
        Err(MatchError::PivotOutsideClip { position: 1, .. })
    ));
    let err = match_pivots(&grid, &mask, &MatchParams::default(), &[[5, 5, 6]]);
    assert!(matches!(
        err,
        Err(MatchError::PivotOutsideClip { position: 0, .. })
    ));
}

#[test]
fn thread_count_does_not_change_the_result() {
    let grid = random_grid([120, 110, 30], 0.08, 42);
    let mask = random_mask(27, 9, 1, 0.5, 1.0, 42);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| match_grid(&grid, &mask, &MatchParams::default()).unwrap())
    };
    let one = run(1);
    let four = run(4);
    assert!(one.len() > 10_000);
    assert_same(&one, &four);
}

/// A mask made at 5 mm is refused on a 1 cm grid (typed error), accepted at its own size.
#[test]
fn a_mask_of_another_voxel_size_is_refused() {
    let params = gtd_mask::GripperParams::preset("scar-e").unwrap();
    let mask = GripperMask::generate(&params, 0.005, gtd_mask::MaskModel::Thesis, 1).unwrap();
    assert_eq!(mask.voxel_size(), Some(0.005));
    let grid = VoxelGrid::empty(glam::DVec3::ZERO, 0.01, [80, 80, 20], 1 << 20).unwrap();
    let err = gtd_matcher::match_grid(&grid, &mask, &MatchParams::default()).unwrap_err();
    assert!(
        matches!(err, gtd_matcher::MatchError::VoxelSizeMismatch { mask_voxel_size, grid_voxel_size }
            if mask_voxel_size == 0.005 && grid_voxel_size == 0.01),
        "{err}"
    );
    let err = gtd_matcher::match_pivots(&grid, &mask, &MatchParams::default(), &[]).unwrap_err();
    assert!(err.to_string().contains("0.005 m voxels"), "{err}");
    let fine = VoxelGrid::empty(glam::DVec3::ZERO, 0.005, [80, 80, 20], 1 << 20).unwrap();
    assert!(gtd_matcher::match_grid(&fine, &mask, &MatchParams::default()).is_ok());
}
