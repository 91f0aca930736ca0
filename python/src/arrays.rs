//! Values in and out: any input NumPy converts to float64, checked for
//! length with the argument's name; outputs as new `numpy.ndarray`s, and
//! results as Python objects ([`to_py`]).

use std::borrow::Cow;

use numpy::{
    AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A 1-D float64 view of a Python argument.
pub(crate) type Vector<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

/// The values of `arr`, which must have `expected` entries.
pub(crate) fn values<'a>(
    name: &str,
    arr: &'a Vector<'_>,
    expected: usize,
) -> PyResult<Cow<'a, [f64]>> {
    if arr.len() != expected {
        return Err(PyValueError::new_err(format!(
            "{name} has length {}, expected {expected}",
            arr.len()
        )));
    }
    Ok(match arr.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(arr.as_array().iter().copied().collect()),
    })
}

/// A new 1-D array.
pub(crate) fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new `rows × cols` array from a column-major slice (nalgebra's layout).
pub(crate) fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    column_major: &[f64],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = PyArray2::<f64>::zeros(py, [rows, cols], false);
    {
        let mut rw = a.readwrite();
        let out = rw.as_slice_mut()?;
        for c in 0..cols {
            for r in 0..rows {
                out[r * cols + c] = column_major[c * rows + r];
            }
        }
    }
    Ok(a)
}

/// A controller's or robot's command kind as Python sees it.
pub(crate) fn command_kind_name(kind: delayref::control::CommandKind) -> &'static str {
    match kind {
        delayref::control::CommandKind::Torque => "torque",
        delayref::control::CommandKind::JointPosition => "joint_position",
    }
}

/// A result as Python objects (dicts, lists, floats, None) equal to what
/// its file (`summary.json`, `stability --json`) holds, with no JSON text
/// in between: its serde form as a `serde_json::Value` tree, which makes
/// every sequence a list (serde writes a fixed array as a tuple) and a
/// non-finite float `None`, as the file does; `pythonize` then builds the
/// Python objects from that tree.
pub(crate) fn to_py<'py, T: serde::Serialize + ?Sized>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let tree = serde_json::to_value(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    pythonize::pythonize(py, &tree).map_err(PyErr::from)
}
