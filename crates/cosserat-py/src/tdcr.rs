//! Tendon-driven robots: the robot (`TdcrRobot`, from a TOML file or the bundled benchmark),
//! the solver (`TdcrSolver`: tensions or tendon displacements, J with columns the tendons, C,
//! the stability test) and its results.

use crate::convert::{
    Array, bools_to_numpy, chain, file_error, ints_to_numpy, model_error, push_pose, push_rows,
    py_bool, run_chunks, solve_error, thread_count, to_numpy,
};
use crate::ctr::{construct, integrator_of, integrator_settings, jacobian_method};
use cosserat::Wrench;
use cosserat::jacobian::Stability;
use cosserat::solver::NewtonOptions;
use cosserat::tdcr::{
    RodKind, TdcrError, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot,
};
use cosserat_files::TdcrScenario;
use nalgebra::Vector3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// The benchmark robot's file (Rao et al. 2021), bundled.
const BENCHMARK: &str = include_str!("../../../scenarios/tdcr-two-segment.toml");

/// A TDCR error: invalid robots and actuations are `ValueError`s, failed solves
/// `ConvergenceError` / `SolveError`.
fn tdcr_error(py: Python<'_>, e: &TdcrError) -> PyErr {
    match e {
        TdcrError::Solve(s) => solve_error(py, s),
        TdcrError::Model(m) => model_error(m),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// 1.0 stable, 0.0 unstable, NaN where the test did not run (as the CTR's).
fn verdict(st: Option<&Stability>) -> f64 {
    match st.map(|s| s.stable) {
        Some(true) => 1.0,
        Some(false) => 0.0,
        None => f64::NAN,
    }
}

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

/// The validated solver settings.
#[derive(Clone, Debug)]
struct Settings {
    integrator: &'static str,
    step: Option<f64>,
    tolerance: Option<f64>,
    residual_tolerance: f64,
    max_iterations: usize,
    stability_check: bool,
}

impl Settings {
    fn options(&self) -> TdcrOptions {
        let integrator = integrator_of(self.integrator, self.step, self.tolerance);
        let defaults = TdcrOptions::default();
        TdcrOptions {
            integrator,
            newton: NewtonOptions {
                residual_tolerance: self.residual_tolerance,
                max_iterations: self.max_iterations,
                ..defaults.newton
            },
            stability_check: self.stability_check,
            ..defaults
        }
    }
}

/// The load from optional `force` (3,) and `moment` (3,).
fn load(force: Option<&Bound<'_, PyAny>>, moment: Option<&Bound<'_, PyAny>>) -> PyResult<Wrench> {
    let v = |o: Option<&Bound<'_, PyAny>>, name| -> PyResult<Vector3<f64>> {
        Ok(match o {
            Some(o) => Vector3::from_column_slice(&Array::vector(o, name, 3)?),
            None => Vector3::zeros(),
        })
    };
    Ok(Wrench::new(v(force, "force")?, v(moment, "moment")?))
}

/// A solver of a tendon-driven robot: shooting with warm starts and tension/load continuation,
/// J (columns the tendons), C and `∂p/∂τ` by derivative propagation or finite differences, and
/// the stability test. Holds its options and the last solution (the next solve's start).
#[pyclass(module = "cosserat", name = "TdcrSolver")]
pub struct PyTdcrSolver {
    robot: PyTdcrRobot,
    settings: Settings,
    options: TdcrOptions,
    /// The last single solve's unknowns, tensions and load (None: cold).
    last: Option<(Vec<f64>, Vec<f64>, Wrench)>,
}

#[pymethods]
impl PyTdcrSolver {
    #[new]
    #[pyo3(signature = (robot, *, integrator="rk45", step=None, tolerance=None,
        residual_tolerance=1e-10, max_iterations=30, stability_check=true))]
    fn new(
        robot: PyTdcrRobot,
        integrator: &str,
        step: Option<f64>,
        tolerance: Option<f64>,
        residual_tolerance: f64,
        max_iterations: usize,
        stability_check: bool,
    ) -> PyResult<Self> {
        let (integrator, step, tolerance) = integrator_settings(
            integrator,
            step,
            tolerance,
            residual_tolerance,
            (0.02, 1e-10),
        )?;
        let err = |m: String| Err(PyValueError::new_err(m));
        if max_iterations == 0 {
            return err("max_iterations must be at least 1, got 0".into());
        }
        let settings = Settings {
            integrator,
            step,
            tolerance,
            residual_tolerance,
            max_iterations,
            stability_check,
        };
        let options = settings.options();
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
    /// base, with slack) — under the world-frame tip `force` and `moment`, warm-started from the
    /// last solution, with J, C and `∂p/∂τ` by `jacobian` and the robot at the arc lengths `at`.
    /// Raises `ConvergenceError` if the solve fails, `ValueError` for invalid input.
    #[pyo3(
        signature = (tensions=None, *, displacements=None, force=None, moment=None,
            jacobian=Some("dp"), at=None),
        text_signature = "(self, tensions=None, *, displacements=None, force=None, moment=None, jacobian='dp', at=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        tensions: Option<&Bound<'_, PyAny>>,
        displacements: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTdcrResult> {
        let m = self.robot.robot.tendon_count();
        let actuation = match (tensions, displacements) {
            (Some(t), None) => {
                let t = Array::vector(t, "tensions", m)?;
                self.robot
                    .robot
                    .check_tensions(&t)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                (t, false)
            }
            (None, Some(d)) => (Array::vector(d, "displacements", m)?, true),
            _ => {
                return Err(PyValueError::new_err(
                    "give tensions or displacements (exactly one)",
                ));
            }
        };
        let w = load(force, moment)?;
        w.validate().map_err(|e| model_error(&e))?;
        let method = jacobian_method(jacobian)?;
        let at = match at {
            Some(a) => {
                let a = Array::extract(a, "at")?;
                let l = self.robot.robot.length();
                if a.shape.len() != 1 {
                    return Err(PyValueError::new_err(
                        "at must be a 1-D array of arc lengths",
                    ));
                }
                if let Some(s) = a.data.iter().find(|&&s| !(0.0..=l).contains(&s)) {
                    return Err(PyValueError::new_err(format!(
                        "at: arc length s = {s} m is outside [0, {l}] m"
                    )));
                }
                a.data
            }
            None => Vec::new(),
        };
        let mut options = self.options.clone();
        if method.is_some() {
            options.arc_lengths = at.clone();
        }
        let (robot, kind) = (&self.robot.robot, self.robot.kind);
        let last = self.last.clone();
        let outcome = py.detach(|| -> Result<_, TdcrError> {
            let model = TdcrModel::new(robot.clone(), kind);
            let mut solver = TdcrSolver::new(&model, options)?;
            if let Some((u, t, lw)) = &last {
                solver.set_unknowns(u, t, lw)?;
            }
            let (tensions, slack) = if actuation.1 {
                let r = solver.solve_displacements(&actuation.0, &w)?;
                (r.tensions, Some(r.slack))
            } else {
                (actuation.0.clone(), None)
            };
            let (solution, sens) = match method {
                Some(me) => {
                    let r = solver.compute(me, &tensions, &w)?;
                    (r.solution, Some(r.sensitivities))
                }
                None => (solver.solve(&tensions, &w)?, None),
            };
            let shape = solver.shape(&tensions, &w, &at)?;
            Ok((tensions, slack, solution, sens, shape))
        });
        let (tensions, slack, solution, sens, shape) = match outcome {
            Ok(x) => x,
            Err(e) => {
                self.last = None;
                return Err(tdcr_error(py, &e));
            }
        };
        self.last = Some((solution.unknowns.clone(), tensions.clone(), w));
        let mut pose = Vec::with_capacity(16);
        push_pose(&mut pose, &solution.world_from_tip);
        let (jac, comp, pjac) = match &sens {
            Some(s) => {
                let (mut j, mut c, mut p) = (Vec::new(), Vec::new(), Vec::new());
                push_rows(&mut j, &s.tip.jacobian);
                push_rows(&mut c, &s.tip.compliance);
                push_rows(&mut p, &s.tip.position_jacobian);
                (
                    Some(to_numpy(py, j, &[6, m])?),
                    Some(to_numpy(py, c, &[6, 6])?),
                    Some(to_numpy(py, p, &[3, m])?),
                )
            }
            None => (None, None, None),
        };
        let disks: Vec<f64> = shape
            .disks
            .iter()
            .flat_map(|d| {
                d.world_from_body
                    .translation
                    .vector
                    .iter()
                    .copied()
                    .collect::<Vec<_>>()
            })
            .collect();
        let nd = shape.disks.len();
        let samples = if shape.samples.is_empty() {
            None
        } else {
            let k = shape.samples.len();
            let (mut s, mut p, mut u, mut v, mut t) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for x in &shape.samples {
                s.push(x.s);
                push_pose(&mut p, &x.world_from_body);
                u.extend_from_slice(x.curvature.as_slice());
                v.extend_from_slice(x.strain.as_slice());
                for tp in &x.tendon_points {
                    match tp {
                        Some(q) => t.extend_from_slice(q.as_slice()),
                        None => t.extend_from_slice(&[f64::NAN; 3]),
                    }
                }
            }
            let d = PyDict::new(py);
            d.set_item("s", to_numpy(py, s, &[k])?)?;
            d.set_item("pose", to_numpy(py, p, &[k, 4, 4])?)?;
            d.set_item("curvature", to_numpy(py, u, &[k, 3])?)?;
            d.set_item("strain", to_numpy(py, v, &[k, 3])?)?;
            d.set_item("tendon_points", to_numpy(py, t, &[k, m, 3])?)?;
            Some(d.into_any().unbind())
        };
        Ok(PyTdcrResult {
            tip_pose: to_numpy(py, pose, &[4, 4])?,
            tensions: to_numpy(py, tensions, &[m])?,
            slack: slack.map(|s| bools_to_numpy(py, s, &[m])).transpose()?,
            jacobian: jac,
            compliance: comp,
            position_jacobian: pjac,
            converged: solution.report.termination.converged(),
            termination: solution.report.termination.to_string(),
            iterations: solution.iterations,
            residual_norm: solution.report.residual_norm,
            stable: solution.stable(),
            stability_margin: solution.stability.map(|s| s.margin),
            unknowns: to_numpy(py, solution.unknowns.clone(), &[solution.unknowns.len()])?,
            tendon_lengths: to_numpy(py, shape.tendon_lengths.clone(), &[m])?,
            disks: to_numpy(py, disks, &[nd, 3])?,
            samples,
        })
    }

    /// Solves a batch of tensions (B, m) under `force` and `moment` ((B, 3), (3,) or None),
    /// each row warm-started from the previous one as `cosserat tdcr batch` does; `threads`
    /// (None: all cores) contiguous chunks run in parallel, each starting cold. A failed row is
    /// data (NaN, `converged` False, its `reason`) and the next row starts cold. Returns a dict
    /// of numpy arrays, batch axis first.
    #[pyo3(
        signature = (tensions, force=None, moment=None, *, jacobian=Some("dp"), threads=None),
        text_signature = "(self, tensions, force=None, moment=None, *, jacobian='dp', threads=None)"
    )]
    fn solve_many(
        &self,
        py: Python<'_>,
        tensions: &Bound<'_, PyAny>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        threads: Option<usize>,
    ) -> PyResult<Py<PyDict>> {
        let m = self.robot.robot.tendon_count();
        let t = Array::rows(tensions, "tensions", m, None)?;
        let rows = t.len() / m;
        for (i, row) in t.chunks(m).enumerate() {
            self.robot
                .robot
                .check_tensions(row)
                .map_err(|e| PyValueError::new_err(format!("row {i}: {e}")))?;
        }
        let f = match force {
            Some(o) => Array::rows(o, "force", 3, Some(rows))?,
            None => vec![0.0; 3 * rows],
        };
        let l = match moment {
            Some(o) => Array::rows(o, "moment", 3, Some(rows))?,
            None => vec![0.0; 3 * rows],
        };
        let method = jacobian_method(jacobian)?;
        let threads = thread_count(threads)?;
        let (robot, kind, options) = (&self.robot.robot, self.robot.kind, &self.options);
        let chunks = py.detach(|| {
            run_chunks(rows, threads, |r| {
                let model = TdcrModel::new(robot.clone(), kind);
                let mut solver = TdcrSolver::new(&model, options.clone())?;
                let mut out = Chunk::default();
                for i in r {
                    let w = Wrench::new(
                        Vector3::from_column_slice(&f[3 * i..3 * i + 3]),
                        Vector3::from_column_slice(&l[3 * i..3 * i + 3]),
                    );
                    let ti = &t[i * m..(i + 1) * m];
                    let result = match method {
                        Some(me) => solver
                            .compute(me, ti, &w)
                            .map(|r| (r.solution, Some(r.sensitivities))),
                        None => solver.solve(ti, &w).map(|s| (s, None)),
                    };
                    match result {
                        Ok((s, sens)) => {
                            out.push(&s, m);
                            if let Some(sens) = sens {
                                push_rows(&mut out.jacobian, &sens.tip.jacobian);
                                push_rows(&mut out.compliance, &sens.tip.compliance);
                            }
                        }
                        Err(e) => {
                            out.fail(&e, m, method.is_some());
                            solver.reset();
                        }
                    }
                }
                Ok::<_, TdcrError>(out)
            })
        })?;
        let mut all = Chunk::default();
        for c in chunks {
            all.append(c.map_err(|e| tdcr_error(py, &e))?);
        }
        let d = PyDict::new(py);
        d.set_item("tip_pose", to_numpy(py, all.pose, &[rows, 4, 4])?)?;
        if method.is_some() {
            d.set_item("jacobian", to_numpy(py, all.jacobian, &[rows, 6, m])?)?;
            d.set_item("compliance", to_numpy(py, all.compliance, &[rows, 6, 6])?)?;
        }
        d.set_item("converged", bools_to_numpy(py, all.converged, &[rows])?)?;
        d.set_item("stable", to_numpy(py, all.stable, &[rows])?)?;
        d.set_item("stability_margin", to_numpy(py, all.margin, &[rows])?)?;
        d.set_item("unknowns", to_numpy(py, all.unknowns, &[rows, 6])?)?;
        d.set_item("residual", to_numpy(py, all.residual, &[rows])?)?;
        d.set_item("iterations", ints_to_numpy(py, all.iterations, &[rows])?)?;
        d.set_item("reason", all.reason)?;
        Ok(d.unbind())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let s = &self.settings;
        let kwargs = PyDict::new(py);
        kwargs.set_item("integrator", s.integrator)?;
        kwargs.set_item("step", s.step)?;
        kwargs.set_item("tolerance", s.tolerance)?;
        kwargs.set_item("residual_tolerance", s.residual_tolerance)?;
        kwargs.set_item("max_iterations", s.max_iterations)?;
        kwargs.set_item("stability_check", s.stability_check)?;
        let args = PyTuple::new(py, [self.robot.clone().into_pyobject(py)?.into_any()])?;
        construct(py, py.get_type::<PyTdcrSolver>().into_any(), args, kwargs)
    }

    fn __repr__(&self) -> String {
        format!(
            "TdcrSolver(robot={:?}, {:?})",
            self.robot.name, self.settings
        )
    }
}

/// One chunk of a batch, row-major.
#[derive(Default)]
struct Chunk {
    pose: Vec<f64>,
    jacobian: Vec<f64>,
    compliance: Vec<f64>,
    converged: Vec<bool>,
    stable: Vec<f64>,
    margin: Vec<f64>,
    unknowns: Vec<f64>,
    residual: Vec<f64>,
    iterations: Vec<i64>,
    reason: Vec<String>,
}

impl Chunk {
    fn push(&mut self, s: &TdcrSolution, _m: usize) {
        push_pose(&mut self.pose, &s.world_from_tip);
        self.converged.push(s.report.termination.converged());
        self.stable.push(verdict(s.stability.as_ref()));
        self.margin
            .push(s.stability.map_or(f64::NAN, |st| st.margin));
        self.unknowns.extend_from_slice(&s.unknowns);
        self.residual.push(s.report.residual_norm);
        self.iterations.push(s.iterations as i64);
        self.reason.push(String::new());
    }

    fn fail(&mut self, e: &TdcrError, m: usize, sensitivities: bool) {
        let (iterations, residual) = match e {
            TdcrError::Solve(cosserat::SolveError::DidNotConverge {
                iterations,
                residual_norm,
                ..
            }) => (*iterations as i64, *residual_norm),
            _ => (0, f64::NAN),
        };
        self.pose.extend_from_slice(&[f64::NAN; 16]);
        self.converged.push(false);
        self.stable.push(f64::NAN);
        self.margin.push(f64::NAN);
        self.unknowns.extend_from_slice(&[f64::NAN; 6]);
        self.residual.push(residual);
        self.iterations.push(iterations);
        self.reason.push(chain(e));
        if sensitivities {
            self.jacobian.extend(std::iter::repeat_n(f64::NAN, 6 * m));
            self.compliance.extend_from_slice(&[f64::NAN; 36]);
        }
    }

    fn append(&mut self, c: Chunk) {
        self.pose.extend(c.pose);
        self.jacobian.extend(c.jacobian);
        self.compliance.extend(c.compliance);
        self.converged.extend(c.converged);
        self.stable.extend(c.stable);
        self.margin.extend(c.margin);
        self.unknowns.extend(c.unknowns);
        self.residual.extend(c.residual);
        self.iterations.extend(c.iterations);
        self.reason.extend(c.reason);
    }
}

/// The result of one TDCR solve.
#[pyclass(module = "cosserat", name = "TdcrResult", frozen)]
pub struct PyTdcrResult {
    /// The tip frame `world_from_tip`, 4 × 4.
    #[pyo3(get)]
    tip_pose: Py<PyAny>,
    /// The tensions (m,; N): the given ones, or those displacement control found.
    #[pyo3(get)]
    tensions: Py<PyAny>,
    /// Displacement control: which tendons went slack (τ = 0); None for tensions.
    #[pyo3(get)]
    slack: Option<Py<PyAny>>,
    /// `J^s` (6, m), rows `[v; ω]`, columns the tendons (per N); None without `jacobian`.
    #[pyo3(get)]
    jacobian: Option<Py<PyAny>>,
    /// `C^s` (6, 6), rows `[v; ω]`, columns `[f; l]`.
    #[pyo3(get)]
    compliance: Option<Py<PyAny>>,
    /// `∂p/∂τ` (3, m).
    #[pyo3(get)]
    position_jacobian: Option<Py<PyAny>>,
    /// Whether the residual tolerance was met.
    #[pyo3(get)]
    converged: bool,
    /// Why the iteration stopped.
    #[pyo3(get)]
    termination: String,
    /// Newton iterations over every continuation step.
    #[pyo3(get)]
    iterations: usize,
    /// The residual norm reached.
    #[pyo3(get)]
    residual_norm: f64,
    /// The stability test (False: unstable); None with `stability_check=False`.
    #[pyo3(get)]
    stable: Option<bool>,
    /// `min_s det B_u(s) / det B_u(0)`, negative past a conjugate point.
    #[pyo3(get)]
    stability_margin: Option<f64>,
    /// The base unknowns (6,): (v(0), u(0)) Cosserat, (n(0) body frame, u(0)) Kirchhoff.
    #[pyo3(get)]
    unknowns: Py<PyAny>,
    /// Each tendon's length from the base to its end (m,; m).
    #[pyo3(get)]
    tendon_lengths: Py<PyAny>,
    /// The disks' positions (D, 3), world frame (m).
    #[pyo3(get)]
    disks: Py<PyAny>,
    /// At `at`: dict of `s` (K,), `pose` (K, 4, 4), `curvature` (K, 3), `strain` (K, 3),
    /// `tendon_points` (K, m, 3; NaN past a tendon's end); None without `at`.
    #[pyo3(get)]
    samples: Option<Py<PyAny>>,
}

#[pymethods]
impl PyTdcrResult {
    fn __repr__(&self) -> String {
        format!(
            "TdcrResult(converged={}, iterations={}, residual_norm={:.3e}, stable={})",
            py_bool(self.converged),
            self.iterations,
            self.residual_norm,
            self.stable.map_or("None", py_bool)
        )
    }
}
