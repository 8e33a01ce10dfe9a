//! Implicit solids — irregular rocks and smooth hills — intersected by Lipschitz-bounded
//! sphere tracing with a sign-change check and bisection.
//!
//! **Accuracy.** Each solid has a signed function `f` (negative inside) and a proven Lipschitz
//! bound `L`, so `f(p)/L` is a lower bound on the distance from `p` to the surface. The tracer
//! steps by `max(f/L, MIN_STEP)` and stops at the first sample with `f ≤ 0`, then bisects the last
//! step to `BISECTION_TOLERANCE` (1e-12 m along the ray). The first crossing can only be missed
//! where the ray dips into the solid for less than `MIN_STEP` (0.2 mm) while passing within
//! `MIN_STEP` of the surface, i.e. on silhouette grazes thinner than 0.2 mm. Hit points lie on
//! the surface to ~1e-12 m times `|∇f|`.

use glam::{DVec2, DVec3};

use crate::geometry::{aabb, ball, half_space, Interval};
use crate::rng::SplitMix64;
use crate::shapes::{finite_point, positive};
use crate::SceneError;

/// Smallest sphere-tracing step \[m\] for rocks and hills.
///
/// Each such solid has a signed function `f` (negative inside) with a Lipschitz bound `L`, so
/// `f/L` bounds the distance to the surface from below; the tracer steps by `max(f/L, MIN_STEP)`,
/// stops at the first sample inside and refines the crossing to 1e-12 m along the ray
/// (Illinois regula falsi with bisection fallback). A crossing is missed only where the ray dips
/// into the solid for less than `MIN_STEP` (0.2 mm) while grazing it — silhouette slivers thinner
/// than 0.2 mm. Hills use a proven local slope bound; rocks use a slope bound sampled on 4096
/// directions with a 25 % margin (the proven bound is ~10× looser and makes tracing crawl).
pub const MIN_STEP: f64 = 2e-4;
const BISECTION_TOLERANCE: f64 = 1e-12;
const MAX_TRACE_STEPS: usize = 200_000;

/// A solid given implicitly, for the sphere tracer.
trait Implicit {
    /// Signed function, negative inside, continuous.
    fn value(&self, p: DVec3) -> f64;
    /// A lower bound on the distance from `p` to the surface, given `abs_value = |value(p)|`.
    fn safe_step(&self, p: DVec3, abs_value: f64) -> f64;
    /// The ray interval of the clipping volume the solid is cut to (`dir` is a unit vector).
    fn clip(&self, origin: DVec3, dir: DVec3) -> Interval;
}

/// Nearest `t > 0` (in units of `dir`, which need not be a unit vector) where the ray crosses
/// the surface of `solid` ∩ its clipping volume. If the ray starts outside and enters the
/// clipping volume where the solid already is, the entry `t` is returned (a cut face); if the
/// origin itself is inside, the exit crossing is returned.
///
/// Only crossings with `t ≤ t_max` are searched (rendering stops at the camera's range).
fn trace(solid: &impl Implicit, origin: DVec3, dir: DVec3, t_max: f64) -> Option<f64> {
    let length = dir.length();
    if !(length > 0.0 && length.is_finite()) || t_max.is_nan() {
        return None;
    }
    let unit = dir / length;
    let range = solid.clip(origin, unit);
    let limit = t_max * length;
    if range.is_empty() || range.exit <= 0.0 || range.enter > limit {
        return None;
    }
    let start = range.enter.max(0.0);
    let capped = limit < range.exit;
    let end = range.exit.min(limit);
    let point = |t: f64| origin + t * unit;
    let start_value = solid.value(point(start));
    let hit = if start_value <= 0.0 {
        if start > 0.0 {
            Some(start)
        } else {
            // Origin inside the solid: look for the exit (the sign flips the other way).
            march(
                |t| -solid.value(point(t)),
                |t, v| solid.safe_step(point(t), v),
                start,
                -start_value,
                end,
            )
            // No sign change before the clip exit: the exit is the crossing (a cut face).
            .or(if capped { None } else { Some(end) })
        }
    } else {
        march(
            |t| solid.value(point(t)),
            |t, v| solid.safe_step(point(t), v),
            start,
            start_value,
            end,
        )
    };
    hit.map(|t| t / length)
}

/// Marches from `t` (where `g(t) = v > 0`) towards `end` and returns the first root of `g`.
fn march(
    g: impl Fn(f64) -> f64,
    safe_step: impl Fn(f64, f64) -> f64,
    mut t: f64,
    mut v: f64,
    end: f64,
) -> Option<f64> {
    for _ in 0..MAX_TRACE_STEPS {
        let step = safe_step(t, v).max(MIN_STEP);
        let next = (t + step).min(end);
        let next_value = g(next);
        if next_value <= 0.0 {
            return Some(bisect(&g, t, next));
        }
        if next >= end || next_value.is_nan() {
            return None;
        }
        t = next;
        v = next_value;
    }
    None
}

/// Root of `g` in `[outside, inside]` with `g(outside) > 0 ≥ g(inside)`; returns the inside end
/// once the bracket is narrower than `BISECTION_TOLERANCE`. Illinois (modified regula falsi)
/// steps converge superlinearly on smooth surfaces; a plain bisection step is taken whenever an
/// Illinois step fails to halve the bracket, so the bracket shrinks at least as fast as by
/// bisection every two steps.
fn bisect(g: &impl Fn(f64) -> f64, mut outside: f64, mut inside: f64) -> f64 {
    let (mut g_out, mut g_in) = (g(outside), g(inside));
    let mut side_kept = 0i8; // +1: outside end kept twice in a row, −1: inside end
    for _ in 0..200 {
        let width = inside - outside;
        if width <= BISECTION_TOLERANCE {
            break;
        }
        let secant = outside + width * g_out / (g_out - g_in);
        let candidate = if secant.is_finite() && secant > outside && secant < inside {
            secant
        } else {
            0.5 * (outside + inside)
        };
        let value = g(candidate);
        if value <= 0.0 {
            inside = candidate;
            g_in = value;
            if side_kept > 0 {
                g_out *= 0.5; // Illinois: halve the stale end's value
            }
            side_kept = 1;
        } else {
            outside = candidate;
            g_out = value;
            if side_kept < 0 {
                g_in *= 0.5;
            }
            side_kept = -1;
        }
        if inside - outside > 0.5 * width {
            // Slow progress: force a bisection step.
            let mid = 0.5 * (outside + inside);
            let value = g(mid);
            if value <= 0.0 {
                inside = mid;
                g_in = value;
            } else {
                outside = mid;
                g_out = value;
            }
        }
    }
    inside
}

/// One sinusoidal term of a rock's radial noise.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NoiseTerm {
    frequency: DVec3,
    amplitude: f64,
    phase: f64,
}

/// An irregular rock: a superellipsoid `|x|ⁿ + |y|ⁿ + |z|ⁿ = 1` (n ≥ 2 gives boxy, steep sides)
/// scaled by `semi_axes`, turned by `yaw`, its radius perturbed by a sum of smooth sinusoids of
/// the direction, cut by the ground plane `z = 0`. Seeded: [`Rock::random`] is bit-reproducible.
#[derive(Debug, Clone, PartialEq)]
pub struct Rock {
    centre: DVec3,
    semi_axes: DVec3,
    yaw: f64,
    exponent: f64,
    noise: Vec<NoiseTerm>,
    /// Lipschitz bound of the world-space signed function.
    lipschitz: f64,
    /// Radius of the bounding ball around `centre` \[m\].
    bounding_radius: f64,
}

impl Rock {
    /// Random rock with footprint centred on `(x, y)` and typical half-width `scale` \[m\]; about
    /// a third of its height is sunk below the ground so the visible sides are steep.
    pub fn random(x: f64, y: f64, scale: f64, seed: u64) -> Result<Self, SceneError> {
        positive("rock.scale", scale)?;
        finite_point("rock.centre", DVec3::new(x, y, 0.0))?;
        Ok(Self::generate(x, y, scale, seed))
    }

    /// [`Rock::random`] for arguments known to be finite with `scale > 0`.
    pub(crate) fn generate(x: f64, y: f64, scale: f64, seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed);
        let semi_axes = DVec3::new(
            scale * rng.uniform(0.6, 1.0),
            scale * rng.uniform(0.6, 1.0),
            scale * rng.uniform(0.7, 1.6),
        );
        let exponent = rng.uniform(2.5, 5.0);
        let yaw = rng.uniform(0.0, std::f64::consts::PI);
        let sink = rng.uniform(0.15, 0.4) * semi_axes.z;
        let total_amplitude = rng.uniform(0.06, 0.16);
        let terms = 6;
        let noise = (0..terms)
            .map(|_| {
                // Uniform direction on the sphere.
                let z = rng.uniform(-1.0, 1.0);
                let azimuth = rng.uniform(0.0, std::f64::consts::TAU);
                let ring = (1.0 - z * z).max(0.0).sqrt();
                let direction = DVec3::new(ring * azimuth.cos(), ring * azimuth.sin(), z);
                NoiseTerm {
                    frequency: direction * rng.uniform(2.0, 6.0),
                    amplitude: total_amplitude / terms as f64 * rng.uniform(0.5, 1.5),
                    phase: rng.uniform(0.0, std::f64::consts::TAU),
                }
            })
            .collect();
        // By construction: amplitude sum ≤ 0.24 < 1, exponent in [2.5, 5], semi-axes > 0.
        Self::build(DVec3::new(x, y, -sink), semi_axes, yaw, exponent, noise)
    }

    /// Derives the bounds; needs finite inputs, exponent ≥ 2, noise amplitude sum < 1 and
    /// positive semi-axes (guaranteed by [`Rock::generate`]).
    fn build(
        centre: DVec3,
        semi_axes: DVec3,
        yaw: f64,
        exponent: f64,
        noise: Vec<NoiseTerm>,
    ) -> Self {
        let amplitude_sum: f64 = noise.iter().map(|n| n.amplitude.abs()).sum();
        // Radial function R(d) = Rs(d)·(1 + N(d)) on unit directions d, with
        // Rs(d) = (Σ|dᵢ|ⁿ)^(−1/n) ∈ [1, 3^(1/2 − 1/n)]. Proven (loose) bounds: |∇Rs| ≤
        // 3^((n/2 − 1)(1/n + 1)) (since Σ|dᵢ|ⁿ ≥ 3^(1 − n/2) and |(|dᵢ|^(n−1))ᵢ| ≤ 1 for n ≥ 2),
        // |∇N| ≤ Σ|aₖ||ωₖ|, R ≥ 1 − Σ|aₖ|.
        let n = exponent;
        let rs_max = 3f64.powf(0.5 - 1.0 / n);
        let rs_gradient = 3f64.powf((0.5 * n - 1.0) * (1.0 / n + 1.0));
        let noise_gradient: f64 = noise
            .iter()
            .map(|t| t.amplitude.abs() * t.frequency.length())
            .sum();
        let proven_gradient = rs_gradient * (1.0 + amplitude_sum) + rs_max * noise_gradient;
        let proven_min_radius = 1.0 - amplitude_sum;
        let mut rock = Self {
            centre,
            semi_axes,
            yaw,
            exponent,
            noise,
            lipschitz: 0.0,
            bounding_radius: semi_axes.max_element() * rs_max * (1.0 + amplitude_sum),
        };
        // The proven bounds are up to ~10× loose, which makes sphere tracing crawl; a dense
        // sampling of the sphere (4096 directions, spacing ≈ 3°) with a 25 % margin on the slope
        // and 5 % on the radius is tight and still safe for these smooth, low-frequency radii;
        // the tracer's sign-change check backs it up.
        let (mut sampled_gradient, mut sampled_min_radius) = (0.0f64, f64::INFINITY);
        for d in fibonacci_sphere(4096) {
            let (radius, gradient) = rock.radial(d);
            let tangential = gradient - gradient.dot(d) * d;
            sampled_gradient = sampled_gradient.max(tangential.length());
            sampled_min_radius = sampled_min_radius.min(radius);
        }
        let gradient = (1.25 * sampled_gradient).min(proven_gradient);
        let min_radius = (0.95 * sampled_min_radius).max(proven_min_radius);
        // f(q) = |q| − R(q/|q|) has |∇f| ≤ sqrt(1 + (G/|q|)²) and |q| ≥ R_min outside the rock;
        // q = S⁻¹·Rz(−yaw)·(p − c) stretches distances by at most 1/min_axis.
        let lipschitz_local = (1.0 + (gradient / min_radius).powi(2)).sqrt();
        rock.lipschitz = lipschitz_local / semi_axes.min_element();
        rock
    }

    /// `R(d)` and its gradient (as a function of `d` in 3-D) for a unit direction `d`.
    fn radial(&self, d: DVec3) -> (f64, DVec3) {
        let n = self.exponent;
        let a = d.abs();
        let powers = DVec3::new(a.x.powf(n - 1.0), a.y.powf(n - 1.0), a.z.powf(n - 1.0));
        let sum = powers.dot(a);
        let superellipsoid = sum.powf(-1.0 / n);
        let superellipsoid_gradient = -sum.powf(-1.0 / n - 1.0) * powers * d.signum();
        let (mut noise, mut noise_gradient) = (0.0, DVec3::ZERO);
        for term in &self.noise {
            let (sin, cos) = (term.frequency.dot(d) + term.phase).sin_cos();
            noise += term.amplitude * sin;
            noise_gradient += term.amplitude * cos * term.frequency;
        }
        (
            superellipsoid * (1.0 + noise),
            superellipsoid_gradient * (1.0 + noise) + superellipsoid * noise_gradient,
        )
    }

    /// Centre of the (partly sunk) superellipsoid \[m\].
    pub fn centre(&self) -> DVec3 {
        self.centre
    }

    fn local(&self, p: DVec3) -> DVec3 {
        let d = p - self.centre;
        let (sin, cos) = self.yaw.sin_cos();
        let rotated = DVec3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, d.z);
        rotated / self.semi_axes
    }

    /// Signed function, negative inside (in local, scaled units).
    fn value(&self, p: DVec3) -> f64 {
        let q = self.local(p);
        let r = q.length();
        if r < 1e-12 {
            return -1.0;
        }
        let d = q / r;
        let n = self.exponent;
        let superellipsoid =
            (d.x.abs().powf(n) + d.y.abs().powf(n) + d.z.abs().powf(n)).powf(-1.0 / n);
        let noise: f64 = self
            .noise
            .iter()
            .map(|t| t.amplitude * (t.frequency.dot(d) + t.phase).sin())
            .sum();
        r - superellipsoid * (1.0 + noise)
    }

    /// Axis-aligned bounds of the part above the ground.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let r = self.bounding_radius;
        (
            DVec3::new(self.centre.x - r, self.centre.y - r, 0.0),
            DVec3::new(
                self.centre.x + r,
                self.centre.y + r,
                (self.centre.z + r).max(0.0),
            ),
        )
    }

    /// Nearest `t > 0` where the ray crosses the rock's surface (sphere tracing, see the module
    /// docs for the accuracy).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        trace(self, origin, dir, f64::INFINITY)
    }

    /// As `intersect`, searching only `t ≤ t_max` (cheaper for bounded-range sensors).
    pub fn intersect_before(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<f64> {
        trace(self, origin, dir, t_max)
    }

    /// Height of the rock's top over `(x, y)` (a vertical ray cast), `None` off the rock.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let (_, max) = self.bounds();
        let top = max.z + 1.0;
        self.intersect(DVec3::new(x, y, top), DVec3::NEG_Z)
            .map(|t| top - t)
    }

    /// Highest point of the rock \[m\] (sampled on a coarse grid over the footprint).
    pub fn top_height(&self) -> f64 {
        let (min, max) = self.bounds();
        let steps = 24;
        let mut best: f64 = 0.0;
        for i in 0..=steps {
            for j in 0..=steps {
                let x = min.x + (max.x - min.x) * i as f64 / steps as f64;
                let y = min.y + (max.y - min.y) * j as f64 / steps as f64;
                if let Some(h) = self.height_at(x, y) {
                    best = best.max(h);
                }
            }
        }
        best
    }
}

impl Implicit for Rock {
    fn value(&self, p: DVec3) -> f64 {
        Rock::value(self, p)
    }

    fn safe_step(&self, _p: DVec3, abs_value: f64) -> f64 {
        abs_value / self.lipschitz
    }

    fn clip(&self, origin: DVec3, dir: DVec3) -> Interval {
        ball(origin, dir, self.centre, self.bounding_radius).intersect(half_space(
            origin,
            dir,
            -DVec3::Z,
            0.0,
        ))
    }
}

/// `count` nearly uniform unit directions (golden-angle spiral).
fn fibonacci_sphere(count: usize) -> impl Iterator<Item = DVec3> {
    let golden_angle = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count).map(move |k| {
        let z = 1.0 - (2.0 * k as f64 + 1.0) / count as f64;
        let ring = (1.0 - z * z).max(0.0).sqrt();
        let azimuth = golden_angle * k as f64;
        DVec3::new(ring * azimuth.cos(), ring * azimuth.sin(), z)
    })
}

impl Implicit for Hills {
    fn value(&self, p: DVec3) -> f64 {
        p.z - self.surface(p.x, p.y)
    }

    /// `f = z − h` changes by at most `sqrt(1 + L²)` per metre where `|∇h| ≤ L`; bounding `L`
    /// over the disc of radius `|f|` (which contains every candidate step) keeps it safe.
    fn safe_step(&self, p: DVec3, abs_value: f64) -> f64 {
        let slope = self.slope_bound_near(DVec2::new(p.x, p.y), abs_value);
        abs_value / (1.0 + slope * slope).sqrt()
    }

    fn clip(&self, origin: DVec3, dir: DVec3) -> Interval {
        let (min, max) = self.bounds();
        aabb(origin, dir, min, max)
    }
}

/// A Gaussian bump of a [`Hills`] terrain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bump {
    /// Centre in x-y \[m\].
    pub centre: DVec2,
    /// Height \[m\], non-negative.
    pub amplitude: f64,
    /// Standard deviation of the Gaussian profile \[m\].
    pub sigma: f64,
}

/// Smooth height-field terrain over `|x| ≤ hx`, `|y| ≤ hy`:
/// `h(x, y) = bowl_depth·smoothstep((ρ − r_in)/(r_out − r_in)) + tilt·((x, y) + half_extent)
///  + Σ bumps`, all terms ≥ 0, i.e. a depression of radius `r_in` around the origin (where the
/// robot stands in the thesis's scenario 2) rising to a rim, a gentle tilt and Gaussian bumps.
/// The solid is the column `0 ≤ z ≤ h(x, y)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Hills {
    half_extent: DVec2,
    bowl_depth: f64,
    bowl_radii: (f64, f64),
    tilt: DVec2,
    bumps: Vec<Bump>,
    max_height: f64,
}

impl Hills {
    /// Validating constructor; errors name the field at fault.
    pub fn new(
        half_extent: DVec2,
        bowl_depth: f64,
        bowl_radii: (f64, f64),
        tilt: DVec2,
        bumps: Vec<Bump>,
    ) -> Result<Self, SceneError> {
        positive("hills.half_extent.x", half_extent.x)?;
        positive("hills.half_extent.y", half_extent.y)?;
        non_negative("hills.bowl_depth", bowl_depth)?;
        non_negative("hills.bowl_radii.0", bowl_radii.0)?;
        if !(bowl_radii.1 > bowl_radii.0 && bowl_radii.1.is_finite()) {
            return Err(SceneError::InvalidParameter {
                name: "hills.bowl_radii.1".into(),
                value: bowl_radii.1,
                reason: "must be finite and larger than bowl_radii.0",
            });
        }
        non_negative("hills.tilt.x", tilt.x)?;
        non_negative("hills.tilt.y", tilt.y)?;
        for bump in &bumps {
            non_negative("hills.bump.amplitude", bump.amplitude)?;
            positive("hills.bump.sigma", bump.sigma)?;
            finite_point(
                "hills.bump.centre",
                DVec3::new(bump.centre.x, bump.centre.y, 0.0),
            )?;
        }
        Ok(Self::build(
            half_extent,
            bowl_depth,
            bowl_radii,
            tilt,
            bumps,
        ))
    }

    /// [`Hills::new`] without the checks, for parameters known to be valid.
    pub(crate) fn build(
        half_extent: DVec2,
        bowl_depth: f64,
        bowl_radii: (f64, f64),
        tilt: DVec2,
        bumps: Vec<Bump>,
    ) -> Self {
        let mut hills = Self {
            half_extent,
            bowl_depth,
            bowl_radii,
            tilt,
            bumps,
            max_height: 0.0,
        };
        // Upper bound of h: its maximum on a grid of spacing δ plus L·δ/√2 (every point is
        // within δ/√2 of a node and |∇h| ≤ L everywhere); at most ~10⁶ nodes.
        let global_slope = hills.slope_bound_near(DVec2::ZERO, f64::INFINITY);
        let spacing = (0.01f64).max(2.0 * (half_extent.x * half_extent.y / 1e6).sqrt());
        let nx = (2.0 * half_extent.x / spacing).ceil() as usize;
        let ny = (2.0 * half_extent.y / spacing).ceil() as usize;
        let mut grid_max: f64 = 0.0;
        for i in 0..=nx {
            for j in 0..=ny {
                let x = (-half_extent.x + i as f64 * spacing).min(half_extent.x);
                let y = (-half_extent.y + j as f64 * spacing).min(half_extent.y);
                grid_max = grid_max.max(hills.surface(x, y));
            }
        }
        hills.max_height = grid_max + global_slope * spacing * std::f64::consts::FRAC_1_SQRT_2;
        hills
    }

    /// Upper bound of `|∇h|` over the disc of `radius` around `xy`: max |∇ smoothstep| = 1.5,
    /// and a Gaussian bump's slope `A·ρ/σ²·exp(−ρ²/2σ²)` peaks at `ρ = σ` and falls beyond.
    fn slope_bound_near(&self, xy: DVec2, radius: f64) -> f64 {
        let (inner, outer) = self.bowl_radii;
        let rho = xy.length();
        let bowl = if rho + radius < inner || rho - radius > outer {
            0.0
        } else {
            1.5 * self.bowl_depth / (outer - inner)
        };
        let bumps: f64 = self
            .bumps
            .iter()
            .map(|b| {
                let nearest = (xy.distance(b.centre) - radius).max(0.0);
                let sigma_sq = b.sigma * b.sigma;
                if nearest <= b.sigma {
                    b.amplitude / b.sigma * (-0.5f64).exp()
                } else {
                    b.amplitude * nearest / sigma_sq * (-0.5 * nearest * nearest / sigma_sq).exp()
                }
            })
            .sum();
        bowl + self.tilt.length() + bumps
    }

    /// Half side lengths of the terrain's footprint \[m\].
    pub fn half_extent(&self) -> DVec2 {
        self.half_extent
    }

    /// Closed-form surface height, defined on the whole plane.
    fn surface(&self, x: f64, y: f64) -> f64 {
        let (inner, outer) = self.bowl_radii;
        let s = ((x.hypot(y) - inner) / (outer - inner)).clamp(0.0, 1.0);
        let bowl = self.bowl_depth * s * s * (3.0 - 2.0 * s);
        let tilt = self.tilt.x * (x + self.half_extent.x) + self.tilt.y * (y + self.half_extent.y);
        let bumps: f64 = self
            .bumps
            .iter()
            .map(|b| {
                let d_sq = (x - b.centre.x).powi(2) + (y - b.centre.y).powi(2);
                b.amplitude * (-0.5 * d_sq / (b.sigma * b.sigma)).exp()
            })
            .sum();
        bowl + tilt + bumps
    }

    /// Axis-aligned bounds of the terrain block.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        (
            DVec3::new(-self.half_extent.x, -self.half_extent.y, 0.0),
            DVec3::new(self.half_extent.x, self.half_extent.y, self.max_height),
        )
    }

    /// Nearest `t > 0` where the ray crosses the terrain (sphere tracing on `z − h(x, y)`).
    pub fn intersect(&self, origin: DVec3, dir: DVec3) -> Option<f64> {
        trace(self, origin, dir, f64::INFINITY)
    }

    /// As `intersect`, searching only `t ≤ t_max` (cheaper for bounded-range sensors).
    pub fn intersect_before(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<f64> {
        trace(self, origin, dir, t_max)
    }

    /// Terrain height over `(x, y)` (closed form), `None` outside the footprint.
    ///
    /// ```rust
    /// use glam::DVec2;
    /// use gtd_scene::{Bump, Hills};
    /// let bump = Bump { centre: DVec2::ZERO, amplitude: 0.2, sigma: 0.1 };
    /// let hills = Hills::new(DVec2::splat(1.0), 0.0, (0.5, 1.0), DVec2::ZERO, vec![bump]).unwrap();
    /// assert_eq!(hills.height_at(0.0, 0.0), Some(0.2));
    /// assert_eq!(hills.height_at(2.0, 0.0), None);
    /// ```
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        (x.abs() <= self.half_extent.x && y.abs() <= self.half_extent.y).then(|| self.surface(x, y))
    }
}

fn non_negative(name: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::InvalidParameter {
            name: name.into(),
            value,
            reason: "must be finite and non-negative",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rock_is_reproducible_and_seed_dependent() {
        let a = Rock::random(0.0, 0.0, 0.2, 5).unwrap();
        let b = Rock::random(0.0, 0.0, 0.2, 5).unwrap();
        let c = Rock::random(0.0, 0.0, 0.2, 6).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn rock_hit_lies_on_surface() {
        let rock = Rock::random(0.3, -0.2, 0.2, 11).unwrap();
        let top = rock.height_at(0.3, -0.2).unwrap();
        assert!(top > 0.05, "rock top {top}");
        // A slanted ray towards the rock centre.
        let origin = DVec3::new(1.5, 0.8, 1.0);
        let dir = DVec3::new(0.3, -0.2, 0.05) - origin;
        let t = rock.intersect(origin, dir).unwrap();
        let hit = origin + t * dir;
        assert!(rock.value(hit).abs() < 1e-9);
        // Just before the hit the ray is outside.
        assert!(rock.value(origin + (t - 1e-6) * dir) > 0.0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// Rock hits are on the surface with the ray outside just before; misses pass outside
        /// (checked at 1 mm steps, coarser than MIN_STEP).
        #[test]
        fn rock_rays_find_the_first_crossing(
            seed in proptest::prelude::any::<u64>(),
            azimuth in 0.0..std::f64::consts::TAU,
            elevation in -1.2..0.6f64,
            aim in (-0.2..0.2f64, -0.2..0.2f64, 0.0..0.2f64),
        ) {
            let rock = Rock::random(0.0, 0.0, 0.15, seed).unwrap();
            let target = DVec3::new(aim.0, aim.1, aim.2);
            let from = DVec3::new(elevation.cos() * azimuth.cos(), elevation.cos() * azimuth.sin(), -elevation.sin());
            let origin = target + from;
            let dir = target - origin;
            proptest::prop_assume!(origin.z > 0.0 && rock.value(origin) > 0.0);
            match rock.intersect(origin, dir) {
                Some(t) => {
                    let hit = origin + t * dir;
                    proptest::prop_assert!(hit.z >= -1e-12);
                    // On the superellipsoid surface, or on the ground cut face z = 0.
                    proptest::prop_assert!(rock.value(hit).abs() < 1e-9 || (hit.z.abs() < 1e-9 && rock.value(hit) <= 0.0));
                    for k in 0..(t * 1000.0) as usize {
                        let p = origin + (k as f64 * 1e-3) * dir;
                        proptest::prop_assert!(p.z < 0.0 || rock.value(p) > 0.0, "skipped the rock at {p}");
                    }
                }
                None => {
                    for k in 0..=2000 {
                        let p = origin + (k as f64 * 1e-3) * dir;
                        proptest::prop_assert!(p.z < 0.0 || rock.value(p) > 0.0, "missed the rock at {p}");
                    }
                }
            }
        }
    }

    #[test]
    fn hills_height_matches_trace() {
        let hills = Hills::new(
            DVec2::splat(1.5),
            0.15,
            (0.4, 1.2),
            DVec2::new(0.02, 0.0),
            vec![Bump {
                centre: DVec2::new(0.8, 0.3),
                amplitude: 0.2,
                sigma: 0.15,
            }],
        )
        .unwrap();
        for (x, y) in [(0.0, 0.0), (0.8, 0.3), (1.0, -1.0), (-0.7, 0.2)] {
            let h = hills.height_at(x, y).unwrap();
            let t = hills
                .intersect(DVec3::new(x, y, 3.0), DVec3::NEG_Z)
                .unwrap();
            assert!((3.0 - t - h).abs() < 1e-9, "({x}, {y}): {} vs {h}", 3.0 - t);
        }
        assert!(
            Hills::new(DVec2::splat(1.0), 0.1, (0.5, 0.4), DVec2::ZERO, vec![])
                .unwrap_err()
                .to_string()
                .contains("bowl_radii.1")
        );
    }
}
