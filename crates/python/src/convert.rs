//! numpy ↔ Rust: point arrays in (zero-copy when the layout allows), structured arrays out.

use glam::DVec3;
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

/// A `ValueError` with `message`.
pub(crate) fn value_error(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

fn as_ndarray<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyUntypedArray>> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        return Ok(arr.clone());
    }
    to_float64(obj, name)
}

fn to_float64<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyUntypedArray>> {
    let np = obj.py().import("numpy")?;
    let converted = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{name}: not convertible to a float64 array ({e})")))?;
    converted
        .cast_into::<PyUntypedArray>()
        .map_err(|_| value_error(format!("{name}: not convertible to a float64 array")))
}

/// Calls `f` with the points of `obj`, an `(N, 3)` array-like of coordinates in metres.
///
/// A C-contiguous native float64 array is passed to `f` without a copy (its buffer is
/// reinterpreted as `[DVec3]`); float32, strided, other dtypes and sequences are converted.
pub(crate) fn with_points<R>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    f: impl FnOnce(&[DVec3]) -> PyResult<R>,
) -> PyResult<R> {
    let arr = as_ndarray(obj, name)?;
    let shape = arr.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(value_error(format!(
            "{name}: expected an array of shape (N, 3), got shape {}",
            py_shape(shape)
        )));
    }
    if let Ok(a) = arr.cast::<PyArray2<f64>>() {
        let ro = a
            .try_readonly()
            .map_err(|e| value_error(format!("{name}: {e}")))?;
        // `as_slice` also accepts Fortran order, whose buffer is not x y z per point.
        if a.is_c_contiguous() {
            if let Ok(flat) = ro.as_slice() {
                let points: &[DVec3] = bytemuck::try_cast_slice(flat)
                    .map_err(|e| value_error(format!("{name}: {e}")))?;
                return f(points);
            }
        }
        let points: Vec<DVec3> = ro
            .as_array()
            .rows()
            .into_iter()
            .map(|r| DVec3::new(r[0], r[1], r[2]))
            .collect();
        return f(&points);
    }
    if let Ok(a) = arr.cast::<PyArray2<f32>>() {
        let ro = a
            .try_readonly()
            .map_err(|e| value_error(format!("{name}: {e}")))?;
        let points: Vec<DVec3> = ro
            .as_array()
            .rows()
            .into_iter()
            .map(|r| DVec3::new(f64::from(r[0]), f64::from(r[1]), f64::from(r[2])))
            .collect();
        return f(&points);
    }
    let kind = arr.dtype().kind();
    if !matches!(kind, b'f' | b'i' | b'u') {
        return Err(value_error(format!(
            "{name}: expected a float array, got dtype {}",
            arr.dtype()
        )));
    }
    let converted = to_float64(arr.as_any(), name)?;
    with_points(converted.as_any(), name, f)
}

/// A shape as Python prints it: `(10, 2)`, `(9,)`.
pub(crate) fn py_shape(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A column of a structured array.
pub(crate) struct Col<'py> {
    name: &'static str,
    data: Bound<'py, PyAny>,
}

impl<'py> Col<'py> {
    pub(crate) fn new<T: numpy::Element>(py: Python<'py>, name: &'static str, v: Vec<T>) -> Self {
        Self {
            name,
            data: PyArray1::from_vec(py, v).into_any(),
        }
    }
}

/// A numpy structured array of `len` rows from equally long columns.
pub(crate) fn structured<'py>(
    py: Python<'py>,
    len: usize,
    columns: Vec<Col<'py>>,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let mut fields = Vec::with_capacity(columns.len());
    for c in &columns {
        fields.push((c.name, c.data.getattr("dtype")?));
    }
    let dtype = np.call_method1("dtype", (PyList::new(py, fields)?,))?;
    let out = np.call_method1("empty", (len, dtype))?;
    for c in columns {
        out.set_item(c.name, c.data)?;
    }
    Ok(out)
}

/// `(N, 3)` float64 array of points.
pub(crate) fn points_array<'py>(py: Python<'py>, points: &[DVec3]) -> PyResult<Bound<'py, PyAny>> {
    let flat: &[f64] = bytemuck::cast_slice(points);
    Ok(PyArray1::from_slice(py, flat)
        .reshape([points.len(), 3])?
        .into_any())
}

/// A length-3 float64 array.
pub(crate) fn vec3<'py>(py: Python<'py>, v: DVec3) -> Bound<'py, PyAny> {
    PyArray1::from_slice(py, &v.to_array()).into_any()
}
