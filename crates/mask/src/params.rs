//! Gripper geometry in millimetres and degrees (thesis Fig. 3-10, Tab. 3-2) and the presets.

use crate::MaskError;

/// The names [`GripperParams::preset`] accepts, in the order the presets are documented.
pub const PRESET_NAMES: [&str; 3] = ["scar-e", "hubrobo", "limbero"];

/// The canonical (lower-case) spelling of a gripper preset name given in any ASCII case:
/// `preset_name("SCAR-E") == Some("scar-e")`; `None` for a name that is no preset.
pub fn preset_name(name: &str) -> Option<&'static str> {
    PRESET_NAMES
        .iter()
        .copied()
        .find(|known| known.eq_ignore_ascii_case(name.trim()))
}

/// Geometry of an axisymmetric spine gripper, as a robot builder measures it: lengths in
/// millimetres, angles in degrees (thesis Fig. 3-10 and Tab. 3-2; the symbol of each field is
/// the thesis's). Converted to voxels once, by [`crate::dimensions`].
///
/// Only `palm_diameter`, `finger_joint_diameter`, `finger_length`, `spine_length`, the two
/// angles and `grasp_height` shape the mask. `spine_depth`, `opening_spine_radius` and
/// `opening_spine_depth` only enter the top unreachable radius R_u,t (Eq. 3-13), which the thesis
/// needs only for opening angles above 90°; [`GripperParams::validate`] refuses those, so these
/// three are validated and kept for completeness but do not change the mask.
///
/// ```rust
/// use gtd_mask::GripperParams;
///
/// let scar_e = GripperParams::preset("scar-e")?;
/// assert_eq!(scar_e, GripperParams::scar_e());
/// assert_eq!(scar_e.palm_diameter, 71.0);
/// scar_e.validate()?;
///
/// let bad = GripperParams { closing_angle_deg: 85.0, opening_angle_deg: 80.0, ..scar_e };
/// let message = bad.validate().unwrap_err().to_string();
/// assert!(message.contains("closing_angle_deg (θ_c = 85) must be less than opening_angle_deg (θ_o = 80)"));
/// # Ok::<(), gtd_mask::MaskError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct GripperParams {
    /// Ø_P, in mm: diameter of the gripper's palm.
    pub palm_diameter: f64,
    /// Ø_FJ, in mm: "palm diameter of finger joints", the distance between two opposite first
    /// finger joints.
    pub finger_joint_diameter: f64,
    /// L_F, in mm: length of the first finger segment.
    pub finger_length: f64,
    /// L_S, in mm: "spine length", the length of the last finger segment (the one carrying the
    /// spine).
    pub spine_length: f64,
    /// D_S, in mm: length of the spine itself.
    pub spine_depth: f64,
    /// θ_o, in degrees: maximum opening angle of a finger, measured from the vertical.
    pub opening_angle_deg: f64,
    /// θ_c, in degrees: maximum closing angle of a finger, measured from the vertical.
    pub closing_angle_deg: f64,
    /// R_os, in mm: distance from the centre of the palm to the tip of the furthest spine when the
    /// gripper is open.
    pub opening_spine_radius: f64,
    /// D_os, in mm: distance from the horizontal plane to the tip of the spine when opened.
    pub opening_spine_depth: f64,
    /// H_c, in mm: "closing height" in Tab. 3-2, the vertical distance between the tip of the spine
    /// and the bottom of the palm when the gripper is closed; the mask height H_GM (Eq. 3-7).
    pub grasp_height: f64,
}

impl GripperParams {
    /// The SCAR-E gripper of thesis Tab. 3-2.
    pub fn scar_e() -> Self {
        Self {
            palm_diameter: 71.0,
            finger_joint_diameter: 92.0,
            finger_length: 40.0,
            spine_length: 41.0,
            spine_depth: 5.0,
            opening_angle_deg: 85.0,
            closing_angle_deg: 10.0,
            opening_spine_radius: 136.0,
            opening_spine_depth: 5.0,
            grasp_height: 90.0,
        }
    }

    /// The HubRobo gripper (docs/METHOD.md stage 6 preset values).
    pub fn hubrobo() -> Self {
        Self {
            palm_diameter: 32.0,
            finger_joint_diameter: 28.0,
            finger_length: 15.0,
            spine_length: 15.0,
            spine_depth: 5.0,
            opening_angle_deg: 75.0,
            closing_angle_deg: 30.0,
            opening_spine_radius: 37.0,
            opening_spine_depth: 5.0,
            grasp_height: 16.0,
        }
    }

    /// The LIMBERO gripper (docs/METHOD.md stage 6 preset values).
    pub fn limbero() -> Self {
        Self {
            palm_diameter: 62.0,
            finger_joint_diameter: 69.0,
            finger_length: 26.0,
            spine_length: 25.0,
            spine_depth: 12.0,
            opening_angle_deg: 79.0,
            closing_angle_deg: 42.0,
            opening_spine_radius: 77.0,
            opening_spine_depth: 4.0,
            grasp_height: 27.0,
        }
    }

    /// The preset called `name` (one of [`PRESET_NAMES`]: `scar-e`, `hubrobo`, `limbero`).
    ///
    /// # Errors
    /// [`MaskError::UnknownPreset`], listing the valid names, for any other name.
    ///
    /// Names are matched ignoring ASCII case (`SCAR-E`, as the robot is written, is `scar-e`);
    /// [`preset_name`] gives the canonical spelling.
    pub fn preset(name: &str) -> Result<Self, MaskError> {
        match preset_name(name) {
            Some("scar-e") => Ok(Self::scar_e()),
            Some("hubrobo") => Ok(Self::hubrobo()),
            Some("limbero") => Ok(Self::limbero()),
            _ => Err(MaskError::UnknownPreset {
                name: name.to_owned(),
                valid: PRESET_NAMES.join(", "),
            }),
        }
    }

    /// L_GM = (Ø_FJ/2 + L_F + L_S)·2, in mm, the side length of the mask (Eq. 3-6).
    pub fn mask_side_mm(&self) -> f64 {
        (self.finger_joint_diameter / 2.0 + self.finger_length + self.spine_length) * 2.0
    }

    /// Checks that the geometry describes a gripper a mask can be built for.
    ///
    /// Every length must be finite and positive, the angles must satisfy
    /// 0° < θ_c < θ_o < 90° (θ_o ≥ 90° would need the top unreachable radius R_u,t of Eq. 3-13,
    /// which the thesis model does not use), and the palm must be narrower than the mask side,
    /// Ø_P < L_GM, or the clearance H_cl of Eq. 3-9 would be negative.
    ///
    /// # Errors
    /// [`MaskError::InvalidParameter`] naming the first offending field and its value.
    pub fn validate(&self) -> Result<(), MaskError> {
        let lengths: [(&'static str, &str, f64); 8] = [
            ("palm_diameter", "Ø_P", self.palm_diameter),
            ("finger_joint_diameter", "Ø_FJ", self.finger_joint_diameter),
            ("finger_length", "L_F", self.finger_length),
            ("spine_length", "L_S", self.spine_length),
            ("spine_depth", "D_S", self.spine_depth),
            ("opening_spine_radius", "R_os", self.opening_spine_radius),
            ("opening_spine_depth", "D_os", self.opening_spine_depth),
            ("grasp_height", "H_c", self.grasp_height),
        ];
        for (parameter, symbol, value) in lengths {
            if !(value.is_finite() && value > 0.0) {
                return Err(MaskError::InvalidParameter {
                    parameter,
                    reason: format!(
                        "{parameter} ({symbol} = {value} mm) must be a finite length > 0"
                    ),
                });
            }
        }
        let (theta_o, theta_c) = (self.opening_angle_deg, self.closing_angle_deg);
        if !(theta_c.is_finite() && theta_c > 0.0) {
            return Err(MaskError::InvalidParameter {
                parameter: "closing_angle_deg",
                reason: format!("closing_angle_deg (θ_c = {theta_c}) must be a finite angle > 0°"),
            });
        }
        if !(theta_o.is_finite() && theta_o < 90.0) {
            return Err(MaskError::InvalidParameter {
                parameter: "opening_angle_deg",
                reason: format!(
                    "opening_angle_deg (θ_o = {theta_o}) must be a finite angle < 90° \
                     (openings beyond 90° need R_u,t, Eq. 3-13, which is not modelled)"
                ),
            });
        }
        // Both are finite from here on, so plain comparisons are exact.
        if theta_c >= theta_o {
            return Err(MaskError::InvalidParameter {
                parameter: "closing_angle_deg",
                reason: format!(
                    "closing_angle_deg (θ_c = {theta_c}) must be less than opening_angle_deg (θ_o = {theta_o})"
                ),
            });
        }
        let side_mm = self.mask_side_mm();
        if self.palm_diameter >= side_mm {
            return Err(MaskError::InvalidParameter {
                parameter: "palm_diameter",
                reason: format!(
                    "palm_diameter (Ø_P = {} mm) must be less than the mask side \
                     L_GM = (Ø_FJ/2 + L_F + L_S)·2 = {side_mm} mm",
                    self.palm_diameter
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_named() {
        for name in PRESET_NAMES {
            let params = GripperParams::preset(name).unwrap();
            params.validate().unwrap();
        }
        assert_eq!(
            GripperParams::preset("hubrobo").unwrap(),
            GripperParams::hubrobo()
        );
        assert_eq!(
            GripperParams::preset("limbero").unwrap(),
            GripperParams::limbero()
        );
    }

    #[test]
    fn preset_names_ignore_ascii_case() {
        for name in ["SCAR-E", "Scar-E", "HubRobo", "LIMBERO"] {
            let canonical = preset_name(name).unwrap();
            assert_eq!(canonical, name.to_ascii_lowercase());
            assert_eq!(
                GripperParams::preset(name).unwrap(),
                GripperParams::preset(canonical).unwrap()
            );
        }
        assert_eq!(preset_name("scare"), None);
    }

    #[test]
    fn unknown_preset_lists_valid_names() {
        let err = GripperParams::preset("scare").unwrap_err();
        let message = err.to_string();
        assert!(message.contains("scare"), "{message}");
        assert!(message.contains("scar-e, hubrobo, limbero"), "{message}");
    }

    #[test]
    fn scar_e_side_is_254_mm() {
        // (92/2 + 40 + 41)·2 = 127·2 = 254.
        assert_eq!(GripperParams::scar_e().mask_side_mm(), 254.0);
    }

    fn parameter_of(params: GripperParams) -> &'static str {
        match params.validate() {
            Err(MaskError::InvalidParameter { parameter, .. }) => parameter,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn each_length_is_checked_by_name() {
        let base = GripperParams::scar_e();
        assert_eq!(
            parameter_of(GripperParams {
                palm_diameter: 0.0,
                ..base
            }),
            "palm_diameter"
        );
        assert_eq!(
            parameter_of(GripperParams {
                finger_joint_diameter: -1.0,
                ..base
            }),
            "finger_joint_diameter"
        );
        assert_eq!(
            parameter_of(GripperParams {
                finger_length: f64::NAN,
                ..base
            }),
            "finger_length"
        );
        assert_eq!(
            parameter_of(GripperParams {
                spine_length: f64::INFINITY,
                ..base
            }),
            "spine_length"
        );
        assert_eq!(
            parameter_of(GripperParams {
                spine_depth: 0.0,
                ..base
            }),
            "spine_depth"
        );
        assert_eq!(
            parameter_of(GripperParams {
                opening_spine_radius: 0.0,
                ..base
            }),
            "opening_spine_radius"
        );
        assert_eq!(
            parameter_of(GripperParams {
                opening_spine_depth: 0.0,
                ..base
            }),
            "opening_spine_depth"
        );
        assert_eq!(
            parameter_of(GripperParams {
                grasp_height: -90.0,
                ..base
            }),
            "grasp_height"
        );
    }

    #[test]
    fn angles_are_ordered() {
        let base = GripperParams::scar_e();
        assert_eq!(
            parameter_of(GripperParams {
                closing_angle_deg: 0.0,
                ..base
            }),
            "closing_angle_deg"
        );
        assert_eq!(
            parameter_of(GripperParams {
                opening_angle_deg: 90.0,
                ..base
            }),
            "opening_angle_deg"
        );
        assert_eq!(
            parameter_of(GripperParams {
                opening_angle_deg: f64::NAN,
                ..base
            }),
            "opening_angle_deg"
        );
        assert_eq!(
            parameter_of(GripperParams {
                opening_angle_deg: 10.0,
                closing_angle_deg: 10.0,
                ..base
            }),
            "closing_angle_deg"
        );
        let err = GripperParams {
            opening_angle_deg: 80.0,
            closing_angle_deg: 85.0,
            ..base
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains(
            "closing_angle_deg (θ_c = 85) must be less than opening_angle_deg (θ_o = 80)"
        ));
    }

    #[test]
    fn palm_must_fit_in_the_mask() {
        let base = GripperParams::scar_e();
        assert_eq!(
            parameter_of(GripperParams {
                palm_diameter: 254.0,
                ..base
            }),
            "palm_diameter"
        );
        GripperParams {
            palm_diameter: 253.0,
            ..base
        }
        .validate()
        .unwrap();
    }
}
