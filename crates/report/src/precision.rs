//! Whether float32 input coordinates can resolve the voxel size at their magnitude.

use glam::DVec3;

/// Float32 coordinates too coarse for the voxel size: at the largest magnitude of the cloud,
/// neighbouring f32 values are more than a tenth of a voxel apart.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "x, y, z are stored as float32: at |coordinate| = {magnitude} m neighbouring float32 values \
     are {spacing} m apart, more than a tenth of the voxel size {voxel_size} m, so voxels would \
     merge; store the cloud as float64 (PCD `SIZE 8`, PLY `double`) or shift it near the origin"
)]
pub struct PrecisionError {
    /// Largest absolute coordinate \[m\].
    pub magnitude: f64,
    /// f32 spacing there \[m\].
    pub spacing: f64,
    /// Voxel size \[m\].
    pub voxel_size: f64,
}

/// Checks that float32 coordinates (`f32_coordinates`, as the reader reports) resolve a tenth
/// of `voxel_size` over the whole cloud; f64 input always passes.
///
/// ```rust
/// use glam::DVec3;
/// let near = [DVec3::new(1.0, 2.0, 0.5)];
/// assert!(gtd_report::check_f32_precision(&near, true, 0.01).is_ok());
/// let survey = [DVec3::new(5.0e5, 4.0e6, 100.0)];
/// let err = gtd_report::check_f32_precision(&survey, true, 0.01).unwrap_err();
/// assert_eq!(err.spacing, 0.25);
/// assert!(gtd_report::check_f32_precision(&survey, false, 0.01).is_ok());
/// ```
///
/// # Errors
/// [`PrecisionError`] with the figures.
pub fn check_f32_precision(
    points: &[DVec3],
    f32_coordinates: bool,
    voxel_size: f64,
) -> Result<(), PrecisionError> {
    if !f32_coordinates {
        return Ok(());
    }
    let magnitude = points
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.abs().max_element())
        .fold(0.0f64, f64::max);
    let spacing = gtd_io::f32_spacing(magnitude);
    if spacing > voxel_size / 10.0 {
        return Err(PrecisionError {
            magnitude,
            spacing,
            voxel_size,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The check passes exactly when the f32 grid at the magnitude is finer than a tenth
        /// of the voxel: two coordinates a tenth of a voxel apart stay distinct in f32.
        #[test]
        fn passing_means_a_tenth_voxel_is_resolved(m in 0.0f64..1.0e7, voxel in 0.001f64..0.1) {
            let ok = check_f32_precision(&[DVec3::new(m, 0.0, 0.0)], true, voxel).is_ok();
            if ok {
                let a = m as f32;
                let b = (m + voxel / 10.0 * 2.01) as f32;
                prop_assert!(b > a, "m {m}, voxel {voxel}");
            }
        }
    }
}
