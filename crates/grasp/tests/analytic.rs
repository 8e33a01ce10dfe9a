//! Analytic surfaces against the required properties (SPEC "Two methods" 4–5, issue 14):
//! planes at every tilt and sub-voxel phase, domes, pebbles, mounds, cones and shape feet,
//! for SCAR-E and, at their own scales, HubRobo and LIMBERO.

mod common;

use common::{dome, height_field, median, mound, params, voxel_of, voxel_pivots};
use glam::DVec3;
use gtd_grasp::{GraspParams, GraspScorer};

const CS: f64 = 0.01;

fn max_score(scorer: &GraspScorer, pivots: &[DVec3]) -> (f64, DVec3) {
    scorer
        .score_all(pivots)
        .iter()
        .zip(pivots)
        .map(|(s, p)| (s.graspability, *p))
        .fold((0.0, DVec3::ZERO), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn planes_score_below_0_3_at_every_tilt_and_phase() {
    let p = params("scar-e", CS);
    for tilt_deg in [0.0f64, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0] {
        let slope = tilt_deg.to_radians().tan();
        let mut medians = Vec::new();
        for phase in 0..20 {
            let offset = phase as f64 / 20.0 * CS;
            let points = height_field(|x, _| slope * x + offset, 0.3, CS, 0.001, phase);
            let pivots = voxel_pivots(&points, CS, |c| c.x.abs() <= 0.1 && c.y.abs() <= 0.1);
            let scorer = GraspScorer::new(&points, p).unwrap();
            let mut gp: Vec<f64> = scorer
                .score_all(&pivots)
                .iter()
                .map(|s| s.graspability)
                .collect();
            let worst = gp.iter().copied().fold(0.0, f64::max);
            assert!(
                worst < 0.3,
                "tilt {tilt_deg}°, phase {phase}: max G_P {worst}"
            );
            medians.push(median(&mut gp));
        }
        let lo = medians.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = medians.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            hi < 0.3 && hi - lo <= 0.05,
            "tilt {tilt_deg}°: medians {medians:?}"
        );
    }
}

#[test]
fn domes_0_10_to_0_20_are_graspable_at_the_top_but_not_at_the_foot() {
    let p = params("scar-e", 0.005);
    for (k, r) in [0.10, 0.15, 0.20].into_iter().enumerate() {
        let points = height_field(dome(r, 0.0, 0.0), 0.4, 0.005, 0.001, 10 + k as u64);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let top = scorer.score(voxel_of(DVec3::new(0.0, 0.0, r), CS));
        assert!(
            top.graspability >= 0.8,
            "dome r {r}: top G_P {} {:?}",
            top.graspability,
            top.fit
        );
        let foot = voxel_pivots(&points, CS, |c| {
            let d = c.truncate().length();
            d > r - 0.03 && d < r + 0.05 && c.z < 0.04
        });
        assert!(!foot.is_empty());
        let (worst, at) = max_score(&scorer, &foot);
        assert!(worst < 0.5, "dome r {r}: foot G_P {worst} at {at}");
    }
}

#[test]
fn small_dome_and_pebbles_are_not_graspable() {
    let p = params("scar-e", 0.005);
    for (k, r) in [0.05, 0.04, 0.03].into_iter().enumerate() {
        let points = height_field(dome(r, 0.0, 0.0), 0.35, 0.005, 0.001, 20 + k as u64);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let pivots = voxel_pivots(&points, CS, |c| c.truncate().length() < 0.15);
        let (worst, at) = max_score(&scorer, &pivots);
        assert!(worst < 0.5, "dome r {r}: max G_P {worst} at {at}");
    }
}

#[test]
fn broad_low_mounds_are_not_graspable() {
    let p = params("scar-e", CS);
    for (k, (a, h)) in [(0.6, 0.08), (0.8, 0.08), (0.6, 0.05)]
        .into_iter()
        .enumerate()
    {
        let points = height_field(mound(a, h), 0.9, CS, 0.001, 30 + k as u64);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let pivots = voxel_pivots(&points, CS, |c| c.truncate().length() < 0.7);
        let (worst, at) = max_score(&scorer, &pivots);
        assert!(worst < 0.3, "mound a {a} h {h}: max G_P {worst} at {at}");
    }
}

#[test]
fn cone_tips_are_graspable() {
    let p = params("scar-e", 0.005);
    for (k, h) in [0.2, 0.1625, 0.125].into_iter().enumerate() {
        let cone = move |x: f64, y: f64| (h * (1.0 - (x * x + y * y).sqrt() / 0.15)).max(0.0);
        let points = height_field(cone, 0.35, 0.005, 0.001, 40 + k as u64);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let near_tip = voxel_pivots(&points, CS, |c| {
            c.truncate().length() < 0.02 && c.z > h - 0.03
        });
        let (best, at) = max_score(&scorer, &near_tip);
        assert!(
            best >= 0.8,
            "cone h {h}: best G_P near the tip {best} at {at}"
        );
    }
}

/// The same derivation at each gripper's own scale: a dome between the derived bounds is
/// graspable at the top; one at 0.6·R_min, a plane and a cap of 3·R_max curvature are not.
#[test]
fn gripper_fit_bounds_hold_for_every_preset() {
    for (k, name) in ["scar-e", "hubrobo", "limbero"].into_iter().enumerate() {
        let probe: GraspParams = params(name, 0.0);
        let spacing = probe.open_radius / 30.0;
        let p = params(name, spacing);
        let (r_min, r_max) = (p.min_dome_radius(), p.max_dome_radius());
        let cs = spacing * 2.0;
        let half = 3.0 * p.open_radius + r_max;
        let seed = 50 + 10 * k as u64;
        let noise = spacing / 8.0;

        let good = (r_min * r_max).sqrt();
        let points = height_field(dome(good, 0.0, 0.0), half, spacing, noise, seed);
        let top = GraspScorer::new(&points, p)
            .unwrap()
            .score(voxel_of(DVec3::new(0.0, 0.0, good), cs));
        assert!(
            top.graspability >= 0.8,
            "{name}: dome {good:.3} top G_P {} {:?}",
            top.graspability,
            top.fit
        );

        let small = 0.6 * r_min;
        let points = height_field(dome(small, 0.0, 0.0), half, spacing, noise, seed + 1);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let pivots = voxel_pivots(&points, cs, |c| c.truncate().length() < 2.0 * small);
        let (worst, _) = max_score(&scorer, &pivots);
        assert!(worst < 0.5, "{name}: dome {small:.3} max G_P {worst}");

        let curvature_radius = 3.0 * r_max;
        let base = 1.2 * p.open_radius;
        let cap_h = curvature_radius - (curvature_radius.powi(2) - base.powi(2)).sqrt();
        let points = height_field(
            mound(base * 1.5, cap_h * 2.25),
            half,
            spacing,
            noise,
            seed + 2,
        );
        let scorer = GraspScorer::new(&points, p).unwrap();
        let pivots = voxel_pivots(&points, cs, |c| c.truncate().length() < base);
        let (worst, _) = max_score(&scorer, &pivots);
        assert!(worst < 0.3, "{name}: broad cap max G_P {worst}");

        let points = height_field(|x, y| 0.3 * x - 0.2 * y, half, spacing, noise, seed + 3);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let pivots = voxel_pivots(&points, cs, |c| c.truncate().length() < p.open_radius);
        let (worst, _) = max_score(&scorer, &pivots);
        assert!(worst < 0.3, "{name}: plane max G_P {worst}");
    }
}

/// A dome seen from one side (the far quarter missing, as one sensor sees a rock) is still
/// graspable at the top: unseen sectors do not constrain. With three quarters missing too few
/// sectors are seen and G_P = 0. Skipped pivots get no score.
#[test]
fn unseen_sectors_are_neutral_until_too_few_are_seen() {
    let full = height_field(dome(0.15, 0.0, 0.0), 0.35, CS, 0.0005, 3);
    let top = DVec3::new(0.0, 0.0, 0.15);
    let p = params("scar-e", CS);
    let quarter: Vec<DVec3> = full
        .iter()
        .copied()
        .filter(|q| !(q.x > 0.02 && q.y > 0.02))
        .collect();
    let one_side = GraspScorer::new(&quarter, p).unwrap().score(top);
    assert!(one_side.graspability > 0.8, "{:?}", one_side.fit);
    assert!(one_side.fit.sectors_seen < p.sectors, "{:?}", one_side.fit);
    let sliver: Vec<DVec3> = full
        .iter()
        .copied()
        .filter(|q| q.x < 0.02 && q.y < 0.02)
        .collect();
    let little = GraspScorer::new(&sliver, p).unwrap().score(top);
    assert!(
        little.fit.sectors_seen < p.min_seen_sectors,
        "{:?}",
        little.fit
    );
    assert_eq!(little.graspability, 0.0);
    let scorer = GraspScorer::new(&full, p).unwrap();
    let both = scorer.score_all_except(&[top, top], &[true, false]);
    assert_eq!(both[0], gtd_grasp::GraspScore::NONE);
    assert_eq!(both[1], scorer.score(top));
}

/// Half cylinder (a bar lying along y) of radius `r` on the ground, `length` long.
fn bar(r: f64, length: f64) -> impl Fn(f64, f64) -> f64 {
    move |x, y| {
        if y.abs() <= length / 2.0 {
            (r * r - x * x).max(0.0).sqrt()
        } else {
            0.0
        }
    }
}

/// The opposing-pair closure (docs/METHOD.md "Approach axes and closure"): a bar broader than
/// the gripper's open span along its axis is pinched across its crest along the terrain's up
/// (LIMBERO's test field), while its flank and the floor beside it stay below 0.3; the all-around
/// closure alone would reject the crest (no drop along the bar).
#[test]
fn bars_are_pinched_across_their_crest() {
    let cs = 0.004;
    let p = params("limbero", cs);
    let points = height_field(bar(0.09, 0.5), 0.3, cs, 0.0005, 21);
    let scorer = GraspScorer::new(&points, p).unwrap();
    let crest = scorer.score(voxel_of(DVec3::new(0.0, 0.0, 0.09), cs));
    assert!(crest.graspability > 0.8, "{:?}", crest.fit);
    let pose = crest.pose.unwrap();
    assert!(pose.approach.z > 0.99, "{pose:?}");
    let floor = scorer.score(voxel_of(DVec3::new(0.22, 0.0, 0.0), cs));
    assert!(floor.graspability < 0.3, "{:?}", floor.fit);
}

/// HubRobo on a hold seen from one side (the far half of the dome and its shadow missing, a
/// depth camera's 1.5 mm noise): graspable at the top, not on the flank the camera sees.
#[test]
fn one_sided_small_holds_are_graspable_at_the_top() {
    let cs = 0.002;
    let p = params("hubrobo", cs);
    let r = 0.035;
    let full = height_field(dome(r, 0.0, 0.0), 0.09, cs, 0.0015, 5);
    // Seen from +x: the hold's far side (x < −0.005) and its shadow on the floor are missing.
    let seen: Vec<DVec3> = full
        .iter()
        .copied()
        .filter(|q| q.x > -0.005 || q.x < -0.06 || q.y.abs() > r + 0.01)
        .collect();
    let scorer = GraspScorer::new(&seen, p).unwrap();
    let pivots = voxel_pivots(&seen, cs, |c| {
        c.truncate().length() < 0.008 && c.z > r - 0.006
    });
    let (top, at) = max_score(&scorer, &pivots);
    assert!(top > 0.8, "top G_P {top} at {at}");
    let flank = scorer.score(voxel_of(
        DVec3::new(0.028, 0.0, (r * r - 0.028f64.powi(2)).sqrt()),
        cs,
    ));
    assert!(flank.graspability < 0.5, "flank {:?}", flank.fit);
}

/// A rail 12 cm wide and 5 cm tall, pinched across its middle along the terrain's up (SCAR-E).
fn rail(x: f64, _y: f64) -> f64 {
    if (0.0..=0.12).contains(&x) {
        0.05
    } else {
        0.0
    }
}

/// An unseen side of the opposing pair is neutral only as a shadow: with the floor beyond the
/// rail's +x edge missing for 13 cm (a sensor's shadow) and measured again beyond, the rail is
/// pinched as when fully seen; where the data ends at that edge (the scan's border, the
/// artificial-rocks field's noisy rim) nothing holds on that side and G_P = 0.
#[test]
fn unseen_sides_are_neutral_as_shadows_not_at_the_scan_border() {
    let p = params("scar-e", CS);
    let all = height_field(rail, 0.4, 0.006, 0.0005, 3);
    let crest = DVec3::new(0.07, 0.0, 0.05);
    let score = |keep: &dyn Fn(&DVec3) -> bool| {
        let points: Vec<DVec3> = all.iter().copied().filter(|q| keep(q)).collect();
        GraspScorer::new(&points, p).unwrap().score(crest)
    };
    let seen = score(&|_| true);
    assert!(seen.graspability > 0.8, "{:?}", seen.fit);
    let shadow = score(&|q| !(q.x > 0.121 && q.x < 0.25));
    assert!(shadow.graspability > 0.8, "{:?}", shadow.fit);
    assert!(shadow.fit.sectors_seen < p.sectors, "{:?}", shadow.fit);
    let border = score(&|q| q.x <= 0.121);
    assert!(border.graspability < 0.3, "{:?}", border.fit);
}

/// A post with vertical walls (HubRobo: radius 3 cm, 4 cm tall, its wall sampled as a scanner
/// sees it): graspable at the top, while the pivots on its wall, under the palm's seat on the
/// top, score 0 (the top's own voxels score that grasp).
#[test]
fn a_wall_under_a_top_is_not_a_seat() {
    let p = params("hubrobo", 0.002);
    let (r, h) = (0.03, 0.04);
    let post = |x: f64, y: f64| if x * x + y * y <= r * r { h } else { 0.0 };
    let mut points = height_field(post, 0.15, 0.0015, 0.0003, 4);
    for i in 0..126 {
        let a = i as f64 / 126.0 * std::f64::consts::TAU;
        for k in 0..27 {
            points.push(DVec3::new(r * a.cos(), r * a.sin(), k as f64 * 0.0015));
        }
    }
    let scorer = GraspScorer::new(&points, p).unwrap();
    for d in [0.0, 0.01] {
        let top = scorer.score(DVec3::new(d, 0.0, h));
        assert!(top.graspability > 0.8, "top at {d}: {:?}", top.fit);
    }
    for z in [0.03, 0.02, 0.01] {
        let wall = scorer.score(DVec3::new(r, 0.0, z));
        assert_eq!(wall.graspability, 0.0, "wall at z {z}: {:?}", wall.fit);
    }
}

/// Graded graspability (SPEC "Two methods" 9): on a graspable dome G_P is highest at the top
/// and falls gradually with the gripper's distance from it, staying above the threshold across
/// the palm's footprint (SCAR-E on domes of radius 0.10–0.20 m, HubRobo on a 4 cm hold).
#[test]
fn graspability_falls_gradually_from_the_top_of_a_dome() {
    for (gripper, cs, r) in [
        ("scar-e", CS, 0.10),
        ("scar-e", CS, 0.15),
        ("scar-e", CS, 0.20),
        ("hubrobo", 0.002, 0.04),
    ] {
        let p = params(gripper, cs);
        let half = r + 2.5 * p.open_radius;
        let points = height_field(dome(r, 0.0, 0.0), half, 0.7 * cs, 0.1 * cs, 7);
        let scorer = GraspScorer::new(&points, p).unwrap();
        let at = |d: f64| {
            let z = (r * r - d * d).max(0.0).sqrt();
            scorer.score(DVec3::new(d, 0.0, z)).graspability
        };
        let steps: Vec<f64> = (0..=6).map(|k| k as f64 / 6.0 * p.palm_radius).collect();
        let profile: Vec<f64> = steps.iter().map(|d| at(*d)).collect();
        assert!(
            profile.iter().all(|g| *g > 0.8),
            "{gripper} r {r}: {profile:?}"
        );
        // Falls from the top to the palm's edge, never rising by more than noise on the way.
        assert!(
            profile[0] - profile[6] > 0.01,
            "{gripper} r {r}: {profile:?}"
        );
        for w in profile.windows(2) {
            assert!(w[1] <= w[0] + 0.02, "{gripper} r {r}: {profile:?}");
        }
    }
}
