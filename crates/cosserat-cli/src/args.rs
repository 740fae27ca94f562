//! Command-line arguments (raw, as clap parses them). They are validated and turned into library
//! options in [`crate::solvers`] and the command modules.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Cosserat-rod statics for continuum robots.
#[derive(Debug, Parser)]
#[command(name = "cosserat", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Single-rod statics: solve one scenario or a batch of tip loads.
    #[command(subcommand)]
    Rod(RodCommand),
    /// The collocation paper's Fig. 4 cases by both solvers: a comparison table and an SVG figure.
    Demo(DemoArgs),
    /// Benchmark programs that print rates and accuracy side by side.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Regenerate a paper's tables and figures (`collocation`).
    Reproduce(ReproduceArgs),
}

/// `cosserat reproduce`
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// The paper: `collocation` (Orekhov & Simaan).
    pub paper: String,
    /// Output directory [default: target/reproduce/PAPER].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads for independent load sequences (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Run only these experiments (comma-separated names, e.g. `table1,fig2`).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
}

/// `cosserat rod …`
#[derive(Debug, Subcommand)]
pub enum RodCommand {
    /// Solve a scenario for its tip load and print the shape.
    Solve(SolveArgs),
    /// Solve a sequence of tip loads (JSON lines), each warm-started from the previous solution.
    Batch(BatchArgs),
}

/// `cosserat bench …`
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Solve rate and accuracy of each rod solver on the collocation paper's 2,187-solve set.
    Rod(BenchRodArgs),
}

/// Which solver to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Chebyshev collocation on the curvature with Magnus-expansion frames.
    Collocation,
    /// Shooting on the base curvature with exact variational sensitivities.
    Shooting,
}

/// Which collocation equation is left out (see `OmittedEquation` in the library).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OmittedArg {
    /// The equation at the node nearest the base.
    NearestBase,
    /// The equation at the node nearest the tip (the paper's eq. 13).
    NearestTip,
}

/// The shooting solver's integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Classic 4th-order Runge–Kutta (Munthe-Kaas), fixed step.
    Rk4,
    /// Dormand–Prince 5(4), adaptive step with error control.
    Dp45,
    /// 4th-order Adams–Bashforth, fixed step.
    Ab4,
}

/// A Jacobian paper method for `--compliance`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ComplianceArg {
    /// Derivative propagation (one augmented integration).
    Dp,
    /// IVP finite differences (perturbed initial-value problems, eqs. 8–9).
    IvpFd,
    /// BVP finite differences (re-solve per perturbed wrench component, eq. 4).
    BvpFd,
}

/// Output format of `rod solve`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// One JSON object.
    Json,
    /// A human-readable table.
    Table,
}

/// Solver selection and settings shared by the rod commands.
#[derive(Clone, Debug, Args)]
pub struct SolverArgs {
    /// Solver.
    #[arg(long, value_enum, default_value_t = Method::Collocation)]
    pub method: Method,
    /// Collocation: polynomial degree n (n + 1 Chebyshev nodes), n ≥ 2.
    #[arg(long, default_value_t = 10)]
    pub nodes: usize,
    /// Collocation: order of the Magnus expansion (4 or 6).
    #[arg(long, default_value_t = 6)]
    pub magnus_order: u32,
    /// Collocation: which node's curvature equation is left out to make eq. 13 square
    /// (`nearest-tip` is the paper's choice; `nearest-base` is 10–20× more accurate).
    #[arg(long, value_enum, default_value_t = OmittedArg::NearestBase)]
    pub omitted_equation: OmittedArg,
    /// Shooting: integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Dp45)]
    pub integrator: IntegratorArg,
    /// Shooting with rk4/ab4: step length in metres (the step count is ⌈L / H⌉).
    #[arg(long, conflicts_with = "tolerance")]
    pub step: Option<f64>,
    /// Shooting with dp45: local error tolerance (relative and absolute).
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Newton/Levenberg–Marquardt iterations per attempt (a bound on a control loop's time).
    #[arg(long, default_value_t = 50)]
    pub max_iterations: usize,
}

/// `cosserat rod solve`
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Scenario file (TOML; see the README).
    pub scenario: PathBuf,
    /// Solver selection and settings.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Sample the shape at K evenly spaced arc lengths from 0 to L (K ≥ 2).
    #[arg(long, conflicts_with = "at")]
    pub samples: Option<usize>,
    /// Sample the shape at these arc lengths (metres, comma-separated).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub at: Option<Vec<f64>>,
    /// Also write the samples as CSV to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Add the compliance (6 × 6, rows [v; ω], columns [f; l]) at the tip and at each sample.
    #[arg(long, value_enum)]
    pub compliance: Option<ComplianceArg>,
}

/// `cosserat rod batch`
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Scenario file (TOML); each load line replaces its tip load.
    pub scenario: PathBuf,
    /// Load lines: `{"force": [fx, fy, fz], "moment": [mx, my, mz]}` with optional `"reset": true`.
    #[arg(long)]
    pub loads: PathBuf,
    /// Solver selection and settings.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Add each line's tip compliance (6 × 6 rows); `solve_seconds` then includes it.
    #[arg(long, value_enum)]
    pub compliance: Option<ComplianceArg>,
}

/// `cosserat demo`
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Directory for the figure (created if missing).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// `cosserat bench rod`
#[derive(Debug, Args)]
pub struct BenchRodArgs {
    /// Scenario file; the paper's rod when omitted.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Repetitions of the whole set per solver (the median rate is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}
