//! `cosserat bench rod`: solve rate and accuracy of the rod solvers on the collocation paper's
//! 2,187-solve set (`CONVENTIONS.md`), one thread, warm-started ramps, against a tight shooting
//! reference. Rates are medians over repeats; accuracy is that of the first repeat.
//!
//! `cosserat bench ctr`: warm-started rates of a concentric-tube robot along smooth trajectories
//! (the control-loop use) — a forward solve, and a forward solve + J + C by derivative
//! propagation — unloaded and under 0.4 N along −z, at two speeds, with the accuracy against
//! the adaptive reference and the cost per solve beside the rates.

use crate::args::{BenchCtrArgs, BenchRodArgs, CtrSolverArgs, JacobianArg};
use crate::robot::RobotScenario;
use crate::scenario::Scenario;
use crate::solvers::{self, Settings};
use crate::sweep::{self, SetRun};
use anyhow::{Context, Result, bail};
use cosserat::fixtures::{CTR_TRAJECTORY_CENTRE, ctr_trajectory};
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
        tolerance: Some(solvers::DEFAULT_DP45_TOLERANCE),
    });
    for integrator in ["rk4", "ab4"] {
        list.push(Settings::Shooting {
            integrator,
            steps: Some(solvers::DEFAULT_FIXED_STEPS),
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
    let scenario = match &args.scenario {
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
        "{:<52} {:>10} {:>7} {:>10} {:>10} {:>10} {:>10} {:>5}",
        "solver", "solves/s", "iter", "mean e_p%", "max e_p%", "mean e_r°", "max e_r°", "fail"
    )?;
    for settings in configurations() {
        let runs: Vec<SetRun> = (0..args.repeats)
            .map(|_| sweep::run_set(&settings, rod, &set, PAPER_RAMP_STEPS, &pool, &hidden))
            .collect::<Result<_>>()?;
        let first = &runs[0];
        let (ep_mean, ep_max, er_mean, er_max) = sweep::errors(first, &reference, rod.length());
        writeln!(
            out,
            "{:<52} {:>10.0} {:>7.2} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>5}",
            settings.to_string(),
            median(runs.iter().map(SetRun::rate).collect()),
            first.mean_iterations(),
            ep_mean,
            ep_max,
            er_mean,
            er_max,
            first.failures
        )?;
    }
    writeln!(
        out,
        "\nsolves/s: median over {} repeats of (solves / summed solver time); iter: mean Newton \
         iterations per solve; e_p, e_r against the reference (CONVENTIONS.md)",
        args.repeats
    )?;
    Ok(())
}

/// The Jacobian paper's Table I robot (`scenarios/ctr-table1.toml`), built in.
pub const CTR_TABLE1: &str = include_str!("../../../../scenarios/ctr-table1.toml");

/// Every how many configurations the accuracy is checked against the reference.
const ACCURACY_EVERY: usize = 100;

/// The trajectory about `q0` (n tubes) with time step `dt` ([`ctr_trajectory`]).
fn trajectory(q0: &[f64], dt: f64, count: usize) -> Vec<Vec<f64>> {
    (0..count)
        .map(|k| {
            let mut q = q0.to_vec();
            ctr_trajectory(q0, dt, k, &mut q);
            q
        })
        .collect()
}

/// Runs the CTR benchmark and prints its table to `out`.
pub fn ctr(args: &BenchCtrArgs, out: &mut dyn Write) -> Result<()> {
    use cosserat::Wrench;
    use cosserat::ctr::{CtrModel, CtrOptions, CtrSolver};
    use cosserat::jacobian::JacobianMethod;
    use std::time::Instant;
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if args.configurations < 2 {
        bail!(
            "--configurations must be at least 2, got {}",
            args.configurations
        );
    }
    let robot = match &args.robot {
        Some(path) => RobotScenario::load(path)?,
        None => RobotScenario::parse(CTR_TABLE1, "ctr-table1")?,
    };
    let n = robot.robot.tube_count();
    let q0 = match &args.q0 {
        Some(q) => q.clone(),
        None if n == 3 => CTR_TRAJECTORY_CENTRE.to_vec(),
        None => bail!("--q0 is required for a robot of {n} tubes"),
    };
    let (mut options, settings, _) = super::ctr::options(&CtrSolverArgs {
        jacobian: JacobianArg::Dp,
        integrator: args.integrator,
        step: args.step,
        tolerance: args.tolerance,
        stability: crate::args::StabilityArg::Off,
    })?;
    if settings.step.is_some() {
        options.newton = CtrOptions::paper(options.integrator).newton;
    }
    options.stability_check = false;
    let model = CtrModel::new(robot.robot.clone());
    let speeds = [1e-3, 1e-2];
    for dt in speeds {
        for q in trajectory(&q0, dt, args.configurations) {
            robot.robot.validate_configuration(&q).with_context(|| {
                format!("the trajectory with Δt = {dt} leaves the valid configurations at q = {q:?}; choose another --q0")
            })?;
        }
    }
    writeln!(
        out,
        "cosserat bench ctr: {} ({n} tubes), {}{}, Newton tolerance {:e} 1/m, warm-started trajectories of {} configurations",
        robot.name,
        options.integrator.name(),
        settings
            .step
            .map_or_else(String::new, |h| format!(" at {h} m")),
        options.newton.residual_tolerance,
        args.configurations
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    writeln!(
        out,
        "trajectory: α₁ = α₁⁰ + 0.3 sin t, α₂ = α₂⁰ + 0.2 t, β₁ = β₁⁰ + 0.02 sin t (m), t = k·Δt, about q0 = {q0:?}"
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
        "{:<6} {:<14} | {:>10} {:>6} | {:>10} {:>6} {:>6} | {:>12} {:>12}",
        "Δt",
        "tip load",
        "forward/s",
        "iter",
        "fwd+J+C/s",
        "iter",
        "passes",
        "tip err (m)",
        "[J C] err"
    )?;
    let mut reference = CtrSolver::new(&model, CtrOptions::reference())?;
    for dt in speeds {
        let traj = trajectory(&q0, dt, args.configurations);
        for (label, w) in [
            ("none", Wrench::zero()),
            (
                "0.4 N along −z",
                Wrench::new(
                    nalgebra::Vector3::new(0.0, 0.0, -0.4),
                    nalgebra::Vector3::zeros(),
                ),
            ),
        ] {
            let mut solver = CtrSolver::new(&model, options.clone())?;
            let (mut tip_err, mut jc_err) = (0.0f64, 0.0f64);
            reference.reset();
            for q in traj.iter().step_by(ACCURACY_EVERY) {
                let r = solver.compute(JacobianMethod::DerivativePropagation, q, &w)?;
                let rf = reference.compute(JacobianMethod::DerivativePropagation, q, &w)?;
                tip_err = tip_err.max(
                    (r.solution.world_from_tip.translation.vector
                        - rf.solution.world_from_tip.translation.vector)
                        .norm(),
                );
                let s = rf.sensitivities.tip.stacked();
                jc_err = jc_err.max((r.sensitivities.tip.stacked() - &s).norm() / s.norm());
            }
            let (mut forward, mut full) = (Vec::new(), Vec::new());
            let (mut iters, mut full_iters, mut passes) = (0, 0, 0);
            // The allocation-free `…_into` calls a control loop would make.
            let mut solution = cosserat::ctr::CtrSolution::empty();
            let mut result = cosserat::ctr::CtrJacobians::empty();
            for _ in 0..args.repeats {
                solver.reset();
                solver.solve_into(&traj[0], &w, &mut solution)?;
                let t0 = Instant::now();
                for q in &traj {
                    solver.solve_into(q, &w, &mut solution)?;
                    iters += solution.report.iterations;
                }
                forward.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
                solver.reset();
                solver.solve_into(&traj[0], &w, &mut solution)?;
                let t0 = Instant::now();
                for q in &traj {
                    solver.compute_into(
                        JacobianMethod::DerivativePropagation,
                        q,
                        &w,
                        &mut result,
                    )?;
                    full_iters += result.solution.report.iterations;
                    passes += result.solution.report.residual_evaluations;
                }
                full.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
            }
            let per = (args.repeats * traj.len()) as f64;
            writeln!(
                out,
                "{:<6} {:<14} | {:>10.0} {:>6.2} | {:>10.0} {:>6.2} {:>6.2} | {:>12.2e} {:>12.2e}",
                format!("{dt:e}"),
                label,
                median(forward),
                iters as f64 / per,
                median(full),
                full_iters as f64 / per,
                passes as f64 / per,
                tip_err,
                jc_err
            )?;
        }
    }
    writeln!(
        out,
        "\nforward/s, fwd+J+C/s: median over {} repeats of (configurations / wall time of the \
         trajectory); iter: mean Newton iterations per solve; passes: mean IVP passes per \
         solve + J + C (each derivative-propagation pass also evaluates the residual); errors: \
         max over the checked configurations, tip position and ‖[J C] − ref‖_F / ‖ref‖_F",
        args.repeats
    )?;
    Ok(())
}
