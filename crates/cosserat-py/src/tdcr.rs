//! Tendon-driven robots: the robot (`TdcrRobot`, from a TOML file or the bundled benchmark),
//! the solver (`TdcrSolver`: tensions or tendon displacements, J with columns the tendons, C,
//! the stability test) and its results.

use crate::batch::{RobotBatch, RobotSolver, Table};
use crate::convert::{
    Array, file_error, model_error, tdcr_error, to_numpy, value_error, vector_to_numpy,
};
use crate::result::{PyRobotResult, Solved, tip_jacobians};
use crate::vocabulary::{Shooting, arc_lengths, jacobian_method, load, within};
use cosserat::Wrench;
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{RodKind, TdcrError, TdcrModel, TdcrOptions, TdcrSolver, TendonRobot};
use cosserat_files::TdcrScenario;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::path::PathBuf;

/// The benchmark robot's file (Rao et al. 2021), bundled.
const BENCHMARK: &str = include_str!("../../../scenarios/tdcr-two-segment.toml");

/// A tendon-driven continuum robot (segments, disks, tendons with their routing), validated at
/// construction and immutable; parsed from the TOML robot format of `cosserat tdcr`.
#[pyclass(module = "cosserat", name = "TdcrRobot", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyTdcrRobot {
    /// The robot's name.
    #[pyo3(get)]
    name: String,
    robot: TendonRobot,
    kind: RodKind,
    /// The TOML text it was parsed from (for pickling).
    text: String,
}

#[pymethods]
impl PyTdcrRobot {
    /// The benchmark robot of Rao, Peyron, Lilge & Burgner-Kahrs (2021): two segments of
    /// 0.2 m, three tendons each (`scenarios/tdcr-two-segment.toml`).
    #[staticmethod]
    fn benchmark() -> PyResult<Self> {
        Self::parse_toml(BENCHMARK, "tdcr-two-segment")
    }

    /// Reads a robot file (TOML).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!(
                "cannot read robot {}: {e}",
                path.display()
            ))
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Self::parse_toml(&text, &stem)
    }

    /// Parses robot TOML text; `name` names it when the text does not.
    #[staticmethod]
    #[pyo3(signature = (text, name="tdcr"))]
    fn parse_toml(text: &str, name: &str) -> PyResult<Self> {
        let s = TdcrScenario::parse(text, name).map_err(file_error)?;
        Ok(Self {
            name: s.name,
            robot: s.robot,
            kind: s.kind,
            text: text.to_string(),
        })
    }

    /// Number of tendons m (the actuation's length).
    #[getter]
    fn tendon_count(&self) -> usize {
        self.robot.tendon_count()
    }

    /// Backbone length (m).
    #[getter]
    fn length(&self) -> f64 {
        self.robot.length()
    }

    /// `"cosserat"` or `"kirchhoff"`.
    #[getter]
    fn model(&self) -> &'static str {
        match self.kind {
            RodKind::Cosserat => "cosserat",
            RodKind::Kirchhoff => "kirchhoff",
        }
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("cosserat._core")?
            .getattr("_tdcr_robot_from_toml")?;
        PyTuple::new(
            py,
            [
                f,
                (self.text.clone(), self.name.clone())
                    .into_pyobject(py)?
                    .into_any(),
            ],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "TdcrRobot(name={:?}, tendons={}, model={:?})",
            self.name,
            self.robot.tendon_count(),
            self.model()
        )
    }
}

/// Rebuilds a `TdcrRobot` from its TOML text (the unpickler's constructor).
#[pyfunction]
pub fn _tdcr_robot_from_toml(text: &str, name: &str) -> PyResult<PyTdcrRobot> {
    PyTdcrRobot::parse_toml(text, name)
}

/// A solver of a tendon-driven robot: shooting with warm starts and tension/load continuation,
/// J (columns the tendons), C and `∂p/∂τ` by derivative propagation or finite differences, and
/// the stability test. Holds its options and the last solution (the next solve's start).
#[pyclass(module = "cosserat", name = "TdcrSolver")]
pub struct PyTdcrSolver {
    robot: PyTdcrRobot,
    settings: Shooting,
    options: TdcrOptions,
    /// The last single solve's unknowns, tensions and load (None: cold).
    last: Option<(Vec<f64>, Vec<f64>, Wrench)>,
}

#[pymethods]
impl PyTdcrSolver {
    #[new]
    #[pyo3(signature = (robot, *, integrator="rk45", step=None, tolerance=None,
        residual_tolerance=None, max_iterations=30, stability_check=true))]
    fn new(
        robot: PyTdcrRobot,
        integrator: &str,
        step: Option<f64>,
        tolerance: Option<f64>,
        residual_tolerance: Option<f64>,
        max_iterations: usize,
        stability_check: bool,
    ) -> PyResult<Self> {
        // The library's defaults (the CLI's too), not a copy of them.
        let defaults = TdcrOptions::default();
        let settings = Shooting::new(
            integrator,
            step,
            tolerance,
            residual_tolerance.unwrap_or(defaults.newton.residual_tolerance),
            max_iterations,
            stability_check,
            (TdcrOptions::DEFAULT_STEP, 1e-10),
        )?;
        let options: TdcrOptions = settings.options();
        options.integrator.validate().map_err(|e| model_error(&e))?;
        Ok(Self {
            robot,
            settings,
            options,
            last: None,
        })
    }

    /// The robot.
    #[getter]
    fn robot(&self) -> PyTdcrRobot {
        self.robot.clone()
    }

    /// Forgets the last solution: the next solve is cold (from the straight robot).
    fn reset(&mut self) {
        self.last = None;
    }

    /// Solves for `tensions` (m,) — or, instead, tendon `displacements` (m,; m pulled in at the
    /// base, with slack) — under the world-frame tip `force` and `moment` (or `wrench`), from the
    /// last solution (`warm`) or the straight robot, with J, C and `∂p/∂τ` by `jacobian` and the
    /// robot at the arc lengths `at`. Raises `ConvergenceError` if the solve fails, `ValueError`
    /// for invalid input.
    #[pyo3(
        signature = (tensions=None, *, displacements=None, force=None, moment=None, wrench=None,
            jacobian=Some("dp"), at=None, warm=true),
        text_signature = "(self, tensions=None, *, displacements=None, force=None, moment=None, wrench=None, jacobian='dp', at=None, warm=True)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        tensions: Option<&Bound<'_, PyAny>>,
        displacements: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        at: Option<&Bound<'_, PyAny>>,
        warm: bool,
    ) -> PyResult<Py<PyTdcrResult>> {
        let (robot, kind) = (&self.robot.robot, self.robot.kind);
        let m = robot.tendon_count();
        let (actuation, displaced) = match (tensions, displacements) {
            (Some(t), None) => {
                let t = Array::vector(t, "tensions", m)?;
                robot.check_tensions(&t).map_err(value_error)?;
                (t, false)
            }
            (None, Some(d)) => (Array::vector(d, "displacements", m)?, true),
            _ => {
                return Err(PyValueError::new_err(
                    "give tensions or displacements (exactly one)",
                ));
            }
        };
        let w = load(force, moment, wrench)?;
        let method = jacobian_method(jacobian)?;
        let at = arc_lengths(at, |s| within(s, robot.length(), ""))?;
        let mut options = self.options.clone();
        if method.is_some() {
            options.arc_lengths = at.clone();
        }
        let last = self.last.take().filter(|_| warm);
        let outcome = py.detach(|| -> Result<_, TdcrError> {
            let model = TdcrModel::new(robot.clone(), kind);
            let mut solver = TdcrSolver::new(&model, options)?;
            if let Some((u, t, lw)) = &last {
                solver.set_unknowns(u, t, lw)?;
            }
            let (tensions, slack) = if displaced {
                let r = solver.solve_displacements(&actuation, &w)?;
                (r.tensions, Some(r.slack))
            } else {
                (actuation.clone(), None)
            };
            let mut out = TdcrJacobians::empty();
            let computed = solver.solve_robot(method, &tensions, &w, &mut out)?;
            let shape = solver.shape(&tensions, &w, &at)?;
            Ok((tensions, slack, out, computed, shape))
        });
        let (tensions, slack, out, computed, shape) = outcome.map_err(|e| tdcr_error(py, &e))?;
        let (s, sens) = (&out.solution, computed.then_some(&out.sensitivities));
        self.last = Some((s.unknowns.clone(), tensions.clone(), w));
        let samples = (!shape.samples.is_empty()).then(|| {
            let mut t = Table::default()
                .f64("s", &[])
                .f64("pose", &[4, 4])
                .f64("curvature", &[3])
                .f64("strain", &[3])
                .f64("tendon_points", &[m, 3]);
            for x in &shape.samples {
                t.put("s", &[x.s]);
                t.put_pose("pose", &x.world_from_body);
                t.put("curvature", x.curvature.as_slice());
                t.put("strain", x.strain.as_slice());
                for p in &x.tendon_points {
                    t.put("tendon_points", &p.map_or([f64::NAN; 3], |p| p.into()));
                }
                t.end_row(String::new());
            }
            t
        });
        let mut disks = Vec::with_capacity(3 * shape.disks.len());
        for d in &shape.disks {
            disks.extend_from_slice(d.world_from_body.translation.vector.as_slice());
        }
        let (jacobian, position_jacobian) = tip_jacobians(py, sens)?;
        let sub = PyTdcrResult {
            tensions: vector_to_numpy(py, &tensions)?,
            slack: slack.map(|s| to_numpy(py, s, &[m])).transpose()?,
            jacobian,
            position_jacobian,
            tendon_lengths: vector_to_numpy(py, &shape.tendon_lengths)?,
            disks: to_numpy(py, disks, &[shape.disks.len(), 3])?,
        };
        Solved::robot_into_py(py, s, sens, samples, sub)
    }

    /// Solves a batch of tensions (B, m) under `force` and `moment` ((B, 3) or (3,)) or
    /// `wrench` ((B, 6) or (6,)), with J and C by `jacobian`, each row from the previous one's
    /// solution (`warm`) or from the straight robot, as `cosserat tdcr batch` does; a row that
    /// fails warm is retried once cold. `threads` (None: all cores) contiguous chunks run in
    /// parallel, each starting cold. A row that still fails is data (NaN, `converged` False,
    /// its `reason`) and the next row starts cold. Returns a dict of numpy arrays, batch axis
    /// first.
    #[pyo3(
        signature = (tensions, force=None, moment=None, *, wrench=None, jacobian=Some("dp"),
            warm=true, threads=None),
        text_signature = "(self, tensions, force=None, moment=None, *, wrench=None, jacobian='dp', warm=True, threads=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn solve_many(
        &self,
        py: Python<'_>,
        tensions: &Bound<'_, PyAny>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        warm: bool,
        threads: Option<usize>,
    ) -> PyResult<Py<pyo3::types::PyDict>> {
        let (robot, kind, options) = (&self.robot.robot, self.robot.kind, &self.options);
        let m = robot.tendon_count();
        let length = robot.length();
        let row = |t: &[f64]| robot.check_tensions(t).map(|()| length);
        let loads = [force, moment, wrench];
        let batch = RobotBatch::read("tensions", tensions, m, row, loads, jacobian, warm)?;
        let chunk = |range, out: &mut Table| -> Result<(), TdcrError> {
            let model = TdcrModel::new(robot.clone(), kind);
            batch.solve_chunk(TdcrSolver::new(&model, options.clone())?, range, out);
            Ok(())
        };
        batch.run(py, 6, threads, chunk, tdcr_error)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.settings
            .reduce(py.get_type::<Self>(), self.robot.clone())
    }

    fn __repr__(&self) -> String {
        self.settings.repr("TdcrSolver", &self.robot.name)
    }
}

/// The result of one TDCR solve (a `RobotResult`, so a `SolveResult`; `unknowns` (6,):
/// (v(0), u(0)) Cosserat, (n(0) body frame, u(0)) Kirchhoff).
#[pyclass(module = "cosserat", name = "TdcrResult", extends = PyRobotResult, frozen)]
pub struct PyTdcrResult {
    /// The tensions (m,; N): the given ones, or those displacement control found.
    #[pyo3(get)]
    tensions: Py<PyAny>,
    /// Displacement control: which tendons went slack (τ = 0); None for tensions.
    #[pyo3(get)]
    slack: Option<Py<PyAny>>,
    /// `J^s` (6, m), rows `[v; ω]`, columns the tendons (per N); None without `jacobian`.
    #[pyo3(get)]
    jacobian: Option<Py<PyAny>>,
    /// `∂p/∂τ` (3, m).
    #[pyo3(get)]
    position_jacobian: Option<Py<PyAny>>,
    /// Each tendon's length from the base to its end (m,; m).
    #[pyo3(get)]
    tendon_lengths: Py<PyAny>,
    /// The disks' positions (D, 3), world frame (m).
    #[pyo3(get)]
    disks: Py<PyAny>,
}
