//! numpy arrays in and out without copies where the data already has the right layout.
//!
//! Inputs: a C-contiguous float64 `ndarray` is borrowed as it is (read-only, no copy);
//! anything else array-like (lists, float32, strided views) goes through
//! `numpy.ascontiguousarray(x, dtype=float64)` once. Outputs: a Rust `Vec` is handed to
//! numpy as the array's buffer (moved, not copied) and reshaped in place.

use numpy::{
    Element, PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyAny;

use crate::errors::value_error;

/// A float64 numpy array handed to Python.
pub type F64Array<'py> = Bound<'py, PyArrayDyn<f64>>;

/// `obj` as a read-only C-contiguous float64 array with `ndim` dimensions; the error names
/// the argument `name`.
pub fn f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    ndim: usize,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let arr = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) if a.is_c_contiguous() => a.clone(),
        _ => {
            let np = obj.py().import("numpy")?;
            let converted = np
                .call_method1("ascontiguousarray", (obj, "float64"))
                .map_err(|e| value_error(format!("{name}: not an array of numbers ({e})")))?;
            converted
                .cast_into::<PyArrayDyn<f64>>()
                .map_err(|e| value_error(format!("{name}: {e}")))?
        }
    };
    if arr.ndim() != ndim {
        return Err(value_error(format!(
            "{name}: expected a {ndim}-D array, got shape {:?}",
            arr.shape()
        )));
    }
    arr.try_readonly()
        .map_err(|e| value_error(format!("{name}: {e}")))
}

/// The data of a borrowed C-contiguous array (cannot fail after [`f64_array`]).
pub fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(value_error)
}

/// Below this many bytes an output is copied into a numpy-owned buffer: cheaper than the
/// extra Python object that lets numpy own a Rust `Vec`.
const MOVE_BYTES: usize = 4096;

/// A `Vec` as a numpy array of `shape` (row-major); large data is moved, not copied.
pub fn to_numpy<'py, T: Element + Copy>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let flat = if std::mem::size_of_val(data.as_slice()) < MOVE_BYTES {
        PyArray1::from_slice(py, &data)
    } else {
        PyArray1::from_vec(py, data)
    };
    flat.reshape(shape.to_vec())
}
