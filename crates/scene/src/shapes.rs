//! Analytic primitive solids standing on the ground plane, with exact ray intersection and
//! closed-form top-surface height.

use glam::{DVec2, DVec3};

use crate::geometry::{aabb, ball, first_crossing, half_space, quadric_set, Interval, QuadricSet};
use crate::implicit::{Hills, Rock};
use crate::SceneError;

/// The ground: the rectangle `|x| ≤ half_extent.x`, `|y| ≤ half_extent.y` of the plane `z = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Half side lengths in x and y \[m\] (a 3 m × 3 m ground has `(1.5, 1.5)`).
    pub half_extent: DVec2,
}

impl Ground {
    /// Nearest `t > 0` with `origin + t·dir` on the ground rectangle.
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        if dir.z == 0.0 {
            return None;
        }
        let t = -origin.z / dir.z;
        let hit = origin + t * dir;
        (t > 0.0 && self.contains_xy(hit.x, hit.y)).then_some(t)
    }

    /// `Some(0.0)` inside the rectangle, `None` outside.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.contains_xy(x, y).then_some(0.0)
    }

    fn contains_xy(&self, x: f64, y: f64) -> bool {
        x.abs() <= self.half_extent.x && y.abs() <= self.half_extent.y
    }
}

/// Upper half of a ball: `|p − centre| ≤ radius`, `z ≥ centre.z` (the flat face lies on the
/// plane through `centre`, normally the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hemisphere {
    /// Centre of the flat base \[m\].
    pub centre: DVec3,
    /// Radius \[m\].
    pub radius: f64,
}

impl Hemisphere {
    /// Nearest `t > 0` where the ray crosses the surface (exact, quadratic).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let mut pieces = [ball(origin, dir, self.centre, self.radius).intersect(above(
            origin,
            dir,
            self.centre.z,
        ))];
        first_crossing(&mut pieces)
    }

    /// Height of the dome over `(x, y)`, `None` outside its footprint.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let rho_sq = (x - self.centre.x).powi(2) + (y - self.centre.y).powi(2);
        let r_sq = self.radius * self.radius;
        (rho_sq <= r_sq).then(|| self.centre.z + (r_sq - rho_sq).sqrt())
    }
}

/// Upper half of a capsule lying along y: a half cylinder of `radius` closed by two quarter
/// spheres, `length` end to end (so the cylinder part is `length − 2·radius` long). The axis
/// runs through `centre` parallel to y; the flat face lies on the plane `z = centre.z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfCapsule {
    /// Centre of the axis (and of the flat base) \[m\].
    pub centre: DVec3,
    /// Radius of the cylinder and of the end caps \[m\].
    pub radius: f64,
    /// Total length along y, caps included \[m\]; at least `2·radius`.
    pub length: f64,
}

impl HalfCapsule {
    fn axis_ends(&self) -> (DVec3, DVec3) {
        let half_axis = (0.5 * self.length - self.radius).max(0.0);
        (
            self.centre - DVec3::Y * half_axis,
            self.centre + DVec3::Y * half_axis,
        )
    }

    /// Nearest `t > 0` where the ray crosses the surface (exact: cylinder and spheres).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let (start, end) = self.axis_ends();
        let keep_above = above(origin, dir, self.centre.z);
        let o = origin - self.centre;
        let cylinder = match quadric_set(
            dir.x * dir.x + dir.z * dir.z,
            2.0 * (o.x * dir.x + o.z * dir.z),
            o.x * o.x + o.z * o.z - self.radius * self.radius,
        ) {
            QuadricSet::One(interval) => interval,
            QuadricSet::TwoRays { .. } => Interval::EMPTY,
        };
        let slab = half_space(origin, dir, DVec3::Y, end.y).intersect(half_space(
            origin,
            dir,
            -DVec3::Y,
            -start.y,
        ));
        let mut pieces = [
            cylinder.intersect(slab).intersect(keep_above),
            ball(origin, dir, start, self.radius).intersect(keep_above),
            ball(origin, dir, end, self.radius).intersect(keep_above),
        ];
        first_crossing(&mut pieces)
    }

    /// Height of the top surface over `(x, y)`, `None` outside the footprint.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let (start, end) = self.axis_ends();
        let nearest_axis_y = y.clamp(start.y, end.y);
        let d_sq = (x - self.centre.x).powi(2) + (y - nearest_axis_y).powi(2);
        let r_sq = self.radius * self.radius;
        (d_sq <= r_sq).then(|| self.centre.z + (r_sq - d_sq).sqrt())
    }
}

/// Upright right circular cone with its base disc centred on `base_centre`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// Centre of the base disc \[m\].
    pub base_centre: DVec3,
    /// Base radius \[m\].
    pub base_radius: f64,
    /// Height from base to apex \[m\].
    pub height: f64,
}

impl Cone {
    /// Nearest `t > 0` where the ray crosses the surface (exact quadric ∩ slab).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        let o = origin - self.base_centre;
        let k = self.base_radius / self.height;
        let k_sq = k * k;
        // Inside the (double) cone: x² + y² ≤ k²·(height − z)².
        let w = self.height - o.z;
        let quadric = quadric_set(
            dir.x * dir.x + dir.y * dir.y - k_sq * dir.z * dir.z,
            2.0 * (o.x * dir.x + o.y * dir.y) + 2.0 * k_sq * w * dir.z,
            o.x * o.x + o.y * o.y - k_sq * w * w,
        );
        let slab = above(origin, dir, self.base_centre.z).intersect(half_space(
            origin,
            dir,
            DVec3::Z,
            self.base_centre.z + self.height,
        ));
        // The slab keeps only the lower nappe, a convex set, so the clipped parts form one
        // interval: take their hull.
        let clipped = match quadric {
            QuadricSet::One(interval) => interval.intersect(slab),
            QuadricSet::TwoRays { low, high } => {
                let first = slab.intersect(Interval {
                    enter: f64::NEG_INFINITY,
                    exit: low,
                });
                let second = slab.intersect(Interval {
                    enter: high,
                    exit: f64::INFINITY,
                });
                match (first.is_empty(), second.is_empty()) {
                    (true, true) => Interval::EMPTY,
                    (false, true) => first,
                    (true, false) => second,
                    (false, false) => Interval {
                        enter: first.enter,
                        exit: second.exit,
                    },
                }
            }
        };
        first_crossing(&mut [clipped])
    }

    /// Height of the mantle over `(x, y)`, `None` outside the base disc.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let rho = (x - self.base_centre.x).hypot(y - self.base_centre.y);
        (rho <= self.base_radius)
            .then(|| self.base_centre.z + self.height * (1.0 - rho / self.base_radius))
    }
}

/// Axis-aligned box `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cuboid {
    /// Lower corner \[m\].
    pub min: DVec3,
    /// Upper corner \[m\].
    pub max: DVec3,
}

impl Cuboid {
    /// A box standing on the ground with its footprint centred on `(x, y)`.
    pub fn on_ground(x: f64, y: f64, size: DVec3) -> Self {
        Self {
            min: DVec3::new(x - 0.5 * size.x, y - 0.5 * size.y, 0.0),
            max: DVec3::new(x + 0.5 * size.x, y + 0.5 * size.y, size.z),
        }
    }

    /// Nearest `t > 0` where the ray crosses the surface (exact slab method).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        first_crossing(&mut [aabb(origin, dir, self.min, self.max)])
    }

    /// `max.z` over the footprint, `None` outside.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        (x >= self.min.x && x <= self.max.x && y >= self.min.y && y <= self.max.y)
            .then_some(self.max.z)
    }
}

/// The ray interval in the half-space `z ≥ z0`.
fn above(origin: DVec3, dir: DVec3, z0: f64) -> Interval {
    half_space(origin, dir, -DVec3::Z, -z0)
}

/// Any solid of a scene.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Upper half ball.
    Hemisphere(Hemisphere),
    /// Upper half capsule along y.
    HalfCapsule(HalfCapsule),
    /// Upright cone.
    Cone(Cone),
    /// Axis-aligned box.
    Cuboid(Cuboid),
    /// Seeded irregular rock (noise-perturbed superellipsoid).
    Rock(Rock),
    /// Smooth height-field terrain of slopes and bumps.
    Hills(Hills),
}

impl Shape {
    /// Nearest `t > 0` where `origin + t·dir` crosses the shape's surface. `dir` need not be a
    /// unit vector; `t` is measured in units of `dir`.
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        match self {
            Shape::Hemisphere(s) => s.intersect(origin, dir),
            Shape::HalfCapsule(s) => s.intersect(origin, dir),
            Shape::Cone(s) => s.intersect(origin, dir),
            Shape::Cuboid(s) => s.intersect(origin, dir),
            Shape::Rock(s) => s.intersect(origin, dir),
            Shape::Hills(s) => s.intersect(origin, dir),
        }
    }

    /// As [`Shape::intersect`], but only hits with `t ≤ t_max` count; sphere-traced shapes stop
    /// searching there, which makes range-limited rendering cheaper.
    pub fn intersect_before(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<f64> {
        match self {
            Shape::Rock(s) => s.intersect_before(origin, dir, t_max),
            Shape::Hills(s) => s.intersect_before(origin, dir, t_max),
            _ => self.intersect(origin, dir).filter(|&t| t <= t_max),
        }
    }

    /// Height of the shape's top surface over `(x, y)`, `None` outside its footprint.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        match self {
            Shape::Hemisphere(s) => s.height_at(x, y),
            Shape::HalfCapsule(s) => s.height_at(x, y),
            Shape::Cone(s) => s.height_at(x, y),
            Shape::Cuboid(s) => s.height_at(x, y),
            Shape::Rock(s) => s.height_at(x, y),
            Shape::Hills(s) => s.height_at(x, y),
        }
    }

    /// Axis-aligned bounds `(min, max)` enclosing the solid.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match self {
            Shape::Hemisphere(s) => (
                s.centre - DVec3::new(s.radius, s.radius, 0.0),
                s.centre + DVec3::splat(s.radius),
            ),
            Shape::HalfCapsule(s) => {
                let half = DVec3::new(s.radius, 0.5 * s.length.max(2.0 * s.radius), s.radius);
                (s.centre - half * DVec3::new(1.0, 1.0, 0.0), s.centre + half)
            }
            Shape::Cone(s) => (
                s.base_centre - DVec3::new(s.base_radius, s.base_radius, 0.0),
                s.base_centre + DVec3::new(s.base_radius, s.base_radius, s.height),
            ),
            Shape::Cuboid(s) => (s.min, s.max),
            Shape::Rock(s) => s.bounds(),
            Shape::Hills(s) => s.bounds(),
        }
    }

    /// Short kind name: `hemisphere`, `half-capsule`, `cone`, `box`, `rock` or `hills`.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Hemisphere(_) => "hemisphere",
            Shape::HalfCapsule(_) => "half-capsule",
            Shape::Cone(_) => "cone",
            Shape::Cuboid(_) => "box",
            Shape::Rock(_) => "rock",
            Shape::Hills(_) => "hills",
        }
    }

    /// Reference point of the shape: base centre for primitives and rocks, box centre for boxes.
    pub fn centre(&self) -> DVec3 {
        match self {
            Shape::Hemisphere(s) => s.centre,
            Shape::HalfCapsule(s) => s.centre,
            Shape::Cone(s) => s.base_centre,
            Shape::Cuboid(s) => 0.5 * (s.min + s.max),
            Shape::Rock(s) => s.centre(),
            Shape::Hills(_) => DVec3::ZERO,
        }
    }

    /// Human-readable size, e.g. `radius 0.250 m`.
    pub fn size_description(&self) -> String {
        match self {
            Shape::Hemisphere(s) => format!("radius {:.4} m", s.radius),
            Shape::HalfCapsule(s) => {
                format!("radius {:.4} m × length {:.4} m", s.radius, s.length)
            }
            Shape::Cone(s) => format!(
                "base radius {:.4} m, height {:.4} m",
                s.base_radius, s.height
            ),
            Shape::Cuboid(s) => {
                let size = s.max - s.min;
                format!("{:.4} × {:.4} × {:.4} m", size.x, size.y, size.z)
            }
            Shape::Rock(s) => {
                let (min, max) = s.bounds();
                format!(
                    "bounding box {:.3} × {:.3} m, top {:.3} m",
                    max.x - min.x,
                    max.y - min.y,
                    s.top_height()
                )
            }
            Shape::Hills(s) => format!(
                "{:.2} × {:.2} m, up to {:.3} m high",
                2.0 * s.half_extent().x,
                2.0 * s.half_extent().y,
                s.bounds().1.z
            ),
        }
    }

    /// Checks that every dimension is finite and positive (and that a capsule is at least as
    /// long as its diameter); the error names the offending field.
    pub fn validate(&self) -> Result<(), SceneError> {
        match self {
            Shape::Hemisphere(s) => {
                finite_point("hemisphere.centre", s.centre)?;
                positive("hemisphere.radius", s.radius)
            }
            Shape::HalfCapsule(s) => {
                finite_point("half_capsule.centre", s.centre)?;
                positive("half_capsule.radius", s.radius)?;
                positive("half_capsule.length", s.length)?;
                if s.length < 2.0 * s.radius {
                    return Err(SceneError::InvalidParameter {
                        name: "half_capsule.length".into(),
                        value: s.length,
                        reason: "must be at least twice the radius",
                    });
                }
                Ok(())
            }
            Shape::Cone(s) => {
                finite_point("cone.base_centre", s.base_centre)?;
                positive("cone.base_radius", s.base_radius)?;
                positive("cone.height", s.height)
            }
            Shape::Cuboid(s) => {
                finite_point("box.min", s.min)?;
                finite_point("box.max", s.max)?;
                let size = s.max - s.min;
                positive("box.size.x", size.x)?;
                positive("box.size.y", size.y)?;
                positive("box.size.z", size.z)
            }
            // Constructed only through validating constructors.
            Shape::Rock(_) | Shape::Hills(_) => Ok(()),
        }
    }
}

pub(crate) fn positive(name: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SceneError::InvalidParameter {
            name: name.into(),
            value,
            reason: "must be finite and positive",
        })
    }
}

pub(crate) fn finite_point(name: &str, p: DVec3) -> Result<(), SceneError> {
    for (axis, value) in ["x", "y", "z"].into_iter().zip(p.to_array()) {
        if !value.is_finite() {
            return Err(SceneError::InvalidParameter {
                name: format!("{name}.{axis}"),
                value,
                reason: "must be finite",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOWN: DVec3 = DVec3::new(0.0, 0.0, -1.0);

    #[test]
    fn hemisphere_top_and_side() {
        let h = Hemisphere {
            centre: DVec3::new(1.0, 2.0, 0.0),
            radius: 0.5,
        };
        let t = h.intersect(DVec3::new(1.0, 2.0, 3.0), DOWN);
        assert_eq!(t, Some(2.5));
        // Horizontal ray at z = 0.3 hits at x = 1 − sqrt(0.25 − 0.09) = 0.6.
        let t = h.intersect(DVec3::new(-1.0, 2.0, 0.3), DVec3::X).unwrap();
        assert!((t - 1.6).abs() < 1e-12);
        // Below the base plane: the lower half of the ball is not part of the solid.
        assert_eq!(h.intersect(DVec3::new(-1.0, 2.0, -0.3), DVec3::X), None);
        assert_eq!(h.height_at(1.0, 2.0), Some(0.5));
        assert_eq!(h.height_at(1.6, 2.0), None);
    }

    #[test]
    fn capsule_cylinder_and_caps() {
        let c = HalfCapsule {
            centre: DVec3::ZERO,
            radius: 0.1,
            length: 0.6,
        };
        // Over the cylinder part.
        assert!((c.intersect(DVec3::new(0.0, 0.1, 1.0), DOWN).unwrap() - 0.9).abs() < 1e-12);
        // Along the axis direction at mid height: enters the end cap at y = −0.3 + (0.1 − h).
        let t = c.intersect(DVec3::new(0.0, -1.0, 0.05), DVec3::Y).unwrap();
        let expected_y = -0.2 - (0.01f64 - 0.0025).sqrt();
        assert!((-1.0 + t - expected_y).abs() < 1e-12);
        assert_eq!(c.height_at(0.0, 0.3), Some(0.0));
        assert_eq!(c.height_at(0.0, 0.31), None);
        assert!((c.height_at(0.0, 0.25).unwrap() - (0.01f64 - 0.0025).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn cone_mantle_and_apex() {
        let c = Cone {
            base_centre: DVec3::ZERO,
            base_radius: 0.15,
            height: 0.2,
        };
        assert!((c.intersect(DVec3::new(0.0, 0.0, 1.0), DOWN).unwrap() - 0.8).abs() < 1e-12);
        let t = c.intersect(DVec3::new(0.075, 0.0, 1.0), DOWN).unwrap();
        assert!((1.0 - t - 0.1).abs() < 1e-12);
        // Horizontal ray above the apex misses.
        assert_eq!(c.intersect(DVec3::new(-1.0, 0.0, 0.25), DVec3::X), None);
        // Horizontal ray at the base level hits the rim.
        let t = c.intersect(DVec3::new(-1.0, 0.0, 0.1), DVec3::X).unwrap();
        assert!((t - (1.0 - 0.075)).abs() < 1e-12);
    }

    #[test]
    fn box_and_ground() {
        let b = Cuboid::on_ground(0.0, 0.0, DVec3::new(0.2, 0.2, 0.3));
        assert_eq!(b.intersect(DVec3::new(0.0, 0.0, 1.0), DOWN), Some(0.7));
        assert_eq!(b.intersect(DVec3::new(-1.0, 0.0, 0.1), DVec3::X), Some(0.9));
        let g = Ground {
            half_extent: DVec2::new(1.5, 1.5),
        };
        assert_eq!(g.intersect(DVec3::new(1.0, 1.0, 2.0), DOWN), Some(2.0));
        assert_eq!(g.intersect(DVec3::new(2.0, 1.0, 2.0), DOWN), None);
        assert_eq!(g.intersect(DVec3::new(1.0, 1.0, 2.0), DVec3::Z), None);
    }

    #[test]
    fn validation_names_field() {
        let bad = Shape::HalfCapsule(HalfCapsule {
            centre: DVec3::ZERO,
            radius: 0.2,
            length: 0.3,
        });
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("half_capsule.length"), "{err}");
        let bad = Shape::Hemisphere(Hemisphere {
            centre: DVec3::new(f64::NAN, 0.0, 0.0),
            radius: 0.2,
        });
        assert!(bad.validate().unwrap_err().to_string().contains("centre.x"));
    }
}
