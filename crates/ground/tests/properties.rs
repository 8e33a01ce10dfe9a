//! Invariants of the ground surface: planes reproduced at any slope, objects cut off, gentle
//! undulation followed, independence of point order and of a vertical shift.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_ground::{GroundParams, GroundSurface};
use gtd_test_support::SplitMix64;
use proptest::prelude::*;

/// A 2 m × 2 m jittered lattice at 1 cm with height `f(x, y)`.
fn sample(seed: u64, f: impl Fn(f64, f64) -> f64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    let mut points = Vec::new();
    for i in 0..200 {
        for j in 0..200 {
            let x = f64::from(i) * 0.01 + (rng.uniform() - 0.5) * 0.008;
            let y = f64::from(j) * 0.01 + (rng.uniform() - 0.5) * 0.008;
            points.push(DVec3::new(x, y, f(x, y)));
        }
    }
    points
}

/// A dome of radius `r` centred at (cx, cy) on top of `floor`.
fn dome(x: f64, y: f64, cx: f64, cy: f64, r: f64) -> f64 {
    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
        .max(0.0)
        .sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// A box of the lattice (a tile) reproduces the whole surface bit for bit farther than the
    /// opening's reach (2·window) plus two cells from its cut edges.
    #[test]
    fn boxes_of_one_lattice_agree_inside(seed in 1u64..10_000, cut in 0.3f64..1.2, r in 0.1f64..0.3) {
        let points = sample(seed, |x, y| dome(x, y, 1.0, 1.0, r) + 0.05 * x);
        let params = GroundParams { cell: 0.04, window: 0.2, ..GroundParams::default() };
        let anchor = glam::DVec2::new(-0.01, -0.01);
        let whole = GroundSurface::estimate_in(&points, &params, anchor, [0, 0], [60, 60]).unwrap();
        let lo = (cut / params.cell) as i64;
        let part = GroundSurface::estimate_in(&points, &params, anchor, [lo, 0], [60, 60]).unwrap();
        let margin = 2.0 * params.window + 2.0 * params.cell;
        let x0 = anchor.x + lo as f64 * params.cell + margin;
        for p in points.iter().filter(|p| p.x >= x0) {
            prop_assert_eq!(part.height_at(p.x, p.y).to_bits(), whole.height_at(p.x, p.y).to_bits());
        }
        // Anchored at the minimum over the cloud's own cells it is `estimate`.
        let min = points.iter().fold(glam::DVec2::splat(f64::INFINITY), |m, p| m.min(p.truncate()));
        let plain = GroundSurface::estimate(&points, &params).unwrap();
        let (nx, ny) = plain.dims();
        let same = GroundSurface::estimate_in(&points, &params, min, [0, 0], [nx as i64 - 1, ny as i64 - 1]).unwrap();
        prop_assert_eq!(plain.heights(), same.heights());
    }

    #[test]
    fn planes_of_any_slope_are_reproduced_and_flagged(
        seed in 1u64..10_000,
        slope_deg in 0.0f64..30.0,
        azimuth in 0.0f64..std::f64::consts::TAU,
        offset in -2.0f64..2.0,
    ) {
        let g = slope_deg.to_radians().tan();
        let (gx, gy) = (g * azimuth.cos(), g * azimuth.sin());
        let points = sample(seed, |x, y| offset + gx * x + gy * y);
        let params = GroundParams::default();
        let ground = GroundSurface::estimate(&points, &params).unwrap();
        // A cell's low quantile lies off the plane at its centre by at most half a cell
        // diagonal of slope (0.71·cell·g). Interpolation between cells carries that over, but
        // the outer half cell is extrapolated (weights 1.5 and −0.5), which can double it:
        // 1.41·cell·g (0.75 was found too tight at an edge point, seed 5669).
        let tolerance = params.cell * g * std::f64::consts::SQRT_2 + 1e-9;
        for p in &points {
            prop_assert!(ground.height_above(*p).abs() <= tolerance + 1e-12,
                "{} above at {p}", ground.height_above(*p));
        }
        prop_assert!(ground.flags(&points, 0.03).iter().all(|&f| f));
    }

    #[test]
    fn rocks_are_cut_off_and_the_floor_under_them_kept(
        seed in 1u64..10_000,
        slope_deg in 0.0f64..15.0,
        r in 0.06f64..0.35,
    ) {
        let g = slope_deg.to_radians().tan();
        let floor = move |x: f64, _y: f64| g * x + 0.02 * (x * 2.0).sin();
        let points = sample(seed, |x, y| floor(x, y) + dome(x, y, 1.0, 1.0, r));
        let ground = GroundSurface::estimate(&points, &GroundParams::default()).unwrap();
        let flags = ground.flags(&points, 0.03);
        let mut floor_points = 0;
        let mut floor_flagged = 0;
        for (p, &f) in points.iter().zip(&flags) {
            let above_floor = p.z - floor(p.x, p.y);
            if above_floor == 0.0 {
                floor_points += 1;
                floor_flagged += usize::from(f);
            }
            // Nothing more than 5 cm above the floor (the clearance and the paraboloid's reach
            // under a rock of up to 0.7 m) is ground.
            if above_floor > 0.03 + r * r / 2.0 + 0.01 {
                prop_assert!(!f, "rock point {p} ({above_floor} above the floor) flagged");
            }
        }
        prop_assert!(floor_flagged as f64 >= 0.99 * floor_points as f64,
            "{floor_flagged} of {floor_points} floor points flagged");
    }

    #[test]
    fn point_order_and_vertical_shift_do_not_matter(seed in 1u64..10_000, shift in -5.0f64..5.0) {
        let points = sample(seed, |x, y| 0.1 * x + dome(x, y, 0.7, 1.2, 0.2));
        let params = GroundParams::default();
        let a = GroundSurface::estimate(&points, &params).unwrap();
        let mut reversed = points.clone();
        reversed.reverse();
        let b = GroundSurface::estimate(&reversed, &params).unwrap();
        prop_assert_eq!(&a, &b);
        let shifted: Vec<DVec3> = points.iter().map(|p| *p + DVec3::Z * shift).collect();
        let c = GroundSurface::estimate(&shifted, &params).unwrap();
        for (ha, hc) in a.heights().iter().zip(c.heights()) {
            prop_assert!((hc - ha - shift).abs() < 1e-9);
        }
    }
}

#[test]
fn gentle_undulation_is_ground_a_mound_of_the_gripper_s_size_is_not() {
    // Waves of 3 cm amplitude and 1.5 m wavelength: curved far less than R = 1 m.
    let wave = |x: f64, y: f64| 0.03 * (x * std::f64::consts::TAU / 1.5).sin() * (y * 2.0).cos();
    let points = sample(5, |x, y| wave(x, y) + 0.5 * dome(x, y, 1.0, 1.0, 0.2));
    let ground = GroundSurface::estimate(&points, &GroundParams::default()).unwrap();
    let flags = ground.flags(&points, 0.03);
    let (mut floor, mut flagged) = (0, 0);
    for (p, &f) in points.iter().zip(&flags) {
        if p.z == wave(p.x, p.y) {
            floor += 1;
            flagged += usize::from(f);
        }
        if p.z - wave(p.x, p.y) > 0.08 {
            assert!(!f, "{p}");
        }
    }
    assert!(
        flagged as f64 >= 0.99 * floor as f64,
        "{flagged} of {floor}"
    );
}
