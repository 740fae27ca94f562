//! `cosserat rod solve`: one scenario, one solve, the shape at the requested arc lengths.

use crate::args::{Format, SolveArgs};
use crate::output::{self, RodSettingsJson, SampleJson, SecondsJson, SolveJson};
use crate::scenario::Scenario;
use crate::{compliance, solvers};
use anyhow::{Context, Result, bail};
use cosserat::jacobian::{RodModel, RodStability};
use std::time::Instant;

/// The arc lengths asked for by `--samples K` or `--at s1,s2,…`, validated against the rod.
pub fn arc_lengths(samples: Option<usize>, at: Option<&[f64]>, length: f64) -> Result<Vec<f64>> {
    match (samples, at) {
        (Some(k), _) => {
            if k < 2 {
                bail!("--samples must be at least 2 (both ends), got {k}");
            }
            Ok((0..k).map(|i| length * i as f64 / (k - 1) as f64).collect())
        }
        (None, Some(list)) => {
            for &s in list {
                if !(s.is_finite() && (0.0..=length).contains(&s)) {
                    bail!("--at: arc length {s} m is outside the rod [0, {length}] m");
                }
            }
            Ok(list.to_vec())
        }
        (None, None) => Ok(Vec::new()),
    }
}

/// Runs the command; returns the text to print.
pub fn run(args: &SolveArgs) -> Result<String> {
    let scenario = Scenario::load(&args.scenario)?;
    let rod = &scenario.rod;
    let at = arc_lengths(args.samples, args.at.as_deref(), rod.length())?;
    let (settings, mut solver) = solvers::from_args(&args.solver, rod)?;
    let load = crate::commands::robot_args::load_of(&args.load, None, scenario.tip_load)?;
    let start = Instant::now();
    let stats = solver.solve_from_straight(&load)?;
    let mut seconds = SecondsJson {
        solve: start.elapsed().as_secs_f64(),
        ..SecondsJson::default()
    };
    let model = RodModel::new(rod.clone());
    // With `--compliance dp` the test runs in the compliance's own pass (below).
    let in_dp_pass = args.compliance == Some(crate::args::ComplianceArg::Dp);
    let mut stability = if args.solver.stability.on() && !in_dp_pass {
        let t0 = Instant::now();
        let st = RodStability::new(&model)?.test(solver.as_ref(), &load)?;
        seconds.stability = Some(t0.elapsed().as_secs_f64());
        Some(st)
    } else {
        None
    };
    let mut samples: Vec<SampleJson> = solver.samples(&at)?.iter().map(Into::into).collect();
    let (tip_position, tip_rotation) = output::tip_parts(&solver.world_from_tip());
    let mut tip_compliance = None;
    if let Some(method) = args.compliance {
        let mut engine = compliance::Engine::new(method, &settings, &model, &at)?;
        let t0 = Instant::now();
        let result = engine.compute(solver.as_ref(), &load, &at)?;
        seconds.sensitivities = Some(t0.elapsed().as_secs_f64());
        tip_compliance = Some(compliance::rows6(&result.tip));
        if args.solver.stability.on() && in_dp_pass {
            stability = result.stability;
        }
        for (sample, c) in samples.iter_mut().zip(&result.samples) {
            sample.compliance = Some(compliance::rows6(c));
        }
    }
    let solve_seconds =
        seconds.solve + seconds.stability.unwrap_or(0.0) + seconds.sensitivities.unwrap_or(0.0);
    let report = SolveJson {
        scenario: scenario.name.clone(),
        settings: RodSettingsJson::new(&settings, &args.solver, args.compliance),
        stats: (&stats).into(),
        solve_seconds,
        seconds,
        tip_position,
        tip_rotation,
        force: output::arr(&load.force),
        moment: output::arr(&load.moment),
        tip_compliance,
        stability: stability.into(),
        samples,
    };
    if let Some(w) = report
        .stability
        .warning(&format!("scenario {}", scenario.name))
    {
        eprintln!("{w}");
    }
    if let Some(path) = &args.csv {
        std::fs::write(path, output::csv(&report.samples))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(w) = &report.stats.magnus_bound_warning {
        eprintln!(
            "warning: Magnus step {} exceeds the convergence bound (∫‖X‖ds = {:.3} > π); \
             use more nodes",
            w.step, w.integral
        );
    }
    Ok(match args.format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        Format::Table => output::table(&report),
    })
}
