//! Concentric-tube robots: `Tube`, `CtrRobot` (the model), `CtrSolver` (options and the last
//! solution) and its results.

use crate::batch::{RobotBatch, RobotSolver, Table};
use crate::convert::{Array, construct, ctr_error, file_error, to_numpy, value_error};
use crate::result::{PyRobotResult, Solved, tip_jacobians};
use crate::vocabulary::{Shooting, arc_lengths, jacobian_method, load, within};
use cosserat::ctr::{
    CtrError, CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolver, Tube, table2_configurations,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// `PyTube` from the tube's fields, each a constructor keyword and a getter with its doc (one
/// list, so the class, its pickling and its repr cannot disagree).
macro_rules! tube_class {
    ($($(#[doc = $doc:literal])* $field:ident,)*) => {
        /// One tube of a concentric-tube robot (SI units; tube 1 is the innermost).
        #[pyclass(module = "cosserat", name = "Tube", frozen, from_py_object)]
        #[derive(Clone, Copy)]
        pub struct PyTube {
            pub tube: Tube,
        }

        #[pymethods]
        impl PyTube {
            #[new]
            #[pyo3(signature = (*, $($field),*))]
            fn new($($field: f64),*) -> Self {
                // Validated with the robot (CtrRobot), which knows the tube's number.
                Self { tube: Tube { $($field),* } }
            }

            $($(#[doc = $doc])* #[getter] fn $field(&self) -> f64 { self.tube.$field })*

            /// Ls + Lc (m).
            #[getter]
            fn length(&self) -> f64 {
                self.tube.length()
            }

            fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
                let kwargs = PyDict::new(py);
                $(kwargs.set_item(stringify!($field), self.tube.$field)?;)*
                construct(py.get_type::<Self>().into_any(), PyTuple::empty(py), kwargs)
            }

            fn __repr__(&self) -> String {
                let fields = [$(format!("{}={}", stringify!($field), self.tube.$field)),*];
                format!("Tube({})", fields.join(", "))
            }
        }
    };
}

tube_class! {
    /// Inner diameter (m).
    inner_diameter,
    /// Outer diameter (m).
    outer_diameter,
    /// Straight length Ls (m).
    straight_length,
    /// Curved length Lc (m).
    curved_length,
    /// Precurvature κ (1/m) about the tube's own x axis.
    curvature,
    /// Young's modulus E (Pa).
    youngs_modulus,
    /// Shear modulus G (Pa).
    shear_modulus,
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

#[pymethods]
impl PyCtrRobot {
    #[new]
    #[pyo3(signature = (tubes, name="ctr"))]
    fn new(tubes: Vec<PyTube>, name: &str) -> PyResult<Self> {
        let robot = CtrRobot::new(tubes.iter().map(|t| t.tube).collect()).map_err(value_error)?;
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
        self.robot.validate_configuration(&q).map_err(value_error)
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
        to_numpy(py, ok, &[b])
    }

    /// `count` evenly spread valid configurations (the deterministic Halton set of the Jacobian
    /// paper's Table II study), (count, 2n).
    fn sample_configurations(&self, py: Python<'_>, count: usize) -> PyResult<Py<PyAny>> {
        let qs = table2_configurations(&self.robot, count).map_err(value_error)?;
        let w = self.robot.actuator_count();
        to_numpy(py, qs.concat(), &[count, w])
    }

    /// Tube 1's tip arc length `β₁ + L₁` (m) of configuration `q`.
    fn tip_arc_length(&self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = Array::vector(q, "q", self.robot.actuator_count())?;
        self.robot.validate_configuration(&q).map_err(value_error)?;
        self.robot.tip_arc_length(&q).map_err(value_error)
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

/// Default fixed step (m) and adaptive tolerance: the library's (the CLI's too), not copies.
const DEFAULT_STEP: f64 = CtrOptions::DEFAULT_STEP;
const DEFAULT_TOLERANCE: f64 = CtrOptions::DEFAULT_TOLERANCE;

/// A solver of a concentric-tube robot: shooting with warm starts, the spatial Jacobian `J^s`
/// and compliance `C^s` by derivative propagation or finite differences, and the stability
/// test. Holds its options and the last solution (the next solve's initial guess).
#[pyclass(module = "cosserat", name = "CtrSolver")]
pub struct PyCtrSolver {
    robot: PyCtrRobot,
    settings: Shooting,
    options: CtrOptions,
    /// The last single solve's unknowns (None: start from the straight robot).
    unknowns: Option<Vec<f64>>,
}

#[pymethods]
impl PyCtrSolver {
    #[new]
    #[pyo3(signature = (robot, *, integrator="dp45", step=None, tolerance=None,
        residual_tolerance=None, max_iterations=50, stability_check=true))]
    fn new(
        robot: PyCtrRobot,
        integrator: &str,
        step: Option<f64>,
        tolerance: Option<f64>,
        residual_tolerance: Option<f64>,
        max_iterations: usize,
        stability_check: bool,
    ) -> PyResult<Self> {
        let settings = Shooting::new(
            integrator,
            step,
            tolerance,
            residual_tolerance.unwrap_or(CtrOptions::default().newton.residual_tolerance),
            max_iterations,
            stability_check,
            (DEFAULT_STEP, DEFAULT_TOLERANCE),
        )?;
        let options: CtrOptions = settings.options();
        // Validates the options once, here.
        let model = CtrModel::new(robot.robot.clone());
        CtrSolver::new(&model, options.clone()).map_err(value_error)?;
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
        let u = self.unknowns.as_ref();
        u.map(|u| to_numpy(py, u.clone(), &[u.len()])).transpose()
    }

    /// Forgets the last solution: the next solve starts from the straight, torsion-free robot.
    fn reset(&mut self) {
        self.unknowns = None;
    }

    /// Solves configuration `q` (2n,) under the world-frame tip `force` (3,) and `moment` (3,)
    /// (or the six-vector `wrench` `[f; l]`), from the last solution (`warm`) or the straight
    /// robot, with `J^s`, `C^s` and `∂p/∂q` by `jacobian` ('dp', 'ivp-fd', 'bvp-fd' or None)
    /// and the shape at the arc lengths `at`. Raises `ConvergenceError` if the solve fails,
    /// `ValueError` for invalid input.
    #[pyo3(
        signature = (q, wrench=None, *, force=None, moment=None, jacobian=Some("dp"), at=None,
            warm=true),
        text_signature = "(self, q, wrench=None, *, force=None, moment=None, jacobian='dp', at=None, warm=True)"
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
        warm: bool,
    ) -> PyResult<Py<PyCtrResult>> {
        let robot = &self.robot.robot;
        let n = robot.tube_count();
        let q = Array::vector(q, "q", 2 * n)?;
        robot.validate_configuration(&q).map_err(value_error)?;
        let w = load(force, moment, wrench)?;
        let method = jacobian_method(jacobian)?;
        let tip = robot.tip_arc_length(&q).map_err(value_error)?;
        let at = arc_lengths(at, |s| within(s, tip, " (the tip of tube 1)"))?;
        let mut options = self.options.clone();
        if method.is_some() {
            options.arc_lengths = at.clone();
        }
        let start = self.unknowns.take().filter(|_| warm);
        let outcome = py.detach(|| -> Result<_, CtrError> {
            let model = CtrModel::new(robot.clone());
            let mut solver = CtrSolver::new(&model, options)?;
            if let Some(u) = &start {
                solver.set_unknowns(u)?;
            }
            let mut out = CtrJacobians::empty();
            let computed = solver.solve_robot(method, &q, &w, &mut out)?;
            let shape = if at.is_empty() {
                Vec::new()
            } else {
                solver.shape(&q, &w, &at)?
            };
            Ok((out, computed, shape))
        });
        let (out, computed, shape) = outcome.map_err(|e| ctr_error(py, &e))?;
        let (s, sens) = (&out.solution, computed.then_some(&out.sensitivities));
        self.unknowns = Some(s.unknowns.clone());
        let samples = (!shape.is_empty()).then(|| {
            let mut t = Table::default()
                .f64("s", &[])
                .f64("pose", &[4, 4])
                .f64("curvature", &[3])
                .f64("angles", &[n])
                .f64("torsions", &[n])
                .bool("present", &[n]);
            if sens.is_some() {
                t = t.f64("jacobian", &[6, 2 * n]).f64("compliance", &[6, 6]);
            }
            for (k, x) in shape.iter().enumerate() {
                t.put("s", &[x.s]);
                t.put_pose("pose", &x.world_from_body);
                t.put("curvature", x.curvature.as_slice());
                t.put("angles", &x.angles);
                t.put("torsions", &x.torsions);
                t.put_bools("present", &x.present);
                if let Some(p) = sens.and_then(|x| x.samples.get(k)) {
                    t.put_matrix("jacobian", &p.jacobian);
                    t.put_matrix("compliance", &p.compliance);
                }
                t.end_row(String::new());
            }
            t
        });
        let (jacobian, position_jacobian) = tip_jacobians(py, sens)?;
        let sub = PyCtrResult {
            jacobian,
            position_jacobian,
        };
        Solved::robot_into_py(py, s, sens, samples, sub)
    }

    /// Solves a batch: configurations `q` (B, 2n) under `force` and `moment` ((B, 3) or (3,))
    /// or `wrench` ((B, 6) or (6,)), with `J^s` and `C^s` by `jacobian`. With `warm=True` each
    /// row starts from the previous row's solution; `threads` (None: all cores) contiguous
    /// chunks run in parallel in a pool made for this call, each chunk starting from the
    /// straight robot — so results depend on the thread count only through where the warm
    /// starts restart. Where the robot has several equilibria for a configuration (snapping), a
    /// restart may land on another branch than the one a warm trajectory followed; use
    /// `threads=1` (or `warm=False`) where the branch matters. `warm=False` solves every row
    /// from the straight robot: bitwise identical for any thread count.
    ///
    /// A row is solved exactly as `cosserat ctr batch` solves its line; if that fails warm, it
    /// is retried once cold: the cold solve's rotation/wrench continuation from the straight
    /// robot. Invalid input raises ValueError (the first invalid row named); a row that still
    /// fails is data: NaN in its arrays, `converged` False and its `reason`, and the next row
    /// starts from the straight robot. Returns a dict of numpy arrays, batch axis first.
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
        let (robot, options) = (&self.robot.robot, &self.options);
        let n = robot.tube_count();
        let row = |q: &[f64]| {
            robot.validate_configuration(q)?;
            robot.tip_arc_length(q)
        };
        let loads = [force, moment, wrench];
        let batch = RobotBatch::read("q", q, 2 * n, row, loads, jacobian, warm)?;
        let chunk = |range, out: &mut Table| -> Result<(), CtrError> {
            let model = CtrModel::new(robot.clone());
            batch.solve_chunk(CtrSolver::new(&model, options.clone())?, range, out);
            Ok(())
        };
        batch.run(py, n + 2, threads, chunk, ctr_error)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        self.settings
            .reduce(py.get_type::<Self>(), self.robot.clone())
    }

    fn __repr__(&self) -> String {
        self.settings.repr("CtrSolver", &self.robot.name)
    }
}

/// The result of one CTR solve (a `RobotResult`, so a `SolveResult`; `unknowns` `y_u` (n + 2,),
/// `samples` with `angles`, `torsions`, `present` (K, n) and with a Jacobian method `jacobian`
/// (K, 6, 2n) and `compliance` (K, 6, 6)).
#[pyclass(module = "cosserat", name = "CtrResult", extends = PyRobotResult, frozen)]
pub struct PyCtrResult {
    /// Spatial Jacobian `J^s` (6, 2n): rows `[v; ω]`, columns α₁…α_n, β₁…β_n; None without a
    /// Jacobian method.
    #[pyo3(get)]
    jacobian: Option<Py<PyAny>>,
    /// Point Jacobian `∂p/∂q` (3, 2n).
    #[pyo3(get)]
    position_jacobian: Option<Py<PyAny>>,
}
