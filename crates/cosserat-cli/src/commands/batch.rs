//! `cosserat rod batch`: a sequence of tip loads, each warm-started from the previous solution
//! (the control-loop case), one JSON object out per line in.

use crate::args::BatchArgs;
use crate::output::{self, StabilityJson, StatsJson};
use crate::scenario::{Scenario, WrenchSpec};
use crate::{compliance, solvers};
use anyhow::{Context, Result};
use cosserat::jacobian::{RodModel, RodStability};
use cosserat::{RodSolver, SolveError};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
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
    line: usize,
    #[serde(flatten)]
    stats: StatsJson,
    solve_seconds: f64,
    tip_position: [f64; 3],
    tip_rotation: [[f64; 3]; 3],
    force: [f64; 3],
    moment: [f64; 3],
    /// Tip compliance (6 × 6 rows), with `--compliance`.
    #[serde(skip_serializing_if = "Option::is_none")]
    compliance: Option<[[f64; 6]; 6]>,
    #[serde(flatten)]
    stability: StabilityJson,
}

/// An error object in place of an output line.
#[derive(Serialize)]
struct ErrorLine {
    line: usize,
    converged: bool,
    error: ErrorJson,
}

#[derive(Serialize)]
struct ErrorJson {
    kind: &'static str,
    message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    iterations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    residual_norm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    solve_seconds: Option<f64>,
}

/// What a batch did, for the summary and the exit code.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct BatchSummary {
    /// Non-blank input lines.
    pub lines: usize,
    /// Lines solved to tolerance.
    pub converged: usize,
    /// Lines that could not be parsed or validated.
    pub malformed: usize,
    /// Lines whose solve failed (after continuation).
    pub failed: usize,
    /// Lines rescued by load continuation.
    pub continued: usize,
    /// Converged lines whose equilibrium the stability test found unstable.
    pub unstable: usize,
    /// Solver seconds per converged line, in input order.
    pub solve_seconds: Vec<f64>,
}

impl BatchSummary {
    /// Lines that did not produce a solution.
    pub fn errors(&self) -> usize {
        self.malformed + self.failed
    }

    /// One line for stderr.
    pub fn line(&self) -> String {
        let mut t = self.solve_seconds.clone();
        t.sort_by(f64::total_cmp);
        let median = if t.is_empty() {
            f64::NAN
        } else {
            t[t.len() / 2]
        };
        let total: f64 = t.iter().sum();
        format!(
            "batch: {} lines, {} converged ({} by load continuation, {} unstable), {} failed to \
             converge, {} malformed; median solve {:.1} µs, total solver time {:.3} s",
            self.lines,
            self.converged,
            self.continued,
            self.unstable,
            self.failed,
            self.malformed,
            median * 1e6,
            total
        )
    }
}

/// Runs the command, writing JSON lines to `out`.
pub fn run(args: &BatchArgs, out: &mut dyn Write) -> Result<BatchSummary> {
    let scenario = Scenario::load(&args.scenario)?;
    let (settings, mut solver) = solvers::from_args(&args.solver, &scenario.rod)?;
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
    let file = std::fs::File::open(&args.loads)
        .with_context(|| format!("cannot read loads {}", args.loads.display()))?;
    let reader = std::io::BufReader::new(file);
    let mut summary = BatchSummary::default();
    for (index, text) in reader.lines().enumerate() {
        let line = index + 1;
        let text =
            text.with_context(|| format!("cannot read line {line} of {}", args.loads.display()))?;
        if text.trim().is_empty() {
            continue;
        }
        summary.lines += 1;
        let json = match solve_line(
            solver.as_mut(),
            engine.as_mut(),
            stability.as_mut(),
            &text,
            line,
            &mut summary,
        ) {
            Ok(solved) => serde_json::to_string(&solved)?,
            Err(error) => serde_json::to_string(&ErrorLine {
                line,
                converged: false,
                error,
            })?,
        };
        writeln!(out, "{json}")?;
    }
    out.flush()?;
    Ok(summary)
}

fn solve_line(
    solver: &mut dyn RodSolver,
    compliance: Option<&mut compliance::Engine<'_>>,
    stability: Option<&mut RodStability<'_>>,
    text: &str,
    line: usize,
    summary: &mut BatchSummary,
) -> Result<SolvedLine, ErrorJson> {
    let malformed = |message: String, summary: &mut BatchSummary| {
        summary.malformed += 1;
        ErrorJson {
            kind: "malformed",
            message,
            iterations: None,
            residual_norm: None,
            solve_seconds: None,
        }
    };
    let load: LoadLine = match serde_json::from_str(text) {
        Ok(load) => load,
        Err(e) => return Err(malformed(format!("line {line}: {e}"), summary)),
    };
    let wrench = WrenchSpec {
        force: load.force,
        moment: load.moment,
    }
    .to_wrench();
    if let Err(e) = wrench.validate() {
        return Err(malformed(format!("line {line}: {e}"), summary));
    }
    if load.reset {
        solver.reset();
    }
    let start = Instant::now();
    let result = solver.solve(&wrench).and_then(|stats| {
        let test = match stability {
            Some(t) => Some(t.test(solver, &wrench)?),
            None => None,
        };
        Ok((stats, test))
    });
    let mut solve_seconds = start.elapsed().as_secs_f64();
    match result {
        Ok((stats, mut test)) => {
            let compliance = match compliance {
                Some(engine) => {
                    let start = Instant::now();
                    let c = engine.compute(solver, &wrench, &[]);
                    solve_seconds += start.elapsed().as_secs_f64();
                    match c {
                        Ok(result) => {
                            test = test.or(result.stability);
                            Some(compliance::rows6(&result.tip))
                        }
                        Err(e) => {
                            summary.failed += 1;
                            return Err(ErrorJson {
                                kind: "compliance_failed",
                                message: format!("line {line}: {e:#}"),
                                iterations: None,
                                residual_norm: None,
                                solve_seconds: Some(solve_seconds),
                            });
                        }
                    }
                }
                None => None,
            };
            let stability: StabilityJson = test.into();
            if stability.stable == Some(false) {
                summary.unstable += 1;
                if let Some(w) = stability.warning(&format!("line {line}")) {
                    eprintln!("{w}");
                }
            }
            summary.converged += 1;
            if stats.continuation_steps > 0 {
                summary.continued += 1;
            }
            summary.solve_seconds.push(solve_seconds);
            let (tip_position, tip_rotation) = output::tip_parts(&solver.world_from_tip());
            Ok(SolvedLine {
                line,
                stats: (&stats).into(),
                solve_seconds,
                tip_position,
                tip_rotation,
                force: load.force,
                moment: load.moment,
                compliance,
                stability,
            })
        }
        Err(e) => {
            summary.failed += 1;
            // The state is the failed iterate; the next line starts from the straight rod.
            solver.reset();
            let (iterations, residual_norm) = match &e {
                SolveError::DidNotConverge {
                    iterations,
                    residual_norm,
                    ..
                } => (Some(*iterations), Some(*residual_norm)),
                SolveError::Model(_)
                | SolveError::SingularShootingJacobian { .. }
                | SolveError::IntegrationFailed { .. } => (None, None),
            };
            Err(ErrorJson {
                kind: "did_not_converge",
                message: format!("line {line}: {e}"),
                iterations,
                residual_norm,
                solve_seconds: Some(solve_seconds),
            })
        }
    }
}
