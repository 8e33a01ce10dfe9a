//! The detector's configuration: every parameter of docs/METHOD.md, serde + TOML, and the thesis presets
//! of Tab. 2-1.

use serde::{Deserialize, Serialize};

use crate::config_range::key_range;
use crate::PipelineError;

/// Every parameter of the detector. Serialises to/from TOML; unknown keys are rejected so a
/// typo in a hand-written config is an error, not a silently ignored line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Name of the preset this config was derived from (informational).
    pub preset: String,
    /// Which method runs: `gtd` (the default) or `thesis` (the thesis's algorithm bit for bit,
    /// for reproduction and the golden fixtures). See docs/METHOD.md.
    pub method: Method,
    /// The gripper and its mask.
    pub gripper: GripperConfig,
    /// Voxel size, cell budget.
    pub grid: GridConfig,
    /// Matching and map parameters.
    pub matching: MatchingConfig,
    /// Point-cloud preprocessing.
    pub preprocess: PreprocessConfig,
    /// Orientation of the terrain frame.
    pub orientation: OrientationConfig,
    /// The local ground surface (method `gtd`).
    pub ground: GroundConfig,
    /// Convex peaks and targets.
    pub curvature: CurvatureConfig,
}

/// Gripper selection: a preset name or explicit parameters (mm, deg).
///
/// The mask model is the stage crate's own [`gtd_mask::MaskModel`]. In TOML (and report.json)
/// it is written as two keys, `model = "thesis" | "cylindrical"` and `exclude_outside = bool`
/// (the Sec. 5.1.2 option, meaningful for `cylindrical` only and ignored for `thesis`), so a
/// config layered over a preset can change either key alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "GripperToml", into = "GripperToml")]
pub struct GripperConfig {
    /// `scar-e`, `hubrobo` or `limbero`; ignored when `params` is given.
    pub preset: String,
    /// Explicit gripper geometry, overriding `preset`.
    pub params: Option<GripperParamsConfig>,
    /// Mask model: `thesis` (default) or `cylindrical`, with the cylindrical model's option to
    /// leave cells outside R_u,o out of SSV and GSV (`exclude_outside`, thesis Sec. 5.1.2).
    pub model: gtd_mask::MaskModel,
    /// Void layers above the pivot (H_add, `extra_sheet`, Sec. 3.2.4): part of the mask.
    pub h_add: usize,
}

/// The TOML form of [`GripperConfig`]: the mask model split into its family and option.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct GripperToml {
    preset: String,
    params: Option<GripperParamsConfig>,
    /// Written as the family (`thesis`, `cylindrical`); `cylindrical-exclude` is read too.
    model: gtd_mask::MaskModel,
    exclude_outside: bool,
    h_add: usize,
}

impl Default for GripperToml {
    fn default() -> Self {
        GripperConfig::default().into()
    }
}

impl From<GripperToml> for GripperConfig {
    fn from(t: GripperToml) -> Self {
        let exclude = t.model.exclude_outside() || t.exclude_outside;
        Self {
            preset: t.preset,
            params: t.params,
            model: t.model.with_exclude_outside(exclude),
            h_add: t.h_add,
        }
    }
}

impl From<GripperConfig> for GripperToml {
    fn from(c: GripperConfig) -> Self {
        Self {
            preset: c.preset,
            params: c.params,
            model: c.model.with_exclude_outside(false),
            exclude_outside: c.model.exclude_outside(),
            h_add: c.h_add,
        }
    }
}

/// The two methods (docs/METHOD.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// The thesis's algorithm with its ambiguities decided, kept bit for bit.
    Thesis,
    /// The default: the thesis's pipeline with its method-level defects fixed (robust,
    /// motion-invariant terrain frame; a local ground surface; interpolation that never invents
    /// terrain far from the data; per-gripper curvature radius).
    #[default]
    Gtd,
}

impl Method {
    /// The name as written in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Gtd => "gtd",
        }
    }
}

/// Gripper geometry in millimetres and degrees (thesis Tab. 3-2), as written under
/// `[gripper.params]`: the stage crate's own type.
pub type GripperParamsConfig = gtd_mask::GripperParams;

/// Voxel grid parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// Voxel edge length \[m\] (docs/METHOD.md stage 5, default 0.01).
    pub voxel_size: f64,
    /// Largest grid accepted, in cells; larger grids are refused before allocation.
    pub cell_budget: u64,
}

/// Voxel matching and map parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MatchingConfig {
    /// Threshold of solid voxels for the penalty (docs/METHOD.md stage 7).
    pub tsv: i64,
    /// Moved to `gripper.h_add` (a mask parameter); given here it is refused with that message.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_add: Option<i64>,
    /// G_P at or above which a voxel is graspable (0.8; 0.9 for scenario 3).
    pub graspability_threshold: f64,
    /// Terrain-frame z below which voxels are ground (Tab. 2-1 "zero-plane threshold") \[m\].
    pub ground_threshold: f64,
}

/// Point-cloud preprocessing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreprocessConfig {
    /// Voxel-grid centroid downsampling at leaf = voxel size (docs/METHOD.md stage 2).
    pub downsample: bool,
    /// Delaunay interpolation of occluded areas (docs/METHOD.md stage 4).
    pub interpolate: bool,
    /// Override of the Eq. 3-5 grid spacing \[m\].
    pub interp_spacing: Option<f64>,
    /// Triangles with a longer edge are not used for interpolation \[m\].
    pub interp_max_edge: Option<f64>,
    /// Method `gtd`: no interpolated node farther than this from a measured point \[m\]; default
    /// `gtd_interp::GAP_SPACINGS` (6) times the cloud's point spacing.
    pub interp_max_gap: Option<f64>,
}

/// How z_T of the terrain frame is oriented (docs/METHOD.md stage 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrientationConfig {
    /// `auto` (viewpoint rule, up hint when ill-conditioned), `viewpoint` or `up`: the plane
    /// stage's own type.
    pub mode: gtd_plane::OrientationMode,
    /// Viewpoint in the input frame (sensor or robot); default the origin.
    pub viewpoint: [f64; 3],
    /// Up hint in the input frame; default +z.
    pub up: [f64; 3],
    /// Method `gtd`: what kind of cloud this is — `auto` (decided from the cloud, reported),
    /// `world` (a pre-scanned map: z_T by the up hint, never upside down, yaw from the cloud)
    /// or `sensor` (origin = the sensor: z_T toward the viewpoint, Eq. 2-16).
    pub kind: CloudKindName,
}

/// Cloud kinds as written in configs and on the command line (method `gtd`).
///
/// Not the plane stage's [`gtd_plane::CloudKind`] on purpose: that type also has `Robot`, the
/// kind of the robot's own rig, which the pipeline derives from the input source (a rig) and a
/// user cannot ask for; and `auto` is the stage's [`gtd_plane::KindChoice::Auto`]. The pipeline
/// maps this choice together with [`OrientationConfig::mode`] onto a `KindChoice`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CloudKindName {
    /// Decided from the cloud (docs/METHOD.md "Frame").
    #[default]
    Auto,
    /// A world-frame map.
    World,
    /// A sensor-frame cloud.
    Sensor,
}

/// The local ground surface of method `gtd` (docs/METHOD.md "Ground").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundConfig {
    /// A voxel whose centre lies at most this far above the ground surface is ground \[m\];
    /// default a third of the gripper's closing height H_c (SCAR-E: 0.03 m).
    pub clearance: Option<f64>,
    /// Cell size of the ground grid \[m\]; default 4 voxels.
    pub cell: Option<f64>,
    /// Curvature radius of the rolling paraboloid \[m\]: bumps curved more tightly than this are
    /// objects, gentler undulation is ground.
    pub radius: f64,
    /// Half-width of the paraboloid's footprint \[m\]: objects up to twice this wide are lifted off
    /// the ground surface.
    pub window: f64,
}

/// Which points feed the targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Criterion {
    /// Graspable pivots near a convex peak (docs/METHOD.md stage 9).
    #[default]
    Combined,
    /// Graspable pivots alone.
    Graspability,
}

/// Where the curvature stage evaluates the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CurvatureScope {
    /// Every point of the voxelized surface: the complete Curvature Map. Method `gtd`: every
    /// point above the ground (within the ground clearance a point is flagged ground, never a
    /// target; it is left unevaluated).
    #[default]
    All,
    /// Only points within the peak distance of a graspable, non-ground pivot: the targets and
    /// the combined points are identical to `all` (a peak farther away cannot combine), the map
    /// shows peaks only there. The real-time presets use it for speed.
    Candidates,
}

/// Convex peaks, combined criterion and targets (docs/METHOD.md stages 8–9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurvatureConfig {
    /// Run the curvature stage and produce targets.
    pub enabled: bool,
    /// Neighbourhood radius \[m\]. Default: 0.09 in method `thesis`; in method `gtd` per gripper
    /// (SCAR-E 0.09, HubRobo 0.03, LIMBERO 0.06, custom geometry: the finger-joint diameter Ø_FJ).
    pub radius: Option<f64>,
    /// Fewer neighbours than this leaves a point unclassified.
    pub min_neighbors: usize,
    /// Gaussian curvature floor for a peak [1/m²].
    pub k_min: f64,
    /// Distance from a graspable pivot to a peak \[m\]; default 1.5 · voxel size.
    pub peak_distance: Option<f64>,
    /// Clustering tolerance \[m\]; default the palm diameter.
    pub cluster_tolerance: Option<f64>,
    /// Which points feed the targets.
    pub criterion: Criterion,
    /// Where curvature is evaluated.
    pub scope: CurvatureScope,
}

impl Default for Config {
    fn default() -> Self {
        preset(DEFAULT_PRESET).unwrap_or_else(|_| Config::base(DEFAULT_PRESET))
    }
}

impl Default for GripperConfig {
    fn default() -> Self {
        Self {
            preset: "scar-e".into(),
            params: None,
            model: gtd_mask::MaskModel::Thesis,
            h_add: 1,
        }
    }
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            voxel_size: 0.01,
            cell_budget: gtd_voxel::DEFAULT_CELL_BUDGET,
        }
    }
}

impl Default for MatchingConfig {
    fn default() -> Self {
        Self {
            tsv: 120,
            h_add: None,
            graspability_threshold: 0.8,
            ground_threshold: -0.05,
        }
    }
}

impl Default for PreprocessConfig {
    fn default() -> Self {
        Self {
            downsample: true,
            interpolate: false,
            interp_spacing: None,
            interp_max_edge: None,
            interp_max_gap: None,
        }
    }
}

impl Default for OrientationConfig {
    fn default() -> Self {
        Self {
            mode: gtd_plane::OrientationMode::Auto,
            viewpoint: [0.0; 3],
            up: [0.0, 0.0, 1.0],
            kind: CloudKindName::Auto,
        }
    }
}

impl Default for GroundConfig {
    fn default() -> Self {
        Self {
            clearance: None,
            cell: None,
            radius: 1.0,
            window: 0.5,
        }
    }
}

impl Default for CurvatureConfig {
    fn default() -> Self {
        let c = gtd_convex::CurvatureParams::default();
        Self {
            enabled: true,
            radius: None,
            min_neighbors: c.min_neighbors,
            k_min: c.k_min,
            peak_distance: None,
            cluster_tolerance: None,
            criterion: Criterion::Combined,
            scope: CurvatureScope::All,
        }
    }
}

/// The curvature radius of the thesis (Tab. 2-1 note): 0.09 m.
pub const THESIS_CURVATURE_RADIUS: f64 = 0.09;
/// The preset a config without `preset` starts from.
pub const DEFAULT_PRESET: &str = "scenario4-prescan";

/// Lays `over` onto `base`: tables merge key by key, anything else replaces.
fn merge_toml(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge_toml(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// The settings that belong to a gripper preset rather than to a scene (docs/METHOD.md,
/// "Per-gripper defaults"): the voxel size the SRL code runs the gripper at, method `thesis`'s
/// TSV and H_add as the SRL reference sets them per gripper, and method `gtd`'s curvature radius.
/// The thesis's parameter sets (Tab. 2-1, [`preset`]) are SCAR-E's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperDefaults {
    /// Voxel size \[m\].
    pub voxel_size: f64,
    /// Method `thesis`'s penalty threshold TSV (`matching.tsv`).
    pub tsv: i64,
    /// Void layers above the pivot (`gripper.h_add`).
    pub h_add: usize,
    /// Method `gtd`'s curvature radius \[m\].
    pub curvature_radius: f64,
}

/// The gripper whose settings the thesis's parameter sets (Tab. 2-1) carry.
pub const PRESET_GRIPPER: &str = "scar-e";

/// The [`GripperDefaults`] of gripper preset `name` (`scar-e`, `hubrobo`, `limbero`); `None` for
/// other names.
///
/// ```
/// let l = gtd_pipeline::gripper_defaults("limbero").unwrap();
/// assert_eq!((l.tsv, l.h_add), (100, 3));
/// ```
pub fn gripper_defaults(name: &str) -> Option<GripperDefaults> {
    Some(match name {
        // Tab. 2-1 (scenarios 2-4) and the thesis's curvature radius.
        "scar-e" => GripperDefaults {
            voxel_size: 0.01,
            tsv: 120,
            h_add: 1,
            curvature_radius: THESIS_CURVATURE_RADIUS,
        },
        // The thesis's HubRobo case (leaning bouldering holds) runs at 2 mm voxels; the SRL
        // MATLAB configuration of this gripper keeps TSV 120.
        "hubrobo" => GripperDefaults {
            voxel_size: 0.002,
            tsv: 120,
            h_add: 1,
            curvature_radius: 0.03,
        },
        // The public LIMBERO configuration of the C++ reference: TSV 100, H_add 3, 1–2 mm voxels.
        "limbero" => GripperDefaults {
            voxel_size: 0.002,
            tsv: 100,
            h_add: 3,
            curvature_radius: 0.06,
        },
        _ => return None,
    })
}

/// Keys a [`GripperDefaults`] sets, by their config path.
pub const GRIPPER_DEFAULT_KEYS: [&str; 3] = ["grid.voxel_size", "matching.tsv", "gripper.h_add"];

impl Config {
    /// Selects gripper preset `name` (case-insensitive; explicit geometry is dropped) and, when
    /// it is not the preset's own gripper ([`PRESET_GRIPPER`]), brings the settings that belong to
    /// it ([`gripper_defaults`]) except the keys for which `explicit(key)` holds (set by a config
    /// file or a flag). Returns the keys it changed.
    ///
    /// ```
    /// let mut c = gtd_pipeline::preset("scenario4-prescan").unwrap();
    /// let changed = c.select_gripper("HubRobo", |key| key == "matching.tsv");
    /// assert_eq!(c.gripper.preset, "hubrobo");
    /// assert_eq!(c.grid.voxel_size, 0.002);
    /// assert_eq!(changed, ["grid.voxel_size", "gripper.h_add"]);
    /// ```
    pub fn select_gripper(
        &mut self,
        name: &str,
        explicit: impl Fn(&str) -> bool,
    ) -> Vec<&'static str> {
        let name = name.trim().to_ascii_lowercase();
        self.gripper.params = None;
        self.gripper.preset = name.clone();
        let mut changed = Vec::new();
        if name == PRESET_GRIPPER {
            return changed;
        }
        let Some(d) = gripper_defaults(&name) else {
            return changed;
        };
        for key in GRIPPER_DEFAULT_KEYS {
            if explicit(key) {
                continue;
            }
            match key {
                "grid.voxel_size" => self.grid.voxel_size = d.voxel_size,
                "matching.tsv" => self.matching.tsv = d.tsv,
                _ => self.gripper.h_add = d.h_add,
            }
            changed.push(key);
        }
        changed
    }
}

/// The presets of thesis Tab. 2-1, all with the SCAR-E gripper.
pub const PRESET_NAMES: [&str; 6] = [
    "scenario1",
    "scenario2",
    "scenario3-prescan",
    "scenario3-realtime",
    "scenario4-prescan",
    "scenario4-realtime",
];

/// One-line description of each preset's scene, for `gtd presets` (its values are in the
/// table beside it, per method).
pub fn preset_description(name: &str) -> &'static str {
    match name {
        "scenario1" => "primitive shapes (Sec. 4.2.1)",
        "scenario2" => "slopes and bumps (Sec. 4.2.2)",
        "scenario3-prescan" => "bouldering wall, pre-scanned map",
        "scenario3-realtime" => "bouldering wall, real-time",
        "scenario4-prescan" => "artificial rocks, pre-scanned map (the default)",
        "scenario4-realtime" => "artificial rocks, real-time",
        _ => "",
    }
}

impl Config {
    fn base(name: &str) -> Self {
        Self {
            preset: name.into(),
            method: Method::default(),
            gripper: GripperConfig::default(),
            grid: GridConfig::default(),
            matching: MatchingConfig::default(),
            preprocess: PreprocessConfig::default(),
            orientation: OrientationConfig::default(),
            ground: GroundConfig::default(),
            curvature: CurvatureConfig::default(),
        }
    }

    /// The curvature neighbourhood radius in effect \[m\] (docs/METHOD.md, "Curvature radius").
    pub fn curvature_radius(&self) -> f64 {
        if let Some(r) = self.curvature.radius {
            return r;
        }
        match self.method {
            Method::Thesis => THESIS_CURVATURE_RADIUS,
            Method::Gtd => match (&self.gripper.params, gripper_defaults(&self.gripper.preset)) {
                (Some(p), _) => p.finger_joint_diameter / 1000.0,
                (None, Some(d)) => d.curvature_radius,
                (None, None) => THESIS_CURVATURE_RADIUS,
            },
        }
    }

    /// The ground clearance in effect \[m\]: the configured one, else H_c / 3.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] when the gripper is invalid.
    pub fn ground_clearance(&self) -> Result<f64, PipelineError> {
        match self.ground.clearance {
            Some(c) => Ok(c),
            None => Ok(self.gripper_params()?.grasp_height / 3000.0),
        }
    }

    /// The ground grid cell in effect \[m\]: the configured one, else 4 voxels.
    pub fn ground_cell(&self) -> f64 {
        self.ground.cell.unwrap_or(4.0 * self.grid.voxel_size)
    }

    /// Parses a TOML config; missing keys take the defaults of the default preset.
    ///
    /// # Errors
    /// [`PipelineError::Config`] naming the offending key.
    pub fn from_toml(text: &str) -> Result<Self, PipelineError> {
        Self::from_toml_with_preset(text, None)
    }

    /// Parses a TOML config layered over a preset: start from the preset the file's `preset`
    /// key names (or `preset`, e.g. `--preset` on the command line; both given must agree; the
    /// default preset without either), then apply the keys the file gives. The result's
    /// `preset` is that preset's name and every other value is the effective one.
    ///
    /// ```
    /// let c = gtd_pipeline::Config::from_toml("preset = \"scenario1\"\n[matching]\ntsv = 90\n").unwrap();
    /// assert_eq!(c.grid.voxel_size, 0.005); // from the preset
    /// assert_eq!(c.gripper.h_add, 5); // from the preset
    /// assert_eq!(c.matching.tsv, 90); // from the file
    /// ```
    ///
    /// # Errors
    /// [`PipelineError::Config`] naming the offending key (with its line), or
    /// [`PipelineError::Parameter`] for an unknown or conflicting preset.
    pub fn from_toml_with_preset(text: &str, preset: Option<&str>) -> Result<Self, PipelineError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let config_err =
            |e: &dyn std::fmt::Display| PipelineError::Config(e.to_string().trim().to_string());
        // Parsed once as a Config for messages with line numbers (unknown keys, wrong types) ...
        toml::from_str::<Config>(text).map_err(|e| config_err(&e))?;
        // ... then the keys given are laid over the preset.
        let table: toml::Table = toml::from_str(text).map_err(|e| config_err(&e))?;
        let file_preset = table
            .get("preset")
            .and_then(toml::Value::as_str)
            .map(str::to_string);
        let name = match (preset, file_preset) {
            (Some(given), Some(file)) if given != file => {
                return Err(PipelineError::Parameter {
                    name: "preset".into(),
                    why: format!(
                        "`{given}` was asked for but the config file says preset = \"{file}\""
                    ),
                })
            }
            (Some(given), _) => given.to_string(),
            (None, Some(file)) => file,
            (None, None) => DEFAULT_PRESET.to_string(),
        };
        let base = self::preset(&name)?;
        let mut merged = toml::Value::try_from(&base).map_err(|e| config_err(&e))?;
        merge_toml(&mut merged, toml::Value::Table(table));
        let mut config: Config = merged.try_into().map_err(|e| config_err(&e))?;
        config.preset = name;
        config.validate()?;
        Ok(config)
    }

    /// The config as a complete TOML document.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every parameter; the error names the parameter as it is spelt in the TOML file.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] naming the first invalid parameter.
    pub fn validate(&self) -> Result<(), PipelineError> {
        self.validated_gripper().map(|_| ())
    }

    /// [`Config::validate`], returning the validated gripper geometry (validated once).
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] naming the first invalid parameter.
    pub fn validated_gripper(&self) -> Result<gtd_mask::GripperParams, PipelineError> {
        let bad = |name: &str, why: String| {
            Err(PipelineError::Parameter {
                name: name.into(),
                why,
            })
        };
        // The bounds are the ranges of `CONFIG_CONSTRAINTS` (a key missing there fails here).
        let float_ok = |key: &str, v: f64| key_range(key).is_some_and(|r| r.contains_float(v));
        let integer_ok = |key: &str, v: i128| key_range(key).is_some_and(|r| r.contains_integer(v));
        let cs = self.grid.voxel_size;
        if !float_ok("grid.voxel_size", cs) {
            return bad(
                "grid.voxel_size",
                format!("must be a positive length in metres, got {cs}"),
            );
        }
        if !integer_ok("grid.cell_budget", i128::from(self.grid.cell_budget)) {
            return bad("grid.cell_budget", "must be at least 1".into());
        }
        if !integer_ok("matching.tsv", i128::from(self.matching.tsv)) {
            return bad(
                "matching.tsv",
                format!(
                    "must be a non-negative voxel count, got {}",
                    self.matching.tsv
                ),
            );
        }
        if self.matching.h_add.is_some() {
            return bad(
                "matching.h_add",
                "moved to `gripper.h_add` (the void layers above the pivot belong to the mask)"
                    .into(),
            );
        }
        if !integer_ok("gripper.h_add", self.gripper.h_add as i128) {
            return bad(
                "gripper.h_add",
                format!("must be in 0..=4096 layers, got {}", self.gripper.h_add),
            );
        }
        let t = self.matching.graspability_threshold;
        if !float_ok("matching.graspability_threshold", t) {
            return bad(
                "matching.graspability_threshold",
                format!("must be in [0, 1], got {t}"),
            );
        }
        if !self.matching.ground_threshold.is_finite() {
            return bad("matching.ground_threshold", "must be finite".into());
        }
        for (name, v) in [
            ("preprocess.interp_spacing", self.preprocess.interp_spacing),
            (
                "preprocess.interp_max_edge",
                self.preprocess.interp_max_edge,
            ),
            ("preprocess.interp_max_gap", self.preprocess.interp_max_gap),
            ("curvature.peak_distance", self.curvature.peak_distance),
            (
                "curvature.cluster_tolerance",
                self.curvature.cluster_tolerance,
            ),
            ("curvature.radius", self.curvature.radius),
            ("ground.clearance", self.ground.clearance),
            ("ground.cell", self.ground.cell),
            ("ground.radius", Some(self.ground.radius)),
            ("ground.window", Some(self.ground.window)),
        ] {
            if let Some(v) = v {
                if !float_ok(name, v) {
                    return bad(
                        name,
                        format!("must be a positive length in metres, got {v}"),
                    );
                }
            }
        }
        let n = self.curvature.min_neighbors;
        if !integer_ok("curvature.min_neighbors", n as i128) {
            return bad(
                "curvature.min_neighbors",
                format!("must be a point count, got {n}"),
            );
        }
        // The curvature stage refuses a negative floor (it would fail every frame).
        let k = self.curvature.k_min;
        if !float_ok("curvature.k_min", k) {
            return bad(
                "curvature.k_min",
                format!("must be finite and >= 0, got {k}"),
            );
        }
        for (name, v) in [
            ("orientation.viewpoint", self.orientation.viewpoint),
            ("orientation.up", self.orientation.up),
        ] {
            if v.iter().any(|c| !c.is_finite()) {
                return bad(name, "must be three finite numbers".into());
            }
        }
        let up = self.orientation.up;
        if up.iter().map(|c| c * c).sum::<f64>() < 1e-24 {
            return bad("orientation.up", "must not be the zero vector".into());
        }
        self.gripper_params()
    }

    /// The gripper geometry this config selects, validated.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] for an unknown preset or invalid geometry.
    pub fn gripper_params(&self) -> Result<gtd_mask::GripperParams, PipelineError> {
        let params = match &self.gripper.params {
            Some(p) => *p,
            None => gtd_mask::GripperParams::preset(&self.gripper.preset).map_err(|e| {
                PipelineError::Parameter {
                    name: "gripper.preset".into(),
                    why: e.to_string(),
                }
            })?,
        };
        params.validate().map_err(|e| PipelineError::Parameter {
            name: "gripper.params".into(),
            why: e.to_string(),
        })?;
        Ok(params)
    }
}

/// The thesis parameter set `name` (Tab. 2-1), SCAR-E gripper.
///
/// # Errors
/// [`PipelineError::Parameter`] naming the valid presets.
///
/// ```
/// let c = gtd_pipeline::preset("scenario1").unwrap();
/// assert_eq!(c.grid.voxel_size, 0.005);
/// assert_eq!(c.gripper.h_add, 5);
/// ```
pub fn preset(name: &str) -> Result<Config, PipelineError> {
    let mut c = Config::base(name);
    let (interpolate, ground, voxel, h_add, threshold) = match name {
        // Tab. 2-1 says 0.00; the text of Sec. 4.2.1 says 0.01. The table is the parameter set.
        "scenario1" => (true, 0.00, 0.005, 5, 0.8),
        "scenario2" => (true, -0.07, 0.01, 1, 0.8),
        "scenario3-prescan" => (false, 0.02, 0.01, 1, 0.9),
        "scenario3-realtime" => (true, 0.02, 0.01, 1, 0.9),
        "scenario4-prescan" => (false, -0.05, 0.01, 1, 0.8),
        "scenario4-realtime" => (true, -0.05, 0.01, 1, 0.8),
        _ => {
            return Err(PipelineError::Parameter {
                name: "preset".into(),
                why: format!(
                    "unknown preset `{name}`; valid presets: {}",
                    PRESET_NAMES.join(", ")
                ),
            })
        }
    };
    c.preprocess.interpolate = interpolate;
    c.matching.ground_threshold = ground;
    c.grid.voxel_size = voxel;
    c.gripper.h_add = h_add;
    c.matching.graspability_threshold = threshold;
    if name.ends_with("-realtime") {
        c.curvature.scope = CurvatureScope::Candidates;
    }
    Ok(c)
}
