//! Messages in and out: a received payload to points, a [`Detection`] to the output messages
//! (the adapter between the pipeline and the plain data types of `gtd-ros`).

use glam::{DQuat, DVec3};
use gtd_pipeline::Detection;
use gtd_ros::msg::{Header, MarkerArray, PointCloud2, PoseArray, TfMessage};
use gtd_ros::{DecodedCloud, GraspTarget, GraspabilityPoint, MarkerStyle, RosError};

/// Child frame of the published transform: the terrain frame Σ_T (thesis Sec. 2.2.2).
pub const TERRAIN_FRAME_ID: &str = "gtd_terrain";

/// Decodes a received `sensor_msgs/msg/PointCloud2` payload (encapsulation header + CDR) into
/// its header and finite points. `what` names the message in errors, which also name the field.
pub fn decode_cloud(payload: &[u8], what: &str) -> Result<DecodedCloud, RosError> {
    let cloud: PointCloud2 = gtd_ros::from_cdr(payload, what)?;
    gtd_ros::decode_points(&cloud, what)
}

/// The targets of a detection as plain ROS-side data, in the input frame, as `gtd detect BAG`
/// writes them to an MCAP (`gtd_report::ros::grasp_targets`, from targets.json). Method `gtd`:
/// the target's grasp pose (its position, where the palm centre goes; approach = −pose
/// approach; orientation = the pose's frame, z along the approach out of the surface); method
/// `thesis` (no pose): at the best voxel, down the terrain normal, the terrain frame's
/// orientation.
pub fn grasp_targets(d: &Detection) -> Vec<GraspTarget> {
    let rotation = DQuat::from_mat3(&d.frame.rotation).normalize();
    let normal = d.frame.rotation * DVec3::Z;
    d.targets
        .iter()
        .map(|t| {
            let (position, approach, orientation) = match &t.pose {
                Some(p) => (
                    p.input.position,
                    -p.input.approach,
                    DQuat::from_mat3(&p.input.rotation()).normalize(),
                ),
                None => (t.best_input, -normal, rotation),
            };
            GraspTarget {
                rank: u32::try_from(t.rank).unwrap_or(u32::MAX),
                score: t.score,
                position,
                approach,
                orientation,
            }
        })
        .collect()
}

/// The graspability map of a detection as PointCloud2 points, in the input frame (the voxels
/// and values of `graspability_map.ply`).
pub fn map_points(d: &Detection) -> Vec<GraspabilityPoint> {
    d.scores
        .iter()
        .zip(&d.ground)
        .enumerate()
        .map(|(i, (s, &ground))| GraspabilityPoint {
            position: d.frame.to_input(d.grid.centre(s.index)),
            rgb: gtd_render::graspability_colour(s.graspability, ground),
            graspability: s.graspability as f32,
            ground,
            interp: d.interpolated.get(i).copied().unwrap_or(false),
        })
        .collect()
}

/// What the node publishes for one frame, all stamped with the input's header.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOutputs {
    /// `~/graspability_map`.
    pub map: PointCloud2<'static>,
    /// `~/targets`.
    pub markers: MarkerArray,
    /// `~/target_poses`.
    pub poses: PoseArray,
    /// `/tf`: input frame → `terrain_frame`.
    pub tf: TfMessage,
}

/// The output messages of detection `d` of the frame with `header`.
pub fn frame_outputs(
    header: &Header,
    d: &Detection,
    terrain_frame: &str,
    style: MarkerStyle,
) -> FrameOutputs {
    let targets = grasp_targets(d);
    FrameOutputs {
        map: gtd_ros::graspability_cloud(header.clone(), &map_points(d)),
        markers: gtd_ros::target_markers(header, &targets, style),
        poses: gtd_ros::target_poses(header, &targets),
        tf: gtd_ros::frame_transform(
            header,
            terrain_frame,
            d.frame.origin,
            DQuat::from_mat3(&d.frame.rotation),
        ),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use gtd_ros::msg::{Marker, Time};
    use proptest::prelude::*;

    fn header() -> Header {
        Header {
            stamp: Time {
                sec: 42,
                nanosec: 7,
            },
            frame_id: "lidar".into(),
        }
    }

    fn detection() -> Detection {
        let scene = gtd_scene::Scene::primitives();
        let cloud = scene.sample_surface(20_000.0, 0.0, 1).unwrap();
        let pipeline =
            gtd_pipeline::Pipeline::new(gtd_pipeline::preset("scenario4-prescan").unwrap())
                .unwrap();
        pipeline.run(&cloud).unwrap()
    }

    #[test]
    fn outputs_carry_the_detection_and_the_input_header_through_cdr() {
        let d = detection();
        assert!(!d.targets.is_empty(), "the primitive scene has targets");
        assert!(
            d.targets.iter().all(|t| t.pose.is_some()),
            "method gtd gives poses"
        );
        let out = frame_outputs(&header(), &d, TERRAIN_FRAME_ID, MarkerStyle::default());
        // Through the wire format, as a subscriber sees them.
        let map_bytes = gtd_ros::to_cdr(&out.map, "map").unwrap();
        let map: PointCloud2 = gtd_ros::from_cdr(&map_bytes, "map").unwrap();
        assert_eq!(map.header, header());
        let values = gtd_ros::float32_field(&map, "graspability", "map").unwrap();
        let expected: Vec<f32> = d.scores.iter().map(|s| s.graspability as f32).collect();
        assert_eq!(values, expected);
        let markers: MarkerArray =
            gtd_ros::from_cdr_owned(&gtd_ros::to_cdr(&out.markers, "m").unwrap(), "m").unwrap();
        assert_eq!(markers.markers.len(), 1 + 3 * d.targets.len());
        assert_eq!(markers.markers[0].action, Marker::DELETEALL);
        assert!(markers.markers.iter().all(|m| m.header == header()));
        let poses: PoseArray =
            gtd_ros::from_cdr_owned(&gtd_ros::to_cdr(&out.poses, "p").unwrap(), "p").unwrap();
        assert_eq!(poses.header, header());
        assert_eq!(poses.poses.len(), d.targets.len());
        for (p, t) in poses.poses.iter().zip(&d.targets) {
            // Method gtd: the grasp pose's position (targets.json's pose, the MCAP's).
            let expected = t
                .pose
                .as_ref()
                .map_or(t.best_input, |pose| pose.input.position);
            assert_eq!(
                DVec3::new(p.position.x, p.position.y, p.position.z),
                expected
            );
            // Method gtd: the pose's z axis is the grasp pose's approach (out of the surface).
            if let Some(pose) = &t.pose {
                let o = p.orientation;
                let q = DQuat::from_xyzw(o.x, o.y, o.z, o.w);
                assert!((q * DVec3::Z - pose.input.approach).length() < 1e-9);
            }
        }
        let tf: TfMessage =
            gtd_ros::from_cdr_owned(&gtd_ros::to_cdr(&out.tf, "tf").unwrap(), "tf").unwrap();
        assert_eq!(tf.transforms.len(), 1);
        assert_eq!(tf.transforms[0].header, header());
        assert_eq!(tf.transforms[0].child_frame_id, TERRAIN_FRAME_ID);
        let o = tf.transforms[0].transform.translation;
        assert_eq!(DVec3::new(o.x, o.y, o.z), d.frame.origin);
    }

    #[test]
    fn a_bad_point_step_is_refused_naming_the_field() {
        let pts = [DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)];
        let mut cloud = gtd_ros::graspability_cloud(
            header(),
            &pts.map(|position| GraspabilityPoint {
                position,
                rgb: [0; 3],
                graspability: 0.5,
                ground: false,
                interp: false,
            }),
        );
        cloud.point_step = 2;
        let payload = gtd_ros::to_cdr(&cloud, "in").unwrap();
        let e = decode_cloud(&payload, "/points message 3")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/points message 3") && e.contains("point_step"),
            "{e}"
        );
        // A truncated payload is an error too, never a panic.
        let e = decode_cloud(&payload[..payload.len() / 2], "/points message 4").unwrap_err();
        assert!(e.to_string().contains("/points message 4"), "{e}");
    }

    proptest! {
        /// Points published as FLOAT32 PointCloud2 come back as the same f32 values, with the
        /// header; any truncation of the payload is an error, not a panic.
        #[test]
        fn received_clouds_decode_to_their_points(
            raw in proptest::collection::vec((-100.0f32..100.0, -100.0f32..100.0, -100.0f32..100.0), 1..60),
            cut in any::<prop::sample::Index>(),
        ) {
            let pts: Vec<DVec3> = raw.iter().map(|&(x, y, z)| DVec3::new(x.into(), y.into(), z.into())).collect();
            let gp: Vec<GraspabilityPoint> = pts.iter().map(|&position| GraspabilityPoint {
                position, rgb: [1, 2, 3], graspability: 1.0, ground: true, interp: false,
            }).collect();
            let payload = gtd_ros::to_cdr(&gtd_ros::graspability_cloud(header(), &gp), "in").unwrap();
            let back = decode_cloud(&payload, "in").unwrap();
            prop_assert_eq!(back.header, header());
            prop_assert_eq!(back.points, pts);
            let n = cut.index(payload.len());
            prop_assert!(decode_cloud(&payload[..n], "in").is_err());
        }
    }
}
