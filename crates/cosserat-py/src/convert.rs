//! numpy in and out, and the core's errors as Python exceptions.
//!
//! Inputs are converted with `numpy.asarray(x, dtype=float64)` and copied into a `Vec` (so the
//! solves can run with the GIL released); their shape and finiteness are checked here, with the
//! parameter's name and the offending value in the `ValueError`.

use cosserat::ctr::CtrError;
use cosserat::error::PathStop;
use cosserat::solver::collocation::ComplianceError;
use cosserat::tdcr::TdcrError;
use cosserat::{ModelError, SolveError as CoreSolveError};
use nalgebra::IsometryMatrix3;
use numpy::{Element, PyArray1, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

create_exception!(
    cosserat,
    SolveError,
    PyRuntimeError,
    "A solve failed. Attributes: termination (str), iterations (int), residual_norm (float), \
     last_iterate (numpy array or None)."
);
create_exception!(
    cosserat,
    ConvergenceError,
    SolveError,
    "The nonlinear solve did not meet its residual tolerance (a SolveError)."
);

/// A float64 array copied out of Python: row-major data and shape.
pub struct Array {
    /// The values in row-major (C) order.
    pub data: Vec<f64>,
    /// The shape.
    pub shape: Vec<usize>,
}

impl Array {
    /// Converts `obj` with `numpy.asarray(obj, dtype=float64)` and checks that every entry is
    /// finite; `name` is the parameter's name in the error messages.
    pub fn extract(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Self> {
        let np = obj.py().import("numpy")?;
        let converted = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
            PyValueError::new_err(format!("{name} must be an array of numbers: {e}"))
        })?;
        let array: PyReadonlyArrayDyn<'_, f64> = converted.extract().map_err(|e| {
            PyValueError::new_err(format!("{name} must be an array of float64: {e}"))
        })?;
        let view = array.as_array();
        let shape = view.shape().to_vec();
        let data: Vec<f64> = view.iter().copied().collect();
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{name}{} must be finite, got {}",
                index_text(i, &shape),
                data[i]
            )));
        }
        Ok(Self { data, shape })
    }

    /// A vector of exactly `len` entries.
    pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
        let a = Self::extract(obj, name)?;
        if a.shape != [len] {
            return Err(PyValueError::new_err(format!(
                "{name} must have shape ({len},), got {}",
                shape_text(&a.shape)
            )));
        }
        Ok(a.data)
    }

    /// A batch of rows of `width` entries: shape (B, width), or (width,) broadcast to B rows
    /// when `broadcast` is `Some(B)`. Returns the row-major (B × width) data.
    pub fn rows(
        obj: &Bound<'_, PyAny>,
        name: &str,
        width: usize,
        broadcast: Option<usize>,
    ) -> PyResult<Vec<f64>> {
        let a = Self::extract(obj, name)?;
        match (a.shape.as_slice(), broadcast) {
            ([b, w], Some(rows)) if *w == width && *b == rows => Ok(a.data),
            ([_, w], None) if *w == width => Ok(a.data),
            ([w], Some(rows)) if *w == width => Ok(a.data.repeat(rows)),
            _ => Err(PyValueError::new_err(format!(
                "{name} must have shape ({}, {width}){}, got {}",
                broadcast.map_or("B".to_string(), |b| b.to_string()),
                if broadcast.is_some() {
                    format!(" or ({width},)")
                } else {
                    String::new()
                },
                shape_text(&a.shape)
            ))),
        }
    }
}

/// `(2, 3)` for a shape.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", join(shape)),
    }
}

fn join(values: &[usize]) -> String {
    let text: Vec<String> = values.iter().map(|n| n.to_string()).collect();
    text.join(", ")
}

/// `[1, 2]`: the multi-index of flat (row-major) index `i` in `shape` (empty for a scalar).
fn index_text(mut i: usize, shape: &[usize]) -> String {
    if shape.is_empty() {
        return String::new();
    }
    let mut index = vec![0; shape.len()];
    for (k, n) in shape.iter().enumerate().rev() {
        index[k] = i % n.max(&1);
        i /= n.max(&1);
    }
    format!("[{}]", join(&index))
}

/// A numpy array (float64, bool or int64) of `shape` from row-major `data`.
pub fn to_numpy<T: Element>(py: Python<'_>, data: Vec<T>, shape: &[usize]) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any().unbind())
}

/// A numpy vector of `data`.
pub fn vector_to_numpy(py: Python<'_>, data: &[f64]) -> PyResult<Py<PyAny>> {
    to_numpy(py, data.to_vec(), &[data.len()])
}

/// The 4 × 4 homogeneous matrix `[[R, p], [0, 1]]` of a pose, row-major, appended to `out`.
pub fn push_pose(out: &mut Vec<f64>, pose: &IsometryMatrix3<f64>) {
    let r = pose.rotation.matrix();
    let p = pose.translation.vector;
    for i in 0..3 {
        out.extend_from_slice(&[r[(i, 0)], r[(i, 1)], r[(i, 2)], p[i]]);
    }
    out.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
}

/// A matrix's entries row by row, appended to `out`.
pub fn push_rows<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    out: &mut Vec<f64>,
    m: &nalgebra::Matrix<f64, R, C, S>,
) {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            out.push(m[(i, j)]);
        }
    }
}

/// A matrix as a numpy array of its shape.
pub fn matrix_to_numpy<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    py: Python<'_>,
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> PyResult<Py<PyAny>> {
    let mut v = Vec::with_capacity(m.len());
    push_rows(&mut v, m);
    to_numpy(py, v, &[m.nrows(), m.ncols()])
}

/// `value` if it is one of `allowed`, else a `ValueError`: `name must be 'a' or 'b', got "c"`.
pub fn one_of(name: &str, value: &str, allowed: &[&'static str]) -> PyResult<&'static str> {
    allowed
        .iter()
        .find(|&&a| a == value)
        .copied()
        .ok_or_else(|| {
            let quoted: Vec<String> = allowed.iter().map(|a| format!("'{a}'")).collect();
            let (last, rest) = quoted.split_last().expect("at least one allowed value");
            PyValueError::new_err(format!(
                "{name} must be {}{last}, got {value:?}",
                if rest.is_empty() {
                    String::new()
                } else {
                    format!("{} or ", rest.join(", "))
                }
            ))
        })
}

/// `(cosserat._core._construct, (cls, args, kwargs))`: a `__reduce__` value that calls
/// `cls(*args, **kwargs)` when unpickled.
pub fn construct<'py>(
    cls: Bound<'py, PyAny>,
    args: Bound<'py, PyTuple>,
    kwargs: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyTuple>> {
    let py = cls.py();
    let f = py.import("cosserat._core")?.getattr("_construct")?;
    PyTuple::new(py, [f, (cls, args, kwargs).into_pyobject(py)?.into_any()])
}

/// An error and its causes on one line: `scenario x.toml: radius must be …`.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// A `ValueError` with `e`'s message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A file error: `OSError` when the file cannot be read, `ValueError` when its contents are
/// invalid.
pub fn file_error(e: cosserat_files::FileError) -> PyErr {
    if e.is_read_error() {
        PyOSError::new_err(chain(&e))
    } else {
        PyValueError::new_err(chain(&e))
    }
}

/// An invalid model, option or query.
pub fn model_error(e: &ModelError) -> PyErr {
    value_error(e)
}

/// `err` with the attributes of a failed solve (`termination`, `iterations`, `residual_norm`,
/// `last_iterate`; None where not known).
fn with_statistics(
    py: Python<'_>,
    err: PyErr,
    termination: &str,
    iterations: Option<usize>,
    residual_norm: Option<f64>,
    last_iterate: Option<&[f64]>,
) -> PyErr {
    let set = || -> PyResult<()> {
        let v = err.value(py);
        v.setattr("termination", termination)?;
        v.setattr("iterations", iterations)?;
        v.setattr("residual_norm", residual_norm)?;
        let last = last_iterate.map(|x| vector_to_numpy(py, x)).transpose()?;
        v.setattr("last_iterate", last)
    };
    match set() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// A failed solve: `ConvergenceError` (with the statistics and the last iterate as attributes)
/// or `SolveError`; invalid input inside it is a `ValueError`.
pub fn solve_error(py: Python<'_>, e: &CoreSolveError) -> PyErr {
    match e {
        CoreSolveError::DidNotConverge {
            reason,
            iterations,
            residual_norm,
            last_iterate,
            ..
        } => with_statistics(
            py,
            ConvergenceError::new_err(e.to_string()),
            &reason.to_string(),
            Some(*iterations),
            Some(*residual_norm),
            Some(last_iterate),
        ),
        CoreSolveError::SingularShootingJacobian { .. }
        | CoreSolveError::IntegrationFailed { .. } => {
            let termination = match e {
                CoreSolveError::IntegrationFailed { .. } => "integration failed",
                _ => "singular shooting Jacobian",
            };
            let err = SolveError::new_err(e.to_string());
            with_statistics(py, err, termination, None, None, None)
        }
        CoreSolveError::Model(m) => model_error(m),
    }
}

/// A CTR error: invalid robots and configurations are `ValueError`s, failed solves as
/// [`solve_error`], a quasi-static path that found no equilibrium as [`path_error`].
pub fn ctr_error(py: Python<'_>, e: &CtrError) -> PyErr {
    match e {
        CtrError::Solve(s) => solve_error(py, s),
        CtrError::Model(m) => model_error(m),
        CtrError::PathFailed(stop) => path_error(py, e, stop),
        other => value_error(other),
    }
}

/// A TDCR error: invalid robots and actuations are `ValueError`s, failed solves as
/// [`solve_error`], a quasi-static path that found no equilibrium as [`path_error`].
pub fn tdcr_error(py: Python<'_>, e: &TdcrError) -> PyErr {
    match e {
        TdcrError::Solve(s) => solve_error(py, s),
        TdcrError::Model(m) => model_error(m),
        TdcrError::PathFailed(stop) => path_error(py, e, stop),
        other => value_error(other),
    }
}

/// A quasi-static path that found no equilibrium (any robot's): a `ConvergenceError` whose
/// `iterations` are the path steps taken and whose `last_iterate` is the last path point's.
fn path_error(py: Python<'_>, e: &dyn std::fmt::Display, stop: &PathStop) -> PyErr {
    with_statistics(
        py,
        ConvergenceError::new_err(e.to_string()),
        "quasi-static path",
        Some(stop.steps),
        Some(f64::NAN),
        Some(&stop.last_iterate),
    )
}

/// A failed implicit-function-theorem compliance.
pub fn compliance_error(e: &ComplianceError) -> PyErr {
    match e {
        ComplianceError::Model(m) => model_error(m),
        other => SolveError::new_err(other.to_string()),
    }
}

/// `True` / `False`, for `__repr__`s.
pub fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}
