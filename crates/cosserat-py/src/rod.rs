//! Single rods: the model (`Rod`), scenario files (`Scenario`), the solver (`RodSolver`) and its
//! results.

use crate::convert::{
    Array, bools_to_numpy, chain, compliance_error, file_error, ints_to_numpy, model_error,
    push_pose, push_rows, py_bool, run_chunks, solve_error, thread_count, to_numpy,
};
use cosserat::jacobian::{
    JacobianMethod, JacobianOptions, JacobianSolver, RodModel, RodStability, Stability,
};
use cosserat::solver::NewtonOptions;
use cosserat::solver::collocation::{
    CollocationOptions, CollocationSolver, ComplianceError, MagnusOrder, OmittedEquation,
};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{
    CrossSection, Material, ModelError, Rod as CoreRod, RodSolver as CoreRodSolver,
    SolveError as CoreSolveError, SolveStats, Wrench,
};
use nalgebra::{IsometryMatrix3, Matrix3, Matrix6, Rotation3, Translation3, Vector3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// Fixed-step count of rk4/ab4 when no step is given (the CLI's default).
const DEFAULT_FIXED_STEPS: usize = 200;

fn vec3(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<Vector3<f64>>> {
    obj.map(|o| Array::vector(o, name, 3).map(|v| Vector3::new(v[0], v[1], v[2])))
        .transpose()
}

/// A Cosserat (Kirchhoff) rod: length, circular cross-section, material, constant precurvature,
/// distributed load and base pose, validated at construction and immutable.
#[pyclass(module = "cosserat", name = "Rod", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyRod {
    pub rod: CoreRod,
}

#[pymethods]
impl PyRod {
    #[new]
    #[pyo3(signature = (length, *, youngs_modulus, radius=None, inner_radius=None, outer_radius=None,
        shear_modulus=None, poisson_ratio=None, precurvature=None, distributed_force=None,
        density=None, gravity=None, base_position=None, base_rotation_vector=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        length: f64,
        youngs_modulus: f64,
        radius: Option<f64>,
        inner_radius: Option<f64>,
        outer_radius: Option<f64>,
        shear_modulus: Option<f64>,
        poisson_ratio: Option<f64>,
        precurvature: Option<&Bound<'_, PyAny>>,
        distributed_force: Option<&Bound<'_, PyAny>>,
        density: Option<f64>,
        gravity: Option<&Bound<'_, PyAny>>,
        base_position: Option<&Bound<'_, PyAny>>,
        base_rotation_vector: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let section = match (radius, inner_radius, outer_radius) {
            (Some(r), None, None) => CrossSection::solid(r),
            (None, Some(i), Some(o)) => CrossSection::tube(i, o),
            (None, None, Some(o)) => CrossSection::tube(0.0, o),
            _ => {
                return Err(PyValueError::new_err(
                    "give radius (a solid section) or outer_radius with optional inner_radius \
                     (a tube), not both",
                ));
            }
        }
        .map_err(|e| model_error(&e))?;
        let material = match (shear_modulus, poisson_ratio) {
            (Some(g), None) => Material::new(youngs_modulus, g),
            (None, Some(nu)) => Material::from_poisson(youngs_modulus, nu),
            _ => {
                return Err(PyValueError::new_err(
                    "give exactly one of shear_modulus and poisson_ratio",
                ));
            }
        }
        .map_err(|e| model_error(&e))?;
        let mut b = CoreRod::builder(length, section, material);
        if let Some(u) = vec3(precurvature, "precurvature")? {
            b = b.precurvature(u);
        }
        if let Some(f) = vec3(distributed_force, "distributed_force")? {
            b = b.distributed_force(f);
        }
        match (density, vec3(gravity, "gravity")?) {
            (Some(rho), g) => b = b.gravity(rho, g.unwrap_or(Vector3::new(0.0, 0.0, -9.81))),
            (None, Some(_)) => {
                return Err(PyValueError::new_err("gravity needs density (kg/m³)"));
            }
            (None, None) => {}
        }
        let position = vec3(base_position, "base_position")?.unwrap_or_else(Vector3::zeros);
        let rv = vec3(base_rotation_vector, "base_rotation_vector")?.unwrap_or_else(Vector3::zeros);
        b = b.base_pose(IsometryMatrix3::from_parts(
            Translation3::from(position),
            Rotation3::new(rv),
        ));
        Ok(Self {
            rod: b.build().map_err(|e| model_error(&e))?,
        })
    }

    /// The collocation paper's rod: solid Nitinol, 2 mm diameter, 200 mm, E = 70 GPa, ν = 0.3.
    #[staticmethod]
    fn paper() -> Self {
        Self {
            rod: cosserat::fixtures::paper_rod(),
        }
    }

    /// The rod of a scenario TOML file (the CLI's format; its tip load is ignored, see
    /// `load_scenario`).
    #[staticmethod]
    fn from_scenario(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            rod: cosserat_files::Scenario::load(&path)
                .map_err(file_error)?
                .rod,
        })
    }

    /// Length L (m).
    #[getter]
    fn length(&self) -> f64 {
        self.rod.length()
    }

    /// diag(EI, EI, GJ) as a (3,) array (N m²).
    #[getter]
    fn stiffness(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_numpy(py, self.rod.stiffness().as_slice().to_vec(), &[3])
    }

    /// Body-frame precurvature u* (1/m), (3,).
    #[getter]
    fn precurvature(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_numpy(py, self.rod.precurvature().as_slice().to_vec(), &[3])
    }

    /// World-frame distributed force per length (N/m), gravity included, (3,).
    #[getter]
    fn distributed_force(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_numpy(py, self.rod.distributed_force().as_slice().to_vec(), &[3])
    }

    /// The base pose `world_from_base` as a 4 × 4 matrix.
    #[getter]
    fn world_from_base(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let mut v = Vec::with_capacity(16);
        push_pose(&mut v, self.rod.world_from_base());
        to_numpy(py, v, &[4, 4])
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let r = &self.rod;
        let (inner, outer) = match *r.section() {
            CrossSection::Solid { radius } => (-1.0, radius),
            CrossSection::Tube {
                inner_radius,
                outer_radius,
            } => (inner_radius, outer_radius),
        };
        let base = r.world_from_base();
        let rot: Vec<f64> = base.rotation.matrix().iter().copied().collect();
        let state = (
            r.length(),
            inner,
            outer,
            r.material().youngs_modulus(),
            r.material().shear_modulus(),
            r.precurvature().as_slice().to_vec(),
            r.distributed_force().as_slice().to_vec(),
            base.translation.vector.as_slice().to_vec(),
            rot,
        );
        let f = py.import("cosserat._core")?.getattr("_rod_from_state")?;
        PyTuple::new(py, [f.into_any(), (state,).into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Rod(length={}, stiffness={:?})",
            self.rod.length(),
            self.rod.stiffness().as_slice()
        )
    }
}

/// Rebuilds a `Rod` from `Rod.__reduce__`'s state (the unpickler's constructor).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn _rod_from_state(
    state: (
        f64,
        f64,
        f64,
        f64,
        f64,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
    ),
) -> PyResult<PyRod> {
    let (length, inner, outer, e, g, u, f, p, rot) = state;
    let bad = || PyValueError::new_err("invalid Rod state");
    if u.len() != 3 || f.len() != 3 || p.len() != 3 || rot.len() != 9 {
        return Err(bad());
    }
    let section = if inner < 0.0 {
        CrossSection::solid(outer)
    } else {
        CrossSection::tube(inner, outer)
    }
    .map_err(|e| model_error(&e))?;
    let material = Material::new(e, g).map_err(|e| model_error(&e))?;
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_column_slice(&rot));
    let rod = CoreRod::builder(length, section, material)
        .precurvature(Vector3::from_column_slice(&u))
        .distributed_force(Vector3::from_column_slice(&f))
        .base_pose(IsometryMatrix3::from_parts(
            Translation3::from(Vector3::from_column_slice(&p)),
            rotation,
        ))
        .build()
        .map_err(|e| model_error(&e))?;
    Ok(PyRod { rod })
}

/// A scenario file: its name, rod and tip load.
#[pyclass(module = "cosserat", name = "Scenario", frozen)]
pub struct PyScenario {
    /// The file's `name`, else its stem.
    #[pyo3(get)]
    name: String,
    /// The rod.
    #[pyo3(get)]
    rod: PyRod,
    force: [f64; 3],
    moment: [f64; 3],
}

#[pymethods]
impl PyScenario {
    /// World-frame tip force (N), (3,).
    #[getter]
    fn force(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_numpy(py, self.force.to_vec(), &[3])
    }

    /// World-frame tip moment (N m), (3,).
    #[getter]
    fn moment(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_numpy(py, self.moment.to_vec(), &[3])
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, force={:?}, moment={:?})",
            self.name, self.force, self.moment
        )
    }
}

impl PyScenario {
    fn of(s: cosserat_files::Scenario) -> Self {
        Self {
            name: s.name,
            rod: PyRod { rod: s.rod },
            force: s.tip_load.force.into(),
            moment: s.tip_load.moment.into(),
        }
    }
}

/// Reads a scenario TOML file (the CLI's format).
#[pyfunction]
pub fn load_scenario(path: PathBuf) -> PyResult<PyScenario> {
    Ok(PyScenario::of(
        cosserat_files::Scenario::load(&path).map_err(file_error)?,
    ))
}

/// Parses scenario TOML text; `name` names it when the text does not.
#[pyfunction]
#[pyo3(signature = (text, name="scenario"))]
pub fn parse_scenario(text: &str, name: &str) -> PyResult<PyScenario> {
    Ok(PyScenario::of(
        cosserat_files::Scenario::parse(text, name).map_err(file_error)?,
    ))
}

/// The solver settings, validated; everything a worker needs to build the same solver.
#[derive(Clone, Debug, PartialEq)]
struct Settings {
    method: &'static str,
    nodes: usize,
    magnus_order: u32,
    omitted_equation: &'static str,
    integrator: &'static str,
    step: Option<f64>,
    tolerance: Option<f64>,
    max_iterations: usize,
    stability_check: bool,
}

/// The stability verdict as a number (1.0 stable, 0.0 unstable, NaN where the test did not
/// run), as the CTR's `stability_value`.
fn verdict(st: Option<&Stability>) -> f64 {
    match st.map(|s| s.stable) {
        Some(true) => 1.0,
        Some(false) => 0.0,
        None => f64::NAN,
    }
}

/// The stateful solver of one method.
enum Engine {
    Collocation(Box<CollocationSolver>),
    Shooting(Box<ShootingSolver>),
}

impl Engine {
    fn build(s: &Settings, rod: &CoreRod) -> Result<Self, ModelError> {
        let newton = NewtonOptions {
            max_iterations: s.max_iterations,
            ..NewtonOptions::default()
        };
        Ok(if s.method == "collocation" {
            Engine::Collocation(Box::new(CollocationSolver::new(
                rod,
                CollocationOptions {
                    nodes: s.nodes,
                    magnus_order: if s.magnus_order == 4 {
                        MagnusOrder::Four
                    } else {
                        MagnusOrder::Six
                    },
                    omitted_equation: if s.omitted_equation == "nearest-tip" {
                        OmittedEquation::NearestTip
                    } else {
                        OmittedEquation::NearestBase
                    },
                    newton,
                },
            )?))
        } else {
            let steps = match s.step {
                None => DEFAULT_FIXED_STEPS,
                Some(h) => ((rod.length() / h).ceil()).max(1.0) as usize,
            };
            let integrator = match s.integrator {
                "rk4" => IntegratorKind::Rk4 { steps },
                "ab4" => IntegratorKind::AdamsBashforth4 { steps },
                _ => IntegratorKind::DormandPrince45 {
                    tolerance: s.tolerance.unwrap_or(ShootingOptions::DEFAULT_TOLERANCE),
                },
            };
            Engine::Shooting(Box::new(ShootingSolver::new(
                rod,
                ShootingOptions { integrator, newton },
            )?))
        })
    }

    fn solver(&mut self) -> &mut dyn CoreRodSolver {
        match self {
            Engine::Collocation(c) => c.as_mut(),
            Engine::Shooting(s) => s.as_mut(),
        }
    }
}

/// Where the compliance comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ComplianceKind {
    /// The collocation solution's own, by the implicit-function theorem.
    Ift,
    /// One of the Jacobian paper's methods on the general model form, seeded with u(0).
    Method(JacobianMethod),
}

fn compliance_kind(name: Option<&str>, settings: &Settings) -> PyResult<Option<ComplianceKind>> {
    Ok(match name {
        None => None,
        Some("ift") if settings.method == "collocation" => Some(ComplianceKind::Ift),
        Some("ift") => {
            return Err(PyValueError::new_err(
                "compliance='ift' needs method='collocation'",
            ));
        }
        Some("dp") => Some(ComplianceKind::Method(
            JacobianMethod::DerivativePropagation,
        )),
        Some("ivp-fd") => Some(ComplianceKind::Method(JacobianMethod::IvpFiniteDifferences)),
        Some("bvp-fd") => Some(ComplianceKind::Method(JacobianMethod::BvpFiniteDifferences)),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "compliance must be 'ift', 'dp', 'ivp-fd', 'bvp-fd' or None, got {other:?}"
            )));
        }
    })
}

/// Why a solve (or its compliance) failed.
enum Failure {
    Solve(CoreSolveError),
    Compliance(ComplianceError),
    Model(ModelError),
}

impl Failure {
    fn message(&self) -> String {
        match self {
            Failure::Solve(e) => chain(e),
            Failure::Compliance(e) => format!("compliance: {}", chain(e)),
            Failure::Model(e) => e.to_string(),
        }
    }

    fn to_py(&self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Solve(e) => solve_error(py, e),
            Failure::Compliance(e) => compliance_error(e),
            Failure::Model(e) => model_error(e),
        }
    }
}

/// The compliance of `engine`'s current solution for `w`, and the stability verdict when
/// derivative propagation ran it in the same pass.
fn compliance(
    engine: &mut Engine,
    kind: ComplianceKind,
    js: Option<&mut JacobianSolver<'_, RodModel>>,
    w: &Wrench,
) -> Result<(Matrix6<f64>, Option<Stability>), Failure> {
    match (kind, engine, js) {
        (ComplianceKind::Ift, Engine::Collocation(c), _) => {
            Ok((c.compliance().map_err(Failure::Compliance)?, None))
        }
        (ComplianceKind::Method(m), engine, Some(js)) => {
            // The rod solution's base curvature seeds the model form's shooting unknowns, so
            // its BVP solve is a short polish (as the CLI's --compliance).
            let u0 = engine
                .solver()
                .sample(0.0)
                .map_err(Failure::Model)?
                .curvature;
            js.set_unknowns(u0.as_slice()).map_err(Failure::Model)?;
            js.solve(&[0.0; 6], w).map_err(Failure::Solve)?;
            let r = js
                .jacobian_at_solution(m, &[0.0; 6], w)
                .map_err(Failure::Solve)?;
            Ok((r.tip.compliance, r.stability))
        }
        _ => Err(Failure::Model(ModelError::InvalidOption {
            name: "compliance",
            value: f64::NAN,
            requirement: "ift with collocation, or dp / ivp-fd / bvp-fd",
        })),
    }
}

/// A solver of one rod under world-frame tip loads: Chebyshev collocation with the Magnus
/// expansion, or shooting. Holds its current state (the last solution); `solve` starts from it.
#[pyclass(module = "cosserat", name = "RodSolver")]
pub struct PyRodSolver {
    rod: PyRod,
    settings: Settings,
    engine: Engine,
}

#[pymethods]
impl PyRodSolver {
    #[new]
    #[pyo3(signature = (rod, method="collocation", *, nodes=10, magnus_order=6,
        omitted_equation="nearest-base", integrator="dp45", step=None, tolerance=None,
        max_iterations=50, stability_check=true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        rod: PyRod,
        method: &str,
        nodes: usize,
        magnus_order: u32,
        omitted_equation: &str,
        integrator: &str,
        step: Option<f64>,
        tolerance: Option<f64>,
        max_iterations: usize,
        stability_check: bool,
    ) -> PyResult<Self> {
        let err = |m: String| Err(PyValueError::new_err(m));
        let method = match method {
            "collocation" => "collocation",
            "shooting" => "shooting",
            other => {
                return err(format!(
                    "method must be 'collocation' or 'shooting', got {other:?}"
                ));
            }
        };
        if !matches!(magnus_order, 4 | 6) {
            return err(format!("magnus_order must be 4 or 6, got {magnus_order}"));
        }
        let omitted_equation = match omitted_equation {
            "nearest-base" => "nearest-base",
            "nearest-tip" => "nearest-tip",
            other => {
                return err(format!(
                    "omitted_equation must be 'nearest-base' or 'nearest-tip', got {other:?}"
                ));
            }
        };
        let integrator = match integrator {
            "dp45" => "dp45",
            "rk4" => "rk4",
            "ab4" => "ab4",
            other => {
                return err(format!(
                    "integrator must be 'dp45', 'rk4' or 'ab4', got {other:?}"
                ));
            }
        };
        if max_iterations == 0 {
            return err("max_iterations must be at least 1, got 0".into());
        }
        if method == "collocation" && (step.is_some() || tolerance.is_some()) {
            return err("step and tolerance apply to method='shooting' only".into());
        }
        if integrator == "dp45" && step.is_some() {
            return err(format!("step={step:?} applies to rk4 and ab4, not dp45"));
        }
        if integrator != "dp45" && tolerance.is_some() {
            return err(format!("tolerance={tolerance:?} applies to dp45 only"));
        }
        if let Some(h) = step {
            if !(h.is_finite() && h > 0.0) || rod.rod.length() / h > 1e7 {
                return err(format!(
                    "step must be finite, > 0 and give at most 1e7 steps, got {h}"
                ));
            }
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return err(format!("tolerance must be finite and > 0, got {t}"));
            }
        }
        let settings = Settings {
            method,
            nodes,
            magnus_order,
            omitted_equation,
            integrator,
            step,
            tolerance,
            max_iterations,
            stability_check,
        };
        let engine = Engine::build(&settings, &rod.rod).map_err(|e| model_error(&e))?;
        Ok(Self {
            rod,
            settings,
            engine,
        })
    }

    /// The rod.
    #[getter]
    fn rod(&self) -> PyRod {
        self.rod.clone()
    }

    /// The current unknowns (solver-specific layout), a copy.
    #[getter]
    fn unknowns(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let u = match &self.engine {
            Engine::Collocation(c) => c.unknowns().to_vec(),
            Engine::Shooting(s) => s.unknowns().to_vec(),
        };
        let n = u.len();
        to_numpy(py, u, &[n])
    }

    /// Makes the straight (unloaded) rod the current state.
    fn reset(&mut self) {
        self.engine.solver().reset();
    }

    /// Solves for the world-frame tip `force` (N) and `moment` (N m), warm-started from the
    /// current state; samples the solution at the arc lengths `at` and computes the tip
    /// compliance when `compliance` names a method. Raises `ConvergenceError` if it fails.
    #[pyo3(signature = (force=None, moment=None, *, at=None, compliance=None))]
    fn solve(
        &mut self,
        py: Python<'_>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        at: Option<&Bound<'_, PyAny>>,
        compliance: Option<&str>,
    ) -> PyResult<PyRodResult> {
        let f = vec3(force, "force")?.unwrap_or_else(Vector3::zeros);
        let l = vec3(moment, "moment")?.unwrap_or_else(Vector3::zeros);
        let w = Wrench::new(f, l);
        let at = match at {
            Some(a) => {
                let a = Array::extract(a, "at")?;
                if a.shape.len() != 1 {
                    return Err(PyValueError::new_err(
                        "at must be a 1-D array of arc lengths",
                    ));
                }
                for &s in &a.data {
                    self.rod
                        .rod
                        .check_arc_length(s)
                        .map_err(|e| model_error(&e))?;
                }
                Some(a.data)
            }
            None => None,
        };
        let kind = compliance_kind(compliance, &self.settings)?;
        let engine = &mut self.engine;
        let rod = &self.rod.rod;
        let stability_check = self.settings.stability_check;
        let outcome = py.detach(|| -> Result<_, Failure> {
            let stats = engine.solver().solve(&w).map_err(Failure::Solve)?;
            let model = RodModel::new(rod.clone());
            let (c, mut stability) = match kind {
                None => (None, None),
                Some(kind) => {
                    let mut js = match kind {
                        ComplianceKind::Method(_) => {
                            let mut js = JacobianSolver::new(&model, JacobianOptions::default())
                                .map_err(Failure::Model)?;
                            js.set_stability_test(stability_check);
                            Some(js)
                        }
                        ComplianceKind::Ift => None,
                    };
                    let (c, st) = self::compliance(engine, kind, js.as_mut(), &w)?;
                    (Some(c), st)
                }
            };
            if stability_check && stability.is_none() {
                let mut test = RodStability::new(&model).map_err(Failure::Model)?;
                stability = Some(test.test(engine.solver(), &w).map_err(Failure::Solve)?);
            }
            let samples = match &at {
                Some(s) => Some(engine.solver().samples(s).map_err(Failure::Model)?),
                None => None,
            };
            Ok((stats, c, stability, samples))
        });
        let (stats, c, stability, samples) = outcome.map_err(|e| {
            // A failed solve leaves the last iterate; start the next one from the straight rod.
            self.engine.solver().reset();
            e.to_py(py)
        })?;
        let mut pose = Vec::with_capacity(16);
        push_pose(&mut pose, &self.engine.solver().world_from_tip());
        let samples = match samples {
            None => None,
            Some(samples) => {
                let k = samples.len();
                let (mut s, mut p, mut u, mut m, mut n) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
                for x in &samples {
                    s.push(x.s);
                    push_pose(&mut p, &x.world_from_body);
                    u.extend_from_slice(x.curvature.as_slice());
                    m.extend_from_slice(x.internal_moment.as_slice());
                    n.extend_from_slice(x.internal_force.as_slice());
                }
                let d = PyDict::new(py);
                d.set_item("s", to_numpy(py, s, &[k])?)?;
                d.set_item("pose", to_numpy(py, p, &[k, 4, 4])?)?;
                d.set_item("curvature", to_numpy(py, u, &[k, 3])?)?;
                d.set_item("internal_moment", to_numpy(py, m, &[k, 3])?)?;
                d.set_item("internal_force", to_numpy(py, n, &[k, 3])?)?;
                Some(d.into_any().unbind())
            }
        };
        let compliance = match c {
            Some(c) => {
                let mut v = Vec::with_capacity(36);
                push_rows(&mut v, &c);
                Some(to_numpy(py, v, &[6, 6])?)
            }
            None => None,
        };
        PyRodResult::new(py, &stats, pose, samples, compliance, stability.as_ref())
    }

    /// Solves the loads `forces` (B, 3) and `moments` (B, 3) (either may be (3,) or None,
    /// broadcast), each warm-started from the previous row's solution as `rod batch` does.
    /// `threads` contiguous chunks run in parallel, each starting from the straight rod (so
    /// results depend on the thread count only through where the warm starts restart).
    /// A failed row is data: NaN, `converged` False, its `reason`, and the next row starts from
    /// the straight rod. Returns a dict of numpy arrays (batch axis first).
    #[pyo3(signature = (forces=None, moments=None, *, compliance=None, threads=None))]
    fn solve_many(
        &self,
        py: Python<'_>,
        forces: Option<&Bound<'_, PyAny>>,
        moments: Option<&Bound<'_, PyAny>>,
        compliance: Option<&str>,
        threads: Option<usize>,
    ) -> PyResult<Py<PyDict>> {
        let kind = compliance_kind(compliance, &self.settings)?;
        let threads = thread_count(threads)?;
        let batch = |o: Option<&Bound<'_, PyAny>>| -> PyResult<Option<usize>> {
            Ok(match o {
                Some(o) => {
                    let a = Array::extract(o, "forces/moments")?;
                    (a.shape.len() == 2).then(|| a.shape[0])
                }
                None => None,
            })
        };
        let rows = match (batch(forces)?, batch(moments)?) {
            (Some(a), Some(b)) if a != b => {
                return Err(PyValueError::new_err(format!(
                    "forces has {a} rows but moments has {b}"
                )));
            }
            (Some(a), _) | (None, Some(a)) => a,
            (None, None) => {
                return Err(PyValueError::new_err(
                    "solve_many needs forces or moments of shape (B, 3)",
                ));
            }
        };
        let f = match forces {
            Some(o) => Array::rows(o, "forces", 3, Some(rows))?,
            None => vec![0.0; 3 * rows],
        };
        let l = match moments {
            Some(o) => Array::rows(o, "moments", 3, Some(rows))?,
            None => vec![0.0; 3 * rows],
        };
        let loads: Vec<Wrench> = (0..rows)
            .map(|i| {
                Wrench::new(
                    Vector3::from_column_slice(&f[3 * i..3 * i + 3]),
                    Vector3::from_column_slice(&l[3 * i..3 * i + 3]),
                )
            })
            .collect();
        let settings = &self.settings;
        let rod = &self.rod.rod;
        let chunks = py.detach(|| {
            run_chunks(rows, threads, |range| {
                solve_rod_chunk(settings, rod, kind, &loads[range])
            })
        })?;
        let mut all = RodChunk::default();
        for c in chunks {
            let c = c.map_err(|e| model_error(&e))?;
            all.pose.extend(c.pose);
            all.compliance.extend(c.compliance);
            all.converged.extend(c.converged);
            all.iterations.extend(c.iterations);
            all.residual.extend(c.residual);
            all.continuation.extend(c.continuation);
            all.reason.extend(c.reason);
            all.stable.extend(c.stable);
            all.margin.extend(c.margin);
        }
        let d = PyDict::new(py);
        d.set_item("tip_pose", to_numpy(py, all.pose, &[rows, 4, 4])?)?;
        if kind.is_some() {
            d.set_item("compliance", to_numpy(py, all.compliance, &[rows, 6, 6])?)?;
        }
        d.set_item("converged", bools_to_numpy(py, all.converged, &[rows])?)?;
        d.set_item("iterations", ints_to_numpy(py, all.iterations, &[rows])?)?;
        d.set_item("residual", to_numpy(py, all.residual, &[rows])?)?;
        d.set_item(
            "continuation_steps",
            ints_to_numpy(py, all.continuation, &[rows])?,
        )?;
        d.set_item("reason", all.reason)?;
        if self.settings.stability_check {
            d.set_item("stable", to_numpy(py, all.stable, &[rows])?)?;
            d.set_item("stability_margin", to_numpy(py, all.margin, &[rows])?)?;
        }
        Ok(d.unbind())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let s = &self.settings;
        let cls = py.get_type::<PyRodSolver>();
        let args = (self.rod.clone(), s.method).into_pyobject(py)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("nodes", s.nodes)?;
        kwargs.set_item("magnus_order", s.magnus_order)?;
        kwargs.set_item("omitted_equation", s.omitted_equation)?;
        kwargs.set_item("integrator", s.integrator)?;
        kwargs.set_item("step", s.step)?;
        kwargs.set_item("tolerance", s.tolerance)?;
        kwargs.set_item("max_iterations", s.max_iterations)?;
        kwargs.set_item("stability_check", s.stability_check)?;
        let f = py.import("cosserat._core")?.getattr("_construct")?;
        PyTuple::new(
            py,
            [
                f.into_any(),
                (cls, args, kwargs).into_pyobject(py)?.into_any(),
            ],
        )
    }

    fn __repr__(&self) -> String {
        let s = &self.settings;
        if s.method == "collocation" {
            format!(
                "RodSolver(method='collocation', nodes={}, magnus_order={})",
                s.nodes, s.magnus_order
            )
        } else {
            format!(
                "RodSolver(method='shooting', integrator={:?}, step={}, tolerance={})",
                s.integrator,
                s.step.map_or("None".into(), |h| h.to_string()),
                s.tolerance.map_or("None".into(), |t| format!("{t:e}"))
            )
        }
    }
}

/// One chunk of a rod batch.
#[derive(Default)]
struct RodChunk {
    pose: Vec<f64>,
    compliance: Vec<f64>,
    converged: Vec<bool>,
    iterations: Vec<i64>,
    residual: Vec<f64>,
    continuation: Vec<i64>,
    reason: Vec<String>,
    /// 1.0 stable, 0.0 unstable, NaN: not tested (or failed).
    stable: Vec<f64>,
    margin: Vec<f64>,
}

fn solve_rod_chunk(
    settings: &Settings,
    rod: &CoreRod,
    kind: Option<ComplianceKind>,
    loads: &[Wrench],
) -> Result<RodChunk, ModelError> {
    let mut engine = Engine::build(settings, rod)?;
    let model = RodModel::new(rod.clone());
    let mut js = match kind {
        Some(ComplianceKind::Method(_)) => {
            let mut js = JacobianSolver::new(&model, JacobianOptions::default())?;
            js.set_stability_test(settings.stability_check);
            Some(js)
        }
        _ => None,
    };
    let mut test = if settings.stability_check {
        Some(RodStability::new(&model)?)
    } else {
        None
    };
    let mut out = RodChunk::default();
    for w in loads {
        let result = engine
            .solver()
            .solve(w)
            .map_err(Failure::Solve)
            .and_then(|stats| {
                let (c, mut st) = match kind {
                    Some(k) => {
                        let (c, st) = compliance(&mut engine, k, js.as_mut(), w)?;
                        (Some(c), st)
                    }
                    None => (None, None),
                };
                if let (Some(test), None) = (test.as_mut(), st) {
                    st = Some(test.test(engine.solver(), w).map_err(Failure::Solve)?);
                }
                Ok((stats, c, st))
            });
        match result {
            Ok((stats, c, st)) => {
                out.stable.push(verdict(st.as_ref()));
                out.margin.push(st.map_or(f64::NAN, |st| st.margin));
                push_pose(&mut out.pose, &engine.solver().world_from_tip());
                if let Some(c) = c {
                    push_rows(&mut out.compliance, &c);
                }
                out.converged.push(true);
                out.iterations.push(stats.iterations as i64);
                out.residual.push(stats.residual_norm);
                out.continuation.push(stats.continuation_steps as i64);
                out.reason.push(String::new());
            }
            Err(e) => {
                out.pose.extend_from_slice(&[f64::NAN; 16]);
                if kind.is_some() {
                    out.compliance.extend_from_slice(&[f64::NAN; 36]);
                }
                let (iterations, residual) = match &e {
                    Failure::Solve(CoreSolveError::DidNotConverge {
                        iterations,
                        residual_norm,
                        ..
                    }) => (*iterations as i64, *residual_norm),
                    _ => (0, f64::NAN),
                };
                out.converged.push(false);
                out.stable.push(f64::NAN);
                out.margin.push(f64::NAN);
                out.iterations.push(iterations);
                out.residual.push(residual);
                out.continuation.push(0);
                out.reason.push(e.message());
                // As `rod batch`: the next row starts from the straight rod.
                engine.solver().reset();
            }
        }
    }
    Ok(out)
}

/// The result of one rod solve.
#[pyclass(module = "cosserat", name = "RodResult", frozen)]
pub struct PyRodResult {
    /// The tip frame `world_from_tip` as a 4 × 4 matrix.
    #[pyo3(get)]
    tip_pose: Py<PyAny>,
    /// Whether the residual tolerance was met.
    #[pyo3(get)]
    converged: bool,
    /// Why the iteration stopped.
    #[pyo3(get)]
    termination: String,
    /// Newton/LM iterations, over all attempts.
    #[pyo3(get)]
    iterations: usize,
    /// Scaled residual norm at the solution.
    #[pyo3(get)]
    residual_norm: f64,
    /// Residual evaluations.
    #[pyo3(get)]
    residual_evaluations: usize,
    /// Jacobian evaluations.
    #[pyo3(get)]
    jacobian_evaluations: usize,
    /// Equal load steps taken from the previous state.
    #[pyo3(get)]
    load_steps: usize,
    /// Load-continuation steps of the fallback from the straight rod (0: none needed).
    #[pyo3(get)]
    continuation_steps: usize,
    /// Collocation only: whether a Magnus step exceeded the convergence bound.
    #[pyo3(get)]
    magnus_bound_warning: bool,
    /// At the requested arc lengths: dict of `s` (K,), `pose` (K, 4, 4), `curvature` (K, 3),
    /// `internal_moment` (K, 3), `internal_force` (K, 3); None when no `at` was given.
    #[pyo3(get)]
    samples: Option<Py<PyAny>>,
    /// The tip compliance (6, 6), rows `[v; ω]`, columns `[f; l]`; None unless asked for.
    #[pyo3(get)]
    compliance: Option<Py<PyAny>>,
    /// The elastic-stability test (conjugate points along s): False means unstable (under a
    /// tip moment, which is not conservative: past a divergence); None with
    /// `stability_check=False`.
    #[pyo3(get)]
    stable: Option<bool>,
    /// `min_s det B_u(s) / det B_u(0)`, negative past a conjugate point (positive ⟺ stable);
    /// None with `stability_check=False`.
    #[pyo3(get)]
    stability_margin: Option<f64>,
}

impl PyRodResult {
    fn new(
        py: Python<'_>,
        stats: &SolveStats,
        pose: Vec<f64>,
        samples: Option<Py<PyAny>>,
        compliance: Option<Py<PyAny>>,
        stability: Option<&Stability>,
    ) -> PyResult<Self> {
        Ok(Self {
            tip_pose: to_numpy(py, pose, &[4, 4])?,
            converged: stats.termination.converged(),
            termination: stats.termination.to_string(),
            iterations: stats.iterations,
            residual_norm: stats.residual_norm,
            residual_evaluations: stats.residual_evaluations,
            jacobian_evaluations: stats.jacobian_evaluations,
            load_steps: stats.load_steps,
            continuation_steps: stats.continuation_steps,
            magnus_bound_warning: stats.magnus_bound.is_some(),
            samples,
            compliance,
            stable: stability.map(|s| s.stable),
            stability_margin: stability.map(|s| s.margin),
        })
    }
}

#[pymethods]
impl PyRodResult {
    fn __repr__(&self) -> String {
        format!(
            "RodResult(converged={}, iterations={}, residual_norm={:.3e}, stable={})",
            py_bool(self.converged),
            self.iterations,
            self.residual_norm,
            self.stable.map_or("None", py_bool)
        )
    }
}
