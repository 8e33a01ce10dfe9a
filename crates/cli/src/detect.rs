//! `gtd detect`: read a cloud (or a rig's depth images), run the pipeline, write the maps. A
//! ROS 2 bag input goes to [`crate::bag_cmd`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use gtd_pipeline::{Detection, Pipeline};
use gtd_report::{CommitMode, MapData, OutputDir, RunInfo};

use crate::detect_args::{build_pipeline, input_files, parse_bytes, rig_path, DetectArgs};
use crate::CliError;

/// The halo of `--halo`: `auto` or a length in metres.
fn halo_of(pipeline: &Pipeline, text: &str) -> Result<f64, CliError> {
    match text.trim() {
        "auto" => Ok(pipeline.auto_halo()),
        t => t
            .parse::<f64>()
            .ok()
            .filter(|h| h.is_finite() && *h >= 0.0)
            .ok_or_else(|| {
                CliError::Usage(format!("--halo: `{t}` is neither auto nor a length ≥ 0"))
            }),
    }
}

/// Runs `gtd detect`.
pub fn run(a: &DetectArgs) -> Result<(), CliError> {
    if let Some(path) = a.cloud.as_deref().filter(|p| gtd_ros::is_bag(p)) {
        return crate::bag_cmd::run(a, path);
    }
    a.bag.check_unused()?;
    let (pipeline, config_sources) = build_pipeline(a)?;
    // Refuse a concurrent run into the same folder before doing any work.
    let mut inputs = input_files(a);
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    gtd_report::output::check_not_inputs(
        &a.output,
        gtd_report::output::KNOWN_OUTPUTS,
        &input_refs,
    )?;
    let out = OutputDir::lock(&a.output)?;
    let limits = gtd_io::ReadLimits {
        max_points: a.max_points,
    };
    let progress = crate::progress::Progress::new(a.quiet, "detecting");

    let read_start = Instant::now();
    let voxel_size = pipeline.config().grid.voxel_size;
    let rig = rig_path(a);
    let mut tiling = None;
    let (input_label, detection, reader_dropped, read_ms) = match (&a.cloud, &rig, &a.depth) {
        (Some(path), None, None) if a.tile.is_some() => {
            let tile = a.tile.unwrap_or_default();
            let halo = halo_of(&pipeline, &a.halo)?;
            let max_memory = a.max_memory.as_deref().map(parse_bytes).transpose()?;
            let halo_auto = a.halo.trim() == "auto";
            let (det, plan) = crate::tiled::run_streamed(
                &pipeline, path, &limits, tile, halo, halo_auto, max_memory, &progress,
            )?;
            tiling = Some(plan);
            let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
            (path.display().to_string(), det, 0, read_ms)
        }
        (Some(path), None, None) => {
            progress.set("reading cloud");
            let cloud = gtd_io::read_cloud_file_with(path, &limits)
                .map_err(|e| CliError::Input(e.to_string()))?;
            gtd_report::check_f32_precision(&cloud.points, cloud.f32_coordinates, voxel_size)
                .map_err(|e| CliError::file(path, e))?;
            let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
            progress.set("running pipeline");
            let det = pipeline
                .run(&cloud.points)
                .map_err(|e| CliError::file(path, e))?;
            (
                path.display().to_string(),
                det,
                cloud.dropped_non_finite,
                read_ms,
            )
        }
        (None, Some(_), Some(_)) if a.tile.is_some() => {
            return Err(CliError::Usage("--tile needs a CLOUD, not --depth".into()))
        }
        (None, Some(rig_path), Some(depth_dir)) => {
            progress.set("reading depth images");
            let (rig, images, files) = crate::depth_input::load(rig_path, depth_dir, &limits)?;
            let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
            progress.set("running pipeline");
            let det = pipeline
                .run_depth(&rig, &images)
                .map_err(|e| CliError::file(rig_path, e))?;
            inputs.extend(files);
            (
                format!("{} + {}", rig_path.display(), depth_dir.display()),
                det,
                0,
                read_ms,
            )
        }
        _ => {
            return Err(CliError::Usage(
                "give either CLOUD or --depth (with its --rig), not both".into(),
            ))
        }
    };
    let mut warnings = Vec::new();
    if let Some(warning) = gtd_report::frame_warning(&detection) {
        if !a.quiet {
            eprintln!("warning: {warning}");
        }
        warnings.push(warning);
    }
    progress.set("writing maps");
    let info = RunInfo {
        input_label,
        input_frame_id: None,
        reader_dropped_non_finite: reader_dropped,
        read_ms,
        frame: a.frame,
        warnings,
        config_sources,
        tiling,
    };
    let data = MapData::new(&pipeline, &detection, &info, a.export_voxels);
    let mut set = data.outputs()?;
    set.extend(gtd_report::pictures::pictures(
        &data,
        a.png.then_some(a.png_size),
        a.html,
    )?);
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let written = out.commit(&set, CommitMode::Replace, &input_refs)?;
    progress.finish();
    if !a.quiet {
        print_summary(&detection, &pipeline, reader_dropped, &written);
    }
    Ok(())
}

fn print_summary(d: &Detection, p: &Pipeline, reader_dropped: usize, written: &[PathBuf]) {
    let threshold = p.config().matching.graspability_threshold;
    let graspable = d.graspable_count(threshold);
    let [nx, ny, nz] = d.grid.dims();
    println!(
        "{} points ({} non-finite dropped) -> {} after downsampling; grid {}x{}x{} at {} m; {}, {} graspable (G_P >= {}), {}; {:.1} ms",
        d.input_points + reader_dropped,
        d.dropped_non_finite + reader_dropped,
        d.downsampled_points,
        nx,
        ny,
        nz,
        p.config().grid.voxel_size,
        crate::counted(d.scores.len(), "pivot"),
        graspable,
        threshold,
        crate::counted(d.targets.len(), "target"),
        d.total_ms()
    );
    for t in d.targets.iter().take(5) {
        let DVec3 { x, y, z } = t.best_input;
        println!(
            "  target {}: G_P {:.3} at ({x:.3}, {y:.3}, {z:.3}) [{}]",
            t.rank,
            t.score,
            crate::counted(t.members, "voxel")
        );
    }
    for w in written {
        println!("wrote {}", w.display());
    }
}
