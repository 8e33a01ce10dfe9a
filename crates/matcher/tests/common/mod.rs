//! The plain reference matcher shared by the integration tests.
#![allow(dead_code)] // each test crate uses a different subset

use gtd_mask::GripperMask;
use gtd_matcher::PivotScore;
use gtd_voxel::VoxelGrid;

/// docs/METHOD.md stage 7 written as directly as possible: every pivot, every mask cell, `grid.get`.
pub fn reference(grid: &VoxelGrid, mask: &GripperMask, tsv: u32) -> Vec<PivotScore> {
    let [nx, ny, _] = grid.dims();
    let half = mask.half();
    let pivots: Vec<[usize; 3]> = grid
        .iter_solid()
        .filter(|&[i, j, _]| i >= half && i + half < nx && j >= half && j + half < ny)
        .collect();
    reference_at(grid, mask, tsv, &pivots)
}

/// The reference score of the given pivots.
pub fn reference_at(
    grid: &VoxelGrid,
    mask: &GripperMask,
    tsv: u32,
    pivots: &[[usize; 3]],
) -> Vec<PivotScore> {
    let half = mask.half();
    let side = mask.side() as i64;
    let mut out = Vec::new();
    for &[i, j, k] in pivots {
        let (mut ssv, mut gsv) = (0u32, 0u32);
        for d in -(mask.h_add() as i64)..mask.height() as i64 {
            for y in 0..side {
                for x in 0..side {
                    let gx = i as i64 - half as i64 + x;
                    let gy = j as i64 - half as i64 + y;
                    let gz = k as i64 - d;
                    if grid.get_signed(gx, gy, gz) && mask.is_counted(x, y, d) {
                        ssv += 1;
                        if mask.is_solid(x, y, d) {
                            gsv += 1;
                        }
                    }
                }
            }
        }
        let g = if ssv == 0 {
            0.0
        } else {
            gsv as f64 / ssv as f64
        };
        let gp = if ssv <= tsv && g >= 0.6 {
            (g - (tsv - ssv) as f64 / tsv as f64).clamp(0.0, 1.0)
        } else {
            g
        };
        out.push(PivotScore {
            index: [i, j, k],
            graspability: gp,
            g_raw: g,
            ssv,
            gsv,
        });
    }
    out
}

/// Bit-exact comparison (f64 `==` would let −0.0 = 0.0 pass).
pub fn assert_same(fast: &[PivotScore], slow: &[PivotScore]) {
    assert_eq!(fast.len(), slow.len());
    for (f, s) in fast.iter().zip(slow) {
        assert_eq!((f.index, f.ssv, f.gsv), (s.index, s.ssv, s.gsv));
        assert_eq!(f.g_raw.to_bits(), s.g_raw.to_bits(), "G at {:?}", f.index);
        assert_eq!(
            f.graspability.to_bits(),
            s.graspability.to_bits(),
            "G_P at {:?}",
            f.index
        );
    }
}
