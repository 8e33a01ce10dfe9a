//! Synthetic scenarios: `gtd demo` (the primitive-shape scene of thesis Sec. 4.2.1, end to end)
//! and `gtd simulate` (sampled clouds or a simulated camera rig's depth images), plus the
//! per-shape summary shared with the golden fixtures.

use std::path::PathBuf;

use clap::Args;
use glam::DVec3;
use gtd_pipeline::Pipeline;
use gtd_report::{CommitMode, MapData, OutputDir, OutputSet, RunInfo};
use gtd_scene::Scene;

use crate::CliError;

/// Point density of the demo's pre-scan (points/m²): about that of the thesis scan
/// `primitive_shapes_scan.pcd` (193,904 points on 9 m²).
pub const DEMO_DENSITY: f64 = 20_000.0;
/// Seed of the demo's surface sampling.
pub const DEMO_SEED: u64 = 1;

pub use gtd_report::shapes::{format_table, shape_summaries, ShapeSummary};

/// Arguments of `gtd demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(
        short = 'o',
        long = "output",
        value_name = "DIR",
        default_value = "gtd-out"
    )]
    pub output: PathBuf,
    /// Pre-scan point density [points/m²].
    #[arg(long, value_name = "N", default_value_t = DEMO_DENSITY)]
    pub density: f64,
    /// Seed of the surface sampling.
    #[arg(long, default_value_t = DEMO_SEED)]
    pub seed: u64,
    /// No summary on stdout.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Runs the primitive-shape scenario: sample, detect with `scenario1`, write maps.
pub fn run_demo(a: &DemoArgs) -> Result<(), CliError> {
    let scene = Scene::primitives();
    let progress = crate::progress::Progress::new(a.quiet, "sampling the primitive-shape scene");
    let cloud = scene
        .sample_surface(a.density, 0.0, a.seed)
        .map_err(|e| CliError::Usage(format!("--density: {e}")))?;
    let pipeline = Pipeline::new(gtd_pipeline::preset("scenario1")?)?;
    let out = OutputDir::lock(&a.output)?;
    progress.set("running scenario1");
    let detection = pipeline.run(&cloud)?;
    progress.set("writing maps and rendering images");
    let info = RunInfo {
        input_label: format!(
            "synthetic scene `primitives` ({} points, density {} /m², seed {})",
            cloud.len(),
            a.density,
            a.seed
        ),
        ..RunInfo::default()
    };
    let data = MapData::new(&pipeline, &detection, &info, false);
    let mut set = data.outputs()?;
    set.extend(gtd_report::pictures::pictures(
        &data,
        Some(gtd_render::DEFAULT_LONG_SIDE_PX),
        true,
    )?);
    let written = out.commit(&set, CommitMode::Replace, &[])?;
    progress.finish();
    if !a.quiet {
        let threshold = pipeline.config().matching.graspability_threshold;
        println!(
            "primitive-shape scene (thesis Sec. 4.2.1), preset scenario1: {} points, {} pivots, {} targets, {:.0} ms",
            cloud.len(),
            detection.scores.len(),
            detection.targets.len(),
            detection.total_ms()
        );
        print!(
            "{}",
            format_table(&shape_summaries(&scene, &detection), threshold)
        );
        for w in written {
            println!("wrote {}", w.display());
        }
    }
    Ok(())
}

/// Arguments of `gtd simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scene: primitives, slopes or rocks:SEED.
    #[arg(long, default_value = "primitives")]
    pub scene: String,
    /// Surface sampling density [points/m²] (pre-scan case).
    #[arg(long, value_name = "N", default_value_t = DEMO_DENSITY)]
    pub density: f64,
    /// Gaussian noise sigma \[m\] of the sampled points.
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
    pub noise: f64,
    /// Seed of the surface sampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Render depth images through a camera rig instead (real-time case): `scar-e`.
    #[arg(long, value_name = "NAME")]
    pub rig: Option<String>,
    /// Robot pose in the scene: x, y, z \[m\], roll, pitch, yaw \[deg\].
    #[arg(
        long,
        value_name = "X,Y,Z,ROLL,PITCH,YAW",
        default_value = "0,-0.5,0.3,0,0,0",
        allow_hyphen_values = true
    )]
    pub pose: String,
    /// Output: a .pcd file (sampling), or a directory (with --rig).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: PathBuf,
}

fn parse_pose(s: &str) -> Result<[f64; 6], CliError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            CliError::Usage(format!(
                "--pose: `{s}` is not six numbers X,Y,Z,ROLL,PITCH,YAW"
            ))
        })?;
    <[f64; 6]>::try_from(v).map_err(|_| {
        CliError::Usage(format!(
            "--pose: `{s}` is not six numbers X,Y,Z,ROLL,PITCH,YAW"
        ))
    })
}

fn pcd_bytes(points: &[DVec3]) -> Result<Vec<u8>, CliError> {
    let mut buf = Vec::new();
    gtd_io::write_pcd(&mut buf, points, &[], gtd_io::PcdFormat::Binary)
        .map_err(|e| CliError::Input(format!("encoding PCD: {e}")))?;
    Ok(buf)
}

/// Runs `gtd simulate`.
pub fn run_simulate(a: &SimulateArgs) -> Result<(), CliError> {
    let scene = Scene::by_name(&a.scene).map_err(|e| CliError::Usage(format!("--scene: {e}")))?;
    match &a.rig {
        None => {
            let cloud = scene
                .sample_surface(a.density, a.noise, a.seed)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            let name = a
                .output
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("cloud.pcd")
                .to_string();
            let dir = a
                .output
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), PathBuf::from);
            let mut set = OutputSet::default();
            set.add(name, pcd_bytes(&cloud)?);
            let written = OutputDir::lock(&dir)?.commit(&set, CommitMode::Add, &[])?;
            println!(
                "sampled {} points of scene `{}`; wrote {}",
                cloud.len(),
                scene.name(),
                written
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        Some(rig_name) => {
            if rig_name != "scar-e" {
                return Err(CliError::Usage(format!(
                    "--rig: unknown rig `{rig_name}` (known: scar-e)"
                )));
            }
            let rig = gtd_merge::Rig::scar_e();
            let [x, y, z, roll, pitch, yaw] = parse_pose(&a.pose)?;
            let pose = gtd_scene::robot_pose(
                x,
                y,
                z,
                roll.to_radians(),
                pitch.to_radians(),
                yaw.to_radians(),
            );
            let images = gtd_scene::render_depth(&scene, &rig, &pose)
                .map_err(|e| CliError::Input(e.to_string()))?;
            let mut set = OutputSet::default();
            for (cam, img) in rig.cameras.iter().zip(&images) {
                let mut png = Vec::new();
                gtd_io::write_depth_png(&mut png, img.width(), img.height(), img.data())
                    .map_err(|e| CliError::Input(format!("encoding depth PNG: {e}")))?;
                set.add(format!("{}.png", cam.name), png);
            }
            set.add("rig.toml", crate::rig_file::rig_to_toml(&rig).into_bytes());
            let merged =
                gtd_merge::merge(&rig, &images).map_err(|e| CliError::Input(e.to_string()))?;
            set.add("merged_robot_frame.pcd", pcd_bytes(&merged)?);
            let written = OutputDir::lock(&a.output)?.commit(&set, CommitMode::Add, &[])?;
            println!(
                "rendered {} depth images of scene `{}` from pose {}; merged cloud {} points (robot frame)",
                images.len(),
                scene.name(),
                a.pose,
                merged.len()
            );
            for w in written {
                println!("wrote {}", w.display());
            }
        }
    }
    Ok(())
}
