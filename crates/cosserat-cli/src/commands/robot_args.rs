//! What the robot commands (`ctr`, `tdcr`) share: the load, integrator and Jacobian arguments
//! as library values, the sensitivities' output object, and the solution's part of a solve's
//! output ([`SolutionJson`], from the one `RobotSolution` of every robot).

use crate::args::{CtrIntegratorArg, JacobianArg, LoadArgs};
use crate::lines::{ErrorJson, ErrorKind};
use crate::output::{StabilityJson, tip_parts};
use anyhow::{Result, bail};
use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod, JacobianResult, PointSensitivity};
use cosserat::robot::RobotSolution;
use nalgebra::{DMatrix, Vector3};
use serde::Serialize;
use std::fmt::Write as _;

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

/// J, C and ∂p/∂q at the tip as the top-level fields `tip_jacobian`, `tip_compliance`,
/// `tip_position_jacobian` of a robot's solve output (flattened into it).
#[derive(Serialize)]
pub struct TipSensitivityJson {
    /// `J^s` at the tip, rows (columns the actuators).
    pub tip_jacobian: Vec<Vec<f64>>,
    /// `C^s` at the tip, rows.
    pub tip_compliance: Vec<Vec<f64>>,
    /// `∂p/∂q` at the tip, rows.
    pub tip_position_jacobian: Vec<Vec<f64>>,
}

impl From<SensitivityJson> for TipSensitivityJson {
    fn from(s: SensitivityJson) -> Self {
        Self {
            tip_jacobian: s.jacobian,
            tip_compliance: s.compliance,
            tip_position_jacobian: s.position_jacobian,
        }
    }
}

/// The solution's part of one solve's output, the same keys with the same meaning for every
/// robot (`RobotSolution`'s fields; flattened into the robot's object: `ctr solve`/`batch`,
/// `tdcr solve`/`batch`).
#[derive(Serialize)]
pub struct SolutionJson {
    /// Whether the residual tolerance was met.
    pub converged: bool,
    /// Why the last Newton solve stopped.
    pub termination: String,
    /// Newton iterations (`RobotSolution::iterations`: of the solve at the target and of every
    /// quasi-static path step before it).
    pub iterations: usize,
    /// The residual norm reached.
    pub residual_norm: f64,
    /// Steps of the quasi-static paths the solve followed (0: none was needed).
    pub continuation_steps: usize,
    /// Present (true) when the warm quasi-Newton path did not converge and the full solve ran.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub warm_fallback: bool,
    /// Whether the solve ran from the straight robot (started cold, or fell back to the cold
    /// path).
    pub cold: bool,
    /// Where the solve's quasi-static path jumped to another branch (CTR cold: path parameter,
    /// rotations in (0, 1], then the load in (1, 2]; CTR warm: fraction of the move from the
    /// last line; TDCR: λ of the path that gave the solution); `null` if it did not.
    pub snapped: Option<f64>,
    /// The conjugate-point test (`null` fields with `--stability off`).
    #[serde(flatten)]
    pub stability: StabilityJson,
    /// Where det B_u(s) is smallest (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability_arc_length: Option<f64>,
    /// The base unknowns in the robot's layout (`CONVENTIONS.md`): `--unknowns` or a batch
    /// line's `"unknowns"` starts from them.
    pub unknowns: Vec<f64>,
    /// The tip's arc length (m): the CTR's β₁ + L₁, the TDCR's L.
    pub tip_arc_length: f64,
    /// The tip position, world frame (m).
    pub tip_position: [f64; 3],
    /// The tip rotation, rows.
    pub tip_rotation: [[f64; 3]; 3],
    /// J, C and ∂p/∂q at the tip, where computed.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<TipSensitivityJson>,
}

impl SolutionJson {
    /// The output of `solution`, with the tip's `sensitivities` where computed.
    pub fn new(solution: &RobotSolution, sensitivities: Option<&JacobianResult>) -> Self {
        let (tip_position, tip_rotation) = tip_parts(&solution.world_from_tip);
        Self {
            converged: solution.report.termination.converged(),
            termination: solution.report.termination.to_string(),
            iterations: solution.iterations,
            residual_norm: solution.report.residual_norm,
            continuation_steps: solution.continuation_steps,
            warm_fallback: solution.warm_fallback,
            cold: solution.cold,
            snapped: solution.snapped,
            stability: solution.stability.into(),
            stability_arc_length: solution.stability.map(|s| s.arc_length),
            unknowns: solution.unknowns.clone(),
            tip_arc_length: solution.tip_arc_length,
            tip_position,
            tip_rotation,
            sensitivity: sensitivities.map(|s| SensitivityJson::from(&s.tip).into()),
        }
    }

    /// The table's lines of the result: convergence, iterations, residual, time and the
    /// stability verdict; the stability margin, a snap, a fallback from the warm path.
    pub fn result_lines(&self, out: &mut String, solve_seconds: f64) {
        let _ = writeln!(
            out,
            "result       {} after {} iterations, residual {:.2e}, {:.1} µs, stable: {}",
            if self.converged {
                "converged"
            } else {
                "NOT converged"
            },
            self.iterations,
            self.residual_norm,
            solve_seconds * 1e6,
            match (self.stability.stable, self.stability.stability_conservative) {
                (Some(true), Some(false)) => "yes (no divergence; tip moment: not an energy test)",
                (Some(true), _) => "yes",
                (Some(false), _) => "NO",
                (None, _) => "not tested (--stability off)",
            }
        );
        if let Some(m) = self.stability.stability_margin {
            let _ = writeln!(
                out,
                "stability    margin {m:.4} (min over s of det B_u(s) / det B_u(0); positive ⟺ stable)"
            );
        }
        if let Some(t) = self.snapped {
            let _ = writeln!(out, "path         snapped at path parameter {t:.4}");
        }
        if self.warm_fallback {
            let _ = writeln!(out, "warm path    gave up: the full solve ran");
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
