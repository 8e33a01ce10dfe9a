//! The in-memory maps of one run ([`MapData`]) and the writers of every file `gtd detect`
//! produces from them: graspability_map.ply, graspable_points.csv, curvature_map.ply,
//! targets.csv, targets.json, report.json and optionally voxels.csv / voxels.json.
//!
//! Coordinates in the PLY maps are `double`: a map in survey coordinates (10⁶ m) keeps every
//! voxel apart, where `float` would merge voxels 0.25 m apart.

use std::collections::HashSet;
use std::fmt::Write as _;

use glam::DVec3;
use gtd_convex::SurfaceClass;
use gtd_io::{Column, PlyFormat, PlyTable};
use gtd_pipeline::{Detection, Pipeline};
use serde::{Deserialize, Serialize};

use crate::output::OutputSet;
use crate::report::{json_bytes, MapFrame, Report, RunInfo};
use crate::ReportError;

/// Curvature Map class of a voxel or surface point (thesis Sec. 3.2.6; the colours are
/// gtd-render's [`gtd_render::CURVATURE_COLOURS`], the one palette of the project).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceKind {
    /// Other surface.
    #[default]
    Surface,
    /// A convex peak.
    ConvexPeak,
    /// In a voxel that passed the combined criterion.
    Combined,
}

impl SurfaceKind {
    /// The class code gtd-render and the PLY `class` property use: 0, 1, 2.
    pub fn code(self) -> u8 {
        match self {
            SurfaceKind::Surface => 0,
            SurfaceKind::ConvexPeak => 1,
            SurfaceKind::Combined => 2,
        }
    }
    /// The class of a code (unknown codes are `Surface`).
    pub fn from_code(code: u8) -> SurfaceKind {
        match code {
            1 => SurfaceKind::ConvexPeak,
            2 => SurfaceKind::Combined,
            _ => SurfaceKind::Surface,
        }
    }
    /// Its colour in the Curvature Map.
    pub fn colour(self) -> [u8; 3] {
        gtd_render::curvature_colour(self.code())
    }
}

/// One evaluated voxel (pivot) of the Graspability Map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapRow {
    /// Voxel centre, terrain frame \[m\].
    pub terrain: DVec3,
    /// Voxel centre, input frame \[m\].
    pub input: DVec3,
    /// Penalised graspability G_P.
    pub graspability: f64,
    /// Raw graspability G.
    pub g_raw: f64,
    /// Solid cells in the mask's subset.
    pub ssv: u32,
    /// Solid cells where the gripper would be.
    pub gsv: u32,
    /// Ground (method `thesis`: below the zero-plane threshold; method `gtd`: within the
    /// clearance of the local ground surface).
    pub ground: bool,
    /// Only interpolated surface near it (method `gtd`): never a target.
    pub interp: bool,
    /// Grid cell.
    pub index: [usize; 3],
    /// Curvature class of the voxel.
    pub kind: SurfaceKind,
}

/// One point of the Curvature Map (the voxelized surface cloud).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceRow {
    /// Terrain frame \[m\].
    pub terrain: DVec3,
    /// Input frame \[m\].
    pub input: DVec3,
    /// Principal curvatures k1 ≥ k2 [1/m] (NaN where not evaluated).
    pub k1: f64,
    /// Second principal curvature.
    pub k2: f64,
    /// Surface normal, terrain frame.
    pub normal_terrain: DVec3,
    /// Class.
    pub kind: SurfaceKind,
}

/// A point in both frames, as written to targets.json.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Xyz {
    /// x \[m\].
    pub x: f64,
    /// y \[m\].
    pub y: f64,
    /// z \[m\].
    pub z: f64,
}

impl From<DVec3> for Xyz {
    fn from(p: DVec3) -> Self {
        Xyz {
            x: p.x,
            y: p.y,
            z: p.z,
        }
    }
}

impl From<Xyz> for DVec3 {
    fn from(p: Xyz) -> Self {
        DVec3::new(p.x, p.y, p.z)
    }
}

/// Centroid and best voxel of a target in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetPoints {
    /// Cluster centroid.
    pub centroid: Xyz,
    /// Best voxel centre.
    pub best: Xyz,
}

/// A grasp pose in one frame (method `gtd`): position, approach direction (unit, out of the
/// surface into free space, along which the gripper closes) and the right-handed frame
/// (x_axis, y_axis, approach).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseFrame {
    /// Where the palm centre goes \[m\].
    pub position: Xyz,
    /// Approach direction (unit).
    pub approach: Xyz,
    /// First axis of the local frame (unit).
    pub x_axis: Xyz,
    /// Second axis (unit); x_axis × y_axis = approach.
    pub y_axis: Xyz,
}

/// The fit figures that ranked a target (method `gtd`, docs/METHOD.md "scoring and gripper fit").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseFit {
    /// Free-palm term.
    pub free: f64,
    /// Wrap term (the worst sector).
    pub wrap: f64,
    /// Contact term (the worst sector).
    pub contact: f64,
    /// Clearance above the palm \[m\].
    pub clearance_m: f64,
    /// Smallest drop of the surface within the finger reach \[m\].
    pub min_drop_m: f64,
    /// Smallest contact slope \[deg\].
    pub min_contact_slope_deg: f64,
    /// Mean depth of the contacts \[m\].
    pub mean_contact_depth_m: f64,
    /// Sectors with measurements.
    pub sectors_seen: usize,
    /// Points in the local frame's neighbourhood.
    pub neighbours: usize,
    /// RMS of the local plane fit \[m\].
    pub plane_rms_m: f64,
}

/// A target's pose in both frames and its fit figures (method `gtd`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetPose {
    /// Input frame.
    pub input: PoseFrame,
    /// Terrain frame.
    pub terrain: PoseFrame,
    /// The fit figures.
    pub fit: PoseFit,
}

impl From<&gtd_pipeline::TargetPose> for TargetPose {
    fn from(p: &gtd_pipeline::TargetPose) -> Self {
        let frame = |g: &gtd_pipeline::GraspPose| PoseFrame {
            position: g.position.into(),
            approach: g.approach.into(),
            x_axis: g.x_axis.into(),
            y_axis: g.y_axis.into(),
        };
        let f = &p.fit;
        TargetPose {
            input: frame(&p.input),
            terrain: frame(&p.terrain),
            fit: PoseFit {
                free: f.free,
                wrap: f.wrap,
                contact: f.contact,
                clearance_m: f.clearance,
                min_drop_m: f.min_drop,
                min_contact_slope_deg: f.min_contact_slope_deg,
                mean_contact_depth_m: f.mean_contact_depth,
                sectors_seen: f.sectors_seen,
                neighbours: f.neighbours,
                plane_rms_m: f.plane_rms,
            },
        }
    }
}

/// A ranked grasp target (thesis Sec. 3.2.6.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// 1 = best.
    pub rank: usize,
    /// G_P of the best voxel.
    pub score: f64,
    /// Combined points in the cluster.
    pub members: usize,
    /// Input frame.
    pub input: TargetPoints,
    /// Terrain frame.
    pub terrain: TargetPoints,
    /// Method `gtd`: the grasp pose and fit figures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<TargetPose>,
}

/// `targets.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetsFile {
    /// Best first.
    pub targets: Vec<Target>,
}

/// `voxels.json` (with `voxels.csv` holding the solid cells).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VoxelsFile {
    /// Corner of cell (0, 0, 0), terrain frame \[m\].
    pub origin: [f64; 3],
    /// Always `terrain`.
    pub frame: String,
    /// Voxel edge \[m\].
    pub voxel_size: f64,
    /// Cells per axis.
    pub dimensions: [usize; 3],
    /// Solid cells.
    pub solid: usize,
}

/// Everything the output files and pictures are made from, in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct MapData {
    /// The report.
    pub report: Report,
    /// Pivots in pivot order.
    pub voxels: Vec<MapRow>,
    /// Surface points (empty when the curvature stage did not run).
    pub surface: Vec<SurfaceRow>,
    /// Targets, best first.
    pub targets: Vec<Target>,
    /// Solid cells of the grid (only when asked for, for voxels.csv).
    pub solid_cells: Option<Vec<[usize; 3]>>,
}

impl MapData {
    /// The maps of a run. `export_voxels` keeps the solid cells for voxels.csv.
    pub fn new(pipeline: &Pipeline, d: &Detection, info: &RunInfo, export_voxels: bool) -> Self {
        let combined: HashSet<usize> = d.combined.iter().copied().collect();
        let combined_cells: HashSet<[usize; 3]> = d
            .combined
            .iter()
            .filter_map(|&i| d.scores.get(i))
            .map(|s| s.index)
            .collect();
        let mut peak_cells: HashSet<[usize; 3]> = HashSet::new();
        let mut surface = Vec::new();
        if let Some(curvature) = &d.curvature {
            for (p, k) in d.surface_cloud.iter().zip(curvature) {
                let cell = d.grid.index_of(*p);
                let kind = if cell.is_some_and(|c| combined_cells.contains(&c)) {
                    SurfaceKind::Combined
                } else if k.class == SurfaceClass::ConvexPeak {
                    SurfaceKind::ConvexPeak
                } else {
                    SurfaceKind::Surface
                };
                if k.class == SurfaceClass::ConvexPeak {
                    if let Some(c) = cell {
                        peak_cells.insert(c);
                    }
                }
                surface.push(SurfaceRow {
                    terrain: *p,
                    input: d.frame.to_input(*p),
                    k1: k.k1,
                    k2: k.k2,
                    normal_terrain: k.normal,
                    kind,
                });
            }
        }
        let voxels = d
            .scores
            .iter()
            .zip(d.ground.iter().zip(&d.interpolated))
            .enumerate()
            .map(|(i, (s, (&ground, &interp)))| {
                let terrain = d.grid.centre(s.index);
                let kind = if combined.contains(&i) {
                    SurfaceKind::Combined
                } else if peak_cells.contains(&s.index) {
                    SurfaceKind::ConvexPeak
                } else {
                    SurfaceKind::Surface
                };
                MapRow {
                    terrain,
                    input: d.frame.to_input(terrain),
                    graspability: s.graspability,
                    g_raw: s.g_raw,
                    ssv: s.ssv,
                    gsv: s.gsv,
                    ground,
                    interp,
                    index: s.index,
                    kind,
                }
            })
            .collect();
        let targets = d
            .targets
            .iter()
            .map(|t| Target {
                rank: t.rank,
                score: t.score,
                members: t.members,
                input: TargetPoints {
                    centroid: t.centroid_input.into(),
                    best: t.best_input.into(),
                },
                terrain: TargetPoints {
                    centroid: t.centroid_terrain.into(),
                    best: t.best_terrain.into(),
                },
                pose: t.pose.as_ref().map(TargetPose::from),
            })
            .collect();
        MapData {
            report: Report::new(pipeline, d, info),
            voxels,
            surface,
            targets,
            solid_cells: export_voxels.then(|| d.grid.iter_solid().collect()),
        }
    }

    /// The G_P threshold of the run.
    pub fn threshold(&self) -> f64 {
        self.report.config.matching.graspability_threshold
    }

    /// Pivot indices sorted best first (G_P descending, then pivot order).
    pub fn ranked(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.voxels.len()).collect();
        order.sort_by(|&a, &b| {
            self.voxels[b]
                .graspability
                .total_cmp(&self.voxels[a].graspability)
                .then(a.cmp(&b))
        });
        order
    }

    fn position(&self, terrain: DVec3, input: DVec3) -> DVec3 {
        match self.report.map_frame {
            MapFrame::Input => input,
            MapFrame::Terrain => terrain,
        }
    }

    /// The Graspability Map as a PLY vertex table (x y z as `double`).
    pub fn graspability_table(&self) -> PlyTable {
        let rows = &self.voxels;
        let pos: Vec<DVec3> = rows
            .iter()
            .map(|r| self.position(r.terrain, r.input))
            .collect();
        let colour: Vec<[u8; 3]> = rows
            .iter()
            .map(|r| gtd_render::graspability_colour(r.graspability, r.ground))
            .collect();
        let cell = |axis: usize| -> Vec<i32> {
            rows.iter()
                .map(|r| i32::try_from(r.index[axis]).unwrap_or(i32::MAX))
                .collect()
        };
        let columns = vec![
            Column::f64("x", pos.iter().map(|p| p.x).collect()),
            Column::f64("y", pos.iter().map(|p| p.y).collect()),
            Column::f64("z", pos.iter().map(|p| p.z).collect()),
            Column::u8("red", colour.iter().map(|c| c[0]).collect()),
            Column::u8("green", colour.iter().map(|c| c[1]).collect()),
            Column::u8("blue", colour.iter().map(|c| c[2]).collect()),
            Column::f32(
                "graspability",
                rows.iter().map(|r| r.graspability as f32).collect(),
            ),
            Column::f32("g_raw", rows.iter().map(|r| r.g_raw as f32).collect()),
            Column::i32(
                "ssv",
                rows.iter()
                    .map(|r| i32::try_from(r.ssv).unwrap_or(i32::MAX))
                    .collect(),
            ),
            Column::i32(
                "gsv",
                rows.iter()
                    .map(|r| i32::try_from(r.gsv).unwrap_or(i32::MAX))
                    .collect(),
            ),
            Column::u8("ground", rows.iter().map(|r| u8::from(r.ground)).collect()),
            Column::u8("interp", rows.iter().map(|r| u8::from(r.interp)).collect()),
            Column::i32("i", cell(0)),
            Column::i32("j", cell(1)),
            Column::i32("k", cell(2)),
            Column::u8("class", rows.iter().map(|r| r.kind.code()).collect()),
        ];
        PlyTable {
            columns,
            comments: vec![
                format!("gtd {} graspability map", env!("CARGO_PKG_VERSION")),
                format!("frame {}", self.report.map_frame.name()),
                format!("voxel_size {}", self.report.grid.voxel_size),
            ],
        }
    }

    /// The Curvature Map as a PLY vertex table; `None` when the curvature stage did not run.
    pub fn curvature_table(&self) -> Option<PlyTable> {
        if !self.report.curvature.ran {
            return None;
        }
        let rows = &self.surface;
        let pos: Vec<DVec3> = rows
            .iter()
            .map(|r| self.position(r.terrain, r.input))
            .collect();
        let frame = &self.report.terrain_frame;
        let normal: Vec<DVec3> = rows
            .iter()
            .map(|r| match self.report.map_frame {
                MapFrame::Input => frame.rotation() * r.normal_terrain,
                MapFrame::Terrain => r.normal_terrain,
            })
            .collect();
        let colour: Vec<[u8; 3]> = rows.iter().map(|r| r.kind.colour()).collect();
        let columns = vec![
            Column::f64("x", pos.iter().map(|p| p.x).collect()),
            Column::f64("y", pos.iter().map(|p| p.y).collect()),
            Column::f64("z", pos.iter().map(|p| p.z).collect()),
            Column::u8("red", colour.iter().map(|c| c[0]).collect()),
            Column::u8("green", colour.iter().map(|c| c[1]).collect()),
            Column::u8("blue", colour.iter().map(|c| c[2]).collect()),
            Column::f32("k1", rows.iter().map(|r| r.k1 as f32).collect()),
            Column::f32("k2", rows.iter().map(|r| r.k2 as f32).collect()),
            Column::f32("nx", normal.iter().map(|n| n.x as f32).collect()),
            Column::f32("ny", normal.iter().map(|n| n.y as f32).collect()),
            Column::f32("nz", normal.iter().map(|n| n.z as f32).collect()),
            Column::u8("class", rows.iter().map(|r| r.kind.code()).collect()),
        ];
        Some(PlyTable {
            columns,
            comments: vec![
                format!(
                    "gtd {} curvature map: class 0 surface, 1 convex peak, 2 combined",
                    env!("CARGO_PKG_VERSION")
                ),
                format!("frame {}", self.report.map_frame.name()),
            ],
        })
    }

    /// graspable_points.csv: non-ground pivots with G_P ≥ the threshold, best first.
    pub fn graspable_csv(&self) -> String {
        let threshold = self.threshold();
        let mut csv = String::from(
            "rank,x,y,z,x_terrain,y_terrain,z_terrain,graspability,g_raw,ssv,gsv,i,j,k\n",
        );
        let mut rank = 0;
        for i in self.ranked() {
            let r = &self.voxels[i];
            if r.ground || r.graspability < threshold {
                continue;
            }
            rank += 1;
            let (p, t) = (r.input, r.terrain);
            let _ = writeln!(
                csv,
                "{rank},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{},{},{},{}",
                p.x,
                p.y,
                p.z,
                t.x,
                t.y,
                t.z,
                r.graspability,
                r.g_raw,
                r.ssv,
                r.gsv,
                r.index[0],
                r.index[1],
                r.index[2]
            );
        }
        csv
    }

    /// targets.csv; method `gtd` appends the input-frame pose and the three fit terms.
    pub fn targets_csv(&self) -> String {
        let with_pose = self.targets.iter().any(|t| t.pose.is_some());
        let mut csv = String::from(
            "rank,score,members,centroid_x,centroid_y,centroid_z,best_x,best_y,best_z,\
centroid_x_terrain,centroid_y_terrain,centroid_z_terrain,best_x_terrain,best_y_terrain,best_z_terrain",
        );
        if with_pose {
            csv.push_str(
                ",approach_x,approach_y,approach_z,xaxis_x,xaxis_y,xaxis_z,\
yaxis_x,yaxis_y,yaxis_z,fit_free,fit_wrap,fit_contact",
            );
        }
        csv.push('\n');
        for t in &self.targets {
            let (c, b, ct, bt) = (
                t.input.centroid,
                t.input.best,
                t.terrain.centroid,
                t.terrain.best,
            );
            let _ = write!(
                csv,
                "{},{:.6},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                t.rank, t.score, t.members, c.x, c.y, c.z, b.x, b.y, b.z, ct.x, ct.y, ct.z, bt.x, bt.y, bt.z
            );
            if with_pose {
                match &t.pose {
                    Some(p) => {
                        let (a, x, y, f) =
                            (p.input.approach, p.input.x_axis, p.input.y_axis, &p.fit);
                        let _ = write!(
                            csv,
                            ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4}",
                            a.x, a.y, a.z, x.x, x.y, x.z, y.x, y.y, y.z, f.free, f.wrap, f.contact
                        );
                    }
                    None => csv.push_str(&",".repeat(12)),
                }
            }
            csv.push('\n');
        }
        csv
    }

    /// Every map file of the run, rendered in memory (pictures are added by
    /// [`crate::pictures`]).
    ///
    /// # Errors
    /// [`ReportError::Encode`] if a PLY table cannot be encoded.
    pub fn outputs(&self) -> Result<OutputSet, ReportError> {
        let mut out = OutputSet::default();
        out.add(
            "graspability_map.ply",
            ply_bytes("graspability_map.ply", &self.graspability_table())?,
        );
        out.add("graspable_points.csv", self.graspable_csv().into_bytes());
        if let Some(table) = self.curvature_table() {
            out.add("curvature_map.ply", ply_bytes("curvature_map.ply", &table)?);
            out.add("targets.csv", self.targets_csv().into_bytes());
            out.add(
                "targets.json",
                json_bytes(&TargetsFile {
                    targets: self.targets.clone(),
                }),
            );
        }
        if let Some(cells) = &self.solid_cells {
            let mut v = String::from("i,j,k\n");
            for [i, j, k] in cells {
                let _ = writeln!(v, "{i},{j},{k}");
            }
            out.add("voxels.csv", v.into_bytes());
            let g = &self.report.grid;
            out.add(
                "voxels.json",
                json_bytes(&VoxelsFile {
                    origin: g.origin_terrain,
                    frame: "terrain".into(),
                    voxel_size: g.voxel_size,
                    dimensions: g.dimensions,
                    solid: g.solid,
                }),
            );
        }
        out.add("report.json", self.report.to_json());
        Ok(out)
    }
}

fn ply_bytes(name: &str, table: &PlyTable) -> Result<Vec<u8>, ReportError> {
    let mut buf = Vec::new();
    gtd_io::write_ply(&mut buf, table, PlyFormat::BinaryLittleEndian).map_err(|source| {
        ReportError::Encode {
            what: name.into(),
            source,
        }
    })?;
    Ok(buf)
}
