//! numpy in and out, and the core's errors as Python exceptions.
//!
//! Inputs are converted with `numpy.asarray(x, dtype=float64)` and copied into a `Vec` (so the
//! solves can run with the GIL released); their shape and finiteness are checked here, with the
//! parameter's name and the offending value in the `ValueError`.

use cosserat::ctr::CtrError;
use cosserat::solver::collocation::ComplianceError;
use cosserat::{ModelError, SolveError as CoreSolveError};
use nalgebra::IsometryMatrix3;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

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
        let py = obj.py();
        let np = py.import("numpy")?;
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
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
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
    format!(
        "[{}]",
        index
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// A numpy array of `shape` from row-major `data`.
pub fn to_numpy<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any().unbind())
}

/// A numpy bool array of `shape`.
pub fn bools_to_numpy<'py>(
    py: Python<'py>,
    data: Vec<bool>,
    shape: &[usize],
) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any().unbind())
}

/// A numpy int64 array of `shape`.
pub fn ints_to_numpy<'py>(py: Python<'py>, data: Vec<i64>, shape: &[usize]) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any().unbind())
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
    PyValueError::new_err(e.to_string())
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
        } => {
            let err = ConvergenceError::new_err(e.to_string());
            let set = || -> PyResult<()> {
                let v = err.value(py);
                v.setattr("termination", reason.to_string())?;
                v.setattr("iterations", *iterations)?;
                v.setattr("residual_norm", *residual_norm)?;
                v.setattr(
                    "last_iterate",
                    to_numpy(py, last_iterate.clone(), &[last_iterate.len()])?,
                )?;
                Ok(())
            };
            match set() {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        CoreSolveError::SingularShootingJacobian { .. }
        | CoreSolveError::IntegrationFailed { .. } => {
            let err = SolveError::new_err(e.to_string());
            let v = err.value(py);
            let set = || -> PyResult<()> {
                let termination = match e {
                    CoreSolveError::IntegrationFailed { .. } => "integration failed",
                    _ => "singular shooting Jacobian",
                };
                v.setattr("termination", termination)?;
                v.setattr("iterations", py.None())?;
                v.setattr("residual_norm", py.None())?;
                v.setattr("last_iterate", py.None())?;
                Ok(())
            };
            match set() {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        CoreSolveError::Model(m) => model_error(m),
    }
}

/// A CTR error: invalid robots and configurations are `ValueError`s, failed solves as
/// [`solve_error`].
pub fn ctr_error(py: Python<'_>, e: &CtrError) -> PyErr {
    match e {
        CtrError::Solve(s) => solve_error(py, s),
        CtrError::Model(m) => model_error(m),
        CtrError::PathFailed(stop) => {
            let err = ConvergenceError::new_err(e.to_string());
            let set = || -> PyResult<()> {
                let v = err.value(py);
                v.setattr("termination", "quasi-static path")?;
                v.setattr("iterations", stop.steps)?;
                v.setattr("residual_norm", f64::NAN)?;
                v.setattr(
                    "last_iterate",
                    to_numpy(py, stop.last_iterate.clone(), &[stop.last_iterate.len()])?,
                )?;
                Ok(())
            };
            match set() {
                Ok(()) => err,
                Err(e) => e,
            }
        }
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A failed implicit-function-theorem compliance.
pub fn compliance_error(e: &ComplianceError) -> PyErr {
    match e {
        ComplianceError::Model(m) => model_error(m),
        other => SolveError::new_err(other.to_string()),
    }
}

/// `threads=None` → all cores; otherwise at least 1.
pub fn thread_count(threads: Option<usize>) -> PyResult<usize> {
    match threads {
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        Some(0) => Err(PyValueError::new_err(
            "threads must be at least 1 (or None for all cores), got 0",
        )),
        Some(t) => Ok(t),
    }
}

/// Runs `f` on `threads` contiguous chunks of `rows` rows (fewer when there are fewer rows) in a
/// rayon pool made for this call, results in chunk order; one thread runs inline.
pub fn run_chunks<T, F>(rows: usize, threads: usize, f: F) -> PyResult<Vec<T>>
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> T + Sync,
{
    use rayon::prelude::*;
    let k = threads.min(rows).max(1);
    if k == 1 {
        return Ok(vec![f(0..rows)]);
    }
    let ranges: Vec<_> = (0..k)
        .map(|i| (i * rows / k)..((i + 1) * rows / k))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(k)
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start {k} threads: {e}")))?;
    Ok(pool.install(|| ranges.into_par_iter().map(&f).collect()))
}

/// `True` / `False`, for `__repr__`s.
pub fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}
