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
    /// Concentric-tube robots: solve configurations, batches, resolved-rate servoing.
    #[command(subcommand)]
    Ctr(CtrCommand),
    /// Tendon-driven robots: solve tensions or tendon displacements, batches, figures.
    #[command(subcommand)]
    Tdcr(TdcrCommand),
    /// Regenerate a paper's tables and figures (`collocation`, `jacobians`).
    Reproduce(ReproduceArgs),
}

/// `cosserat ctr …`
#[derive(Debug, Subcommand)]
pub enum CtrCommand {
    /// Solve one configuration q under a tip wrench: shape, tip pose, J, C.
    Solve(CtrSolveArgs),
    /// Solve a sequence of configurations (JSON lines), each warm-started from the previous one.
    Batch(CtrBatchArgs),
    /// Resolved-rate servoing of the tip along a path (a letter "V"), unloaded and loaded.
    Servo(CtrServoArgs),
}

/// The Jacobian method of the CTR commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum JacobianArg {
    /// Derivative propagation.
    Dp,
    /// IVP finite differences.
    IvpFd,
    /// BVP finite differences.
    BvpFd,
    /// No Jacobian or compliance.
    None,
}

/// The integrator of the CTR commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CtrIntegratorArg {
    /// Adaptive Dormand–Prince 5(4) with error control (accuracy first).
    Dp45,
    /// Dormand–Prince 5 weights at a fixed step (the paper's RK 4/5).
    Rk45,
    /// Bogacki–Shampine 3 weights at a fixed step (the paper's RK 2/3).
    Rk23,
    /// Adams–Bashforth 4 at a fixed step (the paper's AB 4).
    Ab4,
    /// Classical RK4 at a fixed step.
    Rk4,
}

/// Integration and Newton settings of the CTR commands (defaults: `CtrOptions::default()`).
#[derive(Clone, Debug, Args)]
pub struct CtrIntegrationArgs {
    /// Integrator.
    #[arg(long, value_enum, default_value_t = CtrIntegratorArg::Dp45)]
    pub integrator: CtrIntegratorArg,
    /// Fixed-step integrators: maximum step length (m); each interval between tube ends and
    /// curvature steps is split into equal steps no longer than this [default: 0.01].
    #[arg(long, conflicts_with = "tolerance")]
    pub step: Option<f64>,
    /// dp45: the local error tolerance per step (relative and absolute) [default: 1e-10].
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Newton iterations per solve (a bound on a control loop's time).
    #[arg(long, default_value_t = cosserat::solver::NewtonOptions::DEFAULT_MAX_ITERATIONS)]
    pub max_iterations: usize,
    /// Newton's residual tolerance (1/m) [default: 1e-12; the Jacobian paper's setting with
    /// a 0.01 m fixed step is 1e-9].
    #[arg(long)]
    pub newton_tolerance: Option<f64>,
}

/// Solver settings shared by the CTR commands.
#[derive(Clone, Debug, Args)]
pub struct CtrSolverArgs {
    /// Jacobian and compliance method.
    #[arg(long, value_enum, default_value_t = JacobianArg::Dp)]
    pub jacobian: JacobianArg,
    /// Integration and Newton settings.
    #[command(flatten)]
    pub integration: CtrIntegrationArgs,
    /// The elastic-stability test (conjugate points along s): `stable`, `stability_margin`.
    #[arg(long, value_enum, default_value_t = StabilityArg::On)]
    pub stability: StabilityArg,
}

/// The tip load, world frame: the same words for every robot.
#[derive(Clone, Debug, Default, Args)]
pub struct LoadArgs {
    /// Tip force fx,fy,fz (N), world frame [default: 0,0,0].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub force: Option<Vec<f64>>,
    /// Tip moment lx,ly,lz (N·m), world frame [default: 0,0,0].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub moment: Option<Vec<f64>>,
}

/// `--stability on|off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StabilityArg {
    /// Run the test (in the derivative-propagation pass when J and C are computed by `dp`).
    On,
    /// Skip it (`stable` and `stability_margin` are then null).
    Off,
}

impl StabilityArg {
    /// Whether the test runs.
    pub fn on(self) -> bool {
        self == Self::On
    }
}

/// `cosserat ctr solve`
#[derive(Debug, Args)]
pub struct CtrSolveArgs {
    /// Robot file (TOML; see the README).
    pub robot: PathBuf,
    /// Configuration α₁…α_n (rad), β₁…β_n (m), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true
    )]
    pub q: Vec<f64>,
    /// The tip load.
    #[command(flatten)]
    pub load: LoadArgs,
    /// Deprecated alias of `--force`/`--moment`: the six-vector [f; l] = fx,fy,fz,lx,ly,lz
    /// (N, N·m), world frame.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true,
          conflicts_with_all = ["force", "moment"])]
    pub wrench: Option<Vec<f64>>,
    /// Solver settings.
    #[command(flatten)]
    pub solver: CtrSolverArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Also report the robot (and J, C) at these arc lengths (m, comma-separated).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub at: Option<Vec<f64>>,
    /// Start Newton from these base unknowns y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0) (1/m; a
    /// solution's `unknowns`) instead of the quasi-static path from the aligned robot: picks
    /// the branch.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub unknowns: Option<Vec<f64>>,
}

/// `cosserat ctr batch`
#[derive(Debug, Args)]
pub struct CtrBatchArgs {
    /// Robot file (TOML).
    pub robot: PathBuf,
    /// Case lines: `{"q": [...], "force": [fx, fy, fz], "moment": [lx, ly, lz]}` (loads optional,
    /// world frame; `"wrench": [f; l]` is a deprecated alias) with optional `"reset": true` (the
    /// next solve is cold: the quasi-static path) and `"unknowns": [...]` (start from them).
    #[arg(long)]
    pub cases: PathBuf,
    /// Solver settings.
    #[command(flatten)]
    pub solver: CtrSolverArgs,
}

/// `cosserat ctr servo`
#[derive(Debug, Args)]
pub struct CtrServoArgs {
    /// Robot file (TOML).
    pub robot: PathBuf,
    /// The path: `v` (the outline of a letter V).
    #[arg(long, default_value = "v")]
    pub path: String,
    /// Starting configuration α₁…α_n (rad), β₁…β_n (m) [default for 3 tubes:
    /// 0,0,0,-0.25,-0.15,-0.05]; `--q0` is a deprecated alias.
    #[arg(
        long,
        visible_alias = "q0",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub q: Option<Vec<f64>>,
    /// Width and height of the V (m), at most 0.2.
    #[arg(long, default_value_t = 0.03)]
    pub size: f64,
    /// Integration and Newton settings (J by derivative propagation).
    #[command(flatten)]
    pub integration: CtrIntegrationArgs,
    /// Output directory for the figures and the CSV.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// `cosserat reproduce`
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// The paper: `collocation` (Orekhov & Simaan) or `jacobians` (Rucker & Webster).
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
    /// Warm-started rates of a concentric-tube robot (forward solve; forward solve + J + C by
    /// derivative propagation) along smooth trajectories, with their accuracy.
    Ctr(BenchCtrArgs),
    /// Cold solves of a concentric-tube robot (the quasi-static path from the aligned robot) on
    /// random valid configurations, unloaded and loaded: time per solve (median, max),
    /// failures, stability, snap-throughs, and the tip against a tight-tolerance reference.
    CtrCold(BenchCtrColdArgs),
    /// Warm-started rates of a tendon-driven robot along smooth trajectories on which every
    /// tendon moves, unloaded and under a turning tip force: library calls and `tdcr batch`
    /// itself, forward and with J + C, beside the Newton passes per solve and the tip error
    /// against a dp45 1e-12 run of the same trajectory.
    TdcrWarm(BenchTdcrWarmArgs),
}

/// `cosserat bench tdcr-warm`
#[derive(Debug, Args)]
pub struct BenchTdcrWarmArgs {
    /// Robot file (TOML); the Rao et al. 2021 benchmark robot (`scenarios/tdcr-two-segment.toml`)
    /// when omitted.
    pub robot: Option<PathBuf>,
    /// Phases of the trajectories (`fixtures::tdcr_trajectory`), comma-separated: each phase is
    /// another trajectory (other tension phases, another start direction of the force).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "0.7,2.3,4.1"
    )]
    pub phases: Vec<f64>,
    /// Time step of the trajectories (`t = k·dt`).
    #[arg(long, default_value_t = 0.005)]
    pub dt: f64,
    /// Magnitude of the turning tip force of the loaded rows (N).
    #[arg(long, default_value_t = 0.2)]
    pub force: f64,
    /// Configurations per trajectory.
    #[arg(long, default_value_t = 2000)]
    pub configurations: usize,
    /// Repetitions of each trajectory (the median rate is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// The tip is compared with the reference at every this many configurations.
    #[arg(long, default_value_t = 10)]
    pub accuracy_every: usize,
    /// Solver settings (the `tdcr batch` defaults unless given; the forward columns run with
    /// `--jacobian none --stability off`, the J + C columns with `--jacobian dp` and the given
    /// `--stability`).
    #[command(flatten)]
    pub solver: TdcrSolverArgs,
}

/// `cosserat bench ctr-cold`
#[derive(Debug, Args)]
pub struct BenchCtrColdArgs {
    /// Robot file (TOML); the Jacobian paper's Table I robot when omitted (`--robot FILE` is a
    /// deprecated alias).
    #[arg(conflicts_with = "robot_flag")]
    pub robot: Option<PathBuf>,
    /// Deprecated alias of the positional ROBOT.
    #[arg(long = "robot", id = "robot_flag", hide = true)]
    pub robot_flag: Option<PathBuf>,
    /// Random configurations per load case.
    #[arg(long, default_value_t = 100)]
    pub configurations: usize,
    /// Seed of the random configurations and wrenches.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The load cases, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "none,down,mixed"
    )]
    pub cases: Vec<ColdLoadCase>,
    /// The tip force (N) of the `down` and `random-force` cases.
    #[arg(long, default_value_t = 0.4)]
    pub force_magnitude: f64,
    /// Skip the tip comparison with the reference solve (halves the run time).
    #[arg(long)]
    pub no_reference: bool,
    /// How many of the slowest cases (and of the failures) each case lists.
    #[arg(long, default_value_t = 3)]
    pub list: usize,
    /// Solver settings (the `ctr solve` defaults unless given).
    #[command(flatten)]
    pub solver: CtrSolverArgs,
}

/// A load case of `bench ctr-cold`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColdLoadCase {
    /// No tip load.
    None,
    /// `--force-magnitude` N along −z.
    Down,
    /// `--force-magnitude` N in a random direction (uniform on the sphere) per configuration.
    RandomForce,
    /// Random mixed wrenches: each force component uniform in ±0.3 N, each moment component in
    /// ±5 mN·m.
    Mixed,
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
    /// The collocation solution's own compliance by the implicit-function theorem (with
    /// `--method collocation` only).
    Ift,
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
    /// Collocation: polynomial degree n (n + 1 Chebyshev nodes), n ≥ 2 [default: 10].
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Collocation: order of the Magnus expansion (4 or 6) [default: 6].
    #[arg(long)]
    pub magnus_order: Option<u32>,
    /// Collocation: which node's curvature equation is left out to make eq. 13 square
    /// (`nearest-tip` is the paper's choice; `nearest-base` is 10–20× more accurate)
    /// [default: nearest-base].
    #[arg(long, value_enum)]
    pub omitted_equation: Option<OmittedArg>,
    /// Shooting: integrator [default: dp45].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Shooting with rk4/ab4: maximum step length (m); the rod is split into ⌈L / H⌉ equal
    /// steps [default: 0.001].
    #[arg(long, conflicts_with = "tolerance")]
    pub step: Option<f64>,
    /// Shooting with dp45: the local error tolerance per step (relative and absolute, on the
    /// rotation, p/L and uL) [default: 1e-8].
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Newton/Levenberg–Marquardt iterations per attempt (a bound on a control loop's time).
    #[arg(long, default_value_t = cosserat::solver::NewtonOptions::DEFAULT_MAX_ITERATIONS)]
    pub max_iterations: usize,
    /// The elastic-stability test (conjugate points along s): `stable`, `stability_margin`.
    #[arg(long, value_enum, default_value_t = StabilityArg::On)]
    pub stability: StabilityArg,
}

/// `cosserat rod solve`
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Scenario file (TOML; see the README).
    pub scenario: PathBuf,
    /// The tip load, instead of the scenario's.
    #[command(flatten)]
    pub load: LoadArgs,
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
    /// Load lines: `{"force": [fx, fy, fz], "moment": [lx, ly, lz]}` (N, N·m, world frame; each
    /// optional) with optional `"reset": true`.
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

/// `cosserat bench ctr`
#[derive(Debug, Args)]
pub struct BenchCtrArgs {
    /// Robot file (TOML); the Jacobian paper's Table I robot when omitted (`--robot FILE` is a
    /// deprecated alias).
    #[arg(conflicts_with = "robot_flag")]
    pub robot: Option<PathBuf>,
    /// Deprecated alias of the positional ROBOT.
    #[arg(long = "robot", id = "robot_flag", hide = true)]
    pub robot_flag: Option<PathBuf>,
    /// Centre of the trajectories α₁…α_n (rad), β₁…β_n (m) [default for 3 tubes:
    /// 0,0.5,-0.5,-0.25,-0.15,-0.05]; `--q0` is a deprecated alias.
    #[arg(
        long,
        visible_alias = "q0",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub q: Option<Vec<f64>>,
    /// Integration and Newton settings (the `ctr solve` defaults unless given; the Jacobian
    /// paper's setting is `--integrator ab4 --step 0.01`).
    #[command(flatten)]
    pub integration: CtrIntegrationArgs,
    /// Configurations per trajectory.
    #[arg(long, default_value_t = 2000)]
    pub configurations: usize,
    /// Repetitions of each trajectory (the median rate is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Instead of the trajectory table: every integrator at several steps (and dp45 at several
    /// tolerances) on the fast all-joint trajectory under 0.1 N, rate beside tip error.
    #[arg(long)]
    pub work_precision: bool,
}

/// `cosserat bench rod`
#[derive(Debug, Args)]
pub struct BenchRodArgs {
    /// Scenario file; the paper's rod when omitted (`--scenario FILE` is a deprecated alias).
    #[arg(conflicts_with = "scenario_flag")]
    pub scenario: Option<PathBuf>,
    /// Deprecated alias of the positional SCENARIO.
    #[arg(long = "scenario", id = "scenario_flag", hide = true)]
    pub scenario_flag: Option<PathBuf>,
    /// Repetitions of the whole set per solver (the median rate is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}

/// `cosserat tdcr …`
#[derive(Debug, Subcommand)]
pub enum TdcrCommand {
    /// Solve one actuation (tensions or tendon displacements) under a tip load: shape, disks,
    /// tendons, tip pose, J (columns the tendons), C and the stability test.
    Solve(TdcrSolveArgs),
    /// Solve a sequence of actuations (JSON lines), each warm-started from the previous one.
    Batch(TdcrBatchArgs),
    /// Draw the backbone, the disks and the tendons (SVG, three projections).
    Figure(TdcrFigureArgs),
}

/// The TDCR solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TdcrMethodArg {
    /// Shooting on the base state, Newton with B_u by derivative propagation.
    Shooting,
    /// Chebyshev collocation on the curvature with Magnus frames (Kirchhoff backbone, no
    /// distributed load, tensions only); J, C and the stability test then come from the model
    /// form's pass seeded with its solution.
    Collocation,
}

/// Solver settings of the TDCR commands (defaults: `TdcrOptions::default()`).
#[derive(Clone, Debug, Args)]
pub struct TdcrSolverArgs {
    /// Solver.
    #[arg(long, value_enum, default_value_t = TdcrMethodArg::Shooting)]
    pub method: TdcrMethodArg,
    /// Collocation: polynomial degree n per interval (n + 1 nodes), 2 ≤ n ≤ 40 [default: 10].
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Collocation: order of the Magnus expansion (4 or 6) [default: 6].
    #[arg(long)]
    pub magnus_order: Option<u32>,
    /// Jacobian (columns the tendons) and compliance method.
    #[arg(long, value_enum, default_value_t = JacobianArg::Dp)]
    pub jacobian: JacobianArg,
    /// Integrator (of the shooting solve; with collocation, of the J/C and stability pass)
    /// [default: rk45].
    #[arg(long, value_enum)]
    pub integrator: Option<CtrIntegratorArg>,
    /// Fixed-step integrators: maximum step length (m); each interval between segment ends,
    /// tendon ends and routing kinks is split into equal steps no longer than this
    /// [default: 0.04].
    #[arg(long, conflicts_with = "tolerance")]
    pub step: Option<f64>,
    /// dp45: the local error tolerance per step (relative and absolute) [default: 1e-10].
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Newton iterations per solve [default: 30].
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Newton's residual tolerance (strains and 1/m) [default: 1e-8].
    #[arg(long)]
    pub newton_tolerance: Option<f64>,
    /// The elastic-stability test (conjugate points along s): `stable`, `stability_margin`.
    #[arg(long, value_enum, default_value_t = StabilityArg::On)]
    pub stability: StabilityArg,
}

/// The actuation: tensions or tendon displacements, one value per tendon.
#[derive(Clone, Debug, Args)]
#[group(required = true, multiple = false)]
pub struct ActuationArgs {
    /// Tendon tensions τ₁,…,τ_m (N, ≥ 0).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub tensions: Option<Vec<f64>>,
    /// Tendon displacements (m, pulled in at the base; negative releases), with slack: a
    /// tendon that would have to push goes slack (τ = 0).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub displacements: Option<Vec<f64>>,
}

/// `cosserat tdcr solve`
#[derive(Debug, Args)]
pub struct TdcrSolveArgs {
    /// Robot file (TOML; `[[segment]]` and `[[tendon]]` tables, see the README).
    pub robot: PathBuf,
    /// The actuation.
    #[command(flatten)]
    pub actuation: ActuationArgs,
    /// The tip load.
    #[command(flatten)]
    pub load: LoadArgs,
    /// Solver settings.
    #[command(flatten)]
    pub solver: TdcrSolverArgs,
    /// Also report the robot (and J, C) at these arc lengths (m, comma-separated).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub at: Option<Vec<f64>>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
    /// Start Newton from these base unknowns (a solution's `unknowns`: v(0), u(0) for the
    /// Cosserat backbone, n(0) in the body frame and u(0) for the Kirchhoff one) instead of
    /// the cold path from the straight robot: picks the branch. With `--tensions` and
    /// `--method shooting`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub unknowns: Option<Vec<f64>>,
}

/// `cosserat tdcr batch`
#[derive(Debug, Args)]
pub struct TdcrBatchArgs {
    /// Robot file (TOML).
    pub robot: PathBuf,
    /// Case lines: `{"tensions": [...]}` or `{"displacements": [...]}`, optional `"force"`,
    /// `"moment"` (world frame), `"reset": true` (the next solve is cold) and, with
    /// `"tensions"`, `"unknowns": [...]` (start from them).
    #[arg(long)]
    pub cases: PathBuf,
    /// Solver settings.
    #[command(flatten)]
    pub solver: TdcrSolverArgs,
}

/// `cosserat tdcr figure`
#[derive(Debug, Args)]
pub struct TdcrFigureArgs {
    /// Robot file (TOML).
    pub robot: PathBuf,
    /// The actuation.
    #[command(flatten)]
    pub actuation: ActuationArgs,
    /// The tip load.
    #[command(flatten)]
    pub load: LoadArgs,
    /// Output directory for `tdcr-<robot>.svg` (created if missing).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}
