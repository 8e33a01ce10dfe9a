//! `gtd detect`: read a cloud (or a rig's depth images), run the pipeline, write the maps.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use glam::DVec3;
use gtd_pipeline::{Config, Criterion, Detection, MaskModelName, OrientationModeName, Pipeline};

use crate::maps::{self, FrameChoice, MapInputs};
use crate::{parse_vec3, CliError, OnOff};

/// Arguments of `gtd detect`.
#[derive(Debug, Args)]
#[command(
    after_help = "Outputs (in DIR, default ./gtd-out): graspability_map.ply, graspable_points.csv, \
report.json, curvature_map.ply, targets.csv, targets.json; with --export-voxels voxels.csv and voxels.json; \
with --png the rendered images; with --html view.html.\n\nExample:\n  gtd detect ../shared/data/artificial_rocks.pcd --preset scenario4-prescan -o out/"
)]
pub struct DetectArgs {
    /// Input point cloud (.pcd, .ply, .las or .laz) or ROS 2 bag (a folder with metadata.yaml,
    /// a .mcap or a .db3 file). Omit when using --rig/--depth.
    #[arg(value_name = "CLOUD|BAG", required_unless_present = "rig")]
    pub cloud: Option<PathBuf>,
    /// Camera rig file (TOML) for depth-image input; needs --depth.
    #[arg(long, requires = "depth", value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Directory holding one 16-bit PNG per camera of --rig.
    #[arg(long, requires = "rig", value_name = "DIR")]
    pub depth: Option<PathBuf>,
    /// Parameter preset (thesis Tab. 2-1); see `gtd presets`.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// TOML config file (see `gtd config`); command-line options override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Gripper preset: scar-e, hubrobo or limbero.
    #[arg(long, value_name = "NAME")]
    pub gripper: Option<String>,
    /// Gripper mask from a voxel list (CSV `x,y,d`), instead of the gripper geometry.
    #[arg(long, value_name = "MASK.csv")]
    pub mask_csv: Option<PathBuf>,
    /// Mask model.
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Voxel size in metres.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub voxel_size: Option<f64>,
    /// Threshold of solid voxels (TSV) for the penalty.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tsv: Option<i64>,
    /// Void layers above the pivot (H_add).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub h_add: Option<i64>,
    /// Interpolate occluded areas (Delaunay).
    #[arg(long, value_enum, value_name = "on|off")]
    pub interpolate: Option<OnOff>,
    /// Terrain-frame z [m] below which voxels are ground.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub ground_threshold: Option<f64>,
    /// G_P at or above which a voxel counts as graspable.
    #[arg(long, value_name = "G", allow_negative_numbers = true)]
    pub threshold: Option<f64>,
    /// "Up" direction in the input frame, used to orient the terrain frame (forces the up rule).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<[f64; 3]>,
    /// Frame of the coordinates written to the maps.
    #[arg(long, value_enum, default_value = "input")]
    pub frame: FrameChoice,
    /// Which points feed the targets.
    #[arg(long, value_enum)]
    pub criterion: Option<CriterionArg>,
    /// Output directory.
    #[arg(
        short = 'o',
        long = "output",
        value_name = "DIR",
        default_value = "gtd-out"
    )]
    pub output: PathBuf,
    /// Also write voxels.csv and voxels.json (the occupancy grid).
    #[arg(long)]
    pub export_voxels: bool,
    /// Also render PNG images of the maps (graspability_top/oblique.png, curvature_top.png).
    #[arg(long)]
    pub png: bool,
    /// Also write view.html, a self-contained interactive 3-D viewer.
    #[arg(long)]
    pub html: bool,
    /// Long side of the PNG images in pixels.
    #[arg(long, value_name = "PX", default_value_t = gtd_render::DEFAULT_LONG_SIDE_PX)]
    pub png_size: u32,
    /// No progress or summary on stderr/stdout.
    #[arg(short, long)]
    pub quiet: bool,
    /// Options for a bag input.
    #[command(flatten)]
    pub bag: crate::bag_cmd::BagArgs,
}

/// Mask model on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// SPEC `thesis` model.
    Thesis,
    /// Cylindrical model (Sec. 5.1.1).
    Cylindrical,
}

/// Target criterion on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CriterionArg {
    /// Graspable pivots near a convex peak.
    Combined,
    /// Graspable pivots alone.
    Graspability,
}

/// Builds the effective config: preset or config file, then command-line overrides.
pub fn effective_config(a: &DetectArgs) -> Result<Config, CliError> {
    let mut c = match (&a.config, &a.preset) {
        (Some(path), _) => {
            let text = std::fs::read_to_string(path).map_err(|e| CliError::file(path, e))?;
            let mut c = Config::from_toml(&text).map_err(|e| CliError::file(path, e))?;
            if let Some(p) = &a.preset {
                // A preset given with a config names where the config came from; the file wins.
                c.preset = p.clone();
            }
            c
        }
        (None, Some(p)) => {
            gtd_pipeline::preset(p).map_err(|e| CliError::Usage(format!("--preset: {e}")))?
        }
        (None, None) => Config::default(),
    };
    if let Some(g) = &a.gripper {
        c.gripper.preset = g.clone();
        c.gripper.params = None;
    }
    if let Some(m) = a.model {
        c.gripper.model = match m {
            ModelArg::Thesis => MaskModelName::Thesis,
            ModelArg::Cylindrical => MaskModelName::Cylindrical,
        };
    }
    if let Some(v) = a.voxel_size {
        c.grid.voxel_size = v;
    }
    if let Some(v) = a.tsv {
        c.matching.tsv = v;
    }
    if let Some(v) = a.h_add {
        c.matching.h_add = v;
    }
    if let Some(v) = a.interpolate {
        c.preprocess.interpolate = v == OnOff::On;
    }
    if let Some(v) = a.ground_threshold {
        c.matching.ground_threshold = v;
    }
    if let Some(v) = a.threshold {
        c.matching.graspability_threshold = v;
    }
    if let Some(up) = a.up {
        c.orientation.up = up;
        c.orientation.mode = OrientationModeName::Up;
    }
    if let Some(cr) = a.criterion {
        c.curvature.criterion = match cr {
            CriterionArg::Combined => Criterion::Combined,
            CriterionArg::Graspability => Criterion::Graspability,
        };
    }
    c.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(c)
}

/// The pipeline of the effective config, with the `--mask-csv` mask if given.
pub fn build_pipeline(a: &DetectArgs) -> Result<Pipeline, CliError> {
    let config = effective_config(a)?;
    Ok(match &a.mask_csv {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| CliError::file(path, e))?;
            let h_add = usize::try_from(config.matching.h_add).unwrap_or(0);
            let mask = gtd_mask::GripperMask::from_voxel_csv(&text, h_add)
                .map_err(|e| CliError::file(path, e))?;
            Pipeline::with_mask(config, mask)?
        }
        None => Pipeline::new(config)?,
    })
}

/// Runs `gtd detect`.
pub fn run(a: &DetectArgs) -> Result<(), CliError> {
    if let Some(path) = a.cloud.as_deref().filter(|p| gtd_ros::is_bag(p)) {
        return crate::bag_cmd::run(a, path);
    }
    a.bag.check_unused()?;
    let pipeline = build_pipeline(a)?;
    let progress = crate::progress::Progress::new(a.quiet, "detecting");

    let read_start = Instant::now();
    let (input_label, inputs, detection) = match (&a.cloud, &a.rig, &a.depth) {
        (Some(path), None, None) => {
            progress.set("reading cloud");
            let cloud =
                gtd_io::read_cloud_file(path).map_err(|e| CliError::Input(e.to_string()))?;
            let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
            progress.set("running pipeline");
            let det = pipeline
                .run(&cloud.points)
                .map_err(|e| CliError::file(path, e))?;
            (
                path.display().to_string(),
                vec![path.clone()],
                (det, cloud.dropped_non_finite, read_ms),
            )
        }
        (None, Some(rig_path), Some(depth_dir)) => {
            progress.set("reading depth images");
            let (rig, images, files) = crate::depth_input::load(rig_path, depth_dir)?;
            let read_ms = read_start.elapsed().as_secs_f64() * 1e3;
            progress.set("running pipeline");
            let det = pipeline
                .run_depth(&rig, &images)
                .map_err(|e| CliError::file(rig_path, e))?;
            let mut inputs = vec![rig_path.clone()];
            inputs.extend(files);
            (
                format!("{} + {}", rig_path.display(), depth_dir.display()),
                inputs,
                (det, 0, read_ms),
            )
        }
        _ => {
            return Err(CliError::Usage(
                "give either CLOUD or --rig with --depth, not both".into(),
            ))
        }
    };
    let (detection, reader_dropped, read_ms) = detection;
    progress.set("writing maps");
    let map_inputs = MapInputs {
        input_label: &input_label,
        input_frame_id: None,
        pipeline: &pipeline,
        detection: &detection,
        frame: a.frame,
        export_voxels: a.export_voxels,
        reader_dropped_non_finite: reader_dropped,
        read_ms,
    };
    let outputs = maps::build_outputs(&map_inputs)?;
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    outputs.check_not_inputs(&a.output, &input_refs)?;
    let mut written = outputs.commit(&a.output)?;
    written.extend(crate::render_cmd::pictures(
        &a.output,
        a.png.then_some(a.png_size),
        a.html,
    )?);
    progress.finish();
    if !a.quiet {
        print_summary(&detection, &pipeline, &written);
    }
    Ok(())
}

fn print_summary(d: &Detection, p: &Pipeline, written: &[PathBuf]) {
    let threshold = p.config().matching.graspability_threshold;
    let graspable = d.graspable_count(threshold);
    let [nx, ny, nz] = d.grid.dims();
    println!(
        "{} points ({} non-finite dropped) -> {} after downsampling; grid {}x{}x{} at {} m; {} pivots, {} graspable (G_P >= {}), {} targets; {:.1} ms",
        d.input_points,
        d.dropped_non_finite,
        d.downsampled_points,
        nx,
        ny,
        nz,
        p.config().grid.voxel_size,
        d.scores.len(),
        graspable,
        threshold,
        d.targets.len(),
        d.total_ms()
    );
    for t in d.targets.iter().take(5) {
        let DVec3 { x, y, z } = t.best_input;
        println!(
            "  target {}: G_P {:.3} at ({x:.3}, {y:.3}, {z:.3}) [{} voxels]",
            t.rank, t.score, t.members
        );
    }
    for w in written {
        println!("wrote {}", w.display());
    }
}
