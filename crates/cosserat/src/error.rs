//! Typed errors of the core: every variant carries the numbers that explain it.

use crate::integrate::{IntegrationFailure, IntegrationFailureReason};
use crate::solver::Termination;

/// An invalid model or query: which parameter, which value, what was required.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A scalar parameter outside its valid range (or not finite).
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// The parameter's name as the user sees it (e.g. `length`, `outer_radius`).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was required (e.g. "finite and > 0").
        requirement: &'static str,
    },
    /// A tube whose inner radius is not below its outer radius.
    #[error("inner_radius ({inner} m) must be smaller than outer_radius ({outer} m)")]
    TubeRadii {
        /// Inner radius (m).
        inner: f64,
        /// Outer radius (m).
        outer: f64,
    },
    /// An arc length outside `[0, L]`.
    #[error("arc length s = {s} m is outside the rod [0, {length}] m")]
    ArcLengthOutOfRange {
        /// The requested arc length (m).
        s: f64,
        /// The rod's length (m).
        length: f64,
    },
    /// A solver option outside its valid range.
    #[error("option {name} = {value} is invalid: {requirement}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was required.
        requirement: &'static str,
    },
}

/// Why a solve failed. Carries the last iterate so a caller can inspect or restart from it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The nonlinear solve ended without meeting the residual tolerance, even after load
    /// continuation from the straight rod when `continuation_tried` is true.
    #[error(
        "solver did not converge ({reason}): residual norm {residual_norm:.3e} after {iterations} iterations{}",
        if *continuation_tried { " (also after load continuation from the straight rod)" } else { "" }
    )]
    DidNotConverge {
        /// Why the iteration stopped.
        reason: Termination,
        /// Newton/LM iterations spent, over all attempts.
        iterations: usize,
        /// Scaled residual norm at the last iterate.
        residual_norm: f64,
        /// The unknowns at the last iterate (solver-specific layout, see the solver's docs).
        last_iterate: Vec<f64>,
        /// Whether load continuation from the straight rod was attempted too.
        continuation_tried: bool,
    },
    /// The shooting Jacobian `B_u = ∂b/∂y_u` at the solution is singular, so the BVP solution is
    /// not locally unique (a bifurcation or buckling point) and `J = E_q − E_u B_u⁻¹ B_q` does
    /// not exist.
    #[error(
        "the shooting Jacobian B_u is singular (pivot {pivot:.3e} against largest entry \
         {largest_entry:.3e}): the equilibrium is not locally unique"
    )]
    SingularShootingJacobian {
        /// The offending pivot of the LU factorisation.
        pivot: f64,
        /// The largest entry of `B_u` (the scale the pivot is compared with).
        largest_entry: f64,
    },
    /// The initial-value problem could not be integrated from the accepted unknowns: at the
    /// start of a solve, or in the final pass from a solution (a trial point of the Newton line
    /// search that fails to integrate is a rejected step instead, not this error).
    #[error(
        "the initial-value problem could not be integrated: at s = {s:.6e} m {reason} \
         (unknowns {unknowns:.4?})"
    )]
    IntegrationFailed {
        /// Arc length (m) at which the integration failed.
        s: f64,
        /// Why it failed.
        reason: IntegrationFailureReason,
        /// The unknowns the pass started from (solver-specific layout, see the solver's docs).
        unknowns: Vec<f64>,
    },
    /// The load or model handed to the solver is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl SolveError {
    /// The error of a pass from `unknowns` that failed as `failure` says.
    pub(crate) fn integration(failure: IntegrationFailure, unknowns: &[f64]) -> Self {
        Self::IntegrationFailed {
            s: failure.s,
            reason: failure.reason,
            unknowns: unknowns.to_vec(),
        }
    }

    /// Whether a continuation may retry after this error: the solve did not converge, or its
    /// start point could not be integrated (a smaller load step may avoid both). Model errors
    /// and a singular shooting Jacobian are final.
    pub(crate) fn retryable(&self) -> bool {
        matches!(
            self,
            Self::DidNotConverge { .. } | Self::IntegrationFailed { .. }
        )
    }
}

/// Where and why a quasi-static path stopped (the CTR's [`crate::ctr::CtrError::PathFailed`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PathStop {
    /// The path parameter where it stopped (a cold path: the first phase for `t ≤ 1`, then the
    /// second; a warm path: the fraction of the move).
    pub t: f64,
    /// `The path's phase there: for the CTR `"rotations"`, `"wrench"` (a cold path's phases,
    /// in the order taken), or `"warm move"`.
    pub phase: &'static str,
    /// What failed there.
    pub failure: PathFailure,
    /// The test the last rejected path step failed.
    pub rejection: StepRejection,
    /// Path steps taken.
    pub steps: usize,
    /// Snap-throughs landed before.
    pub snaps: usize,
    /// The unknowns of the last path point.
    pub last_iterate: Vec<f64>,
    /// A loaded cold solve whose path (rotations, then the wrench) stopped tries the other
    /// order (the wrench on the aligned robot, then the rotations): where that one stopped.
    pub other_order: Option<Box<PathStop>>,
}

impl std::fmt::Display for PathStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the quasi-static path stopped at t = {:.6} ({}) after {} steps and {} \
             snap-throughs: {}; the last step was rejected because {}",
            self.t, self.phase, self.steps, self.snaps, self.failure, self.rejection
        )?;
        if let Some(o) = &self.other_order {
            write!(f, "; in the other order (the wrench first), {o}")?;
        }
        Ok(())
    }
}

impl std::error::Error for PathStop {}

/// Why a quasi-static path stopped (the CTR's [`crate::ctr::CtrError::PathFailed`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PathFailure {
    /// The branch ends at a fold and no equilibrium was found just past it: Newton failed from
    /// every start and the release of the holding load found none.
    #[error(
        "no equilibrium past the fold (Newton from {newton_starts} starts and {release_passes} \
         passes releasing the holding load, stopped at {holding_load:.3e})"
    )]
    NoLanding {
        /// Newton starts tried.
        newton_starts: usize,
        /// Passes of the release of the holding load.
        release_passes: usize,
        /// The holding load (a residual norm, in the residual's units: 1/m for the CTR) where the
        /// release stopped.
        holding_load: f64,
    },
    /// More snap-throughs than the limit (a bound on the cost).
    #[error("more than {limit} snap-throughs")]
    TooManySnaps {
        /// The limit.
        limit: usize,
    },
    /// More path steps than the limit (a bound on the cost).
    #[error("more than {limit} path steps")]
    TooManySteps {
        /// The limit.
        limit: usize,
    },
}

/// The test a path step failed (the CTR's [`crate::ctr::CtrError::PathFailed`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepRejection {
    /// No step was rejected.
    #[error("none was")]
    None,
    /// Newton from the prediction did not converge.
    #[error("Newton from the prediction did not converge (step {step:.3e})")]
    NewtonFailed {
        /// The path step.
        step: f64,
    },
    /// Newton converged too far from the prediction (another branch).
    #[error(
        "Newton's correction {correction:.3e} exceeded {limit:.3e} in the unknowns' scale \
         (step {step:.3e})"
    )]
    TooFar {
        /// The correction's ∞-norm, each unknown divided by its scale (the CTR's: all by the
        /// largest tube curvature or 1/L₁).
        correction: f64,
        /// The largest allowed, in the same scale.
        limit: f64,
        /// The path step.
        step: f64,
    },
    /// The sign of `det B_u(ℓ)` changed (a fold was crossed) or could not be evaluated.
    #[error("det B_u(ℓ) changed sign, ratio {distal_ratio:.3e} (step {step:.3e})")]
    FoldCrossed {
        /// `det B_u(ℓ) / det B_u(s₀)` at the step's end.
        distal_ratio: f64,
        /// The path step.
        step: f64,
    },
    /// The step's end is unstable (a conjugate point) under conservative loads.
    #[error("the equilibrium is unstable, margin {margin:.3e} (step {step:.3e})")]
    Unstable {
        /// The stability margin.
        margin: f64,
        /// The path step.
        step: f64,
    },
}
