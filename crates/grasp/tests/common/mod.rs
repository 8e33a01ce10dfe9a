//! Shared helpers of the integration tests: seeded sampling of analytic height fields and the
//! voxel-centre pivots the pipeline would score.
#![allow(dead_code, clippy::unwrap_used)]

use std::collections::BTreeSet;

use glam::DVec3;
use gtd_grasp::GraspParams;
use gtd_mask::GripperParams;

/// SplitMix64, enough for test sampling.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn gaussian(&mut self) -> f64 {
        let u = 1.0 - self.uniform();
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// A jittered grid over [−half, half]² with spacing `spacing`, z = f(x, y) + N(0, noise²).
pub fn height_field(
    f: impl Fn(f64, f64) -> f64,
    half: f64,
    spacing: f64,
    noise: f64,
    seed: u64,
) -> Vec<DVec3> {
    let mut rng = Rng::new(seed);
    let n = (2.0 * half / spacing).round() as i64;
    let mut points = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let x = -half + (i as f64 + rng.uniform() - 0.5) * spacing;
            let y = -half + (j as f64 + rng.uniform() - 0.5) * spacing;
            points.push(DVec3::new(x, y, f(x, y) + noise * rng.gaussian()));
        }
    }
    points
}

/// Hemisphere of radius `r` centred at (cx, cy) on the ground z = 0.
pub fn dome(r: f64, cx: f64, cy: f64) -> impl Fn(f64, f64) -> f64 {
    move |x, y| {
        (r * r - (x - cx).powi(2) - (y - cy).powi(2))
            .max(0.0)
            .sqrt()
    }
}

/// Spherical cap of base radius `a` and height `h` on the ground.
pub fn mound(a: f64, h: f64) -> impl Fn(f64, f64) -> f64 {
    let r = (a * a + h * h) / (2.0 * h);
    move |x, y| ((r * r - x * x - y * y).max(0.0).sqrt() - (r - h)).max(0.0)
}

/// Centres of the voxels (edge `cs`, grid anchored at the origin) holding a point, for which
/// `keep` holds; sorted.
pub fn voxel_pivots(points: &[DVec3], cs: f64, keep: impl Fn(DVec3) -> bool) -> Vec<DVec3> {
    let keys: BTreeSet<(i64, i64, i64)> = points
        .iter()
        .map(|p| {
            let k = (*p / cs).floor();
            (k.x as i64, k.y as i64, k.z as i64)
        })
        .collect();
    keys.into_iter()
        .map(|(i, j, k)| (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * cs)
        .filter(|c| keep(*c))
        .collect()
}

/// The voxel centre of the voxel holding `p`.
pub fn voxel_of(p: DVec3, cs: f64) -> DVec3 {
    ((p / cs).floor() + 0.5) * cs
}

pub fn params(name: &str, spacing: f64) -> GraspParams {
    GraspParams::from_gripper(&GripperParams::preset(name).unwrap(), spacing).unwrap()
}

pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}
