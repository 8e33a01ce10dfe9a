//! Turning a [`Detection`] into the files `gtd detect` writes (SPEC "Maps", issue contract):
//! graspability_map.ply, graspable_points.csv, report.json, curvature_map.ply, targets.csv,
//! targets.json and optionally voxels.csv / voxels.json.

use std::collections::HashSet;
use std::fmt::Write as _;

use clap::ValueEnum;
use glam::DVec3;
use gtd_convex::SurfaceClass;
use gtd_io::{Column, PlyFormat, PlyTable};
use gtd_pipeline::{Detection, Pipeline};
use serde_json::{json, Value};

use crate::output::OutputSet;
use crate::CliError;

/// Frame of the coordinates written to the maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameChoice {
    /// The frame of the input cloud (sensor, robot or world).
    Input,
    /// The terrain frame Σ_T (origin at the cloud centroid, z along the plane normal).
    Terrain,
}

/// What the map writers need besides the detection.
pub struct MapInputs<'a> {
    /// Input description for the report.
    pub input_label: &'a str,
    /// The input's coordinate frame id (a ROS `frame_id`), when known.
    pub input_frame_id: Option<&'a str>,
    /// The pipeline that ran.
    pub pipeline: &'a Pipeline,
    /// Its result.
    pub detection: &'a Detection,
    /// Output coordinate frame.
    pub frame: FrameChoice,
    /// Write voxels.csv / voxels.json.
    pub export_voxels: bool,
    /// Non-finite points the reader dropped before the pipeline saw the cloud.
    pub reader_dropped_non_finite: usize,
    /// Time spent reading the input, ms (reported apart from the stage times).
    pub read_ms: f64,
}

/// Colour of the curvature map: convex peaks.
pub const PEAK_RGB: [u8; 3] = [0, 0, 255];
/// Colour of the curvature map: combined points.
pub const COMBINED_RGB: [u8; 3] = [0, 100, 0];
/// Colour of the curvature map: other points.
pub const OTHER_RGB: [u8; 3] = [160, 160, 160];

fn to_frame(d: &Detection, frame: FrameChoice, p: DVec3) -> DVec3 {
    match frame {
        FrameChoice::Input => d.frame.to_input(p),
        FrameChoice::Terrain => p,
    }
}

fn json_bytes(v: &Value) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s.into_bytes()
}

fn xyz(p: DVec3) -> Value {
    json!({"x": p.x, "y": p.y, "z": p.z})
}

/// Pivot indices sorted best first (G_P descending, then pivot order).
pub fn ranked_pivots(d: &Detection) -> Vec<usize> {
    let mut order: Vec<usize> = (0..d.scores.len()).collect();
    order.sort_by(|&a, &b| {
        d.scores[b]
            .graspability
            .total_cmp(&d.scores[a].graspability)
            .then(a.cmp(&b))
    });
    order
}

/// Columns of a PLY table, each filled from one accessor over the rows.
struct Columns<'a, R> {
    rows: &'a [R],
    columns: Vec<Column>,
}

impl<R> Columns<'_, R> {
    fn f32(mut self, name: &str, f: impl Fn(&R) -> f64) -> Self {
        self.columns.push(Column::f32(
            name,
            self.rows.iter().map(|r| f(r) as f32).collect(),
        ));
        self
    }
    fn u8(mut self, name: &str, f: impl Fn(&R) -> u8) -> Self {
        self.columns
            .push(Column::u8(name, self.rows.iter().map(f).collect()));
        self
    }
    fn i32(mut self, name: &str, f: impl Fn(&R) -> usize) -> Self {
        let data = self
            .rows
            .iter()
            .map(|r| i32::try_from(f(r)).unwrap_or(i32::MAX))
            .collect();
        self.columns.push(Column::i32(name, data));
        self
    }
    /// `x y z` then `red green blue`.
    fn position_and_colour(self, pos: impl Fn(&R) -> DVec3, rgb: impl Fn(&R) -> [u8; 3]) -> Self {
        self.f32("x", |r| pos(r).x)
            .f32("y", |r| pos(r).y)
            .f32("z", |r| pos(r).z)
            .u8("red", |r| rgb(r)[0])
            .u8("green", |r| rgb(r)[1])
            .u8("blue", |r| rgb(r)[2])
    }
}

fn columns<R>(rows: &[R]) -> Columns<'_, R> {
    Columns {
        rows,
        columns: Vec::new(),
    }
}

/// The graspability map as a PLY vertex table.
pub fn graspability_table(d: &Detection, frame: FrameChoice) -> PlyTable {
    let rows: Vec<(DVec3, &_, bool)> = d
        .scores
        .iter()
        .zip(&d.ground)
        .map(|(s, &ground)| (to_frame(d, frame, d.grid.centre(s.index)), s, ground))
        .collect();
    let table = columns(&rows)
        .position_and_colour(
            |r| r.0,
            |r| gtd_render::graspability_colour(r.1.graspability, r.2),
        )
        .f32("graspability", |r| r.1.graspability)
        .f32("g_raw", |r| r.1.g_raw)
        .i32("ssv", |r| r.1.ssv as usize)
        .i32("gsv", |r| r.1.gsv as usize)
        .u8("ground", |r| u8::from(r.2))
        .i32("i", |r| r.1.index[0])
        .i32("j", |r| r.1.index[1])
        .i32("k", |r| r.1.index[2]);
    let frame_name = if frame == FrameChoice::Input {
        "input"
    } else {
        "terrain"
    };
    PlyTable {
        columns: table.columns,
        comments: vec![
            format!("gtd {} graspability map", env!("CARGO_PKG_VERSION")),
            format!("frame {frame_name}"),
            format!("voxel_size {}", d.grid.voxel_size()),
        ],
    }
}

/// The curvature map as a PLY vertex table (the voxelized surface cloud).
pub fn curvature_table(d: &Detection, frame: FrameChoice) -> Option<PlyTable> {
    struct Row {
        p: DVec3,
        k: gtd_convex::PointCurvature,
        normal: DVec3,
        rgb: [u8; 3],
    }
    let curvature = d.curvature.as_ref()?;
    let combined_voxels: HashSet<[usize; 3]> = d
        .combined
        .iter()
        .filter_map(|&i| d.scores.get(i))
        .map(|s| s.index)
        .collect();
    let rows: Vec<Row> = d
        .surface_cloud
        .iter()
        .zip(curvature)
        .map(|(p, k)| {
            let rgb = if d
                .grid
                .index_of(*p)
                .is_some_and(|ix| combined_voxels.contains(&ix))
            {
                COMBINED_RGB
            } else if k.class == SurfaceClass::ConvexPeak {
                PEAK_RGB
            } else {
                OTHER_RGB
            };
            let normal = match frame {
                FrameChoice::Input => d.frame.rotation * k.normal,
                FrameChoice::Terrain => k.normal,
            };
            Row {
                p: to_frame(d, frame, *p),
                k: *k,
                normal,
                rgb,
            }
        })
        .collect();
    let table = columns(&rows)
        .position_and_colour(|r| r.p, |r| r.rgb)
        .f32("k1", |r| r.k.k1)
        .f32("k2", |r| r.k.k2)
        .f32("nx", |r| r.normal.x)
        .f32("ny", |r| r.normal.y)
        .f32("nz", |r| r.normal.z);
    Some(PlyTable {
        columns: table.columns,
        comments: vec![format!(
            "gtd {} curvature map: peaks blue, combined points dark green",
            env!("CARGO_PKG_VERSION")
        )],
    })
}

fn ply_bytes(table: &PlyTable) -> Result<Vec<u8>, CliError> {
    let mut buf = Vec::new();
    gtd_io::write_ply(&mut buf, table, PlyFormat::BinaryLittleEndian)
        .map_err(|e| CliError::Input(format!("encoding PLY: {e}")))?;
    Ok(buf)
}

/// Targets as JSON values (both frames).
pub fn targets_json(d: &Detection) -> Value {
    Value::Array(
        d.targets
            .iter()
            .map(|t| {
                json!({
                    "rank": t.rank,
                    "score": t.score,
                    "members": t.members,
                    "input": {"centroid": xyz(t.centroid_input), "best": xyz(t.best_input)},
                    "terrain": {"centroid": xyz(t.centroid_terrain), "best": xyz(t.best_terrain)},
                })
            })
            .collect(),
    )
}

/// The full report.json value.
pub fn report_json(m: &MapInputs) -> Value {
    let d = m.detection;
    let c = m.pipeline.config();
    let mask = m.pipeline.mask();
    let diag = &d.frame_diagnostics;
    let cols = d.frame.rotation.to_cols_array_2d();
    let threshold = c.matching.graspability_threshold;
    let graspable = d.graspable_count(threshold);
    let mut times = serde_json::Map::new();
    times.insert("read_input".into(), json!(m.read_ms));
    for t in &d.timings {
        times.insert(t.stage.into(), json!(t.ms));
    }
    times.insert("total_stages".into(), json!(d.total_ms()));
    let config_value: Value = toml::from_str::<toml::Value>(&c.to_toml())
        .ok()
        .and_then(|v| serde_json::to_value(v).ok())
        .unwrap_or(Value::Null);
    json!({
        "tool": "gtd",
        "version": env!("CARGO_PKG_VERSION"),
        "input": m.input_label,
        "input_frame_id": m.input_frame_id,
        "points": {
            "read": d.input_points + m.reader_dropped_non_finite,
            "non_finite_dropped": d.dropped_non_finite + m.reader_dropped_non_finite,
            "finite": d.input_points - d.dropped_non_finite,
            "downsampled": d.downsampled_points,
            "voxelized": d.surface_cloud.len(),
            "interpolated": d.interp_spacing.is_some(),
        },
        "terrain_frame": {
            "origin": d.frame.origin.to_array(),
            "rotation_columns": {"x_t": cols[0], "y_t": cols[1], "z_t": cols[2]},
            "orientation_rule": format!("{:?}", diag.orientation_rule).to_lowercase(),
            "axis_rule": format!("{:?}", diag.axis_rule).to_lowercase(),
            "rms_distance_to_plane": diag.rms_distance,
            "tilt_from_input_z_deg": diag.tilt_from_input_z_rad.to_degrees(),
        },
        "interpolation_spacing": d.interp_spacing,
        "grid": {
            "dimensions": d.grid.dims(),
            "voxel_size": d.grid.voxel_size(),
            "origin_terrain": d.grid.origin().to_array(),
            "solid": d.grid.solid_count(),
        },
        "mask": {
            "side": mask.side(),
            "height": mask.height(),
            "h_add": mask.h_add(),
            "solid": mask.solid_count(),
        },
        "pivots": d.scores.len(),
        "ground_pivots": d.ground.iter().filter(|g| **g).count(),
        "graspable": graspable,
        "curvature": {
            "ran": d.curvature.is_some(),
            "scope": format!("{:?}", c.curvature.scope).to_lowercase(),
            "evaluated_points": d.curvature_evaluated,
            "peaks": d.peak_count(),
            "combined": d.combined.len(),
            "targets": d.targets.len(),
        },
        "config": config_value,
        "times_ms": Value::Object(times),
    })
}

/// Every output file of `gtd detect`, in memory.
pub fn build_outputs(m: &MapInputs) -> Result<OutputSet, CliError> {
    let d = m.detection;
    let mut out = OutputSet::default();
    out.add(
        "graspability_map.ply",
        ply_bytes(&graspability_table(d, m.frame))?,
    );

    let threshold = m.pipeline.config().matching.graspability_threshold;
    let mut csv =
        String::from("rank,x,y,z,x_terrain,y_terrain,z_terrain,graspability,g_raw,ssv,gsv,i,j,k\n");
    let mut rank = 0;
    for i in ranked_pivots(d) {
        let (s, ground) = (&d.scores[i], d.ground[i]);
        if ground || s.graspability < threshold {
            continue;
        }
        rank += 1;
        let t = d.grid.centre(s.index);
        let p = d.frame.to_input(t);
        let _ = writeln!(
            csv,
            "{rank},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{},{},{},{}",
            p.x,
            p.y,
            p.z,
            t.x,
            t.y,
            t.z,
            s.graspability,
            s.g_raw,
            s.ssv,
            s.gsv,
            s.index[0],
            s.index[1],
            s.index[2]
        );
    }
    out.add("graspable_points.csv", csv.into_bytes());

    if let Some(table) = curvature_table(d, m.frame) {
        out.add("curvature_map.ply", ply_bytes(&table)?);
        let mut t_csv = String::from(
            "rank,score,members,centroid_x,centroid_y,centroid_z,best_x,best_y,best_z,\
centroid_x_terrain,centroid_y_terrain,centroid_z_terrain,best_x_terrain,best_y_terrain,best_z_terrain\n",
        );
        for t in &d.targets {
            let (c, b, ct, bt) = (
                t.centroid_input,
                t.best_input,
                t.centroid_terrain,
                t.best_terrain,
            );
            let _ = writeln!(
                t_csv,
                "{},{:.6},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                t.rank, t.score, t.members, c.x, c.y, c.z, b.x, b.y, b.z, ct.x, ct.y, ct.z, bt.x, bt.y, bt.z
            );
        }
        out.add("targets.csv", t_csv.into_bytes());
        out.add(
            "targets.json",
            json_bytes(&json!({"targets": targets_json(d)})),
        );
    }

    if m.export_voxels {
        let mut v = String::from("i,j,k\n");
        for [i, j, k] in d.grid.iter_solid() {
            let _ = writeln!(v, "{i},{j},{k}");
        }
        out.add("voxels.csv", v.into_bytes());
        out.add(
            "voxels.json",
            json_bytes(&json!({
                "origin": d.grid.origin().to_array(),
                "frame": "terrain",
                "voxel_size": d.grid.voxel_size(),
                "dimensions": d.grid.dims(),
                "solid": d.grid.solid_count(),
            })),
        );
    }
    out.add("report.json", json_bytes(&report_json(m)));
    Ok(out)
}
