//! What the robot commands (`ctr`, `tdcr`) share: the load, integrator and Jacobian arguments
//! as library values, and the sensitivities' output object.

use crate::args::{CtrIntegratorArg, JacobianArg, LoadArgs};
use crate::lines::{ErrorJson, ErrorKind};
use anyhow::{Result, bail};
use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod, PointSensitivity};
use nalgebra::{DMatrix, Vector3};
use serde::Serialize;

/// `--jacobian` as the library's method (`None` for `none`) and its name.
pub fn jacobian_method(arg: JacobianArg) -> (Option<JacobianMethod>, &'static str) {
    match arg {
        JacobianArg::Dp => (Some(JacobianMethod::DerivativePropagation), "dp"),
        JacobianArg::IvpFd => (Some(JacobianMethod::IvpFiniteDifferences), "ivp-fd"),
        JacobianArg::BvpFd => (Some(JacobianMethod::BvpFiniteDifferences), "bvp-fd"),
        JacobianArg::None => (None, "none"),
    }
}

/// A value that must be finite and > 0, named `name` in the error.
pub fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("{name} must be finite and > 0, got {v}")
    }
}

/// `--integrator`, `--step`, `--tolerance` as an integrator, its name, step and tolerance
/// (the unused one `None`), with the robot type's defaults; a step with dp45 or a tolerance
/// with a fixed-step integrator is an error.
pub fn integrator_of(
    arg: CtrIntegratorArg,
    step: Option<f64>,
    tolerance: Option<f64>,
    default_step: f64,
    default_tolerance: f64,
) -> Result<(Integrator, &'static str, Option<f64>, Option<f64>)> {
    Ok(match arg {
        CtrIntegratorArg::Dp45 => {
            if let Some(h) = step {
                bail!("--step {h} applies to the fixed-step integrators, not dp45");
            }
            let t = positive("--tolerance", tolerance.unwrap_or(default_tolerance))?;
            (Integrator::adaptive(t, t), "dp45", None, Some(t))
        }
        fixed => {
            if let Some(t) = tolerance {
                bail!(
                    "--tolerance {t} applies to dp45 only; use --step with fixed-step integrators"
                );
            }
            let step = positive("--step", step.unwrap_or(default_step))?;
            let (integrator, name) = match fixed {
                CtrIntegratorArg::Rk45 => (Integrator::Rk45 { step }, "rk45"),
                CtrIntegratorArg::Rk23 => (Integrator::Rk23 { step }, "rk23"),
                CtrIntegratorArg::Ab4 => (Integrator::AdamsBashforth4 { step }, "ab4"),
                _ => (Integrator::Rk4 { step }, "rk4"),
            };
            (integrator, name, Some(step), None)
        }
    })
}

/// The tip load of batch line `line` from its `force`, `moment` (and, for the CTR, the
/// deprecated six-vector `wrench`) fields, zero where absent; an invalid one is the line's
/// `invalid_input` error.
pub fn line_load(
    force: &Option<Vec<f64>>,
    moment: &Option<Vec<f64>>,
    wrench: Option<&[f64]>,
    line: usize,
) -> Result<Wrench, ErrorJson> {
    let load = LoadArgs {
        force: force.clone(),
        moment: moment.clone(),
    };
    load_of(&load, wrench, Wrench::zero())
        .map_err(|e| ErrorJson::input(ErrorKind::InvalidInput, line, format!("{e:#}")))
}

/// Rows of a dynamic matrix.
pub fn drows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// J, C and ∂p/∂q at one point (the actuators' columns: tubes for the CTR, tendons for the
/// TDCR).
#[derive(Serialize)]
pub struct SensitivityJson {
    /// `J^s`, rows.
    pub jacobian: Vec<Vec<f64>>,
    /// `C^s`, rows.
    pub compliance: Vec<Vec<f64>>,
    /// `∂p/∂q`, rows.
    pub position_jacobian: Vec<Vec<f64>>,
}

/// J, C and ∂p/∂q at the tip, as the top-level fields `tip_jacobian`, `tip_compliance`,
/// `tip_position_jacobian` (`jacobian` is the method in `settings`).
impl From<&PointSensitivity> for SensitivityJson {
    fn from(p: &PointSensitivity) -> Self {
        Self {
            jacobian: drows(&p.jacobian),
            compliance: (0..6)
                .map(|i| (0..6).map(|j| p.compliance[(i, j)]).collect())
                .collect(),
            position_jacobian: drows(&p.position_jacobian),
        }
    }
}

/// A three-vector option or field (`name` for the messages).
fn vector3(name: &str, v: &[f64]) -> Result<Vector3<f64>> {
    if v.len() != 3 {
        bail!("{name} has 3 components, got {}", v.len());
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// The tip load from `--force`/`--moment` (or the deprecated six-vector `wrench`), each
/// component defaulting to `default`'s; validated finite.
pub fn load_of(load: &LoadArgs, wrench: Option<&[f64]>, default: Wrench) -> Result<Wrench> {
    let mut w = default;
    if let Some(v) = wrench {
        if load.force.is_some() || load.moment.is_some() {
            bail!("give the load as force and moment, or as the six-vector wrench, not both");
        }
        if v.len() != 6 {
            bail!(
                "a wrench has 6 components (fx, fy, fz, lx, ly, lz), got {}",
                v.len()
            );
        }
        w = Wrench::new(
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        );
    }
    if let Some(f) = &load.force {
        w.force = vector3("force", f)?;
    }
    if let Some(l) = &load.moment {
        w.moment = vector3("moment", l)?;
    }
    w.validate()?;
    Ok(w)
}
