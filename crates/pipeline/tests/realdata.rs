//! Method `gtd` on the real clouds of `../shared/data` (run by `cargo xtask realdata`): the
//! terrain frame of every world-frame map and of its translated copies is within 10° of +z,
//! every sensor-frame cloud keeps z_T toward its sensor (also rotated about the sensor), and a
//! moved copy of `artificial_rocks.pcd` gives the same map.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DMat3, DQuat, DVec3};
use gtd_pipeline::{preset, Detection, Method, Pipeline};
use gtd_plane::{terrain_frame_gtd, CloudKind, GtdFramePolicy};

fn read(name: &str) -> Vec<DVec3> {
    let path = gtd_test_support::data_file(name);
    gtd_io::read_cloud_file(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .points
}

const WORLD: [&str; 3] = [
    "artificial_rocks.pcd",
    "primitive_shapes_scan.pcd",
    "slopes_and_bumps_prescan.pcd",
];
const SENSOR: [&str; 5] = [
    "leaning_bouldering_holds.pcd",
    "limbero_testfield_quarter.pcd",
    "mid360_trimmed.pcd",
    "tilted_support.pcd",
    "realsense_octree.pcd",
];

fn frame_z(points: &[DVec3]) -> (DVec3, Option<CloudKind>) {
    let (frame, d) = terrain_frame_gtd(points, &GtdFramePolicy::default()).unwrap();
    (frame.z_axis(), d.kind)
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn world_frame_maps_and_translated_copies_keep_z_up() {
    for name in WORLD {
        let points = read(name);
        let (min, max) = points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let centre = (min + max) / 2.0;
        // The floor: the 2 % height quantile.
        let mut z: Vec<f64> = points.iter().map(|p| p.z).collect();
        z.sort_by(f64::total_cmp);
        let floor = z[z.len() / 50];
        let origins = [
            ("as given", DVec3::ZERO),
            // The origin a few centimetres under the terrain, inside its footprint.
            (
                "2 cm under the floor",
                DVec3::new(centre.x, centre.y, floor - 0.02),
            ),
            (
                "5 mm under the floor",
                DVec3::new(centre.x + 0.3, centre.y - 0.2, floor - 0.005),
            ),
            // At a corner of the map, on the floor.
            ("at a corner", DVec3::new(min.x, min.y, floor)),
            // Survey offsets.
            ("survey offsets", DVec3::new(-5e5, -4e6, -100.0)),
        ];
        for (label, origin) in origins {
            let moved: Vec<DVec3> = points.iter().map(|p| *p - origin).collect();
            let (z_t, kind) = frame_z(&moved);
            let tilt = z_t.z.clamp(-1.0, 1.0).acos().to_degrees();
            eprintln!("{name} {label}: kind {kind:?}, tilt {tilt:.2}°");
            assert!(
                tilt < 10.0,
                "{name} {label}: z_T {z_t} is {tilt:.1}° from +z"
            );
            assert_eq!(kind, Some(CloudKind::World), "{name} {label}");
        }
    }
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn sensor_frame_clouds_look_at_their_sensor_also_rotated_about_it() {
    let rotations = [
        DMat3::IDENTITY,
        DMat3::from_rotation_x(std::f64::consts::PI),
        DMat3::from_quat(DQuat::from_axis_angle(
            DVec3::new(1.0, 2.0, -0.5).normalize(),
            2.1,
        )),
        DMat3::from_rotation_y(-1.2),
    ];
    for name in SENSOR {
        let points = read(name);
        for (r, rotation) in rotations.iter().enumerate() {
            let turned: Vec<DVec3> = points.iter().map(|p| *rotation * *p).collect();
            let (frame, d) = terrain_frame_gtd(&turned, &GtdFramePolicy::default()).unwrap();
            let centroid = d.plane.centroid;
            let toward_sensor = (DVec3::ZERO - centroid).dot(frame.z_axis());
            eprintln!(
                "{name} rotation {r}: kind {:?} ({}), sensor side {toward_sensor:.3}",
                d.kind, d.kind_reason
            );
            assert_eq!(d.kind, Some(CloudKind::Sensor), "{name} rotation {r}");
            assert!(
                toward_sensor > 0.0,
                "{name} rotation {r}: z_T points away from the sensor"
            );
        }
    }
}

fn detect(points: &[DVec3]) -> Detection {
    let mut c = preset("scenario4-prescan").unwrap();
    c.method = Method::Gtd;
    Pipeline::new(c).unwrap().run(points).unwrap()
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn artificial_rocks_moved_gives_the_same_map() {
    let points = read("artificial_rocks.pcd");
    let reference = detect(&points);
    assert!(!reference.targets.is_empty());
    let motions: [(&str, DMat3, DVec3); 4] = [
        (
            "shifted 2 cm up",
            DMat3::IDENTITY,
            DVec3::new(0.0, 0.0, 0.02),
        ),
        (
            "shifted (0.37, -0.91, 0)",
            DMat3::IDENTITY,
            DVec3::new(0.37, -0.91, 0.0),
        ),
        (
            "survey offsets",
            DMat3::IDENTITY,
            DVec3::new(5e5, 4e6, 100.0),
        ),
        (
            "yawed 0.7 rad",
            DMat3::from_rotation_z(0.7),
            DVec3::new(1.0, -2.0, 0.0),
        ),
    ];
    for (label, rotation, translation) in motions {
        let moved: Vec<DVec3> = points.iter().map(|p| rotation * *p + translation).collect();
        let d = detect(&moved);
        assert_eq!(d.scores.len(), reference.scores.len(), "{label}");
        assert_eq!(d.ground, reference.ground, "{label}");
        // Method gtd's surface scorer bins the points around a pivot into angular sectors: where
        // the motion is not exact in floating point (a 2 cm shift of f32 coordinates, a yaw), a
        // point within rounding of a sector edge can change sides, so a few voxels differ.
        let differing = d
            .scores
            .iter()
            .zip(&reference.scores)
            .filter(|(a, b)| a.index != b.index || (a.graspability - b.graspability).abs() > 1e-6)
            .count();
        assert!(
            differing * 200 <= d.scores.len(),
            "{label}: {differing} of {} voxels differ",
            d.scores.len()
        );
        // Every target has its moved counterpart within two voxels, but for at most one.
        let moved_best = |t: &gtd_pipeline::TargetReport| rotation * t.best_input + translation;
        let near = |p: DVec3, q: DVec3| (p - q).length() <= 0.02 + 1e-6 * (1.0 + p.length());
        let lost = reference
            .targets
            .iter()
            .filter(|r| !d.targets.iter().any(|t| near(moved_best(r), t.best_input)))
            .count();
        let new = d
            .targets
            .iter()
            .filter(|t| {
                !reference
                    .targets
                    .iter()
                    .any(|r| near(moved_best(r), t.best_input))
            })
            .count();
        assert!(
            lost <= 1 && new <= 1,
            "{label}: {lost} targets lost, {new} new"
        );
        eprintln!(
            "{label}: {differing} of {} voxels differ, {} vs {} targets ({lost} lost, {new} new)",
            d.scores.len(),
            d.targets.len(),
            reference.targets.len()
        );
    }
}
