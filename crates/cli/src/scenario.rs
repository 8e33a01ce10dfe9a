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

pub use gtd_scene::{format_table, shape_summaries, ShapeSummary};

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
            "primitive-shape scene (thesis Sec. 4.2.1), preset scenario1: {} points, {}, {}, {:.0} ms",
            cloud.len(),
            crate::counted(detection.scores.len(), "pivot"),
            crate::counted(detection.targets.len(), "target"),
            detection.total_ms()
        );
        print!(
            "{}",
            format_table(
                &shape_summaries(
                    &scene,
                    &detection.pivots_input(),
                    &detection.convex_peaks_input(),
                    &detection.target_centroids_input(),
                ),
                threshold,
            )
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
    /// Output: a .pcd or .ply file (sampling; the extension names the format) or a folder
    /// `DIR/` (sampling writes DIR/cloud.pcd); with --rig, the folder of depth images and
    /// rig.toml.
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

/// The file format `gtd simulate` writes a sampled cloud in, named by the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// `.pcd`: binary PCD, float32 `x y z`.
    Pcd,
    /// `.ply`: binary little-endian PLY, float32 `x y z`.
    Ply,
}

/// Name of the cloud `gtd simulate` writes into a folder given as `-o DIR/`.
pub const SIMULATED_CLOUD_NAME: &str = "cloud.pcd";

/// Where `gtd simulate` without `--rig` writes its cloud: `-o DIR/` (a trailing slash) or an
/// existing folder means `DIR/cloud.pcd`; otherwise the file itself, whose extension (`.pcd` or
/// `.ply`, any case) names the format. Returns the folder, the file name and the format.
///
/// # Errors
/// A usage error for any other extension (the file would not be what its name says).
pub fn cloud_output(output: &std::path::Path) -> Result<(PathBuf, String, CloudFormat), CliError> {
    let text = output.as_os_str().to_string_lossy();
    if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) || output.is_dir() {
        return Ok((
            output.to_path_buf(),
            SIMULATED_CLOUD_NAME.to_string(),
            CloudFormat::Pcd,
        ));
    }
    let name = output
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| CliError::Usage(format!("-o {}: not a file name", output.display())))?
        .to_string();
    let extension = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match extension.as_deref() {
        Some("pcd") => CloudFormat::Pcd,
        Some("ply") => CloudFormat::Ply,
        _ => {
            return Err(CliError::Usage(format!(
                "-o {}: simulate writes a .pcd or .ply file (the extension names the format), \
                 or into a folder given with a trailing slash (DIR/ gets {SIMULATED_CLOUD_NAME}); \
                 with --rig, a folder of depth images",
                output.display()
            )))
        }
    };
    let dir = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), PathBuf::from);
    Ok((dir, name, format))
}

fn cloud_bytes(points: &[DVec3], format: CloudFormat) -> Result<Vec<u8>, CliError> {
    match format {
        CloudFormat::Pcd => pcd_bytes(points),
        CloudFormat::Ply => {
            // float32 like the PCD, so both files hold the same points.
            let axis =
                |f: fn(&DVec3) -> f64| -> Vec<f32> { points.iter().map(|p| f(p) as f32).collect() };
            let table = gtd_io::PlyTable {
                columns: vec![
                    gtd_io::Column::f32("x", axis(|p| p.x)),
                    gtd_io::Column::f32("y", axis(|p| p.y)),
                    gtd_io::Column::f32("z", axis(|p| p.z)),
                ],
                comments: vec!["gtd simulate".into()],
            };
            let mut buf = Vec::new();
            gtd_io::write_ply(&mut buf, &table, gtd_io::PlyFormat::BinaryLittleEndian)
                .map_err(|e| CliError::Input(format!("encoding PLY: {e}")))?;
            Ok(buf)
        }
    }
}

/// Runs `gtd simulate`.
pub fn run_simulate(a: &SimulateArgs) -> Result<(), CliError> {
    let scene = Scene::by_name(&a.scene).map_err(|e| CliError::Usage(format!("--scene: {e}")))?;
    match &a.rig {
        None => {
            let (dir, name, format) = cloud_output(&a.output)?;
            let cloud = scene
                .sample_surface(a.density, a.noise, a.seed)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            let mut set = OutputSet::default();
            set.add(name, cloud_bytes(&cloud, format)?);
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
            if !rig_name.eq_ignore_ascii_case("scar-e") {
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
            set.add("rig.toml", gtd_io::rig_file::rig_to_toml(&rig).into_bytes());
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
            println!("detect with: gtd detect --depth {}", a.output.display());
        }
    }
    Ok(())
}
