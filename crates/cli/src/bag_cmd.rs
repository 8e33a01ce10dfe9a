//! `gtd detect BAG`: every (N-th) PointCloud2 of a rosbag2 bag through the pipeline, results
//! into an MCAP file (graspability map, target markers and poses, terrain frame TF) and a
//! `summary.json`; `--maps` writes the usual map files of the last message.
//!
//! Each message's [`gtd_pipeline::Detection`] becomes a gtd-report [`MapData`] (the rows the
//! map files are written from), which [`gtd_report::ros`] turns into the messages; the ROS
//! crate knows nothing of the pipeline.
//!
//! Outputs: `summary.json` and the `--maps` files are one [`gtd_report::OutputSet`] committed
//! all-or-nothing into `DIR` by [`OutputDir`] (locked before the first message is read). The
//! MCAP is not held in memory (a long bag's results can exceed it): it streams into a hidden
//! temporary file beside `OUT.mcap` (`.OUT.mcap.gtd-tmp-PID`, the temporary naming of
//! gtd-report, so a lock of that folder removes one a killed run left), is synced when the last
//! message is written, and is renamed into place right after `DIR`'s commit succeeded. A
//! failed run leaves neither a partial MCAP nor new files in `DIR`.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::detect_args::DistroArg;
use gtd_pipeline::Pipeline;
use gtd_report::ros::write_messages;
use gtd_report::{CommitMode, MapData, OutputDir, OutputSet, RunInfo};
use gtd_ros::msg::type_name;
use gtd_ros::{Bag, Flow, McapWriter, RosDistro, RosError, TimeRange};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};

use crate::detect_args::DetectArgs;
use crate::CliError;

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

fn summary_entry(
    index: u64,
    log_time: u64,
    cloud: &gtd_ros::DecodedCloud,
    data: &MapData,
) -> Value {
    let header = &cloud.header;
    let r = &data.report;
    json!({
        "index": index,
        "log_time_ns": log_time,
        "stamp": {"sec": header.stamp.sec, "nanosec": header.stamp.nanosec},
        "stamp_s": header.stamp.as_secs_f64(),
        "frame_id": header.frame_id,
        "points": cloud.points.len(),
        "non_finite_dropped": cloud.dropped_non_finite,
        "pivots": r.pivots,
        "graspable": r.graspable,
        "targets": r.curvature.targets,
        "warnings": r.warnings,
        "times_ms": r.times_ms,
        "total_ms": r.times_ms.get("total_stages").copied().unwrap_or(0.0),
    })
}

/// The MCAP being written: a hidden temporary file beside the target, removed on drop unless
/// [`StagedFile::commit`] moved it into place.
struct StagedFile {
    temp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl StagedFile {
    fn create(target: &Path) -> Result<(StagedFile, File), CliError> {
        let name = target
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| {
                CliError::Usage(format!("--mcap-out {}: not a file name", target.display()))
            })?;
        let temp = target.with_file_name(format!(".{name}.gtd-tmp-{}", std::process::id()));
        let file = File::create(&temp).map_err(|e| CliError::file(target, e))?;
        Ok((
            StagedFile {
                temp,
                target: target.to_path_buf(),
                committed: false,
            },
            file,
        ))
    }

    fn commit(mut self) -> Result<(), CliError> {
        std::fs::rename(&self.temp, &self.target)
            .map_err(|e| CliError::file(&self.target, format!("cannot move into place: {e}")))?;
        self.committed = true;
        if let Some(dir) = self.target.parent().filter(|p| !p.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Refuses an `--mcap-out` that is an input or one of the files `DIR` gets.
fn check_mcap_out(out: &Path, dir: &Path, inputs: &[&Path]) -> Result<(), CliError> {
    for input in inputs {
        if gtd_report::output::same_file(out, input) {
            return Err(CliError::Usage(format!(
                "--mcap-out {} would overwrite the input {}",
                out.display(),
                input.display()
            )));
        }
    }
    for name in gtd_report::output::KNOWN_OUTPUTS {
        if gtd_report::output::same_file(out, &dir.join(name)) {
            return Err(CliError::Usage(format!(
                "--mcap-out {} is one of the files -o {} gets",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// Runs `gtd detect` on the bag at `path`.
pub fn run(a: &DetectArgs, path: &Path) -> Result<(), CliError> {
    let b = &a.bag;
    if a.rig.is_some() || a.depth.is_some() {
        return Err(CliError::Usage(
            "give either a BAG or --rig with --depth, not both".into(),
        ));
    }
    if (a.png || a.html || a.export_voxels) && !b.maps {
        return Err(CliError::Usage(
            "--png, --html and --export-voxels belong to the map files of a bag's last message: add --maps".into(),
        ));
    }
    let (pipeline, sources): (Pipeline, _) = crate::detect_args::build_pipeline(a)?;
    let threshold = pipeline.config().matching.graspability_threshold;
    let voxel_size = pipeline.config().grid.voxel_size;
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
    // The bag's files and the config / mask files are the inputs no output may overwrite.
    let mut inputs: Vec<PathBuf> = bag.files().iter().map(|(f, _)| f.clone()).collect();
    inputs.extend(
        crate::detect_args::input_files(a)
            .into_iter()
            .filter(|p| p.as_path() != path),
    );
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    gtd_report::output::check_not_inputs(
        &a.output,
        gtd_report::output::KNOWN_OUTPUTS,
        &input_refs,
    )?;
    if let Some(out) = &b.mcap_out {
        check_mcap_out(out, &a.output, &input_refs)?;
    }
    // Refuse a concurrent run into the same folder before doing any work.
    let out_dir = OutputDir::lock(&a.output)?;
    let (staged, mut writer) = match &b.mcap_out {
        Some(out) => {
            let (staged, file) = StagedFile::create(out)?;
            let label = out.display().to_string();
            let writer = McapWriter::new(BufWriter::new(file), distro, &label)?;
            (Some(staged), Some(writer))
        }
        None => (None, None),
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

    let label = format!("{} {}", path.display(), topic.name);
    let max_points = u64::try_from(a.max_points).unwrap_or(u64::MAX);
    let mut entries = Vec::new();
    let mut last: Option<MapData> = None;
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
        let what = gtd_ros::message_name(m.topic, m.index);
        let cloud =
            gtd_ros::decode_point_cloud_message_within(&m, max_points).map_err(|e| match e {
                RosError::OverBudget { .. } => CliError::Input(format!(
                    "{}: {e} (--max-points; raise it if the machine has the memory)",
                    path.display()
                )),
                e => ros_err(e),
            })?;
        gtd_report::check_f32_precision(&cloud.points, cloud.f32_coordinates, voxel_size)
            .map_err(|e| CliError::Input(format!("{}: {what}: {e}", path.display())))?;
        let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
        let d = pipeline
            .run(&cloud.points)
            .map_err(|e| CliError::Input(format!("{}: {what}: {e}", path.display())))?;
        let mut warnings = Vec::new();
        if let Some(w) = gtd_report::frame_warning(&d) {
            if !a.quiet {
                bar.suspend(|| eprintln!("warning: {what}: {w}"));
            }
            warnings.push(w);
        }
        let info = RunInfo {
            input_label: format!("{label} message {}", m.index),
            input_frame_id: Some(cloud.header.frame_id.clone()),
            reader_dropped_non_finite: cloud.dropped_non_finite,
            read_ms,
            frame: a.frame,
            warnings,
            config_sources: sources.clone(),
            tiling: None,
        };
        let data = MapData::new(&pipeline, &d, &info, b.maps && a.export_voxels);
        if let Some(w) = writer.as_mut() {
            write_messages(w, &cloud.header, m.log_time_ns, &data, b.curvature_topic)?;
        }
        entries.push(summary_entry(m.index, m.log_time_ns, &cloud, &data));
        last = Some(data);
        read_start = Instant::now();
        Ok::<_, CliError>(Flow::Continue)
    })?;
    bar.finish_and_clear();
    let Some(last) = last else {
        return Err(CliError::Input(format!(
            "{}: no message of {} in the selected range",
            path.display(),
            topic.name
        )));
    };
    if let Some(w) = writer {
        let file = w
            .finish()?
            .into_inner()
            .map_err(|e| CliError::Input(format!("{}: {}", label, e.error())))?;
        if let Some(s) = &staged {
            file.sync_all().map_err(|e| CliError::file(&s.target, e))?;
        }
    }
    let messages = entries.len();
    let summary = json!({
        "tool": "gtd",
        "version": env!("CARGO_PKG_VERSION"),
        "input": path.display().to_string(),
        "topic": topic.name,
        "every": b.every,
        "threshold": threshold,
        "mcap_out": b.mcap_out.as_ref().map(|p| p.display().to_string()),
        "messages": entries,
    });
    let mut set = OutputSet::default();
    if b.maps {
        set = last.outputs()?;
        set.extend(gtd_report::pictures::pictures(
            &last,
            a.png.then_some(a.png_size),
            a.html,
        )?);
    }
    let mut text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    text.push('\n');
    set.add("summary.json", text.into_bytes());
    let written = out_dir.commit(&set, CommitMode::Replace, &input_refs)?;
    if let Some(s) = staged {
        s.commit()?;
    }
    if !a.quiet {
        println!(
            "{}: {messages} of {} messages of {} detected",
            path.display(),
            topic.message_count,
            topic.name
        );
        let r = &last.report;
        println!(
            "last message: {}, {} graspable (G_P >= {threshold}), {}",
            crate::counted(r.pivots, "pivot"),
            r.graspable,
            crate::counted(r.curvature.targets, "target")
        );
        if let Some(out) = &b.mcap_out {
            println!("wrote {}", out.display());
        }
        for w in written {
            println!("wrote {}", w.display());
        }
    }
    Ok(())
}
