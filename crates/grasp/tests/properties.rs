//! Property tests of the scorer's invariants.

mod common;

use common::{height_field, params, voxel_pivots};
use glam::DVec3;
use gtd_grasp::GraspScorer;
use proptest::prelude::*;

const CS: f64 = 0.01;

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any plane up to 35°, any azimuth, phase and noise up to 2 mm: G_P < 0.3 everywhere.
    #[test]
    fn planes_never_reach_0_3(tilt in 0.0f64..35.0, azimuth in 0.0f64..360.0,
                              phase in 0.0f64..1.0, noise in 0.0f64..0.002, seed in 0u64..1000) {
        let g = tilt.to_radians().tan();
        let (s, c) = azimuth.to_radians().sin_cos();
        let points = height_field(|x, y| g * (c * x + s * y) + phase * CS, 0.25, CS, noise, seed);
        let scorer = GraspScorer::new(&points, params("scar-e", CS)).unwrap();
        for pivot in voxel_pivots(&points, CS, |v| v.truncate().length() < 0.05) {
            let gp = scorer.score(pivot).graspability;
            prop_assert!(gp < 0.3, "tilt {tilt} azimuth {azimuth}: {gp}");
        }
    }

    /// On random bumpy terrain: G_P in [0, 1], finite figures, right-handed unit frames, and
    /// the same scores after a translation of the whole scene.
    #[test]
    fn scores_are_bounded_and_translation_invariant(
        a in prop::collection::vec((-0.3f64..0.3, -0.3f64..0.3, 0.0f64..0.25, 0.03f64..0.2), 1..4),
        offset in prop::array::uniform3(-1000.0f64..1000.0),
        seed in 0u64..1000,
    ) {
        let bumps = a.clone();
        let f = move |x: f64, y: f64| {
            bumps.iter().map(|(bx, by, h, w)| h * (-((x - bx).powi(2) + (y - by).powi(2)) / (w * w)).exp()).sum::<f64>()
        };
        let points = height_field(f, 0.4, CS, 0.001, seed);
        let p = params("scar-e", CS);
        let pivots = voxel_pivots(&points, CS, |v| v.truncate().length() < 0.3);
        let pivots: Vec<DVec3> = pivots.into_iter().step_by(7).collect();
        let scores = GraspScorer::new(&points, p).unwrap().score_all(&pivots);
        let shift = DVec3::from_array(offset);
        let moved: Vec<DVec3> = points.iter().map(|q| *q + shift).collect();
        let moved_pivots: Vec<DVec3> = pivots.iter().map(|q| *q + shift).collect();
        let moved_scores = GraspScorer::new(&moved, p).unwrap().score_all(&moved_pivots);
        for (s, m) in scores.iter().zip(&moved_scores) {
            prop_assert!((0.0..=1.0).contains(&s.graspability));
            prop_assert!(s.fit.clearance.is_finite() && s.fit.min_drop.is_finite());
            prop_assert!(s.fit.min_contact_slope_deg.is_finite() && s.fit.mean_contact_depth.is_finite());
            if let Some(pose) = s.pose {
                prop_assert!((pose.rotation().determinant() - 1.0).abs() < 1e-9);
                prop_assert!(pose.approach.z > 0.0);
            }
            prop_assert!((s.graspability - m.graspability).abs() < 1e-6,
                "{} vs {} after shifting by {shift}", s.graspability, m.graspability);
        }
    }
}
