//! The two mask geometries: docs/METHOD.md's `thesis` model (Listing A.5, Eq. 3-11 … 3-14) and the
//! `cylindrical` alternative of thesis Sec. 5.1.1 (Eq. 5-1, 5-2) with the Sec. 5.1.2 option.

use crate::{dimensions, GripperMask, GripperParams, MaskDimensions, MaskError};

/// The names [`MaskModel::parse`] accepts.
pub const MODEL_NAMES: [&str; 3] = ["thesis", "cylindrical", "cylindrical-exclude"];

/// Which geometry a generated mask follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MaskModel {
    /// docs/METHOD.md's `thesis` model (Listing A.5): a cone under the palm (Eq. 3-11), a solid body and
    /// a bottom with a central void (Eq. 3-12, 3-10). Square in plan; every cell counted.
    #[default]
    Thesis,
    /// The alternative of thesis Sec. 5.1.1: the thesis model further limited to the outer reach
    /// of the fingers R_u,o (Eq. 5-2), with the cone of Eq. 5-1.
    Cylindrical {
        /// Sec. 5.1.2: leave the cells outside R_u,o out of both SSV and GSV (they are marked
        /// not counted) instead of letting terrain there lower the score.
        exclude_outside: bool,
    },
}

impl MaskModel {
    /// Parses `thesis`, `cylindrical` or `cylindrical-exclude` (cylindrical with
    /// `exclude_outside`).
    ///
    /// # Errors
    /// [`MaskError::UnknownModel`], listing the valid names, for any other name.
    pub fn parse(name: &str) -> Result<Self, MaskError> {
        match name {
            "thesis" => Ok(Self::Thesis),
            "cylindrical" => Ok(Self::Cylindrical {
                exclude_outside: false,
            }),
            "cylindrical-exclude" => Ok(Self::Cylindrical {
                exclude_outside: true,
            }),
            _ => Err(MaskError::UnknownModel {
                name: name.to_owned(),
                valid: MODEL_NAMES.join(", "),
            }),
        }
    }
}

/// The voxel dimensions of the thesis model as exact integers. `i128` so that every product
/// below is exact for any size [`dimensions`] lets through (H_cl, R_B ≤ 2⁴⁰, half ≤ 2047).
struct ThesisRadii {
    half: i128,
    height: i128,
    h_cl: i128,
    r_t: i128,
    r_b: i128,
}

impl ThesisRadii {
    fn new(dims: &MaskDimensions) -> Self {
        Self {
            half: dims.half as i128,
            height: dims.height as i128,
            h_cl: dims.h_cl as i128,
            r_t: dims.r_t as i128,
            r_b: dims.r_b as i128,
        }
    }

    /// docs/METHOD.md `thesis` model for a cell at squared distance `dc2` (DC², Eq. 3-14) from the
    /// layer centre in layer `d`. The bands are tested in docs/METHOD.md's precedence order: cone, last
    /// layer, bottom, body. All comparisons are on squared integers, so they are exact.
    fn solid(&self, dc2: i128, d: i128) -> bool {
        let Self {
            half, h_cl, r_t, ..
        } = *self;
        if d < h_cl {
            // Cone, Eq. 3-11 with z = d counted from the palm: DC ≤ R_g = R_T + (half − R_T)·d/H_cl.
            // Here H_cl > d ≥ 0, so the division is safe; multiplied out by H_cl:
            // DC²·H_cl² ≤ (R_T·H_cl + (half − R_T)·d)², both sides ≥ 0 since R_T ≤ half.
            let scaled_radius = r_t * h_cl + (half - r_t) * d;
            dc2 * h_cl * h_cl <= scaled_radius * scaled_radius
        } else {
            !self.bottom_void(dc2, d)
        }
    }

    /// Whether the cell lies in the bottom's central void: the last layer d = H − 1 inside R_B
    /// (Eq. 3-10), or the bottom band H − R_B ≤ d < H − 1 inside the half chord R_u,i (Eq. 3-12).
    /// Outside the two bands (the body) nothing is void.
    fn bottom_void(&self, dc2: i128, d: i128) -> bool {
        let Self { height, r_b, .. } = *self;
        if d == height - 1 {
            // Last layer: solid iff DC > R_B.
            dc2 <= r_b * r_b
        } else if d >= height - r_b {
            // Bottom band, Eq. 3-12 as its footnote defines it: the half chord of a circle of
            // radius R_B at height h = d + 1 − (H − R_B), R_u,i = sqrt(max(0, 2·R_B·h − h²));
            // solid iff DC > R_u,i ⇔ DC² > 2·R_B·h − h² (clamped at 0).
            let h = d + 1 - (height - r_b);
            let chord_sq = (2 * r_b * h - h * h).max(0);
            dc2 <= chord_sq
        } else {
            false
        }
    }
}

/// Slack on the floating-point radius tests of the cylindrical model, so that a lattice point
/// lying exactly on a circle (up to rounding of tan/cos) counts as inside.
const CIRCLE_SLACK: f64 = 1e-9;

/// The cylindrical model's floating-point radii (in voxels).
struct CylindricalRadii {
    /// R_T in voxels.
    r_t: f64,
    /// tan θ_o: the growth of R_g per layer, Eq. 5-1 (z / tan(90° − θ_o) = z·tan θ_o).
    cone_slope: f64,
    /// H in voxels.
    height: f64,
    /// H/cos θ_c: the radius of the finger-reach circle of Eq. 5-2.
    reach_circle: f64,
}

impl CylindricalRadii {
    fn new(dims: &MaskDimensions, params: &GripperParams) -> Self {
        let height = dims.height as f64;
        Self {
            r_t: dims.r_t as f64,
            cone_slope: params.opening_angle_deg.to_radians().tan(),
            height,
            reach_circle: height / params.closing_angle_deg.to_radians().cos(),
        }
    }

    /// R_g(d) = R_T + d / tan(90° − θ_o) (Eq. 5-1, z = depth below the palm in voxels).
    fn grippable_radius(&self, d: f64) -> f64 {
        self.r_t + d * self.cone_slope
    }

    /// R_u,o(d) = R_T + sqrt(2·(H/cos θ_c)·(H − d) − (H − d)²) (Eq. 5-2, z = d): R_T plus the
    /// half chord of a circle of radius H/cos θ_c at height H − d.
    fn outer_radius(&self, d: f64) -> f64 {
        let h = self.height - d;
        self.r_t + (2.0 * self.reach_circle * h - h * h).max(0.0).sqrt()
    }
}

fn within(dc2: i128, radius: f64) -> bool {
    (dc2 as f64) <= radius * radius + CIRCLE_SLACK
}

impl GripperMask {
    /// Generates the mask of `params` at voxel edge `voxel_size_m` (metres) following `model`,
    /// with `h_add` void layers above the pivot (`extra_sheet`, Sec. 3.2.4).
    ///
    /// Layer `d = 0` is the pivot (palm) layer; the dimensions are those of [`dimensions`].
    /// With R_T, H_cl, R_B, half and H in voxels and DC the distance of a cell centre from the
    /// layer centre (Eq. 3-14, `sqrt((x − half)² + (y − half)²)`):
    ///
    /// * [`MaskModel::Thesis`] (docs/METHOD.md stage 6, Listing A.5), first band that applies wins:
    ///   cone `d < H_cl`: solid iff DC ≤ R_T + (half − R_T)·d/H_cl (Eq. 3-11);
    ///   last layer `d = H − 1`: solid iff DC > R_B;
    ///   bottom `H − R_B ≤ d < H − 1`: solid iff DC > R_u,i = sqrt(max(0, 2·R_B·h − h²)),
    ///   h = d + 1 − (H − R_B) (Eq. 3-12);
    ///   body: solid.
    /// * [`MaskModel::Cylindrical`] (Sec. 5.1.1): solid iff DC ≤ R_g(d) = R_T + d·tan θ_o
    ///   (Eq. 5-1) and DC ≤ R_u,o(d) = R_T + sqrt(2·(H/cos θ_c)·(H − d) − (H − d)²) (Eq. 5-2)
    ///   and the cell is not in the thesis model's bottom void (last layer DC ≤ R_B, bottom band
    ///   DC ≤ R_u,i). *Interpretation:* Sec. 5.1.1 names three radii but prints only R_g and
    ///   R_u,o; the third is taken to be the inner unreachable radius of the current design. With
    ///   `exclude_outside` (Sec. 5.1.2) the cells with DC > R_u,o are not counted.
    ///
    /// A consequence used as a sanity check by the matcher: a pivot on flat ground (terrain = the
    /// full pivot layer) scores G = (solid counted cells of layer 0) / (counted cells of layer 0),
    /// i.e. `layer_solid_counts()[0] / side²` for the thesis model — see
    /// [`GripperMask::flat_ground_score`].
    ///
    /// ```rust
    /// use gtd_mask::{GripperMask, GripperParams, MaskModel};
    ///
    /// let mask = GripperMask::generate(&GripperParams::scar_e(), 0.01, MaskModel::Thesis, 1)?;
    /// assert_eq!((mask.side(), mask.height(), mask.h_add()), (27, 9, 1));
    /// // The palm layer admits only the palm footprint, DC ≤ R_T = 4: 49 cells.
    /// assert_eq!(mask.layer_solid_counts()[0], 49);
    /// assert!(mask.is_solid(13, 13, 0) && !mask.is_solid(13, 13, 8));
    ///
    /// let cyl = GripperMask::generate(
    ///     &GripperParams::scar_e(), 0.01, MaskModel::Cylindrical { exclude_outside: true }, 1)?;
    /// assert!(!cyl.is_counted(0, 0, 8)); // a corner is beyond the fingers' reach
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    ///
    /// # Errors
    /// Those of [`dimensions`] (invalid parameters, unusable voxel size), and
    /// [`MaskError::Shape`] when `h_add` exceeds 4096.
    pub fn generate(
        params: &GripperParams,
        voxel_size_m: f64,
        model: MaskModel,
        h_add: usize,
    ) -> Result<Self, MaskError> {
        let dims = dimensions(params, voxel_size_m)?;
        let (side, height) = (dims.side, dims.height);
        // dimensions() bounds side²·height by MAX_MASK_CELLS.
        let cells = side * side * height;
        let mut solid = Vec::with_capacity(cells);
        let mut counted = Vec::with_capacity(cells);
        let thesis = ThesisRadii::new(&dims);
        let cylindrical = CylindricalRadii::new(&dims, params);
        let half = dims.half as i128;
        // Layout x + side·(y + side·d): d outermost, x innermost.
        for d in 0..height as i128 {
            let (r_g, r_uo) = (
                cylindrical.grippable_radius(d as f64),
                cylindrical.outer_radius(d as f64),
            );
            for y in 0..side as i128 {
                for x in 0..side as i128 {
                    let dc2 = (x - half) * (x - half) + (y - half) * (y - half); // DC², Eq. 3-14
                    let (is_solid, is_counted) = match model {
                        MaskModel::Thesis => (thesis.solid(dc2, d), true),
                        MaskModel::Cylindrical { exclude_outside } => {
                            let reachable = within(dc2, r_uo);
                            let cell_solid =
                                within(dc2, r_g) && reachable && !thesis.bottom_void(dc2, d);
                            (cell_solid, reachable || !exclude_outside)
                        }
                    };
                    solid.push(is_solid);
                    counted.push(is_counted);
                }
            }
        }
        let counted = matches!(
            model,
            MaskModel::Cylindrical {
                exclude_outside: true
            }
        )
        .then_some(counted);
        Self::from_cells(side, height, h_add, solid, counted)
            .map(|mask| mask.with_voxel_size(voxel_size_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_names_parse() {
        assert_eq!(MaskModel::parse("thesis").unwrap(), MaskModel::Thesis);
        assert_eq!(
            MaskModel::parse("cylindrical").unwrap(),
            MaskModel::Cylindrical {
                exclude_outside: false
            }
        );
        assert_eq!(
            MaskModel::parse("cylindrical-exclude").unwrap(),
            MaskModel::Cylindrical {
                exclude_outside: true
            }
        );
        let message = MaskModel::parse("cone").unwrap_err().to_string();
        assert!(
            message.contains("cone")
                && message.contains("thesis, cylindrical, cylindrical-exclude")
        );
        assert_eq!(MaskModel::default(), MaskModel::Thesis);
    }

    #[test]
    fn thesis_mask_is_fully_counted() {
        let mask =
            GripperMask::generate(&GripperParams::limbero(), 0.005, MaskModel::Thesis, 2).unwrap();
        assert!(mask.counted_slice().iter().all(|&c| c));
    }

    #[test]
    fn cylindrical_is_the_thesis_body_cut_to_the_reach() {
        // SCAR-E at 1 cm has H_cl = 1, so only d = 0 is a thesis cone layer, where both models
        // admit DC ≤ R_T = R_g(0). Hence everywhere: cylindrical solid = thesis solid ∧
        // DC ≤ R_g(d) (Eq. 5-1) ∧ DC ≤ R_u,o(d) (Eq. 5-2).
        let params = GripperParams::scar_e();
        let dims = dimensions(&params, 0.01).unwrap();
        let thesis = GripperMask::generate(&params, 0.01, MaskModel::Thesis, 0).unwrap();
        let cyl = GripperMask::generate(
            &params,
            0.01,
            MaskModel::Cylindrical {
                exclude_outside: false,
            },
            0,
        )
        .unwrap();
        let radii = CylindricalRadii::new(&dims, &params);
        let half = dims.half as i64;
        for d in 0..dims.height as i64 {
            let r_g = radii.grippable_radius(d as f64);
            let r_uo = radii.outer_radius(d as f64);
            for y in 0..dims.side as i64 {
                for x in 0..dims.side as i64 {
                    let dc2 = ((x - half).pow(2) + (y - half).pow(2)) as i128;
                    let expected =
                        thesis.is_solid(x, y, d) && within(dc2, r_uo) && within(dc2, r_g);
                    assert_eq!(cyl.is_solid(x, y, d), expected, "({x},{y},{d})");
                    assert!(cyl.is_counted(x, y, d));
                }
            }
        }
    }

    #[test]
    fn cylindrical_exclude_counts_only_the_reach() {
        let params = GripperParams::scar_e();
        let dims = dimensions(&params, 0.01).unwrap();
        let cyl = GripperMask::generate(
            &params,
            0.01,
            MaskModel::Cylindrical {
                exclude_outside: true,
            },
            1,
        )
        .unwrap();
        let radii = CylindricalRadii::new(&dims, &params);
        let half = dims.half as i64;
        for d in 0..dims.height as i64 {
            let r_uo = radii.outer_radius(d as f64);
            for y in 0..dims.side as i64 {
                for x in 0..dims.side as i64 {
                    let dc2 = ((x - half).pow(2) + (y - half).pow(2)) as i128;
                    assert_eq!(cyl.is_counted(x, y, d), within(dc2, r_uo));
                    // Nothing solid is left uncounted.
                    assert!(!cyl.is_solid(x, y, d) || cyl.is_counted(x, y, d));
                }
            }
        }
        // The void layer above the pivot stays fully counted (GripperMask's contract).
        assert!(cyl.is_counted(0, 0, -1));
    }

    #[test]
    fn cylindrical_radii_follow_eq_5_1_and_5_2() {
        // SCAR-E at 1 cm: R_T = 4, H = 9, θ_o = 85°, θ_c = 10°.
        let params = GripperParams::scar_e();
        let dims = dimensions(&params, 0.01).unwrap();
        let radii = CylindricalRadii::new(&dims, &params);
        assert_eq!(radii.grippable_radius(0.0), 4.0);
        // 4 + 1/tan 5° = 4 + 11.430 = 15.430.
        assert!((radii.grippable_radius(1.0) - 15.430).abs() < 1e-3);
        // d = H: no chord, R_u,o = R_T.
        assert_eq!(radii.outer_radius(9.0), 4.0);
        // d = 0: 4 + sqrt(2·(9/cos 10°)·9 − 81) = 4 + sqrt(164.50 − 81) = 4 + 9.138 = 13.138.
        assert!(
            (radii.outer_radius(0.0) - 13.138).abs() < 1e-3,
            "{}",
            radii.outer_radius(0.0)
        );
    }
}
