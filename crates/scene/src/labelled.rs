//! Labelled synthetic terrain for the quality benchmark (`cargo xtask quality`, issue 14): rock
//! fields of graded sizes — pebbles, graspable rocks, boulders — and broad low mounds on floors
//! tilted 0–35° with gentle undulation, sampled with sensor noise and, optionally, a second,
//! misregistered view over half the scene (as merged multi-view scans have). Every point carries
//! its ground truth from the geometry ([`SurfaceLabel`]).
//!
//! Ground truth (SPEC "Two methods" 5, for SCAR-E): the top caps of rocks of radius
//! 0.10–0.20 m are graspable (the palm's footprint centred on the top); floors, planar slopes,
//! mounds, pebbles (radius 3–5 cm) and boulders (radius ≥ 0.35 m, far beyond what the gripper
//! can close around) are not; the rest of a rock up to 70° from its top is left out (neither),
//! its foot and the floor beside it are not graspable.
//!
//! ```rust
//! use gtd_scene::{labelled_scene, LabelledSceneSpec, SurfaceLabel};
//!
//! let spec = LabelledSceneSpec { half_extent: 0.6, ..LabelledSceneSpec::benchmark(3) };
//! let scene = labelled_scene(&spec).unwrap();
//! assert_eq!(scene.points.len(), scene.labels.len());
//! assert!(scene.labels.iter().any(|l| *l == SurfaceLabel::Floor));
//! ```

use glam::{DMat3, DVec3};

use crate::rng::SplitMix64;
use crate::sampling::MAX_SAMPLE_POINTS;
use crate::SceneError;

/// What a sampled point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SurfaceLabel {
    /// The top cap of a graspable rock, where the palm sits when the gripper closes around it
    /// (within [`LabelledSceneSpec::cap_radius`] of the top, horizontally): positive.
    RockTop,
    /// The rest of a graspable rock up to 70° from its top: left out of the metrics (the
    /// gripper may or may not grasp there with a tilted approach).
    RockFlank,
    /// A graspable rock's foot (steeper than 70°) or the floor within 3 cm of its footprint.
    Foot,
    /// The floor (tilted, undulating; planar at palm scale).
    Floor,
    /// A pebble (radius 3–5 cm).
    Pebble,
    /// A boulder (radius 0.35–0.5 m).
    Boulder,
    /// A broad low mound (base radius ≥ 0.6 m, height ≤ 0.08 m).
    Mound,
}

impl SurfaceLabel {
    /// Ground truth: `Some(true)` graspable, `Some(false)` not, `None` left out.
    pub fn graspable(self) -> Option<bool> {
        match self {
            SurfaceLabel::RockTop => Some(true),
            SurfaceLabel::RockFlank => None,
            _ => Some(false),
        }
    }

    /// Floor or a planar patch (where no target may ever be).
    pub fn is_floor_or_planar(self) -> bool {
        matches!(self, SurfaceLabel::Floor | SurfaceLabel::Foot)
    }

    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceLabel::RockTop => "rock-top",
            SurfaceLabel::RockFlank => "rock-flank",
            SurfaceLabel::Foot => "foot",
            SurfaceLabel::Floor => "floor",
            SurfaceLabel::Pebble => "pebble",
            SurfaceLabel::Boulder => "boulder",
            SurfaceLabel::Mound => "mound",
        }
    }
}

/// Kinds of features placed on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureKind {
    /// Sphere cap, radius 3–5 cm.
    Pebble,
    /// Sphere cap, radius 0.10–0.20 m: graspable at the top.
    Rock,
    /// Sphere cap, radius 0.35–0.5 m, 0.15–0.3 m exposed.
    Boulder,
    /// Spherical cap of base radius 0.6–0.8 m and height 0.05–0.08 m.
    Mound,
}

/// One feature of a [`LabelledScene`], in the scene (world) frame, z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledFeature {
    /// Kind.
    pub kind: FeatureKind,
    /// The highest point of the feature.
    pub top: DVec3,
    /// Radius of its sphere (for a mound: of the cap's sphere).
    pub radius: f64,
    /// Base radius (the footprint on a flat floor).
    pub base_radius: f64,
}

impl LabelledFeature {
    /// A graspable rock.
    pub fn is_graspable(&self) -> bool {
        self.kind == FeatureKind::Rock
    }
}

/// Parameters of one labelled scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledSceneSpec {
    /// Seed of every random choice.
    pub seed: u64,
    /// Half side of the square scene (m).
    pub half_extent: f64,
    /// Floor tilt (degrees, 0–35), about a random horizontal axis.
    pub tilt_deg: f64,
    /// Amplitude of the floor's undulation (m; two sinusoids of 1.2–2.5 m wavelength).
    pub undulation: f64,
    /// Sampling spacing of the jittered grid (m).
    pub spacing: f64,
    /// Gaussian sensor noise along z (m).
    pub noise: f64,
    /// A second view of the half x > 0, resampled and misregistered by millimetres.
    pub second_view: bool,
    /// Place one broad mound.
    pub mound: bool,
    /// Radius of a graspable rock's positive top cap (m, horizontal): the palm's footprint
    /// centred on the top, Ø_P/2 of SCAR-E (35.5 mm) by default.
    pub cap_radius: f64,
}

impl LabelledSceneSpec {
    /// Scene `index` of the benchmark's standard set (any index; 0 … 11 are the documented
    /// twelve): tilts cycle 0, 5, 10, 15° (indices 9–11: planar slopes of 20, 28, 35°),
    /// undulation up to 2 cm, noise 1–2 mm, a second view in every other scene, a mound in
    /// every third.
    pub fn benchmark(index: u64) -> Self {
        let tilt = match index % 12 {
            9 => 20.0,
            10 => 28.0,
            11 => 35.0,
            i => [0.0, 5.0, 10.0, 15.0][(i % 4) as usize],
        };
        Self {
            seed: 0x51ab_e11e_d000 + index,
            half_extent: 1.2,
            tilt_deg: tilt,
            undulation: if index % 12 >= 9 {
                0.0
            } else {
                0.005 + 0.005 * (index % 4) as f64
            },
            spacing: 0.007,
            noise: 0.001 + 0.0005 * (index % 3) as f64,
            second_view: index % 2 == 1,
            mound: index % 3 == 0,
            cap_radius: 0.0355,
        }
    }
}

/// A sampled, labelled scene.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledScene {
    /// The spec it was made from.
    pub spec: LabelledSceneSpec,
    /// Sampled points (world frame, z up), both views.
    pub points: Vec<DVec3>,
    /// Ground truth per point.
    pub labels: Vec<SurfaceLabel>,
    /// The features.
    pub features: Vec<LabelledFeature>,
}

struct Floor {
    gradient: [f64; 2],
    waves: [(f64, f64, f64, f64); 2],
}

impl Floor {
    fn height(&self, x: f64, y: f64) -> f64 {
        let mut z = self.gradient[0] * x + self.gradient[1] * y;
        for (amp, kx, ky, phase) in self.waves {
            z += amp * (kx * x + ky * y + phase).sin();
        }
        z
    }
}

struct Placed {
    feature: LabelledFeature,
    /// Centre of the sphere.
    centre: DVec3,
}

impl Placed {
    /// Height of the feature's surface at (x, y), if it covers that point.
    fn height(&self, x: f64, y: f64) -> Option<f64> {
        let d2 = (x - self.centre.x).powi(2) + (y - self.centre.y).powi(2);
        let r2 = self.feature.radius.powi(2);
        // A mound is the cap over its base only (its sphere is metres wide).
        let reach = if self.feature.kind == FeatureKind::Mound {
            self.feature.base_radius.powi(2)
        } else {
            r2
        };
        (d2 < reach).then(|| self.centre.z + (r2 - d2).sqrt())
    }
}

pub(crate) fn check(
    name: &str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), SceneError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SceneError::InvalidParameter {
            name: name.into(),
            value,
            reason,
        })
    }
}

/// Builds and samples the scene `spec` describes.
///
/// # Errors
/// [`SceneError::InvalidParameter`] for a non-positive extent or spacing, a tilt outside
/// 0–35°, negative noise or undulation; [`SceneError::TooManyPoints`] when the sampling would
/// exceed [`MAX_SAMPLE_POINTS`].
pub fn labelled_scene(spec: &LabelledSceneSpec) -> Result<LabelledScene, SceneError> {
    let s = spec;
    check(
        "half_extent",
        s.half_extent,
        s.half_extent > 0.0,
        "must be > 0",
    )?;
    check("spacing", s.spacing, s.spacing > 0.0, "must be > 0")?;
    check(
        "tilt_deg",
        s.tilt_deg,
        (0.0..=35.0).contains(&s.tilt_deg),
        "must be in 0 … 35",
    )?;
    check("noise", s.noise, s.noise >= 0.0, "must be ≥ 0")?;
    check(
        "undulation",
        s.undulation,
        s.undulation >= 0.0,
        "must be ≥ 0",
    )?;
    let per_side = (2.0 * s.half_extent / s.spacing).ceil() + 1.0;
    let requested = per_side * per_side * if s.second_view { 1.5 } else { 1.0 };
    if requested > MAX_SAMPLE_POINTS as f64 {
        return Err(SceneError::TooManyPoints {
            requested: requested as u64,
            limit: MAX_SAMPLE_POINTS,
        });
    }
    let mut rng = SplitMix64::new(s.seed);
    let azimuth = rng.uniform(0.0, std::f64::consts::TAU);
    let g = s.tilt_deg.to_radians().tan();
    let wave = |rng: &mut SplitMix64| {
        let lambda = rng.uniform(1.2, 2.5);
        let dir = rng.uniform(0.0, std::f64::consts::TAU);
        let k = std::f64::consts::TAU / lambda;
        (
            s.undulation * rng.uniform(0.5, 1.0),
            k * dir.cos(),
            k * dir.sin(),
            rng.uniform(0.0, std::f64::consts::TAU),
        )
    };
    let floor = Floor {
        gradient: [g * azimuth.cos(), g * azimuth.sin()],
        waves: [wave(&mut rng), wave(&mut rng)],
    };

    // Features on a grid of slots 0.55 m apart, clear of the border by the gripper's reach.
    let pitch = 0.55;
    let usable = s.half_extent - 0.3;
    let n_slots = ((2.0 * usable / pitch).floor() as i64 + 1).max(1);
    let first = -(n_slots - 1) as f64 * pitch / 2.0;
    let mut placed: Vec<Placed> = Vec::new();
    let mound_centre = if s.mound && usable > 0.4 {
        let c = DVec3::new(
            rng.uniform(-0.3, 0.3) * usable,
            rng.uniform(-0.3, 0.3) * usable,
            0.0,
        );
        let base = rng.uniform(0.6, 0.8);
        let h = rng.uniform(0.05, 0.08);
        let radius = (base * base + h * h) / (2.0 * h);
        let top_z = floor.height(c.x, c.y) + h;
        placed.push(Placed {
            feature: LabelledFeature {
                kind: FeatureKind::Mound,
                top: DVec3::new(c.x, c.y, top_z),
                radius,
                base_radius: base,
            },
            centre: DVec3::new(c.x, c.y, top_z - radius),
        });
        Some((c, base))
    } else {
        None
    };
    for i in 0..n_slots {
        for j in 0..n_slots {
            let x = first + i as f64 * pitch + rng.uniform(-0.06, 0.06);
            let y = first + j as f64 * pitch + rng.uniform(-0.06, 0.06);
            let pick = rng.next_f64();
            let (kind, radius, exposed) = if pick < 0.45 {
                let r = rng.uniform(0.10, 0.20);
                (FeatureKind::Rock, r, r * rng.uniform(0.75, 1.0))
            } else if pick < 0.7 {
                let r = rng.uniform(0.03, 0.05);
                (FeatureKind::Pebble, r, r * rng.uniform(0.7, 1.0))
            } else if pick < 0.82 {
                let r = rng.uniform(0.35, 0.5);
                (FeatureKind::Boulder, r, rng.uniform(0.15, 0.3))
            } else {
                continue;
            };
            if let Some((c, base)) = mound_centre {
                let clear = base
                    + if kind == FeatureKind::Boulder {
                        0.5
                    } else {
                        0.25
                    };
                if (DVec3::new(x, y, 0.0) - c).length() < clear {
                    continue;
                }
            }
            if kind == FeatureKind::Boulder && (x.abs().max(y.abs()) + 0.45 > s.half_extent - 0.1) {
                continue;
            }
            // Exposed above the highest floor under its footprint, so that a rock on a slope
            // stands out all around (not buried on its uphill side).
            let floor_max = (0..16).fold(floor.height(x, y), |m, k| {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                m.max(floor.height(x + radius * a.cos(), y + radius * a.sin()))
            });
            let top_z = floor_max + exposed;
            placed.push(Placed {
                feature: LabelledFeature {
                    kind,
                    top: DVec3::new(x, y, top_z),
                    radius,
                    base_radius: (radius * radius - (radius - exposed).powi(2))
                        .max(0.0)
                        .sqrt(),
                },
                centre: DVec3::new(x, y, top_z - radius),
            });
        }
    }

    let surface = |x: f64, y: f64| -> (f64, Option<usize>) {
        let mut z = floor.height(x, y);
        let mut on = None;
        for (k, f) in placed.iter().enumerate() {
            if let Some(h) = f.height(x, y) {
                if h > z {
                    z = h;
                    on = Some(k);
                }
            }
        }
        (z, on)
    };
    let label = |x: f64, y: f64, z: f64, on: Option<usize>| -> SurfaceLabel {
        match on.and_then(|k| placed.get(k)) {
            Some(f) => match f.feature.kind {
                FeatureKind::Rock => {
                    let cos = ((z - f.centre.z) / f.feature.radius).clamp(-1.0, 1.0);
                    let angle = cos.acos().to_degrees();
                    let d = ((x - f.centre.x).powi(2) + (y - f.centre.y).powi(2)).sqrt();
                    if d <= s.cap_radius && angle <= 40.0 {
                        SurfaceLabel::RockTop
                    } else if angle <= 70.0 {
                        SurfaceLabel::RockFlank
                    } else {
                        SurfaceLabel::Foot
                    }
                }
                FeatureKind::Pebble => SurfaceLabel::Pebble,
                FeatureKind::Boulder => SurfaceLabel::Boulder,
                FeatureKind::Mound => SurfaceLabel::Mound,
            },
            None => {
                let near_rock = placed.iter().any(|f| {
                    f.feature.kind == FeatureKind::Rock
                        && ((x - f.centre.x).powi(2) + (y - f.centre.y).powi(2)).sqrt()
                            < f.feature.base_radius + 0.03
                });
                if near_rock {
                    SurfaceLabel::Foot
                } else {
                    SurfaceLabel::Floor
                }
            }
        }
    };

    let mut points = Vec::with_capacity(requested as usize);
    let mut labels = Vec::with_capacity(requested as usize);
    let n = per_side as i64;
    let mut sample =
        |rng: &mut SplitMix64, keep: &dyn Fn(f64) -> bool, motion: &dyn Fn(DVec3) -> DVec3| {
            for i in 0..n {
                for j in 0..n {
                    let x = -s.half_extent + (i as f64 + rng.uniform(-0.5, 0.5)) * s.spacing;
                    let y = -s.half_extent + (j as f64 + rng.uniform(-0.5, 0.5)) * s.spacing;
                    let noise = s.noise * rng.gaussian();
                    if !keep(x) || x.abs() > s.half_extent || y.abs() > s.half_extent {
                        continue;
                    }
                    let (z, on) = surface(x, y);
                    points.push(motion(DVec3::new(x, y, z + noise)));
                    labels.push(label(x, y, z, on));
                }
            }
        };
    let mut view_rng = SplitMix64::for_stream(s.seed, 1);
    sample(&mut view_rng, &|_| true, &|p| p);
    if s.second_view {
        let mut rng2 = SplitMix64::for_stream(s.seed, 2);
        let offset = DVec3::new(
            rng2.uniform(2e-3, 5e-3) * if rng2.next_f64() < 0.5 { -1.0 } else { 1.0 },
            rng2.uniform(2e-3, 5e-3) * if rng2.next_f64() < 0.5 { -1.0 } else { 1.0 },
            rng2.uniform(2e-3, 5e-3) * if rng2.next_f64() < 0.5 { -1.0 } else { 1.0 },
        );
        let rotation = DMat3::from_rotation_z(rng2.uniform(-0.3, 0.3).to_radians())
            * DMat3::from_rotation_x(rng2.uniform(-0.2, 0.2).to_radians());
        sample(&mut rng2, &|x| x > 0.0, &|p| rotation * p + offset);
    }
    Ok(LabelledScene {
        spec: *spec,
        points,
        labels,
        features: placed.into_iter().map(|p| p.feature).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(index: u64) -> LabelledScene {
        let spec = LabelledSceneSpec {
            half_extent: 0.8,
            spacing: 0.01,
            ..LabelledSceneSpec::benchmark(index)
        };
        labelled_scene(&spec).unwrap()
    }

    #[test]
    fn scenes_are_deterministic_and_labelled() {
        let a = small(1);
        assert_eq!(a, small(1));
        assert_ne!(a.points, small(2).points);
        assert_eq!(a.points.len(), a.labels.len());
        // The second view adds half the points again.
        assert!(a.points.len() as f64 > 1.4 * (161.0 * 161.0));
    }

    #[test]
    fn labels_follow_the_geometry() {
        for index in 0..12 {
            let s = small(index);
            for (p, l) in s.points.iter().zip(&s.labels) {
                if *l == SurfaceLabel::RockTop {
                    let rock = s.features.iter().find(|f| {
                        f.kind == FeatureKind::Rock
                            && (p.truncate() - f.top.truncate()).length()
                                <= s.spec.cap_radius + 0.01
                    });
                    assert!(
                        rock.is_some(),
                        "scene {index}: rock-top point {p} on no rock"
                    );
                }
            }
        }
    }

    #[test]
    fn mounds_stay_within_their_base() {
        for index in [0u64, 3, 6, 9] {
            let s = small(index);
            let Some(m) = s.features.iter().find(|f| f.kind == FeatureKind::Mound) else {
                continue;
            };
            for (p, l) in s.points.iter().zip(&s.labels) {
                if *l == SurfaceLabel::Mound {
                    assert!((p.truncate() - m.top.truncate()).length() <= m.base_radius + 0.01);
                }
            }
        }
    }

    #[test]
    fn invalid_specs_are_named() {
        let bad = LabelledSceneSpec {
            tilt_deg: 40.0,
            ..LabelledSceneSpec::benchmark(0)
        };
        let e = labelled_scene(&bad).unwrap_err().to_string();
        assert!(e.contains("tilt_deg"), "{e}");
    }
}
