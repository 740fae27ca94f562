//! `cosserat._core`: the Python bindings of `cosserat` (the package around them is in
//! `python/cosserat`).
//!
//! A thin layer: numpy arrays in and out and the core's errors as Python exceptions
//! (`convert`), the keywords every robot shares (`vocabulary`), one batch path (`batch`: chunks
//! on a rayon pool made per call with the GIL released, warm rows, a cold retry, failed rows as
//! data, the dict of arrays) and one result base (`result`), and each robot's own model, solver
//! and result classes (`rod`, `ctr`, `tdcr`). No physics lives here: every number comes from
//! the `cosserat` crate, and the TOML files are parsed by `cosserat-files`.
//!
//! Invariants: nothing panics on user input (shapes, values and options are checked into
//! `ValueError`s that name the parameter and value); a failed single solve raises
//! `ConvergenceError` (or `SolveError`) carrying the statistics; a failed row of a batch is
//! data (NaN, `converged` False, `reason`).

mod batch;
mod convert;
mod ctr;
mod result;
mod rod;
mod tdcr;
mod vocabulary;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// `cls(*args, **kwargs)`: the constructor `__reduce__` hands to pickle.
#[pyfunction]
fn _construct<'py>(
    cls: &Bound<'py, PyAny>,
    args: &Bound<'py, PyTuple>,
    kwargs: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyAny>> {
    cls.call(args, Some(kwargs))
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<result::PySolveResult>()?;
    m.add_class::<result::PyRobotResult>()?;
    m.add_class::<rod::PyRod>()?;
    m.add_class::<rod::PyScenario>()?;
    m.add_class::<rod::PyRodSolver>()?;
    m.add_class::<rod::PyRodResult>()?;
    m.add_class::<ctr::PyTube>()?;
    m.add_class::<ctr::PyCtrRobot>()?;
    m.add_class::<ctr::PyCtrSolver>()?;
    m.add_class::<ctr::PyCtrResult>()?;
    m.add_class::<tdcr::PyTdcrRobot>()?;
    m.add_class::<tdcr::PyTdcrSolver>()?;
    m.add_class::<tdcr::PyTdcrResult>()?;
    m.add_function(wrap_pyfunction!(rod::load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(rod::parse_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(rod::_rod_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(tdcr::_tdcr_robot_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(_construct, m)?)?;
    m.add("SolveError", py.get_type::<convert::SolveError>())?;
    m.add(
        "ConvergenceError",
        py.get_type::<convert::ConvergenceError>(),
    )?;
    Ok(())
}
