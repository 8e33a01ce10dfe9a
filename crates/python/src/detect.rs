//! `gtd.detect`, `gtd.read_cloud`, `gtd.config` and the `Detection` / `Target` classes.

use glam::DVec3;
use gtd_pipeline::{Config, Pipeline};
use gtd_report::{MapFrame, Report, RunInfo};
use numpy::PyArray2;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

use crate::convert::{points_array, structured, value_error, with_points, Col};
use crate::stages::GripperParams;

/// A Python value as the JSON value of a config key.
fn to_json(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let v: i64 = obj
            .extract()
            .map_err(|_| value_error(format!("parameter `{key}`: integer out of range")))?;
        return Ok(Value::from(v));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::from(obj.extract::<f64>()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(Value::String(obj.extract()?));
    }
    if let Ok(p) = obj.cast::<GripperParams>() {
        return serde_json::to_value(p.get().0).map_err(value_error);
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let v = to_json(&v, &format!("{key}.{k}"))?;
            map.insert(k, v);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>()
        || obj.is_instance_of::<PyTuple>()
        || obj.hasattr("__array__")?
    {
        // Sequences and numpy arrays / scalars (numpy scalars convert through `tolist`).
        let list = if obj.hasattr("tolist")? {
            obj.call_method0("tolist")?
        } else {
            obj.clone()
        };
        if let Ok(seq) = list.cast::<PyList>() {
            return seq
                .iter()
                .map(|v| to_json(&v, key))
                .collect::<PyResult<Vec<_>>>()
                .map(Value::Array);
        }
        if let Ok(seq) = list.cast::<PyTuple>() {
            return seq
                .iter()
                .map(|v| to_json(&v, key))
                .collect::<PyResult<Vec<_>>>()
                .map(Value::Array);
        }
        return to_json(&list, key);
    }
    Err(value_error(format!(
        "parameter `{key}`: unsupported value of type {}",
        obj.get_type().name()?
    )))
}

/// The effective config of `preset` with the gripper choice and keyword overrides applied.
pub(crate) fn build_config(
    preset: &str,
    gripper: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Config> {
    let mut base = gtd_pipeline::preset(preset).map_err(value_error)?;
    let mut list: Vec<(String, Value)> = Vec::new();
    // Keys the caller sets by keyword (dotted path or last name): the gripper's defaults do not
    // replace them (as `gtd detect --gripper` with --voxel-size / --tsv / --h-add).
    let mut explicit: Vec<String> = Vec::new();
    if let Some(d) = overrides {
        for k in d.keys() {
            explicit.push(k.extract()?);
        }
    }
    let is_explicit = |key: &str| {
        let last = key.rsplit('.').next().unwrap_or(key);
        explicit.iter().any(|k| k == key || k == last)
    };
    if let Some(g) = gripper.filter(|g| !g.is_none()) {
        if let Ok(p) = g.cast::<GripperParams>() {
            list.push((
                "gripper.params".into(),
                serde_json::to_value(p.get().0).map_err(value_error)?,
            ));
        } else if let Ok(name) = g.extract::<String>() {
            // Any case, as the CLI's --gripper (`SCAR-E`); the config keeps the canonical name,
            // and the gripper's own settings (voxel size, TSV, H_add) where it is not the preset's.
            let name = gtd_mask::preset_name(&name).map_or(name, str::to_string);
            base.select_gripper(&name, is_explicit);
            list.push((
                "gripper.preset".into(),
                Value::String(base.gripper.preset.clone()),
            ));
            list.push(("gripper.params".into(), Value::Null));
        } else {
            return Err(value_error(
                "gripper: expected a preset name (scar-e, hubrobo, limbero) or a GripperParams",
            ));
        }
    }
    if let Some(d) = overrides {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let v = to_json(&v, &k)?;
            list.push((k, v));
        }
    }
    crate::overrides::apply(base, &list).map_err(value_error)
}

/// A graspable target: a cluster of graspable voxels near a convex peak (SPEC stage 9).
#[pyclass(frozen, get_all, module = "gtd")]
#[derive(Debug, Clone)]
pub struct Target {
    /// 1 = best.
    rank: usize,
    /// G_P of the best voxel.
    score: f64,
    /// Number of combined points in the cluster.
    members: usize,
    /// Best voxel centre, input frame (method `gtd`: the palm goes to `pose_position`).
    position: (f64, f64, f64),
    /// Cluster centroid, input frame.
    centroid: (f64, f64, f64),
    /// Best voxel centre, terrain frame.
    position_terrain: (f64, f64, f64),
    /// Cluster centroid, terrain frame.
    centroid_terrain: (f64, f64, f64),
    /// Row of `Detection.map` of the best voxel.
    map_index: usize,
    /// Method `gtd`: where the palm centre goes (the grasp pose's position, input frame: on the
    /// approach axis through the best voxel, at the palm's height) — the position of
    /// `targets.json`'s pose, the MCAP's and the live node's PoseArray; `None` in method `thesis`.
    pose_position: Option<(f64, f64, f64)>,
    /// Method `gtd`: approach direction, input frame (unit, out of the surface into free space,
    /// along which the gripper closes); `None` in method `thesis`.
    approach: Option<(f64, f64, f64)>,
    /// Method `gtd`: first axis of the right-handed grasp frame (x, y, approach), input frame.
    x_axis: Option<(f64, f64, f64)>,
    /// Method `gtd`: second axis of the grasp frame, input frame.
    y_axis: Option<(f64, f64, f64)>,
}

fn tuple3(v: DVec3) -> (f64, f64, f64) {
    (v.x, v.y, v.z)
}

#[pymethods]
impl Target {
    fn __repr__(&self) -> String {
        let (x, y, z) = self.position;
        format!(
            "Target(rank={}, score={:.3}, members={}, position=({x:.3}, {y:.3}, {z:.3}))",
            self.rank, self.score, self.members
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Target>().is_ok_and(|o| {
            let o = o.get();
            (
                o.rank,
                o.score,
                o.members,
                o.position,
                o.centroid,
                o.map_index,
            ) == (
                self.rank,
                self.score,
                self.members,
                self.position,
                self.centroid,
                self.map_index,
            ) && (o.position_terrain, o.centroid_terrain)
                == (self.position_terrain, self.centroid_terrain)
                && (o.pose_position, o.approach, o.x_axis, o.y_axis)
                    == (self.pose_position, self.approach, self.x_axis, self.y_axis)
        })
    }

    /// The target as a plain dict.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("rank", self.rank)?;
        d.set_item("score", self.score)?;
        d.set_item("members", self.members)?;
        d.set_item("position", self.position)?;
        d.set_item("centroid", self.centroid)?;
        d.set_item("position_terrain", self.position_terrain)?;
        d.set_item("centroid_terrain", self.centroid_terrain)?;
        d.set_item("map_index", self.map_index)?;
        d.set_item("pose_position", self.pose_position)?;
        d.set_item("approach", self.approach)?;
        d.set_item("x_axis", self.x_axis)?;
        d.set_item("y_axis", self.y_axis)?;
        Ok(d)
    }
}

/// Everything one run of the detector produced.
#[pyclass(frozen, module = "gtd")]
pub struct Detection {
    pipeline: Pipeline,
    detection: gtd_pipeline::Detection,
    input_label: String,
}

#[pymethods]
impl Detection {
    /// The Graspability Map: one row per evaluated voxel (pivot), as `graspability_map.ply`.
    #[getter]
    fn map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = &self.detection;
        let n = d.scores.len();
        let centres: Vec<DVec3> = d
            .scores
            .iter()
            .map(|s| d.frame.to_input(d.grid.centre(s.index)))
            .collect();
        let idx = |axis: usize| -> Vec<i32> {
            d.scores
                .iter()
                .map(|s| i32::try_from(s.index[axis]).unwrap_or(i32::MAX))
                .collect()
        };
        structured(
            py,
            n,
            vec![
                Col::new(py, "x", centres.iter().map(|p| p.x).collect()),
                Col::new(py, "y", centres.iter().map(|p| p.y).collect()),
                Col::new(py, "z", centres.iter().map(|p| p.z).collect()),
                Col::new(
                    py,
                    "graspability",
                    d.scores.iter().map(|s| s.graspability).collect(),
                ),
                Col::new(py, "g_raw", d.scores.iter().map(|s| s.g_raw).collect()),
                Col::new(py, "ssv", d.scores.iter().map(|s| s.ssv).collect()),
                Col::new(py, "gsv", d.scores.iter().map(|s| s.gsv).collect()),
                Col::new(py, "ground", d.ground.clone()),
                Col::new(py, "i", idx(0)),
                Col::new(py, "j", idx(1)),
                Col::new(py, "k", idx(2)),
            ],
        )
    }

    /// Ranked targets, best first.
    #[getter]
    fn targets(&self) -> Vec<Target> {
        self.detection
            .targets
            .iter()
            .map(|t| Target {
                rank: t.rank,
                score: t.score,
                members: t.members,
                position: tuple3(t.best_input),
                centroid: tuple3(t.centroid_input),
                position_terrain: tuple3(t.best_terrain),
                centroid_terrain: tuple3(t.centroid_terrain),
                map_index: t.best_pivot,
                pose_position: t.pose.as_ref().map(|p| tuple3(p.input.position)),
                approach: t.pose.as_ref().map(|p| tuple3(p.input.approach)),
                x_axis: t.pose.as_ref().map(|p| tuple3(p.input.x_axis)),
                y_axis: t.pose.as_ref().map(|p| tuple3(p.input.y_axis)),
            })
            .collect()
    }

    /// The report of `gtd detect` (`report.json`) as a dict.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let info = RunInfo {
            input_label: self.input_label.clone(),
            frame: MapFrame::Input,
            ..RunInfo::default()
        };
        let report = Report::new(&self.pipeline, &self.detection, &info);
        let text = serde_json::to_string(&report).map_err(value_error)?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// 4×4 homogeneous transform from the terrain frame Σ_T to the input frame:
    /// `p_input = T[:3, :3] @ p_terrain + T[:3, 3]`.
    #[getter]
    fn terrain_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = &self.detection.frame;
        let r = f.rotation;
        let o = f.origin;
        let rows = vec![
            vec![r.x_axis.x, r.y_axis.x, r.z_axis.x, o.x],
            vec![r.x_axis.y, r.y_axis.y, r.z_axis.y, o.y],
            vec![r.x_axis.z, r.y_axis.z, r.z_axis.z, o.z],
            vec![0.0, 0.0, 0.0, 1.0],
        ];
        PyArray2::from_vec2(py, &rows).map_err(value_error)
    }

    /// The voxelized surface cloud (after downsampling and interpolation), terrain frame, (N, 3).
    #[getter]
    fn surface_cloud<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        points_array(py, &self.detection.surface_cloud)
    }

    /// Per point of `surface_cloud`, when the curvature stage ran (else `None`): the structured
    /// array of `gtd.curvature` (points outside a `candidates` scope are unclassified, NaN).
    #[getter]
    fn curvature<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.detection
            .curvature
            .as_ref()
            .map(|k| crate::stages::curvature_array(py, k))
            .transpose()
    }

    /// Rows of `map` that passed the combined criterion (graspable, not ground, near a peak).
    #[getter]
    fn combined<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<i64>> {
        let rows = self
            .detection
            .combined
            .iter()
            .map(|&i| i64::try_from(i).unwrap_or(i64::MAX))
            .collect();
        numpy::PyArray1::from_vec(py, rows)
    }

    /// The effective configuration as a dict (the TOML of `gtd config`, as Python values).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_dict(py, self.pipeline.config())
    }

    fn __repr__(&self) -> String {
        let d = &self.detection;
        let threshold = self.pipeline.config().matching.graspability_threshold;
        format!(
            "Detection({} points, {} pivots, {} graspable (G_P >= {threshold}), {} targets)",
            d.input_points,
            d.scores.len(),
            d.graspable_count(threshold),
            d.targets.len()
        )
    }
}

fn config_dict<'py>(py: Python<'py>, c: &Config) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(c).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Runs the whole detector on `points`, an (N, 3) array in metres.
#[pyfunction]
#[pyo3(signature = (points, preset = "scenario4-prescan", gripper = None, **overrides))]
pub(crate) fn detect(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    preset: &str,
    gripper: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Detection> {
    let config = build_config(preset, gripper, overrides)?;
    let pipeline = py.detach(|| Pipeline::new(config)).map_err(value_error)?;
    with_points(points, "points", |cloud| {
        let detection = py.detach(|| pipeline.run(cloud)).map_err(value_error)?;
        Ok(Detection {
            input_label: format!("numpy array ({} points)", cloud.len()),
            pipeline,
            detection,
        })
    })
}

/// The effective configuration `detect` would use, as a dict.
#[pyfunction]
#[pyo3(signature = (preset = "scenario4-prescan", gripper = None, **overrides))]
pub(crate) fn config<'py>(
    py: Python<'py>,
    preset: &str,
    gripper: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let c = build_config(preset, gripper, overrides)?;
    config_dict(py, &c)
}

/// Reads a `.pcd` or `.ply` point cloud; non-finite points are dropped.
#[pyfunction]
pub(crate) fn read_cloud<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<Bound<'py, PyAny>> {
    let cloud = py
        .detach(|| gtd_io::read_cloud_file(&path))
        .map_err(|e| match e.root() {
            // A missing file is Python's FileNotFoundError (an OSError), as `open` raises.
            gtd_io::IoError::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
                PyFileNotFoundError::new_err(e.to_string())
            }
            _ if is_os_error(&e) => PyOSError::new_err(e.to_string()),
            _ => value_error(e),
        })?;
    points_array(py, &cloud.points)
}

fn is_os_error(e: &gtd_io::IoError) -> bool {
    match e {
        // A directory, FIFO or device where a file is expected: as `open` would, an OSError.
        gtd_io::IoError::Io(_) | gtd_io::IoError::NotRegularFile { .. } => true,
        gtd_io::IoError::WithPath { source, .. } => is_os_error(source),
        _ => false,
    }
}
