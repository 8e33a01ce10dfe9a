//! `gtd render MAPDIR` (PNG images) and `gtd view MAPDIR` (self-contained HTML viewer): read the
//! maps `gtd detect` wrote and draw them with gtd-render.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use clap::Args;
use glam::{DMat3, DVec3};
use gtd_render::{MapKind, MapPoint, TargetMark};
use serde_json::Value;

use crate::maps::{COMBINED_RGB, PEAK_RGB};
use crate::output::OutputSet;
use crate::CliError;

/// Arguments of `gtd render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Directory written by `gtd detect` (graspability_map.ply, report.json, …).
    #[arg(value_name = "MAPDIR")]
    pub map_dir: PathBuf,
    /// Long side of the images in pixels.
    #[arg(long, value_name = "PX", default_value_t = gtd_render::DEFAULT_LONG_SIDE_PX)]
    pub size: u32,
    /// Output directory (default MAPDIR).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
}

/// Arguments of `gtd view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Directory written by `gtd detect`.
    #[arg(value_name = "MAPDIR")]
    pub map_dir: PathBuf,
    /// Output HTML file (default MAPDIR/view.html).
    #[arg(short = 'o', long = "output", value_name = "FILE.html")]
    pub output: Option<PathBuf>,
}

/// A map directory read back: voxels and surface points in the terrain frame, targets.
pub struct LoadedMaps {
    /// Graspability-map voxels (with their curvature class).
    pub voxels: Vec<MapPoint>,
    /// Curvature-map surface points (empty when the curvature stage did not run).
    pub surface: Vec<MapPoint>,
    /// Targets, terrain frame (best voxel).
    pub targets: Vec<TargetMark>,
    /// Voxel size [m].
    pub voxel_size: f64,
    /// Input description from the report.
    pub input: String,
}

fn read_json(path: &Path) -> Result<Value, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::file(path, e))?;
    serde_json::from_str(&text).map_err(|e| CliError::file(path, e))
}

fn vec3(v: &Value) -> Option<DVec3> {
    let a = v.as_array()?;
    Some(DVec3::new(
        a.first()?.as_f64()?,
        a.get(1)?.as_f64()?,
        a.get(2)?.as_f64()?,
    ))
}

fn xyz_object(v: &Value) -> Option<DVec3> {
    Some(DVec3::new(
        v["x"].as_f64()?,
        v["y"].as_f64()?,
        v["z"].as_f64()?,
    ))
}

struct PlyPoints {
    positions: Vec<DVec3>,
    table: gtd_io::PlyTable,
}

fn read_points(path: &Path, to_terrain: &dyn Fn(DVec3) -> DVec3) -> Result<PlyPoints, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::file(path, e))?;
    let table = gtd_io::read_ply(&bytes).map_err(|e| CliError::file(path, e))?;
    let col = |n: &str| {
        table
            .column(n)
            .ok_or_else(|| CliError::file(path, format!("no vertex property `{n}`")))
    };
    let (x, y, z) = (col("x")?, col("y")?, col("z")?);
    let terrain_frame = table.comments.iter().any(|c| c.trim() == "frame terrain");
    let mut positions = Vec::with_capacity(table.len());
    for i in 0..table.len() {
        let p = match (x.get_f64(i), y.get_f64(i), z.get_f64(i)) {
            (Some(a), Some(b), Some(c)) => DVec3::new(a, b, c),
            _ => return Err(CliError::file(path, format!("vertex {i} is incomplete"))),
        };
        positions.push(if terrain_frame { p } else { to_terrain(p) });
    }
    Ok(PlyPoints { positions, table })
}

/// Reads a map directory.
pub fn load(dir: &Path) -> Result<LoadedMaps, CliError> {
    let report_path = dir.join("report.json");
    let report = read_json(&report_path)?;
    let tf = &report["terrain_frame"];
    let bad_report = || CliError::file(&report_path, "missing terrain_frame / grid entries");
    let origin = vec3(&tf["origin"]).ok_or_else(bad_report)?;
    let cols = &tf["rotation_columns"];
    let rotation = DMat3::from_cols(
        vec3(&cols["x_t"]).ok_or_else(bad_report)?,
        vec3(&cols["y_t"]).ok_or_else(bad_report)?,
        vec3(&cols["z_t"]).ok_or_else(bad_report)?,
    );
    let voxel_size = report["grid"]["voxel_size"]
        .as_f64()
        .ok_or_else(bad_report)?;
    let grid_origin = vec3(&report["grid"]["origin_terrain"]).ok_or_else(bad_report)?;
    let to_terrain = move |p: DVec3| rotation.transpose() * (p - origin);

    let map_path = dir.join("graspability_map.ply");
    let map = read_points(&map_path, &to_terrain)?;
    let col = |n: &str| {
        map.table
            .column(n)
            .ok_or_else(|| CliError::file(&map_path, format!("no vertex property `{n}`")))
    };
    let (gp, ground) = (col("graspability")?, col("ground")?);
    let (ci, cj, ck) = (col("i")?, col("j")?, col("k")?);

    // Curvature classes per voxel from the curvature map's colours.
    let curv_path = dir.join("curvature_map.ply");
    let mut surface = Vec::new();
    let (mut peak_voxels, mut combined_voxels) = (HashSet::new(), HashSet::new());
    if curv_path.is_file() {
        let curv = read_points(&curv_path, &to_terrain)?;
        let ccol = |n: &str| {
            curv.table
                .column(n)
                .ok_or_else(|| CliError::file(&curv_path, format!("no vertex property `{n}`")))
        };
        let (r, g, b) = (ccol("red")?, ccol("green")?, ccol("blue")?);
        for (i, p) in curv.positions.iter().enumerate() {
            let rgb = [r.get_f64(i), g.get_f64(i), b.get_f64(i)].map(|c| c.unwrap_or(0.0) as u8);
            let class = if rgb == COMBINED_RGB {
                2
            } else if rgb == PEAK_RGB {
                1
            } else {
                0
            };
            let cell = ((*p - grid_origin) / voxel_size).floor();
            let key = (cell.x as i64, cell.y as i64, cell.z as i64);
            match class {
                2 => {
                    combined_voxels.insert(key);
                }
                1 => {
                    peak_voxels.insert(key);
                }
                _ => {}
            }
            surface.push(MapPoint {
                terrain: *p,
                graspability: 0.0,
                ground: false,
                curvature_class: class,
            });
        }
    }
    let mut voxels = Vec::with_capacity(map.positions.len());
    for (i, p) in map.positions.iter().enumerate() {
        let key = (
            ci.get_f64(i).unwrap_or(-1.0) as i64,
            cj.get_f64(i).unwrap_or(-1.0) as i64,
            ck.get_f64(i).unwrap_or(-1.0) as i64,
        );
        let class = if combined_voxels.contains(&key) {
            2
        } else if peak_voxels.contains(&key) {
            1
        } else {
            0
        };
        voxels.push(MapPoint {
            terrain: *p,
            graspability: gp.get_f64(i).unwrap_or(0.0) as f32,
            ground: ground.get_f64(i).unwrap_or(0.0) > 0.5,
            curvature_class: class,
        });
    }
    let mut targets = Vec::new();
    let targets_path = dir.join("targets.json");
    if targets_path.is_file() {
        let t = read_json(&targets_path)?;
        for v in t["targets"].as_array().into_iter().flatten() {
            if let (Some(rank), Some(score), Some(best)) = (
                v["rank"].as_u64(),
                v["score"].as_f64(),
                xyz_object(&v["terrain"]["best"]),
            ) {
                targets.push(TargetMark {
                    rank: rank as usize,
                    terrain: best,
                    score,
                });
            }
        }
    }
    Ok(LoadedMaps {
        voxels,
        surface,
        targets,
        voxel_size,
        input: report["input"].as_str().unwrap_or("").to_string(),
    })
}

fn png(image: &gtd_render::Image) -> Result<Vec<u8>, CliError> {
    gtd_render::encode_png(image).map_err(|e| CliError::Input(format!("encoding PNG: {e}")))
}

/// Renders the three PNGs of `maps` into an output set.
pub fn render_images(maps: &LoadedMaps, size: u32) -> Result<OutputSet, CliError> {
    let err = |e: gtd_render::RenderError| CliError::Usage(format!("render: {e}"));
    let mut out = OutputSet::default();
    let top = gtd_render::render_top(
        &maps.voxels,
        maps.voxel_size,
        &maps.targets,
        MapKind::Graspability,
        size,
    )
    .map_err(err)?;
    out.add("graspability_top.png", png(&top)?);
    let oblique = gtd_render::render_oblique(
        &maps.voxels,
        maps.voxel_size,
        &maps.targets,
        MapKind::Graspability,
        size,
    )
    .map_err(err)?;
    out.add("graspability_oblique.png", png(&oblique)?);
    let surface = if maps.surface.is_empty() {
        &maps.voxels
    } else {
        &maps.surface
    };
    let curv = gtd_render::render_top(
        surface,
        maps.voxel_size,
        &maps.targets,
        MapKind::Curvature,
        size,
    )
    .map_err(err)?;
    out.add("curvature_top.png", png(&curv)?);
    Ok(out)
}

/// The HTML viewer of `maps`.
pub fn viewer(maps: &LoadedMaps) -> String {
    let title = if maps.input.is_empty() {
        "gtd graspability map".to_string()
    } else {
        format!("gtd — {}", maps.input)
    };
    gtd_render::viewer_html(&maps.voxels, &maps.targets, &title)
}

/// Runs `gtd render`.
pub fn run_render(a: &RenderArgs) -> Result<(), CliError> {
    let maps = load(&a.map_dir)?;
    let out_dir = a.output.clone().unwrap_or_else(|| a.map_dir.clone());
    for p in render_images(&maps, a.size)?.commit(&out_dir)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Runs `gtd view`.
pub fn run_view(a: &ViewArgs) -> Result<(), CliError> {
    let maps = load(&a.map_dir)?;
    let target = a
        .output
        .clone()
        .unwrap_or_else(|| a.map_dir.join("view.html"));
    let name = target
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("view.html")
        .to_string();
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), PathBuf::from);
    let mut out = OutputSet::default();
    out.add(&name, viewer(&maps).into_bytes());
    for p in out.commit(&dir)? {
        println!(
            "wrote {} ({} points, {} targets)",
            p.display(),
            maps.voxels.len(),
            maps.targets.len()
        );
    }
    Ok(())
}

/// After a detection: the PNGs (when `png_size` is given) and/or the HTML viewer of `dir`.
pub fn pictures(dir: &Path, png_size: Option<u32>, html: bool) -> Result<Vec<PathBuf>, CliError> {
    if png_size.is_none() && !html {
        return Ok(Vec::new());
    }
    let maps = load(dir)?;
    let mut out = match png_size {
        Some(size) => render_images(&maps, size)?,
        None => OutputSet::default(),
    };
    if html {
        out.add("view.html", viewer(&maps).into_bytes());
    }
    out.commit(dir)
}
