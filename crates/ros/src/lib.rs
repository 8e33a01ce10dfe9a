//! ROS 2 data without a ROS installation: read `sensor_msgs/msg/PointCloud2` from rosbag2 bags
//! and write gtd's results as ROS 2 messages into an MCAP file that `ros2 bag play`, RViz
//! (through a replay) and Foxglove read.
//!
//! The thesis's detector runs on the robot's point clouds (Sec. 3.2, the real-time case of
//! Sec. 4.3): on a ROS 2 robot those arrive as PointCloud2 messages and are recorded as bags.
//! This crate is the translation layer only; it implements no equation and knows nothing of the
//! pipeline: it takes and returns plain data (points as [`glam::DVec3`], [`GraspTarget`]s,
//! [`GraspabilityPoint`]s).
//!
//! - Bags ([`Bag`]): a folder with `metadata.yaml` and MCAP or SQLite (`.db3`) storage, or a
//!   bare `.mcap` / `.db3` file; topics listed, messages visited in order with a time range.
//! - Messages ([`msg`]): the types as serde structs in wire order, encoded and decoded as plain
//!   CDR ([`to_cdr`], [`from_cdr`]), little- or big-endian; `ros2msg` schema texts of Humble
//!   and Jazzy ([`RosDistro`]).
//! - PointCloud2 ([`decode_points`]): `x y z` by name at any offset, `FLOAT32`/`FLOAT64`, either
//!   endianness, organised or not, NaNs dropped; and the graspability / curvature maps as
//!   PointCloud2 ([`graspability_cloud`], [`curvature_cloud`]).
//! - Targets as `MarkerArray` (sphere, approach arrow, rank text) and `PoseArray`, the terrain
//!   frame as `TFMessage` ([`target_markers`], [`target_poses`], [`frame_transform`]).
//! - An MCAP writer ([`McapWriter`]): zstd chunks, `ros2msg` schemas, `cdr` messages.
//!
//! Readers assume hostile input: every size is checked against the bytes present before
//! allocating ([`mcap_check`] walks an MCAP file before the `mcap` parser sees it), and errors
//! name the file, topic, message index and field (and, for a malformed MCAP, the byte offset).
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_ros::msg::{type_name, Header, PointCloud2, Time};
//! use gtd_ros::{decode_points, graspability_cloud, Bag, Flow, GraspabilityPoint, McapWriter, RosDistro, TimeRange};
//!
//! // Write a one-message bag…
//! let path = std::env::temp_dir().join(format!("gtd-ros-doc-{}.mcap", std::process::id()));
//! let header = Header { stamp: Time { sec: 5, nanosec: 0 }, frame_id: "lidar".into() };
//! let cloud = graspability_cloud(header, &[GraspabilityPoint {
//!     position: DVec3::new(1.0, 2.0, 3.0), rgb: [0, 255, 0], graspability: 1.0, ground: false, interp: false,
//! }]);
//! let mut writer = McapWriter::create(&path, RosDistro::Jazzy)?;
//! writer.write("/points", type_name::POINT_CLOUD2, 5_000_000_000, &cloud)?;
//! writer.finish()?;
//!
//! // …and read it back.
//! let bag = Bag::open(&path)?;
//! let topic = bag.pick_topic(None, type_name::POINT_CLOUD2)?.name.clone();
//! let mut clouds = Vec::new();
//! bag.for_each_message(&topic, TimeRange::default(), |m| {
//!     let msg: PointCloud2 = gtd_ros::from_cdr(m.data, "doc")?;
//!     clouds.push(decode_points(&msg, "doc")?);
//!     Ok::<_, gtd_ros::RosError>(Flow::Continue)
//! })?;
//! std::fs::remove_file(&path).ok();
//! assert_eq!(clouds[0].points, vec![DVec3::new(1.0, 2.0, 3.0)]);
//! assert_eq!(clouds[0].header.frame_id, "lidar");
//! # Ok::<(), gtd_ros::RosError>(())
//! ```
#![forbid(unsafe_code)]

mod bag;
mod bag_message;
mod cloud;
mod error;
mod markers;
pub mod mcap_check;
pub mod mcap_read;
pub mod msg;
mod sqlite;
mod writer;

pub use bag::{is_bag, Bag, Storage, MAX_METADATA_BYTES};
pub use bag_message::{BagMessage, Flow, TimeRange, TopicInfo};
pub use cloud::{
    curvature_cloud, decode_points, decode_points_within, float32_field, graspability_cloud,
    CurvaturePoint, DecodedCloud, GraspabilityPoint,
};
pub use error::RosError;
pub use markers::{
    frame_transform, target_markers, target_poses, GraspTarget, MarkerStyle, MARKER_NAMESPACE,
};
pub use msg::{from_cdr, from_cdr_owned, to_cdr, RosDistro};
pub use writer::McapWriter;

/// The name of the message at `index` of `topic` as errors print it (`/points message 3`).
pub fn message_name(topic: &str, index: u64) -> String {
    format!("{topic} message {index}")
}

/// Decodes one bag message as a PointCloud2 and its points; errors name the topic and index.
pub fn decode_point_cloud_message(m: &BagMessage<'_>) -> Result<DecodedCloud, RosError> {
    let what = message_name(m.topic, m.index);
    let cloud: msg::PointCloud2 = from_cdr(m.data, &what)?;
    decode_points(&cloud, &what)
}

/// [`decode_point_cloud_message`] with a point budget (see [`decode_points_within`]): the
/// PointCloud2's `width × height` is checked before its points are allocated.
pub fn decode_point_cloud_message_within(
    m: &BagMessage<'_>,
    max_points: u64,
) -> Result<DecodedCloud, RosError> {
    let what = message_name(m.topic, m.index);
    let cloud: msg::PointCloud2 = from_cdr(m.data, &what)?;
    decode_points_within(&cloud, &what, max_points)
}
