//! `cosserat bench tdcr-warm`: warm-started rates of a tendon-driven robot along smooth
//! trajectories on which every tendon moves ([`tdcr_trajectory`]: tensions 0.5–4.5 N, each with
//! its own frequency and phase), unloaded and under a slowly turning tip force — the control-loop
//! use. Each row gives, side by side: the library's allocation-free calls (`solve_into` with the
//! stability test off; `compute_into` by derivative propagation with the test as given) and
//! `tdcr batch` itself on the same trajectory written as case lines (JSON in and out, at the
//! settings given, its defaults unless told), each the median over repeats; the Newton passes
//! (IVP integrations of the reported solve) and iterations per solve; how many solves left the
//! warm quasi-Newton path for the full solve; and the tip error against a dp45 1e-12 run of the
//! same trajectory (warm, at every `--accuracy-every`th configuration).

use crate::args::{BenchTdcrWarmArgs, JacobianArg, StabilityArg, TdcrBatchArgs, TdcrSolverArgs};
use crate::commands::bench::{machine, median};
use crate::robot::TdcrScenario;
use anyhow::{Result, bail};
use cosserat::Wrench;
use cosserat::fixtures::tdcr_trajectory;
use cosserat::jacobian::JacobianMethod;
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver};
use nalgebra::Vector3;
use std::io::Write;
use std::time::Instant;

/// The benchmark robot, built in.
pub const TDCR_TWO_SEGMENT: &str = include_str!("../../../../scenarios/tdcr-two-segment.toml");

/// A trajectory: tensions and wrench per configuration.
type Trajectory = Vec<(Vec<f64>, Wrench)>;

/// One row's numbers.
struct Row {
    forward: f64,
    forward_batch: f64,
    forward_passes: f64,
    forward_iterations: f64,
    forward_fallbacks: usize,
    full: f64,
    full_batch: f64,
    full_passes: f64,
    full_fallbacks: usize,
    tip_forward: f64,
    tip_full: f64,
}

fn header() -> String {
    format!(
        "{:<7} {:<9} | {:>9} {:>9} {:>6} {:>5} {:>5} | {:>9} {:>9} {:>6} {:>5} | {:>10} {:>10}",
        "phase",
        "tip load",
        "fwd/s",
        "batch/s",
        "passes",
        "iter",
        "fall",
        "+J+C/s",
        "batch/s",
        "passes",
        "fall",
        "tip err fwd",
        "tip err J+C"
    )
}

impl std::fmt::Display for Row {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:>9.0} {:>9.0} {:>6.2} {:>5.2} {:>5} | {:>9.0} {:>9.0} {:>6.2} {:>5} | {:>10.2e} {:>10.2e}",
            self.forward,
            self.forward_batch,
            self.forward_passes,
            self.forward_iterations,
            self.forward_fallbacks,
            self.full,
            self.full_batch,
            self.full_passes,
            self.full_fallbacks,
            self.tip_forward,
            self.tip_full
        )
    }
}

fn tip_of(s: &TdcrSolution) -> Vector3<f64> {
    s.world_from_tip.translation.vector
}

/// `tdcr batch` on `cases` with `solver`: configurations per second of wall time (output to a
/// sink, the robot file parsed once per run as the command does).
fn batch_rate(
    robot: &std::path::Path,
    cases: &std::path::Path,
    solver: &TdcrSolverArgs,
) -> Result<f64> {
    let args = TdcrBatchArgs {
        robot: robot.to_path_buf(),
        cases: cases.to_path_buf(),
        solver: solver.clone(),
    };
    let t0 = Instant::now();
    let (summary, _) = super::tdcr::batch(&args, &mut std::io::sink())?;
    let seconds = t0.elapsed().as_secs_f64();
    if summary.failures() > 0 {
        bail!("tdcr batch: {} lines failed", summary.failures());
    }
    Ok(summary.lines as f64 / seconds)
}

/// Measures one trajectory: library forward, library J + C, and the batch of both.
#[allow(clippy::too_many_arguments)]
fn measure(
    model: &TdcrModel,
    options: &TdcrOptions,
    reference: &[(usize, Vector3<f64>)],
    traj: &Trajectory,
    robot_path: &std::path::Path,
    cases: &std::path::Path,
    args: &BenchTdcrWarmArgs,
) -> Result<Row> {
    let forward_options = TdcrOptions {
        stability_check: false,
        ..options.clone()
    };
    let mut forward_solver = TdcrSolver::new(model, forward_options)?;
    let mut solver = TdcrSolver::new(model, options.clone())?;
    let dp = JacobianMethod::DerivativePropagation;
    let mut solution = TdcrSolution::empty();
    let mut result = TdcrJacobians::empty();
    let (mut forward, mut full) = (Vec::new(), Vec::new());
    let (mut tip_forward, mut tip_full) = (0.0f64, 0.0f64);
    let (mut passes, mut iterations, mut fallbacks) = (0usize, 0usize, 0usize);
    let (mut full_passes, mut full_fallbacks) = (0usize, 0usize);
    for repeat in 0..args.repeats {
        forward_solver.reset();
        forward_solver.solve_into(&traj[0].0, &traj[0].1, &mut solution)?;
        let t0 = Instant::now();
        for (tau, w) in traj {
            forward_solver.solve_into(tau, w, &mut solution)?;
            passes += solution.report.residual_evaluations;
            iterations += solution.iterations;
            fallbacks += usize::from(solution.warm_fallback);
        }
        forward.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
        solver.reset();
        solver.compute_into(dp, &traj[0].0, &traj[0].1, &mut result)?;
        let t0 = Instant::now();
        for (tau, w) in traj {
            solver.compute_into(dp, tau, w, &mut result)?;
            full_passes += result.solution.report.residual_evaluations;
            full_fallbacks += usize::from(result.solution.warm_fallback);
        }
        full.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
        if repeat == 0 {
            // The accuracy, on an untimed run of each along the same trajectory.
            forward_solver.reset();
            solver.reset();
            let mut next = reference.iter().peekable();
            for (k, (tau, w)) in traj.iter().enumerate() {
                forward_solver.solve_into(tau, w, &mut solution)?;
                solver.compute_into(dp, tau, w, &mut result)?;
                if let Some((_, tip)) = next.next_if(|(j, _)| *j == k) {
                    tip_forward = tip_forward.max((tip_of(&solution) - tip).norm());
                    tip_full = tip_full.max((tip_of(&result.solution) - tip).norm());
                }
            }
        }
    }
    let forward_args = TdcrSolverArgs {
        jacobian: JacobianArg::None,
        stability: StabilityArg::Off,
        ..args.solver.clone()
    };
    let full_args = TdcrSolverArgs {
        jacobian: JacobianArg::Dp,
        ..args.solver.clone()
    };
    let (mut forward_batch, mut full_batch) = (Vec::new(), Vec::new());
    for _ in 0..args.repeats {
        forward_batch.push(batch_rate(robot_path, cases, &forward_args)?);
        full_batch.push(batch_rate(robot_path, cases, &full_args)?);
    }
    let per = (args.repeats * traj.len()) as f64;
    Ok(Row {
        forward: median(forward),
        forward_batch: median(forward_batch),
        forward_passes: passes as f64 / per,
        forward_iterations: iterations as f64 / per,
        forward_fallbacks: fallbacks,
        full: median(full),
        full_batch: median(full_batch),
        full_passes: full_passes as f64 / per,
        full_fallbacks,
        tip_forward,
        tip_full,
    })
}

/// Writes `traj` as `tdcr batch` case lines.
fn write_cases(path: &std::path::Path, traj: &Trajectory) -> Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for (tau, w) in traj {
        let line = serde_json::json!({
            "tensions": tau,
            "force": [w.force.x, w.force.y, w.force.z],
        });
        writeln!(f, "{line}")?;
    }
    f.flush()?;
    Ok(())
}

/// Runs the benchmark and prints its table to `out`.
pub fn run(args: &BenchTdcrWarmArgs, out: &mut dyn Write) -> Result<()> {
    if args.repeats == 0 || args.configurations < 2 || args.accuracy_every == 0 {
        bail!("--repeats and --accuracy-every must be at least 1, --configurations at least 2");
    }
    if !(args.dt.is_finite() && args.dt > 0.0 && args.force.is_finite()) {
        bail!("--dt must be positive and --force finite");
    }
    if args.phases.iter().any(|p| !p.is_finite()) {
        bail!("--phases must be finite");
    }
    let dir = std::env::temp_dir().join(format!("cosserat-bench-tdcr-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = run_in(args, &dir, out);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn run_in(args: &BenchTdcrWarmArgs, dir: &std::path::Path, out: &mut dyn Write) -> Result<()> {
    let robot_path = match &args.robot {
        Some(p) => p.clone(),
        None => {
            let p = dir.join("tdcr-two-segment.toml");
            std::fs::write(&p, TDCR_TWO_SEGMENT)?;
            p
        }
    };
    let file = TdcrScenario::load(&robot_path)?;
    let m = file.robot.tendon_count();
    let (options, settings, _) = super::tdcr::options(&TdcrSolverArgs {
        jacobian: JacobianArg::Dp,
        ..args.solver.clone()
    })?;
    let model = TdcrModel::new(file.robot.clone(), file.kind);
    writeln!(
        out,
        "cosserat bench tdcr-warm: {} ({m} tendons), warm-started trajectories of {} configurations",
        file.name, args.configurations
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    writeln!(
        out,
        "settings: {} (forward: --jacobian none --stability off; J + C: --jacobian dp --stability {})",
        serde_json::to_string(&settings)?,
        settings.stability
    )?;
    writeln!(
        out,
        "trajectories (fixtures::tdcr_trajectory): τ_i = 2.5 + 2 sin(ω_i t + φ (i + 1)) N, \
         tip force {} N (cos θ, sin θ, 0), θ = φ + 0.4 t, t = k·{}",
        args.force, args.dt
    )?;
    let reference_options = TdcrOptions {
        stability_check: false,
        ..TdcrOptions::reference()
    };
    writeln!(
        out,
        "reference: {} (tolerance 1e-12, Newton {:e}), warm, at every {}th configuration\n",
        reference_options.integrator.name(),
        reference_options.newton.residual_tolerance,
        args.accuracy_every
    )?;
    writeln!(out, "{}", header())?;
    for &phase in &args.phases {
        for (label, force) in [("none", 0.0), ("turning", args.force)] {
            let traj: Trajectory = (0..args.configurations)
                .map(|k| {
                    let mut tau = vec![0.0; m];
                    let w = tdcr_trajectory(args.dt, phase, force, k, &mut tau);
                    (tau, w)
                })
                .collect();
            let mut reference_solver = TdcrSolver::new(&model, reference_options.clone())?;
            let mut reference = Vec::new();
            for (k, (tau, w)) in traj.iter().enumerate().step_by(args.accuracy_every) {
                let r = reference_solver.solve(tau, w)?;
                reference.push((k, tip_of(&r)));
            }
            let cases = dir.join(format!("cases-{phase}-{label}.jsonl"));
            write_cases(&cases, &traj)?;
            let row = measure(
                &model,
                &options,
                &reference,
                &traj,
                &robot_path,
                &cases,
                args,
            );
            match row {
                Ok(row) => writeln!(out, "{phase:<7} {label:<9} | {row}")?,
                Err(e) => writeln!(out, "{phase:<7} {label:<9} | failed: {e:#}")?,
            }
        }
    }
    writeln!(
        out,
        "\nfwd/s: the library's warm solve_into (stability off); +J+C/s: compute_into by \
         derivative propagation (stability as set); batch/s: `tdcr batch` on the same \
         trajectory as case lines (lines / wall time, JSON in and out); medians over {} \
         repeats. passes: IVP passes of the reported solve, per solve; iter: Newton iterations \
         per forward solve; fall: solves (over all repeats) whose warm quasi-Newton path did not \
         converge and fell back to the full solve; tip err: max distance (m) from the reference \
         tip over the checked configurations.",
        args.repeats
    )?;
    Ok(())
}
