//! `cosserat rod batch`: a sequence of tip loads, each warm-started from the previous solution
//! (the control-loop case), one JSON object out per line in.

use crate::args::BatchArgs;
use crate::lines::{BatchSummary, ErrorJson, ErrorKind, Solved, run_batch};
use crate::output::{self, RodSettingsJson, StabilityJson, StatsJson};
use crate::scenario::{Scenario, WrenchSpec};
use crate::{compliance, solvers};
use anyhow::Result;
use cosserat::RodSolver;
use cosserat::jacobian::{RodModel, RodStability};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::time::Instant;

/// One input line.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LoadLine {
    #[serde(default)]
    force: [f64; 3],
    #[serde(default)]
    moment: [f64; 3],
    /// Start this line from the straight rod instead of the previous solution.
    #[serde(default)]
    reset: bool,
}

/// One output line for a solved input line.
#[derive(Serialize)]
struct SolvedLine {
    #[serde(flatten)]
    stats: StatsJson,
    /// All the work of the line: solve, stability test and compliance.
    solve_seconds: f64,
    /// Its parts.
    seconds: output::SecondsJson,
    tip_position: [f64; 3],
    tip_rotation: [[f64; 3]; 3],
    force: [f64; 3],
    moment: [f64; 3],
    /// Tip compliance (6 × 6 rows), with `--compliance`.
    #[serde(skip_serializing_if = "Option::is_none")]
    tip_compliance: Option<[[f64; 6]; 6]>,
    #[serde(flatten)]
    stability: StabilityJson,
}

/// Runs the command, writing JSON lines to `out`; returns the summary and the settings (JSON).
pub fn run(args: &BatchArgs, out: &mut dyn Write) -> Result<(BatchSummary, String)> {
    let scenario = Scenario::load(&args.scenario)?;
    let (settings, mut solver) = solvers::from_args(&args.solver, &scenario.rod)?;
    let settings_value = serde_json::to_value(RodSettingsJson::new(
        &settings,
        &args.solver,
        args.compliance,
    ))?;
    let settings_json = settings_value.to_string();
    let model = RodModel::new(scenario.rod.clone());
    let mut engine = match args.compliance {
        Some(method) => Some(compliance::Engine::new(method, &settings, &model, &[])?),
        None => None,
    };
    if let Some(e) = engine.as_mut() {
        e.set_stability_test(args.solver.stability.on());
    }
    // With `--compliance dp` the test runs in the compliance's own pass.
    let in_dp_pass = args.compliance == Some(crate::args::ComplianceArg::Dp);
    let mut stability = if args.solver.stability.on() && !in_dp_pass {
        Some(RodStability::new(&model)?)
    } else {
        None
    };
    let summary = run_batch(&args.loads, "loads", &settings_value, out, |line, load| {
        solve_line(
            solver.as_mut(),
            engine.as_mut(),
            stability.as_mut(),
            load,
            line,
        )
    })?;
    Ok((summary, settings_json))
}

fn solve_line(
    solver: &mut dyn RodSolver,
    compliance: Option<&mut compliance::Engine<'_>>,
    stability: Option<&mut RodStability<'_>>,
    load: LoadLine,
    line: usize,
) -> Result<Solved<SolvedLine>, ErrorJson> {
    let wrench = WrenchSpec {
        force: load.force,
        moment: load.moment,
    }
    .to_wrench();
    wrench
        .validate()
        .map_err(|e| ErrorJson::input(ErrorKind::InvalidInput, line, e))?;
    if load.reset {
        solver.reset();
    }
    let start = Instant::now();
    let stats = match solver.solve(&wrench) {
        Ok(stats) => stats,
        Err(e) => {
            // The state is the failed iterate; the next line starts from the straight rod.
            solver.reset();
            return Err(ErrorJson::solve(
                ErrorKind::DidNotConverge,
                line,
                &e.into(),
                start.elapsed().as_secs_f64(),
            ));
        }
    };
    let solved = start.elapsed().as_secs_f64();
    let sensitivity_error = |e: anyhow::Error, start: Instant| {
        ErrorJson::solve(
            ErrorKind::SensitivityFailed,
            line,
            &e,
            start.elapsed().as_secs_f64(),
        )
    };
    let mut seconds = output::SecondsJson {
        solve: solved,
        ..Default::default()
    };
    let mut test = match stability {
        Some(t) => {
            let t0 = Instant::now();
            let st = t
                .test(solver, &wrench)
                .map_err(|e| sensitivity_error(e.into(), start))?;
            seconds.stability = Some(t0.elapsed().as_secs_f64());
            Some(st)
        }
        None => None,
    };
    let tip_compliance = match compliance {
        Some(engine) => {
            let t0 = Instant::now();
            let result = engine
                .compute(solver, &wrench, &[])
                .map_err(|e| sensitivity_error(e, start))?;
            seconds.sensitivities = Some(t0.elapsed().as_secs_f64());
            test = test.or(result.stability);
            Some(compliance::rows6(&result.tip))
        }
        None => None,
    };
    let solve_seconds = start.elapsed().as_secs_f64();
    let stability: StabilityJson = test.into();
    let (tip_position, tip_rotation) = output::tip_parts(&solver.world_from_tip());
    Ok(Solved {
        solve_seconds,
        continued: stats.continuation_steps > 0,
        stable: stability.stable,
        warning: stability.warning(&format!("line {line}")),
        output: SolvedLine {
            stats: (&stats).into(),
            solve_seconds,
            seconds,
            tip_position,
            tip_rotation,
            force: load.force,
            moment: load.moment,
            tip_compliance,
            stability,
        },
    })
}
