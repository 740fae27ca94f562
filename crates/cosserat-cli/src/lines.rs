//! What every batch command shares: the error kinds of a line, its error object, the summary
//! line and the exit rule (any line without a solution makes the exit code non-zero).

use cosserat::SolveError;
use serde::Serialize;

/// Why a line produced no solution; the same kinds for every robot type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
    /// Not JSON, or not the line format (unknown field, wrong type or length).
    Malformed,
    /// Well formed, but a value is invalid (non-finite load, invalid configuration, unknowns
    /// of the wrong length).
    InvalidInput,
    /// The solve ran and did not converge.
    DidNotConverge,
    /// The solve converged; its Jacobian / compliance (or stability) computation failed.
    SensitivityFailed,
}

/// The error object of a line.
#[derive(Clone, Debug, Serialize)]
pub struct ErrorJson {
    /// The kind.
    pub kind: ErrorKind,
    /// One line: what and with which numbers.
    pub message: String,
    /// Newton iterations, where a solve ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// The residual norm reached, where a solve ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual_norm: Option<f64>,
    /// Time spent on the line (s), where a solve ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solve_seconds: Option<f64>,
}

impl ErrorJson {
    /// An error without a solve (malformed or invalid input).
    pub fn input(kind: ErrorKind, line: usize, message: impl std::fmt::Display) -> Self {
        Self {
            kind,
            message: format!("line {line}: {message}"),
            iterations: None,
            residual_norm: None,
            solve_seconds: None,
        }
    }

    /// A failed solve (or sensitivity computation) with the statistics the error carries.
    pub fn solve(kind: ErrorKind, line: usize, error: &anyhow::Error, solve_seconds: f64) -> Self {
        let solve_error = error
            .downcast_ref::<SolveError>()
            .or_else(|| match error.downcast_ref::<cosserat::ctr::CtrError>() {
                Some(cosserat::ctr::CtrError::Solve(s)) => Some(s),
                _ => None,
            })
            .or_else(|| match error.downcast_ref::<cosserat::tdcr::TdcrError>() {
                Some(cosserat::tdcr::TdcrError::Solve(s)) => Some(s),
                _ => None,
            });
        let (iterations, residual_norm) = match solve_error {
            Some(SolveError::DidNotConverge {
                iterations,
                residual_norm,
                ..
            }) => (Some(*iterations), Some(*residual_norm)),
            _ => (None, None),
        };
        Self {
            kind,
            message: format!("line {line}: {error:#}"),
            iterations,
            residual_norm,
            solve_seconds: Some(solve_seconds),
        }
    }
}

/// The output line in place of a solution.
#[derive(Serialize)]
pub struct ErrorLine {
    /// The input line (1-based).
    pub line: usize,
    /// Always false.
    pub converged: bool,
    /// What went wrong.
    pub error: ErrorJson,
}

/// What a batch did, for the summary and the exit code.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct BatchSummary {
    /// Non-blank input lines.
    pub lines: usize,
    /// Lines solved to tolerance.
    pub converged: usize,
    /// Lines rescued by load continuation (rod) or that snapped on their path (CTR).
    pub continued: usize,
    /// Converged lines whose equilibrium the stability test found unstable.
    pub unstable: usize,
    /// Lines per error kind: malformed, invalid input, did not converge, sensitivity failed.
    pub errors: [usize; 4],
    /// Seconds per converged line, in input order.
    pub solve_seconds: Vec<f64>,
}

impl BatchSummary {
    /// Counts an error of `kind`.
    pub fn count(&mut self, kind: ErrorKind) {
        self.errors[kind as usize] += 1;
    }

    /// Lines that did not produce a solution.
    pub fn failures(&self) -> usize {
        self.errors.iter().sum()
    }

    /// One line for stderr; `continued` names what [`Self::continued`] counts and `settings`
    /// is the settings object (JSON) the batch ran with.
    pub fn line(&self, command: &str, continued: &str, settings: &str) -> String {
        let mut t = self.solve_seconds.clone();
        t.sort_by(f64::total_cmp);
        let median = if t.is_empty() {
            f64::NAN
        } else {
            t[t.len() / 2]
        };
        let total: f64 = t.iter().sum();
        let [malformed, invalid, failed, sensitivity] = self.errors;
        format!(
            "{command}: {} lines, {} converged ({} {continued}, {} unstable), {failed} did not \
             converge, {sensitivity} sensitivity failed, {invalid} invalid input, {malformed} \
             malformed; median solve {:.1} µs, total {:.3} s; settings {settings}",
            self.lines,
            self.converged,
            self.continued,
            self.unstable,
            median * 1e6,
            total
        )
    }

    /// The exit message when some line produced no solution.
    pub fn failure_message(&self) -> Option<String> {
        (self.failures() > 0).then(|| {
            format!(
                "{} of {} lines produced no solution (see their \"error\" objects)",
                self.failures(),
                self.lines
            )
        })
    }
}

/// What a solved line tells the batch loop besides its output object.
pub struct Solved<T> {
    /// The output object (the line number and the settings are added by the loop).
    pub output: T,
    /// All the line's work (s).
    pub solve_seconds: f64,
    /// Whether the line needed a continuation or snapped on its path
    /// ([`BatchSummary::continued`]).
    pub continued: bool,
    /// The stability verdict, where the test ran.
    pub stable: Option<bool>,
    /// The stderr warning of an unstable equilibrium.
    pub warning: Option<String>,
}

/// The batch loop every robot shares: reads `cases` (one JSON object of type `L` per line; blank
/// lines skipped), hands each parsed line to `solve` with its 1-based number, and writes one
/// output line per input line — the solved object with `line` and `settings` (every output
/// carries them), or an
/// [`ErrorLine`] — counting both in the returned summary. `what` names the file in errors.
pub fn run_batch<L, T>(
    cases: &std::path::Path,
    what: &str,
    settings: &serde_json::Value,
    out: &mut dyn std::io::Write,
    mut solve: impl FnMut(usize, L) -> Result<Solved<T>, ErrorJson>,
) -> anyhow::Result<BatchSummary>
where
    L: serde::de::DeserializeOwned,
    T: Serialize,
{
    use anyhow::Context;
    use std::io::BufRead;
    let file = std::fs::File::open(cases)
        .with_context(|| format!("cannot read {what} {}", cases.display()))?;
    let mut summary = BatchSummary::default();
    for (index, text) in std::io::BufReader::new(file).lines().enumerate() {
        let line = index + 1;
        let text =
            text.with_context(|| format!("cannot read line {line} of {}", cases.display()))?;
        if text.trim().is_empty() {
            continue;
        }
        summary.lines += 1;
        let result = serde_json::from_str::<L>(&text)
            .map_err(|e| ErrorJson::input(ErrorKind::Malformed, line, e))
            .and_then(|parsed| solve(line, parsed));
        let json = match result {
            Ok(solved) => {
                summary.converged += 1;
                summary.solve_seconds.push(solved.solve_seconds);
                summary.continued += usize::from(solved.continued);
                if solved.stable == Some(false) {
                    summary.unstable += 1;
                    if let Some(w) = &solved.warning {
                        eprintln!("{w}");
                    }
                }
                let mut v = serde_json::to_value(&solved.output)?;
                if let Some(map) = v.as_object_mut() {
                    map.insert("line".into(), line.into());
                    map.insert("settings".into(), settings.clone());
                }
                serde_json::to_string(&v)?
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
    Ok(summary)
}
