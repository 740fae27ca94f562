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
