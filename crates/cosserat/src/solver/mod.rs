//! The interface every rod solver implements, its statistics, and the shared Newton/LM kernel.
//!
//! A solver is built for one [`Rod`] and owns a reusable workspace, so repeated solves in a
//! control loop allocate nothing. Its *current state* is the last solution (or the straight rod
//! after [`RodSolver::reset`]); [`RodSolver::solve`] starts from it (warm start), and on failure
//! retries by load continuation from the straight rod.

pub mod collocation;
mod dense;
pub mod newton;
pub mod shooting;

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
    /// 0 when the solve from the current state converged directly; otherwise the number of load
    /// steps of the continuation from the straight rod that rescued it.
    pub continuation_steps: usize,
    /// Collocation only: the first Magnus step that exceeded the convergence bound, if any.
    pub magnus_bound: Option<MagnusBoundWarning>,
}

impl SolveStats {
    fn accumulate(&mut self, other: &SolveStats) {
        self.iterations += other.iterations;
        self.residual_evaluations += other.residual_evaluations;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.termination = other.termination;
        self.residual_norm = other.residual_norm;
        self.magnus_bound = other.magnus_bound;
    }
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

/// Load-step counts tried, in order, by the continuation fallback of [`RodSolver::solve`].
pub const CONTINUATION_SCHEDULE: [usize; 3] = [4, 16, 64];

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

    /// Solves for `tip_wrench`, warm-started from the current state. If that fails, retries from
    /// the straight rod by load continuation in [`CONTINUATION_SCHEDULE`] equal steps and records
    /// the step count in [`SolveStats::continuation_steps`]. If that fails as well, returns
    /// [`SolveError::DidNotConverge`] with the last iterate and `continuation_tried: true`.
    fn solve(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        tip_wrench.validate()?;
        let first = match self.solve_from_current(tip_wrench) {
            Ok(stats) => return Ok(stats),
            Err(SolveError::DidNotConverge {
                reason,
                iterations,
                residual_norm,
                last_iterate,
                ..
            }) => (reason, iterations, residual_norm, last_iterate),
            Err(e) => return Err(e),
        };
        let mut total = SolveStats {
            termination: first.0,
            iterations: first.1,
            residual_norm: first.2,
            residual_evaluations: 0,
            jacobian_evaluations: 0,
            continuation_steps: 0,
            magnus_bound: None,
        };
        let mut last = first.3;
        for steps in CONTINUATION_SCHEDULE {
            self.reset();
            let mut ok = true;
            for k in 1..=steps {
                let w = tip_wrench.scaled(k as f64 / steps as f64);
                match self.solve_from_current(&w) {
                    Ok(stats) => total.accumulate(&stats),
                    Err(SolveError::DidNotConverge {
                        reason,
                        iterations,
                        residual_norm,
                        last_iterate,
                        ..
                    }) => {
                        total.iterations += iterations;
                        total.termination = reason;
                        total.residual_norm = residual_norm;
                        last = last_iterate;
                        ok = false;
                        break;
                    }
                    Err(e) => return Err(e),
                }
            }
            if ok {
                total.continuation_steps = steps;
                return Ok(total);
            }
        }
        Err(SolveError::DidNotConverge {
            reason: total.termination,
            iterations: total.iterations,
            residual_norm: total.residual_norm,
            last_iterate: last,
            continuation_tried: true,
        })
    }

    /// [`RodSolver::reset`] then [`RodSolver::solve`]: the solve from the straight rod.
    fn solve_from_straight(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        self.reset();
        self.solve(tip_wrench)
    }

    /// Samples the current state at each arc length.
    fn samples(&self, arc_lengths: &[f64]) -> Result<Vec<RodSample>, ModelError> {
        arc_lengths.iter().map(|&s| self.sample(s)).collect()
    }
}
