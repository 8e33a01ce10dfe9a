//! `gtd node` (cargo feature `ros2`): a live ROS 2 node over DDS, see the `gtd-node` crate.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Args;
use gtd_node::{Event, Node, NodeOptions};
use gtd_pipeline::{CloudKindName, Config, Method, OrientationMode, Pipeline};

use crate::CliError;

/// Arguments of `gtd node`.
#[derive(Debug, Args)]
#[command(
    after_help = "Subscribes --input (sensor_msgs/PointCloud2) and publishes ~/graspability_map (PointCloud2), \
~/targets (MarkerArray), ~/target_poses (PoseArray), /tf (input frame -> gtd_terrain) and /diagnostics \
(DiagnosticArray, once a second), stamped with the input's header. The domain is ROS_DOMAIN_ID; \
ROS_LOCALHOST_ONLY=1 keeps it on the loopback interface. Announced on ros_discovery_info (ros2 node list); \
every `gtd config` key is a parameter (ros2 param list/get/set /gtd; a set is validated as a config file \
and applies from the next frame). Stops cleanly on SIGINT/SIGTERM.\n\nExample:\n  \
ROS_DOMAIN_ID=0 gtd node --preset scenario4-prescan --input /merged_cloud"
)]
pub struct NodeArgs {
    /// Input topic (sensor_msgs/msg/PointCloud2).
    #[arg(long, default_value = "/points", value_name = "TOPIC")]
    pub input: String,
    /// Subscribe reliably (default: the sensor-data QoS, best effort, keep last 5).
    #[arg(long)]
    pub reliable: bool,
    /// Node name (`~` in the output topics).
    #[arg(long, default_value = "gtd", value_name = "NAME")]
    pub name: String,
    /// Node namespace.
    #[arg(long, default_value = "/", value_name = "NS")]
    pub namespace: String,
    /// Parameter preset (thesis Tab. 2-1); see `gtd presets`.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// TOML config file (see `gtd config`); command-line options override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Method: `gtd` (default) or `thesis`.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Method gtd: what the cloud is (world-frame map, sensor-frame cloud, or auto).
    #[arg(long, value_enum, value_name = "KIND")]
    pub cloud_kind: Option<CloudKindName>,
    /// "Up" direction in the input frame (forces the up rule).
    #[arg(long, value_name = "X,Y,Z", value_parser = crate::parse_vec3, allow_hyphen_values = true)]
    pub up: Option<[f64; 3]>,
    /// ROS 2 parameter file (`/**: ros__parameters:` or the node's name), applied over the
    /// preset, --config and the options above, as `--ros-args --params-file` does.
    #[arg(long, value_name = "FILE.yaml")]
    pub params_file: Option<PathBuf>,
    /// ROS 2 distribution of the peers: the `ros_discovery_info` layout (`ros2 node list`).
    #[arg(long, value_enum, default_value = "jazzy")]
    pub ros_distro: crate::detect_args::DistroArg,
    /// No per-frame log lines (drops, errors and diagnostics are still logged).
    #[arg(short, long)]
    pub quiet: bool,
}

/// The config of `gtd node`: preset, then config file, then options (as `gtd detect`).
pub fn node_config(a: &NodeArgs) -> Result<Config, CliError> {
    let mut c = crate::detect_args::base_config(a.config.as_deref(), a.preset.as_deref())?;
    if let Some(m) = a.method {
        c.method = m;
    }
    if let Some(k) = a.cloud_kind {
        c.orientation.kind = k;
    }
    if let Some(up) = a.up {
        c.orientation.up = up;
        c.orientation.mode = OrientationMode::UpHint;
    }
    c.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(c)
}

/// The pipeline of `gtd node`: [`node_config`], then `--params-file` on top (validated as a
/// whole, as a config file).
pub fn node_pipeline(a: &NodeArgs) -> Result<Pipeline, CliError> {
    let config = node_config(a)?;
    let Some(path) = &a.params_file else {
        return Ok(Pipeline::new(config)?);
    };
    let shown = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("reading {shown}: {e}")))?;
    let params = gtd_node::params::from_params_file(&text, &a.name, &a.namespace)
        .map_err(|e| CliError::Usage(format!("{shown}: {e}")))?;
    gtd_node::params::Parameters::new(config)
        .with_file_values(&params)
        .map(|(_, pipeline)| pipeline)
        .map_err(|e| CliError::Usage(format!("{shown}: {e}")))
}

fn env_flag(name: &str) -> bool {
    std::env::var(name).is_ok_and(|v| v.trim() == "1" || v.eq_ignore_ascii_case("true"))
}

/// Runs `gtd node` until SIGINT or SIGTERM.
pub fn run(a: &NodeArgs) -> Result<(), CliError> {
    let pipeline = node_pipeline(a)?;
    let domain = std::env::var("ROS_DOMAIN_ID").ok();
    let distro = match a.ros_distro {
        crate::detect_args::DistroArg::Humble => gtd_ros::RosDistro::Humble,
        crate::detect_args::DistroArg::Jazzy => gtd_ros::RosDistro::Jazzy,
    };
    let options = NodeOptions {
        name: a.name.clone(),
        namespace: a.namespace.clone(),
        domain_id: gtd_node::domain_id_from_env(domain.as_deref())
            .map_err(|e| CliError::Usage(e.to_string()))?,
        input: a.input.clone(),
        reliable: a.reliable,
        // ROS 2 Humble's switch; Jazzy's ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST too.
        loopback_only: env_flag("ROS_LOCALHOST_ONLY")
            || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").is_ok_and(|v| v == "LOCALHOST"),
        ros_distro: distro,
        ..NodeOptions::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| CliError::Input(format!("installing the signal handler: {e}")))?;
    }
    let node = Node::new(options).map_err(|e| CliError::Usage(e.to_string()))?;
    let t = node.topics().clone();
    eprintln!(
        "gtd node: domain {}, subscribed {} ({}), publishing {}, {}, {}, {} and {}",
        node.domain_id(),
        t.input,
        if a.reliable {
            "reliable"
        } else {
            "sensor data QoS"
        },
        t.map,
        t.targets,
        t.poses,
        t.tf,
        t.diagnostics
    );
    let g = node.graph();
    eprintln!(
        "gtd node: announced on ros_discovery_info ({} layout) as {}{}{} with {} reader(s) and {} writer(s)",
        distro.name(),
        a.namespace,
        if a.namespace.ends_with('/') { "" } else { "/" },
        a.name,
        g.node_entities_info_seq.iter().map(|n| n.reader_gid_seq.len()).sum::<usize>(),
        g.node_entities_info_seq.iter().map(|n| n.writer_gid_seq.len()).sum::<usize>(),
    );
    let quiet = a.quiet;
    let stats = node
        .run(pipeline, &stop, |e| log_event(e, quiet))
        .map_err(|e| CliError::Input(e.to_string()))?;
    eprintln!(
        "gtd node: stopped: {} frames received, {} processed, {} dropped, {} malformed, {} refused; latency mean {:.1} ms, max {:.1} ms",
        stats.received,
        stats.processed,
        stats.dropped,
        stats.malformed,
        stats.failed,
        stats.mean_latency_ms(),
        stats.max_latency_ms
    );
    Ok(())
}

fn log_event(e: &Event, quiet: bool) {
    let stamp =
        |h: &gtd_node::Header| format!("{}.{:09} `{}`", h.stamp.sec, h.stamp.nanosec, h.frame_id);
    match e {
        Event::Frame {
            header,
            points,
            targets,
            detect_ms,
            latency_ms,
        } if !quiet => eprintln!(
            "gtd node: frame {}: {points} points, {targets} targets, detect {detect_ms:.1} ms, latency {latency_ms:.1} ms",
            stamp(header)
        ),
        Event::Frame { .. } => {}
        Event::Dropped { header } => eprintln!(
            "gtd node: dropped frame {} (a newer one arrived first)",
            stamp(header)
        ),
        Event::Malformed { error } => eprintln!("gtd node: skipped a malformed message: {error}"),
        Event::Failed { header, error } => {
            eprintln!("gtd node: frame {} failed: {error}", stamp(header))
        }
        Event::Diagnostics(_) => {}
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        a: NodeArgs,
    }

    fn args(v: &[&str]) -> NodeArgs {
        Wrap::try_parse_from(std::iter::once("node").chain(v.iter().copied()))
            .unwrap()
            .a
    }

    #[test]
    fn the_config_is_the_preset_with_the_options_on_top() {
        let a = args(&["--preset", "scenario3-prescan", "--method", "thesis"]);
        let c = node_config(&a).unwrap();
        let p = gtd_pipeline::preset("scenario3-prescan").unwrap();
        assert_eq!(
            c.matching.graspability_threshold,
            p.matching.graspability_threshold
        );
        assert_eq!(c.method, Method::Thesis);
        assert_eq!(a.input, "/points");
        assert!(!a.reliable);
    }

    #[test]
    fn a_params_file_goes_over_the_preset_and_is_validated() {
        let dir = std::env::temp_dir().join(format!("gtd-node-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.yaml");
        std::fs::write(
            &good,
            "/**:\n  ros__parameters:\n    matching:\n      tsv: 90\n",
        )
        .unwrap();
        let bad = dir.join("bad.yaml");
        std::fs::write(&bad, "gtd:\n  ros__parameters:\n    grid.voxel_size: 0\n").unwrap();
        let g = good.to_str().unwrap();
        let p = node_pipeline(&args(&[
            "--preset",
            "scenario4-prescan",
            "--params-file",
            g,
        ]))
        .unwrap();
        assert_eq!(p.config().matching.tsv, 90);
        let e = node_pipeline(&args(&["--params-file", bad.to_str().unwrap()])).unwrap_err();
        assert!(
            e.to_string().contains("voxel_size") && e.to_string().contains("bad.yaml"),
            "{e}"
        );
        assert_eq!(e.exit_code(), 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn an_unknown_preset_is_a_usage_error_naming_it() {
        let e = node_config(&args(&["--preset", "nope"])).unwrap_err();
        assert!(e.to_string().contains("nope"), "{e}");
        assert_eq!(e.exit_code(), 2);
    }
}
