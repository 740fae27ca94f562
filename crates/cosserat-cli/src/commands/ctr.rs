//! `cosserat ctr solve` and `cosserat ctr batch`: concentric-tube robot configurations under a
//! tip wrench — shape, tip pose, spatial Jacobian (columns α₁…α_n, β₁…β_n), compliance, point
//! Jacobian and the stability test.

use crate::args::{
    CtrBatchArgs, CtrIntegratorArg, CtrSolveArgs, CtrSolverArgs, Format, JacobianArg,
};
use crate::output::{arr, rows, tip_parts};
use crate::robot::RobotScenario;
use anyhow::{Context, Result, bail};
use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrSample, CtrSolver};
use cosserat::jacobian::{Integrator, JacobianMethod, PointSensitivity};
use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::time::Instant;

/// Default fixed step (m): the Jacobian paper's Table II setting.
pub const DEFAULT_STEP: f64 = 0.01;
/// Default tolerance of the adaptive integrator.
pub const DEFAULT_TOLERANCE: f64 = 1e-10;

/// The validated settings.
#[derive(Clone, Debug, Serialize)]
pub struct CtrSettings {
    /// Integrator name.
    pub integrator: &'static str,
    /// Fixed step (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Adaptive tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// `dp`, `ivp-fd`, `bvp-fd` or `none`.
    pub jacobian: &'static str,
}

/// Validates the arguments into library options and the settings' description.
pub fn options(args: &CtrSolverArgs) -> Result<(CtrOptions, CtrSettings, Option<JacobianMethod>)> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            bail!("{name} must be finite and > 0, got {v}")
        }
    };
    let (integrator, name, step, tolerance) = match args.integrator {
        CtrIntegratorArg::Dp45 => {
            if let Some(h) = args.step {
                bail!("--step {h} applies to the fixed-step integrators, not dp45");
            }
            let t = positive("--tolerance", args.tolerance.unwrap_or(DEFAULT_TOLERANCE))?;
            (Integrator::adaptive(t, t), "dp45", None, Some(t))
        }
        fixed => {
            if let Some(t) = args.tolerance {
                bail!(
                    "--tolerance {t} applies to dp45 only; use --step with fixed-step integrators"
                );
            }
            let step = positive("--step", args.step.unwrap_or(DEFAULT_STEP))?;
            let (integrator, name) = match fixed {
                CtrIntegratorArg::Rk45 => (Integrator::Rk45 { step }, "rk45"),
                CtrIntegratorArg::Rk23 => (Integrator::Rk23 { step }, "rk23"),
                CtrIntegratorArg::Ab4 => (Integrator::AdamsBashforth4 { step }, "ab4"),
                _ => (Integrator::Rk4 { step }, "rk4"),
            };
            (integrator, name, Some(step), None)
        }
    };
    let (method, jacobian) = match args.jacobian {
        JacobianArg::Dp => (Some(JacobianMethod::DerivativePropagation), "dp"),
        JacobianArg::IvpFd => (Some(JacobianMethod::IvpFiniteDifferences), "ivp-fd"),
        JacobianArg::BvpFd => (Some(JacobianMethod::BvpFiniteDifferences), "bvp-fd"),
        JacobianArg::None => (None, "none"),
    };
    let options = CtrOptions {
        integrator,
        ..CtrOptions::default()
    };
    Ok((
        options,
        CtrSettings {
            integrator: name,
            step,
            tolerance,
            jacobian,
        },
        method,
    ))
}

/// Rows of a dynamic matrix.
fn drows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// J, C and ∂p/∂q at one point.
#[derive(Serialize)]
struct SensitivityJson {
    jacobian: Vec<Vec<f64>>,
    compliance: Vec<Vec<f64>>,
    position_jacobian: Vec<Vec<f64>>,
}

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

#[derive(Serialize)]
struct CtrSampleJson {
    s: f64,
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    curvature: [f64; 3],
    tube_angles: Vec<f64>,
    tube_torsions: Vec<f64>,
    tubes_present: Vec<bool>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    sensitivity: Option<SensitivityJson>,
}

impl From<&CtrSample> for CtrSampleJson {
    fn from(x: &CtrSample) -> Self {
        Self {
            s: x.s,
            position: arr(&x.world_from_body.translation.vector),
            rotation: rows(x.world_from_body.rotation.matrix()),
            curvature: arr(&x.curvature),
            tube_angles: x.angles.clone(),
            tube_torsions: x.torsions.clone(),
            tubes_present: x.present.clone(),
            sensitivity: None,
        }
    }
}

/// The result of one configuration.
#[derive(Serialize)]
struct CtrSolveJson {
    #[serde(skip_serializing_if = "Option::is_none")]
    line: Option<usize>,
    converged: bool,
    termination: String,
    iterations: usize,
    residual_norm: f64,
    solve_seconds: f64,
    /// `true`/`false` under a pure tip force; `null` where the test does not apply.
    stable: Option<bool>,
    tip_arc_length: f64,
    tip_position: [f64; 3],
    tip_rotation: [[f64; 3]; 3],
    q: Vec<f64>,
    wrench: [f64; 6],
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    sensitivity: Option<SensitivityJson>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    samples: Vec<CtrSampleJson>,
}

fn wrench_of(v: &[f64]) -> Result<Wrench> {
    if v.len() != 6 {
        bail!(
            "a wrench has 6 components (fx, fy, fz, lx, ly, lz), got {}",
            v.len()
        );
    }
    let w = Wrench::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    );
    w.validate()?;
    Ok(w)
}

/// Solves one configuration with `solver`; the solve time includes J and C when asked for.
fn solve_one(
    solver: &mut CtrSolver<'_>,
    method: Option<JacobianMethod>,
    q: &[f64],
    w: &Wrench,
    at: &[f64],
) -> Result<CtrSolveJson> {
    let start = Instant::now();
    let (solution, sensitivities) = match method {
        Some(m) => {
            let r = solver.compute(m, q, w)?;
            (r.solution, Some(r.sensitivities))
        }
        None => (solver.solve(q, w)?, None),
    };
    let solve_seconds = start.elapsed().as_secs_f64();
    let mut samples: Vec<CtrSampleJson> = if at.is_empty() {
        Vec::new()
    } else {
        solver.shape(q, w, at)?.iter().map(Into::into).collect()
    };
    if let Some(sens) = &sensitivities {
        for (sample, point) in samples.iter_mut().zip(&sens.samples) {
            sample.sensitivity = Some(point.into());
        }
    }
    let (tip_position, tip_rotation) = tip_parts(&solution.world_from_tip);
    Ok(CtrSolveJson {
        line: None,
        converged: solution.report.termination.converged(),
        termination: solution.report.termination.to_string(),
        iterations: solution.report.iterations,
        residual_norm: solution.report.residual_norm,
        solve_seconds,
        stable: solution.stable,
        tip_arc_length: solution.tip_arc_length,
        tip_position,
        tip_rotation,
        q: q.to_vec(),
        wrench: w.to_force_first().into(),
        sensitivity: sensitivities.as_ref().map(|s| (&s.tip).into()),
        samples,
    })
}

fn warn_if_unstable(report: &CtrSolveJson) {
    if report.stable == Some(false) {
        eprintln!(
            "warning: configuration {:?}: the equilibrium is unstable (a negative eigenvalue of \
             the tip's ∂p/∂f); the robot would snap to another branch",
            report.q
        );
    }
}

/// `ctr solve`; returns the text to print.
pub fn solve(args: &CtrSolveArgs) -> Result<String> {
    let robot = RobotScenario::load(&args.robot)?;
    let (mut options, settings, method) = options(&args.solver)?;
    let at = args.at.clone().unwrap_or_default();
    options.arc_lengths = at.clone();
    let wrench = wrench_of(args.wrench.as_deref().unwrap_or(&[0.0; 6]))?;
    let model = CtrModel::new(robot.robot.clone());
    let mut solver = CtrSolver::new(&model, options)?;
    let report = solve_one(&mut solver, method, &args.q, &wrench, &at)?;
    warn_if_unstable(&report);
    Ok(match args.format {
        Format::Json => {
            let mut v = serde_json::to_value(&report)?;
            v["robot"] = robot.name.clone().into();
            v["settings"] = serde_json::to_value(&settings)?;
            serde_json::to_string_pretty(&v)? + "\n"
        }
        Format::Table => table(&robot.name, &settings, &report),
    })
}

fn table(name: &str, settings: &CtrSettings, r: &CtrSolveJson) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "robot        {name}");
    let _ = writeln!(
        out,
        "settings     {}{}{}, jacobian {}",
        settings.integrator,
        settings
            .step
            .map(|h| format!(" step {h} m"))
            .unwrap_or_default(),
        settings
            .tolerance
            .map(|t| format!(" tolerance {t:e}"))
            .unwrap_or_default(),
        settings.jacobian
    );
    let _ = writeln!(out, "q            {:?}", r.q);
    let _ = writeln!(
        out,
        "result       {} after {} iterations, residual {:.2e}, {:.1} µs, stable: {}",
        if r.converged {
            "converged"
        } else {
            "NOT converged"
        },
        r.iterations,
        r.residual_norm,
        r.solve_seconds * 1e6,
        match r.stable {
            Some(true) => "yes",
            Some(false) => "NO",
            None => "n/a (tip moment)",
        }
    );
    let [x, y, z] = r.tip_position;
    let _ = writeln!(
        out,
        "tip          s = {:.6} m, p = [{x:.9}, {y:.9}, {z:.9}] m",
        r.tip_arc_length
    );
    if let Some(s) = &r.sensitivity {
        let _ = writeln!(out, "J^s (rows v, ω; columns α₁…α_n, β₁…β_n)");
        for row in &s.jacobian {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>11.4e}")).collect();
            let _ = writeln!(out, "  {}", cells.join(" "));
        }
        let _ = writeln!(out, "C^s (rows v, ω; columns f, l)");
        for row in &s.compliance {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>11.4e}")).collect();
            let _ = writeln!(out, "  {}", cells.join(" "));
        }
    }
    out
}

/// One case line of `ctr batch`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseLine {
    q: Vec<f64>,
    #[serde(default)]
    wrench: Option<Vec<f64>>,
    #[serde(default)]
    reset: bool,
}

#[derive(Serialize)]
struct CaseError {
    line: usize,
    converged: bool,
    error: CaseErrorJson,
}

#[derive(Serialize)]
struct CaseErrorJson {
    kind: &'static str,
    message: String,
}

/// `ctr batch`: returns `(lines, failures)`.
pub fn batch(args: &CtrBatchArgs, out: &mut dyn Write) -> Result<(usize, usize)> {
    let robot = RobotScenario::load(&args.robot)?;
    let (options, _, method) = options(&args.solver)?;
    let model = CtrModel::new(robot.robot.clone());
    let mut solver = CtrSolver::new(&model, options)?;
    let file = std::fs::File::open(&args.cases)
        .with_context(|| format!("cannot read cases {}", args.cases.display()))?;
    let (mut lines, mut failures, mut unstable) = (0, 0, 0);
    let mut times = Vec::new();
    for (index, text) in std::io::BufReader::new(file).lines().enumerate() {
        let line = index + 1;
        let text = text?;
        if text.trim().is_empty() {
            continue;
        }
        lines += 1;
        let result = serde_json::from_str::<CaseLine>(&text)
            .map_err(|e| ("malformed", format!("line {line}: {e}")))
            .and_then(|case| {
                let w = wrench_of(case.wrench.as_deref().unwrap_or(&[0.0; 6]))
                    .map_err(|e| ("malformed", format!("line {line}: {e:#}")))?;
                if case.reset {
                    solver.reset();
                }
                solve_one(&mut solver, method, &case.q, &w, &[]).map_err(|e| {
                    // The next line starts from the straight robot.
                    solver.reset();
                    ("failed", format!("line {line}: {e:#}"))
                })
            });
        let json = match result {
            Ok(mut r) => {
                r.line = Some(line);
                times.push(r.solve_seconds);
                if r.stable == Some(false) {
                    unstable += 1;
                    warn_if_unstable(&r);
                }
                serde_json::to_string(&r)?
            }
            Err((kind, message)) => {
                failures += 1;
                serde_json::to_string(&CaseError {
                    line,
                    converged: false,
                    error: CaseErrorJson { kind, message },
                })?
            }
        };
        writeln!(out, "{json}")?;
    }
    out.flush()?;
    times.sort_by(f64::total_cmp);
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    eprintln!(
        "ctr batch: {lines} lines, {} solved ({unstable} unstable), {failures} failed; median \
         solve {:.1} µs",
        lines - failures,
        median * 1e6
    );
    Ok((lines, failures))
}

/// `ctr servo` (see `cosserat::ctr::servo`).
pub fn servo(args: &crate::args::CtrServoArgs) -> Result<String> {
    let _ = RobotScenario::load(&args.robot)?;
    bail!(
        "ctr servo: path {:?} is not available in this build",
        args.path
    )
}
