//! Method `gtd` on primitive shapes (SPEC "Two methods" 5 and 6, issue 14 goals): targets at the
//! tops of domes of radius 0.10–0.20 m, at a cone's tip and a capsule's ends; none on the
//! 0.05 m dome, none at a shape's foot; every target carries a right-handed pose whose approach
//! points into free space.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DVec2, DVec3};
use gtd_pipeline::{preset, Detection, Method, Pipeline};
use gtd_scene::{Cone, HalfCapsule, Hemisphere, Scene, Shape};

fn scene() -> Scene {
    let mut s = Scene::new("gtd-primitives", DVec2::new(0.9, 0.75)).unwrap();
    for (k, (x, r)) in [(-0.5, 0.20), (0.05, 0.10), (0.55, 0.05)]
        .into_iter()
        .enumerate()
    {
        let centre = DVec3::new(x, -0.35, 0.0);
        s.add(
            format!("dome-{k}"),
            Shape::Hemisphere(Hemisphere { centre, radius: r }),
        )
        .unwrap();
    }
    let cone = Cone {
        base_centre: DVec3::new(-0.5, 0.35, 0.0),
        base_radius: 0.15,
        height: 0.125,
    };
    s.add("cone", Shape::Cone(cone)).unwrap();
    let capsule = HalfCapsule {
        centre: DVec3::new(0.15, 0.35, 0.0),
        radius: 0.10,
        length: 0.4,
    };
    s.add("capsule", Shape::HalfCapsule(capsule)).unwrap();
    s.add(
        "pebble",
        Shape::Hemisphere(Hemisphere {
            centre: DVec3::new(0.6, 0.35, 0.0),
            radius: 0.04,
        }),
    )
    .unwrap();
    s
}

fn detect(method: Method) -> Detection {
    let cloud = scene().sample_surface(10_000.0, 0.001, 5).unwrap();
    let mut c = preset("scenario1").unwrap();
    c.method = method;
    c.grid.voxel_size = 0.01;
    c.gripper.h_add = 1;
    Pipeline::new(c).unwrap().run(&cloud).unwrap()
}

fn near(d: &Detection, at: DVec2, radius: f64) -> usize {
    d.targets
        .iter()
        .filter(|t| (t.centroid_input.truncate() - at).length() < radius)
        .count()
}

#[test]
fn gtd_targets_sit_on_graspable_features_only() {
    let d = detect(Method::Gtd);
    assert_eq!(d.method, Method::Gtd);
    assert_eq!(d.grasp.len(), d.scores.len());
    for (x, r) in [(-0.5, 0.20), (0.05, 0.10)] {
        assert_eq!(
            near(&d, DVec2::new(x, -0.35), 0.04),
            1,
            "dome r {r}: {:?}",
            d.targets
        );
        // The best voxel is at the top, not on the rim.
        let top = DVec2::new(x, -0.35);
        assert!(
            d.targets
                .iter()
                .any(|t| (t.best_input.truncate() - top).length() < 0.03),
            "dome r {r}: best voxels {:?}",
            d.targets.iter().map(|t| t.best_input).collect::<Vec<_>>()
        );
    }
    assert_eq!(near(&d, DVec2::new(0.55, -0.35), 0.12), 0, "0.05 m dome");
    assert_eq!(near(&d, DVec2::new(0.6, 0.35), 0.1), 0, "pebble");
    assert_eq!(near(&d, DVec2::new(-0.5, 0.35), 0.04), 1, "cone tip");
    // The capsule's two ends (cap centres at y = 0.25 and 0.45), not its middle.
    assert_eq!(
        near(&d, DVec2::new(0.15, 0.35 - 0.12), 0.06),
        1,
        "capsule end"
    );
    assert_eq!(
        near(&d, DVec2::new(0.15, 0.35 + 0.12), 0.06),
        1,
        "capsule end"
    );
    assert_eq!(d.targets.len(), 5, "{:#?}", d.targets);
    for t in &d.targets {
        assert!(t.best_input.z > 0.05, "target at a foot: {t:?}");
        let pose = t.pose.expect("gtd targets carry a pose");
        for p in [pose.terrain, pose.input] {
            assert!((p.rotation().determinant() - 1.0).abs() < 1e-9);
            assert!((p.x_axis.cross(p.y_axis) - p.approach).length() < 1e-9);
        }
        // Input frame = world, z up: the approach points up, out of the surface.
        assert!(pose.input.approach.z > 0.3, "{pose:?}");
        assert!(pose.fit.free > 0.99 && pose.fit.wrap > 0.5 && pose.fit.contact > 0.5);
    }
}

#[test]
fn thesis_method_has_no_grasp_scores_or_poses() {
    let d = detect(Method::Thesis);
    assert!(d.grasp.is_empty());
    assert!(d.targets.iter().all(|t| t.pose.is_none()));
    assert!(!d.timings.iter().any(|t| t.stage == "grasp"));
}
