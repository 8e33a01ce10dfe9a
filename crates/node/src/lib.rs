//! A live ROS 2 node without a ROS installation: `sensor_msgs/msg/PointCloud2` in over
//! DDS/RTPS, the Graspability Map, the ranked grasp targets and the terrain frame out, as the
//! public reference node does on the robot (the real-time case of the thesis, Sec. 4.3: the
//! detector runs on every merged cloud while the robot climbs).
//!
//! ROS 2 speaks DDS on the wire, so a pure-Rust participant ([`rustdds`]) interoperates with
//! ROS 2 nodes on any RMW that speaks RTPS (Cyclone DDS, Fast DDS) on the same domain:
//!
//! - names as `rmw` maps them ([`names`]): topic `/points` is the DDS topic `rt/points`, type
//!   `sensor_msgs/msg/PointCloud2` the DDS type `sensor_msgs::msg::dds_::PointCloud2_`, `~/x`
//!   is `/<namespace>/<node>/x`; the domain from `ROS_DOMAIN_ID` ([`domain_id_from_env`]);
//! - input with the sensor-data QoS (best effort, keep last 5) or reliable on request;
//! - outputs `~/graspability_map` (PointCloud2), `~/targets` (MarkerArray), `~/target_poses`
//!   (PoseArray), `/tf` (input frame → `gtd_terrain`), all with the input's stamp and
//!   frame_id, built by `gtd-ros` ([`mapping`]);
//! - newest frame wins ([`Slot`]): the DDS thread decodes and hands the frame to the detection
//!   worker through a one-item slot, so a slow detector drops stale frames instead of queueing
//!   them; drops, malformed messages and per-frame latency are counted ([`Stats`]) and published
//!   once a second as `diagnostic_msgs/msg/DiagnosticArray` on `/diagnostics`;
//! - the node announced on `ros_discovery_info` with its readers and writers ([`graph`]), so
//!   `ros2 node list` and `ros2 node info` show it;
//! - every detection config key a ROS 2 parameter ([`params`]): `list_parameters`,
//!   `get_parameters`, `get_parameter_types`, `describe_parameters`, `set_parameters` and
//!   `set_parameters_atomically` (validated as a config file, applied from the next frame),
//!   changes on `/parameter_events`;
//! - a malformed message is reported with the field at fault ([`Event::Malformed`]) and
//!   skipped; [`Node::run`] returns when its stop flag is set (the CLI sets it on SIGINT and
//!   SIGTERM), after the worker finished its frame.
//!
//! Payloads cross the DDS layer as raw CDR ([`raw`]); `gtd-ros` decodes them with its
//! hostile-input checks. `gtd node` (feature `ros2` of `gtd-cli`) is the command line; the
//! interoperability test against Eclipse Cyclone DDS is `cargo xtask ros2`.
//!
//! ```rust
//! use gtd_node::{names, Slot, Take};
//! use std::time::Duration;
//!
//! let full = names::expand_topic("~/targets", "gtd", "/robot")?;
//! assert_eq!(full, "/robot/gtd/targets");
//! assert_eq!(names::dds_topic(&full), "rt/robot/gtd/targets");
//! assert_eq!(
//!     names::dds_type_name("sensor_msgs/msg/PointCloud2")?,
//!     "sensor_msgs::msg::dds_::PointCloud2_"
//! );
//!
//! // Newest frame wins: the second put replaces (drops) the first.
//! let slot = Slot::new();
//! assert_eq!(slot.put("frame 1"), None);
//! assert_eq!(slot.put("frame 2"), Some("frame 1"));
//! assert_eq!(slot.take(Duration::ZERO), Take::Item("frame 2"));
//! # Ok::<(), gtd_node::NodeError>(())
//! ```
//!
//! Running a node (it joins the DDS domain, so not run as a doc test):
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use gtd_node::{Event, Node, NodeOptions};
//!
//! let pipeline = gtd_pipeline::Pipeline::new(gtd_pipeline::preset("scenario4-prescan")?)?;
//! let options = NodeOptions {
//!     domain_id: gtd_node::domain_id_from_env(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?,
//!     ..NodeOptions::default()
//! };
//! let stop = AtomicBool::new(false); // set it from a signal handler
//! let stats = Node::new(options)?.run(pipeline, &stop, |e| {
//!     if let Event::Frame { latency_ms, .. } = e {
//!         eprintln!("frame done in {latency_ms:.1} ms");
//!     }
//! })?;
//! println!("{} frames, {} dropped", stats.processed, stats.dropped);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

pub mod diagnostics;
mod error;
pub mod graph;
pub mod mapping;
pub mod names;
mod node;
pub mod params;
pub mod raw;
mod slot;

pub use diagnostics::{DiagnosticArray, Stats};
pub use error::NodeError;
pub use gtd_ros::msg::Header;
pub use node::{domain_id_from_env, Event, Node, NodeOptions, Topics, MAX_DOMAIN_ID};
pub use slot::{Slot, Take};
