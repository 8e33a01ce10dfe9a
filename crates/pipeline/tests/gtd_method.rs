//! Method `gtd`, part 1 (docs/METHOD.md "Method `gtd`"): a terrain frame that moves with
//! world-frame clouds and is never upside down, a ground that follows the floor, interpolation
//! that does not invent terrain, per-gripper curvature radius.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DMat3, DVec3};
use gtd_pipeline::{preset, Config, Detection, Method, Pipeline};
use proptest::prelude::*;

/// A dome (x, y, radius, height scale).
type Dome = (f64, f64, f64, f64);

fn dome_height(x: f64, y: f64, d: &Dome) -> f64 {
    let (cx, cy, r, s) = *d;
    s * (r * r - (x - cx).powi(2) - (y - cy).powi(2))
        .max(0.0)
        .sqrt()
}

/// A jittered ~1 cm sampling of `floor` plus domes over `[0, w] × [0, h]`; coordinates are
/// quantised to 2⁻²⁰ m so that translations by whole millimetres and survey offsets are exact.
fn field(seed: u64, w: f64, h: f64, floor: impl Fn(f64, f64) -> f64, domes: &[Dome]) -> Vec<DVec3> {
    let q = |v: f64| (v * f64::from(1u32 << 20)).round() / f64::from(1u32 << 20);
    let mut rng = gtd_test_support::SplitMix64::new(seed);
    let (nx, ny) = ((w / 0.01) as usize, (h / 0.01) as usize);
    let mut points = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            let x = (i as f64 + rng.uniform()) * 0.01;
            let y = (j as f64 + rng.uniform()) * 0.01;
            let top = domes
                .iter()
                .map(|d| dome_height(x, y, d))
                .fold(0.0, f64::max);
            points.push(DVec3::new(
                q(x),
                q(y),
                q(floor(x, y) + top + 0.0005 * rng.uniform()),
            ));
        }
    }
    points
}

/// An asymmetric world-frame field: three rocks on a flat floor at z = 0.
fn world_field(seed: u64) -> Vec<DVec3> {
    let domes = [
        (0.5, 0.5, 0.15, 1.0),
        (1.3, 0.9, 0.1, 1.0),
        (0.9, 0.3, 0.08, 0.7),
    ];
    field(seed, 1.8, 1.2, |_, _| 0.0, &domes)
}

fn gtd_config() -> Config {
    let mut c = preset("scenario4-prescan").unwrap();
    c.method = Method::Gtd;
    c
}

fn run(c: &Config, cloud: &[DVec3]) -> Detection {
    Pipeline::new(c.clone()).unwrap().run(cloud).unwrap()
}

/// Compares two detections of the same terrain given in two input frames related by `motion`.
fn assert_same_up_to(a: &Detection, b: &Detection, motion: impl Fn(DVec3) -> DVec3) {
    assert_eq!(a.scores.len(), b.scores.len());
    let mismatched = a
        .scores
        .iter()
        .zip(&b.scores)
        // G_P of method gtd is computed in floating point on the moved points (gtd-grasp):
        // equal to rounding.
        .filter(|(x, y)| x.index != y.index || (x.graspability - y.graspability).abs() > 1e-6)
        .count();
    assert_eq!(
        mismatched,
        0,
        "{mismatched} of {} pivots differ",
        a.scores.len()
    );
    assert_eq!(a.ground, b.ground);
    assert_eq!(a.targets.len(), b.targets.len());
    for (ta, tb) in a.targets.iter().zip(&b.targets) {
        assert!(
            (ta.score - tb.score).abs() <= 1e-6,
            "{} vs {}",
            ta.score,
            tb.score
        );
        // The best voxel is the member nearest the centroid among those tied at the best G_P
        // (gtd-grasp): a tie broken by rounding may pick a neighbouring voxel.
        let moved = motion(ta.best_input);
        let voxel = a.grid.voxel_size();
        assert!(
            (moved - tb.best_input).length() <= 1.8 * voxel + 1e-6 * (1.0 + moved.length()),
            "target {} at {moved} vs {}",
            ta.rank,
            tb.best_input
        );
        let moved = motion(ta.centroid_input);
        assert!(
            (moved - tb.centroid_input).length() <= voxel,
            "target {} centred at {moved} vs {}",
            ta.rank,
            tb.centroid_input
        );
    }
    // The frames agree up to the motion.
    let za = motion(a.frame.origin + a.frame.z_axis()) - motion(a.frame.origin);
    assert!((za - b.frame.z_axis()).length() < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// Rigid motions that keep a world-frame cloud world-frame give the same G_P per voxel,
    /// the same ground and the same targets, up to the motion.
    #[test]
    fn world_frame_maps_move_with_the_cloud(
        seed in 1u64..1000,
        horizontal in (-10.0f64..10.0, -10.0f64..10.0),
        lift_mm in 0u32..40,
        yaw in -3.1f64..3.1,
    ) {
        let base = world_field(seed);
        let c = gtd_config();
        let reference = run(&c, &base);
        prop_assert_eq!(reference.frame_diagnostics.kind, Some(gtd_plane::CloudKind::World));
        prop_assert!(reference.frame.z_axis().z > 0.999);
        // Translations: horizontal up to 10 m (whole millimetres), a lift that leaves the origin
        // on or up to 4 cm under the floor, survey offsets with an f64 input.
        let mm = |v: f64| (v * 1000.0).round() / 1000.0;
        for t in [
            DVec3::new(mm(horizontal.0), mm(horizontal.1), 0.0),
            DVec3::new(0.0, 0.0, f64::from(lift_mm) / 1000.0),
            DVec3::new(5e5, 4e6, 100.0),
        ] {
            let moved: Vec<DVec3> = base.iter().map(|p| *p + t).collect();
            let d = run(&c, &moved);
            prop_assert!(d.frame.z_axis().z > 0.999, "upside down after {t}");
            assert_same_up_to(&reference, &d, |p| p + t);
        }
        // A yaw rotation about the input's vertical axis.
        let r = DMat3::from_rotation_z(yaw);
        let turned: Vec<DVec3> = base.iter().map(|p| r * *p).collect();
        let d = run(&c, &turned);
        assert_same_up_to(&reference, &d, |p| r * p);
    }
}

#[test]
fn thesis_method_flips_a_translated_map_and_gtd_does_not() {
    // The defect this method fixes: centred and 2 cm up, the origin lies under the floor,
    // outside the slab, and the thesis's viewpoint rule then looks at the map from below.
    let base = world_field(7);
    let lifted: Vec<DVec3> = base
        .iter()
        .map(|p| *p + DVec3::new(-0.9, -0.6, 0.02))
        .collect();
    let mut thesis = gtd_config();
    thesis.method = Method::Thesis;
    thesis.curvature.enabled = false;
    let t = run(&thesis, &lifted);
    let g = run(&gtd_config(), &lifted);
    assert!(
        t.frame.z_axis().z < -0.99,
        "thesis z_T {}",
        t.frame.z_axis()
    );
    assert!(g.frame.z_axis().z > 0.999, "gtd z_T {}", g.frame.z_axis());
}

/// Fractions of floor voxels flagged ground, and rock-top voxels flagged ground.
fn floor_and_tops(d: &Detection, floor: impl Fn(f64, f64) -> f64, domes: &[Dome]) -> (f64, usize) {
    let (mut floor_voxels, mut floor_ground, mut tops_ground) = (0usize, 0usize, 0usize);
    for (s, &ground) in d.scores.iter().zip(&d.ground) {
        let p = d.frame.to_input(d.grid.centre(s.index));
        let near_rock = domes
            .iter()
            .any(|&(cx, cy, r, _)| (p.x - cx).hypot(p.y - cy) < r + 0.02);
        let above = p.z - floor(p.x, p.y);
        if !near_rock && above.abs() < 0.02 {
            floor_voxels += 1;
            floor_ground += usize::from(ground);
        }
        let on_top = domes
            .iter()
            .any(|&(cx, cy, r, s)| (p.x - cx).hypot(p.y - cy) < 0.3 * r && above > 0.8 * r * s);
        tops_ground += usize::from(on_top && ground);
    }
    (floor_ground as f64 / floor_voxels as f64, tops_ground)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4))]

    /// Floors tilted 0–15° with gentle undulation: ≥ 99 % of the floor is ground, no rock top.
    #[test]
    fn tilted_undulating_floors_are_ground_and_rock_tops_are_not(
        seed in 1u64..1000,
        tilt_deg in 0.0f64..15.0,
    ) {
        let g = tilt_deg.to_radians().tan();
        let floor = move |x: f64, y: f64| g * x + 0.02 * (2.0 * x).sin() * (1.5 * y).cos();
        let domes = [(0.5, 0.6, 0.2, 1.0), (1.4, 1.2, 0.12, 1.0), (1.1, 0.4, 0.08, 1.0)];
        let cloud = field(seed, 2.0, 1.6, floor, &domes);
        let mut c = gtd_config();
        c.curvature.enabled = false;
        let d = run(&c, &cloud);
        let (floor_fraction, tops) = floor_and_tops(&d, floor, &domes);
        prop_assert!(floor_fraction >= 0.99, "{floor_fraction} of the floor is ground");
        prop_assert_eq!(tops, 0);
    }
}

#[test]
fn the_demo_floor_is_ground() {
    let scene = gtd_scene::Scene::primitives();
    let cloud = scene.sample_surface(20_000.0, 0.0, 1).unwrap();
    let mut c = preset("scenario1").unwrap();
    c.method = Method::Gtd;
    c.curvature.enabled = false;
    let d = run(&c, &cloud);
    let (mut floor, mut flagged) = (0usize, 0usize);
    for (s, &ground) in d.scores.iter().zip(&d.ground) {
        let p = d.frame.to_input(d.grid.centre(s.index));
        let bare = [
            (0.0, 0.0),
            (0.01, 0.0),
            (-0.01, 0.0),
            (0.0, 0.01),
            (0.0, -0.01),
        ]
        .iter()
        .all(|(dx, dy)| scene.height_at(p.x + dx, p.y + dy) == Some(0.0));
        if bare && p.z.abs() < 0.01 {
            floor += 1;
            flagged += usize::from(ground);
        }
    }
    let fraction = flagged as f64 / floor as f64;
    assert!(
        fraction >= 0.99,
        "{flagged} of {floor} floor voxels are ground"
    );
    // And the tops of the shapes taller than the clearance are not.
    for o in scene.objects() {
        let top = o.shape.centre();
        let h = scene.height_at(top.x, top.y).unwrap();
        if h < 0.06 {
            continue;
        }
        let near_top = d.scores.iter().zip(&d.ground).any(|(s, &g)| {
            let p = d.frame.to_input(d.grid.centre(s.index));
            g && (p.x - top.x).hypot(p.y - top.y) < 0.02 && p.z > h - 0.02
        });
        assert!(!near_top, "the top of {} is flagged ground", o.name);
    }
}

#[test]
fn interpolation_leaves_a_blind_centre_empty() {
    // A robot-centred scan: ground and rocks all around, nothing seen within 0.45 m.
    let domes = [
        (0.4, 1.0, 0.12, 1.0),
        (1.6, 1.1, 0.1, 1.0),
        (1.0, 1.7, 0.1, 1.0),
    ];
    let all = field(3, 2.0, 2.0, |_, _| 0.0, &domes);
    let cloud: Vec<DVec3> = all
        .into_iter()
        .filter(|p| (p.x - 1.0).hypot(p.y - 1.0) > 0.45)
        .collect();
    let mut c = preset("scenario4-realtime").unwrap();
    c.method = Method::Gtd;
    let d = run(&c, &cloud);
    let spacing = gtd_interp::point_spacing(&d.terrain_cloud).unwrap();
    let gap = gtd_interp::GAP_SPACINGS * spacing;
    // Documented bound: a pivot's voxel centre is at most the gap plus a voxel diagonal
    // (x-y) from a measured point.
    let bound = gap + c.grid.voxel_size * std::f64::consts::SQRT_2;
    for s in &d.scores {
        let p = d.grid.centre(s.index);
        let nearest = d
            .terrain_cloud
            .iter()
            .map(|q| (q.x - p.x).hypot(q.y - p.y))
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= bound,
            "pivot {p} is {nearest} m from the data (bound {bound})"
        );
    }
    for t in &d.targets {
        let i = t.best_pivot;
        assert!(!d.interpolated[i] && !d.ground[i]);
    }
    // The thesis fills the blind centre.
    let mut thesis = c.clone();
    thesis.method = Method::Thesis;
    thesis.curvature.enabled = false;
    let t = run(&thesis, &cloud);
    let centre = t.frame.to_terrain(DVec3::new(1.0, 1.0, 0.0));
    assert!(t
        .scores
        .iter()
        .any(|s| (t.grid.centre(s.index) - centre).truncate().length() < 0.2));
}

#[test]
fn curvature_radius_follows_the_gripper_in_method_gtd() {
    let mut c = gtd_config();
    assert_eq!(c.curvature_radius(), 0.09);
    c.gripper.preset = "hubrobo".into();
    assert_eq!(c.curvature_radius(), 0.03);
    c.gripper.preset = "limbero".into();
    assert_eq!(c.curvature_radius(), 0.06);
    c.method = Method::Thesis;
    assert_eq!(c.curvature_radius(), 0.09);
    c.curvature.radius = Some(0.05);
    assert_eq!(c.curvature_radius(), 0.05);
    // The clearance is a third of the closing height H_c unless set.
    let mut c = gtd_config();
    assert!((c.ground_clearance().unwrap() - 0.03).abs() < 1e-12);
    c.gripper.preset = "hubrobo".into();
    assert!((c.ground_clearance().unwrap() - 0.016 / 3.0).abs() < 1e-12);
}

/// What `gtd presets` says of method `gtd`: TSV, H_add and the zero-plane threshold are method
/// `thesis`'s; in method `gtd` they change neither G_P, the ground flags nor the targets
/// (H_add shapes the mask, whose SSV/GSV/G stay in the map for reference only).
#[test]
fn thesis_settings_do_not_change_method_gtd() {
    let cloud = world_field(11);
    let base = gtd_config();
    let reference = run(&base, &cloud);
    assert!(!reference.targets.is_empty());
    let mut tsv = base.clone();
    tsv.matching.tsv = 10;
    let mut h_add = base.clone();
    h_add.gripper.h_add = 4;
    let mut zero_plane = base.clone();
    zero_plane.matching.ground_threshold = 0.5;
    for (what, c) in [
        ("tsv", tsv),
        ("h_add", h_add),
        ("ground_threshold", zero_plane),
    ] {
        let d = run(&c, &cloud);
        let gp = |d: &Detection| d.scores.iter().map(|s| s.graspability).collect::<Vec<_>>();
        assert_eq!(gp(&d), gp(&reference), "{what}: G_P");
        assert_eq!(d.ground, reference.ground, "{what}: ground");
        assert_eq!(d.targets, reference.targets, "{what}: targets");
    }
    // Method thesis uses each of them.
    let mut thesis = base.clone();
    thesis.method = Method::Thesis;
    let t = run(&thesis, &cloud);
    let mut lifted = thesis.clone();
    lifted.matching.ground_threshold = 0.05;
    assert_ne!(run(&lifted, &cloud).ground, t.ground);
    let mut tsv = thesis.clone();
    tsv.matching.tsv = 400;
    let gp = |d: &Detection| d.scores.iter().map(|s| s.graspability).collect::<Vec<_>>();
    assert_ne!(gp(&run(&tsv, &cloud)), gp(&t));
}
