//! The mask as a dense 3-D boolean array: the contract between `gtd-mask` and `gtd-matcher`.

use crate::MaskError;

/// A gripper mask: a `side × side × height` boolean array indexed `(x, y, d)`, where `d` is the
/// depth below the pivot layer (`d = 0` is the pivot's layer, the palm end), plus `h_add` void
/// layers above the pivot (`d = −1 … −h_add`), which are never solid but always counted.
///
/// `counted` marks cells that take part in matching at all; a cell that is not counted is left
/// out of both SSV and GSV (the option of thesis Sec. 5.1.2). For the `thesis` model every cell
/// is counted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GripperMask {
    side: usize,
    height: usize,
    h_add: usize,
    /// Row-major: index `x + side * (y + side * d)`.
    solid: Vec<bool>,
    /// Same layout as `solid`.
    counted: Vec<bool>,
    /// Bits of the voxel edge \[m\] the mask was made for (`None`: not known, e.g. a bare cell
    /// list); bits so that the mask stays `Eq`.
    voxel_size_bits: Option<u64>,
}

impl GripperMask {
    /// Builds a mask from its cells (layout `x + side * (y + side * d)`, `d = 0 … height−1`).
    /// `counted = None` counts every cell.
    ///
    /// # Errors
    /// [`MaskError::Shape`] when `side` is even or zero, `height` is zero, or a vector has the
    /// wrong length; `side`/`height` above 4096 are refused to bound the allocation.
    pub fn from_cells(
        side: usize,
        height: usize,
        h_add: usize,
        solid: Vec<bool>,
        counted: Option<Vec<bool>>,
    ) -> Result<Self, MaskError> {
        if side == 0 || side % 2 == 0 || side > 4096 {
            return Err(MaskError::Shape(format!(
                "side must be odd and in 1..=4095, got {side}"
            )));
        }
        if height == 0 || height > 4096 {
            return Err(MaskError::Shape(format!(
                "height must be in 1..=4096, got {height}"
            )));
        }
        if h_add > 4096 {
            return Err(MaskError::Shape(format!(
                "h_add must be at most 4096, got {h_add}"
            )));
        }
        let cells = side * side * height;
        if solid.len() != cells {
            return Err(MaskError::Shape(format!(
                "solid has {} cells, side²·height is {cells}",
                solid.len()
            )));
        }
        let counted = match counted {
            Some(c) if c.len() != cells => {
                return Err(MaskError::Shape(format!(
                    "counted has {} cells, side²·height is {cells}",
                    c.len()
                )))
            }
            Some(c) => c,
            None => vec![true; cells],
        };
        Ok(Self {
            side,
            height,
            h_add,
            solid,
            counted,
            voxel_size_bits: None,
        })
    }

    /// The voxel edge \[m\] this mask was made for, when known ([`GripperMask::generate`]
    /// records it; a voxel list does not know it until [`GripperMask::with_voxel_size`]).
    /// A matcher refuses a grid of another voxel size.
    pub fn voxel_size(&self) -> Option<f64> {
        self.voxel_size_bits.map(f64::from_bits)
    }

    /// The same mask, recorded as made for voxels of `voxel_size` metres.
    ///
    /// ```rust
    /// let mask = gtd_mask::GripperMask::from_cells(1, 1, 0, vec![true], None)?;
    /// assert_eq!(mask.voxel_size(), None);
    /// assert_eq!(mask.with_voxel_size(0.01).voxel_size(), Some(0.01));
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    pub fn with_voxel_size(mut self, voxel_size: f64) -> Self {
        self.voxel_size_bits = Some(voxel_size.to_bits());
        self
    }

    /// Edge length of a layer in voxels (odd).
    pub fn side(&self) -> usize {
        self.side
    }
    /// `(side − 1) / 2`: the pivot sits at `(half, half, 0)`.
    pub fn half(&self) -> usize {
        self.side / 2
    }
    /// Number of layers at and below the pivot (H).
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of void layers above the pivot (H_add).
    pub fn h_add(&self) -> usize {
        self.h_add
    }
    /// The same mask with another number of void layers above the pivot.
    pub fn with_h_add(mut self, h_add: usize) -> Self {
        self.h_add = h_add;
        self
    }

    fn index(&self, x: i64, y: i64, d: i64) -> Option<usize> {
        let s = self.side as i64;
        if x < 0 || y < 0 || x >= s || y >= s || d < 0 || d >= self.height as i64 {
            return None;
        }
        Some((x + s * (y + s * d)) as usize)
    }

    /// Whether mask cell `(x, y, d)` is solid; `d < 0` (void layers) and cells outside are not.
    pub fn is_solid(&self, x: i64, y: i64, d: i64) -> bool {
        self.index(x, y, d).is_some_and(|i| self.solid[i])
    }

    /// Whether cell `(x, y, d)` takes part in SSV and GSV. Void layers `−h_add ≤ d < 0` are
    /// counted; cells outside the mask's extent are not.
    pub fn is_counted(&self, x: i64, y: i64, d: i64) -> bool {
        let s = self.side as i64;
        if d < 0 {
            return d >= -(self.h_add as i64) && (0..s).contains(&x) && (0..s).contains(&y);
        }
        self.index(x, y, d).is_some_and(|i| self.counted[i])
    }

    /// Solid cells (void layers have none).
    pub fn solid_count(&self) -> usize {
        self.solid.iter().filter(|&&b| b).count()
    }

    /// Solid cells per layer, `d = 0 … height−1`.
    pub fn layer_solid_counts(&self) -> Vec<usize> {
        let layer = self.side * self.side;
        self.solid
            .chunks(layer)
            .map(|c| c.iter().filter(|&&b| b).count())
            .collect()
    }

    /// The solid cells as `(x, y, d)`, in layout order.
    pub fn solid_cells(&self) -> Vec<(usize, usize, usize)> {
        let s = self.side;
        (0..self.solid.len())
            .filter(|&i| self.solid[i])
            .map(|i| (i % s, (i / s) % s, i / (s * s)))
            .collect()
    }

    /// Raw solid cells, layout `x + side * (y + side * d)`.
    pub fn solid_slice(&self) -> &[bool] {
        &self.solid
    }
    /// Raw counted cells, same layout as [`Self::solid_slice`].
    pub fn counted_slice(&self) -> &[bool] {
        &self.counted
    }
}
