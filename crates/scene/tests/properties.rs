#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Property tests of the ray/shape invariants.

use glam::{DVec2, DVec3};
use gtd_scene::{Cone, Cuboid, HalfCapsule, Hemisphere, Scene, Shape};
use proptest::prelude::*;
use std::sync::OnceLock;

/// The built-in scenes, built once for all cases.
fn scenes() -> &'static [Scene; 3] {
    static SCENES: OnceLock<[Scene; 3]> = OnceLock::new();
    SCENES.get_or_init(|| [Scene::primitives(), Scene::slopes(), Scene::rocks(17)])
}

/// Signed boundary function: 0 on the surface, < 0 inside, > 0 outside.
fn boundary(shape: &Shape, p: DVec3) -> f64 {
    match shape {
        Shape::Hemisphere(h) => ((p - h.centre).length() - h.radius).max(h.centre.z - p.z),
        Shape::HalfCapsule(c) => {
            let half_axis = 0.5 * c.length - c.radius;
            let nearest = DVec3::new(
                c.centre.x,
                p.y.clamp(c.centre.y - half_axis, c.centre.y + half_axis),
                c.centre.z,
            );
            ((p - nearest).length() - c.radius).max(c.centre.z - p.z)
        }
        Shape::Cone(c) => {
            let d = p - c.base_centre;
            let rho = d.x.hypot(d.y);
            let slant = c.base_radius.hypot(c.height);
            // Distance-like measure to the mantle plane through the axis.
            let mantle = (rho * c.height - (c.height - d.z) * c.base_radius) / slant;
            mantle.max(-d.z).max(d.z - c.height)
        }
        Shape::Cuboid(b) => {
            let centre = 0.5 * (b.min + b.max);
            let half = 0.5 * (b.max - b.min);
            ((p - centre).abs() - half).max_element()
        }
        _ => unreachable!("only primitives here"),
    }
}

fn primitive() -> impl Strategy<Value = Shape> {
    let centre = (-1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y)| DVec3::new(x, y, 0.0));
    prop_oneof![
        (centre.clone(), 0.02..0.5f64)
            .prop_map(|(centre, radius)| Shape::Hemisphere(Hemisphere { centre, radius })),
        (centre.clone(), 0.02..0.3f64, 1.0..4.0f64).prop_map(|(centre, radius, ratio)| {
            Shape::HalfCapsule(HalfCapsule {
                centre,
                radius,
                length: 2.0 * radius * ratio,
            })
        }),
        (centre.clone(), 0.02..0.4f64, 0.02..0.5f64).prop_map(
            |(base_centre, base_radius, height)| Shape::Cone(Cone {
                base_centre,
                base_radius,
                height
            })
        ),
        (centre, 0.02..0.6f64, 0.02..0.6f64, 0.02..0.6f64).prop_map(|(c, sx, sy, sz)| {
            Shape::Cuboid(Cuboid::on_ground(c.x, c.y, DVec3::new(sx, sy, sz)))
        }),
    ]
}

/// A ray from a random point around the shape towards a random point of its bounding box.
fn ray_towards(shape: &Shape, origin_dir: DVec3, distance: f64, target: DVec3) -> (DVec3, DVec3) {
    let (min, max) = shape.bounds();
    let aim = min + (max - min) * target;
    let origin = aim + origin_dir.normalize_or(DVec3::Z) * distance;
    (origin, aim - origin)
}

fn unit_cube() -> impl Strategy<Value = DVec3> {
    (0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn direction() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, -1.0..1.0f64, -0.3..1.0f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// A hit lies on the surface, the ray is outside just before it, and a miss really misses.
    #[test]
    fn primitive_hits_are_on_the_surface(
        shape in primitive(),
        from in direction(),
        distance in 0.7..3.0f64,
        target in unit_cube(),
        dir_scale in 0.1..10.0f64,
    ) {
        let (origin, to_target) = ray_towards(&shape, from, distance, target);
        prop_assume!(boundary(&shape, origin) > 1e-6);
        let dir = to_target * dir_scale;
        match shape.intersect(origin, dir) {
            Some(t) => {
                prop_assert!(t > 0.0);
                let hit = origin + t * dir;
                prop_assert!(boundary(&shape, hit).abs() < 1e-9, "hit {hit} boundary {}", boundary(&shape, hit));
                let before = origin + (t - 1e-6 / dir.length()) * dir;
                prop_assert!(boundary(&shape, before) > 0.0);
                // Scaling the direction scales t inversely.
                let t2 = shape.intersect(origin, dir * 2.0).unwrap();
                prop_assert!((t2 * 2.0 - t).abs() <= 1e-9 * t.max(1.0));
            }
            None => {
                for k in 0..=400 {
                    let p = origin + (k as f64 / 100.0) * dir / dir_scale;
                    prop_assert!(boundary(&shape, p) > -1e-9, "missed an interior point {p}");
                }
            }
        }
    }

    /// A vertical ray from above finds exactly the top surface `height_at` reports.
    #[test]
    fn vertical_rays_agree_with_height_at(
        scene_index in 0usize..3,
        u in -1.0..1.0f64,
        v in -1.0..1.0f64,
    ) {
        let scene = &scenes()[scene_index];
        let half = scene.ground().half_extent;
        let (x, y) = (u * half.x, v * half.y);
        let top = 3.0;
        let t = scene.intersect(DVec3::new(x, y, top), DVec3::NEG_Z).unwrap();
        let h = scene.height_at(x, y).unwrap();
        prop_assert!((top - t - h).abs() < 1e-9, "({x}, {y}): ray {} vs height_at {h}", top - t);
    }

}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    /// Slanted rays into a scene never stop above the top surface, and the path before the hit
    /// is above it too (no surface was skipped), checked at 1 mm steps.
    #[test]
    fn slanted_scene_hits_are_visible_surface(
        scene_index in 0usize..3,
        origin_xy in (-1.0..1.0f64, -1.0..1.0f64),
        height in 0.3..1.0f64,
        azimuth in 0.0..std::f64::consts::TAU,
        elevation in -1.4..-0.2f64,
    ) {
        let scene = &scenes()[scene_index];
        let origin = DVec3::new(origin_xy.0, origin_xy.1, height);
        prop_assume!(scene.height_at(origin.x, origin.y).is_some_and(|h| h < height - 0.05));
        let dir = DVec3::new(elevation.cos() * azimuth.cos(), elevation.cos() * azimuth.sin(), elevation.sin());
        if let Some(t) = scene.intersect(origin, dir) {
            let hit = origin + t * dir;
            let h = scene.height_at(hit.x, hit.y).unwrap_or(f64::NEG_INFINITY);
            prop_assert!(hit.z <= h + 1e-9, "hit {hit} above the top surface {h}");
            let steps = (t / 1e-3) as usize;
            for k in 0..steps.saturating_sub(1) {
                let p = origin + (k as f64 * 1e-3) * dir;
                if let Some(h) = scene.height_at(p.x, p.y) {
                    prop_assert!(p.z >= h - 1e-9, "ray passed below the surface at {p} (h = {h}) before t = {t}");
                }
            }
        }
    }

    /// Sampling is reproducible and every seed gives a different cloud.
    #[test]
    fn sampling_reproducible(seed in any::<u64>()) {
        let mut scene = Scene::new("one", DVec2::splat(0.3)).unwrap();
        scene.add("cone", Shape::Cone(Cone { base_centre: DVec3::ZERO, base_radius: 0.15, height: 0.2 })).unwrap();
        let a = scene.sample_surface(4_000.0, 0.001, seed).unwrap();
        prop_assert_eq!(&a, &scene.sample_surface(4_000.0, 0.001, seed).unwrap());
        prop_assert_ne!(&a, &scene.sample_surface(4_000.0, 0.001, seed.wrapping_add(1)).unwrap());
    }
}
