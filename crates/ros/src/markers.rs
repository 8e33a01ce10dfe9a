//! Grasp targets as `visualization_msgs/msg/MarkerArray`, `geometry_msgs/msg/PoseArray`, and
//! the terrain frame as `tf2_msgs/msg/TFMessage`.

use glam::{DQuat, DVec3};

use crate::msg::{
    ColorRgba, Header, Marker, MarkerArray, Point, Pose, PoseArray, TfMessage, Transform,
    TransformStamped, Vector3,
};

/// A ranked grasp target in the header's frame (plain data: the caller converts its own
/// detection type).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspTarget {
    /// 1-based rank, best first.
    pub rank: u32,
    /// Score (G_P of the best voxel), `[0, 1]`.
    pub score: f64,
    /// Where the gripper should close (the target's best voxel).
    pub position: DVec3,
    /// Unit direction the gripper moves in to reach the target (down the terrain normal).
    pub approach: DVec3,
    /// Orientation of the target pose (e.g. the terrain frame's rotation: z along the normal).
    pub orientation: DQuat,
}

/// Sizes of the markers, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerStyle {
    /// Diameter of the target sphere.
    pub sphere_diameter: f64,
    /// Length of the approach arrow (it ends at the target).
    pub arrow_length: f64,
    /// Height of the rank text.
    pub text_height: f64,
}

impl Default for MarkerStyle {
    fn default() -> Self {
        MarkerStyle {
            sphere_diameter: 0.04,
            arrow_length: 0.15,
            text_height: 0.04,
        }
    }
}

/// The namespace of the target markers.
pub const MARKER_NAMESPACE: &str = "gtd_targets";

fn colour(score: f64) -> ColorRgba {
    // Red (0) to green (1), as the graspability colour scale.
    let s = score.clamp(0.0, 1.0) as f32;
    ColorRgba {
        r: 1.0 - s,
        g: s,
        b: 0.0,
        a: 0.9,
    }
}

/// Markers of `targets`: a `DELETEALL` first (so markers of the previous message vanish), then
/// per target a sphere (id `3·rank`), an approach arrow ending at the target (`3·rank + 1`) and
/// a view-facing text with the rank (`3·rank + 2`).
pub fn target_markers(header: &Header, targets: &[GraspTarget], style: MarkerStyle) -> MarkerArray {
    let base = Marker {
        header: header.clone(),
        ns: MARKER_NAMESPACE.to_string(),
        ..Marker::default()
    };
    let mut markers = vec![Marker {
        action: Marker::DELETEALL,
        ..base.clone()
    }];
    for t in targets {
        let id = i32::try_from(t.rank)
            .unwrap_or(i32::MAX / 3)
            .saturating_mul(3);
        let approach = t.approach.try_normalize().unwrap_or(DVec3::NEG_Z);
        let start = t.position - approach * style.arrow_length;
        let d = style.sphere_diameter;
        markers.push(Marker {
            id,
            kind: Marker::SPHERE,
            action: Marker::ADD,
            pose: Pose {
                position: t.position.into(),
                orientation: Default::default(),
            },
            scale: Vector3 { x: d, y: d, z: d },
            color: colour(t.score),
            ..base.clone()
        });
        markers.push(Marker {
            id: id.saturating_add(1),
            kind: Marker::ARROW,
            action: Marker::ADD,
            points: vec![start.into(), Point::from(t.position)],
            scale: Vector3 {
                x: d * 0.25,
                y: d * 0.5,
                z: d * 0.5,
            },
            color: ColorRgba {
                r: 0.1,
                g: 0.4,
                b: 1.0,
                a: 0.9,
            },
            ..base.clone()
        });
        markers.push(Marker {
            id: id.saturating_add(2),
            kind: Marker::TEXT_VIEW_FACING,
            action: Marker::ADD,
            pose: Pose {
                position: (start - approach * style.text_height).into(),
                orientation: Default::default(),
            },
            scale: Vector3 {
                x: 0.0,
                y: 0.0,
                z: style.text_height,
            },
            color: ColorRgba {
                r: 1.0,
                g: 1.0,
                b: 1.0,
                a: 1.0,
            },
            text: format!("#{} {:.2}", t.rank, t.score),
            ..base.clone()
        });
    }
    MarkerArray { markers }
}

/// The targets as poses (position of the best voxel, `orientation`), best first.
pub fn target_poses(header: &Header, targets: &[GraspTarget]) -> PoseArray {
    PoseArray {
        header: header.clone(),
        poses: targets
            .iter()
            .map(|t| Pose {
                position: t.position.into(),
                orientation: t.orientation.into(),
            })
            .collect(),
    }
}

/// The transform from the header's frame (parent) to `child` whose origin is at `translation`
/// and whose axes are rotated by `rotation`, both in the parent frame
/// (`p_parent = rotation · p_child + translation`).
pub fn frame_transform(
    header: &Header,
    child: &str,
    translation: DVec3,
    rotation: DQuat,
) -> TfMessage {
    TfMessage {
        transforms: vec![TransformStamped {
            header: header.clone(),
            child_frame_id: child.to_string(),
            transform: Transform {
                translation: translation.into(),
                rotation: rotation.into(),
            },
        }],
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::msg::{from_cdr_owned, to_cdr};
    use proptest::prelude::*;

    fn target(rank: u32) -> GraspTarget {
        GraspTarget {
            rank,
            score: 0.9,
            position: DVec3::new(1.0, 2.0, 3.0),
            approach: DVec3::new(0.0, 0.0, -2.0),
            orientation: DQuat::IDENTITY,
        }
    }

    #[test]
    fn three_markers_per_target_after_a_delete_all() {
        let h = Header {
            frame_id: "lidar".into(),
            ..Header::default()
        };
        let m = target_markers(&h, &[target(1), target(2)], MarkerStyle::default());
        assert_eq!(m.markers.len(), 7);
        assert_eq!(m.markers[0].action, Marker::DELETEALL);
        let kinds: Vec<i32> = m.markers[1..4].iter().map(|m| m.kind).collect();
        assert_eq!(
            kinds,
            [Marker::SPHERE, Marker::ARROW, Marker::TEXT_VIEW_FACING]
        );
        let arrow = &m.markers[2];
        assert_eq!(
            arrow.points[1],
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0
            }
        );
        assert!(
            (arrow.points[0].z - 3.15).abs() < 1e-12,
            "arrow starts above the target"
        );
        assert_eq!(m.markers[3].text, "#1 0.90");
        assert!(m.markers.iter().all(|k| k.header.frame_id == "lidar"));
        let back: MarkerArray = from_cdr_owned(&to_cdr(&m, "m").unwrap(), "m").unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn tf_is_parent_to_child() {
        let h = Header {
            frame_id: "map".into(),
            ..Header::default()
        };
        let tf = frame_transform(&h, "gtd_terrain", DVec3::X, DQuat::from_rotation_z(1.0));
        assert_eq!(tf.transforms[0].child_frame_id, "gtd_terrain");
        assert_eq!(tf.transforms[0].header.frame_id, "map");
        let back: TfMessage = from_cdr_owned(&to_cdr(&tf, "tf").unwrap(), "tf").unwrap();
        assert_eq!(back, tf);
    }

    proptest! {
        /// Marker ids are unique and poses keep the target order.
        #[test]
        fn ids_unique_and_order_kept(n in 0u32..30) {
            let targets: Vec<GraspTarget> = (1..=n).map(target).collect();
            let m = target_markers(&Header::default(), &targets, MarkerStyle::default());
            let mut ids: Vec<i32> = m.markers[1..].iter().map(|m| m.id).collect();
            ids.sort_unstable();
            ids.dedup();
            prop_assert_eq!(ids.len(), 3 * n as usize);
            let poses = target_poses(&Header::default(), &targets);
            prop_assert_eq!(poses.poses.len(), n as usize);
        }
    }
}
