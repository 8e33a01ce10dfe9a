//! `gtd render MAPDIR` (PNG images) and `gtd view MAPDIR` (self-contained HTML viewer): load a
//! map folder written by `gtd detect` into gtd-report's typed maps and draw them.

use std::path::{Path, PathBuf};

use clap::Args;
use gtd_report::{pictures, CommitMode, MapData, OutputDir, OutputSet};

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

/// The files of a map folder a picture command reads (no output may overwrite one).
const MAP_INPUTS: [&str; 4] = [
    "report.json",
    "graspability_map.ply",
    "curvature_map.ply",
    "targets.json",
];

/// Refuses a `MAPDIR` that is not a folder, before any lock (which would create it).
fn check_map_dir(map_dir: &Path) -> Result<(), CliError> {
    let what = if map_dir.is_dir() {
        return Ok(());
    } else if map_dir.exists() {
        "a file, not a map folder"
    } else {
        "no such map folder"
    };
    Err(CliError::file(
        map_dir,
        format!("{what}: give the folder `gtd detect -o DIR` wrote (report.json, graspability_map.ply, …)"),
    ))
}

/// Loads `map_dir` and commits what `make` draws from it into `out_dir`, under the folders'
/// locks (one lock when they are the same folder).
fn draw_into(
    map_dir: &Path,
    out_dir: &Path,
    make: impl FnOnce(&MapData) -> Result<OutputSet, CliError>,
) -> Result<(MapData, Vec<PathBuf>), CliError> {
    check_map_dir(map_dir)?;
    let inputs: Vec<PathBuf> = MAP_INPUTS.iter().map(|n| map_dir.join(n)).collect();
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let out = OutputDir::lock(out_dir)?;
    let data = if gtd_report::output::same_file(map_dir, out_dir) {
        gtd_report::load_map_dir(map_dir)?
    } else {
        // Finish or discard a killed run's commit in the map folder before reading it.
        let _map_lock = OutputDir::lock(map_dir)?;
        gtd_report::load_map_dir(map_dir)?
    };
    let set = make(&data)?;
    let written = out.commit(&set, CommitMode::Add, &input_refs)?;
    Ok((data, written))
}

/// Runs `gtd render`.
pub fn run_render(a: &RenderArgs) -> Result<(), CliError> {
    pictures::check_png_size(a.size).map_err(|e| CliError::Usage(format!("--size: {e}")))?;
    let out_dir = a.output.clone().unwrap_or_else(|| a.map_dir.clone());
    let (_, written) = draw_into(&a.map_dir, &out_dir, |data| {
        Ok(pictures::render_pngs(data, a.size)?)
    })?;
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Runs `gtd view`.
pub fn run_view(a: &ViewArgs) -> Result<(), CliError> {
    let target = a
        .output
        .clone()
        .unwrap_or_else(|| a.map_dir.join(pictures::VIEWER_NAME));
    let name = target
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| CliError::Usage(format!("-o {}: not a file name", target.display())))?
        .to_string();
    let dir = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), PathBuf::from);
    check_map_dir(&a.map_dir)?;
    // Refused before any lock or read: the viewer would replace one of the maps it shows.
    let inputs: Vec<PathBuf> = MAP_INPUTS.iter().map(|n| a.map_dir.join(n)).collect();
    let input_refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    gtd_report::output::check_not_inputs(&dir, [name.as_str()], &input_refs)?;
    let (data, written) = draw_into(&a.map_dir, &dir, |data| {
        let mut set = OutputSet::default();
        set.add(name.clone(), pictures::viewer_html(data).into_bytes());
        Ok(set)
    })?;
    for p in written {
        println!(
            "wrote {} ({}, {})",
            p.display(),
            crate::counted(data.voxels.len(), "point"),
            crate::counted(data.targets.len(), "target")
        );
    }
    Ok(())
}
