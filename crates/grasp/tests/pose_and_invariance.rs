//! Grasp poses (orthonormal, right-handed, approach into free space) and the invariance of the
//! scores and targets under rigid motions of the scene, and under the thread count.

mod common;

use common::{dome, height_field, params, voxel_of, voxel_pivots};
use glam::{DMat3, DVec3};
use gtd_grasp::{GraspParams, GraspPose, GraspScore, GraspScorer};

const CS: f64 = 0.01;

/// Floor with a 0.15 m and a 0.10 m dome and a 4 cm pebble.
fn field(x: f64, y: f64) -> f64 {
    dome(0.15, -0.3, 0.0)(x, y)
        .max(dome(0.10, 0.25, 0.1)(x, y))
        .max(dome(0.04, 0.0, -0.3)(x, y))
}
const DOMES: [(f64, f64, f64); 2] = [(-0.3, 0.0, 0.15), (0.25, 0.1, 0.10)];
const PEBBLE: (f64, f64) = (0.0, -0.3);

fn assert_frame(pose: &GraspPose, up: DVec3) {
    for v in [pose.x_axis, pose.y_axis, pose.approach] {
        assert!((v.length() - 1.0).abs() < 1e-9, "{pose:?}");
    }
    assert!(pose.x_axis.dot(pose.y_axis).abs() < 1e-9);
    assert!(pose.x_axis.dot(pose.approach).abs() < 1e-9);
    assert!(pose.y_axis.dot(pose.approach).abs() < 1e-9);
    assert!((pose.x_axis.cross(pose.y_axis) - pose.approach).length() < 1e-9);
    assert!((pose.rotation().determinant() - 1.0).abs() < 1e-9);
    assert!(pose.approach.dot(up) > 0.0);
}

/// No measured point inside the palm's cylinder above the pose (beyond the tolerance).
fn assert_free_above(points: &[DVec3], pose: &GraspPose, p: &GraspParams) {
    for q in points {
        let v = *q - pose.position;
        let h = v.dot(pose.approach);
        let r = (v - h * pose.approach).length();
        assert!(
            !(r <= p.palm_radius && h > p.free_tolerance && h < p.closed_depth),
            "point {q} above the palm of {pose:?}"
        );
    }
}

#[test]
fn poses_are_right_handed_orthonormal_and_open_to_free_space() {
    let p = params("scar-e", CS);
    let points = height_field(field, 0.6, CS, 0.001, 7);
    let scorer = GraspScorer::new(&points, p).unwrap();
    let pivots = voxel_pivots(&points, CS, |c| c.x.abs() < 0.45 && c.y.abs() < 0.45);
    let scores = scorer.score_all(&pivots);
    let mut graspable = 0;
    for s in &scores {
        let pose = s.pose.unwrap();
        assert_frame(&pose, DVec3::Z);
        // No approach is tilted beyond the largest approach tilt from the terrain's up.
        assert!(
            pose.approach.z >= p.max_approach_tilt.cos() - 1e-9,
            "{pose:?}"
        );
        if s.graspability >= 0.8 {
            graspable += 1;
            assert_free_above(&points, &pose, &p);
        }
    }
    assert!(graspable > 10);
    // At a dome's top the approach is vertical.
    let top = scorer.score(voxel_of(DVec3::new(-0.3, 0.0, 0.15), CS));
    assert!(top.pose.unwrap().approach.z > 0.99);

    // On a 30° slope the approach is the slope's normal.
    let slope = 30f64.to_radians().tan();
    let plane = height_field(|x, _| slope * x, 0.3, CS, 0.0005, 8);
    let scorer = GraspScorer::new(&plane, p).unwrap();
    let normal = DVec3::new(-slope, 0.0, 1.0).normalize();
    for c in voxel_pivots(&plane, CS, |c| c.truncate().length() < 0.1) {
        let pose = scorer.score(c).pose.unwrap();
        assert_frame(&pose, DVec3::Z);
        assert!(
            pose.approach.dot(normal) > 1f64.to_radians().cos(),
            "{pose:?}"
        );
    }
}

/// Mean position of the graspable pivots (G_P ≥ 0.8) within `radius` of `centre` (x-y).
fn target(pivots: &[DVec3], scores: &[GraspScore], centre: DVec3, radius: f64) -> Option<DVec3> {
    let hits: Vec<DVec3> = pivots
        .iter()
        .zip(scores)
        .filter(|(c, s)| s.graspability >= 0.8 && (**c - centre).length() < radius)
        .map(|(c, _)| *c)
        .collect();
    (!hits.is_empty()).then(|| hits.iter().sum::<DVec3>() / hits.len() as f64)
}

#[test]
fn rotating_and_tilting_the_scene_keeps_targets_in_place() {
    let p = params("scar-e", CS);
    let points = height_field(field, 0.6, CS, 0.001, 9);
    let pivots = voxel_pivots(&points, CS, |c| c.x.abs() < 0.45 && c.y.abs() < 0.45);
    let scores = GraspScorer::new(&points, p).unwrap().score_all(&pivots);
    let targets: Vec<DVec3> = DOMES
        .iter()
        .map(|&(x, y, r)| target(&pivots, &scores, DVec3::new(x, y, r), 0.2).unwrap())
        .collect();
    for (t, (x, y, _)) in targets.iter().zip(DOMES) {
        assert!(
            (t.truncate() - glam::DVec2::new(x, y)).length() < 0.02,
            "target {t}"
        );
    }
    let pebble = DVec3::new(PEBBLE.0, PEBBLE.1, 0.04);
    assert!(target(&pivots, &scores, pebble, 0.1).is_none());

    for (yaw, tilt) in [(37f64, 0f64), (-120.0, 15.0), (200.0, 30.0)] {
        let rotation =
            DMat3::from_rotation_x(tilt.to_radians()) * DMat3::from_rotation_z(yaw.to_radians());
        let shift = DVec3::new(0.5, -2.0, 0.3);
        let moved: Vec<DVec3> = points.iter().map(|q| rotation * *q + shift).collect();
        let moved_pivots: Vec<DVec3> = pivots.iter().map(|q| rotation * *q + shift).collect();
        let mp = GraspParams {
            up: rotation * DVec3::Z,
            ..p
        };
        let moved_scores = GraspScorer::new(&moved, mp)
            .unwrap()
            .score_all(&moved_pivots);
        let agree = scores
            .iter()
            .zip(&moved_scores)
            .filter(|(a, b)| (a.graspability >= 0.8) == (b.graspability >= 0.8))
            .count();
        assert!(
            agree as f64 >= 0.98 * scores.len() as f64,
            "yaw {yaw} tilt {tilt}: {agree} of {}",
            scores.len()
        );
        for ((x, y, r), t) in DOMES.iter().zip(&targets) {
            let moved_target = target(
                &moved_pivots,
                &moved_scores,
                rotation * DVec3::new(*x, *y, *r) + shift,
                0.2,
            )
            .unwrap();
            let error = (moved_target - (rotation * *t + shift)).length();
            assert!(
                error < 0.01,
                "yaw {yaw} tilt {tilt}: target moved by {error} m"
            );
        }
        assert!(target(&moved_pivots, &moved_scores, rotation * pebble + shift, 0.1).is_none());
        // Poses move with the scene.
        for (a, b) in scores.iter().zip(&moved_scores) {
            if let (Some(pa), Some(pb)) = (a.pose, b.pose) {
                if a.graspability >= 0.8 {
                    let expected = pa.transformed(rotation, shift);
                    assert!(
                        expected.approach.dot(pb.approach) > 0.999,
                        "{expected:?} vs {pb:?}"
                    );
                    assert!((expected.position - pb.position).length() < 0.005);
                }
            }
        }
    }
}

#[test]
fn scores_do_not_depend_on_the_thread_count() {
    let p = params("scar-e", CS);
    let points = height_field(field, 0.6, CS, 0.001, 11);
    let pivots = voxel_pivots(&points, CS, |c| c.x.abs() < 0.45 && c.y.abs() < 0.45);
    let scorer = GraspScorer::new(&points, p).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| scorer.score_all(&pivots))
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(one.len(), three.len());
    for (a, b) in one.iter().zip(&three) {
        assert_eq!(a.graspability.to_bits(), b.graspability.to_bits());
        assert_eq!(a.pose, b.pose);
        assert_eq!(a.fit, b.fit);
    }
}
