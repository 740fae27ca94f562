//! Single rods: the model (`Rod`), scenario files (`Scenario`), the solver (`RodSolver`) and its
//! results.

use crate::batch::{self, RowError, Rows, Table};
use crate::convert::{
    Array, chain, compliance_error, construct, file_error, model_error, one_of, push_pose,
    solve_error, to_numpy,
};
use crate::result::{PySolveResult, Solved};
use crate::vocabulary::{Method, arc_lengths, load, load_rows, loads, method};
use cosserat::jacobian::{JacobianOptions, JacobianSolver, RodModel, RodStability, Stability};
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

/// Why a solve (or its compliance) failed.
enum Failure {
    Solve(CoreSolveError),
    Compliance(ComplianceError),
    Model(ModelError),
}

impl Failure {
    fn to_py(&self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Solve(e) => solve_error(py, e),
            Failure::Compliance(e) => compliance_error(e),
            Failure::Model(e) => model_error(e),
        }
    }

    fn row(self) -> RowError {
        match self {
            Failure::Solve(e) => RowError::new(chain(&e), Some(&e)),
            Failure::Compliance(e) => RowError::new(format!("compliance: {}", chain(&e)), None),
            Failure::Model(e) => RowError::new(e.to_string(), None),
        }
    }
}

/// A solve's passes after the rod solver's: the compliance by `method` (the model form's
/// solver seeded with the rod's u(0) for the Jacobian paper's methods) and the stability test
/// where that did not run it.
struct Passes<'m> {
    method: Option<Method>,
    js: Option<JacobianSolver<'m, RodModel>>,
    test: Option<RodStability<'m>>,
}

/// A solved rod: statistics, compliance, stability.
type Outcome = (SolveStats, Option<Matrix6<f64>>, Option<Stability>);

impl<'m> Passes<'m> {
    fn new(
        model: &'m RodModel,
        method: Option<Method>,
        stability: bool,
    ) -> Result<Self, ModelError> {
        let js = match method {
            Some(Method::Core(_)) => {
                let mut js = JacobianSolver::new(model, JacobianOptions::default())?;
                js.set_stability_test(stability);
                Some(js)
            }
            _ => None,
        };
        let test = stability.then(|| RodStability::new(model)).transpose()?;
        Ok(Self { method, js, test })
    }

    /// Solves `w` warm from `engine`'s state, then the passes.
    fn solve(&mut self, engine: &mut Engine, w: &Wrench) -> Result<Outcome, Failure> {
        let stats = engine.solver().solve(w).map_err(Failure::Solve)?;
        let (c, mut stability) = match (self.method, &mut *engine, self.js.as_mut()) {
            (None, _, _) => (None, None),
            (Some(Method::Ift), Engine::Collocation(c), _) => {
                (Some(c.compliance().map_err(Failure::Compliance)?), None)
            }
            (Some(Method::Core(m)), engine, Some(js)) => {
                // The rod solution's base curvature seeds the model form's shooting unknowns,
                // so its BVP solve is a short polish (as the CLI's --compliance).
                let u0 = engine.solver().sample(0.0).map_err(Failure::Model)?;
                js.set_unknowns(u0.curvature.as_slice())
                    .map_err(Failure::Model)?;
                js.solve(&[0.0; 6], w).map_err(Failure::Solve)?;
                let r = js
                    .jacobian_at_solution(m, &[0.0; 6], w)
                    .map_err(Failure::Solve)?;
                (Some(r.tip.compliance), r.stability)
            }
            _ => {
                return Err(Failure::Model(ModelError::InvalidOption {
                    name: "compliance",
                    value: f64::NAN,
                    requirement: "ift with collocation, or dp / ivp-fd / bvp-fd",
                }));
            }
        };
        if let (Some(test), None) = (self.test.as_mut(), stability) {
            stability = Some(test.test(engine.solver(), w).map_err(Failure::Solve)?);
        }
        Ok((stats, c, stability))
    }
}

/// The current unknowns of `engine` (solver-specific layout).
fn unknowns(engine: &Engine) -> &[f64] {
    match engine {
        Engine::Collocation(c) => c.unknowns(),
        Engine::Shooting(s) => s.unknowns(),
    }
}

/// `new` if given, else `old` (the older spelling of the keyword), not both.
fn renamed<'a, 'py>(
    new: Option<&'a Bound<'py, PyAny>>,
    old: Option<&'a Bound<'py, PyAny>>,
    (new_name, old_name): (&str, &str),
) -> PyResult<Option<&'a Bound<'py, PyAny>>> {
    match (new, old) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(format!(
            "give {new_name} (or its older spelling {old_name}), not both"
        ))),
        (n, o) => Ok(n.or(o)),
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

impl PyRodSolver {
    /// The `compliance` keyword ('ift' needs collocation).
    fn method(&self, name: Option<&str>) -> PyResult<Option<Method>> {
        let m = method("compliance", name, true)?;
        if m == Some(Method::Ift) && self.settings.method != "collocation" {
            return Err(PyValueError::new_err(
                "compliance='ift' needs method='collocation'",
            ));
        }
        Ok(m)
    }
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
        let method = one_of("method", method, &["collocation", "shooting"])?;
        if !matches!(magnus_order, 4 | 6) {
            return err(format!("magnus_order must be 4 or 6, got {magnus_order}"));
        }
        let omitted = ["nearest-base", "nearest-tip"];
        let omitted_equation = one_of("omitted_equation", omitted_equation, &omitted)?;
        let integrator = one_of("integrator", integrator, &["dp45", "rk4", "ab4"])?;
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
        if let Some(h) = step.filter(|&h| !(h.is_finite() && h > 0.0) || rod.rod.length() / h > 1e7)
        {
            return err(format!(
                "step must be finite, > 0 and give at most 1e7 steps, got {h}"
            ));
        }
        if let Some(t) = tolerance.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return err(format!("tolerance must be finite and > 0, got {t}"));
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
        let u = unknowns(&self.engine);
        to_numpy(py, u.to_vec(), &[u.len()])
    }

    /// Makes the straight (unloaded) rod the current state.
    fn reset(&mut self) {
        self.engine.solver().reset();
    }

    /// Solves for the world-frame tip `force` (N) and `moment` (N m) (or the six-vector
    /// `wrench`), from the current state (`warm`) or the straight rod; samples the solution at
    /// the arc lengths `at` and computes the tip compliance when `compliance` names a method.
    /// Raises `ConvergenceError` if it fails.
    #[pyo3(signature = (force=None, moment=None, *, wrench=None, compliance=None, at=None,
        warm=true))]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        compliance: Option<&str>,
        at: Option<&Bound<'_, PyAny>>,
        warm: bool,
    ) -> PyResult<Py<PyRodResult>> {
        let w = load(force, moment, wrench)?;
        let rod = &self.rod.rod;
        let at = arc_lengths(at, |s| rod.check_arc_length(s).map_err(|e| model_error(&e)))?;
        let method = self.method(compliance)?;
        let (engine, stability) = (&mut self.engine, self.settings.stability_check);
        if !warm {
            engine.solver().reset();
        }
        let outcome = py.detach(|| -> Result<_, Failure> {
            let model = RodModel::new(rod.clone());
            let mut passes = Passes::new(&model, method, stability).map_err(Failure::Model)?;
            let outcome = passes.solve(engine, &w)?;
            let samples = engine.solver().samples(&at).map_err(Failure::Model)?;
            Ok((outcome, samples))
        });
        let ((stats, c, stability), samples) = outcome.map_err(|e| {
            // A failed solve leaves the last iterate; start the next one from the straight rod.
            self.engine.solver().reset();
            e.to_py(py)
        })?;
        let samples = (!samples.is_empty()).then(|| {
            let mut t = Table::default()
                .f64("s", &[])
                .f64("pose", &[4, 4])
                .f64("curvature", &[3])
                .f64("internal_moment", &[3])
                .f64("internal_force", &[3]);
            for x in &samples {
                t.put("s", &[x.s]);
                t.put_pose("pose", &x.world_from_body);
                t.put("curvature", x.curvature.as_slice());
                t.put("internal_moment", x.internal_moment.as_slice());
                t.put("internal_force", x.internal_force.as_slice());
                t.end_row(String::new());
            }
            t
        });
        let sub = PyRodResult {
            residual_evaluations: stats.residual_evaluations,
            jacobian_evaluations: stats.jacobian_evaluations,
            load_steps: stats.load_steps,
            continuation_steps: stats.continuation_steps,
            magnus_bound_warning: stats.magnus_bound.is_some(),
        };
        let world_from_tip = self.engine.solver().world_from_tip();
        Solved {
            world_from_tip: &world_from_tip,
            termination: (stats.termination.converged(), stats.termination.to_string()),
            iterations: stats.iterations,
            residual_norm: stats.residual_norm,
            stability: stability.as_ref(),
            unknowns: unknowns(&self.engine),
            compliance: c.as_ref(),
            samples,
        }
        .into_py(py, sub)
    }

    /// Solves the loads `force` (B, 3) and `moment` (B, 3) (either may be (3,) or None,
    /// broadcast; or the six-vector `wrench` (B, 6)), with the compliance by `compliance`, each
    /// row warm-started from the previous row's solution (`warm`) as `rod batch` does, or from
    /// the straight rod; a row that fails warm is retried once from the straight rod.
    /// `threads` contiguous chunks run in parallel, each starting from the straight rod (so
    /// results depend on the thread count only through where the warm starts restart). A row
    /// that still fails is data: NaN, `converged` False, its `reason`, and the next row starts
    /// from the straight rod. Returns a dict of numpy arrays (batch axis first). `forces` and
    /// `moments` are the older spellings of `force` and `moment`.
    #[pyo3(signature = (force=None, moment=None, *, wrench=None, compliance=None, warm=true,
        threads=None, forces=None, moments=None))]
    #[allow(clippy::too_many_arguments)]
    fn solve_many(
        &self,
        py: Python<'_>,
        force: Option<&Bound<'_, PyAny>>,
        moment: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        compliance: Option<&str>,
        warm: bool,
        threads: Option<usize>,
        forces: Option<&Bound<'_, PyAny>>,
        moments: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyDict>> {
        let force = renamed(force, forces, ("force", "forces"))?;
        let moment = renamed(moment, moments, ("moment", "moments"))?;
        let method = self.method(compliance)?;
        let rows = load_rows(force, moment, wrench)?;
        let w = loads(force, moment, wrench, Some(rows))?;
        let (settings, rod) = (&self.settings, &self.rod.rod);
        let width = unknowns(&self.engine).len();
        let columns = Table::batch(None, method.is_some(), width).i64("continuation_steps");
        let chunk = |range, out: &mut Table| -> Result<(), ModelError> {
            let model = RodModel::new(rod.clone());
            let mut rows = RodRows {
                engine: Engine::build(settings, rod)?,
                passes: Passes::new(&model, method, settings.stability_check)?,
                w: &w,
            };
            batch::solve_rows(&mut rows, range, warm, out);
            Ok(())
        };
        batch::run(py, columns, rows, threads, chunk, |_, e| model_error(e))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let s = &self.settings;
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
        construct(py.get_type::<PyRodSolver>().into_any(), args, kwargs)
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

/// A chunk of a rod batch: its solver, passes and the rows' loads.
struct RodRows<'a, 'm> {
    engine: Engine,
    passes: Passes<'m>,
    w: &'a [Wrench],
}

impl Rows for RodRows<'_, '_> {
    fn reset(&mut self) {
        self.engine.solver().reset();
    }

    fn solve(&mut self, i: usize, table: &mut Table) -> Result<(), RowError> {
        let (stats, c, stability) = self
            .passes
            .solve(&mut self.engine, &self.w[i])
            .map_err(Failure::row)?;
        table.put_solution(
            &self.engine.solver().world_from_tip(),
            stats.iterations,
            stats.residual_norm,
            stability.as_ref(),
            unknowns(&self.engine),
        );
        table.put_int("continuation_steps", stats.continuation_steps);
        if let Some(c) = c {
            table.put_matrix("compliance", &c);
        }
        Ok(())
    }
}

/// The result of one rod solve (a `SolveResult`; `unknowns` in the solver's layout, `samples`
/// with `curvature`, `internal_moment` and `internal_force` (K, 3)).
#[pyclass(module = "cosserat", name = "RodResult", extends = PySolveResult, frozen)]
pub struct PyRodResult {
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
}
