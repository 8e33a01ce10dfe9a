//! The results of a run as ROS 2 messages (feature `ros`): the adapter between [`MapData`] and
//! the plain data types of gtd-ros, which knows nothing of the pipeline. The MCAP written by
//! `gtd detect BAG --mcap-out` is one more sink of the same rows as the map files: the map
//! PointCloud2 holds the rows of `graspability_map.ply`, the markers and poses the targets of
//! `targets.json` (method `gtd`: their grasp pose), the TF the terrain frame of `report.json`.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_report::{ros, MapData, RunInfo};
//! use gtd_ros::msg::{type_name, Header};
//!
//! let mut cloud = Vec::new();
//! for i in 0..80 {
//!     for j in 0..80 {
//!         let (x, y) = (i as f64 * 0.005 - 0.2, j as f64 * 0.005 - 0.2);
//!         cloud.push(DVec3::new(x, y, 0.05 * (-(x * x + y * y) / 0.005).exp()));
//!     }
//! }
//! let pipeline = gtd_pipeline::Pipeline::new(gtd_pipeline::Config::default())?;
//! let data = MapData::new(&pipeline, &pipeline.run(&cloud)?, &RunInfo::default(), false);
//! let mut w = gtd_ros::McapWriter::new(
//!     std::io::Cursor::new(Vec::new()), gtd_ros::RosDistro::Jazzy, "doc")?;
//! ros::write_messages(&mut w, &Header::default(), 0, &data, true)?;
//! let bytes = w.finish()?.into_inner();
//! let (topics, _) = gtd_ros::mcap_read::topics_of(std::path::Path::new("doc"), &bytes)?;
//! assert_eq!(topics.len(), 5);
//! assert_eq!(ros::map_points(&data).len(), data.voxels.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use glam::{DMat3, DQuat, DVec3};
use gtd_ros::msg::{type_name, Header};
use gtd_ros::{GraspTarget, GraspabilityPoint, McapWriter, RosError};

use crate::MapData;

/// Topic of the graspability map in the output MCAP.
pub const MAP_TOPIC: &str = "/gtd/graspability_map";
/// Topic of the target markers.
pub const MARKERS_TOPIC: &str = "/gtd/targets";
/// Topic of the target poses.
pub const POSES_TOPIC: &str = "/gtd/target_poses";
/// Topic of the curvature map (with `--curvature-topic`).
pub const CURVATURE_TOPIC: &str = "/gtd/curvature_map";
/// Topic of the terrain frame transform.
pub const TF_TOPIC: &str = "/tf";
/// Child frame of the terrain frame transform.
pub const TERRAIN_FRAME_ID: &str = "gtd_terrain";

/// The targets of a run as plain ROS-side data, in the input frame. With method `gtd`'s pose:
/// at the pose position (where the palm centre goes), approaching along −`approach` (the pose's
/// approach points out of the surface), oriented as the pose frame (x_axis, y_axis, approach).
/// Without a pose (method `thesis`): at the best voxel, down the terrain normal, oriented as
/// the terrain frame.
pub fn grasp_targets(data: &MapData) -> Vec<GraspTarget> {
    let frame = data.report.terrain_frame.rotation();
    data.targets
        .iter()
        .map(|t| {
            let rank = u32::try_from(t.rank).unwrap_or(u32::MAX);
            match &t.pose {
                Some(p) => {
                    let f = &p.input;
                    let (x, y, a) = (
                        DVec3::from(f.x_axis),
                        DVec3::from(f.y_axis),
                        DVec3::from(f.approach),
                    );
                    GraspTarget {
                        rank,
                        score: t.score,
                        position: f.position.into(),
                        approach: -a,
                        orientation: DQuat::from_mat3(&DMat3::from_cols(x, y, a)).normalize(),
                    }
                }
                None => GraspTarget {
                    rank,
                    score: t.score,
                    position: t.input.best.into(),
                    approach: -(frame * DVec3::Z),
                    orientation: DQuat::from_mat3(&frame).normalize(),
                },
            }
        })
        .collect()
}

/// The graspability map of a run as PointCloud2 points, in the input frame: the rows of
/// `graspability_map.ply` (voxel centre, colour, G_P, ground, interp).
pub fn map_points(data: &MapData) -> Vec<GraspabilityPoint> {
    data.voxels
        .iter()
        .map(|r| GraspabilityPoint {
            position: r.input,
            rgb: gtd_render::graspability_colour(r.graspability, r.ground),
            graspability: r.graspability as f32,
            ground: r.ground,
            interp: r.interp,
        })
        .collect()
}

/// The curvature map of a run as PointCloud2 points, in the input frame (the rows of
/// `curvature_map.ply`); empty when the curvature stage did not run.
pub fn curvature_points(data: &MapData) -> Vec<gtd_ros::CurvaturePoint> {
    data.surface
        .iter()
        .map(|r| gtd_ros::CurvaturePoint {
            position: r.input,
            rgb: r.kind.colour(),
            k1: r.k1 as f32,
            k2: r.k2 as f32,
        })
        .collect()
}

/// Writes the messages of one run into the MCAP: map, markers, poses, TF (and the curvature
/// map if `curvature`), all with `header` at log time `log_time`.
pub fn write_messages<W: std::io::Write + std::io::Seek>(
    w: &mut McapWriter<W>,
    header: &Header,
    log_time: u64,
    data: &MapData,
    curvature: bool,
) -> Result<(), RosError> {
    w.write(
        MAP_TOPIC,
        type_name::POINT_CLOUD2,
        log_time,
        &gtd_ros::graspability_cloud(header.clone(), &map_points(data)),
    )?;
    let targets = grasp_targets(data);
    w.write(
        MARKERS_TOPIC,
        type_name::MARKER_ARRAY,
        log_time,
        &gtd_ros::target_markers(header, &targets, gtd_ros::MarkerStyle::default()),
    )?;
    w.write(
        POSES_TOPIC,
        type_name::POSE_ARRAY,
        log_time,
        &gtd_ros::target_poses(header, &targets),
    )?;
    let frame = &data.report.terrain_frame;
    w.write(
        TF_TOPIC,
        type_name::TF_MESSAGE,
        log_time,
        &gtd_ros::frame_transform(
            header,
            TERRAIN_FRAME_ID,
            DVec3::from_array(frame.origin),
            DQuat::from_mat3(&frame.rotation()).normalize(),
        ),
    )?;
    if curvature {
        w.write(
            CURVATURE_TOPIC,
            type_name::POINT_CLOUD2,
            log_time,
            &gtd_ros::curvature_cloud(header.clone(), &curvature_points(data)),
        )?;
    }
    Ok(())
}
