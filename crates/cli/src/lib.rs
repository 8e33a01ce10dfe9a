//! `gtd` — graspable target detection for climbing robots (SRL-GTD), on the command line.
//!
//! The binary `gtd` is [`main_entry`]. The CLI only parses arguments and calls the libraries:
//! the outputs (report, maps, pictures, the all-or-nothing commit) are `gtd-report`.
//!
//! Exit status: 0 success, 1 input or processing error, 2 usage error. Every error names the
//! file, field or parameter at fault.

pub mod bag_cmd;
pub mod depth_input;
pub mod detect;
pub mod detect_args;
pub mod error;
pub mod eval_cmd;
pub mod mask_cmd;
#[cfg(feature = "ros2")]
pub mod node_cmd;
pub mod presets_cmd;
pub mod progress;
pub mod render_cmd;
pub mod scenario;
pub mod tiled;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

pub use error::CliError;

/// Graspable target detection for legged climbing robots: point cloud in, Graspability Map and
/// ranked grasp targets out (thesis "Graspable Target Detection for Hexapod Robots", SRL-GTD).
#[derive(Debug, Parser)]
#[command(name = "gtd", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Detect graspable points and targets in a point cloud (.pcd, .ply, .las, .laz) or a ROS 2 bag.
    Detect(Box<detect_args::DetectArgs>),
    /// Print the gripper mask for a gripper and voxel size.
    Mask(mask_cmd::MaskArgs),
    /// Evaluate a graspability map (or a score table) against field-test labels: ROC, AUC, accuracy.
    Eval(eval_cmd::EvalArgs),
    /// Run the built-in demo: the primitive-shape scene of the thesis, end to end.
    Demo(scenario::DemoArgs),
    /// Make synthetic input: a sampled cloud, or a simulated camera rig's depth images.
    Simulate(scenario::SimulateArgs),
    /// Render a map directory as PNG images (top and oblique views, curvature map).
    Render(render_cmd::RenderArgs),
    /// Write a self-contained interactive 3-D HTML viewer of a map directory.
    View(render_cmd::ViewArgs),
    /// List the parameter presets of the thesis (Tab. 2-1), with the settings each method uses.
    Presets,
    /// Run as a live ROS 2 node over DDS: PointCloud2 in, maps, targets, poses and TF out.
    #[cfg(feature = "ros2")]
    Node(Box<node_cmd::NodeArgs>),
    /// Print a complete TOML config to start from: every key, each with a one-line comment.
    Config(ConfigArgs),
}

/// Arguments of `gtd config`.
#[derive(Debug, clap::Args)]
struct ConfigArgs {
    /// Preset to start from.
    #[arg(long, default_value = gtd_pipeline::DEFAULT_PRESET)]
    preset: String,
    /// Gripper preset (scar-e, hubrobo, limbero), with the settings it brings, as
    /// `gtd detect --gripper` sets them.
    #[arg(long, value_name = "NAME")]
    gripper: Option<String>,
    /// Method the config is for.
    #[arg(long, value_enum)]
    method: Option<gtd_pipeline::Method>,
}

/// The config `gtd config` prints: the preset, then the gripper's settings, then the method.
fn config_of(a: &ConfigArgs) -> Result<gtd_pipeline::Config, CliError> {
    let mut c =
        gtd_pipeline::preset(&a.preset).map_err(|e| CliError::Usage(format!("--preset: {e}")))?;
    if let Some(name) = &a.gripper {
        c.select_gripper(name, |_| false);
        c.gripper_params()
            .map_err(|e| CliError::Usage(format!("--gripper: {e}")))?;
    }
    if let Some(m) = a.method {
        c.method = m;
    }
    c.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(c)
}

/// `on` / `off` switches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

/// A panic inside `las` / `laz` decoding or `mcap` parsing is caught (gtd-io, gtd-ros) and
/// reported as an error naming the file; without this hook the default one would print a panic
/// message before it.
fn quiet_panics_of_handled_decoding() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !(gtd_io::decoder_panic_is_handled() || gtd_ros::mcap_read::parser_panic_is_handled()) {
            default(info);
        }
    }));
}

/// Parses the command line, runs the command, prints any error; the process exit code.
pub fn main_entry() -> ExitCode {
    quiet_panics_of_handled_decoding();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(args) => detect::run(&args),
        Command::Mask(args) => mask_cmd::run(&args),
        Command::Eval(args) => eval_cmd::run(&args),
        Command::Demo(args) => scenario::run_demo(&args),
        Command::Render(args) => render_cmd::run_render(&args),
        Command::View(args) => render_cmd::run_view(&args),
        Command::Simulate(args) => scenario::run_simulate(&args),
        #[cfg(feature = "ros2")]
        Command::Node(args) => node_cmd::run(&args),
        Command::Presets => {
            print!("{}", presets_cmd::text());
            Ok(())
        }
        Command::Config(args) => config_of(&args).map(|c| print!("{}", c.to_annotated_toml())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gtd: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Parses `X,Y,Z`.
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers X,Y,Z, got `{s}`"
        ));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        let x: f64 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
        if !x.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
        *slot = x;
    }
    Ok(v)
}

/// `n` and the noun, plural unless `n` is 1: `counted(1, "target")` is `1 target`.
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A path argument.
pub type PathArg = PathBuf;

#[cfg(test)]
mod tests {
    #[test]
    fn counts_are_singular_only_for_one() {
        assert_eq!(super::counted(1, "target"), "1 target");
        assert_eq!(super::counted(0, "target"), "0 targets");
        assert_eq!(super::counted(36, "voxel"), "36 voxels");
    }
}
