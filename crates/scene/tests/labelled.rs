#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Property tests of the labelled benchmark scenes.

use gtd_scene::{labelled_scene, FeatureKind, LabelledSceneSpec, SurfaceLabel};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Any seed and tilt: one label per point, points inside the square (up to the second
    /// view's millimetres), positive labels only on rocks of radius 0.10–0.20 m, within the cap
    /// radius of a rock's top, and the same scene for the same spec.
    #[test]
    fn labels_match_the_features(index in 0u64..1000, tilt in 0.0f64..35.0, views in any::<bool>()) {
        let spec = LabelledSceneSpec {
            half_extent: 0.7,
            spacing: 0.02,
            tilt_deg: tilt,
            second_view: views,
            ..LabelledSceneSpec::benchmark(index)
        };
        let scene = labelled_scene(&spec).unwrap();
        prop_assert_eq!(scene.points.len(), scene.labels.len());
        prop_assert_eq!(&scene, &labelled_scene(&spec).unwrap());
        for f in &scene.features {
            if f.kind == FeatureKind::Rock {
                prop_assert!((0.10..=0.20).contains(&f.radius));
            }
        }
        for (p, l) in scene.points.iter().zip(&scene.labels) {
            prop_assert!(p.x.abs() <= 0.72 && p.y.abs() <= 0.72, "{p}");
            if *l == SurfaceLabel::RockTop {
                let on_rock = scene.features.iter().any(|f| {
                    f.is_graspable()
                        && (p.truncate() - f.top.truncate()).length() <= spec.cap_radius + 0.01
                });
                prop_assert!(on_rock, "{p}");
            }
        }
    }
}
