//! The interface every rod solver implements, its statistics, and the shared Newton/LM kernel.
//!
//! A solver is built for one [`Rod`] and owns a reusable workspace, so repeated solves in a
//! control loop allocate nothing. Its *current state* is the last solution (or the straight rod
//! after [`RodSolver::reset`]); [`RodSolver::solve`] starts from it (warm start), and on failure
//! retries by load continuation from the straight rod.

pub mod collocation;
pub(crate) mod continuation;
pub(crate) mod dense;
pub mod newton;
pub mod shooting;

pub use continuation::CONTINUATION_SCHEDULE;
pub use newton::{NewtonOptions, NewtonWorkspace, NonlinearSystem};

use crate::{ModelError, Rod, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};
use std::fmt;

/// Why a nonlinear solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The scaled residual norm fell below the tolerance (converged).
    ResidualTolerance,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No step reduced the residual (line search and Levenberg–Marquardt both failed).
    Stalled,
    /// The residual became NaN or infinite.
    NonFinite,
}

impl Termination {
    /// Whether this termination means the solve converged.
    pub fn converged(self) -> bool {
        matches!(self, Self::ResidualTolerance)
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::ResidualTolerance => "residual below tolerance",
            Self::MaxIterations => "iteration limit reached",
            Self::Stalled => "no step reduces the residual",
            Self::NonFinite => "residual became non-finite",
        })
    }
}

/// A step of the Magnus expansion that exceeded the convergence bound of the collocation paper
/// (eqs. 29–33): `∫ ‖X‖_F ds` over the step should stay below π.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagnusBoundWarning {
    /// Index of the first offending step (0 is the step from s = 0 to the first node).
    pub step: usize,
    /// `∫ ‖X(s)‖_F ds` over that step (Gauss–Legendre estimate).
    pub integral: f64,
    /// Largest `∫ ‖X‖_F ds` over all steps.
    pub worst_integral: f64,
}

/// How a solve ended and what it cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// Why the iteration stopped.
    pub termination: Termination,
    /// Newton/LM iterations, over all attempts (continuation steps included).
    pub iterations: usize,
    /// Scaled (dimensionless) residual norm at the returned solution.
    pub residual_norm: f64,
    /// Residual evaluations, over all attempts.
    pub residual_evaluations: usize,
    /// Jacobian (residual gradient) evaluations, over all attempts.
    pub jacobian_evaluations: usize,
    /// Equal load steps from the current state's wrench to the requested one (1: a direct
    /// solve). More than one when the load change is large (see [`MAX_LOAD_STEP`]).
    pub load_steps: usize,
    /// 0 when the solve from the current state converged; otherwise the number of load steps of
    /// the continuation from the straight rod that rescued it.
    pub continuation_steps: usize,
    /// Collocation only: the first Magnus step that exceeded the convergence bound, if any.
    pub magnus_bound: Option<MagnusBoundWarning>,
}

/// The state of the solved rod at one arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RodSample {
    /// Arc length s (m).
    pub s: f64,
    /// Material frame `T(s) = (R(s), p(s))`, world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Body-frame curvature `u(s)` (1/m).
    pub curvature: Vector3<f64>,
    /// World-frame internal moment `m(s) = R K (u − u*)` (N·m).
    pub internal_moment: Vector3<f64>,
    /// World-frame internal force `n(s)` (N).
    pub internal_force: Vector3<f64>,
}

/// Largest dimensionless load change [`RodSolver::solve`] takes in one step.
///
/// A large load change in one Newton solve can land on another equilibrium branch — the
/// collocation paper's 80° elliptic case (‖f‖ L² / EI ≈ 14), solved by shooting directly from
/// the straight rod, converges in 3 iterations to a looped, unstable shape, because that branch
/// has the smaller base curvature. Stepping the load in changes of at most this size follows the
/// branch connected to the current state. The paper's 2,187-solve protocol (changes ≤ 1.1) runs
/// in single steps.
pub const MAX_LOAD_STEP: f64 = 2.0;

/// The dimensionless size of a tip-load change `Δw` on `rod`:
/// `max(‖Δf‖ L² / EI, ‖Δl‖ L / EI)` with EI the smaller bending stiffness — about the bending
/// angle (rad) the change causes in a straight rod.
pub fn load_change_size(rod: &Rod, from: &Wrench, to: &Wrench) -> f64 {
    let ei = rod.stiffness().x.min(rod.stiffness().y);
    let l = rod.length();
    let df = (to.force - from.force).norm() * l * l / ei;
    let dm = (to.moment - from.moment).norm() * l / ei;
    df.max(dm)
}

/// Load steps [`RodSolver::solve`] takes from `from` to `to`: `⌈size / MAX_LOAD_STEP⌉`, at least
/// 1 (capped at 1,000).
pub fn load_step_count(rod: &Rod, from: &Wrench, to: &Wrench) -> usize {
    let size = load_change_size(rod, from, to);
    if size.is_finite() {
        ((size / MAX_LOAD_STEP).ceil() as usize).clamp(1, 1000)
    } else {
        1
    }
}

/// Checks a solver's unknowns before they replace its state: `expected` values (`layout` says
/// which), all finite. Shared by the rod solvers and the Jacobian solver.
pub(crate) fn check_unknowns(
    x: &[f64],
    expected: usize,
    layout: &'static str,
) -> Result<(), ModelError> {
    if x.len() != expected {
        return Err(ModelError::InvalidOption {
            name: "unknowns (length)",
            value: x.len() as f64,
            requirement: layout,
        });
    }
    if let Some(v) = x.iter().find(|v| !v.is_finite()) {
        return Err(ModelError::InvalidOption {
            name: "unknowns",
            value: *v,
            requirement: "finite",
        });
    }
    Ok(())
}

/// `from + (to − from) · t`.
fn interpolate(from: &Wrench, to: &Wrench, t: f64) -> Wrench {
    Wrench::new(
        from.force + (to.force - from.force) * t,
        from.moment + (to.moment - from.moment) * t,
    )
}

/// A rod solver's record of a pass along its current state for the stability test
/// ([`RodSolver::stability_record`]); opaque.
#[derive(Clone, Copy, Debug)]
pub struct StabilityRecord<'a>(pub(crate) &'a crate::jacobian::rod_pass::PassRecord);

/// A solver of the single-rod boundary-value problem under a world-frame tip wrench.
pub trait RodSolver {
    /// The rod this solver was built for.
    fn rod(&self) -> &Rod;

    /// A short name for tables (`"shooting"`, `"collocation"`).
    fn name(&self) -> &'static str;

    /// One Newton/LM attempt from the current state; on success the current state is the new
    /// solution. On failure the current state is the last iterate.
    fn solve_from_current(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError>;

    /// Makes the straight (unloaded, precurved) rod the current state.
    fn reset(&mut self);

    /// The current unknowns (solver-specific layout; see the solver's docs).
    fn unknowns(&self) -> &[f64];

    /// Overwrites the current unknowns (e.g. to restore a saved solution); the slice must have
    /// the length of [`RodSolver::unknowns`].
    fn set_unknowns(&mut self, x: &[f64]) -> Result<(), ModelError>;

    /// The tip wrench of the current state.
    fn tip_wrench(&self) -> Wrench;

    /// The tip frame `T(L)` of the current state.
    fn world_from_tip(&self) -> IsometryMatrix3<f64>;

    /// The current state at arc length `s ∈ [0, L]`.
    fn sample(&self, s: f64) -> Result<RodSample, ModelError>;

    /// Solves for `tip_wrench`, warm-started from the current state.
    ///
    /// A large load change is taken in [`load_step_count`] equal steps, each warm-started from
    /// the previous one, so the solution stays on the equilibrium branch of the current state
    /// (see [`MAX_LOAD_STEP`]). If that fails, retries from the straight rod by load continuation
    /// in [`CONTINUATION_SCHEDULE`] equal steps and records the step count in
    /// [`SolveStats::continuation_steps`] (the crate's one continuation driver,
    /// `solver/continuation.rs`; the statistics count every iteration of every step tried).
    /// If that fails as well, returns the last step's error: [`SolveError::DidNotConverge`]
    /// with the last iterate, the total iterations and `continuation_tried: true`, or
    /// [`SolveError::IntegrationFailed`] if that step's start could not be integrated.
    fn solve(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        tip_wrench.validate()?;
        let from = self.tip_wrench();
        let steps = load_step_count(self.rod(), &from, tip_wrench);
        let minimum = load_step_count(self.rod(), &Wrench::zero(), tip_wrench);
        let schedule = std::iter::once(steps).chain(CONTINUATION_SCHEDULE.map(|n| n.max(minimum)));
        let mut path = LoadPath {
            solver: self,
            from,
            to: *tip_wrench,
            last: None,
        };
        let c = continuation::follow(&mut path, schedule).map_err(|(e, _)| e)?;
        let last = path
            .last
            .expect("a ramp that arrived solved at least one step");
        Ok(SolveStats {
            termination: last.termination,
            iterations: c.cost.iterations,
            residual_norm: last.residual_norm,
            residual_evaluations: c.cost.residual_evaluations,
            jacobian_evaluations: c.cost.jacobian_evaluations,
            load_steps: steps,
            continuation_steps: if c.ramps > 1 { c.arrived_in } else { 0 },
            magnus_bound: last.magnus_bound,
        })
    }

    /// [`RodSolver::reset`] then [`RodSolver::solve`]: the solve from the straight rod.
    fn solve_from_straight(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        self.reset();
        self.solve(tip_wrench)
    }

    /// What the solver's own passes left for the stability test of the current state
    /// ([`crate::jacobian::RodStability::test`]), if anything: the shooting solver's record of
    /// its Newton's last variational pass. Default: `None` (the test runs a pass of its own).
    fn stability_record(&self) -> Option<StabilityRecord<'_>> {
        None
    }

    /// Samples the current state at each arc length.
    fn samples(&self, arc_lengths: &[f64]) -> Result<Vec<RodSample>, ModelError> {
        arc_lengths.iter().map(|&s| self.sample(s)).collect()
    }
}

/// The load path of [`RodSolver::solve`]: `w(t) = from + t (to − from)` from the current state;
/// a retry restarts from the straight rod (`from = 0`).
struct LoadPath<'a, S: RodSolver + ?Sized> {
    solver: &'a mut S,
    from: Wrench,
    to: Wrench,
    /// The statistics of the last step that converged.
    last: Option<SolveStats>,
}

impl<S: RodSolver + ?Sized> continuation::Path for LoadPath<'_, S> {
    fn restart(&mut self, _ramp: usize) {
        self.solver.reset();
        self.from = Wrench::zero();
    }

    fn step(&mut self, t: f64) -> Result<continuation::StepCost, SolveError> {
        let load = if t == 1.0 {
            self.to
        } else {
            interpolate(&self.from, &self.to, t)
        };
        let stats = self.solver.solve_from_current(&load)?;
        self.last = Some(stats);
        Ok(continuation::StepCost {
            iterations: stats.iterations,
            residual_evaluations: stats.residual_evaluations,
            jacobian_evaluations: stats.jacobian_evaluations,
        })
    }
}
