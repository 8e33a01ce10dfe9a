#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Pre-scan surface sampling: determinism, density, surface fidelity, errors.

use glam::{DVec2, DVec3};
use gtd_scene::{Cuboid, Scene, SceneError, Shape, MAX_SAMPLE_POINTS};

#[test]
fn sampling_is_deterministic_per_seed_and_differs_across_seeds() {
    for scene in [Scene::primitives(), Scene::slopes(), Scene::rocks(4)] {
        let a = scene.sample_surface(3_000.0, 0.002, 10).unwrap();
        let b = scene.sample_surface(3_000.0, 0.002, 10).unwrap();
        let c = scene.sample_surface(3_000.0, 0.002, 11).unwrap();
        assert_eq!(a, b, "{}", scene.name());
        assert_ne!(a, c, "{}", scene.name());
    }
}

#[test]
fn sampling_does_not_depend_on_thread_count() {
    let scene = Scene::rocks(2);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| scene.sample_surface(5_000.0, 0.001, 3).unwrap())
    };
    assert_eq!(run(1), run(3));
}

/// Noise-free samples are on the surface: top samples at `height_at`, face samples where the
/// top surface crosses their height within a micrometre.
fn assert_on_surface(scene: &Scene, cloud: &[DVec3]) -> (usize, usize) {
    let (mut top, mut face) = (0, 0);
    for p in cloud {
        let h = scene.height_at(p.x, p.y).unwrap();
        if (p.z - h).abs() < 1e-12 {
            top += 1;
            continue;
        }
        assert!(p.z < h, "sample {p} above the top surface {h}");
        let lowest_nearby = (0..16)
            .map(|k| {
                let angle = k as f64 * std::f64::consts::TAU / 16.0;
                let q = DVec2::new(p.x, p.y) + 1e-6 * DVec2::from_angle(angle);
                scene.height_at(q.x, q.y).unwrap_or(f64::NEG_INFINITY)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            lowest_nearby <= p.z + 1e-6,
            "face sample {p}: surface within 1 µm is no lower than {lowest_nearby}"
        );
        face += 1;
    }
    (top, face)
}

#[test]
fn noise_free_samples_lie_on_the_surface() {
    for scene in [Scene::primitives(), Scene::rocks(5), Scene::slopes()] {
        let cloud = scene.sample_surface(4_000.0, 0.0, 1).unwrap();
        let (top, face) = assert_on_surface(&scene, &cloud);
        assert!(top > 15_000, "{}: {top} top samples", scene.name());
        if scene.name() != "slopes" {
            assert!(face > 100, "{}: {face} face samples", scene.name());
        }
    }
}

#[test]
fn flat_ground_density_and_noise() {
    let scene = Scene::new("flat", DVec2::splat(1.5)).unwrap();
    // 1 cm cells tile the 3 m × 3 m ground exactly.
    let cloud = scene.sample_surface(10_000.0, 0.0, 0).unwrap();
    assert_eq!(cloud.len(), 90_000);
    assert!(cloud
        .iter()
        .all(|p| p.z == 0.0 && p.x.abs() <= 1.5 && p.y.abs() <= 1.5));
    let noisy = scene.sample_surface(10_000.0, 0.01, 0).unwrap();
    let n = noisy.len() as f64;
    let mean = noisy.iter().map(|p| p.z).sum::<f64>() / n;
    let sigma = (noisy.iter().map(|p| (p.z - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 2e-4, "mean {mean}");
    assert!((sigma - 0.01).abs() < 3e-4, "sigma {sigma}");
}

#[test]
fn vertical_faces_are_sampled_area_correctly() {
    let mut scene = Scene::new("box", DVec2::splat(1.0)).unwrap();
    scene
        .add(
            "box",
            Shape::Cuboid(Cuboid::on_ground(0.013, -0.021, DVec3::new(0.5, 0.5, 0.5))),
        )
        .unwrap();
    let density = 10_000.0;
    let cloud = scene.sample_surface(density, 0.0, 7).unwrap();
    // 4 m² seen from above plus four 0.5 × 0.5 m side faces.
    let expected = 5.0 * density;
    let ratio = cloud.len() as f64 / expected;
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "{} points, expected ≈ {expected}",
        cloud.len()
    );
    // Side-face points are on the box's vertical faces.
    let sides = cloud
        .iter()
        .filter(|p| p.z > 1e-9 && p.z < 0.5 - 1e-9)
        .collect::<Vec<_>>();
    assert!(sides.len() as f64 > 0.95 * density);
    for p in sides {
        let dx = (p.x - 0.013).abs();
        let dy = (p.y + 0.021).abs();
        assert!(
            ((dx - 0.25).abs() < 1e-8 && dy <= 0.25 + 1e-8)
                || ((dy - 0.25).abs() < 1e-8 && dx <= 0.25 + 1e-8),
            "{p} not on a side face"
        );
    }
}

#[test]
fn bad_arguments_are_rejected_with_names() {
    let scene = Scene::primitives();
    for (density, sigma, field) in [
        (0.0, 0.0, "density_per_m2"),
        (f64::NAN, 0.0, "density_per_m2"),
        (100.0, -1.0, "noise_sigma_m"),
        (100.0, f64::INFINITY, "noise_sigma_m"),
    ] {
        let err = scene.sample_surface(density, sigma, 0).unwrap_err();
        assert!(err.to_string().contains(field), "{err}");
    }
    match scene.sample_surface(1e12, 0.0, 0) {
        Err(SceneError::TooManyPoints { requested, limit }) => {
            assert!(requested > limit);
            assert_eq!(limit, MAX_SAMPLE_POINTS);
        }
        other => panic!("expected TooManyPoints, got {other:?}"),
    }
}
