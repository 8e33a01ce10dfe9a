//! `cargo xtask ros2`: `gtd node` against Eclipse Cyclone DDS (the Python `cyclonedds`
//! package) on the loopback interface, `crates/node/tests/interop/cyclone_peer.py`.
//!
//! The Python interpreter is `$GTD_ROS2_PYTHON`, else `target/ros2-venv/bin/python` (`.ci/run`
//! creates it: `python3 -m venv target/ros2-venv && target/ros2-venv/bin/pip install cyclonedds
//! numpy`). The binary is `$GTD_BIN`, else the release build of `gtd-cli` (feature `ros2` is on
//! by default). Real data: one small cloud of `../shared/data`.

use std::path::PathBuf;
use std::process::Command;

use crate::{cargo, data_dir, run_cmd, workspace_root};

/// The cloud published (72,930 points, 35 targets) and its preset (as `cargo xtask realdata`).
const CLOUD: &str = "artificial_rocks.pcd";
const PRESET: &str = "scenario4-prescan";

/// Runs the interoperability test.
pub fn run(_args: &[String]) -> Result<(), String> {
    let cloud = data_dir().join(CLOUD);
    if !cloud.exists() {
        if std::env::var_os("CI").is_some() {
            return Err(format!(
                "{} missing (required when CI is set)",
                cloud.display()
            ));
        }
        println!("ros2: SKIPPED — no {} (set GTD_DATA_DIR)", cloud.display());
        return Ok(());
    }
    let root = workspace_root();
    let python = std::env::var_os("GTD_ROS2_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/ros2-venv/bin/python"));
    if !python.exists() {
        return Err(format!(
            "{} missing: python3 -m venv target/ros2-venv && target/ros2-venv/bin/pip install cyclonedds numpy (or set GTD_ROS2_PYTHON)",
            python.display()
        ));
    }
    let gtd = match std::env::var_os("GTD_BIN") {
        Some(bin) => PathBuf::from(bin),
        None => {
            run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
            root.join("target/release/gtd")
        }
    };
    let work = std::env::temp_dir().join(format!("gtd-ros2-{}", std::process::id()));
    // A domain of its own, so that parallel runs (and a ROS 2 system on domain 0) stay apart.
    let domain = 100 + std::process::id() % 100;
    let mut cmd = Command::new(&python);
    cmd.arg(root.join("crates/node/tests/interop/cyclone_peer.py"))
        .arg("--gtd")
        .arg(&gtd)
        .arg("--cloud")
        .arg(&cloud)
        .args(["--preset", PRESET, "--work"])
        .arg(&work)
        .env("ROS_DOMAIN_ID", domain.to_string());
    let result = run_cmd(&mut cmd);
    if result.is_ok() {
        std::fs::remove_dir_all(&work).ok();
    }
    result
}
