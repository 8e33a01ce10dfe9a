#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Rendering and merging: rendered depth is consistent with the analytic scene.

use glam::{DVec2, DVec3};
use gtd_camera::{Camera, DepthEncoding, Pose};
use gtd_merge::{merge, merge_per_camera, outward_camera_pose, MountedCamera, Rig};
use gtd_scene::{render_depth, robot_pose, Cuboid, Scene, Shape};

/// Half a raw unit of the encoding, in metres of depth.
fn half_quantum(encoding: DepthEncoding) -> f64 {
    match encoding {
        DepthEncoding::Scale(scale) => 0.5 * scale,
        DepthEncoding::Normalized { near, far } => 0.5 * (far - near) / 65535.0,
    }
}

/// Every back-projected point lies on the ray it came from, at the scene's nearest hit, within
/// the depth quantization.
fn assert_points_on_surface(scene: &Scene, rig: &Rig, pose: &Pose) -> usize {
    let images = render_depth(scene, rig, pose).unwrap();
    let per_camera = merge_per_camera(rig, &images).unwrap();
    let mut total = 0;
    for (mounted, points) in rig.cameras.iter().zip(&per_camera) {
        let world_from_optical = pose.compose(&mounted.pose);
        let optical_from_world = world_from_optical.inverse();
        let origin = world_from_optical.translation;
        let tolerance = half_quantum(mounted.camera.encoding) * (1.0 + 1e-9) + 1e-9;
        // Every third point keeps the test quick; all cameras and image regions are covered.
        for &robot_point in points.iter().step_by(3) {
            let world_point = pose.transform_point(robot_point);
            let decoded_depth = optical_from_world.transform_point(world_point).z;
            let t = scene.intersect(origin, world_point - origin).unwrap();
            let true_depth = t * decoded_depth;
            assert!(
                (true_depth - decoded_depth).abs() <= tolerance,
                "camera {}: depth {decoded_depth} vs surface {true_depth}",
                mounted.name
            );
        }
        total += points.len();
    }
    total
}

#[test]
fn back_projected_points_lie_on_primitives() {
    let scene = Scene::primitives();
    let rig = Rig::scar_e();
    let pose = robot_pose(-0.2, -0.5, 0.35, 0.0, 0.0, 0.4);
    let count = assert_points_on_surface(&scene, &rig, &pose);
    assert!(count > 500_000, "only {count} points");
}

#[test]
fn back_projected_points_lie_on_rocks_and_hills_simulated_encoding() {
    let mut rig = Rig::scar_e();
    for mounted in &mut rig.cameras {
        mounted.camera = Camera::d435i_simulated();
    }
    // Sub-sample the rig to keep the sphere-traced scenes quick: three cameras.
    rig.cameras.truncate(3);
    for scene in [Scene::rocks(3), Scene::slopes()] {
        let pose = robot_pose(0.1, 0.05, 0.4, 0.02, -0.03, 1.0);
        let count = assert_points_on_surface(&scene, &rig, &pose);
        assert!(count > 100_000, "{}: only {count} points", scene.name());
    }
}

#[test]
fn flat_ground_seen_by_scar_e_lies_on_the_plane() {
    let scene = Scene::new("flat", DVec2::splat(1.5)).unwrap();
    let rig = Rig::scar_e();
    let pose = robot_pose(0.0, 0.0, 0.3, 0.0, 0.0, 0.0);
    let images = render_depth(&scene, &rig, &pose).unwrap();
    let cloud = merge(&rig, &images).unwrap();
    // Depth error ≤ half a millimetre along the optical z, times at most |(x/z, y/z, 1)| at the
    // image corners (87° × 58°): ≈ 1.49.
    let corner_stretch =
        (43.5f64.to_radians().tan().powi(2) + 29f64.to_radians().tan().powi(2) + 1.0).sqrt();
    let tolerance = 0.0005 * corner_stretch + 1e-9;
    let mut max_error: f64 = 0.0;
    for p in &cloud {
        let world = pose.transform_point(*p);
        max_error = max_error.max(world.z.abs());
    }
    assert!(max_error <= tolerance, "max |z| = {max_error}");
    // The lower part of every image sees the ground within range.
    let pixels = 6 * 640 * 360;
    assert!(
        cloud.len() > pixels / 3,
        "{} of {pixels} pixels",
        cloud.len()
    );
    // Every camera contributes.
    for image in &images {
        assert!(image.data().iter().filter(|&&raw| raw != 0).count() > 10_000);
    }
}

#[test]
fn occluded_box_produces_no_points() {
    let front = Cuboid::on_ground(0.7, 0.0, DVec3::new(0.1, 0.6, 0.5));
    let hidden = Cuboid::on_ground(1.0, 0.0, DVec3::new(0.1, 0.2, 0.2));
    let mut occluded = Scene::new("occluded", DVec2::splat(1.5)).unwrap();
    occluded.add("front", Shape::Cuboid(front)).unwrap();
    occluded.add("hidden", Shape::Cuboid(hidden)).unwrap();
    let mut visible = Scene::new("visible", DVec2::splat(1.5)).unwrap();
    visible.add("hidden", Shape::Cuboid(hidden)).unwrap();

    // One forward camera, 0.25 m up, pitched down 10°.
    let rig = Rig::new(vec![MountedCamera {
        name: "front".into(),
        camera: Camera::d435i(),
        pose: outward_camera_pose(0.0, 10f64.to_radians(), DVec3::new(0.0, 0.0, 0.25)),
    }])
    .unwrap();
    let pose = robot_pose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let near_hidden_box = |p: &DVec3| {
        p.x >= hidden.min.x - 0.002
            && p.x <= hidden.max.x + 0.002
            && p.y >= hidden.min.y - 0.002
            && p.y <= hidden.max.y + 0.002
            && p.z >= 0.002
            && p.z <= hidden.max.z + 0.002
    };
    let seen = merge(&rig, &render_depth(&visible, &rig, &pose).unwrap()).unwrap();
    assert!(
        seen.iter().filter(|p| near_hidden_box(p)).count() > 1_000,
        "without the front box the hidden box must be visible"
    );
    let cloud = merge(&rig, &render_depth(&occluded, &rig, &pose).unwrap()).unwrap();
    assert_eq!(cloud.iter().filter(|p| near_hidden_box(p)).count(), 0);
    // The front box itself is seen.
    assert!(cloud
        .iter()
        .any(|p| (p.x - front.min.x).abs() < 0.002 && p.z > 0.1));
}

#[test]
fn rendering_is_deterministic_across_thread_counts() {
    let scene = Scene::rocks(9);
    let mut rig = Rig::scar_e();
    rig.cameras.truncate(2);
    let pose = robot_pose(0.0, 0.0, 0.4, 0.0, 0.0, 0.3);
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render_depth(&scene, &rig, &pose).unwrap());
    let multi = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| render_depth(&scene, &rig, &pose).unwrap());
    assert_eq!(single, multi);
}

#[test]
fn render_rejects_bad_inputs() {
    let scene = Scene::primitives();
    let mut rig = Rig::scar_e();
    let bad_pose = robot_pose(f64::NAN, 0.0, 0.3, 0.0, 0.0, 0.0);
    assert!(render_depth(&scene, &rig, &bad_pose)
        .unwrap_err()
        .to_string()
        .contains("robot_pose"));
    rig.cameras[2].camera.intrinsics.fu = -1.0;
    let err = render_depth(&scene, &rig, &robot_pose(0.0, 0.0, 0.3, 0.0, 0.0, 0.0)).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("cam2") && message.contains("fu"),
        "{message}"
    );
}
