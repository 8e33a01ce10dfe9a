//! The thesis's expectations for scenario 1, the primitive shapes (docs/METHOD.md "Scenario 1",
//! thesis Sec. 4.2.1), on the synthetic scene sampled as the demo does. Expectations our
//! result does not meet are listed in `fixtures/README.md` with the reason; they are printed
//! here but not asserted (the algorithm is not tuned to pass them).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::OnceLock;

use glam::{DVec2, DVec3};
use gtd_pipeline::{preset, Detection, Pipeline};
use gtd_scene::{Scene, Shape};

struct Voxel {
    p: DVec3,
    gp: f64,
}

/// The demo's run (scenario1 on the sampled primitive scene), computed once for all tests.
fn run() -> &'static (Scene, Detection) {
    static RUN: OnceLock<(Scene, Detection)> = OnceLock::new();
    RUN.get_or_init(|| {
        let scene = Scene::primitives();
        let cloud = scene
            .sample_surface(
                gtd_cli::scenario::DEMO_DENSITY,
                0.0,
                gtd_cli::scenario::DEMO_SEED,
            )
            .unwrap();
        let d = Pipeline::new(thesis_scenario1())
            .unwrap()
            .run(&cloud)
            .unwrap();
        (scene, d)
    })
}

/// The thesis's expectations are of method `thesis`.
fn thesis_scenario1() -> gtd_pipeline::Config {
    let mut c = preset("scenario1").unwrap();
    c.method = gtd_pipeline::Method::Thesis;
    c
}

/// Non-ground voxels (input = world frame) over the footprint of object `name`.
fn voxels_of(scene: &Scene, d: &Detection, name: &str) -> (Shape, Vec<Voxel>) {
    let o = scene.objects().iter().find(|o| o.name == name).unwrap();
    let (lo, hi) = o.shape.bounds();
    let v = d
        .scores
        .iter()
        .zip(&d.ground)
        .filter(|(_, g)| !**g)
        .map(|(s, _)| Voxel {
            p: d.frame.to_input(d.grid.centre(s.index)),
            gp: s.graspability,
        })
        .filter(|v| v.p.x >= lo.x && v.p.x <= hi.x && v.p.y >= lo.y && v.p.y <= hi.y)
        .collect();
    (o.shape.clone(), v)
}

fn max_gp<'a>(v: impl Iterator<Item = &'a Voxel>) -> f64 {
    v.map(|v| v.gp).fold(0.0, f64::max)
}

/// Highest G_P within `dz` below the shape's top.
fn top_gp(shape: &Shape, v: &[Voxel], dz: f64) -> f64 {
    let top = shape.bounds().1.z;
    max_gp(v.iter().filter(|v| v.p.z >= top - dz))
}

#[test]
fn thesis_expectations_for_the_primitive_shapes() {
    let (scene, d) = run();
    let top = |name: &str| {
        let (shape, v) = voxels_of(scene, d, name);
        top_gp(&shape, &v, 0.02)
    };
    let all = |name: &str| max_gp(voxels_of(scene, d, name).1.iter());
    for o in scene.objects() {
        println!(
            "{:<16} max G_P {:.3}  top (2 cm) G_P {:.3}",
            o.name,
            all(&o.name),
            top(&o.name)
        );
    }

    // Met: maxima at the top centre of hemispheres 2–4 (the top reaches the best score of the shape).
    for name in ["hemisphere-2", "hemisphere-3", "hemisphere-4"] {
        assert!(top(name) >= 0.95, "{name}: top G_P {:.3}", top(name));
        assert!(
            top(name) >= all(name) - 1e-9,
            "{name}: maximum not at the top"
        );
    }
    // Met: the middle cone has its maximum at the top.
    assert!(top("cone-3") >= 0.95 && top("cone-3") >= all("cone-3") - 1e-9);
    // Met: the large hemisphere's flat top is less graspable than the tops of hemispheres 2–4.
    for name in ["hemisphere-2", "hemisphere-3", "hemisphere-4"] {
        assert!(
            top("hemisphere-1") < top(name),
            "hemisphere-1 top {:.3} vs {name}",
            top("hemisphere-1")
        );
    }
    // Met: the capsules are graspable on their crest (top 2 cm).
    for name in ["half-capsule-2", "half-capsule-3", "half-capsule-4"] {
        assert!(top(name) >= 0.8, "{name}: crest G_P {:.3}", top(name));
    }
    // Met: the large capsule (crest from y = −0.15 to +0.15, caps beyond) has its crest maxima
    // towards both ends, not in the middle.
    let (shape, v) = voxels_of(scene, d, "half-capsule-1");
    let crest: Vec<&Voxel> = v
        .iter()
        .filter(|v| v.p.z >= shape.bounds().1.z - 0.02)
        .collect();
    let middle = max_gp(crest.iter().copied().filter(|v| v.p.y.abs() < 0.05));
    for (label, sign) in [("-y end", -1.0), ("+y end", 1.0)] {
        let end = max_gp(
            crest
                .iter()
                .copied()
                .filter(|v| (0.1..0.22).contains(&(sign * v.p.y))),
        );
        println!("half-capsule-1 crest: {label} {end:.3}, middle {middle:.3}");
        assert!(
            end > middle,
            "large capsule: {label} {end:.3} vs middle {middle:.3}"
        );
    }
}

#[test]
fn hemispheres_of_radius_10_to_20_cm_yield_a_target_at_their_top() {
    let (scene, d) = run();
    for name in ["hemisphere-2", "hemisphere-3", "hemisphere-4"] {
        let o = scene.objects().iter().find(|o| o.name == name).unwrap();
        let top = o.shape.centre() + DVec3::Z * (o.shape.bounds().1.z - o.shape.centre().z);
        let nearest = d
            .targets
            .iter()
            .map(|t| t.centroid_input)
            .min_by(|a, b| a.distance(top).total_cmp(&b.distance(top)))
            .unwrap();
        let horizontal = (nearest - top).truncate().length();
        println!("{name}: target centroid {nearest:?}, top {top:?}, {horizontal:.3} m off");
        assert!(
            horizontal <= 0.03 && (nearest.z - top.z).abs() <= 0.03,
            "{name}: nearest target {nearest:?} vs top {top:?}"
        );
    }
}

#[test]
fn flat_ground_yields_no_target() {
    let scene = Scene::new("flat", DVec2::splat(0.6)).unwrap();
    let cloud = scene.sample_surface(20_000.0, 0.001, 3).unwrap();
    let d = Pipeline::new(thesis_scenario1())
        .unwrap()
        .run(&cloud)
        .unwrap();
    assert!(!d.scores.is_empty());
    assert_eq!(d.peak_count(), 0);
    assert!(d.targets.is_empty(), "{:?}", d.targets);
}
