//! Typed errors of the tendon-driven robot: which segment or tendon, which field, which value.

use crate::error::PathStop;
use crate::{ModelError, SolveError};

/// An invalid robot description or actuation, or a failed solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TdcrError {
    /// A robot needs at least one segment.
    #[error("a tendon-driven robot needs at least one segment")]
    NoSegments,
    /// A segment parameter out of range.
    #[error("segment {segment}: {field} must be {requirement}, got {value}")]
    InvalidSegment {
        /// Segment number (1-based, from the base).
        segment: usize,
        /// The field's name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What was required.
        requirement: &'static str,
    },
    /// A tendon parameter out of range.
    #[error("tendon {tendon}: {field} must be {requirement}, got {value}")]
    InvalidTendon {
        /// Tendon number (1-based, in the order given).
        tendon: usize,
        /// The field's name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What was required.
        requirement: &'static str,
    },
    /// The actuation vector does not have one entry per tendon.
    #[error("the robot has {expected} tendons but {got} tensions were given")]
    ActuationLength {
        /// Number of tendons.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A tension that is negative or not finite (a tendon cannot push).
    #[error("tendon {tendon}: tension must be finite and ≥ 0 N, got {value}")]
    InvalidTension {
        /// Tendon number (1-based).
        tendon: usize,
        /// The offending value (N).
        value: f64,
    },
    /// An invalid backbone parameter, option or query.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The BVP solve failed (the error carries the residual and the last iterate).
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A cold solve's quasi-static paths (the tensions, then the load; the joint path) found no
    /// equilibrium to go on with, and Newton from the statics guess failed too: where and why
    /// the last one stopped ([`crate::tdcr::TdcrSolver::solve`]).
    #[error(transparent)]
    PathFailed(#[from] Box<PathStop>),
}
