//! Concentric-tube robots: `Tube`, `CtrRobot` (the model), `CtrSolver` (options and the last
//! solution) and its results.

use crate::convert::{
    Array, bools_to_numpy, chain, ctr_error, file_error, ints_to_numpy, push_pose, push_rows,
    py_bool, run_chunks, thread_count, to_numpy,
};
use cosserat::Wrench;
use cosserat::ctr::{
    CtrError, CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolution, CtrSolver, Tube,
};
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::solver::NewtonOptions;
use cosserat::{SolveError as CoreSolveError, ctr::table2_configurations};
use nalgebra::Vector3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// The stability verdict of a solution as a number: 1.0 stable (no conjugate point along s),
/// 0.0 unstable, NaN where the test did not run. Under a tip moment the loads are not
/// conservative and the verdict is the divergence test only (`cosserat::jacobian::stability`).
///
/// The one place the core's `stable` becomes Python's.
pub fn stability_value(solution: &CtrSolution) -> f64 {
    match solution.stable() {
        Some(true) => 1.0,
        Some(false) => 0.0,
        None => f64::NAN,
    }
}

/// One tube of a concentric-tube robot (SI units; tube 1 is the innermost).
#[pyclass(module = "cosserat", name = "Tube", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyTube {
    pub tube: Tube,
}

#[pymethods]
impl PyTube {
    #[new]
    #[pyo3(signature = (*, inner_diameter, outer_diameter, straight_length, curved_length,
        curvature, youngs_modulus, shear_modulus))]
    fn new(
        inner_diameter: f64,
        outer_diameter: f64,
        straight_length: f64,
        curved_length: f64,
        curvature: f64,
        youngs_modulus: f64,
        shear_modulus: f64,
    ) -> Self {
        // Validated with the robot (CtrRobot), which knows the tube's number.
        Self {
            tube: Tube {
                inner_diameter,
                outer_diameter,
                straight_length,
                curved_length,
                curvature,
                youngs_modulus,
                shear_modulus,
            },
        }
    }

    /// Inner diameter (m).
    #[getter]
    fn inner_diameter(&self) -> f64 {
        self.tube.inner_diameter
    }
    /// Outer diameter (m).
    #[getter]
    fn outer_diameter(&self) -> f64 {
        self.tube.outer_diameter
    }
    /// Straight length Ls (m).
    #[getter]
    fn straight_length(&self) -> f64 {
        self.tube.straight_length
    }
    /// Curved length Lc (m).
    #[getter]
    fn curved_length(&self) -> f64 {
        self.tube.curved_length
    }
    /// Precurvature κ (1/m) about the tube's own x axis.
    #[getter]
    fn curvature(&self) -> f64 {
        self.tube.curvature
    }
    /// Young's modulus E (Pa).
    #[getter]
    fn youngs_modulus(&self) -> f64 {
        self.tube.youngs_modulus
    }
    /// Shear modulus G (Pa).
    #[getter]
    fn shear_modulus(&self) -> f64 {
        self.tube.shear_modulus
    }
    /// Ls + Lc (m).
    #[getter]
    fn length(&self) -> f64 {
        self.tube.length()
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let t = &self.tube;
        let kwargs = PyDict::new(py);
        kwargs.set_item("inner_diameter", t.inner_diameter)?;
        kwargs.set_item("outer_diameter", t.outer_diameter)?;
        kwargs.set_item("straight_length", t.straight_length)?;
        kwargs.set_item("curved_length", t.curved_length)?;
        kwargs.set_item("curvature", t.curvature)?;
        kwargs.set_item("youngs_modulus", t.youngs_modulus)?;
        kwargs.set_item("shear_modulus", t.shear_modulus)?;
        construct(
            py,
            py.get_type::<PyTube>().into_any(),
            PyTuple::empty(py),
            kwargs,
        )
    }

    fn __repr__(&self) -> String {
        let t = &self.tube;
        format!(
            "Tube(inner_diameter={}, outer_diameter={}, straight_length={}, curved_length={}, \
             curvature={}, youngs_modulus={}, shear_modulus={})",
            t.inner_diameter,
            t.outer_diameter,
            t.straight_length,
            t.curved_length,
            t.curvature,
            t.youngs_modulus,
            t.shear_modulus
        )
    }
}

/// `(cosserat._core._construct, (cls, args, kwargs))`: a `__reduce__` value that calls
/// `cls(*args, **kwargs)` when unpickled.
pub fn construct<'py>(
    py: Python<'py>,
    cls: Bound<'py, PyAny>,
    args: Bound<'py, PyTuple>,
    kwargs: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyTuple>> {
    let f = py.import("cosserat._core")?.getattr("_construct")?;
    PyTuple::new(py, [f, (cls, args, kwargs).into_pyobject(py)?.into_any()])
}

/// A concentric-tube robot: its tubes, innermost first, validated; immutable.
#[pyclass(module = "cosserat", name = "CtrRobot", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyCtrRobot {
    pub robot: CtrRobot,
    /// A name for tables (a robot file's `name`, else its stem).
    #[pyo3(get)]
    pub name: String,
}

impl PyCtrRobot {
    /// Checks rows of configurations `q` (B × 2n, row-major), naming the first invalid row.
    fn validate_rows(&self, q: &[f64]) -> PyResult<()> {
        let w = self.robot.actuator_count();
        for (i, row) in q.chunks(w).enumerate() {
            self.robot
                .validate_configuration(row)
                .map_err(|e| PyValueError::new_err(format!("q[{i}] = {row:?}: {e}")))?;
        }
        Ok(())
    }
}

#[pymethods]
impl PyCtrRobot {
    #[new]
    #[pyo3(signature = (tubes, name="ctr"))]
    fn new(tubes: Vec<PyTube>, name: &str) -> PyResult<Self> {
        let robot = CtrRobot::new(tubes.iter().map(|t| t.tube).collect())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            robot,
            name: name.to_string(),
        })
    }

    /// The Jacobian paper's Table I robot (3 tubes).
    #[staticmethod]
    fn table1() -> Self {
        Self {
            robot: CtrRobot::table1(),
            name: "ctr-table1".into(),
        }
    }

    /// Reads a robot TOML file (`[[tube]]` tables, innermost first; the CLI's format).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let r = cosserat_files::RobotScenario::load(&path).map_err(file_error)?;
        Ok(Self {
            robot: r.robot,
            name: r.name,
        })
    }

    /// Parses robot TOML text; `name` names it when the text does not.
    #[staticmethod]
    #[pyo3(signature = (text, name="ctr"))]
    fn parse_toml(text: &str, name: &str) -> PyResult<Self> {
        let r = cosserat_files::RobotScenario::parse(text, name).map_err(file_error)?;
        Ok(Self {
            robot: r.robot,
            name: r.name,
        })
    }

    /// The tubes, innermost first.
    #[getter]
    fn tubes(&self) -> Vec<PyTube> {
        self.robot
            .tubes()
            .iter()
            .map(|&tube| PyTube { tube })
            .collect()
    }

    /// Number of tubes n.
    #[getter]
    fn tube_count(&self) -> usize {
        self.robot.tube_count()
    }

    /// Number of actuators 2n: `q = (α₁ … α_n, β₁ … β_n)`.
    #[getter]
    fn actuator_count(&self) -> usize {
        self.robot.actuator_count()
    }

    /// Raises ValueError naming the broken rule if configuration `q` (2n,) is invalid.
    fn validate(&self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let q = Array::vector(q, "q", self.robot.actuator_count())?;
        self.robot
            .validate_configuration(&q)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Whether each row of `q` (B, 2n) is a valid configuration, (B,) bool.
    fn is_valid(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let w = self.robot.actuator_count();
        let q = Array::rows(q, "q", w, None)?;
        let ok: Vec<bool> = q
            .chunks(w)
            .map(|row| self.robot.validate_configuration(row).is_ok())
            .collect();
        let b = ok.len();
        bools_to_numpy(py, ok, &[b])
    }

    /// `count` evenly spread valid configurations (the deterministic Halton set of the Jacobian
    /// paper's Table II study), (count, 2n).
    fn sample_configurations(&self, py: Python<'_>, count: usize) -> PyResult<Py<PyAny>> {
        let qs = table2_configurations(&self.robot, count)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let w = self.robot.actuator_count();
        to_numpy(py, qs.concat(), &[count, w])
    }

    /// Tube 1's tip arc length `β₁ + L₁` (m) of configuration `q`.
    fn tip_arc_length(&self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = Array::vector(q, "q", self.robot.actuator_count())?;
        self.robot
            .validate_configuration(&q)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        self.robot
            .tip_arc_length(&q)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let args = PyTuple::new(
            py,
            [
                self.tubes().into_pyobject(py)?.into_any(),
                self.name.clone().into_pyobject(py)?.into_any(),
            ],
        )?;
        construct(
            py,
            py.get_type::<PyCtrRobot>().into_any(),
            args,
            PyDict::new(py),
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "CtrRobot(name={:?}, tubes={})",
            self.name,
            self.robot.tube_count()
        )
    }
}

/// The validated solver settings (what `__reduce__` and the workers rebuild from).
#[derive(Clone, Debug)]
struct Settings {
    integrator: &'static str,
    step: Option<f64>,
    tolerance: Option<f64>,
    residual_tolerance: f64,
    max_iterations: usize,
    stability_check: bool,
}

/// The integrator a validated `(integrator, step, tolerance)` names ([`integrator_settings`]).
pub fn integrator_of(name: &str, step: Option<f64>, tolerance: Option<f64>) -> Integrator {
    match (name, step, tolerance) {
        ("rk45", Some(step), _) => Integrator::Rk45 { step },
        ("rk23", Some(step), _) => Integrator::Rk23 { step },
        ("rk4", Some(step), _) => Integrator::Rk4 { step },
        ("ab4", Some(step), _) => Integrator::AdamsBashforth4 { step },
        (_, _, t) => {
            let t = t.unwrap_or(DEFAULT_TOLERANCE);
            Integrator::adaptive(t, t)
        }
    }
}

/// Validates the `integrator`, `step`, `tolerance` and `residual_tolerance` keywords of a
/// solver: the name, and the step of a fixed-step integrator or the tolerance of dp45 (the
/// other one given is an error; the missing one takes the robot type's default).
pub fn integrator_settings(
    integrator: &str,
    step: Option<f64>,
    tolerance: Option<f64>,
    residual_tolerance: f64,
    (default_step, default_tolerance): (f64, f64),
) -> PyResult<(&'static str, Option<f64>, Option<f64>)> {
    let err = |m: String| Err(PyValueError::new_err(m));
    let integrator = match integrator {
        "dp45" => "dp45",
        "rk45" => "rk45",
        "rk23" => "rk23",
        "ab4" => "ab4",
        "rk4" => "rk4",
        other => {
            return err(format!(
                "integrator must be 'dp45', 'rk45', 'rk23', 'ab4' or 'rk4', got {other:?}"
            ));
        }
    };
    let (step, tolerance) = if integrator == "dp45" {
        if let Some(h) = step {
            return err(format!(
                "step={h} applies to the fixed-step integrators, not dp45"
            ));
        }
        (None, Some(tolerance.unwrap_or(default_tolerance)))
    } else {
        if let Some(t) = tolerance {
            return err(format!("tolerance={t} applies to dp45 only; use step"));
        }
        (Some(step.unwrap_or(default_step)), None)
    };
    for (name, v) in [
        ("step", step),
        ("tolerance", tolerance),
        ("residual_tolerance", Some(residual_tolerance)),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
    }
    Ok((integrator, step, tolerance))
}

impl Settings {
    fn options(&self) -> CtrOptions {
        let integrator = integrator_of(self.integrator, self.step, self.tolerance);
        CtrOptions {
            integrator,
            newton: NewtonOptions {
                residual_tolerance: self.residual_tolerance,
                max_iterations: self.max_iterations,
                ..CtrOptions::default().newton
            },
            stability_check: self.stability_check,
            ..CtrOptions::default()
        }
    }
}

/// Default fixed step (m): the Jacobian paper's Table II setting (and the CLI's).
const DEFAULT_STEP: f64 = 0.01;
/// Default tolerance of the adaptive integrator (the CLI's).
const DEFAULT_TOLERANCE: f64 = 1e-10;

/// The `jacobian` keyword as the library's method.
pub fn jacobian_method(name: Option<&str>) -> PyResult<Option<JacobianMethod>> {
    Ok(match name {
        None => None,
        Some("dp") => Some(JacobianMethod::DerivativePropagation),
        Some("ivp-fd") => Some(JacobianMethod::IvpFiniteDifferences),
        Some("bvp-fd") => Some(JacobianMethod::BvpFiniteDifferences),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "jacobian must be 'dp', 'ivp-fd', 'bvp-fd' or None, got {other:?}"
            )));
        }
    })
}

fn wrench_of(w: &[f64]) -> Wrench {
    Wrench::new(
        Vector3::new(w[0], w[1], w[2]),
        Vector3::new(w[3], w[4], w[5]),
    )
}

/// The tip loads of `rows` rows (None: one row) as six-vectors `[f; l]`, from `force` and
/// `moment` (each (3,) or (rows, 3)) or the six-vector `wrench` ((6,) or (rows, 6)), not both.
fn loads(
    wrench: Option<&Bound<'_, PyAny>>,
    force: Option<&Bound<'_, PyAny>>,
    moment: Option<&Bound<'_, PyAny>>,
    rows: Option<usize>,
) -> PyResult<Vec<f64>> {
    let n = rows.unwrap_or(1);
    if let Some(w) = wrench {
        if force.is_some() || moment.is_some() {
            return Err(PyValueError::new_err(
                "give the tip load as force and moment, or as the six-vector wrench, not both",
            ));
        }
        return match rows {
            Some(r) => Array::rows(w, "wrench", 6, Some(r)),
            None => Array::vector(w, "wrench", 6),
        };
    }
    let part = |o: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<Vec<f64>> {
        match (o, rows) {
            (None, _) => Ok(vec![0.0; 3 * n]),
            (Some(o), Some(r)) => Array::rows(o, name, 3, Some(r)),
            (Some(o), None) => Array::vector(o, name, 3),
        }
    };
    let (f, l) = (part(force, "force")?, part(moment, "moment")?);
    let mut out = Vec::with_capacity(6 * n);
    for i in 0..n {
        out.extend_from_slice(&f[3 * i..3 * i + 3]);
        out.extend_from_slice(&l[3 * i..3 * i + 3]);
    }
    Ok(out)
}

/// A solver of a concentric-tube robot: shooting with warm starts, the spatial Jacobian `J^s`
/// and compliance `C^s` by derivative propagation or finite differences, and the stability
/// test. Holds its options and the last solution (the next solve's initial guess).
#[pyclass(module = "cosserat", name = "CtrSolver")]
pub struct PyCtrSolver {
    robot: PyCtrRobot,
    settings: Settings,
    options: CtrOptions,
    /// The last single solve's unknowns (None: start from the straight robot).
    unknowns: Option<Vec<f64>>,
}

#[pymethods]
impl PyCtrSolver {
    #[new]
    #[pyo3(signature = (robot, *, integrator="dp45", step=None, tolerance=None,
        residual_tolerance=1e-12, max_iterations=50, stability_check=true))]
    fn new(
        robot: PyCtrRobot,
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
            (DEFAULT_STEP, DEFAULT_TOLERANCE),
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
        // Validates the options once, here.
        let model = CtrModel::new(robot.robot.clone());
        CtrSolver::new(&model, options.clone())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            robot,
            settings,
            options,
            unknowns: None,
        })
    }

    /// The robot.
    #[getter]
    fn robot(&self) -> PyCtrRobot {
        self.robot.clone()
    }

    /// The current unknowns `y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0)` (1/m), or None (straight).
    #[getter]
    fn unknowns(&self, py: Python<'_>) -> PyResult<Option<Py<PyAny>>> {
        self.unknowns
            .as_ref()
            .map(|u| to_numpy(py, u.clone(), &[u.len()]))
            .transpose()
    }

    /// Forgets the last solution: the next solve starts from the straight, torsion-free robot.
    fn reset(&mut self) {
        self.unknowns = None;
    }

    /// Solves configuration `q` (2n,) under the world-frame tip `force` (3,) and `moment` (3,)
    /// (or the six-vector `wrench` `[f; l]`), warm-started from the last solution, with `J^s`,
    /// `C^s` and `∂p/∂q` by `jacobian` ('dp', 'ivp-fd', 'bvp-fd' or None) and the shape at the
    /// arc lengths `at`. Raises `ConvergenceError` if the solve fails, `ValueError` for invalid
    /// input.
    #[pyo3(
        signature = (q, wrench=None, *, force=None, moment=None, jacobian=Some("dp"), at=None),
        text_signature = "(self, q, wrench=None, *, force=None, moment=None, jacobian='dp', at=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        wrench: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyCtrResult> {
        let n = self.robot.robot.tube_count();
        let q = Array::vector(q, "q", 2 * n)?;
        self.robot
            .robot
            .validate_configuration(&q)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let w = wrench_of(&loads(wrench, force, moment, None)?);
        let method = jacobian_method(jacobian)?;
        let at = match at {
            Some(a) => {
                let a = Array::extract(a, "at")?;
                let l = self
                    .robot
                    .robot
                    .tip_arc_length(&q)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                if a.shape.len() != 1 {
                    return Err(PyValueError::new_err(
                        "at must be a 1-D array of arc lengths",
                    ));
                }
                if let Some(s) = a.data.iter().find(|&&s| !(0.0..=l).contains(&s)) {
                    return Err(PyValueError::new_err(format!(
                        "at: arc length s = {s} m is outside [0, {l}] m (the tip of tube 1)"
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
        let robot = &self.robot.robot;
        let start = self.unknowns.clone();
        let outcome = py.detach(|| -> Result<_, CtrError> {
            let model = CtrModel::new(robot.clone());
            let mut solver = CtrSolver::new(&model, options)?;
            if let Some(u) = &start {
                solver.set_unknowns(u)?;
            }
            let (solution, sens) = match method {
                Some(m) => {
                    let r = solver.compute(m, &q, &w)?;
                    (r.solution, Some(r.sensitivities))
                }
                None => (solver.solve(&q, &w)?, None),
            };
            let shape = if at.is_empty() {
                Vec::new()
            } else {
                solver.shape(&q, &w, &at)?
            };
            Ok((solution, sens, shape))
        });
        let (solution, sens, shape) = match outcome {
            Ok(x) => x,
            Err(e) => {
                self.unknowns = None;
                return Err(ctr_error(py, &e));
            }
        };
        self.unknowns = Some(solution.unknowns.clone());
        let m = 2 * n;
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
        let samples = if shape.is_empty() {
            None
        } else {
            let k = shape.len();
            let (mut s, mut p, mut u, mut a, mut t, mut pr) = (
                Vec::new(),
                Vec::new(),
                Vec::new(),
                Vec::new(),
                Vec::new(),
                Vec::new(),
            );
            for x in &shape {
                s.push(x.s);
                push_pose(&mut p, &x.world_from_body);
                u.extend_from_slice(x.curvature.as_slice());
                a.extend_from_slice(&x.angles);
                t.extend_from_slice(&x.torsions);
                pr.extend_from_slice(&x.present);
            }
            let d = PyDict::new(py);
            d.set_item("s", to_numpy(py, s, &[k])?)?;
            d.set_item("pose", to_numpy(py, p, &[k, 4, 4])?)?;
            d.set_item("curvature", to_numpy(py, u, &[k, 3])?)?;
            d.set_item("angles", to_numpy(py, a, &[k, n])?)?;
            d.set_item("torsions", to_numpy(py, t, &[k, n])?)?;
            d.set_item("present", bools_to_numpy(py, pr, &[k, n])?)?;
            if let Some(sens) = &sens {
                let (mut j, mut c) = (Vec::new(), Vec::new());
                for point in &sens.samples {
                    push_rows(&mut j, &point.jacobian);
                    push_rows(&mut c, &point.compliance);
                }
                d.set_item("jacobian", to_numpy(py, j, &[k, 6, m])?)?;
                d.set_item("compliance", to_numpy(py, c, &[k, 6, 6])?)?;
            }
            Some(d.into_any().unbind())
        };
        let stable = stability_value(&solution);
        let stability_margin = solution.stability.map(|st| st.margin);
        let snapped = solution.snapped;
        let u = solution.unknowns.clone();
        Ok(PyCtrResult {
            tip_pose: to_numpy(py, pose, &[4, 4])?,
            tip_arc_length: solution.tip_arc_length,
            jacobian: jac,
            compliance: comp,
            position_jacobian: pjac,
            converged: solution.report.termination.converged(),
            termination: solution.report.termination.to_string(),
            iterations: solution.report.iterations,
            residual_norm: solution.report.residual_norm,
            stable: (!stable.is_nan()).then_some(stable == 1.0),
            stability_margin,
            snapped,
            unknowns: to_numpy(py, u.clone(), &[u.len()])?,
            samples,
        })
    }

    /// Solves a batch: configurations `q` (B, 2n) under `wrench` (B, 6), (6,) or None (zero),
    /// with `J^s` and `C^s` by `jacobian`. With `warm=True` each row starts from the previous
    /// row's solution; `threads` (None: all cores) contiguous chunks run in parallel in a
    /// pool made for this call, each chunk starting from the straight robot — so results depend
    /// on the thread count only through where the warm starts restart. Where the robot has
    /// several equilibria for a configuration (snapping), a restart may land on another branch
    /// than the one a warm trajectory followed; use `threads=1` (or `warm=False`) where the
    /// branch matters. `warm=False` solves every row from the straight robot: bitwise identical
    /// for any thread count.
    ///
    /// A row is solved exactly as `cosserat ctr batch` solves its line; if that fails, it is
    /// retried once by the cold solve's rotation/wrench continuation from the straight robot.
    /// Invalid input raises ValueError (the first invalid row named); a row that still fails is
    /// data: NaN in its arrays, `converged` False and its `reason`, and the next row starts
    /// from the straight robot. Returns a dict of numpy arrays, batch axis first.
    #[pyo3(
        signature = (q, wrench=None, *, force=None, moment=None, jacobian=Some("dp"), warm=true,
            threads=None),
        text_signature = "(self, q, wrench=None, *, force=None, moment=None, jacobian='dp', warm=True, threads=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn solve_many(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        wrench: Option<&Bound<'_, PyAny>>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        jacobian: Option<&str>,
        warm: bool,
        threads: Option<usize>,
    ) -> PyResult<Py<PyDict>> {
        let n = self.robot.robot.tube_count();
        let width = 2 * n;
        let q = Array::rows(q, "q", width, None)?;
        let rows = q.len() / width;
        self.robot.validate_rows(&q)?;
        let w = loads(wrench, force, moment, Some(rows))?;
        let method = jacobian_method(jacobian)?;
        let threads = thread_count(threads)?;
        let robot = &self.robot.robot;
        let options = &self.options;
        let chunks = py.detach(|| {
            run_chunks(rows, threads, |r| {
                solve_ctr_chunk(
                    robot,
                    options,
                    method,
                    warm,
                    &q[r.start * width..r.end * width],
                    &w[r.start * 6..r.end * 6],
                )
            })
        })?;
        let mut all = CtrChunk::default();
        for c in chunks {
            let c = c.map_err(|e| ctr_error(py, &e))?;
            all.append(c);
        }
        let m = n + 2;
        let d = PyDict::new(py);
        d.set_item("tip_pose", to_numpy(py, all.pose, &[rows, 4, 4])?)?;
        if method.is_some() {
            d.set_item("jacobian", to_numpy(py, all.jacobian, &[rows, 6, width])?)?;
            d.set_item("compliance", to_numpy(py, all.compliance, &[rows, 6, 6])?)?;
        }
        d.set_item("tip_arc_length", to_numpy(py, all.tip_s, &[rows])?)?;
        d.set_item("converged", bools_to_numpy(py, all.converged, &[rows])?)?;
        d.set_item("stable", to_numpy(py, all.stable, &[rows])?)?;
        d.set_item("stability_margin", to_numpy(py, all.margin, &[rows])?)?;
        d.set_item("snapped", to_numpy(py, all.snapped, &[rows])?)?;
        d.set_item("unknowns", to_numpy(py, all.unknowns, &[rows, m])?)?;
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
        construct(py, py.get_type::<PyCtrSolver>().into_any(), args, kwargs)
    }

    fn __repr__(&self) -> String {
        format!(
            "CtrSolver(robot={:?}, {:?})",
            self.robot.name, self.settings
        )
    }
}

/// One chunk of a CTR batch, row-major.
#[derive(Default)]
struct CtrChunk {
    pose: Vec<f64>,
    jacobian: Vec<f64>,
    compliance: Vec<f64>,
    tip_s: Vec<f64>,
    converged: Vec<bool>,
    stable: Vec<f64>,
    margin: Vec<f64>,
    snapped: Vec<f64>,
    unknowns: Vec<f64>,
    residual: Vec<f64>,
    iterations: Vec<i64>,
    reason: Vec<String>,
}

impl CtrChunk {
    fn append(&mut self, c: CtrChunk) {
        self.pose.extend(c.pose);
        self.jacobian.extend(c.jacobian);
        self.compliance.extend(c.compliance);
        self.tip_s.extend(c.tip_s);
        self.converged.extend(c.converged);
        self.stable.extend(c.stable);
        self.margin.extend(c.margin);
        self.snapped.extend(c.snapped);
        self.unknowns.extend(c.unknowns);
        self.residual.extend(c.residual);
        self.iterations.extend(c.iterations);
        self.reason.extend(c.reason);
    }
}

/// Solves rows `q` (validated) under `w` with one solver, as `ctr batch` does: each row from
/// the previous solution when `warm` (from the straight robot otherwise, and after a failure).
fn solve_ctr_chunk(
    robot: &CtrRobot,
    options: &CtrOptions,
    method: Option<JacobianMethod>,
    warm: bool,
    q: &[f64],
    w: &[f64],
) -> Result<CtrChunk, CtrError> {
    let n = robot.tube_count();
    let width = 2 * n;
    let rows = q.len() / width;
    let model = CtrModel::new(robot.clone());
    let mut solver = CtrSolver::new(&model, options.clone())?;
    let mut out = CtrChunk::default();
    let mut result = CtrJacobians::empty();
    let mut solution = CtrSolution::empty();
    for i in 0..rows {
        let qi = &q[i * width..(i + 1) * width];
        let wi = wrench_of(&w[i * 6..i * 6 + 6]);
        if !warm {
            solver.reset();
        }
        let mut attempt = |solver: &mut CtrSolver<'_>| match method {
            Some(m) => solver.compute_into(m, qi, &wi, &mut result),
            None => solver.solve_into(qi, &wi, &mut solution),
        };
        let mut status = attempt(&mut solver);
        if status.is_err() {
            // Rescue by the cold solve's rotation/wrench continuation, then the same call from
            // its solution (rows that converge directly are untouched by this).
            status = solver
                .solve_from_straight(qi, &wi)
                .and_then(|_| attempt(&mut solver));
        }
        let outcome = status.map(|()| match method {
            Some(_) => &result.solution,
            None => &solution,
        });
        match outcome {
            Ok(s) => {
                push_pose(&mut out.pose, &s.world_from_tip);
                out.tip_s.push(s.tip_arc_length);
                out.converged.push(s.report.termination.converged());
                out.stable.push(stability_value(s));
                out.margin
                    .push(s.stability.map_or(f64::NAN, |st| st.margin));
                out.snapped.push(s.snapped.unwrap_or(f64::NAN));
                out.unknowns.extend_from_slice(&s.unknowns);
                out.residual.push(s.report.residual_norm);
                out.iterations.push(s.report.iterations as i64);
                out.reason.push(String::new());
                if method.is_some() {
                    push_rows(&mut out.jacobian, &result.sensitivities.tip.jacobian);
                    push_rows(&mut out.compliance, &result.sensitivities.tip.compliance);
                }
            }
            Err(e) => {
                let (iterations, residual) = match &e {
                    CtrError::Solve(CoreSolveError::DidNotConverge {
                        iterations,
                        residual_norm,
                        ..
                    }) => (*iterations as i64, *residual_norm),
                    _ => (0, f64::NAN),
                };
                out.pose.extend_from_slice(&[f64::NAN; 16]);
                out.tip_s.push(robot.tip_arc_length(qi).unwrap_or(f64::NAN));
                out.converged.push(false);
                out.stable.push(f64::NAN);
                out.margin.push(f64::NAN);
                out.snapped.push(f64::NAN);
                out.unknowns.extend(std::iter::repeat_n(f64::NAN, n + 2));
                out.residual.push(residual);
                out.iterations.push(iterations);
                out.reason.push(chain(&e));
                if method.is_some() {
                    out.jacobian
                        .extend(std::iter::repeat_n(f64::NAN, 6 * width));
                    out.compliance.extend_from_slice(&[f64::NAN; 36]);
                }
                // As `ctr batch`: the next row starts from the straight robot.
                solver.reset();
            }
        }
    }
    Ok(out)
}

/// The result of one CTR solve.
#[pyclass(module = "cosserat", name = "CtrResult", frozen)]
pub struct PyCtrResult {
    /// The tip frame `world_from_tip` (tube 1's tip) as a 4 × 4 matrix.
    #[pyo3(get)]
    tip_pose: Py<PyAny>,
    /// Tube 1's tip arc length `β₁ + L₁` (m).
    #[pyo3(get)]
    tip_arc_length: f64,
    /// Spatial Jacobian `J^s` (6, 2n): rows `[v; ω]`, columns α₁…α_n, β₁…β_n; None without a
    /// Jacobian method.
    #[pyo3(get)]
    jacobian: Option<Py<PyAny>>,
    /// Spatial compliance `C^s` (6, 6): rows `[v; ω]`, columns `[f; l]`.
    #[pyo3(get)]
    compliance: Option<Py<PyAny>>,
    /// Point Jacobian `∂p/∂q` (3, 2n).
    #[pyo3(get)]
    position_jacobian: Option<Py<PyAny>>,
    /// Whether the residual tolerance was met.
    #[pyo3(get)]
    converged: bool,
    /// Why the Newton iteration stopped.
    #[pyo3(get)]
    termination: String,
    /// Newton iterations.
    #[pyo3(get)]
    iterations: usize,
    /// Residual norm (1/m).
    #[pyo3(get)]
    residual_norm: f64,
    /// The elastic-stability test (conjugate points along s): False means unstable (under a
    /// tip moment: past a divergence); None where it did not run.
    #[pyo3(get)]
    stable: Option<bool>,
    /// `min_s det B_u(s) / det B_u(0)`, negative past a conjugate point (positive ⟺ stable);
    /// None where the test did not run.
    #[pyo3(get)]
    stability_margin: Option<f64>,
    /// Where a cold solve's quasi-static path first snapped (path parameter: rotations in
    /// (0, 1], then the wrench in (1, 2]); None if it did not (or the solve was warm).
    #[pyo3(get)]
    snapped: Option<f64>,
    /// The solved unknowns `y_u` (n + 2,).
    #[pyo3(get)]
    unknowns: Py<PyAny>,
    /// At the requested arc lengths: dict of `s`, `pose` (K, 4, 4), `curvature` (K, 3),
    /// `angles`, `torsions`, `present` (K, n), and with a Jacobian method `jacobian`
    /// (K, 6, 2n) and `compliance` (K, 6, 6); None without `at`.
    #[pyo3(get)]
    samples: Option<Py<PyAny>>,
}

#[pymethods]
impl PyCtrResult {
    fn __repr__(&self) -> String {
        format!(
            "CtrResult(converged={}, iterations={}, residual_norm={:.3e}, stable={})",
            py_bool(self.converged),
            self.iterations,
            self.residual_norm,
            self.stable.map_or("None", py_bool)
        )
    }
}
