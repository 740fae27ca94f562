//! `cosserat bench ctr-cold`: cold solves of a concentric-tube robot — each from a new state,
//! along the quasi-static path from the aligned, unloaded robot — on random valid
//! configurations (α uniform in (−π, π], β uniform on its valid range), at the `ctr solve`
//! settings, for the load cases of `--cases`: unloaded, `--force-magnitude` N along −z or in a
//! random direction, random mixed wrenches. Per case it prints the time per cold solve (median,
//! max; the work `ctr solve` does: path, solve, J and C, stability), the failures (counted by
//! reason and listed), how many came back unstable or snapped on the way, the slowest cases,
//! and the tip against the same rule at a tight tolerance.

use super::bench::{machine, median};
use crate::args::{BenchCtrColdArgs, ColdLoadCase};
use crate::robot::RobotScenario;
use anyhow::Result;
use cosserat::ctr::{
    CtrError, CtrModel, CtrOptions, CtrSolver, PathFailure, SplitMix64, random_configurations,
};
use cosserat::{SolveError, Wrench};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::io::Write;
use std::time::Instant;

/// The reason of a failed cold solve, as the failure table counts it.
fn reason(e: &CtrError) -> String {
    match e {
        CtrError::PathFailed(stop) => match stop.failure {
            PathFailure::NoLanding { .. } => "path: no landing past a fold".into(),
            PathFailure::TooManySnaps { .. } => "path: snap-through limit".into(),
            PathFailure::TooManySteps { .. } => "path: step limit".into(),
        },
        CtrError::Solve(SolveError::DidNotConverge { reason, .. }) => {
            format!("did not converge ({reason})")
        }
        CtrError::Solve(SolveError::IntegrationFailed { reason, .. }) => {
            format!("integration failed ({reason})")
        }
        CtrError::Solve(SolveError::SingularShootingJacobian { .. }) => {
            "singular shooting Jacobian".into()
        }
        other => format!("other: {other}"),
    }
}

/// This thread's CPU time (s) from `/proc/thread-self/schedstat` (Linux), `None` elsewhere: on a
/// shared machine the wall time includes waiting for a core.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(1e-9 * ns)
}

/// Runs the benchmark, writing the report to `out`.
pub fn run(args: &BenchCtrColdArgs, out: &mut dyn Write) -> Result<()> {
    if args.configurations == 0 {
        anyhow::bail!("--configurations must be at least 1");
    }
    if !(args.force_magnitude.is_finite() && args.force_magnitude >= 0.0) {
        anyhow::bail!(
            "--force-magnitude must be finite and ≥ 0, got {}",
            args.force_magnitude
        );
    }
    let robot = match args.robot.as_ref().or(args.robot_flag.as_ref()) {
        Some(path) => RobotScenario::load(path)?,
        None => RobotScenario::parse(super::bench::CTR_TABLE1, "ctr-table1")?,
    };
    let (options, settings, method) = super::ctr::options(&args.solver)?;
    let model = CtrModel::new(robot.robot.clone());
    let mut rng = SplitMix64::new(args.seed);
    let qs: Vec<Vec<f64>> = random_configurations(&robot.robot, args.configurations, &mut rng)
        .into_iter()
        .filter(|q| robot.robot.validate_configuration(q).is_ok())
        .collect();
    let mixed: Vec<Wrench> = (0..qs.len())
        .map(|_| {
            let mut u = || 2.0 * rng.next_f64() - 1.0;
            Wrench::new(
                Vector3::new(0.3 * u(), 0.3 * u(), 0.3 * u()),
                Vector3::new(5e-3 * u(), 5e-3 * u(), 5e-3 * u()),
            )
        })
        .collect();
    let f = args.force_magnitude;
    let random_force: Vec<Wrench> = (0..qs.len())
        .map(|_| {
            // Uniform on the sphere: z uniform in [−1, 1], the azimuth uniform.
            let z = 2.0 * rng.next_f64() - 1.0;
            let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
            let r = (1.0 - z * z).max(0.0).sqrt();
            Wrench::new(
                f * Vector3::new(r * phi.cos(), r * phi.sin(), z),
                Vector3::zeros(),
            )
        })
        .collect();
    writeln!(
        out,
        "cosserat bench ctr-cold: {} ({} tubes), {} random valid configurations (seed {}), {}, \
         jacobian {}, stability {}",
        robot.name,
        robot.robot.tube_count(),
        qs.len(),
        args.seed,
        settings.integrator_description(),
        settings.jacobian,
        settings.stability,
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    if args.no_reference {
        writeln!(out, "reference: off (--no-reference)\n")?;
    } else {
        writeln!(
            out,
            "reference: the same path rule at dp45 tolerance 1e-12, Newton 1e-11\n"
        )?;
    }
    writeln!(
        out,
        "{:<22} | {:>9} {:>9} {:>9} | {:>6} {:>8} {:>7} | {:>11} {:>11}",
        "tip load",
        "median ms",
        "max ms",
        "mean ms",
        "failed",
        "unstable",
        "snapped",
        "tip err med",
        "tip err max"
    )?;
    let mut solver = CtrSolver::new(&model, options)?;
    let mut reference = CtrSolver::new(&model, CtrOptions::reference())?;
    let down = Wrench::new(Vector3::new(0.0, 0.0, -f), Vector3::zeros());
    for case in &args.cases {
        let (label, wrenches) = match case {
            ColdLoadCase::None => ("none".to_string(), vec![Wrench::zero(); qs.len()]),
            ColdLoadCase::Down => (format!("{f} N along −z"), vec![down; qs.len()]),
            ColdLoadCase::RandomForce => (format!("{f} N, random dir."), random_force.clone()),
            ColdLoadCase::Mixed => ("mixed (≤0.3 N, ≤5 mN·m)".to_string(), mixed.clone()),
        };
        let (mut times, mut errors, mut cpu) = (Vec::new(), Vec::new(), Vec::new());
        let (mut unstable, mut snapped) = (0, 0);
        let mut failures: Vec<String> = Vec::new();
        let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
        let mut first_unstable = None;
        // (seconds, configuration index)
        let mut timed: Vec<(f64, usize)> = Vec::with_capacity(qs.len());
        for (k, q) in qs.iter().enumerate() {
            let w = wrenches[k];
            solver.reset();
            let c0 = thread_cpu_seconds();
            let t0 = Instant::now();
            let r = match method {
                Some(m) => solver.compute(m, q, &w).map(|r| r.solution),
                None => solver.solve(q, &w),
            };
            let seconds = t0.elapsed().as_secs_f64();
            if let (Some(a), Some(b)) = (c0, thread_cpu_seconds()) {
                cpu.push(b - a);
            }
            times.push(seconds);
            timed.push((seconds, k));
            let s = match r {
                Ok(s) => s,
                Err(e) => {
                    *reasons.entry(reason(&e)).or_default() += 1;
                    if failures.len() < args.list.max(1) {
                        failures.push(format!("q = {q:?}, wrench = {:?}: {e}", w.to_force_first()));
                    }
                    continue;
                }
            };
            if s.stable() == Some(false) {
                unstable += 1;
                first_unstable.get_or_insert(format!(
                    "q = {q:?}, wrench = {:?}: {:?}",
                    w.to_force_first(),
                    s.stability
                ));
            }
            snapped += usize::from(s.snapped.is_some());
            if args.no_reference {
                continue;
            }
            reference.reset();
            if let Ok(rf) = reference.solve(q, &w) {
                errors.push(
                    (s.world_from_tip.translation.vector - rf.world_from_tip.translation.vector)
                        .norm(),
                );
            }
        }
        let failed: usize = reasons.values().sum();
        let max = times.iter().copied().fold(0.0f64, f64::max);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let emax = errors.iter().copied().fold(f64::NAN, f64::max);
        writeln!(
            out,
            "{:<22} | {:>9.2} {:>9.2} {:>9.2} | {:>6} {:>8} {:>7} | {:>11.2e} {:>11.2e}",
            label,
            1e3 * median(times),
            1e3 * max,
            1e3 * mean,
            failed,
            unstable,
            snapped,
            median(errors),
            emax
        )?;
        if !cpu.is_empty() {
            let cpu_max = cpu.iter().copied().fold(0.0f64, f64::max);
            writeln!(
                out,
                "  cpu time per solve (this thread; the wall times include waiting for a core): \
                 median {:.2} ms, max {:.2} ms",
                1e3 * median(cpu),
                1e3 * cpu_max
            )?;
        }
        for (r, count) in &reasons {
            writeln!(out, "  failed, {r}: {count}")?;
        }
        for f in &failures {
            writeln!(out, "  failure: {f}")?;
        }
        if let Some(u) = first_unstable {
            writeln!(out, "  first unstable: {u}")?;
        }
        timed.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (seconds, k) in timed.iter().take(args.list) {
            writeln!(
                out,
                "  slow ({:.1} ms): q = {:?}, wrench = {:?}",
                1e3 * seconds,
                qs[*k],
                wrenches[*k].to_force_first()
            )?;
        }
    }
    writeln!(
        out,
        "\ntimes: wall time of one cold solve (path + solve + J + C + stability, as `ctr solve`); \
         unstable: the conjugate-point test found the returned equilibrium unstable; snapped: \
         the path crossed a fold; tip err: ‖p − p_ref‖ (m) against the reference"
    )?;
    Ok(())
}
