//! The arguments of `gtd detect` (cloud, depth-rig and bag inputs) and what they resolve to:
//! the effective config with the source of every value, the pipeline, the input files. Shared
//! by [`crate::detect`] and [`crate::bag_cmd`], which run them.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use gtd_pipeline::{
    CloudKindName, Config, Criterion, MaskModel, Method, OrientationMode, Pipeline,
};

use gtd_report::MapFrame;

use crate::{parse_vec3, CliError, OnOff};

/// Arguments of `gtd detect`.
#[derive(Debug, Args)]
#[command(
    after_help = "Outputs (in DIR, default ./gtd-out): graspability_map.ply, graspable_points.csv, \
report.json, curvature_map.ply, targets.csv, targets.json; with --export-voxels voxels.csv and voxels.json; \
with --png the rendered images; with --html view.html.\n\nMethods: `gtd` (default) fixes the thesis's method-level defects (frame never upside down, \
ground from a local ground surface, bounded interpolation); `thesis` is the thesis's algorithm bit for bit. \
See docs/METHOD.md, section Method gtd.\n\nExample:\n  gtd detect ../shared/data/artificial_rocks.pcd --preset scenario4-prescan -o out/"
)]
pub struct DetectArgs {
    /// Input point cloud (.pcd, .ply, .las or .laz) or ROS 2 bag (a folder with metadata.yaml,
    /// a .mcap or a .db3 file). Omit when using --depth.
    #[arg(value_name = "CLOUD|BAG", required_unless_present_any = ["rig", "depth"])]
    pub cloud: Option<PathBuf>,
    /// Camera rig file (TOML) for depth-image input (default DIR/rig.toml of --depth, as
    /// `gtd simulate --rig` writes it); needs --depth.
    #[arg(long, requires = "depth", value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Directory holding one 16-bit PNG per camera of the rig (and, without --rig, rig.toml).
    #[arg(long, value_name = "DIR")]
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
    pub model: Option<MaskModel>,
    /// Voxel size in metres.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub voxel_size: Option<f64>,
    /// Threshold of solid voxels (TSV) for the penalty.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub tsv: Option<i64>,
    /// Void layers above the pivot (H_add).
    #[arg(long, value_name = "N")]
    pub h_add: Option<usize>,
    /// Interpolate occluded areas (Delaunay).
    #[arg(long, value_enum, value_name = "on|off")]
    pub interpolate: Option<OnOff>,
    /// Terrain-frame z \[m\] below which voxels are ground.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub ground_threshold: Option<f64>,
    /// G_P at or above which a voxel counts as graspable.
    #[arg(long, value_name = "G", allow_negative_numbers = true)]
    pub threshold: Option<f64>,
    /// Method: `gtd` (default: robust, motion-invariant frame, ground surface, bounded
    /// interpolation) or `thesis` (the thesis's algorithm bit for bit). See docs/METHOD.md.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// "Up" direction in the input frame, used to orient the terrain frame (forces the up rule).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<[f64; 3]>,
    /// Sensor position in the input frame (forces the viewpoint rule, Eq. 2-16: z_T toward it).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub viewpoint: Option<[f64; 3]>,
    /// Method gtd: what the cloud is — a world-frame map (z_T by the up hint, never upside
    /// down) or a sensor-frame cloud (origin = sensor); `auto` decides from the cloud and
    /// reports why in report.json.
    #[arg(long, value_enum, value_name = "KIND")]
    pub cloud_kind: Option<CloudKindName>,
    /// Method gtd: voxels at most this far above the local ground surface are ground, in metres
    /// (default: a third of the gripper's closing height, 0.03 m for SCAR-E).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub ground_clearance: Option<f64>,
    /// Frame of the coordinates written to the maps.
    #[arg(long, value_enum, default_value = "input")]
    pub frame: MapFrame,
    /// Which points feed the targets.
    #[arg(long, value_enum)]
    pub criterion: Option<Criterion>,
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
    /// Most points (or depth pixels of a rig) accepted, checked from the file header before
    /// anything is decoded. The default, 44,739,242, is what fits in the 1 GiB the default cell
    /// budget allows (24 bytes a point).
    #[arg(long, value_name = "N", default_value_t = gtd_io::DEFAULT_MAX_POINTS)]
    pub max_points: usize,
    /// Cut the map into square tiles of this side in metres (rounded to whole voxels), run
    /// them one by one with a halo and stitch one map and one target list (method gtd, no
    /// interpolation; docs/METHOD.md "Tiles"). The input is streamed: PCD, PLY, LAS and LAZ
    /// are read in chunks and spilled into tile files; a COPC file is read by its octree,
    /// each tile decoding only the nodes whose points reach it (same result).
    #[arg(long, value_name = "M")]
    pub tile: Option<f64>,
    /// Halo around each tile in metres, or `auto`: the smallest halo that keeps each tile's
    /// interior equal to the untiled run, derived from the config.
    #[arg(long, value_name = "auto|M", default_value = "auto", requires = "tile")]
    pub halo: String,
    /// With --tile: refuse a tile size whose estimated working set exceeds this many bytes
    /// (suffixes K, M, G: powers of 1024), checked before any tile runs.
    #[arg(long, value_name = "BYTES", requires = "tile")]
    pub max_memory: Option<String>,
    /// No progress or summary on stderr/stdout.
    #[arg(short, long)]
    pub quiet: bool,
    /// Options for a bag input.
    #[command(flatten)]
    pub bag: BagArgs,
}

/// Bytes a tile needs per point of its read box (gtd-tiles' estimate, docs/METHOD.md "Tiles").
pub const TILE_BYTES_PER_POINT: u64 = gtd_tiles::TILE_BYTES_PER_POINT;

/// Parses `--max-memory`: a byte count with an optional K, M or G suffix (powers of 1024).
pub fn parse_bytes(text: &str) -> Result<u64, CliError> {
    let t = text.trim();
    let (digits, unit) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => (&t[..i], c.to_ascii_uppercase()),
        _ => (t, 'B'),
    };
    let scale: u64 = match unit {
        'B' => 1,
        'K' => 1 << 10,
        'M' => 1 << 20,
        'G' => 1 << 30,
        _ => {
            return Err(CliError::Usage(format!(
                "--max-memory: unknown unit in `{text}` (use K, M or G)"
            )))
        }
    };
    let value: f64 = digits
        .trim()
        .parse()
        .map_err(|_| CliError::Usage(format!("--max-memory: `{text}` is not a size")))?;
    if !(value.is_finite() && value > 0.0) {
        return Err(CliError::Usage(format!(
            "--max-memory: `{text}` must be positive"
        )));
    }
    Ok((value * scale as f64).min(u64::MAX as f64) as u64)
}

/// The config before command-line options: `--preset` (or the config file's `preset` key),
/// then the config file's keys; the defaults when neither is given. A gripper preset name in
/// any case (`SCAR-E`) becomes the canonical one.
pub fn base_config(config: Option<&Path>, preset: Option<&str>) -> Result<Config, CliError> {
    let mut c = base_config_as_written(config, preset)?;
    canonical_gripper_name(&mut c);
    Ok(c)
}

/// Gripper names ignore case (the README writes SCAR-E); the config keeps the canonical one, so
/// everything keyed by the name (per-gripper defaults) sees it.
fn canonical_gripper_name(c: &mut Config) {
    if let Some(name) = gtd_mask::preset_name(&c.gripper.preset) {
        c.gripper.preset = name.to_string();
    }
}

fn base_config_as_written(config: Option<&Path>, preset: Option<&str>) -> Result<Config, CliError> {
    match (config, preset) {
        (Some(path), preset) => {
            let text = gtd_io::read_regular_text(path).map_err(CliError::io)?;
            Config::from_toml_with_preset(&text, preset).map_err(|e| CliError::file(path, e))
        }
        (None, Some(p)) => {
            gtd_pipeline::preset(p).map_err(|e| CliError::Usage(format!("--preset: {e}")))
        }
        (None, None) => Ok(Config::default()),
    }
}

/// Where each per-gripper setting of the effective config came from (report.json
/// `config_sources`): `preset NAME`, `gripper NAME`, `config FILE` or `flag --NAME`; the derived
/// values (`ground.clearance`, `curvature.radius`) say so when unset.
pub type ConfigSources = std::collections::BTreeMap<String, String>;

/// The dotted keys a TOML config file sets (`grid.voxel_size`, …); empty when unreadable (the
/// config parser reports that).
fn keys_in_config_file(path: &Path) -> std::collections::BTreeSet<String> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut std::collections::BTreeSet<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            if let toml::Value::Table(inner) = v {
                walk(&key, inner, out);
            }
            out.insert(key);
        }
    }
    let mut out = std::collections::BTreeSet::new();
    if let Some(table) = gtd_io::read_regular_text(path)
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
    {
        walk("", &table, &mut out);
    }
    out
}

/// Builds the effective config: the preset (`--preset`, or the config file's `preset` key),
/// then the settings of the gripper (`--gripper` or the config file's `gripper.preset`) where
/// it is not the preset's own, then the config file's keys, then the command-line options.
pub fn effective_config(a: &DetectArgs) -> Result<Config, CliError> {
    effective_config_with_sources(a).map(|(c, _)| c)
}

/// As [`effective_config`], with where each per-gripper setting came from.
pub fn effective_config_with_sources(a: &DetectArgs) -> Result<(Config, ConfigSources), CliError> {
    let mut c = base_config(a.config.as_deref(), a.preset.as_deref())?;
    let file_keys = a
        .config
        .as_deref()
        .map(keys_in_config_file)
        .unwrap_or_default();
    let file_label = a
        .config
        .as_deref()
        .map(|p| format!("config {}", p.display()))
        .unwrap_or_default();
    let flags: [(&str, bool, &str); 3] = [
        (
            "grid.voxel_size",
            a.voxel_size.is_some(),
            "flag --voxel-size",
        ),
        ("matching.tsv", a.tsv.is_some(), "flag --tsv"),
        ("gripper.h_add", a.h_add.is_some(), "flag --h-add"),
    ];
    let mut sources = ConfigSources::new();
    let preset_label = format!("preset {}", c.preset);
    for key in gtd_pipeline::GRIPPER_DEFAULT_KEYS {
        let label = if file_keys.contains(key) {
            &file_label
        } else {
            &preset_label
        };
        sources.insert(key.into(), label.clone());
    }
    let gripper_chosen = a.gripper.is_some() || file_keys.contains("gripper.preset");
    if gripper_chosen && (a.gripper.is_some() || c.gripper.params.is_none()) {
        let name = a
            .gripper
            .clone()
            .unwrap_or_else(|| c.gripper.preset.clone());
        let explicit = |key: &str| file_keys.contains(key);
        for key in c.select_gripper(&name, explicit) {
            sources.insert(key.into(), format!("gripper {}", c.gripper.preset));
        }
    }
    sources.insert(
        "gripper.preset".into(),
        match (&a.gripper, file_keys.contains("gripper.preset")) {
            (Some(_), _) => "flag --gripper".into(),
            (None, true) => file_label.clone(),
            (None, false) => preset_label.clone(),
        },
    );
    for (key, given, label) in flags {
        if given {
            sources.insert(key.into(), label.into());
        }
    }
    canonical_gripper_name(&mut c);
    if let Some(m) = a.model {
        // `--model` picks the family; the config's `exclude_outside` is kept.
        c.gripper.model = m.with_exclude_outside(c.gripper.model.exclude_outside());
    }
    if let Some(v) = a.voxel_size {
        c.grid.voxel_size = v;
    }
    if let Some(v) = a.tsv {
        c.matching.tsv = v;
    }
    if let Some(v) = a.h_add {
        c.gripper.h_add = v;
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
    if let Some(m) = a.method {
        c.method = m;
    }
    if let Some(up) = a.up {
        c.orientation.up = up;
        c.orientation.mode = OrientationMode::UpHint;
    }
    if let Some(v) = a.viewpoint {
        c.orientation.viewpoint = v;
        c.orientation.mode = OrientationMode::Viewpoint;
    }
    if let Some(k) = a.cloud_kind {
        c.orientation.kind = k;
    }
    if let Some(v) = a.ground_clearance {
        c.ground.clearance = Some(v);
    }
    if let Some(cr) = a.criterion {
        c.curvature.criterion = cr;
    }
    sources.insert(
        "ground.clearance".into(),
        match (a.ground_clearance, file_keys.contains("ground.clearance")) {
            (Some(_), _) => "flag --ground-clearance".into(),
            (None, true) => file_label.clone(),
            (None, false) => "derived: H_c / 3 of the gripper".into(),
        },
    );
    sources.insert(
        "curvature.radius".into(),
        if file_keys.contains("curvature.radius") {
            file_label.clone()
        } else if c.method == gtd_pipeline::Method::Thesis {
            "method thesis (0.09 m)".into()
        } else {
            format!("gripper {}", c.gripper.preset)
        },
    );
    c.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    Ok((c, sources))
}

/// The pipeline of the effective config, with the `--mask-csv` mask if given, and where its
/// per-gripper settings came from; checks `--png-size` when `--png` is on.
pub fn build_pipeline(a: &DetectArgs) -> Result<(Pipeline, ConfigSources), CliError> {
    let (config, sources) = effective_config_with_sources(a)?;
    if a.png {
        gtd_report::pictures::check_png_size(a.png_size)
            .map_err(|e| CliError::Usage(format!("--png-size: {e}")))?;
    }
    let pipeline = match &a.mask_csv {
        Some(path) => {
            let text = gtd_io::read_regular_text(path).map_err(CliError::io)?;
            let mask = gtd_mask::GripperMask::from_voxel_csv(&text, config.gripper.h_add)
                .map_err(|e| CliError::file(path, e))?;
            Pipeline::with_mask(config, mask)?
        }
        None => Pipeline::new(config)?,
    };
    Ok((pipeline, sources))
}

/// The input files of a run (no output may overwrite one).
pub(crate) fn input_files(a: &DetectArgs) -> Vec<PathBuf> {
    let mut inputs: Vec<PathBuf> = [&a.cloud, &rig_path(a), &a.config, &a.mask_csv]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    if let Some(dir) = &a.depth {
        inputs.push(dir.clone());
    }
    inputs
}

/// Name of the rig file `--depth DIR` reads when `--rig` is not given.
pub const DEFAULT_RIG_FILE: &str = "rig.toml";

/// The rig file of a depth-image run: `--rig`, or `DIR/rig.toml` of `--depth DIR`.
pub fn rig_path(a: &DetectArgs) -> Option<PathBuf> {
    a.rig
        .clone()
        .or_else(|| a.depth.as_ref().map(|d| d.join(DEFAULT_RIG_FILE)))
}

/// ROS 2 distribution on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum DistroArg {
    /// Humble Hawksbill.
    Humble,
    /// Jazzy Jalisco.
    #[default]
    Jazzy,
}

/// The options of `gtd detect` that apply to a bag input.
#[derive(Debug, Args, Default)]
#[command(
    next_help_heading = "ROS 2 bag input (BAG: a folder with metadata.yaml, a .mcap or a .db3)"
)]
pub struct BagArgs {
    /// PointCloud2 topic to read; omitted: the bag's only PointCloud2 topic.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// Detect every N-th message of the topic (after --start/--end).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Skip messages logged earlier than T seconds after the bag's first message.
    #[arg(long, value_name = "T")]
    pub start: Option<f64>,
    /// Skip messages logged later than T seconds after the bag's first message.
    #[arg(long, value_name = "T")]
    pub end: Option<f64>,
    /// Write the results as ROS 2 messages into this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    pub mcap_out: Option<PathBuf>,
    /// Also write the usual map files (graspability_map.ply, …, and with --png / --html the
    /// pictures) of the last message into DIR.
    #[arg(long)]
    pub maps: bool,
    /// Also publish the curvature map on /gtd/curvature_map.
    #[arg(long)]
    pub curvature_topic: bool,
    /// ROS 2 distribution whose message definitions the output schemas follow.
    #[arg(long, value_enum, default_value = "jazzy")]
    pub ros_distro: DistroArg,
}

impl BagArgs {
    /// Refuses bag options given with an input that is not a bag.
    pub fn check_unused(&self) -> Result<(), CliError> {
        let given = [
            ("--topic", self.topic.is_some()),
            ("--every", self.every != 1),
            ("--start", self.start.is_some()),
            ("--end", self.end.is_some()),
            ("--mcap-out", self.mcap_out.is_some()),
            ("--maps", self.maps),
            ("--curvature-topic", self.curvature_topic),
        ];
        match given.iter().find(|(_, set)| *set) {
            Some((flag, _)) => Err(CliError::Usage(format!(
                "{flag} needs a ROS 2 bag input (a folder with metadata.yaml, a .mcap or a .db3 file)"
            ))),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use clap::Parser;

    fn parse(extra: &[&str]) -> DetectArgs {
        let argv = ["gtd", "detect", "cloud.ply"].iter().chain(extra);
        match crate::Cli::try_parse_from(argv).unwrap().command {
            crate::Command::Detect(a) => *a,
            other => panic!("not detect: {other:?}"),
        }
    }

    #[test]
    fn model_option_takes_the_mask_crates_type_and_keeps_the_config_option() {
        assert_eq!(
            effective_config(&parse(&["--model", "cylindrical"]))
                .unwrap()
                .gripper
                .model,
            MaskModel::Cylindrical {
                exclude_outside: false
            }
        );
        assert_eq!(
            effective_config(&parse(&["--model", "thesis"]))
                .unwrap()
                .gripper
                .model,
            MaskModel::Thesis
        );
        // Only the families are command-line values, as before.
        assert!(crate::Cli::try_parse_from(["gtd", "detect", "c.ply", "--model", "cone"]).is_err());
        assert!(crate::Cli::try_parse_from([
            "gtd",
            "detect",
            "c.ply",
            "--model",
            "cylindrical-exclude"
        ])
        .is_err());
        // `--model cylindrical` over a config that excludes keeps the exclusion.
        let path = std::env::temp_dir().join(format!("gtd-model-{}.toml", std::process::id()));
        std::fs::write(
            &path,
            "[gripper]\nmodel = \"cylindrical\"\nexclude_outside = true\n",
        )
        .unwrap();
        let config = path.to_str().unwrap();
        let c = effective_config(&parse(&["--config", config, "--model", "cylindrical"]));
        let t = effective_config(&parse(&["--config", config, "--model", "thesis"]));
        std::fs::remove_file(&path).unwrap();
        assert!(c.unwrap().gripper.model.exclude_outside());
        assert_eq!(t.unwrap().gripper.model, MaskModel::Thesis);
    }

    #[test]
    fn up_and_viewpoint_set_the_plane_crates_orientation_mode() {
        let c = effective_config(&parse(&["--up", "0,0,1"])).unwrap();
        assert_eq!(c.orientation.mode, OrientationMode::UpHint);
        let c = effective_config(&parse(&["--viewpoint", "1,2,3"])).unwrap();
        assert_eq!(c.orientation.mode, OrientationMode::Viewpoint);
        assert_eq!(c.orientation.viewpoint, [1.0, 2.0, 3.0]);
    }
}
