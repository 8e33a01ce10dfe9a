//! Voxel matching (SRL-GTD stage 7): scores every surface voxel by how well the terrain around it
//! fits the gripper mask — thesis Sec. 2.5.6 and Sec. 3.2.5, Eq. 3-17 (Graspability
//! `G = GSV / SSV`), Eq. 3-18 (penalty below the Threshold of Solid Voxels) and Listing A.6.
//!
//! # Definitions (docs/METHOD.md stage 7)
//! * **Pivots**: every solid voxel `p` whose x and y are at least `half` from the grid's x-y
//!   border, i.e. `half ≤ p.x < nx − half` and likewise in y (Voxel_Clip).
//! * **Subset** of `p`: x ∈ `[p.x − half, p.x + half]`, y likewise, and the layers from
//!   `z = p.z + h_add` (mask void layers `d = −h_add … −1`) down to `z = p.z − (H − 1)`; mask
//!   layer `d` faces grid layer `z = p.z − d`. Cells outside the grid are empty.
//! * **SSV**: solid grid cells of the subset where the mask cell is counted;
//!   **GSV**: those of them where the mask cell is also solid.
//! * `G = GSV / SSV` (`0` when `SSV = 0`); if `SSV ≤ TSV` and `G ≥ 0.6`,
//!   `G_P = G − (TSV − SSV)/TSV` clamped to `[0, 1]`, else `G_P = G`.
//!
//! # How it is fast
//! Grid x-rows are contiguous bits ([`gtd_voxel::VoxelGrid::words`]). The mask is flattened once
//! into a list of 64-bit row pieces with bit offsets relative to the pivot, so one pivot is a
//! branch-free loop of "two-word window, AND, popcount" (`engine::count_pivot`, the hot loop);
//! layers above or below the grid read as zero without a test. For a mask layer whose cells are
//! all counted, SSV is a box count instead of rows, and GSV either the sum of the solid mask
//! rows or, when fewer rows are void, the box count minus the void rows — for the thesis mask
//! only the palm disc and the bottom void discs need rows (54 of 270).
//! Box counts come from a sliding window: pivots are grouped by row `j`, and for the `side` grid
//! rows under a pivot group a small x-prefix table per layer (`nz·(nx + 1)` 16-bit entries)
//! makes each layer's box two lookups; moving to the next `j` adds one grid slab and removes
//! another, touching only rows that hold solid cells. Groups of rows are chunked (by pivot
//! count, independent of the thread count) and scored in parallel with rayon; all counts are
//! integers and the output order is fixed, so the result is bit-identical for any thread count.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_mask::GripperMask;
//! use gtd_matcher::{match_grid, MatchParams};
//! use gtd_voxel::VoxelGrid;
//!
//! // Flat 5 × 5 ground, a 3 × 3 × 2 mask whose palm layer (d = 0) is solid: every counted cell
//! // that touches terrain is solid, so the centre pivot has G = 9/9.
//! let mut grid = VoxelGrid::empty(DVec3::ZERO, 0.01, [5, 5, 2], 1000)?;
//! for j in 0..5 {
//!     for i in 0..5 {
//!         grid.set(i, j, 0, true)?;
//!     }
//! }
//! let solid = (0..18).map(|n| n < 9).collect();
//! let mask = GripperMask::from_cells(3, 2, 1, solid, None).expect("valid mask");
//! let scores = match_grid(&grid, &mask, &MatchParams { tsv: 0 })?;
//! assert_eq!(scores.len(), 9); // the 3 × 3 pivots at least `half = 1` from the border
//! assert!(scores.iter().all(|s| s.ssv == 9 && s.gsv == 9 && s.graspability == 1.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod engine;

use gtd_mask::GripperMask;
use gtd_voxel::VoxelGrid;

/// Default Threshold of Solid Voxels (thesis Sec. 3.2.5, Tab. 2-1).
pub const DEFAULT_TSV: u32 = 120;

/// `G` at or above which the TSV penalty applies (docs/METHOD.md stage 7).
pub const PENALTY_MIN_G: f64 = 0.6;

/// Matching parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatchParams {
    /// Threshold of Solid Voxels: subsets with `SSV ≤ tsv` (and `G ≥ 0.6`) are penalised
    /// (Eq. 3-18). `0` disables the penalty.
    pub tsv: u32,
}

impl Default for MatchParams {
    fn default() -> Self {
        Self { tsv: DEFAULT_TSV }
    }
}

/// The score of one pivot voxel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PivotScore {
    /// Voxel index `[i, j, k]` of the pivot in the grid.
    pub index: [usize; 3],
    /// Penalised Graspability `G_P` (Eq. 3-18), in `[0, 1]`.
    pub graspability: f64,
    /// Graspability `G = GSV / SSV` (Eq. 3-17), in `[0, 1]`.
    pub g_raw: f64,
    /// Subset Solid Voxels: solid grid cells of the subset under counted mask cells.
    pub ssv: u32,
    /// Gripper Solid Voxels: solid grid cells of the subset under solid mask cells.
    pub gsv: u32,
}

/// Errors of matching; each names the argument at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MatchError {
    /// A pivot passed to [`match_pivots`] is not inside the clipped region of the grid.
    #[error(
        "pivots[{position}] = {index:?} is outside the matchable region of the grid \
         (dims {dims:?}; x and y must be at least half = {half} from the border)"
    )]
    PivotOutsideClip {
        /// Position in the `pivots` slice.
        position: usize,
        /// The offending index.
        index: [usize; 3],
        /// Grid dimensions.
        dims: [usize; 3],
        /// Half side of the mask.
        half: usize,
    },
    /// The mask was made for another voxel size than the grid's: its cells would stand for
    /// other lengths than the grid's, and every score would be wrong.
    #[error(
        "the mask was made for {mask_voxel_size} m voxels, the grid has {grid_voxel_size} m \
         voxels (build the mask at the grid's voxel size)"
    )]
    VoxelSizeMismatch {
        /// The mask's voxel size \[m\].
        mask_voxel_size: f64,
        /// The grid's voxel size \[m\].
        grid_voxel_size: f64,
    },
    /// The mask has more cells than a `u32` SSV can count.
    #[error("mask of side {side} and {layers} layers (height + h_add) has more cells than u32")]
    MaskTooLarge {
        /// Mask side.
        side: usize,
        /// `height + h_add`.
        layers: usize,
    },
}

/// The penalised Graspability `G_P` of Eq. 3-18 as docs/METHOD.md stage 7 fixes it.
///
/// ```rust
/// use gtd_matcher::penalized_graspability;
/// assert_eq!(penalized_graspability(0.9, 60, 120), 0.4); // 0.9 − 60/120
/// assert_eq!(penalized_graspability(0.5, 60, 120), 0.5); // G < 0.6: no penalty
/// assert_eq!(penalized_graspability(0.9, 130, 120), 0.9); // SSV > TSV: no penalty
/// assert_eq!(penalized_graspability(0.7, 10, 120), 0.0); // clamped
/// ```
pub fn penalized_graspability(g: f64, ssv: u32, tsv: u32) -> f64 {
    // `tsv > 0` guards the division; with tsv = 0 the branch could only see ssv = 0 (G = 0).
    if tsv > 0 && ssv <= tsv && g >= PENALTY_MIN_G {
        (g - f64::from(tsv - ssv) / f64::from(tsv)).clamp(0.0, 1.0)
    } else {
        g
    }
}

/// Builds the score from the two counts (`G = 0` when `SSV = 0`).
pub fn score_from_counts(
    index: [usize; 3],
    ssv: u32,
    gsv: u32,
    params: &MatchParams,
) -> PivotScore {
    let g_raw = if ssv == 0 {
        0.0
    } else {
        f64::from(gsv) / f64::from(ssv)
    };
    PivotScore {
        index,
        graspability: penalized_graspability(g_raw, ssv, params.tsv),
        g_raw,
        ssv,
        gsv,
    }
}

/// The pivots of docs/METHOD.md stage 7 in increasing linear index: solid voxels with
/// `half ≤ i < nx − half` and `half ≤ j < ny − half`.
///
/// ```rust
/// use glam::DVec3;
/// use gtd_voxel::VoxelGrid;
/// let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [5, 5, 1], 100)?;
/// grid.set(0, 2, 0, true)?; // too close to the border for half = 1
/// grid.set(2, 2, 0, true)?;
/// assert_eq!(gtd_matcher::pivots(&grid, 1), vec![[2, 2, 0]]);
/// # Ok::<(), gtd_voxel::VoxelError>(())
/// ```
pub fn pivots(grid: &VoxelGrid, half: usize) -> Vec<[usize; 3]> {
    engine::pivots(grid, half)
}

/// Scores every pivot of `grid` (see [`pivots`]) against `mask`, sorted by pivot linear index
/// (k outermost, then j, i innermost).
///
/// A grid narrower than the mask has no pivots and gives an empty result.
///
/// # Errors
/// [`MatchError::MaskTooLarge`] when the mask has more than `u32::MAX` cells.
pub fn match_grid(
    grid: &VoxelGrid,
    mask: &GripperMask,
    params: &MatchParams,
) -> Result<Vec<PivotScore>, MatchError> {
    check_voxel_size(grid, mask)?;
    let pivots = pivots(grid, mask.half());
    engine::score_pivots(grid, mask, params, &pivots)
}

/// Refuses a mask recorded for another voxel size (relative tolerance 10⁻⁹).
fn check_voxel_size(grid: &VoxelGrid, mask: &GripperMask) -> Result<(), MatchError> {
    if let Some(m) = mask.voxel_size() {
        let g = grid.voxel_size();
        if (m - g).abs() > 1e-9 * m.abs().max(g.abs()) {
            return Err(MatchError::VoxelSizeMismatch {
                mask_voxel_size: m,
                grid_voxel_size: g,
            });
        }
    }
    Ok(())
}

/// Scores the given voxels as pivots, in the given order. The voxels need not be solid, but each
/// must lie in the clipped region (`half ≤ i < nx − half`, same for `j`, `k < nz`).
///
/// ```rust
/// use glam::DVec3;
/// use gtd_mask::GripperMask;
/// use gtd_matcher::{match_pivots, MatchParams};
/// use gtd_voxel::VoxelGrid;
/// let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [3, 3, 1], 100)?;
/// grid.set(1, 1, 0, true)?;
/// let mask = GripperMask::from_cells(3, 1, 0, vec![true; 9], None).expect("valid mask");
/// let scores = match_pivots(&grid, &mask, &MatchParams::default(), &[[1, 1, 0]])?;
/// assert_eq!((scores[0].ssv, scores[0].gsv), (1, 1));
/// assert!(match_pivots(&grid, &mask, &MatchParams::default(), &[[0, 1, 0]]).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`MatchError::PivotOutsideClip`] for a voxel outside the clipped region,
/// [`MatchError::MaskTooLarge`].
pub fn match_pivots(
    grid: &VoxelGrid,
    mask: &GripperMask,
    params: &MatchParams,
    pivots: &[[usize; 3]],
) -> Result<Vec<PivotScore>, MatchError> {
    let [nx, ny, nz] = grid.dims();
    check_voxel_size(grid, mask)?;
    let half = mask.half();
    for (position, &index) in pivots.iter().enumerate() {
        let [i, j, k] = index;
        let inside = i >= half && i + half < nx && j >= half && j + half < ny && k < nz;
        if !inside {
            return Err(MatchError::PivotOutsideClip {
                position,
                index,
                dims: grid.dims(),
                half,
            });
        }
    }
    engine::score_pivots(grid, mask, params, pivots)
}
