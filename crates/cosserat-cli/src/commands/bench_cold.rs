//! `cosserat bench ctr-cold`: cold solves of a concentric-tube robot — each from a new state,
//! along the quasi-static path from the aligned, unloaded robot — on random valid
//! configurations (α uniform in (−π, π], β uniform on its valid range), unloaded, under 0.4 N
//! along −z and under random mixed wrenches, at the `ctr solve` settings. It prints the time per
//! cold solve (median, max; the work `ctr solve` does: path, solve, J and C, stability), the
//! failures, how many came back unstable or snapped on the way, and the tip against the same
//! rule at a tight tolerance.

use super::bench::{machine, median};
use crate::args::BenchCtrColdArgs;
use crate::robot::RobotScenario;
use anyhow::Result;
use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrSolver, SplitMix64, random_configurations};
use nalgebra::Vector3;
use std::io::Write;
use std::time::Instant;

/// Runs the benchmark, writing the report to `out`.
pub fn run(args: &BenchCtrColdArgs, out: &mut dyn Write) -> Result<()> {
    if args.configurations == 0 {
        anyhow::bail!("--configurations must be at least 1");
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
    writeln!(
        out,
        "reference: the same path rule at dp45 tolerance 1e-12, Newton 1e-11\n"
    )?;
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
    let down = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    let cases: [(&str, Vec<Wrench>); 3] = [
        ("none", vec![Wrench::zero(); qs.len()]),
        ("0.4 N along −z", vec![down; qs.len()]),
        ("mixed (≤0.3 N, ≤5 mN·m)", mixed),
    ];
    for (label, wrenches) in &cases {
        let (mut times, mut errors) = (Vec::new(), Vec::new());
        let (mut failed, mut unstable, mut snapped) = (0, 0, 0);
        let mut first_failure = None;
        let mut slowest = (0.0f64, String::new());
        let mut first_unstable = None;
        for (k, q) in qs.iter().enumerate() {
            let w = wrenches[k];
            solver.reset();
            let t0 = Instant::now();
            let r = match method {
                Some(m) => solver.compute(m, q, &w).map(|r| r.solution),
                None => solver.solve(q, &w),
            };
            let seconds = t0.elapsed().as_secs_f64();
            times.push(seconds);
            if seconds > slowest.0 {
                slowest = (
                    seconds,
                    format!("q = {q:?}, wrench = {:?}", w.to_force_first()),
                );
            }
            let s = match r {
                Ok(s) => s,
                Err(e) => {
                    failed += 1;
                    first_failure.get_or_insert(format!("q = {q:?}: {e}"));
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
            reference.reset();
            if let Ok(rf) = reference.solve(q, &w) {
                errors.push(
                    (s.world_from_tip.translation.vector - rf.world_from_tip.translation.vector)
                        .norm(),
                );
            }
        }
        let max = times.iter().copied().fold(0.0f64, f64::max);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let emax = errors.iter().copied().fold(0.0f64, f64::max);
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
        if let Some(f) = first_failure {
            writeln!(out, "  first failure: {f}")?;
        }
        if let Some(u) = first_unstable {
            writeln!(out, "  first unstable: {u}")?;
        }
        writeln!(out, "  slowest ({:.1} ms): {}", 1e3 * slowest.0, slowest.1)?;
    }
    writeln!(
        out,
        "\ntimes: wall time of one cold solve (path + solve + J + C + stability, as `ctr solve`); \
         unstable: the conjugate-point test found the returned equilibrium unstable; snapped: \
         the path crossed a fold; tip err: ‖p − p_ref‖ (m) against the reference"
    )?;
    Ok(())
}
