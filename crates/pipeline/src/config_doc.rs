//! The config as a commented TOML document (`gtd config`): every key of [`Config`], each under a
//! one-line comment saying what it is, its unit and, for an optional key, what leaving it unset
//! means. The text parses back to the same config ([`Config::from_toml`]).

use crate::config::{Config, Method};

/// Every key a config file can set, by dotted path, in the order `gtd config` prints them, with
/// its one-line description (what it is, its unit; for an optional key, what unset means).
///
/// `matching.h_add` is not listed: it moved to `gripper.h_add` and a config giving it is refused.
pub const CONFIG_KEYS: &[(&str, &str)] = &[
    (
        "preset",
        "Parameter set this config starts from (thesis Tab. 2-1, `gtd presets`); keys below override it.",
    ),
    (
        "method",
        "\"gtd\" (default: the thesis's pipeline with its method-level defects fixed) or \"thesis\" (bit for bit); docs/METHOD.md.",
    ),
    (
        "gripper.preset",
        "Gripper: \"scar-e\", \"hubrobo\" or \"limbero\" (geometry of thesis Tab. 3-2); ignored when [gripper.params] is given.",
    ),
    (
        "gripper.model",
        "Mask model of the voxel matcher: \"thesis\" (Listing A.5) or \"cylindrical\" (Sec. 5.1.1); method gtd: only the map's g_raw/ssv/gsv.",
    ),
    (
        "gripper.exclude_outside",
        "Model \"cylindrical\": leave cells outside the fingers' reach R_u,o out of SSV and GSV (Sec. 5.1.2), true/false.",
    ),
    (
        "gripper.h_add",
        "Void layers above the pivot in the mask (H_add, Sec. 3.2.4) [voxels]; method gtd: only the map's g_raw/ssv/gsv.",
    ),
    ("gripper.params.palm_diameter", "Ø_P [mm]: palm diameter."),
    (
        "gripper.params.finger_joint_diameter",
        "Ø_FJ [mm]: distance between two opposite first finger joints.",
    ),
    ("gripper.params.finger_length", "L_F [mm]: first finger segment."),
    (
        "gripper.params.spine_length",
        "L_S [mm]: last finger segment, the one carrying the spine.",
    ),
    ("gripper.params.spine_depth", "D_S [mm]: length of the spine."),
    (
        "gripper.params.opening_angle_deg",
        "θ_o [deg]: largest opening angle of a finger, from the vertical.",
    ),
    (
        "gripper.params.closing_angle_deg",
        "θ_c [deg]: largest closing angle of a finger, from the vertical.",
    ),
    (
        "gripper.params.opening_spine_radius",
        "R_os [mm]: palm centre to the furthest spine tip, gripper open.",
    ),
    (
        "gripper.params.opening_spine_depth",
        "D_os [mm]: palm plane to the spine tip, gripper open.",
    ),
    (
        "gripper.params.grasp_height",
        "H_c [mm]: closing height, spine tip to palm bottom, gripper closed.",
    ),
    ("grid.voxel_size", "Voxel edge [m]."),
    (
        "grid.cell_budget",
        "Largest voxel grid accepted [cells]; a larger one is refused before allocation.",
    ),
    (
        "matching.tsv",
        "Method thesis: threshold of solid voxels of the penalty, Eq. 3-18 [voxels]; method gtd does not use it.",
    ),
    (
        "matching.graspability_threshold",
        "G_P at or above which a voxel is graspable (0 to 1).",
    ),
    (
        "matching.ground_threshold",
        "Method thesis: terrain-frame z below which voxels are ground (zero-plane threshold) [m]; method gtd uses [ground].",
    ),
    (
        "preprocess.downsample",
        "Voxel-grid centroid downsampling at leaf = voxel size, true/false.",
    ),
    (
        "preprocess.interpolate",
        "Delaunay interpolation of occluded areas, true/false.",
    ),
    (
        "preprocess.interp_spacing",
        "Interpolation grid spacing [m]; unset: Eq. 3-5's, from the cloud (report.json `resolved`).",
    ),
    (
        "preprocess.interp_max_edge",
        "Triangles with a longer edge are not interpolated [m]; unset: no limit.",
    ),
    (
        "preprocess.interp_max_gap",
        "Method gtd: no interpolated node farther than this from a measured point [m]; unset: 6 point spacings of the cloud.",
    ),
    (
        "orientation.mode",
        "z_T of the terrain frame: \"auto\" (viewpoint rule, up hint when ill-conditioned), \"viewpoint\" or \"up\".",
    ),
    (
        "orientation.viewpoint",
        "Sensor position in the input frame [m] (the viewpoint rule, Eq. 2-16).",
    ),
    (
        "orientation.up",
        "Up direction in the input frame (any length but zero).",
    ),
    (
        "orientation.kind",
        "Method gtd: \"auto\" (decided from the cloud, reported), \"world\" (a pre-scanned map) or \"sensor\" (origin = sensor).",
    ),
    (
        "ground.clearance",
        "Method gtd: a voxel at most this far above the local ground surface is ground [m]; unset: H_c / 3 of the gripper.",
    ),
    (
        "ground.cell",
        "Method gtd: cell of the ground grid [m]; unset: 4 voxels.",
    ),
    (
        "ground.radius",
        "Method gtd: curvature radius of the rolling paraboloid [m]; bumps curved more tightly are objects, not ground.",
    ),
    (
        "ground.window",
        "Method gtd: half-width of the paraboloid's footprint [m]; objects up to twice as wide are lifted off the ground.",
    ),
    (
        "curvature.enabled",
        "Run the curvature stage and produce targets, true/false.",
    ),
    (
        "curvature.radius",
        "Neighbourhood radius of the curvature fit [m]; unset: method thesis 0.09, method gtd per gripper (Ø_FJ for custom geometry).",
    ),
    (
        "curvature.min_neighbors",
        "Fewer neighbours than this leave a point unclassified [points].",
    ),
    (
        "curvature.k_min",
        "Gaussian curvature floor of a convex peak [1/m²].",
    ),
    (
        "curvature.peak_distance",
        "Largest distance from a graspable voxel to a convex peak [m]; unset: 1.5 voxels.",
    ),
    (
        "curvature.cluster_tolerance",
        "Distance within which target voxels form one target [m]; unset: the palm diameter Ø_P.",
    ),
    (
        "curvature.criterion",
        "Voxels feeding the targets: \"combined\" (graspable near a convex peak) or \"graspability\" (graspable alone).",
    ),
    (
        "curvature.scope",
        "Where curvature is evaluated: \"all\" or \"candidates\" (near graspable voxels only: same targets, faster).",
    ),
];

/// The table holding the explicit gripper geometry.
const PARAMS_TABLE: &str = "gripper.params";

/// The heading of the printed document.
const HEADING: &str = "\
# gtd config: every key under a comment saying what it is [unit]. `gtd detect --config FILE`
# reads it; a file may give only some keys (the others come from `preset`). A `# key = value`
# line is an optional key left unset: the value shown is what gtd resolves for this config
# (uncomment it to fix the value); one in parentheses is resolved at run time (report.json
# `resolved`).

";

impl Config {
    /// The config as a complete TOML document with a one-line comment above every key (see
    /// [`CONFIG_KEYS`]); an optional key left unset is a commented-out line showing the value
    /// it resolves to. [`Config::from_toml`] of the text is this config.
    ///
    /// ```
    /// let c = gtd_pipeline::preset("scenario2").unwrap();
    /// let text = c.to_annotated_toml();
    /// assert!(text.contains("# clearance = 0.03\n"));
    /// assert_eq!(gtd_pipeline::Config::from_toml(&text).unwrap(), c);
    /// ```
    pub fn to_annotated_toml(&self) -> String {
        let Ok(toml::Value::Table(table)) = toml::Value::try_from(self) else {
            return self.to_toml();
        };
        let mut out = String::from(HEADING);
        let mut section = "";
        for &(path, doc) in CONFIG_KEYS {
            let (table_path, key) = path.rsplit_once('.').unwrap_or(("", path));
            let value = lookup(&table, path);
            if table_path != section {
                section = table_path;
                out.push('\n');
                if table_path == PARAMS_TABLE {
                    params_heading(&mut out, value.is_some());
                } else {
                    out.push_str(&format!("[{table_path}]\n"));
                }
            }
            let unset_params = table_path == PARAMS_TABLE && value.is_none();
            match (value, unset_params) {
                (Some(v), _) => out.push_str(&format!("# {doc}\n{key} = {v}\n")),
                // The unset table's keys carry their description on the line, so that the
                // block uncommented line by line is valid TOML.
                (None, true) => {
                    out.push_str(&format!("# {key} = {}  # {doc}\n", self.unset_value(path)))
                }
                (None, false) => {
                    out.push_str(&format!("# {doc}\n# {key} = {}\n", self.unset_value(path)))
                }
            }
        }
        out
    }

    /// What an optional key left unset resolves to, as shown in [`Config::to_annotated_toml`]:
    /// a TOML value when the config alone determines it, else a note in parentheses.
    fn unset_value(&self, path: &str) -> String {
        let metres = |v: f64| toml::Value::Float(v).to_string();
        let gripper = self.gripper_params().ok();
        match path {
            "ground.clearance" => self
                .ground_clearance()
                .map(metres)
                .unwrap_or_else(|_| "(H_c / 3 of the gripper)".into()),
            "ground.cell" => metres(self.ground_cell()),
            "curvature.radius" => metres(self.curvature_radius()),
            "curvature.peak_distance" => metres(1.5 * self.grid.voxel_size),
            "curvature.cluster_tolerance" => gripper
                .map(|g| metres(g.palm_diameter / 1000.0))
                .unwrap_or_else(|| "(the palm diameter)".into()),
            "preprocess.interp_spacing" => "(Eq. 3-5, from the cloud)".into(),
            "preprocess.interp_max_edge" => "(no limit)".into(),
            "preprocess.interp_max_gap" => match self.method {
                Method::Gtd => "(6 point spacings of the cloud)".into(),
                Method::Thesis => "(no bound in method thesis)".into(),
            },
            _ => match (path.strip_prefix("gripper.params."), gripper) {
                (Some(field), Some(g)) => toml::Value::try_from(g)
                    .ok()
                    .and_then(|t| t.get(field).map(ToString::to_string))
                    .unwrap_or_default(),
                _ => String::new(),
            },
        }
    }
}

/// The `[gripper.params]` heading: a table when the geometry is given, else commented out.
fn params_heading(out: &mut String, given: bool) {
    if given {
        out.push_str(
            "# Explicit gripper geometry (thesis Tab. 3-2), replacing gripper.preset.\n\
             [gripper.params]\n",
        );
    } else {
        out.push_str(
            "# Explicit gripper geometry (thesis Tab. 3-2), replacing gripper.preset; unset: the\n\
             # preset's, shown here. To give your own, uncomment the table and every key.\n\
             # [gripper.params]\n",
        );
    }
}

/// The value at dotted `path` of `table`, if present.
fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut value = table.get(parts.next()?)?;
    for part in parts {
        value = value.as_table()?.get(part)?;
    }
    Some(value)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::{preset, PRESET_NAMES};
    use std::collections::BTreeSet;

    /// Every key path of a TOML table (leaves only).
    fn leaf_paths(prefix: &str, t: &toml::Table, out: &mut BTreeSet<String>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) => leaf_paths(&path, inner, out),
                _ => {
                    out.insert(path);
                }
            }
        }
    }

    /// The key paths a printed document shows, set or commented out: `[table]` / `# [table]`
    /// headings and `key = …` / `# key = …` lines.
    fn printed_paths(text: &str) -> BTreeSet<String> {
        let mut section = String::new();
        let mut out = BTreeSet::new();
        for line in text.lines() {
            let line = line.strip_prefix("# ").unwrap_or(line).trim();
            if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = name.to_string();
            } else if let Some((key, _)) = line.split_once(" = ") {
                if key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    out.insert(if section.is_empty() {
                        key.to_string()
                    } else {
                        format!("{section}.{key}")
                    });
                }
            }
        }
        out
    }

    /// A config with every optional key set, so that serialising it shows every field.
    fn everything_set() -> Config {
        let mut c = preset("scenario1").unwrap();
        c.gripper.params = Some(gtd_mask::GripperParams::limbero());
        c.preprocess.interp_spacing = Some(0.004);
        c.preprocess.interp_max_edge = Some(0.5);
        c.preprocess.interp_max_gap = Some(0.03);
        c.ground.clearance = Some(0.02);
        c.ground.cell = Some(0.03);
        c.curvature.radius = Some(0.05);
        c.curvature.peak_distance = Some(0.01);
        c.curvature.cluster_tolerance = Some(0.06);
        c
    }

    fn serde_paths(c: &Config) -> BTreeSet<String> {
        let mut paths = BTreeSet::new();
        match toml::Value::try_from(c).unwrap() {
            toml::Value::Table(t) => leaf_paths("", &t, &mut paths),
            other => panic!("not a table: {other:?}"),
        }
        paths
    }

    #[test]
    fn every_serde_field_is_listed_once_and_printed_set_or_unset() {
        let all = serde_paths(&everything_set());
        let listed: BTreeSet<String> = CONFIG_KEYS.iter().map(|(p, _)| p.to_string()).collect();
        assert_eq!(listed.len(), CONFIG_KEYS.len(), "a key listed twice");
        assert_eq!(listed, all, "CONFIG_KEYS against Config's serde fields");
        for c in [everything_set(), preset("scenario4-prescan").unwrap()] {
            assert_eq!(printed_paths(&c.to_annotated_toml()), all);
        }
    }

    #[test]
    fn every_key_has_its_one_line_comment() {
        let doc = |path: &str| {
            CONFIG_KEYS
                .iter()
                .find(|(p, _)| *p == path)
                .map(|(_, d)| *d)
                .unwrap_or_else(|| panic!("{path} is not a listed key"))
        };
        for c in [everything_set(), Config::default()] {
            let text = c.to_annotated_toml();
            let lines: Vec<&str> = text.lines().collect();
            let mut section = String::new();
            let mut keys = 0;
            for (i, line) in lines.iter().enumerate() {
                let bare = line.strip_prefix("# ").unwrap_or(line);
                if let Some(name) = bare.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                    section = name.to_string();
                    continue;
                }
                let Some((key, rest)) = bare.split_once(" = ") else {
                    continue;
                };
                if !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    continue;
                }
                let path = if section.is_empty() {
                    key.to_string()
                } else {
                    format!("{section}.{key}")
                };
                let comment = format!("# {}", doc(&path));
                let above = i > 0 && lines[i - 1] == comment;
                let beside = rest.ends_with(&format!("  {comment}"));
                assert!(above || beside, "{path} without its comment:\n{text}");
                assert!(!doc(&path).contains('\n'));
                keys += 1;
            }
            assert_eq!(keys, CONFIG_KEYS.len());
        }
    }

    #[test]
    fn the_printed_text_loads_back_as_the_same_config() {
        let mut configs: Vec<Config> = PRESET_NAMES.iter().map(|n| preset(n).unwrap()).collect();
        configs.push(everything_set());
        for name in ["hubrobo", "limbero"] {
            let mut c = preset("scenario2").unwrap();
            c.select_gripper(name, |_| false);
            c.method = Method::Thesis;
            configs.push(c);
        }
        let mut cyl = Config::default();
        cyl.gripper.model = gtd_mask::MaskModel::Cylindrical {
            exclude_outside: true,
        };
        configs.push(cyl);
        for c in configs {
            let text = c.to_annotated_toml();
            assert_eq!(Config::from_toml(&text).unwrap(), c, "{text}");
        }
    }

    #[test]
    fn unset_keys_show_what_they_resolve_to() {
        let mut c = preset("scenario4-prescan").unwrap();
        c.select_gripper("hubrobo", |_| false);
        let text = c.to_annotated_toml();
        let shown = |key: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(&format!("# {key} = ")))
                .unwrap_or_else(|| panic!("{key} not shown unset:\n{text}"))
                .to_string()
        };
        assert_eq!(shown("radius"), "0.03", "HubRobo's curvature radius");
        assert_eq!(
            shown("clearance").parse::<f64>().unwrap(),
            c.ground_clearance().unwrap()
        );
        assert_eq!(shown("cell").parse::<f64>().unwrap(), 4.0 * 0.002);
        assert!(shown("palm_diameter").starts_with("32.0  # Ø_P"));
        // The unset geometry, uncommented, is HubRobo's: the same config with params given.
        let uncommented: String = text
            .lines()
            .map(|l| {
                let in_params = l.starts_with("# [gripper.params]")
                    || CONFIG_KEYS.iter().any(|(p, _)| {
                        p.strip_prefix("gripper.params.")
                            .is_some_and(|k| l.starts_with(&format!("# {k} = ")))
                    });
                if in_params {
                    format!("{}\n", &l[2..])
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let back = Config::from_toml(&uncommented).unwrap();
        assert_eq!(
            back.gripper.params,
            Some(gtd_mask::GripperParams::hubrobo())
        );
        assert_eq!(back.gripper_params().unwrap(), c.gripper_params().unwrap());
    }
}
