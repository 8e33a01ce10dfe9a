//! The gripper's scoring geometry in metres, derived once from [`GripperParams`].

use glam::DVec3;
use gtd_mask::GripperParams;

use crate::GraspError;

/// Number of angular sectors around the approach axis (30° each).
pub const DEFAULT_SECTORS: usize = 12;
/// Sectors that must be seen (measured over at least half their outer rings) for a pivot to
/// score at all: half of [`DEFAULT_SECTORS`]. Unseen sectors — the far side of a rock seen by one
/// sensor, the edge of the data — do not constrain the score; too few seen ones give G_P = 0.
pub const DEFAULT_MIN_SEEN_SECTORS: usize = DEFAULT_SECTORS / 2;
/// Rings per open spine radius: the radial resolution of the height profile is R_os / 32.
pub const RINGS_PER_OPEN_RADIUS: f64 = 32.0;
/// Most rings a profile may have (bounds the per-pivot allocation).
pub const MAX_RINGS: usize = 4096;
/// Contact slope below which a spine slides instead of holding (degrees). One constant for
/// every gripper; the score ramps over ±[`CONTACT_SLOPE_RAMP_DEG`] around it.
pub const MIN_CONTACT_SLOPE_DEG: f64 = 15.0;
/// Half width of the contact-slope ramp (degrees).
pub const CONTACT_SLOPE_RAMP_DEG: f64 = 5.0;
/// Largest tilt of the surface-normal approach from the terrain's up (degrees): a leg reaches a
/// face steeper than this only by sliding its gripper along the terrain it stands on, so a
/// steeper normal is turned toward the up to this tilt (docs/METHOD.md, "Approach axes").
pub const MAX_APPROACH_TILT_DEG: f64 = 60.0;

/// The gripper as the scorer sees it: the palm, the spine-tip path from open to closed, the wrap
/// depth and the tolerances, all in metres in the local surface frame (depth counted downwards
/// from the palm along the approach axis, radius from the axis).
///
/// Derived from [`GripperParams`] by [`GraspParams::from_gripper`] (thesis Tab. 3-2 symbols):
///
/// | field | formula | SCAR-E |
/// |---|---|---|
/// | `palm_radius` | Ø_P / 2 | 35.5 mm |
/// | `normal_radius` | L_GM / 2 = Ø_FJ/2 + L_F + L_S | 86.5 mm |
/// | `open_radius` | R_os | 136 mm |
/// | `open_depth` | D_os | 5 mm |
/// | `closed_radius` | R_B = Ø_P/2 + H_c·tan θ_c (Eq. 3-10) | 51.4 mm |
/// | `closed_depth` | H_c | 90 mm |
/// | `wrap_depth` | L_S | 41 mm |
/// | `free_tolerance` | D_os | 5 mm |
/// | `ring_width` | max(R_os / 32, spacing / 2) | 4.25 mm |
///
/// The bounds they imply for a dome (sphere cap) of radius R are
/// [`GraspParams::max_dome_radius`] and [`GraspParams::min_dome_radius`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspParams {
    /// Radius of the palm disc.
    pub palm_radius: f64,
    /// Radius of the neighbourhood whose PCA gives the local surface normal, the approach axis:
    /// the finger reach L_GM/2 = Ø_FJ/2 + L_F + L_S (Eq. 3-6), the scale at which the palm and
    /// fingers meet the surface (a palm-radius fit tilts by ~20° a few millimetres off a
    /// cone's apex).
    pub normal_radius: f64,
    /// Distance of the open spine tips from the axis (R_os).
    pub open_radius: f64,
    /// Depth of the open spine tips below the palm (D_os).
    pub open_depth: f64,
    /// Distance of the closed spine tips from the axis (R_B, Eq. 3-10).
    pub closed_radius: f64,
    /// Depth of the closed spine tips below the palm (H_c).
    pub closed_depth: f64,
    /// How far the surface must drop below the palm within the open radius, in every direction,
    /// for the spines to get around the feature (L_S, the spine segment's length).
    pub wrap_depth: f64,
    /// Surface above the palm by more than this (within the open radius) collides with the palm
    /// or the open fingers (D_os: the open spines hang this far below the palm).
    pub free_tolerance: f64,
    /// Contact slope at which a spine holds (radians, [`MIN_CONTACT_SLOPE_DEG`]).
    pub min_contact_slope: f64,
    /// Half width of the contact-slope ramp (radians).
    pub contact_slope_ramp: f64,
    /// Radial bin width of the height profile.
    pub ring_width: f64,
    /// Angular sectors of the height profile.
    pub sectors: usize,
    /// Fewest seen sectors for a nonzero score (1 ..= `sectors`); unseen sectors are neutral.
    pub min_seen_sectors: usize,
    /// Largest tilt of the surface-normal approach from `up` (radians, in (0, π/2];
    /// [`MAX_APPROACH_TILT_DEG`]).
    pub max_approach_tilt: f64,
    /// The sky direction: local normals are oriented to its side (terrain frame +z).
    pub up: DVec3,
}

impl GraspParams {
    /// Derives the scoring geometry from a gripper (see the table on [`GraspParams`]), for a
    /// cloud with point spacing `spacing_m` (e.g. the voxel size of a downsampled cloud; 0 for
    /// "fine"): the ring width is max(R_os / 32, spacing / 2), so that rings hold points.
    ///
    /// ```rust
    /// use gtd_grasp::GraspParams;
    /// use gtd_mask::GripperParams;
    ///
    /// let p = GraspParams::from_gripper(&GripperParams::scar_e(), 0.01)?;
    /// assert!((p.closed_radius - 0.051_369).abs() < 1e-5);
    /// assert!(p.min_dome_radius() > 0.05 && p.min_dome_radius() < 0.10);
    /// assert!(p.max_dome_radius() > 0.20 && p.max_dome_radius() < 0.60);
    /// # Ok::<(), gtd_grasp::GraspError>(())
    /// ```
    ///
    /// # Errors
    /// [`GraspError::Gripper`] when the gripper fails [`GripperParams::validate`];
    /// [`GraspError::Geometry`] when the spine path does not run inwards and downwards
    /// (R_B ≥ R_os or H_c ≤ D_os) or the wrap depth exceeds the closing depth;
    /// [`GraspError::Parameter`] for a negative or non-finite spacing.
    pub fn from_gripper(gripper: &GripperParams, spacing_m: f64) -> Result<Self, GraspError> {
        gripper
            .validate()
            .map_err(|e| GraspError::Gripper(e.to_string()))?;
        if !(spacing_m.is_finite() && spacing_m >= 0.0) {
            return Err(GraspError::Parameter {
                name: "spacing_m",
                reason: format!("must be a finite length ≥ 0, got {spacing_m}"),
            });
        }
        let mm = 1e-3;
        let open_radius = gripper.opening_spine_radius * mm;
        let params = Self {
            palm_radius: gripper.palm_diameter / 2.0 * mm,
            normal_radius: gripper.mask_side_mm() / 2.0 * mm,
            open_radius,
            open_depth: gripper.opening_spine_depth * mm,
            closed_radius: (gripper.palm_diameter / 2.0
                + gripper.grasp_height * gripper.closing_angle_deg.to_radians().tan())
                * mm,
            closed_depth: gripper.grasp_height * mm,
            wrap_depth: gripper.spine_length * mm,
            free_tolerance: gripper.opening_spine_depth * mm,
            min_contact_slope: MIN_CONTACT_SLOPE_DEG.to_radians(),
            contact_slope_ramp: CONTACT_SLOPE_RAMP_DEG.to_radians(),
            ring_width: (open_radius / RINGS_PER_OPEN_RADIUS).max(spacing_m / 2.0),
            sectors: DEFAULT_SECTORS,
            min_seen_sectors: DEFAULT_MIN_SEEN_SECTORS,
            max_approach_tilt: MAX_APPROACH_TILT_DEG.to_radians(),
            up: DVec3::Z,
        };
        params.validate()?;
        Ok(params)
    }

    /// Checks the geometry: finite positive lengths, a spine path that runs inwards and
    /// downwards (R_B < R_os, D_os < H_c), a palm inside the open radius, a wrap depth no
    /// deeper than the closing depth, 4 … 360 sectors, 1 … `sectors` seen sectors, 4 … [`MAX_RINGS`] rings, a finite nonzero
    /// `up`.
    ///
    /// # Errors
    /// [`GraspError::Parameter`] or [`GraspError::Geometry`] naming the field.
    pub fn validate(&self) -> Result<(), GraspError> {
        let lengths = [
            ("palm_radius", self.palm_radius),
            ("normal_radius", self.normal_radius),
            ("open_radius", self.open_radius),
            ("open_depth", self.open_depth),
            ("closed_radius", self.closed_radius),
            ("closed_depth", self.closed_depth),
            ("wrap_depth", self.wrap_depth),
            ("free_tolerance", self.free_tolerance),
            ("ring_width", self.ring_width),
            ("min_contact_slope", self.min_contact_slope),
            ("contact_slope_ramp", self.contact_slope_ramp),
        ];
        for (name, value) in lengths {
            if !(value.is_finite() && value > 0.0) {
                return Err(GraspError::Parameter {
                    name,
                    reason: format!("must be finite and > 0, got {value}"),
                });
            }
        }
        if !(4..=360).contains(&self.sectors) {
            return Err(GraspError::Parameter {
                name: "sectors",
                reason: format!("must be in 4 ..= 360, got {}", self.sectors),
            });
        }
        if !(1..=self.sectors).contains(&self.min_seen_sectors) {
            return Err(GraspError::Parameter {
                name: "min_seen_sectors",
                reason: format!(
                    "must be in 1 ..= sectors ({}), got {}",
                    self.sectors, self.min_seen_sectors
                ),
            });
        }
        if !(self.max_approach_tilt > 0.0 && self.max_approach_tilt <= std::f64::consts::FRAC_PI_2)
        {
            return Err(GraspError::Parameter {
                name: "max_approach_tilt",
                reason: format!(
                    "must be in (0, π/2] radians, got {}",
                    self.max_approach_tilt
                ),
            });
        }
        if !(self.up.is_finite() && self.up.length() > 1e-12) {
            return Err(GraspError::Parameter {
                name: "up",
                reason: format!("must be a finite nonzero vector, got {}", self.up),
            });
        }
        if self.closed_radius >= self.open_radius {
            return Err(GraspError::Geometry(format!(
                "closed spine radius R_B = {:.4} m must be less than the open spine radius \
                 R_os = {:.4} m (the spines must close inwards)",
                self.closed_radius, self.open_radius
            )));
        }
        if self.open_depth >= self.closed_depth {
            return Err(GraspError::Geometry(format!(
                "open spine depth D_os = {:.4} m must be less than the closing height H_c = {:.4} m",
                self.open_depth, self.closed_depth
            )));
        }
        if self.palm_radius >= self.open_radius {
            return Err(GraspError::Geometry(format!(
                "palm radius Ø_P/2 = {:.4} m must be less than R_os = {:.4} m",
                self.palm_radius, self.open_radius
            )));
        }
        if self.wrap_depth > self.closed_depth {
            return Err(GraspError::Geometry(format!(
                "wrap depth L_S = {:.4} m must not exceed the closing height H_c = {:.4} m",
                self.wrap_depth, self.closed_depth
            )));
        }
        if self.open_radius / self.ring_width > MAX_RINGS as f64 {
            return Err(GraspError::Parameter {
                name: "ring_width",
                reason: format!(
                    "{} m gives more than {MAX_RINGS} rings within R_os = {} m",
                    self.ring_width, self.open_radius
                ),
            });
        }
        if self.open_radius / self.ring_width < 4.0 {
            return Err(GraspError::Parameter {
                name: "ring_width",
                reason: format!(
                    "{} m leaves fewer than 4 rings within R_os = {} m (cloud too coarse for \
                     this gripper)",
                    self.ring_width, self.open_radius
                ),
            });
        }
        Ok(())
    }

    /// Inward run of the spine path per unit of depth: k = (R_os − R_B) / (H_c − D_os).
    pub fn path_slope(&self) -> f64 {
        (self.open_radius - self.closed_radius) / (self.closed_depth - self.open_depth)
    }

    /// Depth of the spine path at radius `r` (linear from (R_os, D_os) to (R_B, H_c)).
    pub fn path_depth(&self, r: f64) -> f64 {
        self.open_depth + (self.open_radius - r) / self.path_slope()
    }

    /// Largest dome (sphere) radius whose top still drops by the wrap depth within the open
    /// radius: R − √(R² − R_os²) ≥ L_S ⇔ R ≤ (R_os² + L_S²) / (2·L_S). SCAR-E: 0.246 m.
    pub fn max_dome_radius(&self) -> f64 {
        (self.open_radius.powi(2) + self.wrap_depth.powi(2)) / (2.0 * self.wrap_depth)
    }

    /// Smallest dome (sphere of radius R standing on flat ground) that the closing spines meet
    /// before the ground and before the end of their path:
    /// * if the path reaches the ground's depth R (R ≤ H_c), it must do so inside the dome's
    ///   footprint: R_os − k·(R − D_os) ≤ R, i.e. R ≥ R_A = (R_os + k·D_os) / (1 + k) with
    ///   k = [`GraspParams::path_slope`];
    /// * otherwise (R_A > H_c) the closed tip (R_B, H_c) must lie inside the dome:
    ///   R − √(R² − R_B²) ≤ H_c, i.e. R ≥ (R_B² + H_c²) / (2·H_c).
    ///
    /// SCAR-E: R_A = 0.071 m; HubRobo: 0.028 m; LIMBERO: 0.070 m.
    pub fn min_dome_radius(&self) -> f64 {
        let k = self.path_slope();
        let r_a = (self.open_radius + k * self.open_depth) / (1.0 + k);
        if r_a <= self.closed_depth {
            r_a
        } else {
            (self.closed_radius.powi(2) + self.closed_depth.powi(2)) / (2.0 * self.closed_depth)
        }
    }

    /// Radius of the neighbourhood a pivot gathers: the open radius and the closing depth,
    /// √(R_os² + H_c²), plus one ring (at least the normal radius).
    pub fn query_radius(&self) -> f64 {
        ((self.open_radius.powi(2) + self.closed_depth.powi(2)).sqrt() + self.ring_width)
            .max(self.normal_radius)
    }

    /// Number of rings from the axis out to the open radius.
    pub fn rings(&self) -> usize {
        // validate() bounds open_radius / ring_width from below; the ratio is finite.
        (self.open_radius / self.ring_width).ceil().max(1.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_derive_ordered_bounds() {
        for name in gtd_mask::PRESET_NAMES {
            let g = GripperParams::preset(name).unwrap();
            let p = GraspParams::from_gripper(&g, 0.0).unwrap();
            assert!(p.min_dome_radius() < p.max_dome_radius(), "{name}");
            assert!(p.min_dome_radius() > p.palm_radius, "{name}");
        }
        let s = GraspParams::from_gripper(&GripperParams::scar_e(), 0.0).unwrap();
        assert!((s.max_dome_radius() - 0.2460).abs() < 1e-3);
        assert!((s.min_dome_radius() - 0.0707).abs() < 1e-3);
        let h = GraspParams::from_gripper(&GripperParams::hubrobo(), 0.0).unwrap();
        assert!((h.max_dome_radius() - 0.0531).abs() < 1e-3);
        let l = GraspParams::from_gripper(&GripperParams::limbero(), 0.0).unwrap();
        assert!((l.max_dome_radius() - 0.1311).abs() < 1e-3);
        assert!((h.min_dome_radius() - 0.0278).abs() < 1e-3);
        assert!((l.min_dome_radius() - 0.0701).abs() < 1e-3);
    }

    #[test]
    fn path_runs_from_open_to_closed() {
        let p = GraspParams::from_gripper(&GripperParams::scar_e(), 0.0).unwrap();
        assert!((p.path_depth(p.open_radius) - p.open_depth).abs() < 1e-12);
        assert!((p.path_depth(p.closed_radius) - p.closed_depth).abs() < 1e-12);
    }

    #[test]
    fn coarse_spacing_widens_rings_and_too_coarse_is_refused() {
        let g = GripperParams::hubrobo();
        let p = GraspParams::from_gripper(&g, 0.005).unwrap();
        assert_eq!(p.ring_width, 0.0025);
        let err = GraspParams::from_gripper(&g, 0.03).unwrap_err().to_string();
        assert!(err.contains("ring_width"), "{err}");
        let err = GraspParams::from_gripper(&g, f64::NAN)
            .unwrap_err()
            .to_string();
        assert!(err.contains("spacing_m"), "{err}");
    }

    #[test]
    fn inconsistent_geometry_is_named() {
        let mut p = GraspParams::from_gripper(&GripperParams::scar_e(), 0.0).unwrap();
        p.closed_radius = 0.2;
        assert!(p.validate().unwrap_err().to_string().contains("R_B"));
        p.closed_radius = 0.05;
        p.sectors = 2;
        assert!(p.validate().unwrap_err().to_string().contains("sectors"));
        p.sectors = 12;
        p.ring_width = 1e-9;
        assert!(p.validate().unwrap_err().to_string().contains("rings"));
    }
}
