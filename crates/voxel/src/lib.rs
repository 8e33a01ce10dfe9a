//! Voxel grid (SRL-GTD stage 5): turns a point cloud into a bit-packed occupancy grid, the
//! "Voxelized Terrain Array" of thesis Sec. 2.5.4 and Sec. 3.2.3 (Listing A.4).
//!
//! The grid's origin is the per-axis minimum of the cloud, its dimensions are
//! `floor((max − min) / cs) + 1` per axis, and a point lands in voxel `floor((p − min) / cs)`, so a
//! point exactly on a voxel boundary lands in the upper voxel. Listing A.4 adds `cs/4` in the wrong
//! unit; that offset is deliberately not copied (see `docs/METHOD.md`, stage 5).
//!
//! A grid larger than a configured cell budget is refused with [`VoxelError::BudgetExceeded`],
//! which names the requested dimensions, before anything is allocated.
//!
//! # Layout
//! One bit per cell, no row padding: cell `(i, j, k)` has the linear index
//! `n = i + nx·(j + ny·k)` and is bit `n % 64` (least significant first) of word `n / 64` of
//! [`VoxelGrid::words`]. The unused high bits of the last word are always zero. Storage is
//! therefore `ceil(nx·ny·nz / 64)` words, i.e. 1 bit per cell plus less than one word.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_voxel::{VoxelGrid, DEFAULT_CELL_BUDGET};
//!
//! let points = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.025, 0.0, 0.01)];
//! let grid = VoxelGrid::from_points(&points, 0.01, DEFAULT_CELL_BUDGET)?;
//! assert_eq!(grid.dims(), [3, 1, 2]);
//! assert!(grid.get(0, 0, 0) && grid.get(2, 0, 1));
//! assert_eq!(grid.solid_count(), 2);
//! # Ok::<(), gtd_voxel::VoxelError>(())
//! ```

use bitvec::prelude::{BitSlice, BitVec, Lsb0};
use glam::DVec3;

/// Default cell budget: 2³³ cells (1 GiB of occupancy bits).
pub const DEFAULT_CELL_BUDGET: u64 = 1 << 33;

/// Default voxel edge length (thesis scenarios 2–4): 1 cm.
pub const DEFAULT_VOXEL_SIZE: f64 = 0.01;

/// Errors of grid construction and access; each names the parameter or field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoxelError {
    /// `points` is empty, so there is no extent to build a grid over.
    #[error("points: the cloud is empty, a voxel grid needs at least one point")]
    EmptyCloud,
    /// A coordinate of `points[index]` is NaN or infinite.
    #[error("points[{index}] is not finite: {point}")]
    NonFinitePoint {
        /// Position of the offending point in the input slice.
        index: usize,
        /// The offending point.
        point: DVec3,
    },
    /// `voxel_size` is zero, negative or not finite.
    #[error("voxel_size must be finite and > 0, got {0}")]
    InvalidVoxelSize(f64),
    /// `origin` has a non-finite coordinate.
    #[error("origin is not finite: {0}")]
    NonFiniteOrigin(DVec3),
    /// The grid would have more cells than `cell_budget` (or more than can be addressed).
    /// Dimensions too large for `u64` are reported as `u64::MAX`.
    #[error(
        "voxel grid of {} × {} × {} cells exceeds the cell budget of {budget} cells \
         (cell_budget; use a larger voxel_size or crop the cloud)",
        dims[0], dims[1], dims[2]
    )]
    BudgetExceeded {
        /// Requested dimensions `[nx, ny, nz]`.
        dims: [u64; 3],
        /// The budget in force.
        budget: u64,
    },
    /// The allocator refused the occupancy storage.
    #[error("voxel grid of {cells} cells: the occupancy storage could not be allocated")]
    AllocationFailed {
        /// Cells requested.
        cells: u64,
    },
    /// A voxel index passed to [`VoxelGrid::set`] lies outside the grid.
    #[error("voxel index {index:?} is outside the grid of dims {dims:?}")]
    IndexOutOfRange {
        /// The offending index `[i, j, k]`.
        index: [usize; 3],
        /// The grid's dimensions.
        dims: [usize; 3],
    },
}

/// Bit-packed occupancy grid. See the [crate docs](crate) for the memory layout.
#[derive(Clone, PartialEq)]
pub struct VoxelGrid {
    origin: DVec3,
    voxel_size: f64,
    dims: [usize; 3],
    bits: BitVec<u64, Lsb0>,
}

impl std::fmt::Debug for VoxelGrid {
    // A derived Debug would print every cell; a summary is what a log needs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VoxelGrid")
            .field("origin", &self.origin)
            .field("voxel_size", &self.voxel_size)
            .field("dims", &self.dims)
            .field("solid_count", &self.solid_count())
            .finish()
    }
}

fn check_voxel_size(voxel_size: f64) -> Result<(), VoxelError> {
    if voxel_size.is_finite() && voxel_size > 0.0 {
        Ok(())
    } else {
        Err(VoxelError::InvalidVoxelSize(voxel_size))
    }
}

/// Cell count of `dims` if it fits within `budget` and the addressable bit range.
fn checked_cells(dims: [u64; 3], budget: u64) -> Result<usize, VoxelError> {
    let exceeded = VoxelError::BudgetExceeded { dims, budget };
    let cells = dims[0]
        .checked_mul(dims[1])
        .and_then(|c| c.checked_mul(dims[2]))
        .ok_or_else(|| exceeded.clone())?;
    // bitvec cannot address more than `MAX_BITS`; treat that as part of the budget.
    let limit = budget.min(BitSlice::<u64, Lsb0>::MAX_BITS as u64);
    if cells > limit {
        return Err(exceeded);
    }
    usize::try_from(cells).map_err(|_| exceeded)
}

/// Number of voxels along one axis for an extent, saturating at `u64::MAX`.
fn axis_dim(extent: f64, voxel_size: f64) -> u64 {
    // `as` saturates (and maps NaN to 0, impossible here: extent ≥ 0, voxel_size > 0).
    let steps = (extent / voxel_size).floor();
    (steps as u64).saturating_add(1)
}

impl VoxelGrid {
    /// Voxelizes `points` (docs/METHOD.md stage 5): origin = per-axis minimum, dims =
    /// `floor((max − min)/voxel_size) + 1`, point `p` sets voxel `floor((p − min)/voxel_size)`.
    ///
    /// ```rust
    /// use glam::DVec3;
    /// use gtd_voxel::VoxelGrid;
    /// // 0.5 is exactly one voxel above the minimum: a boundary point goes to the upper voxel.
    /// let grid = VoxelGrid::from_points(&[DVec3::ZERO, DVec3::new(0.5, 0.0, 0.0)], 0.5, 1000)?;
    /// assert_eq!(grid.dims(), [2, 1, 1]);
    /// assert_eq!(grid.iter_solid().collect::<Vec<_>>(), vec![[0, 0, 0], [1, 0, 0]]);
    /// # Ok::<(), gtd_voxel::VoxelError>(())
    /// ```
    ///
    /// # Errors
    /// [`VoxelError::EmptyCloud`], [`VoxelError::NonFinitePoint`],
    /// [`VoxelError::InvalidVoxelSize`], [`VoxelError::BudgetExceeded`] (checked before any
    /// allocation, including dimension products that overflow `u64`),
    /// [`VoxelError::AllocationFailed`].
    pub fn from_points(
        points: &[DVec3],
        voxel_size: f64,
        cell_budget: u64,
    ) -> Result<Self, VoxelError> {
        check_voxel_size(voxel_size)?;
        let first = points.first().ok_or(VoxelError::EmptyCloud)?;
        let mut min = *first;
        let mut max = *first;
        for (index, &point) in points.iter().enumerate() {
            if !point.is_finite() {
                return Err(VoxelError::NonFinitePoint { index, point });
            }
            min = min.min(point);
            max = max.max(point);
        }
        let extent = max - min;
        let dims = [
            axis_dim(extent.x, voxel_size),
            axis_dim(extent.y, voxel_size),
            axis_dim(extent.z, voxel_size),
        ];
        let cells = checked_cells(dims, cell_budget)?;
        // checked_cells proved the product fits in usize, so each factor does too.
        let dims_usize = dims.map(|d| d as usize);
        let mut grid = Self::allocate(min, voxel_size, dims_usize, cells)?;
        for &point in points {
            // Same arithmetic as the dims, so the maximum lands in the last voxel; `min`
            // guards against any rounding surprise anyway.
            let rel = (point - min) / voxel_size;
            let index = [
                (rel.x.floor() as usize).min(dims_usize[0] - 1),
                (rel.y.floor() as usize).min(dims_usize[1] - 1),
                (rel.z.floor() as usize).min(dims_usize[2] - 1),
            ];
            let n = index[0] + dims_usize[0] * (index[1] + dims_usize[1] * index[2]);
            grid.bits.set(n, true);
        }
        Ok(grid)
    }

    /// An all-empty grid with the given geometry.
    ///
    /// ```rust
    /// use glam::DVec3;
    /// use gtd_voxel::VoxelGrid;
    /// let mut grid = VoxelGrid::empty(DVec3::ZERO, 0.01, [4, 3, 2], 1 << 20)?;
    /// grid.set(3, 2, 1, true)?;
    /// assert_eq!(grid.iter_solid().collect::<Vec<_>>(), vec![[3, 2, 1]]);
    /// # Ok::<(), gtd_voxel::VoxelError>(())
    /// ```
    ///
    /// # Errors
    /// [`VoxelError::InvalidVoxelSize`], [`VoxelError::NonFiniteOrigin`],
    /// [`VoxelError::BudgetExceeded`] (before allocating), [`VoxelError::AllocationFailed`].
    pub fn empty(
        origin: DVec3,
        voxel_size: f64,
        dims: [usize; 3],
        cell_budget: u64,
    ) -> Result<Self, VoxelError> {
        check_voxel_size(voxel_size)?;
        if !origin.is_finite() {
            return Err(VoxelError::NonFiniteOrigin(origin));
        }
        let cells = checked_cells(dims.map(|d| d as u64), cell_budget)?;
        Self::allocate(origin, voxel_size, dims, cells)
    }

    fn allocate(
        origin: DVec3,
        voxel_size: f64,
        dims: [usize; 3],
        cells: usize,
    ) -> Result<Self, VoxelError> {
        let n_words = cells.div_ceil(64);
        let mut words: Vec<u64> = Vec::new();
        words
            .try_reserve_exact(n_words)
            .map_err(|_| VoxelError::AllocationFailed {
                cells: cells as u64,
            })?;
        words.resize(n_words, 0);
        let mut bits = BitVec::from_vec(words);
        bits.truncate(cells);
        Ok(Self {
            origin,
            voxel_size,
            dims,
            bits,
        })
    }

    /// `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// World position of the grid's minimum corner (corner of voxel `[0, 0, 0]`).
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// Voxel edge length (m).
    pub fn voxel_size(&self) -> f64 {
        self.voxel_size
    }

    /// Total number of cells, `nx·ny·nz`.
    pub fn cell_count(&self) -> usize {
        self.bits.len()
    }

    /// Linear index `i + nx·(j + ny·k)` of a cell, `None` outside the grid.
    pub fn linear_index(&self, i: usize, j: usize, k: usize) -> Option<usize> {
        let [nx, ny, nz] = self.dims;
        (i < nx && j < ny && k < nz).then(|| i + nx * (j + ny * k))
    }

    /// Whether cell `(i, j, k)` is solid; indices outside the grid read as empty.
    pub fn get(&self, i: usize, j: usize, k: usize) -> bool {
        self.linear_index(i, j, k)
            .and_then(|n| self.bits.get(n).map(|b| *b))
            .unwrap_or(false)
    }

    /// Like [`Self::get`] with signed indices, for offsets that may fall below zero
    /// (negative = outside = empty).
    pub fn get_signed(&self, i: i64, j: i64, k: i64) -> bool {
        match (usize::try_from(i), usize::try_from(j), usize::try_from(k)) {
            (Ok(i), Ok(j), Ok(k)) => self.get(i, j, k),
            _ => false,
        }
    }

    /// Sets cell `(i, j, k)`.
    ///
    /// # Errors
    /// [`VoxelError::IndexOutOfRange`] when the index is outside the grid.
    pub fn set(&mut self, i: usize, j: usize, k: usize, value: bool) -> Result<(), VoxelError> {
        let n = self
            .linear_index(i, j, k)
            .ok_or(VoxelError::IndexOutOfRange {
                index: [i, j, k],
                dims: self.dims,
            })?;
        self.bits.set(n, value);
        Ok(())
    }

    /// Number of solid cells.
    pub fn solid_count(&self) -> usize {
        // Unused bits of the last word are kept zero, so whole-word popcounts are exact.
        self.words().iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The solid cells in increasing linear index: `k` outermost, then `j`, `i` innermost.
    pub fn iter_solid(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let [nx, ny, _] = self.dims;
        self.words().iter().enumerate().flat_map(move |(w, &word)| {
            SetBits(word).map(move |bit| {
                let n = w * 64 + bit;
                [n % nx, (n / nx) % ny, n / (nx * ny)]
            })
        })
    }

    /// Centre of voxel `index`: `origin + (index + 0.5)·voxel_size` (not range-checked).
    pub fn centre(&self, index: [usize; 3]) -> DVec3 {
        let idx = DVec3::new(index[0] as f64, index[1] as f64, index[2] as f64);
        self.origin + (idx + 0.5) * self.voxel_size
    }

    /// Voxel containing `p` (`floor((p − origin)/voxel_size)`), `None` outside the grid or for
    /// a non-finite `p`.
    pub fn index_of(&self, p: DVec3) -> Option<[usize; 3]> {
        let rel = ((p - self.origin) / self.voxel_size).floor();
        if !rel.is_finite() || rel.min_element() < 0.0 {
            return None;
        }
        let index = [rel.x as usize, rel.y as usize, rel.z as usize];
        self.linear_index(index[0], index[1], index[2])
            .map(|_| index)
    }

    /// Raw occupancy words (layout in the [crate docs](crate)): bit `n % 64` of word `n / 64` is
    /// cell `n = i + nx·(j + ny·k)`; bits past the last cell are zero.
    pub fn words(&self) -> &[u64] {
        self.bits.as_raw_slice()
    }

    /// The occupancy as a bit slice indexed by linear index.
    pub fn bits(&self) -> &BitSlice<u64, Lsb0> {
        &self.bits
    }
}

/// Positions of the set bits of a word, lowest first.
struct SetBits(u64);

impl Iterator for SetBits {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let bit = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(bit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn boundary_point_lands_in_upper_voxel() {
        // 0.25 and 0.5 are exact in binary, so (p − min)/cs is exactly 1.0 and 2.0.
        let points = [DVec3::ZERO, DVec3::new(0.25, 0.5, 0.25)];
        let grid = VoxelGrid::from_points(&points, 0.25, 1000).unwrap();
        assert_eq!(grid.dims(), [2, 3, 2]);
        assert!(grid.get(1, 2, 1));
        assert!(!grid.get(0, 1, 0));
        assert_eq!(grid.index_of(DVec3::new(0.25, 0.25, 0.0)), Some([1, 1, 0]));
    }

    #[test]
    fn budget_error_on_overflowing_dims_before_allocation() {
        // 2⁶⁴ cells would abort the process if allocated; the error must come first.
        let points = [DVec3::ZERO, DVec3::splat(1.0)];
        // cs = 2⁻²² is exact: 4 194 305 voxels per axis, 7.4·10¹⁹ cells > u64::MAX.
        let err =
            VoxelGrid::from_points(&points, 1.0 / f64::from(1u32 << 22), u64::MAX).unwrap_err();
        let VoxelError::BudgetExceeded { dims, budget } = err.clone() else {
            panic!("expected BudgetExceeded, got {err:?}");
        };
        assert_eq!(budget, u64::MAX);
        assert_eq!(dims, [4_194_305; 3]);
        assert!(
            err.to_string().contains("4194305 × 4194305 × 4194305"),
            "{err}"
        );

        let err = VoxelGrid::empty(DVec3::ZERO, 1.0, [1 << 32, 1 << 32, 2], u64::MAX).unwrap_err();
        assert!(matches!(err, VoxelError::BudgetExceeded { .. }));
        // Tiny voxels: the per-axis count itself saturates.
        let err = VoxelGrid::from_points(&points, 1e-300, u64::MAX).unwrap_err();
        assert!(matches!(
            err,
            VoxelError::BudgetExceeded {
                dims: [u64::MAX, _, _],
                ..
            }
        ));
    }

    #[test]
    fn budget_is_inclusive() {
        let grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [4, 5, 6], 120).unwrap();
        assert_eq!(grid.cell_count(), 120);
        let err = VoxelGrid::empty(DVec3::ZERO, 1.0, [4, 5, 6], 119).unwrap_err();
        assert!(err.to_string().contains("4 × 5 × 6"), "{err}");
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert_eq!(
            VoxelGrid::from_points(&[], 0.01, 10),
            Err(VoxelError::EmptyCloud)
        );
        for cs in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = VoxelGrid::from_points(&[DVec3::ZERO], cs, 10).unwrap_err();
            assert!(matches!(err, VoxelError::InvalidVoxelSize(_)));
            assert!(err.to_string().contains("voxel_size"));
        }
        let points = [DVec3::ZERO, DVec3::new(0.0, f64::NAN, 0.0)];
        let err = VoxelGrid::from_points(&points, 0.01, 10).unwrap_err();
        assert!(matches!(err, VoxelError::NonFinitePoint { index: 1, .. }));
        assert!(err.to_string().contains("points[1]"));
        let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, [2, 2, 2], 8).unwrap();
        assert!(matches!(
            grid.set(2, 0, 0, true),
            Err(VoxelError::IndexOutOfRange { .. })
        ));
        assert!(VoxelGrid::empty(DVec3::NAN, 1.0, [1, 1, 1], 8).is_err());
    }

    #[test]
    fn single_point_grid() {
        let grid = VoxelGrid::from_points(&[DVec3::new(1.0, 2.0, 3.0)], 0.01, 1).unwrap();
        assert_eq!(grid.dims(), [1, 1, 1]);
        assert_eq!(grid.solid_count(), 1);
        assert_eq!(grid.centre([0, 0, 0]), DVec3::new(1.005, 2.005, 3.005));
    }

    #[test]
    fn out_of_range_reads_are_empty() {
        let grid = VoxelGrid::from_points(&[DVec3::ZERO], 1.0, 1).unwrap();
        assert!(grid.get(0, 0, 0));
        assert!(!grid.get(1, 0, 0) && !grid.get(0, 1, 0) && !grid.get(0, 0, 1));
        assert!(!grid.get_signed(-1, 0, 0));
        assert!(grid.get_signed(0, 0, 0));
        assert_eq!(grid.index_of(DVec3::splat(-0.5)), None);
        assert_eq!(grid.index_of(DVec3::splat(f64::NAN)), None);
    }

    fn cloud() -> impl Strategy<Value = Vec<DVec3>> {
        proptest::collection::vec(
            (-2.0..2.0f64, -2.0..2.0f64, -0.5..0.5f64).prop_map(|(x, y, z)| DVec3::new(x, y, z)),
            1..300,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn from_points_round_trip(points in cloud(), cs in 0.05..0.5f64) {
            let grid = VoxelGrid::from_points(&points, cs, DEFAULT_CELL_BUDGET).unwrap();
            for &p in &points {
                let idx = grid.index_of(p).unwrap();
                prop_assert!(grid.get(idx[0], idx[1], idx[2]));
                // The voxel's centre is within half a voxel of the point on every axis.
                let d = (grid.centre(idx) - p).abs();
                prop_assert!(d.max_element() <= cs * 0.5 + 1e-9);
            }
            prop_assert!(grid.solid_count() <= points.len());
            prop_assert!(grid.solid_count() >= 1);
            let solid: Vec<_> = grid.iter_solid().collect();
            prop_assert_eq!(solid.len(), grid.solid_count());
            // Strictly increasing linear index, and every listed voxel holds a point.
            let lin: Vec<_> =
                solid.iter().map(|s| grid.linear_index(s[0], s[1], s[2]).unwrap()).collect();
            prop_assert!(lin.windows(2).all(|w| w[0] < w[1]));
            for s in &solid {
                prop_assert!(points.iter().any(|&p| grid.index_of(p) == Some(*s)));
            }
            // The minimum corner is the origin.
            let min = points.iter().fold(DVec3::INFINITY, |m, &p| m.min(p));
            prop_assert_eq!(grid.origin(), min);
        }

        #[test]
        fn set_get_agree(dims in proptest::array::uniform3(1usize..20), cells in proptest::collection::vec(any::<(u8, u8, u8)>(), 0..50)) {
            let mut grid = VoxelGrid::empty(DVec3::ZERO, 1.0, dims, 1 << 20).unwrap();
            let mut expected = std::collections::BTreeSet::new();
            for (a, b, c) in cells {
                let idx = [a as usize % dims[0], b as usize % dims[1], c as usize % dims[2]];
                grid.set(idx[0], idx[1], idx[2], true).unwrap();
                expected.insert([idx[2], idx[1], idx[0]]);
            }
            let got: Vec<_> = grid.iter_solid().collect();
            let want: Vec<_> = expected.iter().map(|x| [x[2], x[1], x[0]]).collect();
            prop_assert_eq!(got, want);
        }
    }
}
