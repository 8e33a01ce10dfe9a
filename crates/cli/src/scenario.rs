//! Synthetic scenarios: `gtd demo` (the primitive-shape scene of thesis Sec. 4.2.1, end to end)
//! and `gtd simulate` (sampled clouds or a simulated camera rig's depth images), plus the
//! per-shape summary shared with the golden fixtures.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use glam::DVec3;
use gtd_pipeline::{Detection, Pipeline};
use gtd_scene::Scene;

use crate::maps::{self, FrameChoice, MapInputs};
use crate::output::OutputSet;
use crate::CliError;

/// Point density of the demo's pre-scan (points/m²): about that of the thesis scan
/// `primitive_shapes_scan.pcd` (193,904 points on 9 m²).
pub const DEMO_DENSITY: f64 = 20_000.0;
/// Seed of the demo's surface sampling.
pub const DEMO_SEED: u64 = 1;

/// What the detector made of one shape of a synthetic scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeSummary {
    /// Object name, e.g. `hemisphere-2`.
    pub name: String,
    /// Kind, e.g. `hemisphere`.
    pub kind: String,
    /// Size, e.g. `radius 0.2000 m`.
    pub size: String,
    /// Highest G_P of a non-ground pivot over the shape's footprint (0 when none).
    pub max_graspability: f64,
    /// Input-frame centre of that voxel.
    pub max_at: DVec3,
    /// Its height above the shape's base, as a fraction of the shape's height (0 base … 1 top).
    pub max_relative_height: f64,
    /// Non-ground pivots over the footprint with G_P ≥ 0.8.
    pub graspable_voxels: usize,
    /// Non-ground pivots over the footprint.
    pub voxels: usize,
    /// Convex peaks over the footprint (when the curvature stage ran).
    pub peaks: usize,
    /// Targets whose centroid lies over the footprint.
    pub targets: usize,
}

impl ShapeSummary {
    /// One word for the table.
    pub fn verdict(&self, threshold: f64) -> &'static str {
        if self.max_graspability >= threshold {
            "graspable"
        } else if self.max_graspability >= 0.5 {
            "marginal"
        } else {
            "not graspable"
        }
    }
}

/// Summarises the detection per object of `scene` (the input frame must be the scene's world
/// frame). A pivot belongs to an object when its x-y lies in the object's footprint box.
pub fn shape_summaries(scene: &Scene, d: &Detection) -> Vec<ShapeSummary> {
    let pivots: Vec<(DVec3, f64, bool)> = d
        .scores
        .iter()
        .zip(&d.ground)
        .map(|(s, g)| (d.frame.to_input(d.grid.centre(s.index)), s.graspability, *g))
        .collect();
    let peaks: Vec<DVec3> = match &d.curvature {
        Some(c) => d
            .surface_cloud
            .iter()
            .zip(c)
            .filter(|(_, k)| k.class == gtd_convex::SurfaceClass::ConvexPeak)
            .map(|(p, _)| d.frame.to_input(*p))
            .collect(),
        None => Vec::new(),
    };
    scene
        .objects()
        .iter()
        .map(|o| {
            let (lo, hi) = o.shape.bounds();
            let inside = |p: DVec3| p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
            let mut best = (0.0f64, DVec3::ZERO);
            let (mut graspable, mut voxels) = (0, 0);
            for &(p, gp, ground) in &pivots {
                if ground || !inside(p) {
                    continue;
                }
                voxels += 1;
                if gp >= 0.8 {
                    graspable += 1;
                }
                if gp > best.0 || voxels == 1 {
                    best = (gp, p);
                }
            }
            let height = (hi.z - lo.z).max(1e-9);
            ShapeSummary {
                name: o.name.clone(),
                kind: o.shape.kind().to_string(),
                size: o.shape.size_description(),
                max_graspability: best.0,
                max_at: best.1,
                max_relative_height: ((best.1.z - lo.z) / height).clamp(0.0, 1.5),
                graspable_voxels: graspable,
                voxels,
                peaks: peaks.iter().filter(|p| inside(**p)).count(),
                targets: d
                    .targets
                    .iter()
                    .filter(|t| inside(t.centroid_input))
                    .count(),
            }
        })
        .collect()
}

/// The per-shape table the demo prints.
pub fn format_table(summaries: &[ShapeSummary], threshold: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:<38} {:>6}  {:<26} {:>8} {:>7} {:>7}  verdict",
        "shape", "size", "max GP", "where (x, y, z) [m]", "GP>=0.8", "peaks", "targets"
    );
    for r in summaries {
        let _ = writeln!(
            s,
            "{:<15} {:<38} {:>6.3}  ({:+.3}, {:+.3}, {:.3}) {:>6} {:>8} {:>7}  {} ({})",
            r.name,
            r.size,
            r.max_graspability,
            r.max_at.x,
            r.max_at.y,
            r.max_at.z,
            r.graspable_voxels,
            r.peaks,
            r.targets,
            r.verdict(threshold),
            if r.max_relative_height > 0.8 {
                "at the top"
            } else if r.max_relative_height > 0.3 {
                "on the side"
            } else {
                "near the base"
            },
        );
    }
    s
}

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
    progress.set("running scenario1");
    let detection = pipeline.run(&cloud)?;
    progress.set("writing maps");
    let label = format!(
        "synthetic scene `primitives` ({} points, density {} /m², seed {})",
        cloud.len(),
        a.density,
        a.seed
    );
    let outputs = maps::build_outputs(&MapInputs {
        input_label: &label,
        input_frame_id: None,
        pipeline: &pipeline,
        detection: &detection,
        frame: FrameChoice::Input,
        export_voxels: false,
        reader_dropped_non_finite: 0,
        read_ms: 0.0,
    })?;
    let mut written = outputs.commit(&a.output)?;
    progress.set("rendering images");
    written.extend(crate::render_cmd::pictures(
        &a.output,
        Some(gtd_render::DEFAULT_LONG_SIDE_PX),
        true,
    )?);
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
    /// Gaussian noise sigma [m] of the sampled points.
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
    pub noise: f64,
    /// Seed of the surface sampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Render depth images through a camera rig instead (real-time case): `scar-e`.
    #[arg(long, value_name = "NAME")]
    pub rig: Option<String>,
    /// Robot pose in the scene: x, y, z [m], roll, pitch, yaw [deg].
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
            let mut out = OutputSet::default();
            out.add(&name, pcd_bytes(&cloud)?);
            let written = out.commit(&dir)?;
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
            let mut out = OutputSet::default();
            for (cam, img) in rig.cameras.iter().zip(&images) {
                let mut png = Vec::new();
                gtd_io::write_depth_png(&mut png, img.width(), img.height(), img.data())
                    .map_err(|e| CliError::Input(format!("encoding depth PNG: {e}")))?;
                out.add(&format!("{}.png", cam.name), png);
            }
            out.add("rig.toml", crate::rig_file::rig_to_toml(&rig).into_bytes());
            let merged =
                gtd_merge::merge(&rig, &images).map_err(|e| CliError::Input(e.to_string()))?;
            out.add("merged_robot_frame.pcd", pcd_bytes(&merged)?);
            let written = out.commit(&a.output)?;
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
