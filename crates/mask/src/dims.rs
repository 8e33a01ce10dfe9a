//! Conversion of the gripper geometry into mask dimensions in voxels (Eq. 3-6 … 3-10, 3-15, 3-16).

use crate::{GripperParams, MaskError};

/// Largest mask side in voxels (the limit [`crate::GripperMask::from_cells`] enforces).
pub const MAX_SIDE: usize = 4095;
/// Largest mask height in voxels (the limit [`crate::GripperMask::from_cells`] enforces).
pub const MAX_HEIGHT: usize = 4096;
/// Largest number of cells (`side² · height`) a generated or loaded mask may have: 2²⁷, i.e.
/// 128 Mi cells (two `bool` arrays of 128 MiB each). Bounds the allocation.
pub const MAX_MASK_CELLS: usize = 1 << 27;
/// Largest value a derived length (H_cl, R_B) may take in voxels; larger means the geometry is
/// degenerate for this voxel size (e.g. θ_o within a hair of 0°). Keeps the exact integer
/// arithmetic of the mask models well inside `i128`.
const MAX_DERIVED_VOXELS: f64 = (1u64 << 40) as f64;

/// The mask's dimensions in voxels, plus the millimetre values they were rounded from.
///
/// Every millimetre length is converted by R_voxel = 1/(cs·1000) (Eq. 3-15) and rounded half away
/// from zero (docs/METHOD.md stage 6; Eq. 3-16 says floor, the code behind the thesis results rounds).
/// The derived lengths are computed in millimetres from the parameters and converted last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskDimensions {
    /// `round((Ø_FJ/2 + L_F + L_S)·R_voxel)` = L_GM/2 in voxels: the pivot sits at `(half, half)`.
    pub half: usize,
    /// `2·half + 1`, the (odd) edge length of a layer.
    pub side: usize,
    /// H = round(H_c·R_voxel) (Eq. 3-7): layers at and below the pivot.
    pub height: usize,
    /// H_cl = round((L_GM − Ø_P)/2 · tan(90° − θ_o) · R_voxel) (Eq. 3-9): cone layers.
    pub h_cl: usize,
    /// R_T = round(Ø_P/2 · R_voxel) (Eq. 3-8): the palm radius.
    pub r_t: usize,
    /// R_B = round((Ø_P/2 + H_c·tan θ_c) · R_voxel) (Eq. 3-10): the bottom void radius.
    pub r_b: usize,
    /// R_voxel = 1/(cs·1000), in voxels per mm (Eq. 3-15).
    pub voxel_ratio: f64,
    /// L_GM = (Ø_FJ/2 + L_F + L_S)·2, in mm (Eq. 3-6).
    pub l_gm_mm: f64,
    /// R_T = Ø_P/2, in mm (Eq. 3-8).
    pub r_t_mm: f64,
    /// H_cl, in mm (Eq. 3-9).
    pub h_cl_mm: f64,
    /// R_B, in mm (Eq. 3-10).
    pub r_b_mm: f64,
}

/// Computes the mask dimensions for `params` at voxel edge `voxel_size_m` (metres).
///
/// ```rust
/// use gtd_mask::{dimensions, GripperParams};
///
/// // docs/METHOD.md's example: SCAR-E at 1 cm.
/// let dims = dimensions(&GripperParams::scar_e(), 0.01)?;
/// assert_eq!((dims.half, dims.side, dims.height), (13, 27, 9));
/// assert_eq!((dims.r_t, dims.h_cl, dims.r_b), (4, 1, 5));
/// # Ok::<(), gtd_mask::MaskError>(())
/// ```
///
/// # Errors
/// [`MaskError::InvalidParameter`] when `params` fails [`GripperParams::validate`];
/// [`MaskError::VoxelSize`] when `voxel_size_m` is not a finite positive length, when it is so
/// coarse that the half side or the height rounds to 0 voxels, or so fine that the side exceeds
/// [`MAX_SIDE`], the height [`MAX_HEIGHT`] or the cell count [`MAX_MASK_CELLS`];
/// [`MaskError::InvalidParameter`] when a derived length is absurdly large in voxels.
pub fn dimensions(params: &GripperParams, voxel_size_m: f64) -> Result<MaskDimensions, MaskError> {
    params.validate()?;
    if !(voxel_size_m.is_finite() && voxel_size_m > 0.0) {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) must be a finite length > 0"
        )));
    }
    // Eq. 3-15. Converting by dividing by cs·1000 rather than multiplying by its reciprocal
    // keeps decimal voxel sizes (0.01, 0.005 …) exact where the quotient is exact.
    let mm_per_voxel = voxel_size_m * 1000.0;
    let voxel_ratio = 1.0 / mm_per_voxel;
    let to_voxels = |mm: f64| (mm / mm_per_voxel).round();

    let l_gm_mm = params.mask_side_mm(); // Eq. 3-6
    let r_t_mm = params.palm_diameter / 2.0; // Eq. 3-8
    let h_cl_mm = (l_gm_mm - params.palm_diameter) / 2.0
        * (90.0 - params.opening_angle_deg).to_radians().tan(); // Eq. 3-9
    let r_b_mm = params.palm_diameter / 2.0
        + params.grasp_height * params.closing_angle_deg.to_radians().tan(); // Eq. 3-10

    let half = to_voxels(l_gm_mm / 2.0);
    let height = to_voxels(params.grasp_height); // Eq. 3-7
                                                 // No NaN can arise below: the parameters are finite and validated, cs·1000 is positive.
    if half < 1.0 {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) is too coarse: the mask half side L_GM/2 = {} mm rounds to 0 voxels",
            l_gm_mm / 2.0
        )));
    }
    if half > ((MAX_SIDE - 1) / 2) as f64 {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) is too fine: the mask side L_GM = {l_gm_mm} mm would exceed {MAX_SIDE} voxels"
        )));
    }
    if height < 1.0 {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) is too coarse: the mask height H_c = {} mm (grasp_height) rounds to 0 voxels",
            params.grasp_height
        )));
    }
    if height > MAX_HEIGHT as f64 {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) is too fine: the mask height H_c = {} mm (grasp_height) would exceed {MAX_HEIGHT} voxels",
            params.grasp_height
        )));
    }
    // Both are small positive integers now, so the casts are exact.
    let half = half as usize;
    let height = height as usize;
    let side = 2 * half + 1;
    let cells = side * side * height;
    if cells > MAX_MASK_CELLS {
        return Err(MaskError::VoxelSize(format!(
            "voxel_size_m ({voxel_size_m}) is too fine: the mask would have {side}×{side}×{height} = {cells} cells, \
             more than the limit of {MAX_MASK_CELLS}"
        )));
    }
    let h_cl = to_voxels(h_cl_mm);
    if !(h_cl.is_finite() && h_cl <= MAX_DERIVED_VOXELS) {
        return Err(MaskError::InvalidParameter {
            parameter: "opening_angle_deg",
            reason: format!(
                "opening_angle_deg (θ_o = {}) gives a clearance H_cl of {h_cl_mm} mm, too large to model",
                params.opening_angle_deg
            ),
        });
    }
    let r_b = to_voxels(r_b_mm);
    if !(r_b.is_finite() && r_b <= MAX_DERIVED_VOXELS) {
        return Err(MaskError::InvalidParameter {
            parameter: "closing_angle_deg",
            reason: format!(
                "closing_angle_deg (θ_c = {}) gives a bottom void radius R_B of {r_b_mm} mm, too large to model",
                params.closing_angle_deg
            ),
        });
    }
    // R_T < L_GM/2 (validated) and rounding is monotone, so r_t ≤ half.
    let r_t = to_voxels(r_t_mm) as usize;
    Ok(MaskDimensions {
        half,
        side,
        height,
        h_cl: h_cl as usize,
        r_t,
        r_b: r_b as usize,
        voxel_ratio,
        l_gm_mm,
        r_t_mm,
        h_cl_mm,
        r_b_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scar_e_at_1_cm_matches_spec_example() {
        // half = round(127·0.1) = round(12.7) = 13; H = round(9.0) = 9; R_T = round(3.55) = 4;
        // H_cl = round(91.5·tan 5°·0.1) = round(0.8005) = 1; R_B = round((35.5 + 90·tan 10°)·0.1)
        // = round(5.137) = 5.
        let d = dimensions(&GripperParams::scar_e(), 0.01).unwrap();
        assert_eq!(
            (d.half, d.side, d.height, d.r_t, d.h_cl, d.r_b),
            (13, 27, 9, 4, 1, 5)
        );
        assert!((d.h_cl_mm - 8.005).abs() < 1e-3, "{}", d.h_cl_mm);
        assert!((d.r_b_mm - 51.369).abs() < 1e-3, "{}", d.r_b_mm);
        assert_eq!(d.l_gm_mm, 254.0);
        assert!((d.voxel_ratio - 0.1).abs() < 1e-15);
    }

    #[test]
    fn rounding_is_half_away_from_zero() {
        // HubRobo at 2 mm: R_voxel = 0.5, R_T = 16·0.5 = 8 exactly; H_cl = 28·tan 15°·0.5 = 3.75 → 4.
        let d = dimensions(&GripperParams::hubrobo(), 0.002).unwrap();
        assert_eq!((d.r_t, d.h_cl), (8, 4));
        // SCAR-E at 2 cm: H = 90/20 = 4.5 exactly → 5 (floor, Eq. 3-16, would give 4).
        let d = dimensions(&GripperParams::scar_e(), 0.02).unwrap();
        assert_eq!(d.height, 5);
    }

    #[test]
    fn bad_voxel_sizes_name_voxel_size() {
        for cs in [0.0, -0.01, f64::NAN, f64::INFINITY, 1.0, 1e-5] {
            let err = dimensions(&GripperParams::scar_e(), cs).unwrap_err();
            assert!(matches!(err, MaskError::VoxelSize(_)), "{cs}: {err:?}");
            assert!(err.to_string().contains("voxel_size_m"), "{err}");
        }
    }

    #[test]
    fn side_above_4095_is_refused() {
        // L_GM = 254 mm; at 0.06 mm per voxel the half is round(127/0.06) = 2117 > 2047.
        let err = dimensions(&GripperParams::scar_e(), 0.000_06).unwrap_err();
        assert!(err.to_string().contains("4095"), "{err}");
    }

    #[test]
    fn invalid_params_are_refused_first() {
        let params = GripperParams {
            grasp_height: 0.0,
            ..GripperParams::scar_e()
        };
        assert!(matches!(
            dimensions(&params, 0.01),
            Err(MaskError::InvalidParameter {
                parameter: "grasp_height",
                ..
            })
        ));
    }

    #[test]
    fn near_zero_opening_angle_is_refused_not_overflowed() {
        let params = GripperParams {
            opening_angle_deg: 1e-12,
            closing_angle_deg: 1e-13,
            ..GripperParams::scar_e()
        };
        assert!(matches!(
            dimensions(&params, 0.01),
            Err(MaskError::InvalidParameter {
                parameter: "opening_angle_deg",
                ..
            })
        ));
    }
}
