//! `cosserat bench rod`: solve rate and accuracy of the rod solvers on the collocation paper's
//! 2,187-solve set (`CONVENTIONS.md`), one thread, warm-started ramps, against a tight shooting
//! reference. Rates are medians over repeats, without and with the stability test after every
//! solve (`--stability off` / `on`, interleaved wrench by wrench so both see the same machine);
//! accuracy is that of the first repeat.
//!
//! `cosserat bench ctr`: warm-started rates of a concentric-tube robot along smooth trajectories
//! (the control-loop use) — a forward solve, and a forward solve + J + C by derivative
//! propagation — unloaded and under 0.4 N along −z, at two speeds, with the accuracy against
//! the adaptive reference and the cost per solve beside the rates.

use crate::args::{BenchCtrArgs, BenchRodArgs};
use crate::robot::RobotScenario;
use crate::scenario::Scenario;
use crate::solvers::{self, Settings};
use crate::sweep::{self, SetRun};
use anyhow::{Context, Result, bail};
use cosserat::fixtures::{CTR_TRAJECTORY_CENTRE, ctr_joint_trajectory, ctr_trajectory};
use cosserat::metrics::{PAPER_RAMP_STEPS, paper_load_set};
use std::io::Write;

/// Tolerance of the Dormand–Prince reference solves.
pub const REFERENCE_TOLERANCE: f64 = 1e-13;

/// The paper's rod (`scenarios/nitinol-rod.toml`), built in so the commands run without files.
pub const NITINOL_ROD: &str = include_str!("../../../../scenarios/nitinol-rod.toml");

/// The reference settings of the accuracy columns.
pub fn reference_settings() -> Settings {
    Settings::Shooting {
        integrator: "dp45",
        steps: None,
        step: None,
        tolerance: Some(REFERENCE_TOLERANCE),
    }
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The configurations benchmarked: the defaults of each solver and the paper's settings.
fn configurations() -> Vec<Settings> {
    let mut list = Vec::new();
    for nodes in [6, 10] {
        for magnus_order in [4, 6] {
            list.push(Settings::collocation(nodes, magnus_order));
        }
        list.push(Settings::paper_collocation(nodes, 6));
    }
    list.push(Settings::Shooting {
        integrator: "dp45",
        steps: None,
        step: None,
        tolerance: Some(solvers::DEFAULT_DP45_TOLERANCE),
    });
    for integrator in ["rk4", "ab4"] {
        list.push(Settings::Shooting {
            integrator,
            steps: Some(solvers::DEFAULT_FIXED_STEPS),
            step: None,
            tolerance: None,
        });
    }
    list
}

/// CPU model, visible cores and build profile, for benchmark headers.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    format!("{cpu}, {cores} cores visible, {profile} build")
}

/// Runs the benchmark and prints its table to `out`.
pub fn run(args: &BenchRodArgs, out: &mut dyn Write) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let scenario = match args.scenario.as_ref().or(args.scenario_flag.as_ref()) {
        Some(path) => Scenario::load(path)?,
        None => Scenario::parse(NITINOL_ROD, "nitinol-rod")?,
    };
    let rod = &scenario.rod;
    let set = paper_load_set();
    let pool = sweep::pool(1)?;
    let hidden = indicatif::ProgressBar::hidden();
    writeln!(
        out,
        "cosserat bench rod: {} ({} wrenches × {PAPER_RAMP_STEPS} ramp steps = {} solves, warm-started)",
        scenario.name,
        set.len(),
        set.len() * PAPER_RAMP_STEPS
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    let reference_settings = reference_settings();
    let reference = sweep::run_set(
        &reference_settings,
        rod,
        &set,
        PAPER_RAMP_STEPS,
        &pool,
        &hidden,
    )?;
    if reference.failures > 0 {
        bail!(
            "the reference ({reference_settings}) failed on {} solves",
            reference.failures
        );
    }
    writeln!(out, "reference: {reference_settings}\n")?;
    writeln!(
        out,
        "{:<52} {:>10} {:>10} {:>6} {:>7} {:>10} {:>10} {:>10} {:>10} {:>5} {:>8}",
        "solver",
        "solves/s",
        "+stab/s",
        "on/off",
        "iter",
        "mean e_p%",
        "max e_p%",
        "mean e_r°",
        "max e_r°",
        "fail",
        "unstable"
    )?;
    for settings in configurations() {
        let mut off: Vec<SetRun> = Vec::with_capacity(args.repeats);
        let mut on: Vec<SetRun> = Vec::with_capacity(args.repeats);
        for _ in 0..args.repeats {
            let (a, b) = sweep::run_set_stability_pair(&settings, rod, &set, PAPER_RAMP_STEPS)?;
            off.push(a);
            on.push(b);
        }
        let first = &off[0];
        let (ep_mean, ep_max, er_mean, er_max) = sweep::errors(first, &reference, rod.length());
        let rate_off = median(off.iter().map(SetRun::rate).collect());
        let rate_on = median(on.iter().map(SetRun::rate).collect());
        writeln!(
            out,
            "{:<52} {:>10.0} {:>10.0} {:>6.2} {:>7.2} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>5} {:>8}",
            settings.to_string(),
            rate_off,
            rate_on,
            rate_on / rate_off,
            first.mean_iterations(),
            ep_mean,
            ep_max,
            er_mean,
            er_max,
            first.failures,
            on[0].unstable
        )?;
    }
    writeln!(
        out,
        "\nsolves/s: median over {} repeats of (solves / summed solver time), --stability off; \
         +stab/s: the same with the stability test after every solve (--stability on, the \
         default of rod solve and rod batch), interleaved with the other wrench by wrench; iter: mean \
         Newton iterations per solve; e_p, e_r against the reference (CONVENTIONS.md); unstable: \
         solves the test found unstable",
        args.repeats
    )?;
    Ok(())
}

/// The Jacobian paper's Table I robot (`scenarios/ctr-table1.toml`), built in.
pub const CTR_TABLE1: &str = include_str!("../../../../scenarios/ctr-table1.toml");

/// Every how many configurations the accuracy is checked against the reference.
const ACCURACY_EVERY: usize = 100;

/// The benchmark's trajectories about `q0` ([`ctr_trajectory`], [`ctr_joint_trajectory`]).
fn trajectories(q0: &[f64], count: usize) -> Vec<(&'static str, Vec<Vec<f64>>)> {
    let make = |f: &dyn Fn(usize, &mut [f64])| -> Vec<Vec<f64>> {
        (0..count)
            .map(|k| {
                let mut q = q0.to_vec();
                f(k, &mut q);
                q
            })
            .collect()
    };
    vec![
        ("paper path", make(&|k, q| ctr_trajectory(q0, 1e-2, k, q))),
        (
            "all joints fast φ=0.4",
            make(&|k, q| ctr_joint_trajectory(q0, 0.0075, 0.4, k, q)),
        ),
        (
            "all joints fast φ=2.1",
            make(&|k, q| ctr_joint_trajectory(q0, 0.0075, 2.1, k, q)),
        ),
        (
            "all joints slow φ=1.3",
            make(&|k, q| ctr_joint_trajectory(q0, 0.002, 1.3, k, q)),
        ),
    ]
}

/// One row of `bench ctr`: rates and accuracy of `options` along `traj` under `w`.
struct Row {
    forward: f64,
    iterations: f64,
    full: f64,
    passes: f64,
    tip_max: f64,
    tip_median: f64,
    jc: f64,
}

impl Row {
    /// The header of the [`Row`] columns, after the row labels `labels`.
    fn header(labels: &str) -> String {
        format!(
            "{labels} | {:>9} {:>5} | {:>10} {:>6} | {:>11} {:>11} {:>10}",
            "forward/s", "iter", "+J+C+stab/s", "passes", "tip err max", "tip err med", "[J C] err"
        )
    }
}

impl std::fmt::Display for Row {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:>9.0} {:>5.2} | {:>10.0} {:>6.2} | {:>11.2e} {:>11.2e} {:>10.2e}",
            self.forward,
            self.iterations,
            self.full,
            self.passes,
            self.tip_max,
            self.tip_median,
            self.jc
        )
    }
}

/// Measures forward solves (stability off) and solve + J + C + stability (on) along `traj`.
fn measure(
    model: &cosserat::ctr::CtrModel,
    options: &cosserat::ctr::CtrOptions,
    reference: &mut cosserat::ctr::CtrSolver<'_>,
    traj: &[Vec<f64>],
    w: &cosserat::Wrench,
    repeats: usize,
) -> Result<Row> {
    use cosserat::ctr::{CtrJacobians, CtrOptions, CtrSolution, CtrSolver};
    use cosserat::jacobian::JacobianMethod;
    use std::time::Instant;
    let forward_options = CtrOptions {
        stability_check: false,
        ..options.clone()
    };
    let full_options = CtrOptions {
        stability_check: true,
        ..options.clone()
    };
    let mut forward_solver = CtrSolver::new(model, forward_options)?;
    let mut solver = CtrSolver::new(model, full_options)?;
    let (mut tip_err, mut jc_err) = (Vec::new(), 0.0f64);
    // Along the trajectory, warm, as the timed runs (the reference cold, then warm).
    reference.reset();
    for (k, q) in traj.iter().enumerate() {
        let r = solver.compute(JacobianMethod::DerivativePropagation, q, w)?;
        if k % ACCURACY_EVERY == 0 {
            let rf = reference.compute(JacobianMethod::DerivativePropagation, q, w)?;
            tip_err.push(
                (r.solution.world_from_tip.translation.vector
                    - rf.solution.world_from_tip.translation.vector)
                    .norm(),
            );
            let s = rf.sensitivities.tip.stacked();
            jc_err = jc_err.max((r.sensitivities.tip.stacked() - &s).norm() / s.norm());
        }
    }
    let (mut forward, mut full) = (Vec::new(), Vec::new());
    let (mut iters, mut passes) = (0, 0);
    // The allocation-free `…_into` calls a control loop would make.
    let mut solution = CtrSolution::empty();
    let mut result = CtrJacobians::empty();
    for _ in 0..repeats {
        forward_solver.reset();
        forward_solver.solve_into(&traj[0], w, &mut solution)?;
        let t0 = Instant::now();
        for q in traj {
            forward_solver.solve_into(q, w, &mut solution)?;
            iters += solution.report.iterations;
        }
        forward.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
        solver.reset();
        solver.solve_into(&traj[0], w, &mut result.solution)?;
        let t0 = Instant::now();
        for q in traj {
            solver.compute_into(JacobianMethod::DerivativePropagation, q, w, &mut result)?;
            passes += result.solution.report.residual_evaluations;
        }
        full.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
    }
    let per = (repeats * traj.len()) as f64;
    Ok(Row {
        forward: median(forward),
        iterations: iters as f64 / per,
        full: median(full),
        passes: passes as f64 / per,
        tip_max: tip_err.iter().copied().fold(0.0f64, f64::max),
        tip_median: median(tip_err),
        jc: jc_err,
    })
}

/// `bench ctr --work-precision`: every integrator at several steps (tolerances for dp45) on one
/// trajectory and load.
fn work_precision(
    model: &cosserat::ctr::CtrModel,
    reference: &mut cosserat::ctr::CtrSolver<'_>,
    (name, traj): &(&'static str, Vec<Vec<f64>>),
    (label, w): &(&'static str, cosserat::Wrench),
    args: &BenchCtrArgs,
    out: &mut dyn Write,
) -> Result<()> {
    use cosserat::ctr::CtrOptions;
    use cosserat::jacobian::Integrator;
    writeln!(
        out,
        "work–precision on {name} under {label} (Newton 1e-9 fixed-step, 1e-10 adaptive)\n"
    )?;
    writeln!(out, "{}", Row::header(&format!("{:<22}", "setting")))?;
    let mut settings: Vec<(String, Integrator)> = Vec::new();
    for h in [0.02, 0.01, 0.005, 0.0025] {
        settings.push((
            format!("ab4 {h} m"),
            Integrator::AdamsBashforth4 { step: h },
        ));
    }
    for h in [0.01, 0.005, 0.0025] {
        settings.push((format!("rk23 {h} m"), Integrator::Rk23 { step: h }));
    }
    for h in [0.02, 0.01, 0.005] {
        settings.push((format!("rk4 {h} m"), Integrator::Rk4 { step: h }));
        settings.push((format!("rk45 {h} m"), Integrator::Rk45 { step: h }));
    }
    for t in [1e-6, 1e-8, 1e-10] {
        settings.push((format!("dp45 tol {t:e}"), Integrator::adaptive(t, t)));
    }
    for (setting, integrator) in settings {
        let mut options = CtrOptions::paper(integrator);
        if matches!(integrator, Integrator::AdaptiveDormandPrince { .. }) {
            options.newton.residual_tolerance = 1e-10;
        }
        let row = measure(model, &options, reference, traj, w, args.repeats)?;
        writeln!(out, "{setting:<22} | {row}")?;
    }
    Ok(())
}

/// Runs the CTR benchmark and prints its table to `out`.
pub fn ctr(args: &BenchCtrArgs, out: &mut dyn Write) -> Result<()> {
    use cosserat::Wrench;
    use cosserat::ctr::{CtrModel, CtrOptions, CtrSolver};
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if args.configurations < 2 {
        bail!(
            "--configurations must be at least 2, got {}",
            args.configurations
        );
    }
    let robot = match args.robot.as_ref().or(args.robot_flag.as_ref()) {
        Some(path) => RobotScenario::load(path)?,
        None => RobotScenario::parse(CTR_TABLE1, "ctr-table1")?,
    };
    let n = robot.robot.tube_count();
    let q0 = match &args.q {
        Some(q) => q.clone(),
        None if n == 3 => CTR_TRAJECTORY_CENTRE.to_vec(),
        None => bail!("--q is required for a robot of {n} tubes"),
    };
    let (mut options, settings) = super::ctr::integration_options(&args.integration)?;
    options.stability_check = false;
    let mut with_stability = options.clone();
    with_stability.stability_check = true;
    let model = CtrModel::new(robot.robot.clone());
    let trajectories = trajectories(&q0, args.configurations);
    for (name, traj) in &trajectories {
        for q in traj {
            robot.robot.validate_configuration(q).with_context(|| {
                format!("trajectory {name} leaves the valid configurations at q = {q:?}; choose another --q0")
            })?;
        }
    }
    writeln!(
        out,
        "cosserat bench ctr: {} ({n} tubes), {} ({}), Newton tolerance {:e} 1/m, at most {} \
         iterations, warm-started trajectories of {} configurations",
        robot.name,
        settings.integrator_description(),
        options.integrator.name(),
        options.newton.residual_tolerance,
        options.newton.max_iterations,
        args.configurations
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    writeln!(
        out,
        "trajectories about q0 = {q0:?}, t = k·Δt:\n  paper path: α₁ = α₁⁰ + 0.3 sin t, α₂ = α₂⁰ + 0.2 t, β₁ = β₁⁰ + 0.02 sin t, Δt = 0.01\n  all joints: α_i = α_i⁰ + 0.5 sin(ω_i t + φ_i), β_i = β_i⁰ + 0.015 sin(ν_i t + φ_i + 1) m (fixtures::ctr_joint_trajectory); fast: Δt = 0.0075 (≤ 4.9 mrad, ≤ 0.14 mm per step), slow: Δt = 0.002"
    )?;
    let reference_integrator = CtrOptions::reference().integrator;
    let tolerance = match reference_integrator {
        cosserat::jacobian::Integrator::AdaptiveDormandPrince {
            relative_tolerance, ..
        } => format!(", tolerance {relative_tolerance:e}"),
        _ => String::new(),
    };
    writeln!(
        out,
        "reference: {}{tolerance}, at every {ACCURACY_EVERY}th configuration\n",
        reference_integrator.name()
    )?;
    writeln!(
        out,
        "{}",
        Row::header(&format!("{:<22} {:<9}", "trajectory", "tip load"))
    )?;
    let mut reference = CtrSolver::new(&model, CtrOptions::reference())?;
    let loads = [
        ("none", Wrench::zero()),
        (
            "0.1 N −z",
            Wrench::new(
                nalgebra::Vector3::new(0.0, 0.0, -0.1),
                nalgebra::Vector3::zeros(),
            ),
        ),
    ];
    if args.work_precision {
        return work_precision(
            &model,
            &mut reference,
            &trajectories[1],
            &loads[1],
            args,
            out,
        );
    }
    for (name, traj) in &trajectories {
        for (label, w) in &loads {
            // A warm solve that fails (the trajectory left its branch at a fold) is reported in
            // its row; the other trajectories still run.
            match measure(&model, &options, &mut reference, traj, w, args.repeats) {
                Ok(row) => writeln!(out, "{:<22} {:<9} | {row}", name, label)?,
                Err(e) => writeln!(out, "{:<22} {:<9} | failed: {e:#}", name, label)?,
            }
        }
    }
    writeln!(
        out,
        "\nforward/s: warm solves without the stability test; +J+C+stab/s: warm solve + J + C by \
         derivative propagation + the stability test (in the same pass); both medians over {} \
         repeats of (configurations / wall time of the trajectory); iter: mean Newton iterations \
         per forward solve; passes: mean IVP passes per solve + J + C; errors against the \
         reference: tip position (m, max and median over the checked configurations) and \
         max ‖[J C] − ref‖_F / ‖ref‖_F",
        args.repeats
    )?;
    Ok(())
}
