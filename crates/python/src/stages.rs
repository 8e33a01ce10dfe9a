//! The stages alone: `fit_plane`, `voxelize`, `gripper_mask`, `match`, `curvature`, and the
//! `GripperParams`, `Plane` and `VoxelGrid` classes.

use glam::DVec3;
use gtd_convex::{CurvatureParams, SurfaceClass};
use gtd_mask::{GripperMask, MaskModel};
use gtd_matcher::MatchParams;
use numpy::ndarray::Array3;
use numpy::{PyArray3, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{points_array, structured, value_error, vec3, with_points, Col};

/// Gripper geometry in millimetres and degrees (thesis Tab. 3-2).
#[pyclass(module = "gtd", name = "GripperParams", frozen)]
#[derive(Debug, Clone, Copy)]
pub struct GripperParams(pub(crate) gtd_mask::GripperParams);

const FIELDS: [&str; 10] = [
    "palm_diameter",
    "finger_joint_diameter",
    "finger_length",
    "spine_length",
    "spine_depth",
    "opening_angle_deg",
    "closing_angle_deg",
    "opening_spine_radius",
    "opening_spine_depth",
    "grasp_height",
];

fn params_to_array(p: &gtd_mask::GripperParams) -> [f64; 10] {
    [
        p.palm_diameter,
        p.finger_joint_diameter,
        p.finger_length,
        p.spine_length,
        p.spine_depth,
        p.opening_angle_deg,
        p.closing_angle_deg,
        p.opening_spine_radius,
        p.opening_spine_depth,
        p.grasp_height,
    ]
}

#[pymethods]
impl GripperParams {
    /// All ten parameters, mm and degrees; validated like a config's `[gripper.params]`.
    #[new]
    #[pyo3(signature = (*, palm_diameter, finger_joint_diameter, finger_length, spine_length,
        spine_depth, opening_angle_deg, closing_angle_deg, opening_spine_radius,
        opening_spine_depth, grasp_height))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        palm_diameter: f64,
        finger_joint_diameter: f64,
        finger_length: f64,
        spine_length: f64,
        spine_depth: f64,
        opening_angle_deg: f64,
        closing_angle_deg: f64,
        opening_spine_radius: f64,
        opening_spine_depth: f64,
        grasp_height: f64,
    ) -> PyResult<Self> {
        let p = gtd_mask::GripperParams {
            palm_diameter,
            finger_joint_diameter,
            finger_length,
            spine_length,
            spine_depth,
            opening_angle_deg,
            closing_angle_deg,
            opening_spine_radius,
            opening_spine_depth,
            grasp_height,
        };
        p.validate()
            .map_err(|e| value_error(format!("gripper.params: {e}")))?;
        Ok(Self(p))
    }

    /// The preset gripper `name`: `scar-e`, `hubrobo` or `limbero`.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        gtd_mask::GripperParams::preset(name)
            .map(Self)
            .map_err(|e| value_error(format!("gripper: {e}")))
    }

    /// A copy with some parameters changed (keywords as in the constructor).
    #[pyo3(signature = (**changes))]
    fn replace(&self, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut values = params_to_array(&self.0);
        if let Some(changes) = changes {
            for (k, v) in changes.iter() {
                let k: String = k.extract()?;
                let slot = FIELDS.iter().position(|f| *f == k).ok_or_else(|| {
                    value_error(format!(
                        "GripperParams has no parameter `{k}`; parameters: {}",
                        FIELDS.join(", ")
                    ))
                })?;
                values[slot] = v.extract()?;
            }
        }
        let [a, b, c, d, e, f, g, h, i, j] = values;
        Self::new(a, b, c, d, e, f, g, h, i, j)
    }

    /// The parameters as a dict.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in FIELDS.iter().zip(params_to_array(&self.0)) {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Ø_P [mm]: palm diameter.
    #[getter]
    fn palm_diameter(&self) -> f64 {
        self.0.palm_diameter
    }
    /// Ø_FJ [mm]: distance between two opposite first finger joints.
    #[getter]
    fn finger_joint_diameter(&self) -> f64 {
        self.0.finger_joint_diameter
    }
    /// L_F [mm]: first finger segment.
    #[getter]
    fn finger_length(&self) -> f64 {
        self.0.finger_length
    }
    /// L_S [mm]: last finger segment (carrying the spine).
    #[getter]
    fn spine_length(&self) -> f64 {
        self.0.spine_length
    }
    /// D_S [mm]: spine length.
    #[getter]
    fn spine_depth(&self) -> f64 {
        self.0.spine_depth
    }
    /// θ_o [deg]: maximum opening angle from the vertical.
    #[getter]
    fn opening_angle_deg(&self) -> f64 {
        self.0.opening_angle_deg
    }
    /// θ_c [deg]: maximum closing angle from the vertical.
    #[getter]
    fn closing_angle_deg(&self) -> f64 {
        self.0.closing_angle_deg
    }
    /// R_os [mm]: palm centre to the furthest spine tip, open.
    #[getter]
    fn opening_spine_radius(&self) -> f64 {
        self.0.opening_spine_radius
    }
    /// D_os [mm]: horizontal plane to the spine tip, open.
    #[getter]
    fn opening_spine_depth(&self) -> f64 {
        self.0.opening_spine_depth
    }
    /// H_c [mm]: closing height, the mask height H_GM (Eq. 3-7).
    #[getter]
    fn grasp_height(&self) -> f64 {
        self.0.grasp_height
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<GripperParams>()
            .is_ok_and(|o| o.get().0 == self.0)
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = FIELDS
            .iter()
            .zip(params_to_array(&self.0))
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        format!("GripperParams({})", parts.join(", "))
    }
}

/// The gripper geometry a `gripper=` argument selects: a preset name or a `GripperParams`.
fn gripper_of(g: &Bound<'_, PyAny>) -> PyResult<gtd_mask::GripperParams> {
    if let Ok(p) = g.cast::<GripperParams>() {
        return Ok(p.get().0);
    }
    let name: String = g.extract().map_err(|_| {
        value_error("gripper: expected a preset name (scar-e, hubrobo, limbero) or a GripperParams")
    })?;
    GripperParams::preset(&name).map(|p| p.0)
}

/// Least-squares regression plane (Eq. 2-14, 2-15).
#[pyclass(frozen, module = "gtd")]
pub struct Plane(gtd_plane::Plane);

#[pymethods]
impl Plane {
    /// Centroid r_CT of the points, input frame.
    #[getter]
    fn centroid<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3(py, self.0.centroid)
    }
    /// Unit normal n_T (canonical sign: largest-magnitude component positive, not oriented).
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3(py, self.0.normal)
    }
    /// Eigenvalues of the scatter matrix, ascending (m²).
    #[getter]
    fn eigenvalues<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3(py, DVec3::from_array(self.0.eigenvalues))
    }
    fn __repr__(&self) -> String {
        let (c, n) = (self.0.centroid, self.0.normal);
        format!(
            "Plane(centroid=({:.4}, {:.4}, {:.4}), normal=({:.4}, {:.4}, {:.4}))",
            c.x, c.y, c.z, n.x, n.y, n.z
        )
    }
}

/// Fits the regression plane of an (N, 3) point array.
#[pyfunction]
pub(crate) fn fit_plane(py: Python<'_>, points: &Bound<'_, PyAny>) -> PyResult<Plane> {
    with_points(points, "points", |p| {
        py.detach(|| gtd_plane::fit_plane(p))
            .map(Plane)
            .map_err(|e| value_error(format!("plane fit: {e}")))
    })
}

/// A bit-packed occupancy grid (SPEC stage 5).
#[pyclass(frozen, module = "gtd")]
pub struct VoxelGrid(pub(crate) gtd_voxel::VoxelGrid);

#[pymethods]
impl VoxelGrid {
    /// A grid from a boolean occupancy array indexed `[i, j, k]`.
    #[staticmethod]
    #[pyo3(signature = (occupancy, origin, voxel_size, cell_budget = gtd_voxel::DEFAULT_CELL_BUDGET))]
    fn from_occupancy(
        occupancy: &Bound<'_, PyAny>,
        origin: [f64; 3],
        voxel_size: f64,
        cell_budget: u64,
    ) -> PyResult<Self> {
        let occ = bool_array(occupancy, "occupancy")?;
        let ro = occ.try_readonly().map_err(value_error)?;
        let view = ro.as_array();
        let (nx, ny, nz) = view.dim();
        let mut grid = gtd_voxel::VoxelGrid::empty(
            DVec3::from_array(origin),
            voxel_size,
            [nx, ny, nz],
            cell_budget,
        )
        .map_err(|e| value_error(format!("VoxelGrid.from_occupancy: {e}")))?;
        for ((i, j, k), &v) in view.indexed_iter() {
            if v {
                grid.set(i, j, k, true).map_err(value_error)?;
            }
        }
        Ok(Self(grid))
    }

    /// `(nx, ny, nz)`.
    #[getter]
    fn dims(&self) -> (usize, usize, usize) {
        let [a, b, c] = self.0.dims();
        (a, b, c)
    }
    /// Corner of voxel (0, 0, 0), grid frame.
    #[getter]
    fn origin<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vec3(py, self.0.origin())
    }
    /// Voxel edge length, metres.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.0.voxel_size()
    }
    /// Number of solid voxels.
    #[getter]
    fn solid_count(&self) -> usize {
        self.0.solid_count()
    }
    /// The occupancy as a boolean array of shape `dims`, indexed `[i, j, k]`.
    fn occupancy<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<bool>> {
        let [nx, ny, nz] = self.0.dims();
        let arr = Array3::from_shape_fn((nx, ny, nz), |(i, j, k)| self.0.get(i, j, k));
        PyArray3::from_owned_array(py, arr)
    }
    /// Indices `(M, 3)` of the solid voxels, in linear order (`i` fastest, `k` slowest).
    fn solid_indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<i64> = self
            .0
            .iter_solid()
            .flat_map(|ix| ix.map(|v| i64::try_from(v).unwrap_or(i64::MAX)))
            .collect();
        let m = flat.len() / 3;
        Ok(numpy::PyArray1::from_vec(py, flat)
            .reshape([m, 3])?
            .into_any())
    }
    /// Centres `(M, 3)` of the solid voxels, same order as `solid_indices`.
    fn centres<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c: Vec<DVec3> = self.0.iter_solid().map(|ix| self.0.centre(ix)).collect();
        points_array(py, &c)
    }
    fn __repr__(&self) -> String {
        let [a, b, c] = self.0.dims();
        format!(
            "VoxelGrid(dims=({a}, {b}, {c}), voxel_size={}, solid={})",
            self.0.voxel_size(),
            self.0.solid_count()
        )
    }
}

/// Voxelizes an (N, 3) point array (SPEC stage 5).
#[pyfunction]
#[pyo3(signature = (points, voxel_size, cell_budget = gtd_voxel::DEFAULT_CELL_BUDGET))]
pub(crate) fn voxelize(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    voxel_size: f64,
    cell_budget: u64,
) -> PyResult<VoxelGrid> {
    with_points(points, "points", |p| {
        py.detach(|| gtd_voxel::VoxelGrid::from_points(p, voxel_size, cell_budget))
            .map(VoxelGrid)
            .map_err(|e| value_error(format!("voxelize: {e}")))
    })
}

fn bool_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyArray3<bool>>> {
    let arr = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => obj
            .py()
            .import("numpy")?
            .call_method1("asarray", (obj,))?
            .cast_into::<PyUntypedArray>()
            .map_err(|_| value_error(format!("{name}: expected a boolean array")))?,
    };
    if arr.ndim() != 3 {
        return Err(value_error(format!(
            "{name}: expected a 3-D boolean array, got shape {}",
            crate::convert::py_shape(arr.shape())
        )));
    }
    if arr.dtype().kind() != b'b' {
        return Err(value_error(format!(
            "{name}: expected a boolean array, got dtype {}",
            arr.dtype()
        )));
    }
    arr.cast_into::<PyArray3<bool>>()
        .map_err(|_| value_error(format!("{name}: expected a boolean array")))
}

fn mask_model(model: &str, exclude_outside: bool) -> PyResult<MaskModel> {
    match model {
        "thesis" => Ok(MaskModel::Thesis),
        "cylindrical" => Ok(MaskModel::Cylindrical { exclude_outside }),
        other => Err(value_error(format!(
            "model: unknown mask model `{other}`; valid names: thesis, cylindrical"
        ))),
    }
}

/// The gripper mask as a boolean array `[x, y, l]` of shape `(side, side, h_add + H)`.
#[pyfunction]
#[pyo3(signature = (gripper = None, voxel_size = 0.01, h_add = 1, model = "thesis", exclude_outside = false, counted = false))]
pub(crate) fn gripper_mask<'py>(
    py: Python<'py>,
    gripper: Option<&Bound<'py, PyAny>>,
    voxel_size: f64,
    h_add: usize,
    model: &str,
    exclude_outside: bool,
    counted: bool,
) -> PyResult<Bound<'py, PyArray3<bool>>> {
    let params = match gripper.filter(|g| !g.is_none()) {
        Some(g) => gripper_of(g)?,
        None => gtd_mask::GripperParams::scar_e(),
    };
    let mask = GripperMask::generate(
        &params,
        voxel_size,
        mask_model(model, exclude_outside)?,
        h_add,
    )
    .map_err(|e| value_error(format!("mask: {e}")))?;
    let (side, height) = (mask.side(), mask.height());
    let cells = if counted {
        mask.counted_slice()
    } else {
        mask.solid_slice()
    };
    let arr = Array3::from_shape_fn((side, side, h_add + height), |(x, y, l)| {
        if l < h_add {
            counted // void layers: never solid, always counted
        } else {
            cells
                .get(x + side * (y + side * (l - h_add)))
                .copied()
                .unwrap_or(false)
        }
    });
    Ok(PyArray3::from_owned_array(py, arr))
}

/// A `GripperMask` from `[x, y, l]` arrays whose first `h_add` layers are void.
fn mask_from_arrays(
    solid: &Bound<'_, PyAny>,
    counted: Option<&Bound<'_, PyAny>>,
    h_add: usize,
) -> PyResult<GripperMask> {
    let solid = bool_array(solid, "mask")?;
    let ro = solid.try_readonly().map_err(value_error)?;
    let view = ro.as_array();
    let (sx, sy, layers) = view.dim();
    if sx != sy {
        return Err(value_error(format!(
            "mask: layers must be square, got shape ({sx}, {sy}, {layers})"
        )));
    }
    if layers <= h_add {
        return Err(value_error(format!(
            "mask: {layers} layers leave none below the {h_add} void layers (h_add)"
        )));
    }
    if view.outer_iter().any(|plane| {
        plane
            .outer_iter()
            .any(|col| col.iter().take(h_add).any(|&v| v))
    }) {
        return Err(value_error(format!(
            "mask: the first {h_add} layers (l < h_add, the void layers above the pivot) must be empty"
        )));
    }
    let height = layers - h_add;
    let layout = |v: &numpy::ndarray::ArrayView3<'_, bool>| -> Vec<bool> {
        let mut out = Vec::with_capacity(sx * sx * height);
        for d in 0..height {
            for y in 0..sx {
                for x in 0..sx {
                    out.push(v[[x, y, d + h_add]]);
                }
            }
        }
        out
    };
    let solid_cells = layout(&view);
    let counted_cells = match counted {
        Some(c) => {
            let c = bool_array(c, "counted")?;
            let cro = c.try_readonly().map_err(value_error)?;
            let cview = cro.as_array();
            if cview.dim() != view.dim() {
                return Err(value_error(format!(
                    "counted: shape {} differs from the mask's {}",
                    crate::convert::py_shape(cview.shape()),
                    crate::convert::py_shape(view.shape())
                )));
            }
            Some(layout(&cview))
        }
        None => None,
    };
    GripperMask::from_cells(sx, height, h_add, solid_cells, counted_cells)
        .map_err(|e| value_error(format!("mask: {e}")))
}

/// Scores every pivot of `grid` against `mask` (SPEC stage 7).
#[pyfunction]
#[pyo3(name = "match", signature = (grid, mask, h_add = 1, tsv = gtd_matcher::DEFAULT_TSV, counted = None))]
pub(crate) fn match_<'py>(
    py: Python<'py>,
    grid: &VoxelGrid,
    mask: &Bound<'py, PyAny>,
    h_add: usize,
    tsv: u32,
    counted: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mask = mask_from_arrays(mask, counted.filter(|c| !c.is_none()), h_add)?;
    let g = &grid.0;
    let scores = py
        .detach(|| gtd_matcher::match_grid(g, &mask, &MatchParams { tsv }))
        .map_err(|e| value_error(format!("matching: {e}")))?;
    let centres: Vec<DVec3> = scores.iter().map(|s| g.centre(s.index)).collect();
    let idx = |axis: usize| -> Vec<i32> {
        scores
            .iter()
            .map(|s| i32::try_from(s.index[axis]).unwrap_or(i32::MAX))
            .collect()
    };
    structured(
        py,
        scores.len(),
        vec![
            Col::new(py, "x", centres.iter().map(|p| p.x).collect()),
            Col::new(py, "y", centres.iter().map(|p| p.y).collect()),
            Col::new(py, "z", centres.iter().map(|p| p.z).collect()),
            Col::new(
                py,
                "graspability",
                scores.iter().map(|s| s.graspability).collect(),
            ),
            Col::new(py, "g_raw", scores.iter().map(|s| s.g_raw).collect()),
            Col::new(py, "ssv", scores.iter().map(|s| s.ssv).collect()),
            Col::new(py, "gsv", scores.iter().map(|s| s.gsv).collect()),
            Col::new(py, "i", idx(0)),
            Col::new(py, "j", idx(1)),
            Col::new(py, "k", idx(2)),
        ],
    )
}

/// Curvature class codes of `curvature(...)["class"]`.
pub(crate) const CLASS_PEAK: u8 = 0;
/// Estimated, not a convex peak.
pub(crate) const CLASS_NOT_PEAK: u8 = 1;
/// Too few neighbours or a degenerate neighbourhood.
pub(crate) const CLASS_UNCLASSIFIED: u8 = 2;

/// Normals, signed principal curvatures and convex-peak classes of an (N, 3) cloud (SPEC
/// stage 8); the cloud should be in a frame whose +z is the sky (the terrain frame).
#[pyfunction]
#[pyo3(signature = (points, radius = 0.09, min_neighbors = 12, k_min = 1.0))]
pub(crate) fn curvature<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    radius: f64,
    min_neighbors: usize,
    k_min: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let params = CurvatureParams {
        radius,
        min_neighbors,
        k_min,
    };
    let k = with_points(points, "points", |p| {
        py.detach(|| gtd_convex::compute_curvature(p, &params))
            .map_err(|e| value_error(format!("curvature: {e}")))
    })?;
    curvature_array(py, &k)
}

/// Per-point curvature as the structured array `curvature` returns.
pub(crate) fn curvature_array<'py>(
    py: Python<'py>,
    k: &[gtd_convex::PointCurvature],
) -> PyResult<Bound<'py, PyAny>> {
    let class = |c: SurfaceClass| match c {
        SurfaceClass::ConvexPeak => CLASS_PEAK,
        SurfaceClass::NotPeak => CLASS_NOT_PEAK,
        SurfaceClass::Unclassified => CLASS_UNCLASSIFIED,
    };
    structured(
        py,
        k.len(),
        vec![
            Col::new(py, "k1", k.iter().map(|c| c.k1).collect()),
            Col::new(py, "k2", k.iter().map(|c| c.k2).collect()),
            Col::new(py, "nx", k.iter().map(|c| c.normal.x).collect()),
            Col::new(py, "ny", k.iter().map(|c| c.normal.y).collect()),
            Col::new(py, "nz", k.iter().map(|c| c.normal.z).collect()),
            Col::new(py, "neighbors", k.iter().map(|c| c.neighbors).collect()),
            Col::new(py, "peak", k.iter().map(|c| c.is_peak()).collect()),
            Col::new(py, "class", k.iter().map(|c| class(c.class)).collect()),
        ],
    )
}
