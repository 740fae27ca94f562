//! `cosserat ctr solve` and `cosserat ctr batch`: concentric-tube robot configurations under a
//! tip wrench — shape, tip pose, spatial Jacobian (columns α₁…α_n, β₁…β_n), compliance, point
//! Jacobian and the stability test.

use crate::args::{
    CtrBatchArgs, CtrIntegrationArgs, CtrIntegratorArg, CtrSolveArgs, CtrSolverArgs, Format,
    JacobianArg, LoadArgs,
};
use crate::lines::{BatchSummary, ErrorJson, ErrorKind, ErrorLine};
use crate::output::{StabilityJson, arr, rows, tip_parts};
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
#[derive(Serialize)]
struct TipSensitivityJson {
    tip_jacobian: Vec<Vec<f64>>,
    tip_compliance: Vec<Vec<f64>>,
    tip_position_jacobian: Vec<Vec<f64>>,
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
    /// All the work of the line: solve, J and C, stability test (one derivative-propagation
    /// pass does all three with `--jacobian dp`, so the parts are not timed apart).
    solve_seconds: f64,
    /// The conjugate-point test (`null` fields with `--stability off`).
    #[serde(flatten)]
    stability: StabilityJson,
    /// Where det B_u(s) is smallest (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    stability_arc_length: Option<f64>,
    /// Where the solve's quasi-static path jumped to another branch (cold: path parameter,
    /// rotations in (0, 1], then the load in (1, 2]; warm: fraction of the move from the last
    /// line); `null` if it did not.
    snapped: Option<f64>,
    /// The base unknowns y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0) (1/m): `--unknowns` or a batch
    /// line's `"unknowns"` starts from them.
    unknowns: Vec<f64>,
    tip_arc_length: f64,
    tip_position: [f64; 3],
    tip_rotation: [[f64; 3]; 3],
    q: Vec<f64>,
    force: [f64; 3],
    moment: [f64; 3],
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    sensitivity: Option<TipSensitivityJson>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    samples: Vec<CtrSampleJson>,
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
        stability: solution.stability.into(),
        stability_arc_length: solution.stability.map(|s| s.arc_length),
        snapped: solution.snapped,
        unknowns: solution.unknowns.clone(),
        tip_arc_length: solution.tip_arc_length,
        tip_position,
        tip_rotation,
        q: q.to_vec(),
        force: arr(&w.force),
        moment: arr(&w.moment),
        sensitivity: sensitivities
            .as_ref()
            .map(|s| SensitivityJson::from(&s.tip).into()),
        samples,
    })
}

fn warn_if_unstable(report: &CtrSolveJson) {
    if let Some(w) = report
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
        match (r.stability.stable, r.stability.stability_conservative) {
            (Some(true), Some(false)) => "yes (no divergence; tip moment: not an energy test)",
            (Some(true), _) => "yes",
            (Some(false), _) => "NO",
            (None, _) => "not tested (--stability off)",
        }
    );
    if let Some(m) = r.stability.stability_margin {
        let _ = writeln!(
            out,
            "stability    margin {m:.4} (min over s of det B_u(s) / det B_u(0); positive ⟺ stable)"
        );
    }
    if let Some(t) = r.snapped {
        let _ = writeln!(out, "path         snapped at path parameter {t:.4}");
    }
    let [x, y, z] = r.tip_position;
    let _ = writeln!(
        out,
        "tip          s = {:.6} m, p = [{x:.9}, {y:.9}, {z:.9}] m",
        r.tip_arc_length
    );
    if let Some(s) = &r.sensitivity {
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
    let file = std::fs::File::open(&args.cases)
        .with_context(|| format!("cannot read cases {}", args.cases.display()))?;
    let mut summary = BatchSummary::default();
    for (index, text) in std::io::BufReader::new(file).lines().enumerate() {
        let line = index + 1;
        let text = text.with_context(|| format!("cannot read line {line}"))?;
        if text.trim().is_empty() {
            continue;
        }
        summary.lines += 1;
        let result = serde_json::from_str::<CaseLine>(&text)
            .map_err(|e| ErrorJson::input(ErrorKind::Malformed, line, e))
            .and_then(|case| {
                let load = LoadArgs {
                    force: case.force.clone(),
                    moment: case.moment.clone(),
                };
                let w = load_of(&load, case.wrench.as_deref(), Wrench::zero()).map_err(|e| {
                    ErrorJson::input(ErrorKind::InvalidInput, line, format!("{e:#}"))
                })?;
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
                solve_one(&mut solver, method, &case.q, &w, &[]).map_err(|e| {
                    // The next line starts from the straight robot.
                    solver.reset();
                    ErrorJson::solve(
                        ErrorKind::DidNotConverge,
                        line,
                        &e,
                        start.elapsed().as_secs_f64(),
                    )
                })
            });
        let json = match result {
            Ok(mut r) => {
                r.line = Some(line);
                summary.converged += 1;
                summary.solve_seconds.push(r.solve_seconds);
                if r.snapped.is_some() {
                    summary.continued += 1;
                }
                if r.stability.stable == Some(false) {
                    summary.unstable += 1;
                    warn_if_unstable(&r);
                }
                crate::lines::with_settings(&r, &settings_value)?
            }
            Err(error) => {
                summary.count(error.kind);
                serde_json::to_string(&ErrorLine {
                    line,
                    converged: false,
                    error,
                })?
            }
        };
        writeln!(out, "{json}")?;
    }
    out.flush()?;
    Ok((summary, settings_value.to_string()))
}

/// The servo study's tip load: 0.4 N along −z (the Jacobian paper's Fig. 3).
const SERVO_LOAD: [f64; 3] = [0.0, 0.0, -0.4];

/// `ctr servo`: resolved-rate servoing along a "V", once unloaded and once under a constant
/// 0.4 N tip force along −z, with figures of the tube shapes and a CSV of the tracking.
pub fn servo(args: &crate::args::CtrServoArgs) -> Result<String> {
    use crate::plot::{self, Figure, Panel, Series, Style};
    use cosserat::ctr::servo::{ServoOptions, VPath, servo_v};
    if args.path != "v" {
        bail!(
            "--path {:?}: the only path is \"v\" (the outline of a letter V)",
            args.path
        );
    }
    let robot = RobotScenario::load(&args.robot)?;
    let n = robot.robot.tube_count();
    let q0 = match &args.q {
        Some(q) => q.clone(),
        None if n == 3 => cosserat::ctr::servo::home_configuration().to_vec(),
        None => bail!("--q is required for a robot of {n} tubes"),
    };
    robot.robot.validate_configuration(&q0)?;
    let size = args.size;
    if !(size.is_finite() && size > 0.0 && size <= 0.2) {
        bail!("--size must be finite, > 0 and at most 0.2 m, got {size}");
    }
    let model = CtrModel::new(robot.robot.clone());
    let (options, settings) = integration_options(&args.integration)?;
    let mut solver = CtrSolver::new(&model, options)?;
    // The V: `size` wide and tall in the world x–z plane, its top-left corner `size/2` to −x of
    // the unloaded tip at q0 (so the robot starts at the middle of the first stroke's top).
    let start = solver
        .solve(&q0, &Wrench::zero())?
        .world_from_tip
        .translation
        .vector;
    let path = VPath::new(
        start - Vector3::x() * (size / 2.0),
        size,
        size,
        Vector3::x(),
        Vector3::z(),
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut text = String::new();
    let c = path.corners();
    writeln!(
        text,
        "V: {:.0} mm × {:.0} mm in the world x–z plane, corners (mm) {:?}, {:?}, {:?}",
        size * 1e3,
        size * 1e3,
        (c[0] * 1e3).as_slice(),
        (c[1] * 1e3).as_slice(),
        (c[2] * 1e3).as_slice()
    )?;
    writeln!(
        text,
        "robot {}: start q = {q0:?}; {}, Newton ≤ {} iterations, J by derivative propagation",
        robot.name,
        settings.integrator_description(),
        settings.max_iterations
    )?;
    let mut csv = String::from(
        "case,step,on_path,commanded_x,commanded_y,commanded_z,achieved_x,achieved_y,achieved_z,error_m,stable",
    );
    for i in 0..n {
        csv += &format!(",alpha{}", i + 1);
    }
    for i in 0..n {
        csv += &format!(",beta{}", i + 1);
    }
    csv.push('\n');
    let mut worst: f64 = 0.0;
    for (case, force) in [("unloaded", [0.0; 3]), ("loaded", SERVO_LOAD)] {
        let w = Wrench::new(Vector3::from(force), Vector3::zeros());
        solver.reset();
        let t = Instant::now();
        let r = servo_v(&mut solver, &q0, &w, &path, &ServoOptions::default())?;
        let seconds = t.elapsed().as_secs_f64();
        worst = worst.max(r.max_error);
        writeln!(
            text,
            "{case:>9} (tip force {force:?} N): {} waypoints, max tip error {:.4} mm, RMS {:.4} mm, \
             corners {:.4} / {:.4} / {:.4} mm, every step stable: {}, {seconds:.2} s",
            r.steps.len(),
            r.max_error * 1e3,
            r.rms_error * 1e3,
            r.corner_errors[0] * 1e3,
            r.corner_errors[1] * 1e3,
            r.corner_errors[2] * 1e3,
            r.all_stable
        )?;
        for (k, step) in r.steps.iter().enumerate() {
            let stable = match step.stable {
                Some(true) => "true",
                Some(false) => "false",
                None => "",
            };
            csv += &format!(
                "{case},{k},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{stable}",
                step.on_path,
                step.commanded.x,
                step.commanded.y,
                step.commanded.z,
                step.achieved.x,
                step.achieved.y,
                step.achieved.z,
                step.error
            );
            for v in &step.q {
                csv += &format!(",{v:e}");
            }
            csv.push('\n');
        }
        // Figure: the tubes at a few steps (inner red, middle blue, outer black, as in the
        // paper's Figs. 2–3), the commanded V and the achieved tip path, in two projections.
        let mut panels = [
            Panel {
                title: format!("{case}: x–z (the plane of the V)"),
                x_label: "x (mm)".into(),
                y_label: "z (mm)".into(),
                equal_aspect: true,
                ..Panel::default()
            },
            Panel {
                title: format!("{case}: y–z"),
                x_label: "y (mm)".into(),
                y_label: "z (mm)".into(),
                equal_aspect: true,
                ..Panel::default()
            },
        ];
        let shown: Vec<usize> = {
            let m = r.steps.len();
            let count = 6.min(m);
            (0..count)
                .map(|i| i * (m - 1) / (count - 1).max(1))
                .collect()
        };
        for (pi, (a, b)) in [(0usize, 2usize), (1, 2)].into_iter().enumerate() {
            for &k in &shown {
                let step = &r.steps[k];
                // Tube i is drawn from the previous tube's tip to its own: outer (black), middle
                // (blue), inner (red).
                let mut ends: Vec<f64> = step.tube_ends.clone();
                ends.sort_by(f64::total_cmp);
                let mut from = 0.0;
                for (j, &to) in ends.iter().enumerate() {
                    // From the last sample at or before `from` to the first at or after `to`,
                    // so consecutive tubes join.
                    let sl = &step.arc_lengths;
                    let i0 = sl.iter().rposition(|&s| s <= from + 1e-12).unwrap_or(0);
                    let i1 = sl
                        .iter()
                        .position(|&s| s >= to - 1e-12)
                        .unwrap_or(sl.len().saturating_sub(1));
                    let pts: Vec<(f64, f64)> = step.backbone[i0..=i1.max(i0)]
                        .iter()
                        .map(|p| (p[a] * 1e3, p[b] * 1e3))
                        .collect();
                    let color = match ends.len() - 1 - j {
                        0 => 1, // innermost: red
                        1 => 0, // middle: blue
                        _ => 8, // outer: black
                    };
                    panels[pi].series.push(Series {
                        label: if k == shown[0] {
                            ["inner tube", "middle tube", "outer tube"]
                                .get(ends.len() - 1 - j)
                                .map(|s| s.to_string())
                                .unwrap_or_default()
                        } else {
                            String::new()
                        },
                        points: pts,
                        style: Style::Line,
                        color,
                    });
                    from = to;
                }
            }
            let v: Vec<(f64, f64)> = c.iter().map(|p| (p[a] * 1e3, p[b] * 1e3)).collect();
            panels[pi].series.push(Series {
                label: "commanded V".into(),
                points: v,
                style: Style::Dashed,
                color: 2,
            });
            panels[pi].series.push(Series {
                label: "achieved tip".into(),
                points: r
                    .steps
                    .iter()
                    .map(|s| (s.achieved[a] * 1e3, s.achieved[b] * 1e3))
                    .collect(),
                style: Style::Line,
                color: 4,
            });
        }
        let file = args.out.join(format!("servo-{case}.svg"));
        plot::write_svg(
            &Figure {
                panels: panels.into(),
                panel_size: (560, 560),
            },
            &file,
        )?;
        writeln!(text, "figure: {}", file.display())?;
    }
    let csv_path = args.out.join("servo.csv");
    std::fs::write(&csv_path, csv)
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    writeln!(
        text,
        "tracking: {} (commanded vs achieved tip, q, stability per waypoint)",
        csv_path.display()
    )?;
    writeln!(
        text,
        "worst tip error over both runs: {:.4} mm",
        worst * 1e3
    )?;
    Ok(text)
}
