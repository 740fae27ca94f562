//! `SolveResult`: what every robot's single solve returns (the base of `RodResult`,
//! `CtrResult` and `TdcrResult`, which add their own attributes), and `RobotResult`: what the
//! solvers of actuated robots add, the fields of the one core `RobotSolution` (the base of
//! `CtrResult` and `TdcrResult`, filled for both by [`Solved::robot_into_py`]).

use crate::batch::Table;
use crate::convert::{matrix_to_numpy, push_pose, py_bool, to_numpy, vector_to_numpy};
use cosserat::jacobian::{JacobianResult, Stability};
use cosserat::robot::RobotSolution;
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

/// The result of one solve of an actuated robot (CTR, TDCR): the fields of the core's
/// `RobotSolution` that every such robot fills.
#[pyclass(module = "cosserat", name = "RobotResult", extends = PySolveResult, subclass, frozen)]
pub struct PyRobotResult {
    /// The tip's arc length (m): the CTR's tube 1's `β₁ + L₁`, the TDCR's length `L`.
    #[pyo3(get)]
    tip_arc_length: f64,
    /// Where the solve's quasi-static path first snapped to another branch (CTR cold: path
    /// parameter, rotations in (0, 1], then the wrench in (1, 2]; CTR warm: the fraction of the
    /// move from the last solve; TDCR: λ of the path that gave the solution); None if it did
    /// not.
    #[pyo3(get)]
    snapped: Option<f64>,
    /// Whether the solve ran from the straight robot (it started cold, or a warm solve fell
    /// back to the cold path).
    #[pyo3(get)]
    cold: bool,
    /// Whether the quasi-Newton warm path gave up and the full solve ran instead.
    #[pyo3(get)]
    warm_fallback: bool,
    /// Steps of the quasi-static paths the solve followed (0 for a warm solve that needed none).
    #[pyo3(get)]
    continuation_steps: usize,
}

impl<'a> Solved<'a> {
    /// The parts of any robot's `solution` (with its tip compliance where `sensitivities` were
    /// computed) and `samples`.
    pub fn robot(
        solution: &'a RobotSolution,
        sensitivities: Option<&'a JacobianResult>,
        samples: Option<Table>,
    ) -> Self {
        Self {
            world_from_tip: &solution.world_from_tip,
            termination: (
                solution.report.termination.converged(),
                solution.report.termination.to_string(),
            ),
            iterations: solution.iterations,
            residual_norm: solution.report.residual_norm,
            stability: solution.stability.as_ref(),
            unknowns: &solution.unknowns,
            compliance: sensitivities.map(|x| &x.tip.compliance),
            samples,
        }
    }

    /// The Python result of a robot's `solution` (its parts: [`Self::robot`]): the
    /// `SolveResult` base, the `RobotResult` part and the robot's `sub`class part.
    pub fn robot_into_py<T: pyo3::PyClass<BaseType = PyRobotResult>>(
        py: Python<'_>,
        solution: &'a RobotSolution,
        sensitivities: Option<&'a JacobianResult>,
        samples: Option<Table>,
        sub: T,
    ) -> PyResult<Py<T>> {
        let robot = PyRobotResult {
            tip_arc_length: solution.tip_arc_length,
            snapped: solution.snapped,
            cold: solution.cold,
            warm_fallback: solution.warm_fallback,
            continuation_steps: solution.continuation_steps,
        };
        let base = Self::robot(solution, sensitivities, samples).base(py)?;
        let init = PyClassInitializer::from(base)
            .add_subclass(robot)
            .add_subclass(sub);
        Py::new(py, init)
    }

    /// The Python result: this base with the robot's `sub`class part.
    pub fn into_py<T: pyo3::PyClass<BaseType = PySolveResult>>(
        self,
        py: Python<'_>,
        sub: T,
    ) -> PyResult<Py<T>> {
        let base = self.base(py)?;
        Py::new(py, PyClassInitializer::from(base).add_subclass(sub))
    }

    /// The `SolveResult` part.
    fn base(self, py: Python<'_>) -> PyResult<PySolveResult> {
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
        Ok(base)
    }
}

/// The tip's `jacobian` and `position_jacobian` of `sensitivities` as numpy arrays (the CTR's
/// and TDCR's results' own attributes); None where none were computed.
#[allow(clippy::type_complexity)]
pub fn tip_jacobians(
    py: Python<'_>,
    sensitivities: Option<&JacobianResult>,
) -> PyResult<(Option<Py<PyAny>>, Option<Py<PyAny>>)> {
    let Some(x) = sensitivities else {
        return Ok((None, None));
    };
    let j = matrix_to_numpy(py, &x.tip.jacobian)?;
    Ok((
        Some(j),
        Some(matrix_to_numpy(py, &x.tip.position_jacobian)?),
    ))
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
