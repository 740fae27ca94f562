//! `SolveResult`: what every robot's single solve returns (the base of `RodResult`,
//! `CtrResult` and `TdcrResult`, which add their own attributes).

use crate::batch::Table;
use crate::convert::{matrix_to_numpy, push_pose, py_bool, to_numpy, vector_to_numpy};
use cosserat::jacobian::Stability;
use nalgebra::{IsometryMatrix3, Matrix6};
use pyo3::prelude::*;
use pyo3::pyclass_init::PyClassInitializer;

/// The result of one solve, any robot.
#[pyclass(module = "cosserat", name = "SolveResult", subclass, frozen)]
pub struct PySolveResult {
    /// The tip frame `world_from_tip` as a 4 × 4 matrix.
    #[pyo3(get)]
    tip_pose: Py<PyAny>,
    /// Whether the residual tolerance was met.
    #[pyo3(get)]
    converged: bool,
    /// Why the iteration stopped.
    #[pyo3(get)]
    termination: String,
    /// Newton iterations, over every attempt and continuation step.
    #[pyo3(get)]
    iterations: usize,
    /// The residual norm reached.
    #[pyo3(get)]
    residual_norm: f64,
    /// The elastic-stability test (conjugate points along s): False means unstable (under a
    /// tip moment, which is not conservative: past a divergence); None where it did not run.
    #[pyo3(get)]
    stable: Option<bool>,
    /// `min_s det B_u(s) / det B_u(0)`, negative past a conjugate point (positive ⟺ stable);
    /// None where the test did not run.
    #[pyo3(get)]
    stability_margin: Option<f64>,
    /// The solved unknowns (the robot's layout: `CONVENTIONS.md`), the batch's `unknowns` row.
    #[pyo3(get)]
    unknowns: Py<PyAny>,
    /// The tip compliance `C^s` (6, 6), rows `[v; ω]`, columns `[f; l]`; None unless computed.
    #[pyo3(get)]
    compliance: Option<Py<PyAny>>,
    /// The solution at the arc lengths `at`: a dict of arrays (K first), among them `s` (K,) and
    /// `pose` (K, 4, 4); None without `at`.
    #[pyo3(get)]
    samples: Option<Py<PyAny>>,
}

/// The parts of a [`PySolveResult`], before they become Python objects.
pub struct Solved<'a> {
    /// `world_from_tip`.
    pub world_from_tip: &'a IsometryMatrix3<f64>,
    /// Whether the residual tolerance was met, and why the iteration stopped.
    pub termination: (bool, String),
    /// Newton iterations.
    pub iterations: usize,
    /// The residual norm reached.
    pub residual_norm: f64,
    /// The stability test, where it ran.
    pub stability: Option<&'a Stability>,
    /// The solved unknowns.
    pub unknowns: &'a [f64],
    /// The tip compliance, where computed.
    pub compliance: Option<&'a Matrix6<f64>>,
    /// The samples, where asked for (rows: the arc lengths).
    pub samples: Option<Table>,
}

impl Solved<'_> {
    /// The Python result: this base with the robot's `sub`class part.
    pub fn into_py<T: pyo3::PyClass<BaseType = PySolveResult>>(
        self,
        py: Python<'_>,
        sub: T,
    ) -> PyResult<Py<T>> {
        let mut pose = Vec::with_capacity(16);
        push_pose(&mut pose, self.world_from_tip);
        let base = PySolveResult {
            tip_pose: to_numpy(py, pose, &[4, 4])?,
            converged: self.termination.0,
            termination: self.termination.1,
            iterations: self.iterations,
            residual_norm: self.residual_norm,
            stable: self.stability.map(|s| s.stable),
            stability_margin: self.stability.map(|s| s.margin),
            unknowns: vector_to_numpy(py, self.unknowns)?,
            compliance: self
                .compliance
                .map(|c| matrix_to_numpy(py, c))
                .transpose()?,
            samples: match self.samples {
                Some(t) => Some(t.into_dict(py, false)?.into_any()),
                None => None,
            },
        };
        Py::new(py, PyClassInitializer::from(base).add_subclass(sub))
    }
}

#[pymethods]
impl PySolveResult {
    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let r = slf.get();
        Ok(format!(
            "{}(converged={}, iterations={}, residual_norm={:.3e}, stable={})",
            slf.get_type().name()?,
            py_bool(r.converged),
            r.iterations,
            r.residual_norm,
            r.stable.map_or("None", py_bool)
        ))
    }
}
