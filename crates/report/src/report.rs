//! The typed `report.json`: what ran, on what, with which effective parameters, and what came
//! out. Written and read back with serde, so the schema is this file.

use std::collections::BTreeMap;

use glam::DVec3;
use gtd_pipeline::{Config, Detection, Pipeline};
use serde::{Deserialize, Serialize};

/// Frame of the coordinates written to the maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum MapFrame {
    /// The frame of the input cloud (sensor, robot or world).
    #[default]
    Input,
    /// The terrain frame Σ_T (origin at the cloud centroid, z along the plane normal).
    Terrain,
}

impl MapFrame {
    /// `input` or `terrain`, as written in the PLY comments and the report.
    pub fn name(self) -> &'static str {
        match self {
            MapFrame::Input => "input",
            MapFrame::Terrain => "terrain",
        }
    }
}

/// Point counts through the stages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointCounts {
    /// Points in the input, non-finite ones included (reader and pipeline drops).
    pub read: usize,
    /// Non-finite points dropped, by the reader and by the pipeline together.
    pub non_finite_dropped: usize,
    /// Finite points handed to downsampling.
    pub finite: usize,
    /// Points after downsampling.
    pub downsampled: usize,
    /// Points voxelized (after interpolation when it ran).
    pub voxelized: usize,
    /// Whether interpolation ran.
    pub interpolated: bool,
}

/// The terrain frame's axes as columns in the input frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RotationColumns {
    /// x_T.
    pub x_t: [f64; 3],
    /// y_T.
    pub y_t: [f64; 3],
    /// z_T.
    pub z_t: [f64; 3],
}

/// The terrain frame Σ_T and how it was chosen (thesis Eq. 2-13 … 2-21).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// Origin of Σ_T in the input frame \[m\].
    pub origin: [f64; 3],
    /// Axes of Σ_T in the input frame.
    pub rotation_columns: RotationColumns,
    /// Rule that oriented z_T (`viewpoint` or `uphint`).
    pub orientation_rule: String,
    /// Rule that chose x_T, y_T.
    pub axis_rule: String,
    /// RMS distance of the points to the regression plane \[m\].
    pub rms_distance_to_plane: f64,
    /// Angle between z_T and the input z axis \[deg\].
    pub tilt_from_input_z_deg: f64,
    /// Method `gtd`: the kind of cloud the frame was built for (`world`, `sensor`, `robot`).
    #[serde(default)]
    pub cloud_kind: Option<String>,
    /// Method `gtd`: why that kind (`forced` when given).
    #[serde(default)]
    pub kind_reason: Option<String>,
    /// Method `gtd`: the evidence for the kind or orientation was weak (stderr warned).
    #[serde(default)]
    pub weak_evidence: bool,
    /// Method `gtd`, kind decided from the cloud: the figures it was decided on.
    #[serde(default)]
    pub evidence: Option<KindEvidenceReport>,
    /// Method `gtd`: skewness of the offsets along z_T (positive: protrusions to the sky).
    #[serde(default)]
    pub skewness: Option<f64>,
    /// Method `gtd`: the lower-envelope refit of the plane.
    #[serde(default)]
    pub lower_envelope: Option<EnvelopeReport>,
}

/// The figures the cloud kind was decided on (docs/METHOD.md, "Method `gtd`", "Frame").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KindEvidenceReport {
    /// Distance viewpoint → centroid over the in-plane RMS radius.
    pub distance_ratio: f64,
    /// Sine of the viewpoint's elevation over the plane.
    pub elevation: f64,
    /// Fraction of the points beyond the viewpoint along the normal.
    pub fraction_beyond_viewpoint: f64,
    /// 99th percentile angle of the points around their mean direction from the viewpoint \[deg\].
    pub view_cone_deg: f64,
    /// |up·n|.
    pub up_alignment: f64,
}

/// The lower-envelope refit of the plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeReport {
    /// Fraction of the points the plane was fitted to.
    pub kept_fraction: f64,
    /// Iterations.
    pub iterations: usize,
    /// Angle to the least-squares plane \[deg\].
    pub tilt_from_least_squares_deg: f64,
}

/// How ground was decided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundReport {
    /// `zero-plane threshold` (method `thesis`) or `local ground surface` (method `gtd`).
    pub rule: String,
    /// Method `thesis`: the terrain-frame z below which voxels are ground \[m\].
    pub threshold: Option<f64>,
    /// Method `gtd`: the clearance above the ground surface \[m\].
    pub clearance: Option<f64>,
    /// Method `gtd`: the ground grid's cell \[m\] and size in cells.
    pub cell: Option<f64>,
    /// Method `gtd`: cells (x, y).
    pub cells: Option<[usize; 2]>,
}

impl FrameReport {
    /// Input-frame point → terrain frame.
    pub fn to_terrain(&self, p: DVec3) -> DVec3 {
        let r = self.rotation();
        r.transpose() * (p - DVec3::from_array(self.origin))
    }
    /// Terrain-frame point → input frame.
    pub fn to_input(&self, p: DVec3) -> DVec3 {
        self.rotation() * p + DVec3::from_array(self.origin)
    }
    /// The rotation terrain → input (columns x_T, y_T, z_T).
    pub fn rotation(&self) -> glam::DMat3 {
        let c = &self.rotation_columns;
        glam::DMat3::from_cols(
            DVec3::from_array(c.x_t),
            DVec3::from_array(c.y_t),
            DVec3::from_array(c.z_t),
        )
    }
}

/// The occupancy grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridReport {
    /// Cells per axis.
    pub dimensions: [usize; 3],
    /// Voxel edge \[m\].
    pub voxel_size: f64,
    /// Corner of cell (0, 0, 0) in the terrain frame \[m\].
    pub origin_terrain: [f64; 3],
    /// Solid cells.
    pub solid: usize,
}

/// The gripper mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskReport {
    /// Side in cells.
    pub side: usize,
    /// Height in cells (H_add included).
    pub height: usize,
    /// Void layers above the pivot.
    pub h_add: usize,
    /// Solid cells.
    pub solid: usize,
}

/// The curvature stage and the targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvatureReport {
    /// Whether the stage ran.
    pub ran: bool,
    /// `all` or `candidates`.
    pub scope: String,
    /// Points where curvature was evaluated.
    pub evaluated_points: usize,
    /// Convex peaks.
    pub peaks: usize,
    /// Pivots passing the combined criterion.
    pub combined: usize,
    /// Targets.
    pub targets: usize,
}

/// How a run was cut into tiles (`gtd detect --tile`, `gtd.tiles.detect`; docs/METHOD.md
/// "Tiles"). `report.json`'s `tiling` is `null` for an untiled run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TilingReport {
    /// Tile side \[m\]: the requested side rounded to whole voxels.
    pub tile: f64,
    /// Tile side in voxels.
    pub tile_voxels: i64,
    /// Halo around each tile \[m\] (whole voxels).
    pub halo: f64,
    /// Halo in voxels.
    pub halo_voxels: i64,
    /// Whether the halo was derived from the config (`auto`) rather than given.
    pub halo_auto: bool,
    /// Tiles that meet the map's extent (each ran on its own).
    pub tiles: usize,
}

impl TilingReport {
    /// The tiling of `plan` at `voxel_size`; `halo_auto` when the halo was derived.
    pub fn new(plan: &gtd_pipeline::TilePlan, voxel_size: f64, halo_auto: bool) -> Self {
        TilingReport {
            tile: plan.side as f64 * voxel_size,
            tile_voxels: plan.side,
            halo: plan.halo as f64 * voxel_size,
            halo_voxels: plan.halo,
            halo_auto,
            tiles: plan.tiles.len(),
        }
    }
}

/// The values a run used for the config keys that may be left unset (`null` in report.json's
/// `config`, which stays a loadable config as given): the configured value or the one gtd
/// derived (`config_sources` says which for `ground.clearance` and `curvature.radius`). Same
/// shape as the config, so laid over `config` it makes every one of these values explicit. A
/// key the run did not use is absent: `ground` in method `thesis`, the interpolation keys
/// without interpolation, `curvature` when the stage is off, `interp_max_edge` when unlimited.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ResolvedConfig {
    /// The gripper geometry in effect.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper: Option<ResolvedGripper>,
    /// The interpolation's bounds, when it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preprocess: Option<ResolvedPreprocess>,
    /// Method `gtd`: the ground surface's clearance and cell.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<ResolvedGround>,
    /// The curvature stage's radius and distances, when it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curvature: Option<ResolvedCurvature>,
}

/// `resolved.gripper`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedGripper {
    /// `gripper.params`: the explicit geometry, or the preset's (mm, deg).
    pub params: gtd_pipeline::GripperParamsConfig,
}

/// `resolved.preprocess`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedPreprocess {
    /// `preprocess.interp_spacing`: the interpolation grid's spacing (Eq. 3-5 unless given) \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interp_spacing: Option<f64>,
    /// `preprocess.interp_max_edge` \[m\]; absent: no limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interp_max_edge: Option<f64>,
    /// Method `gtd`: `preprocess.interp_max_gap` (6 point spacings unless given) \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interp_max_gap: Option<f64>,
}

/// `resolved.ground`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedGround {
    /// `ground.clearance` (H_c / 3 unless given) \[m\].
    pub clearance: f64,
    /// `ground.cell` (4 voxels unless given) \[m\].
    pub cell: f64,
}

/// `resolved.curvature`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedCurvature {
    /// `curvature.radius` (method `thesis` 0.09 m, method `gtd` per gripper, unless given) \[m\].
    pub radius: f64,
    /// `curvature.peak_distance` (1.5 voxels unless given) \[m\].
    pub peak_distance: f64,
    /// `curvature.cluster_tolerance` (the palm diameter unless given) \[m\].
    pub cluster_tolerance: f64,
}

impl ResolvedConfig {
    /// What the run of `c` that produced `d` used.
    pub fn new(c: &Config, d: &Detection) -> Self {
        let gripper = c.gripper_params().ok();
        let interpolated = d.interp_spacing.is_some();
        ResolvedConfig {
            gripper: gripper.map(|params| ResolvedGripper { params }),
            preprocess: interpolated.then_some(ResolvedPreprocess {
                interp_spacing: d.interp_spacing,
                interp_max_edge: c.preprocess.interp_max_edge,
                interp_max_gap: d.interp_max_gap,
            }),
            ground: match (d.method, c.ground_clearance()) {
                (gtd_pipeline::Method::Gtd, Ok(clearance)) => Some(ResolvedGround {
                    clearance,
                    cell: d
                        .ground_surface
                        .as_ref()
                        .map_or_else(|| c.ground_cell(), |g| g.cell()),
                }),
                _ => None,
            },
            curvature: match (d.curvature.is_some(), gripper) {
                (true, Some(g)) => Some(ResolvedCurvature {
                    radius: c.curvature_radius(),
                    peak_distance: c.curvature.peak_distance.unwrap_or(1.5 * c.grid.voxel_size),
                    cluster_tolerance: c
                        .curvature
                        .cluster_tolerance
                        .unwrap_or(g.palm_diameter / 1000.0),
                }),
                _ => None,
            },
        }
    }
}

/// What the caller knows about the run besides the detection.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunInfo {
    /// Input description (`file.pcd`, `rig.toml + depth/`, a synthetic scene).
    pub input_label: String,
    /// The input's coordinate frame id (a ROS message's `header.frame_id`), when known.
    pub input_frame_id: Option<String>,
    /// Non-finite points the reader dropped before the pipeline saw the cloud.
    pub reader_dropped_non_finite: usize,
    /// Time spent reading the input \[ms\] (reported apart from the stage times).
    pub read_ms: f64,
    /// Frame of the map coordinates.
    pub frame: MapFrame,
    /// Warnings to carry in the report (also printed by the CLI).
    pub warnings: Vec<String>,
    /// Where per-gripper settings came from (`config key → preset NAME | gripper NAME |
    /// config FILE | flag --NAME | derived …`), as the caller layered them.
    pub config_sources: BTreeMap<String, String>,
    /// The tiling, for a tiled run.
    pub tiling: Option<TilingReport>,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// `gtd`.
    pub tool: String,
    /// Version of the writer.
    pub version: String,
    /// Input description.
    pub input: String,
    /// The input's coordinate frame id (a ROS `frame_id`), when known; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_frame_id: Option<String>,
    /// Point counts.
    pub points: PointCounts,
    /// The terrain frame.
    pub terrain_frame: FrameReport,
    /// Interpolation grid spacing \[m\], when interpolation ran.
    pub interpolation_spacing: Option<f64>,
    /// The grid.
    pub grid: GridReport,
    /// The mask.
    pub mask: MaskReport,
    /// Evaluated pivots.
    pub pivots: usize,
    /// Pivots below the ground threshold.
    pub ground_pivots: usize,
    /// The method that ran (`gtd` or `thesis`).
    #[serde(default)]
    pub method: String,
    /// How ground was decided.
    #[serde(default)]
    pub ground: Option<GroundReport>,
    /// Pivots on interpolated surface only (method `gtd`).
    #[serde(default)]
    pub interpolated_pivots: usize,
    /// Non-ground pivots with G_P ≥ the threshold.
    pub graspable: usize,
    /// Curvature and targets.
    pub curvature: CurvatureReport,
    /// Frame of the map coordinates.
    #[serde(default)]
    pub map_frame: MapFrame,
    /// Warnings about the input (e.g. coordinate precision).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// How the run was tiled; `null` when it was not.
    #[serde(default)]
    pub tiling: Option<TilingReport>,
    /// The effective configuration (preset plus every override), loadable as a config file:
    /// keys left unset are `null`.
    pub config: Config,
    /// The values the run used for the keys `config` may leave unset (see [`ResolvedConfig`]).
    #[serde(default)]
    pub resolved: ResolvedConfig,
    /// Where the per-gripper settings of `config` came from (see [`RunInfo::config_sources`]).
    #[serde(default)]
    pub config_sources: BTreeMap<String, String>,
    /// Wall times \[ms\]: `read_input`, each stage, `total_stages`.
    pub times_ms: BTreeMap<String, f64>,
}

impl Report {
    /// The report of a run.
    pub fn new(pipeline: &Pipeline, d: &Detection, info: &RunInfo) -> Report {
        let c = pipeline.config();
        let mask = pipeline.mask();
        let diag = &d.frame_diagnostics;
        let cols = d.frame.rotation.to_cols_array_2d();
        let mut times = BTreeMap::new();
        times.insert("read_input".to_string(), info.read_ms);
        for t in &d.timings {
            times.insert(t.stage.to_string(), t.ms);
        }
        times.insert("total_stages".to_string(), d.total_ms());
        Report {
            tool: "gtd".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            input: info.input_label.clone(),
            input_frame_id: info.input_frame_id.clone(),
            points: PointCounts {
                read: d.input_points + info.reader_dropped_non_finite,
                non_finite_dropped: d.dropped_non_finite + info.reader_dropped_non_finite,
                finite: d.input_points - d.dropped_non_finite,
                downsampled: d.downsampled_points,
                voxelized: d.surface_cloud.len(),
                interpolated: d.interp_spacing.is_some(),
            },
            terrain_frame: FrameReport {
                origin: d.frame.origin.to_array(),
                rotation_columns: RotationColumns {
                    x_t: cols[0],
                    y_t: cols[1],
                    z_t: cols[2],
                },
                orientation_rule: format!("{:?}", diag.orientation_rule).to_lowercase(),
                axis_rule: format!("{:?}", diag.axis_rule).to_lowercase(),
                rms_distance_to_plane: diag.rms_distance,
                tilt_from_input_z_deg: diag.tilt_from_input_z_rad.to_degrees(),
                cloud_kind: diag.kind.map(|k| k.name().to_string()),
                kind_reason: diag.kind.map(|_| diag.kind_reason.to_string()),
                weak_evidence: diag.weak_evidence,
                evidence: diag.evidence.map(|e| KindEvidenceReport {
                    distance_ratio: e.distance_ratio,
                    elevation: e.elevation,
                    fraction_beyond_viewpoint: e.fraction_beyond,
                    view_cone_deg: e.view_cone_deg,
                    up_alignment: e.up_alignment,
                }),
                skewness: diag.skewness,
                lower_envelope: diag.envelope.map(|e| EnvelopeReport {
                    kept_fraction: e.kept_fraction,
                    iterations: e.iterations,
                    tilt_from_least_squares_deg: e.tilt_from_least_squares_rad.to_degrees(),
                }),
            },
            interpolation_spacing: d.interp_spacing,
            grid: GridReport {
                dimensions: d.grid.dims(),
                voxel_size: d.grid.voxel_size(),
                origin_terrain: d.grid.origin().to_array(),
                solid: d.grid.solid_count(),
            },
            mask: MaskReport {
                side: mask.side(),
                height: mask.height(),
                h_add: mask.h_add(),
                solid: mask.solid_count(),
            },
            pivots: d.scores.len(),
            ground_pivots: d.ground.iter().filter(|g| **g).count(),
            method: d.method.name().into(),
            ground: Some(match &d.ground_surface {
                Some(g) => GroundReport {
                    rule: "local ground surface".into(),
                    threshold: None,
                    clearance: c.ground_clearance().ok(),
                    cell: Some(g.cell()),
                    cells: Some([g.dims().0, g.dims().1]),
                },
                // A map stitched from tiles (docs/METHOD.md "Tiles"): one surface per tile,
                // on one lattice of cells.
                None if d.method == gtd_pipeline::Method::Gtd => GroundReport {
                    rule: "local ground surface".into(),
                    threshold: None,
                    clearance: c.ground_clearance().ok(),
                    cell: Some(c.ground_cell()),
                    cells: None,
                },
                None => GroundReport {
                    rule: "zero-plane threshold".into(),
                    threshold: Some(c.matching.ground_threshold),
                    clearance: None,
                    cell: None,
                    cells: None,
                },
            }),
            interpolated_pivots: d.interpolated.iter().filter(|i| **i).count(),
            graspable: d.graspable_count(c.matching.graspability_threshold),
            curvature: CurvatureReport {
                ran: d.curvature.is_some(),
                scope: format!("{:?}", c.curvature.scope).to_lowercase(),
                evaluated_points: d.curvature_evaluated,
                peaks: d.peak_count(),
                combined: d.combined.len(),
                targets: d.targets.len(),
            },
            map_frame: info.frame,
            warnings: info.warnings.clone(),
            tiling: info.tiling.clone(),
            config: c.clone(),
            resolved: ResolvedConfig::new(c, d),
            config_sources: info.config_sources.clone(),
            times_ms: times,
        }
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> Vec<u8> {
        json_bytes(self)
    }
}

/// Pretty JSON of `value` with a final newline.
pub(crate) fn json_bytes<T: Serialize>(value: &T) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(value).unwrap_or_default();
    s.push('\n');
    s.into_bytes()
}

/// The warning about a terrain frame on weak evidence, if the detection has one (printed by
/// `gtd detect` and listed in `report.json`'s warnings).
pub fn frame_warning(d: &gtd_pipeline::Detection) -> Option<String> {
    let diag = &d.frame_diagnostics;
    diag.weak_evidence.then(|| {
        format!(
            "the terrain frame rests on weak evidence (cloud kind `{}`: {}; tilt {:.1}° from the input z); \
             if the map looks upside down, pass --cloud-kind world|sensor, --up or --viewpoint",
            diag.kind.map_or("?", |k| k.name()),
            diag.kind_reason,
            diag.tilt_from_input_z_rad.to_degrees()
        )
    })
}
