//! Property and accuracy tests of the plane fit and the terrain frame.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DMat3, DQuat, DVec3};
use gtd_plane::{
    fit_plane, terrain_frame, AxisRule, OrientationMode, OrientationPolicy, OrientationRule,
    TerrainFrame,
};
use gtd_test_support::SplitMix64 as TestRng;
use proptest::prelude::*;

/// Angle between two lines (sign of the directions ignored), precise near 0.
fn line_angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b).abs())
}

/// Points on a tilted plane through `origin` with unit normal `normal`, scattered over 2 m × 3 m
/// in the plane, plus Gaussian noise of `sigma` along the normal.
fn tilted_plane_cloud(
    normal: DVec3,
    origin: DVec3,
    sigma: f64,
    count: usize,
    seed: u64,
) -> Vec<DVec3> {
    let (u, v) = normal.any_orthonormal_pair();
    let mut rng = TestRng::new(seed);
    (0..count)
        .map(|_| {
            origin
                + u * rng.range(-1.0, 1.0)
                + v * rng.range(-1.5, 1.5)
                + normal * (sigma * rng.gaussian())
        })
        .collect()
}

/// A bumpy, asymmetric terrain patch in its own frame (z up, roughly horizontal), so its
/// regression plane and frame are well defined.
fn bumpy_terrain(seed: u64, count: usize) -> Vec<DVec3> {
    let mut rng = TestRng::new(seed);
    (0..count)
        .map(|_| {
            let x = rng.range(-1.2, 0.8);
            let y = rng.range(-0.5, 1.5) * (1.0 + 0.3 * x);
            let z = 0.08 * (3.0 * x).sin() * (2.0 * y).cos()
                + 0.15 * (-((x - 0.3).powi(2) + (y - 0.4).powi(2)) * 8.0).exp()
                + 0.02 * x * y;
            DVec3::new(x, y, z)
        })
        .collect()
}

fn unit_vector(polar: f64, azimuth: f64) -> DVec3 {
    DVec3::new(
        polar.sin() * azimuth.cos(),
        polar.sin() * azimuth.sin(),
        polar.cos(),
    )
}

fn assert_orthonormal_right_handed(frame: &TerrainFrame) {
    let r = frame.rotation;
    let gram = r.transpose() * r;
    for (col, unit) in
        [gram.x_axis, gram.y_axis, gram.z_axis]
            .iter()
            .zip([DVec3::X, DVec3::Y, DVec3::Z])
    {
        assert!((*col - unit).length() < 1e-12, "not orthonormal: {r:?}");
    }
    assert!(
        (r.determinant() - 1.0).abs() < 1e-12,
        "not right-handed: {r:?}"
    );
    assert!((frame.x_axis().cross(frame.y_axis()) - frame.z_axis()).length() < 1e-12);
}

#[test]
fn noise_free_tilted_plane_normal_within_1e_6_rad() {
    for (k, (polar, azimuth)) in [
        (0.0, 0.0),
        (0.4, 1.0),
        (1.2, -2.0),
        (std::f64::consts::FRAC_PI_2, 0.3),
        (2.9, 4.0),
    ]
    .into_iter()
    .enumerate()
    {
        let normal = unit_vector(polar, azimuth);
        let origin = DVec3::new(3.0, -2.0, 1.5) * (k as f64 + 1.0);
        let points = tilted_plane_cloud(normal, origin, 0.0, 1000, 7 + k as u64);
        let plane = fit_plane(&points).unwrap();
        let angle = line_angle(plane.normal, normal);
        assert!(angle < 1e-6, "normal off by {angle} rad for {normal}");
        assert!(
            plane.eigenvalues[0] < 1e-18 * plane.eigenvalues[2],
            "{:?}",
            plane.eigenvalues
        );
        assert!(plane.eigenvalues[0] <= plane.eigenvalues[1]);
        assert!(plane.eigenvalues[1] <= plane.eigenvalues[2]);
    }
}

#[test]
fn noisy_plane_normal_within_half_a_degree() {
    let sigma = 0.005;
    for (k, (polar, azimuth)) in [(0.2, 0.5), (0.9, 2.5), (1.4, -1.0)]
        .into_iter()
        .enumerate()
    {
        let normal = unit_vector(polar, azimuth);
        let points = tilted_plane_cloud(
            normal,
            DVec3::new(0.5, 1.0, -0.8),
            sigma,
            2000,
            99 + k as u64,
        );
        let (_, diagnostics) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
        let angle = line_angle(diagnostics.plane.normal, normal);
        assert!(
            angle < 0.5_f64.to_radians(),
            "normal off by {} deg",
            angle.to_degrees()
        );
        assert!((diagnostics.rms_distance - sigma).abs() < 0.2 * sigma);
    }
}

#[test]
fn sensor_frame_cloud_seen_from_above_points_z_to_the_sensor() {
    // Camera 1 m above flat-ish ground, optical axis pitched 30° down (camera frame: x right,
    // y down, z forward). Build the ground in the robot frame, express it in the camera frame.
    let pitch = 30_f64.to_radians();
    // Camera axes in the robot frame (REP-103: x forward, y left, z up).
    let forward = DVec3::new(pitch.cos(), 0.0, -pitch.sin());
    let right = DVec3::new(0.0, -1.0, 0.0);
    let down = forward.cross(right); // y_cam = z_cam × x_cam
    let camera_to_robot = DMat3::from_cols(right, down, forward);
    assert!((camera_to_robot.determinant() - 1.0).abs() < 1e-12);
    let camera_position = DVec3::new(0.0, 0.0, 1.0);
    let ground_robot: Vec<DVec3> = bumpy_terrain(5, 3000)
        .into_iter()
        .map(|p| DVec3::new(p.x + 1.8, p.y - 0.5, 0.3 * p.z))
        .collect();
    let ground_camera: Vec<DVec3> = ground_robot
        .iter()
        .map(|&p| camera_to_robot.transpose() * (p - camera_position))
        .collect();
    let (frame, diagnostics) =
        terrain_frame(&ground_camera, &OrientationPolicy::default()).unwrap();
    assert_eq!(diagnostics.orientation_rule, OrientationRule::Viewpoint);
    // z_T points from the ground toward the sensor (the camera-frame origin).
    assert!(frame.z_axis().dot(-frame.origin) > 0.0);
    // ... and is close to the robot's up axis expressed in the camera frame.
    let up_in_camera = camera_to_robot.transpose() * DVec3::Z;
    assert!(frame.z_axis().dot(up_in_camera) > 0.99);
    assert_orthonormal_right_handed(&frame);

    // Same in the robot frame with the sensor at the origin and the ground 0.5 m below.
    let ground_below: Vec<DVec3> = ground_robot.iter().map(|&p| p - DVec3::Z * 0.5).collect();
    let (frame, diagnostics) = terrain_frame(&ground_below, &OrientationPolicy::default()).unwrap();
    assert_eq!(diagnostics.orientation_rule, OrientationRule::Viewpoint);
    assert!(frame.z_axis().z > 0.99);
}

#[test]
fn world_frame_map_with_origin_on_ground_falls_back_to_up_hint() {
    let points = bumpy_terrain(11, 2000);
    let policy = OrientationPolicy::default();
    let (frame, diagnostics) = terrain_frame(&points, &policy).unwrap();
    assert_eq!(diagnostics.orientation_rule, OrientationRule::UpHint);
    assert!(frame.z_axis().z > 0.9);
    // Forcing the viewpoint rule is allowed and still yields a valid frame.
    let forced = OrientationPolicy {
        mode: OrientationMode::Viewpoint,
        ..policy
    };
    let (frame, diagnostics) = terrain_frame(&points, &forced).unwrap();
    assert_eq!(diagnostics.orientation_rule, OrientationRule::Viewpoint);
    assert_orthonormal_right_handed(&frame);
}

#[test]
fn origin_inside_the_terrain_slab_falls_back_to_up_hint() {
    // Like artificial_rocks.pcd: origin on the ground right under the centroid, tall rocks
    // lift the centroid 15 cm, so |r̂_CT·n_T| ≈ 1 passes the angle test, yet the origin is
    // inside the cloud (ground points around z = 0 on both sides of it).
    let mut rng = TestRng::new(21);
    let points: Vec<DVec3> = (0..4000)
        .map(|_| {
            let (x, y) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let rock = 0.6 * (-((x - 0.3).powi(2) + (y + 0.2).powi(2)) * 6.0).exp();
            DVec3::new(x, y, rock + 0.01 * rng.gaussian())
        })
        .collect();
    let (frame, diagnostics) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    let ratio = frame.origin.dot(diagnostics.plane.normal).abs() / frame.origin.length();
    assert!(
        ratio > 0.1,
        "the angle test alone would accept the viewpoint ({ratio})"
    );
    assert!(diagnostics.fraction_beyond_viewpoint > 0.1);
    assert_eq!(diagnostics.orientation_rule, OrientationRule::UpHint);
    assert!(frame.z_axis().z > 0.9);
}

#[test]
fn results_are_bit_reproducible() {
    let points = bumpy_terrain(3, 5000);
    let a = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    let b = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    assert_eq!(a, b);
}

fn arb_point() -> impl Strategy<Value = DVec3> {
    (-10.0..10.0_f64, -10.0..10.0_f64, -10.0..10.0_f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn arb_mode() -> impl Strategy<Value = OrientationMode> {
    prop_oneof![
        Just(OrientationMode::Auto),
        Just(OrientationMode::Viewpoint),
        Just(OrientationMode::UpHint)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn frame_is_orthonormal_right_handed_and_follows_its_rule(
        points in prop::collection::vec(arb_point(), 3..40),
        viewpoint in arb_point(),
        up in arb_point(),
        mode in arb_mode(),
    ) {
        let policy = OrientationPolicy { mode, viewpoint, up };
        match terrain_frame(&points, &policy) {
            Ok((frame, diagnostics)) => {
                assert_orthonormal_right_handed(&frame);
                let z = frame.z_axis();
                prop_assert!((z.dot(diagnostics.plane.normal).abs() - 1.0).abs() < 1e-12);
                prop_assert_eq!(frame.origin, diagnostics.plane.centroid);
                match diagnostics.orientation_rule {
                    OrientationRule::Viewpoint => {
                        prop_assert!((frame.origin - viewpoint).dot(z) <= 0.0);
                    }
                    OrientationRule::UpHint | OrientationRule::FreeSide => prop_assert!(z.dot(up) >= 0.0),
                }
                prop_assert!(diagnostics.rms_distance.is_finite());
                // Points map into the terrain frame and back.
                for &p in &points {
                    prop_assert!((frame.to_input(frame.to_terrain(p)) - p).length() < 1e-9);
                }
            }
            Err(error) => {
                // Random points are only degenerate when the generator produced a degenerate set.
                prop_assert!(!error.to_string().is_empty());
            }
        }
    }

    #[test]
    fn rigid_motion_does_not_change_terrain_z(
        axis_polar in 0.0..std::f64::consts::PI,
        axis_azimuth in 0.0..std::f64::consts::TAU,
        angle in -3.1..3.1_f64,
        translation in arb_point(),
        seed in 0_u64..1000,
    ) {
        // Terrain 1 m below the sensor, then the whole scene (cloud, sensor, up) moved rigidly.
        let cloud: Vec<DVec3> = bumpy_terrain(seed, 800)
            .into_iter()
            .map(|p| p + DVec3::new(0.7, 0.2, -1.0))
            .collect();
        let policy = OrientationPolicy::default();
        let rotation = DQuat::from_axis_angle(unit_vector(axis_polar, axis_azimuth), angle);
        let moved: Vec<DVec3> = cloud.iter().map(|&p| rotation * p + translation).collect();
        let moved_policy = OrientationPolicy {
            mode: policy.mode,
            viewpoint: rotation * policy.viewpoint + translation,
            up: rotation * policy.up,
        };
        let (frame, _) = terrain_frame(&cloud, &policy).unwrap();
        let (moved_frame, _) = terrain_frame(&moved, &moved_policy).unwrap();
        for (p, q) in frame.to_terrain_all(&cloud).iter().zip(moved_frame.to_terrain_all(&moved)) {
            prop_assert!((p.z - q.z).abs() < 1e-5, "z {} vs {}", p.z, q.z);
        }
        // With the up hint fixed to the moved terrain's up, the z values agree as well.
        let up_policy = OrientationPolicy { mode: OrientationMode::UpHint, viewpoint: DVec3::ZERO, up: rotation * DVec3::Z };
        let (up_frame, _) = terrain_frame(&moved, &up_policy).unwrap();
        for (p, q) in frame.to_terrain_all(&cloud).iter().zip(up_frame.to_terrain_all(&moved)) {
            prop_assert!((p.z - q.z).abs() < 1e-5);
        }
    }

    #[test]
    fn noise_free_plane_recovered_for_any_tilt(
        polar in 0.0..std::f64::consts::PI,
        azimuth in 0.0..std::f64::consts::TAU,
        origin in arb_point(),
        seed in 0_u64..1000,
    ) {
        let normal = unit_vector(polar, azimuth);
        let points = tilted_plane_cloud(normal, origin * 10.0, 0.0, 200, seed);
        let plane = fit_plane(&points).unwrap();
        prop_assert!(line_angle(plane.normal, normal) < 1e-6);
        prop_assert!((plane.centroid - points.iter().sum::<DVec3>() / 200.0).length() < 1e-9);
    }
}

/// A world-frame map (origin on the ground, under the terrain, off-centre): the up hint orients
/// z_T and the yaw follows the input x axis instead of the meaningless origin→centroid direction.
#[test]
fn up_hint_maps_keep_the_input_x_axis() {
    let mut cloud = Vec::new();
    for i in 0..40 {
        for j in 0..40 {
            let (x, y) = (f64::from(i) * 0.05 - 0.5, f64::from(j) * 0.05 - 1.2);
            let bump = (0.04 - (x - 0.3).powi(2) - (y + 0.4).powi(2))
                .max(0.0)
                .sqrt();
            cloud.push(DVec3::new(x, y, bump));
        }
    }
    let (frame, diag) = terrain_frame(&cloud, &OrientationPolicy::default()).unwrap();
    assert_eq!(diag.orientation_rule, OrientationRule::UpHint);
    assert_eq!(diag.axis_rule, AxisRule::InputAxisProjection);
    assert!(frame.x_axis().dot(DVec3::X) > 0.999, "{:?}", frame.x_axis());
    assert!(frame.z_axis().dot(DVec3::Z) > 0.999);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Method `gtd`: the frame of a world-frame cloud is the same bits whatever the order of
    /// the points, and moves with the cloud under exact translations.
    #[test]
    fn gtd_frame_ignores_point_order_and_follows_translations(
        seed in 1u64..10_000,
        t in (-1000i32..1000, -1000i32..1000, 0i32..40),
    ) {
        let mut rng = gtd_test_support::SplitMix64::new(seed);
        let q = |v: f64| (v * 1048576.0).round() / 1048576.0;
        let points: Vec<DVec3> = (0..2000)
            .map(|_| {
                let (x, y) = (rng.uniform() * 2.0, rng.uniform() * 1.3);
                let rock = (0.04 - (x - 0.6).powi(2) - (y - 0.5).powi(2)).max(0.0).sqrt();
                DVec3::new(q(x), q(y), q(rock + 0.002 * rng.uniform()))
            })
            .collect();
        let policy = gtd_plane::GtdFramePolicy::default();
        let (a, da) = gtd_plane::terrain_frame_gtd(&points, &policy).unwrap();
        prop_assert_eq!(da.kind, Some(gtd_plane::CloudKind::World));
        prop_assert!(a.z_axis().z > 0.99);
        let mut reversed = points.clone();
        reversed.reverse();
        let (b, _) = gtd_plane::terrain_frame_gtd(&reversed, &policy).unwrap();
        prop_assert_eq!(a, b);
        // Whole metres and 1/1024 m steps: exactly representable, so the translation is exact.
        let shift = DVec3::new(f64::from(t.0), f64::from(t.1), f64::from(t.2) / 1024.0);
        let moved: Vec<DVec3> = points.iter().map(|p| *p + shift).collect();
        let (c, _) = gtd_plane::terrain_frame_gtd(&moved, &policy).unwrap();
        prop_assert_eq!(a.rotation, c.rotation);
        prop_assert_eq!(a.origin + shift, c.origin);
        for (p, m) in points.iter().zip(&moved) {
            prop_assert_eq!(a.to_terrain(*p), c.to_terrain(*m));
        }
    }
}
