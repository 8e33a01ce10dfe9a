//! Scenes: a ground rectangle plus named solids, and the built-in test scenes.

use std::fmt;

use glam::{DVec2, DVec3};

use crate::geometry::aabb;
use crate::implicit::{Bump, Hills, Rock};
use crate::rng::SplitMix64;
use crate::shapes::{positive, Cone, Ground, HalfCapsule, Hemisphere, Shape};
use crate::SceneError;

/// A named solid of a [`Scene`].
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Unique, descriptive name, e.g. `hemisphere-1`.
    pub name: String,
    /// The solid.
    pub shape: Shape,
}

impl fmt::Display for SceneObject {
    /// One line: name, kind, reference centre and size.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = self.shape.centre();
        write!(
            f,
            "{:<16} {:<13} centre ({:+.3}, {:+.3}, {:+.3}) m  {}",
            self.name,
            self.shape.kind(),
            c.x,
            c.y,
            c.z,
            self.shape.size_description()
        )
    }
}

/// What a scene ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HitTarget {
    /// The ground plane.
    Ground,
    /// The object with this index in [`Scene::objects`].
    Object(usize),
}

/// A terrain scene: the ground rectangle `z = 0` and solids standing on it. Solids may overlap;
/// the terrain is their union.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    name: String,
    ground: Ground,
    objects: Vec<SceneObject>,
}

impl Scene {
    /// An empty scene with a ground of `2·half_extent` side lengths centred on the origin.
    ///
    /// # Errors
    /// A non-positive or non-finite half extent (named `ground.half_extent.x`/`.y`).
    pub fn new(name: impl Into<String>, ground_half_extent: DVec2) -> Result<Self, SceneError> {
        positive("ground.half_extent.x", ground_half_extent.x)?;
        positive("ground.half_extent.y", ground_half_extent.y)?;
        Ok(Self {
            name: name.into(),
            ground: Ground {
                half_extent: ground_half_extent,
            },
            objects: Vec::new(),
        })
    }

    /// Adds a named solid.
    ///
    /// # Errors
    /// An invalid shape dimension (named) or a name already used in the scene.
    pub fn add(&mut self, name: impl Into<String>, shape: Shape) -> Result<(), SceneError> {
        let name = name.into();
        shape.validate()?;
        if self.objects.iter().any(|o| o.name == name) {
            return Err(SceneError::DuplicateName { name });
        }
        self.objects.push(SceneObject { name, shape });
        Ok(())
    }

    /// The scene's name (`primitives`, `slopes`, `rocks:SEED`, or user-given).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The ground rectangle.
    pub fn ground(&self) -> &Ground {
        &self.ground
    }

    /// The solids, in insertion order.
    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    /// One descriptive line per solid (see [`SceneObject`]'s `Display`).
    pub fn describe(&self) -> Vec<String> {
        self.objects.iter().map(ToString::to_string).collect()
    }

    /// Axis-aligned bounds `(min, max)` of ground and solids.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let h = self.ground.half_extent;
        let mut min = DVec3::new(-h.x, -h.y, 0.0);
        let mut max = DVec3::new(h.x, h.y, 0.0);
        for object in &self.objects {
            let (lo, hi) = object.shape.bounds();
            min = min.min(lo);
            max = max.max(hi);
        }
        (min, max)
    }

    /// Nearest `t > 0` at which `origin + t·dir` meets the terrain (ground or any solid), i.e.
    /// the visible surface: everything behind it is occluded. `dir` need not be a unit vector.
    ///
    /// ```rust
    /// use glam::DVec3;
    /// let scene = gtd_scene::Scene::primitives();
    /// // Straight down onto the top of the largest hemisphere (radius 0.25 at x = y = −1).
    /// let t = scene.intersect(DVec3::new(-1.0, -1.0, 2.0), DVec3::NEG_Z).unwrap();
    /// assert!((2.0 - t - 0.25).abs() < 1e-12);
    /// ```
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        self.intersect_target(origin, dir).map(|(t, _)| t)
    }

    /// As [`Scene::intersect`], also telling what was hit. Ties go to the ground, then to the
    /// earlier object.
    pub fn intersect_target(&self, origin: DVec3, dir: DVec3) -> Option<(f64, HitTarget)> {
        self.intersect_target_before(origin, dir, f64::INFINITY)
    }

    /// As [`Scene::intersect_target`], counting only hits with `t ≤ t_max` (what a sensor of
    /// bounded range needs; sphere-traced solids stop searching there).
    pub fn intersect_target_before(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
    ) -> Option<(f64, HitTarget)> {
        let mut best = self
            .ground
            .intersect(origin, dir)
            .filter(|&t| t <= t_max)
            .map(|t| (t, HitTarget::Ground));
        for (index, object) in self.objects.iter().enumerate() {
            let (min, max) = object.shape.bounds();
            let reach = aabb(origin, dir, min, max);
            let nearest_so_far = best.map_or(t_max, |(t, _)| t);
            // Skip solids whose bounds lie entirely behind the origin or beyond the best hit.
            if reach.is_empty() || reach.exit <= 0.0 || reach.enter >= nearest_so_far {
                continue;
            }
            if let Some(t) = object.shape.intersect_before(origin, dir, nearest_so_far) {
                if t < nearest_so_far || (best.is_none() && t <= nearest_so_far) {
                    best = Some((t, HitTarget::Object(index)));
                }
            }
        }
        best
    }

    /// Height of the terrain's top surface over `(x, y)`: the highest of ground and solids,
    /// `None` where there is neither.
    ///
    /// ```rust
    /// let scene = gtd_scene::Scene::primitives();
    /// assert_eq!(scene.height_at(0.0, 0.0), Some(0.10)); // top of the middle half capsule
    /// assert_eq!(scene.height_at(0.3, 0.5), Some(0.0)); // bare ground
    /// assert_eq!(scene.height_at(5.0, 0.0), None); // off the map
    /// ```
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let mut best = self.ground.height_at(x, y);
        for object in &self.objects {
            let (min, max) = object.shape.bounds();
            if x < min.x || x > max.x || y < min.y || y > max.y {
                continue;
            }
            if best.is_some_and(|b| b >= max.z) {
                continue;
            }
            if let Some(h) = object.shape.height_at(x, y) {
                best = Some(best.map_or(h, |b| b.max(h)));
            }
        }
        best
    }

    /// Scenario 1 of the thesis (Sec. 4.2.1), exactly as docs/METHOD.md defines it: a 3 m × 3 m ground and
    /// three rows of five shapes at x = −1.0, −0.5, 0, 0.5, 1.0 — hemispheres at y = −1.0 of
    /// radius 0.25 … 0.05; half capsules along y at y = 0 of radius × length 0.15 × 0.6 …
    /// 0.05 × 0.2; cones at y = +1.0 of base radius 0.15 and height 0.20 … 0.05. Objects are
    /// named `hemisphere-1` … `cone-5`, numbered along +x.
    ///
    /// ```rust
    /// let scene = gtd_scene::Scene::primitives();
    /// assert_eq!(scene.objects().len(), 15);
    /// for line in scene.describe() {
    ///     println!("{line}");
    /// }
    /// ```
    pub fn primitives() -> Scene {
        const XS: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];
        const HEMISPHERE_RADII: [f64; 5] = [0.25, 0.20, 0.15, 0.10, 0.05];
        const CAPSULES: [(f64, f64); 5] = [
            (0.15, 0.6),
            (0.125, 0.5),
            (0.10, 0.4),
            (0.075, 0.3),
            (0.05, 0.2),
        ];
        const CONE_BASE_RADIUS: f64 = 0.15;
        const CONE_HEIGHTS: [f64; 5] = [0.20, 0.1625, 0.125, 0.0875, 0.05];
        let mut objects = Vec::with_capacity(15);
        for (k, (&x, &radius)) in XS.iter().zip(&HEMISPHERE_RADII).enumerate() {
            objects.push(SceneObject {
                name: format!("hemisphere-{}", k + 1),
                shape: Shape::Hemisphere(Hemisphere {
                    centre: DVec3::new(x, -1.0, 0.0),
                    radius,
                }),
            });
        }
        for (k, (&x, &(radius, length))) in XS.iter().zip(&CAPSULES).enumerate() {
            objects.push(SceneObject {
                name: format!("half-capsule-{}", k + 1),
                shape: Shape::HalfCapsule(HalfCapsule {
                    centre: DVec3::new(x, 0.0, 0.0),
                    radius,
                    length,
                }),
            });
        }
        for (k, (&x, &height)) in XS.iter().zip(&CONE_HEIGHTS).enumerate() {
            objects.push(SceneObject {
                name: format!("cone-{}", k + 1),
                shape: Shape::Cone(Cone {
                    base_centre: DVec3::new(x, 1.0, 0.0),
                    base_radius: CONE_BASE_RADIUS,
                    height,
                }),
            });
        }
        Scene {
            name: "primitives".into(),
            ground: Ground {
                half_extent: DVec2::splat(1.5),
            },
            objects,
        }
    }

    /// Scenario 2 kind (Sec. 4.2.2): a 3 m × 3 m smooth terrain with a depression around the
    /// origin (where the robot stands) rising 0.12 m to a rim between radii 0.45 and 1.1 m, a
    /// gentle tilt of 2 % along +x, and nine Gaussian bumps of 0.06 … 0.18 m height (σ 0.10 …
    /// 0.22 m) on the slopes. Fixed, no seed.
    pub fn slopes() -> Scene {
        // (x, y, amplitude, sigma)
        const BUMPS: [(f64, f64, f64, f64); 9] = [
            (0.85, 0.10, 0.16, 0.16),
            (0.45, 0.80, 0.10, 0.12),
            (-0.35, 0.90, 0.18, 0.20),
            (-0.95, 0.25, 0.08, 0.10),
            (-0.80, -0.60, 0.14, 0.18),
            (-0.10, -0.95, 0.12, 0.14),
            (0.70, -0.75, 0.06, 0.11),
            (1.20, 1.10, 0.15, 0.22),
            (-1.15, 1.15, 0.10, 0.15),
        ];
        let bumps = BUMPS
            .iter()
            .map(|&(x, y, amplitude, sigma)| Bump {
                centre: DVec2::new(x, y),
                amplitude,
                sigma,
            })
            .collect();
        let half_extent = DVec2::splat(1.5);
        let hills = Hills::build(half_extent, 0.12, (0.45, 1.1), DVec2::new(0.02, 0.0), bumps);
        Scene {
            name: "slopes".into(),
            ground: Ground { half_extent },
            objects: vec![SceneObject {
                name: "hills".into(),
                shape: Shape::Hills(hills),
            }],
        }
    }

    /// Scenario 4 kind (Sec. 4.2.4): a 2 m × 2 m ground with eleven seeded irregular rocks
    /// (noise-perturbed superellipsoids with steep sides, partly sunk, 0.08 … 0.22 m typical
    /// half-width) on non-overlapping footprints. Bit-identical for the same seed on every machine.
    ///
    /// ```rust
    /// let a = gtd_scene::Scene::rocks(7);
    /// assert_eq!(a, gtd_scene::Scene::rocks(7));
    /// assert_ne!(a, gtd_scene::Scene::rocks(8));
    /// ```
    pub fn rocks(seed: u64) -> Scene {
        const ROCK_COUNT: usize = 11;
        const PLACEMENT_ATTEMPTS: usize = 2_000;
        let half_extent = DVec2::splat(1.0);
        let mut rng = SplitMix64::new(seed);
        let mut placed: Vec<(DVec2, f64)> = Vec::new();
        let mut objects = Vec::new();
        for _ in 0..PLACEMENT_ATTEMPTS {
            if objects.len() == ROCK_COUNT {
                break;
            }
            let scale = rng.uniform(0.08, 0.22);
            let footprint = 1.8 * scale; // covers the semi-axes times the superellipsoid bulge
            let centre = DVec2::new(
                rng.uniform(-0.85 + footprint * 0.5, 0.85 - footprint * 0.5),
                rng.uniform(-0.85 + footprint * 0.5, 0.85 - footprint * 0.5),
            );
            let rock_seed = rng.next_u64();
            if placed
                .iter()
                .any(|&(c, r)| c.distance(centre) < r + footprint)
            {
                continue;
            }
            placed.push((centre, footprint));
            objects.push(SceneObject {
                name: format!("rock-{}", objects.len() + 1),
                shape: Shape::Rock(Rock::generate(centre.x, centre.y, scale, rock_seed)),
            });
        }
        Scene {
            name: format!("rocks:{seed}"),
            ground: Ground { half_extent },
            objects,
        }
    }

    /// A built-in scene by name: `primitives`, `slopes`, or `rocks:SEED` (`rocks` alone means
    /// seed 0).
    ///
    /// ```rust
    /// use gtd_scene::Scene;
    /// assert_eq!(Scene::by_name("rocks:42").unwrap(), Scene::rocks(42));
    /// assert!(Scene::by_name("volcano").is_err());
    /// ```
    ///
    /// # Errors
    /// [`SceneError::UnknownScene`] for any other name or a seed that is not a `u64`.
    pub fn by_name(name: &str) -> Result<Scene, SceneError> {
        let trimmed = name.trim();
        match trimmed {
            "primitives" => Ok(Scene::primitives()),
            "slopes" => Ok(Scene::slopes()),
            "rocks" => Ok(Scene::rocks(0)),
            _ => trimmed
                .strip_prefix("rocks:")
                .and_then(|seed| seed.trim().parse::<u64>().ok())
                .map(Scene::rocks)
                .ok_or_else(|| SceneError::UnknownScene {
                    name: name.to_owned(),
                }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_layout_matches_spec() {
        let scene = Scene::primitives();
        assert_eq!(scene.ground().half_extent, DVec2::splat(1.5));
        let objects = scene.objects();
        assert_eq!(objects.len(), 15);
        let xs = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let radii = [0.25, 0.20, 0.15, 0.10, 0.05];
        let capsules = [
            (0.15, 0.6),
            (0.125, 0.5),
            (0.10, 0.4),
            (0.075, 0.3),
            (0.05, 0.2),
        ];
        let heights = [0.20, 0.1625, 0.125, 0.0875, 0.05];
        for k in 0..5 {
            match &objects[k].shape {
                Shape::Hemisphere(h) => {
                    assert_eq!(h.centre, DVec3::new(xs[k], -1.0, 0.0));
                    assert_eq!(h.radius, radii[k]);
                }
                other => panic!("expected hemisphere, got {other:?}"),
            }
            match &objects[5 + k].shape {
                Shape::HalfCapsule(c) => {
                    assert_eq!(c.centre, DVec3::new(xs[k], 0.0, 0.0));
                    assert_eq!((c.radius, c.length), capsules[k]);
                }
                other => panic!("expected half capsule, got {other:?}"),
            }
            match &objects[10 + k].shape {
                Shape::Cone(c) => {
                    assert_eq!(c.base_centre, DVec3::new(xs[k], 1.0, 0.0));
                    assert_eq!(c.base_radius, 0.15);
                    assert_eq!(c.height, heights[k]);
                }
                other => panic!("expected cone, got {other:?}"),
            }
        }
        assert_eq!(objects[0].name, "hemisphere-1");
        assert_eq!(objects[14].name, "cone-5");
        for object in objects {
            object.shape.validate().unwrap();
        }
        // Tops of the shapes through height_at.
        assert_eq!(scene.height_at(-1.0, -1.0), Some(0.25));
        assert_eq!(scene.height_at(-1.0, 0.0), Some(0.15));
        let cap_end = scene.height_at(-1.0, 0.29).unwrap();
        assert!((cap_end - (0.15f64 * 0.15 - 0.14f64 * 0.14).sqrt()).abs() < 1e-12);
        assert_eq!(scene.height_at(-1.0, 1.0), Some(0.20));
        assert_eq!(scene.height_at(1.0, 1.0), Some(0.05));
        let line = objects[5].to_string();
        assert!(
            line.contains("half-capsule") && line.contains("0.6"),
            "{line}"
        );
    }

    #[test]
    fn by_name_parses() {
        assert_eq!(Scene::by_name("primitives").unwrap().name(), "primitives");
        assert_eq!(Scene::by_name("slopes").unwrap().name(), "slopes");
        assert_eq!(Scene::by_name("rocks:3").unwrap().name(), "rocks:3");
        let err = Scene::by_name("rocks:x").unwrap_err().to_string();
        assert!(err.contains("rocks:x"), "{err}");
    }

    #[test]
    fn rocks_are_placed_and_visible() {
        let scene = Scene::rocks(1);
        assert_eq!(scene.objects().len(), 11);
        for object in scene.objects() {
            let c = object.shape.centre();
            let top = scene.height_at(c.x, c.y).unwrap();
            assert!(top > 0.02, "{object}: top {top}");
        }
        let (_, max) = scene.bounds();
        assert!(max.x <= 1.0 + 0.3 && max.y <= 1.0 + 0.3);
    }

    #[test]
    fn add_rejects_duplicates_and_bad_shapes() {
        let mut scene = Scene::new("test", DVec2::splat(1.0)).unwrap();
        let shape = Shape::Hemisphere(Hemisphere {
            centre: DVec3::ZERO,
            radius: 0.1,
        });
        scene.add("a", shape.clone()).unwrap();
        assert!(matches!(
            scene.add("a", shape),
            Err(SceneError::DuplicateName { .. })
        ));
        let bad = Shape::Hemisphere(Hemisphere {
            centre: DVec3::ZERO,
            radius: -0.1,
        });
        assert!(scene.add("b", bad).is_err());
        assert!(Scene::new("bad", DVec2::new(0.0, 1.0)).is_err());
    }
}
