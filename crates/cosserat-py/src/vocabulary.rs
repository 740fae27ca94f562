//! The keywords every robot's `solve` and `solve_many` share, read once here.
//!
//! | keyword | meaning |
//! |---|---|
//! | `force`, `moment` | world-frame tip load (N, N m): (3,), or (B, 3) in a batch (a (3,) broadcasts) |
//! | `wrench` | the same load as the six-vector `[f; l]`: (6,) or (B, 6); not with `force` / `moment` |
//! | `jacobian` | CTR, TDCR: J, C and `∂p/∂q` by `'dp'`, `'ivp-fd'`, `'bvp-fd'` or None (default `'dp'`) |
//! | `compliance` | rod: C by the same methods, or `'ift'` (collocation), or None (default) |
//! | `at` | `solve`: arc lengths (K,) to sample the solution at |
//! | `warm` | start from the last solution (True) or from the straight robot (False) |
//! | `threads` | `solve_many`: contiguous chunks run in parallel (None: all cores) |
//!
//! The shooting robots' solver keywords (`integrator`, `step`, `tolerance`,
//! `residual_tolerance`, `max_iterations`, `stability_check`) are [`Shooting`].

use crate::convert::{Array, construct, one_of};
use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::robot::{RobotDefaults, RobotOptions};
use cosserat::solver::NewtonOptions;
use nalgebra::Vector3;
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};

/// The tip loads of a batch of `rows` rows (None: one load) from `force` and `moment` (each
/// (3,) or (rows, 3)) or the six-vector `wrench` ((6,) or (rows, 6)), not both.
pub fn loads(
    force: Option<&Bound<'_, PyAny>>,
    moment: Option<&Bound<'_, PyAny>>,
    wrench: Option<&Bound<'_, PyAny>>,
    rows: Option<usize>,
) -> PyResult<Vec<Wrench>> {
    let read = |o: &Bound<'_, PyAny>, name: &str, width: usize| match rows {
        Some(r) => Array::rows(o, name, width, Some(r)),
        None => Array::vector(o, name, width),
    };
    let n = rows.unwrap_or(1);
    let v = |x: &[f64]| Vector3::new(x[0], x[1], x[2]);
    if let Some(w) = wrench {
        if force.is_some() || moment.is_some() {
            return Err(PyValueError::new_err(
                "give the tip load as force and moment, or as the six-vector wrench, not both",
            ));
        }
        let w = read(w, "wrench", 6)?;
        return Ok(w.chunks(6).map(|x| Wrench::new(v(x), v(&x[3..]))).collect());
    }
    let part = |o: Option<&Bound<'_, PyAny>>, name| match o {
        Some(o) => read(o, name, 3),
        None => Ok(vec![0.0; 3 * n]),
    };
    let (f, l) = (part(force, "force")?, part(moment, "moment")?);
    Ok(f.chunks(3)
        .zip(l.chunks(3))
        .map(|(f, l)| Wrench::new(v(f), v(l)))
        .collect())
}

/// The one tip load of a single solve ([`loads`] of one row).
pub fn load(
    force: Option<&Bound<'_, PyAny>>,
    moment: Option<&Bound<'_, PyAny>>,
    wrench: Option<&Bound<'_, PyAny>>,
) -> PyResult<Wrench> {
    Ok(loads(force, moment, wrench, None)?[0])
}

/// The row count B of a batch given by its loads alone (a rod's): the first dimension of
/// whichever of `force`, `moment` and `wrench` are two-dimensional, which must agree.
pub fn load_rows(
    force: Option<&Bound<'_, PyAny>>,
    moment: Option<&Bound<'_, PyAny>>,
    wrench: Option<&Bound<'_, PyAny>>,
) -> PyResult<usize> {
    let mut rows: Option<(usize, &str)> = None;
    for (o, name) in [(force, "force"), (moment, "moment"), (wrench, "wrench")] {
        let Some(o) = o else { continue };
        let a = Array::extract(o, name)?;
        if let [b, _] = a.shape[..] {
            match rows {
                Some((r, first)) if r != b => {
                    return Err(PyValueError::new_err(format!(
                        "{first} has {r} rows but {name} has {b}"
                    )));
                }
                _ => rows = Some((b, name)),
            }
        }
    }
    rows.map(|(r, _)| r).ok_or_else(|| {
        PyValueError::new_err("solve_many needs force or moment (B, 3), or wrench (B, 6)")
    })
}

/// A sensitivity method: the `jacobian` keyword of CTR and TDCR, the `compliance` keyword of a
/// rod.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The collocation solution's own compliance, by the implicit-function theorem (rods).
    Ift,
    /// One of the Jacobian paper's methods on the general model form.
    Core(JacobianMethod),
}

/// Reads the sensitivity keyword `keyword` (`'dp'`, `'ivp-fd'`, `'bvp-fd'`, with `ift` also
/// `'ift'`, or None).
pub fn method(keyword: &str, name: Option<&str>, ift: bool) -> PyResult<Option<Method>> {
    Ok(Some(match name {
        None => return Ok(None),
        Some("ift") if ift => Method::Ift,
        Some("dp") => Method::Core(JacobianMethod::DerivativePropagation),
        Some("ivp-fd") => Method::Core(JacobianMethod::IvpFiniteDifferences),
        Some("bvp-fd") => Method::Core(JacobianMethod::BvpFiniteDifferences),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "{keyword} must be {}'dp', 'ivp-fd', 'bvp-fd' or None, got {other:?}",
                if ift { "'ift', " } else { "" }
            )));
        }
    }))
}

/// [`method`] for a robot with actuators (no `'ift'`): the core's method.
pub fn jacobian_method(name: Option<&str>) -> PyResult<Option<JacobianMethod>> {
    Ok(method("jacobian", name, false)?.and_then(|m| match m {
        Method::Core(m) => Some(m),
        Method::Ift => None,
    }))
}

/// The arc lengths `at` (a 1-D array), each passed through `check` (which may clamp it); empty
/// without `at`.
pub fn arc_lengths(
    at: Option<&Bound<'_, PyAny>>,
    check: impl Fn(f64) -> PyResult<f64>,
) -> PyResult<Vec<f64>> {
    let Some(at) = at else { return Ok(Vec::new()) };
    let a = Array::extract(at, "at")?;
    if a.shape.len() != 1 {
        return Err(PyValueError::new_err(
            "at must be a 1-D array of arc lengths",
        ));
    }
    a.data.into_iter().map(check).collect()
}

/// `s` if it lies in `[0, length]`, else the `at` error naming `what` ends there.
pub fn within(s: f64, length: f64, what: &str) -> PyResult<f64> {
    if (0.0..=length).contains(&s) {
        Ok(s)
    } else {
        Err(PyValueError::new_err(format!(
            "at: arc length s = {s} m is outside [0, {length}] m{what}"
        )))
    }
}

/// The validated solver keywords of a shooting robot (CTR, TDCR): what `__reduce__` and the
/// batch's workers rebuild the solver from.
#[derive(Clone, Debug)]
pub struct Shooting {
    /// `dp45` (adaptive) or a fixed-step `rk45`, `rk23`, `ab4`, `rk4`.
    pub integrator: &'static str,
    /// The fixed step (m); None for dp45.
    pub step: Option<f64>,
    /// dp45's tolerance; None for the fixed-step integrators.
    pub tolerance: Option<f64>,
    /// Newton's residual tolerance.
    pub residual_tolerance: f64,
    /// Newton's iteration limit.
    pub max_iterations: usize,
    /// Whether every solve runs the elastic-stability test.
    pub stability_check: bool,
}

impl Shooting {
    /// Validates the keywords: the integrator's name, the step of a fixed-step integrator or
    /// the tolerance of dp45 (the other one given is an error; the missing one takes the robot
    /// type's `(default_step, default_tolerance)`), positive tolerances, at least one iteration.
    pub fn new(
        integrator: &str,
        step: Option<f64>,
        tolerance: Option<f64>,
        residual_tolerance: f64,
        max_iterations: usize,
        stability_check: bool,
        (default_step, default_tolerance): (f64, f64),
    ) -> PyResult<Self> {
        let err = |m: String| Err(PyValueError::new_err(m));
        let names = ["dp45", "rk45", "rk23", "ab4", "rk4"];
        let integrator = one_of("integrator", integrator, &names)?;
        let (step, tolerance) = match (integrator, step, tolerance) {
            ("dp45", Some(h), _) => {
                return err(format!(
                    "step={h} applies to the fixed-step integrators, not dp45"
                ));
            }
            ("dp45", None, t) => (None, Some(t.unwrap_or(default_tolerance))),
            (_, _, Some(t)) => return err(format!("tolerance={t} applies to dp45 only; use step")),
            (_, h, None) => (Some(h.unwrap_or(default_step)), None),
        };
        for (name, v) in [
            ("step", step),
            ("tolerance", tolerance),
            ("residual_tolerance", Some(residual_tolerance)),
        ] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if max_iterations == 0 {
            return err("max_iterations must be at least 1, got 0".into());
        }
        Ok(Self {
            integrator,
            step,
            tolerance,
            residual_tolerance,
            max_iterations,
            stability_check,
        })
    }

    /// The core's integrator.
    pub fn integrator(&self) -> Integrator {
        match (self.integrator, self.step, self.tolerance) {
            ("rk45", Some(step), _) => Integrator::Rk45 { step },
            ("rk23", Some(step), _) => Integrator::Rk23 { step },
            ("rk4", Some(step), _) => Integrator::Rk4 { step },
            ("ab4", Some(step), _) => Integrator::AdamsBashforth4 { step },
            (_, _, t) => {
                let t = t.unwrap_or(1e-10);
                Integrator::adaptive(t, t)
            }
        }
    }

    /// `defaults` with this residual tolerance and iteration limit.
    pub fn newton(&self, defaults: NewtonOptions) -> NewtonOptions {
        NewtonOptions {
            residual_tolerance: self.residual_tolerance,
            max_iterations: self.max_iterations,
            ..defaults
        }
    }

    /// The core's options of a robot `R` (CTR, TDCR): these keywords over `R`'s defaults.
    pub fn options<R: RobotDefaults>(&self) -> RobotOptions<R> {
        let defaults = RobotOptions::<R>::default();
        RobotOptions {
            integrator: self.integrator(),
            newton: self.newton(defaults.newton),
            stability_check: self.stability_check,
            ..defaults
        }
    }

    /// `cls(robot, **keywords)`, the pickling of a solver of class `cls`.
    pub fn reduce<'py, R: IntoPyObject<'py>>(
        &self,
        cls: Bound<'py, PyType>,
        robot: R,
    ) -> PyResult<Bound<'py, PyTuple>>
    where
        PyErr: From<R::Error>,
    {
        let py = cls.py();
        let kwargs = PyDict::new(py);
        kwargs.set_item("integrator", self.integrator)?;
        kwargs.set_item("step", self.step)?;
        kwargs.set_item("tolerance", self.tolerance)?;
        kwargs.set_item("residual_tolerance", self.residual_tolerance)?;
        kwargs.set_item("max_iterations", self.max_iterations)?;
        kwargs.set_item("stability_check", self.stability_check)?;
        let robot = robot.into_bound_py_any(py)?;
        construct(cls.into_any(), PyTuple::new(py, [robot])?, kwargs)
    }

    /// `Solver(robot='name', Shooting { … })`, a solver's repr.
    pub fn repr(&self, solver: &str, robot: &str) -> String {
        format!("{solver}(robot={robot:?}, {self:?})")
    }
}
