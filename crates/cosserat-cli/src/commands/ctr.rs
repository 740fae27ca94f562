//! `cosserat ctr solve` and `cosserat ctr batch`: concentric-tube robot configurations under a
//! tip wrench — shape, tip pose, spatial Jacobian (columns α₁…α_n, β₁…β_n), compliance, point
//! Jacobian and the stability test.

use super::robot_args::{
    SensitivityJson, SolutionJson, integrator_of, jacobian_method, line_load, load_of, positive,
};
use crate::args::{CtrBatchArgs, CtrIntegrationArgs, CtrSolveArgs, CtrSolverArgs, Format};
use crate::lines::{BatchSummary, ErrorJson, ErrorKind, Solved, run_batch};
use crate::output::{arr, rows};
use crate::robot::RobotScenario;
use anyhow::{Context, Result, bail};
use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrSample, CtrSolver};
use cosserat::jacobian::JacobianMethod;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write;
use std::time::Instant;

/// Default fixed step (m): the Jacobian paper's Table II setting.
pub const DEFAULT_STEP: f64 = CtrOptions::DEFAULT_STEP;
/// Default tolerance of the adaptive integrator.
pub const DEFAULT_TOLERANCE: f64 = CtrOptions::DEFAULT_TOLERANCE;

/// The validated settings, as the flags spell them (passed back as flags, they reproduce the
/// run).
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
    /// Newton iteration limit.
    pub max_iterations: usize,
    /// Newton residual tolerance (1/m).
    pub newton_tolerance: f64,
    /// `dp`, `ivp-fd`, `bvp-fd` or `none`.
    pub jacobian: &'static str,
    /// `on` or `off`.
    pub stability: &'static str,
}

impl CtrSettings {
    /// The integrator and its step or tolerance, e.g. `dp45 tolerance 1e-10`, `ab4 step 0.01 m`.
    pub fn integrator_description(&self) -> String {
        let mut d = self.integrator.to_string();
        if let Some(h) = self.step {
            d += &format!(" step {h} m");
        }
        if let Some(t) = self.tolerance {
            d += &format!(" tolerance {t:e}");
        }
        d
    }
}

/// Validates the arguments into library options and the settings' description.
pub fn options(args: &CtrSolverArgs) -> Result<(CtrOptions, CtrSettings, Option<JacobianMethod>)> {
    let (mut options, mut settings) = integration_options(&args.integration)?;
    let (method, jacobian) = jacobian_method(args.jacobian);
    options.stability_check = args.stability.on();
    settings.jacobian = jacobian;
    settings.stability = if args.stability.on() { "on" } else { "off" };
    Ok((options, settings, method))
}

/// The integration and Newton part of [`options`] (J by derivative propagation, stability on:
/// the library's defaults).
pub fn integration_options(args: &CtrIntegrationArgs) -> Result<(CtrOptions, CtrSettings)> {
    let (integrator, name, step, tolerance) = integrator_of(
        args.integrator,
        args.step,
        args.tolerance,
        DEFAULT_STEP,
        DEFAULT_TOLERANCE,
    )?;
    if args.max_iterations == 0 {
        bail!("--max-iterations must be at least 1");
    }
    let defaults = CtrOptions::default();
    let newton_tolerance = positive(
        "--newton-tolerance",
        args.newton_tolerance
            .unwrap_or(defaults.newton.residual_tolerance),
    )?;
    let options = CtrOptions {
        integrator,
        newton: cosserat::solver::NewtonOptions {
            max_iterations: args.max_iterations,
            residual_tolerance: newton_tolerance,
            ..defaults.newton
        },
        ..defaults
    };
    options.integrator.validate()?;
    Ok((
        options,
        CtrSettings {
            integrator: name,
            step,
            tolerance,
            max_iterations: args.max_iterations,
            newton_tolerance,
            jacobian: "dp",
            stability: "on",
        },
    ))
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
    /// The solution (the keys every robot gives), J, C and ∂p/∂q at the tip where asked for.
    #[serde(flatten)]
    solution: SolutionJson,
    /// All the work of the line: solve, J and C, stability test (one derivative-propagation
    /// pass does all three with `--jacobian dp`, so the parts are not timed apart).
    solve_seconds: f64,
    q: Vec<f64>,
    force: [f64; 3],
    moment: [f64; 3],
    #[serde(skip_serializing_if = "Vec::is_empty")]
    samples: Vec<CtrSampleJson>,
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
    Ok(CtrSolveJson {
        solution: SolutionJson::new(&solution, sensitivities.as_ref()),
        solve_seconds,
        q: q.to_vec(),
        force: arr(&w.force),
        moment: arr(&w.moment),
        samples,
    })
}

fn warn_if_unstable(report: &CtrSolveJson) {
    if let Some(w) = report
        .solution
        .stability
        .warning(&format!("configuration {:?}", report.q))
    {
        eprintln!("{w}");
    }
}

/// `ctr solve`; returns the text to print.
pub fn solve(args: &CtrSolveArgs) -> Result<String> {
    let robot = RobotScenario::load(&args.robot)?;
    let (mut options, settings, method) = options(&args.solver)?;
    let at = args.at.clone().unwrap_or_default();
    options.arc_lengths = at.clone();
    let wrench = load_of(&args.load, args.wrench.as_deref(), Wrench::zero())?;
    let model = CtrModel::new(robot.robot.clone());
    let mut solver = CtrSolver::new(&model, options)?;
    if let Some(u) = &args.unknowns {
        solver
            .set_unknowns(u)
            .context("--unknowns (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz at s = 0, 1/m)")?;
    }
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
        "settings     {}, jacobian {}",
        settings.integrator_description(),
        settings.jacobian
    );
    let _ = writeln!(out, "q            {:?}", r.q);
    r.solution.result_lines(&mut out, r.solve_seconds);
    let [x, y, z] = r.solution.tip_position;
    let _ = writeln!(
        out,
        "tip          s = {:.6} m, p = [{x:.9}, {y:.9}, {z:.9}] m",
        r.solution.tip_arc_length
    );
    if let Some(s) = &r.solution.sensitivity {
        let _ = writeln!(out, "J^s (rows v, ω; columns α₁…α_n, β₁…β_n)");
        for row in &s.tip_jacobian {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>11.4e}")).collect();
            let _ = writeln!(out, "  {}", cells.join(" "));
        }
        let _ = writeln!(out, "C^s (rows v, ω; columns f, l)");
        for row in &s.tip_compliance {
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
    force: Option<Vec<f64>>,
    #[serde(default)]
    moment: Option<Vec<f64>>,
    /// Deprecated: the six-vector `[f; l]`.
    #[serde(default)]
    wrench: Option<Vec<f64>>,
    #[serde(default)]
    reset: bool,
    /// Start Newton from these base unknowns (a solution's `unknowns`): picks the branch.
    #[serde(default)]
    unknowns: Option<Vec<f64>>,
}

/// `ctr batch`: writes a line per case; returns the summary and the settings (JSON).
pub fn batch(args: &CtrBatchArgs, out: &mut dyn Write) -> Result<(BatchSummary, String)> {
    let robot = RobotScenario::load(&args.robot)?;
    let (options, settings, method) = options(&args.solver)?;
    let settings_value = serde_json::to_value(&settings)?;
    let model = CtrModel::new(robot.robot.clone());
    let mut solver = CtrSolver::new(&model, options)?;
    let summary = run_batch(
        &args.cases,
        "cases",
        &settings_value,
        out,
        |line, case: CaseLine| {
            let w = line_load(&case.force, &case.moment, case.wrench.as_deref(), line)?;
            robot
                .robot
                .validate_configuration(&case.q)
                .map_err(|e| ErrorJson::input(ErrorKind::InvalidInput, line, e))?;
            if case.reset {
                solver.reset();
            }
            if let Some(u) = &case.unknowns {
                solver.set_unknowns(u).map_err(|e| {
                    ErrorJson::input(ErrorKind::InvalidInput, line, format!("unknowns: {e}"))
                })?;
            }
            let start = Instant::now();
            let r = solve_one(&mut solver, method, &case.q, &w, &[]).map_err(|e| {
                // The next line starts from the straight robot.
                solver.reset();
                ErrorJson::solve(
                    ErrorKind::DidNotConverge,
                    line,
                    &e,
                    start.elapsed().as_secs_f64(),
                )
            })?;
            Ok(Solved {
                solve_seconds: r.solve_seconds,
                continued: r.solution.snapped.is_some(),
                stable: r.solution.stability.stable,
                warning: r
                    .solution
                    .stability
                    .warning(&format!("configuration {:?}", r.q)),
                output: r,
            })
        },
    )?;
    Ok((summary, settings_value.to_string()))
}
