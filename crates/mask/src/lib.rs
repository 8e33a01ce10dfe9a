//! Gripper mask (SRL-GTD stage 6): turns a gripper's geometry into the 3-D boolean array of the
//! cells its spine tips can reach around a pivot voxel, the "Gripper Mask" against which the
//! matcher scores every terrain voxel (thesis Sec. 2.5.5 and 3.2.4, Tab. 3-2, Eq. 3-6 … 3-16,
//! Listing A.5; the cylindrical alternative of Sec. 5.1.1 / 5.1.2, Eq. 5-1 and 5-2).
//!
//! 1. [`GripperParams`] holds the geometry in millimetres and degrees (Tab. 3-2), with the
//!    presets `scar-e`, `hubrobo` and `limbero` ([`GripperParams::preset`]).
//! 2. [`dimensions`] converts it to voxels by R_voxel = 1/(cs·1000) (Eq. 3-15), rounding half
//!    away from zero (docs/METHOD.md; Eq. 3-16's floor is not what produced the thesis results): the
//!    half side (Eq. 3-6), the height H (Eq. 3-7), the palm radius R_T (Eq. 3-8), the clearance
//!    H_cl (Eq. 3-9) and the bottom void radius R_B (Eq. 3-10), the derived ones computed in mm
//!    first.
//! 3. [`GripperMask::generate`] fills the array with [`MaskModel::Thesis`] (docs/METHOD.md's reading of
//!    Listing A.5, Eq. 3-11, 3-12, 3-14) or [`MaskModel::Cylindrical`] (Eq. 5-1, 5-2), and adds
//!    `h_add` void layers above the pivot (`extra_sheet`, Sec. 3.2.4).
//!
//! The mask is indexed `(x, y, d)` with `d` the depth below the pivot layer: `d = 0` is the
//! layer of the pivot, the palm end, and the pivot is the centre cell `(half, half, 0)` of an odd
//! `side × side` layer. Cells are stored at `x + side·(y + side·d)`.
//!
//! ```rust
//! use gtd_mask::{GripperMask, GripperParams, MaskModel};
//!
//! let params = GripperParams::preset("scar-e")?;
//! let mask = GripperMask::generate(&params, 0.01, MaskModel::default(), 1)?;
//! assert_eq!((mask.side(), mask.height()), (27, 9));
//! assert_eq!(mask.layer_solid_counts(), vec![49, 729, 729, 729, 700, 680, 660, 660, 648]);
//! println!("{}", mask.ascii_slices());
//! # Ok::<(), gtd_mask::MaskError>(())
//! ```
//!
//! # Voxel lists
//! A mask can also be loaded from a list of its solid voxels, so that any other gripper can be
//! used ([`GripperMask::from_voxel_csv`]), and exported ([`GripperMask::to_voxel_csv`]):
//!
//! * One cell per line: `x,y,d` (integers, spaces around fields allowed) is a solid cell. An
//!   optional fourth field marks cells left out of SSV and GSV: `x,y,d,uncounted` is a void
//!   cell that is not counted, `x,y,d,solid-uncounted` a solid one; `x,y,d,solid` is the same
//!   as `x,y,d`. Cells not listed are void and counted.
//! * Blank lines and lines starting with `#` are ignored, except the directive
//!   `# gtd-mask side=S height=H`, which fixes the dimensions instead of inferring them.
//! * The first non-comment line may be a header (e.g. `x,y,d` or `x,y,z`): it is skipped when
//!   its first field is not a number.
//!
//! Without the directive the dimensions are inferred: `height = max d + 1` and
//! `side = max(max x, max y) + 1`. The pivot must sit at the centre cell, so the inferred side
//! must be odd: an even extent cannot be centred without shifting the mask by half a voxel and is
//! refused (state the intended odd side with the directive instead).
//!
//! Coordinates are 0-based with `d` pointing down by default; [`VoxelCsvOptions`] reads 1-based
//! subscripts and "z up" exports such as the SRL reference code's (`SRL_REFERENCE`: 0-based,
//! the palm layer is the highest `z`).
//!
//! # Interpretations
//! * Thesis model: exactly docs/METHOD.md stage 6. The cone counts the depth from the palm,
//!   R_g(d) = R_T + (half − R_T)·d/H_cl, so the palm layer admits only the palm footprint and
//!   there is no division when H_cl = 0 (no cone layer). Eq. 3-12 is read as its footnote
//!   defines it (half chord of a circle of radius R_B at height h).
//! * Cylindrical model: Sec. 5.1.1 names three radii but prints two; the third is taken to be
//!   the inner unreachable radius of the current design (the bottom void is kept). Eq. 5-1 and
//!   5-2 are evaluated with z = d and all lengths in voxels.
//! * R_u,t (Eq. 3-13) is only needed for opening angles beyond 90°, which
//!   [`GripperParams::validate`] refuses; D_S, R_os and D_os therefore do not shape the mask.
#![forbid(unsafe_code)]

mod dims;
mod grid;
mod inspect;
mod model;
mod params;
mod voxel_list;

pub use dims::{dimensions, MaskDimensions, MAX_HEIGHT, MAX_MASK_CELLS, MAX_SIDE};
pub use grid::GripperMask;
pub use model::{MaskModel, MODEL_NAMES};
pub use params::{preset_name, GripperParams, PRESET_NAMES};
pub use voxel_list::{DepthAxis, VoxelCsvOptions};

/// Errors of mask construction; each names the parameter or field at fault.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum MaskError {
    /// The cell arrays do not describe a valid mask.
    #[error("invalid mask shape: {0}")]
    Shape(String),
    /// A gripper parameter is out of its domain.
    #[error("invalid gripper parameter: {reason}")]
    InvalidParameter {
        /// The [`GripperParams`] field at fault.
        parameter: &'static str,
        /// What is wrong, naming the field, its thesis symbol and value.
        reason: String,
    },
    /// The voxel size cannot produce a usable mask (non-positive, too coarse or too fine).
    #[error("invalid voxel size: {0}")]
    VoxelSize(String),
    /// [`GripperParams::preset`] was asked for a name it does not know.
    #[error("unknown gripper preset `{name}`; valid names: {valid}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The valid names, comma separated.
        valid: String,
    },
    /// [`MaskModel::parse`] was asked for a name it does not know.
    #[error("unknown mask model `{name}`; valid names: {valid}")]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The valid names, comma separated.
        valid: String,
    },
    /// A line of a voxel list is malformed or inconsistent.
    #[error("voxel list line {line}: {reason}")]
    Csv {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A voxel list as a whole does not describe a mask (no cells, bad directive, too large).
    #[error("voxel list: {0}")]
    CsvLayout(String),
}
