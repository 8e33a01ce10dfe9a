//! `gtd detect BAG`: every (N-th) PointCloud2 of a rosbag2 bag through the pipeline, results
//! into an MCAP file (graspability map, target markers and poses, terrain frame TF) and a
//! `summary.json`; `--maps` writes the usual map files of the last message.
//!
//! This module is the adapter between [`gtd_pipeline::Detection`] and the plain data types of
//! `gtd-ros`; the ROS crate knows nothing of the pipeline.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use glam::{DQuat, DVec3};
use gtd_pipeline::{Detection, Pipeline};
use gtd_ros::msg::{type_name, Header};
use gtd_ros::{
    Bag, Flow, GraspTarget, GraspabilityPoint, McapWriter, RosDistro, RosError, TimeRange,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};

use crate::detect::DetectArgs;
use crate::maps::{self, FrameChoice, MapInputs};
use crate::output::OutputSet;
use crate::CliError;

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

/// ROS 2 distribution on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum DistroArg {
    /// Humble Hawksbill.
    Humble,
    /// Jazzy Jalisco.
    #[default]
    Jazzy,
}

/// The options of `gtd detect` that apply to a bag input.
#[derive(Debug, Args, Default)]
#[command(
    next_help_heading = "ROS 2 bag input (BAG: a folder with metadata.yaml, a .mcap or a .db3)"
)]
pub struct BagArgs {
    /// PointCloud2 topic to read; omitted: the bag's only PointCloud2 topic.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// Detect every N-th message of the topic (after --start/--end).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Skip messages logged earlier than T seconds after the bag's first message.
    #[arg(long, value_name = "T")]
    pub start: Option<f64>,
    /// Skip messages logged later than T seconds after the bag's first message.
    #[arg(long, value_name = "T")]
    pub end: Option<f64>,
    /// Write the results as ROS 2 messages into this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    pub mcap_out: Option<PathBuf>,
    /// Also write the usual map files (graspability_map.ply, …) of the last message into DIR.
    #[arg(long)]
    pub maps: bool,
    /// Also publish the curvature map on /gtd/curvature_map.
    #[arg(long)]
    pub curvature_topic: bool,
    /// ROS 2 distribution whose message definitions the output schemas follow.
    #[arg(long, value_enum, default_value = "jazzy")]
    pub ros_distro: DistroArg,
}

impl BagArgs {
    /// Refuses bag options given with an input that is not a bag.
    pub fn check_unused(&self) -> Result<(), CliError> {
        let given = [
            ("--topic", self.topic.is_some()),
            ("--every", self.every != 1),
            ("--start", self.start.is_some()),
            ("--end", self.end.is_some()),
            ("--mcap-out", self.mcap_out.is_some()),
            ("--maps", self.maps),
            ("--curvature-topic", self.curvature_topic),
        ];
        match given.iter().find(|(_, set)| *set) {
            Some((flag, _)) => Err(CliError::Usage(format!(
                "{flag} needs a ROS 2 bag input (a folder with metadata.yaml, a .mcap or a .db3 file)"
            ))),
            None => Ok(()),
        }
    }
}

fn ros_err(e: RosError) -> CliError {
    CliError::Input(e.to_string())
}

impl From<RosError> for CliError {
    fn from(e: RosError) -> Self {
        ros_err(e)
    }
}

fn seconds_to_ns(name: &str, t: Option<f64>, base: u64) -> Result<Option<u64>, CliError> {
    match t {
        None => Ok(None),
        Some(s) if s.is_finite() && s >= 0.0 => Ok(Some(base.saturating_add((s * 1e9) as u64))),
        Some(s) => Err(CliError::Usage(format!(
            "--{name} {s}: expected seconds ≥ 0 after the bag's first message"
        ))),
    }
}

/// The targets of a detection as plain ROS-side data, in the input frame: the approach is
/// down the terrain normal, the pose orientation the terrain frame's.
pub fn grasp_targets(d: &Detection) -> Vec<GraspTarget> {
    let rotation = DQuat::from_mat3(&d.frame.rotation);
    let normal = d.frame.rotation * DVec3::Z;
    d.targets
        .iter()
        .map(|t| GraspTarget {
            rank: u32::try_from(t.rank).unwrap_or(u32::MAX),
            score: t.score,
            position: t.best_input,
            approach: -normal,
            orientation: rotation,
        })
        .collect()
}

/// The graspability map of a detection as PointCloud2 points, in the input frame (the
/// voxels and values of `graspability_map.ply`).
pub fn map_points(d: &Detection) -> Vec<GraspabilityPoint> {
    d.scores
        .iter()
        .zip(&d.ground)
        .map(|(s, &ground)| GraspabilityPoint {
            position: d.frame.to_input(d.grid.centre(s.index)),
            rgb: gtd_render::graspability_colour(s.graspability, ground),
            graspability: s.graspability as f32,
            ground,
        })
        .collect()
}

/// The curvature map of a detection as PointCloud2 points (the rows of `curvature_map.ply`).
pub fn curvature_points(d: &Detection) -> Vec<gtd_ros::CurvaturePoint> {
    let Some(table) = maps::curvature_table(d, FrameChoice::Input) else {
        return Vec::new();
    };
    let col = |name: &str| {
        table
            .columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.to_f64_vec())
            .unwrap_or_default()
    };
    let (x, y, z, r, g, b, k1, k2) = (
        col("x"),
        col("y"),
        col("z"),
        col("red"),
        col("green"),
        col("blue"),
        col("k1"),
        col("k2"),
    );
    (0..x.len().min(k2.len()))
        .map(|i| gtd_ros::CurvaturePoint {
            position: DVec3::new(x[i], y[i], z[i]),
            rgb: [r[i] as u8, g[i] as u8, b[i] as u8],
            k1: k1[i] as f32,
            k2: k2[i] as f32,
        })
        .collect()
}

/// Writes the messages of one detection into the MCAP: map, markers, poses, TF (and the
/// curvature map if `curvature`), all with `header` at log time `log_time`.
pub fn write_messages<W: std::io::Write + std::io::Seek>(
    w: &mut McapWriter<W>,
    header: &Header,
    log_time: u64,
    d: &Detection,
    curvature: bool,
) -> Result<(), RosError> {
    w.write(
        MAP_TOPIC,
        type_name::POINT_CLOUD2,
        log_time,
        &gtd_ros::graspability_cloud(header.clone(), &map_points(d)),
    )?;
    let targets = grasp_targets(d);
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
    w.write(
        TF_TOPIC,
        type_name::TF_MESSAGE,
        log_time,
        &gtd_ros::frame_transform(
            header,
            TERRAIN_FRAME_ID,
            d.frame.origin,
            DQuat::from_mat3(&d.frame.rotation),
        ),
    )?;
    if curvature {
        w.write(
            CURVATURE_TOPIC,
            type_name::POINT_CLOUD2,
            log_time,
            &gtd_ros::curvature_cloud(header.clone(), &curvature_points(d)),
        )?;
    }
    Ok(())
}

fn summary_entry(
    index: u64,
    log_time: u64,
    header: &Header,
    cloud: &gtd_ros::DecodedCloud,
    d: &Detection,
    threshold: f64,
) -> Value {
    let mut times = serde_json::Map::new();
    for t in &d.timings {
        times.insert(t.stage.into(), json!(t.ms));
    }
    json!({
        "index": index,
        "log_time_ns": log_time,
        "stamp": {"sec": header.stamp.sec, "nanosec": header.stamp.nanosec},
        "stamp_s": header.stamp.as_secs_f64(),
        "frame_id": header.frame_id,
        "points": cloud.points.len(),
        "non_finite_dropped": cloud.dropped_non_finite,
        "pivots": d.scores.len(),
        "graspable": d.graspable_count(threshold),
        "targets": d.targets.len(),
        "times_ms": Value::Object(times),
        "total_ms": d.total_ms(),
    })
}

/// The map files of one detection (the lead may re-point this at a report crate).
fn map_files(
    pipeline: &Pipeline,
    d: &Detection,
    label: &str,
    frame_id: &str,
    a: &DetectArgs,
    reader_dropped: usize,
    read_ms: f64,
) -> Result<OutputSet, CliError> {
    maps::build_outputs(&MapInputs {
        input_label: label,
        input_frame_id: Some(frame_id),
        pipeline,
        detection: d,
        frame: a.frame,
        export_voxels: a.export_voxels,
        reader_dropped_non_finite: reader_dropped,
        read_ms,
    })
}

/// Runs `gtd detect` on the bag at `path`.
pub fn run(a: &DetectArgs, path: &Path) -> Result<(), CliError> {
    let b = &a.bag;
    let pipeline = crate::detect::build_pipeline(a)?;
    let threshold = pipeline.config().matching.graspability_threshold;
    let bag = Bag::open(path)?;
    let topic = bag
        .pick_topic(b.topic.as_deref(), type_name::POINT_CLOUD2)?
        .clone();
    let base = bag.start_ns().unwrap_or(0);
    let range = TimeRange {
        start_ns: seconds_to_ns("start", b.start, base)?,
        end_ns: seconds_to_ns("end", b.end, base)?,
    };
    let distro = match b.ros_distro {
        DistroArg::Humble => RosDistro::Humble,
        DistroArg::Jazzy => RosDistro::Jazzy,
    };
    let mut writer = match &b.mcap_out {
        Some(out) => {
            for (file, _) in bag.files() {
                if crate::output::same_file(out, file) {
                    return Err(CliError::Usage(format!(
                        "--mcap-out {} would overwrite the input bag file",
                        out.display()
                    )));
                }
            }
            Some(McapWriter::create(out, distro)?)
        }
        None => None,
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(topic.message_count);
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:30} {pos}/{len} messages of {msg} ({elapsed}, eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar.set_message(topic.name.clone());
        bar
    };

    let mut entries = Vec::new();
    let mut last: Option<(Detection, gtd_ros::DecodedCloud, f64)> = None;
    let mut selected = 0u64;
    let mut read_start = Instant::now();
    bag.for_each_message(&topic.name, range, |m| {
        bar.set_position(m.index + 1);
        let k = selected;
        selected += 1;
        if k % b.every != 0 {
            read_start = Instant::now();
            return Ok(Flow::Continue);
        }
        let cloud = gtd_ros::decode_point_cloud_message(&m)?;
        let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
        let what = gtd_ros::message_name(m.topic, m.index);
        let d = pipeline
            .run(&cloud.points)
            .map_err(|e| CliError::Input(format!("{}: {what}: {e}", path.display())))?;
        if let Some(w) = writer.as_mut() {
            write_messages(w, &cloud.header, m.log_time_ns, &d, b.curvature_topic)?;
        }
        entries.push(summary_entry(
            m.index,
            m.log_time_ns,
            &cloud.header,
            &cloud,
            &d,
            threshold,
        ));
        last = Some((d, cloud, read_ms));
        read_start = Instant::now();
        Ok::<_, CliError>(Flow::Continue)
    })?;
    bar.finish_and_clear();
    if entries.is_empty() {
        return Err(CliError::Input(format!(
            "{}: no message of {} in the selected range",
            path.display(),
            topic.name
        )));
    }
    if let Some(w) = writer {
        w.finish()?;
    }
    let summary = json!({
        "tool": "gtd",
        "version": env!("CARGO_PKG_VERSION"),
        "input": path.display().to_string(),
        "topic": topic.name,
        "every": b.every,
        "threshold": threshold,
        "messages": entries,
    });
    let mut out = OutputSet::default();
    let label = format!("{} {}", path.display(), topic.name);
    if let (true, Some((d, cloud, read_ms))) = (b.maps, &last) {
        out = map_files(
            &pipeline,
            d,
            &label,
            &cloud.header.frame_id,
            a,
            cloud.dropped_non_finite,
            *read_ms,
        )?;
    }
    let mut text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    text.push('\n');
    out.add("summary.json", text.into_bytes());
    let inputs: Vec<&Path> = bag.files().iter().map(|(f, _)| f.as_path()).collect();
    out.check_not_inputs(&a.output, &inputs)?;
    let written = out.commit(&a.output)?;
    if !a.quiet {
        println!(
            "{}: {} of {} messages of {} detected",
            path.display(),
            summary["messages"].as_array().map_or(0, Vec::len),
            topic.message_count,
            topic.name
        );
        if let Some((d, _, _)) = &last {
            println!(
                "last message: {} pivots, {} graspable (G_P >= {threshold}), {} targets",
                d.scores.len(),
                d.graspable_count(threshold),
                d.targets.len()
            );
        }
        if let Some(out) = &b.mcap_out {
            println!("wrote {}", out.display());
        }
        for w in written {
            println!("wrote {}", w.display());
        }
    }
    Ok(())
}
