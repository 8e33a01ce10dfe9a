//! Project automation. `cargo xtask <task>`:
//!
//! - `realdata` — the real-data suite on `../shared/data` (ignored tests of every crate, then
//!   `gtd detect` on every file with checks of what must hold).
//! - `fixtures check|regen` — golden fixtures of the primitive-shape scenario.
//! - `bench [--quick] [--json FILE]` — per-stage and end-to-end timings.
//! - `fuzz --seconds N` — run every fuzz target for N seconds.
//! - `copc [--keep DIR]` — COPC files written by the Python `copclib` (artificial_rocks.pcd, and its 4 × 4
//!   copy): gtd-io's node selection and points per box against copclib and laspy, and
//!   `gtd detect --tile` over the COPC byte-identical to the same points as plain LAZ; wall
//!   time and peak RSS of both paths. Python with copclib and laspy: `$GTD_COPC_PYTHON`.
//! - `tiles [--points N] [--tile M]` — peak RSS of a tiled run on a generated field of N
//!   points (default 20 M) against the untiled run and the documented bound.
//! - `quality [--scenes N] [--hold-scenes N] [--holds-only] [--write]` — the labelled quality benchmark of both
//!   methods (docs/QUALITY.md: SCAR-E's synthetic rocks, synthetic bouldering holds at HubRobo's
//!   and LIMBERO's scale, the labelled real clouds); fails when method `gtd` misses its goals.
//! - `ros2` — `gtd node` against Eclipse Cyclone DDS (Python `cyclonedds`) on loopback.
//! - `docs [--write]` — the README's console examples run and compared with what the build
//!   prints (wall times ignored), its pictures compared with what the examples write, its `sh`
//!   lines' `gtd` commands parsed; `--write` brings them up to date.

mod bench;
mod copc;
mod docs;
mod fixtures;
mod fuzz;
mod quality;
mod quality_holds;
mod quality_real;
mod realdata;
mod ros2;
mod tiles;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("realdata") => realdata::run(&args[1..]),
        Some("fixtures") => fixtures::run(&args[1..]),
        Some("bench") => bench::run(&args[1..]),
        Some("fuzz") => fuzz::run(&args[1..]),
        Some("quality") => quality::run(&args[1..]),
        Some("tiles") => tiles::run(&args[1..]),
        Some("copc") => copc::run(&args[1..]),
        Some("ros2") => ros2::run(&args[1..]),
        Some("docs") => docs::run(&args[1..]),
        Some(other) => Err(format!("unknown task `{other}`\n{USAGE}")),
        None => Err(USAGE.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

const USAGE: &str = "usage: cargo xtask <realdata | fixtures check|regen | bench [--quick] [--json FILE] | fuzz --seconds N | quality [--scenes N] [--hold-scenes N] [--holds-only] [--write] | tiles [--points N] [--tile M] | copc [--keep DIR] | ros2 | docs [--write]>";

/// The workspace root (parent of this crate's directory).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `../shared/data` beside the workspace, or `$GTD_DATA_DIR`.
pub fn data_dir() -> PathBuf {
    std::env::var_os("GTD_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared/data"))
}

/// Runs a command in the workspace root, failing on a non-zero exit.
pub fn run_cmd(cmd: &mut Command) -> Result<(), String> {
    let shown = format!("{cmd:?}");
    eprintln!("xtask: running {shown}");
    let status = cmd
        .current_dir(workspace_root())
        .status()
        .map_err(|e| format!("{shown}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{shown} failed with {status}"))
    }
}

/// `cargo` as invoked by this xtask.
pub fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}
