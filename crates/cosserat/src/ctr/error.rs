//! Typed errors of the concentric-tube robot: which tube, which field or rule, which values.

use crate::error::PathStop;
use crate::{ModelError, SolveError};

/// An invalid robot description or configuration, or a failed solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CtrError {
    /// A robot needs at least one tube.
    #[error("a concentric-tube robot needs at least one tube")]
    NoTubes,
    /// A tube parameter out of range.
    #[error("tube {tube}: {field} must be {requirement}, got {value}")]
    InvalidTube {
        /// Tube number (1 = innermost).
        tube: usize,
        /// The field's name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What was required.
        requirement: &'static str,
    },
    /// `q` does not have `2n` entries.
    #[error("configuration q must have {expected} entries (α₁…α_n, β₁…β_n), got {got}")]
    ConfigurationLength {
        /// `2n`.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A non-finite entry of `q`.
    #[error("configuration entry q[{index}] must be finite, got {value}")]
    NonFiniteConfiguration {
        /// Index into q.
        index: usize,
        /// The value.
        value: f64,
    },
    /// `β_i > β_{i+1}` (or `β_n > 0`): tubes must be inserted innermost-first-behind.
    #[error("tube {tube}: insertion β = {beta} m must be ≤ {bound} m (β₁ ≤ … ≤ β_n ≤ 0)")]
    InsertionOrder {
        /// Tube number (1 = innermost).
        tube: usize,
        /// Its β.
        beta: f64,
        /// The bound it exceeds (the next outer tube's β, or 0).
        bound: f64,
    },
    /// `β_i + L_i < β_{i+1} + L_{i+1}`: an inner tube's tip behind the next outer one's.
    #[error(
        "tube {tube}: tip at s = {end} m is behind the next outer tube's tip at s = {next_end} m"
    )]
    TipOrder {
        /// Tube number (1 = innermost).
        tube: usize,
        /// `β_i + L_i`.
        end: f64,
        /// `β_{i+1} + L_{i+1}`.
        next_end: f64,
    },
    /// `β_i + Ls_i < 0`: the curved part would start behind the entry point s = 0.
    #[error("tube {tube}: curved part starts at s = {curved_start} m, behind s = 0")]
    CurvedBehindBase {
        /// Tube number (1 = innermost).
        tube: usize,
        /// `β_i + Ls_i`.
        curved_start: f64,
    },
    /// An invalid option or query.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The BVP solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A quasi-static path (a cold solve's from the aligned robot, or a warm solve's from the
    /// last solution; [`crate::ctr::CtrSolver::solve`]) found no equilibrium to go on with, and
    /// Newton from the straight guess at the target failed too: where and why.
    #[error(transparent)]
    PathFailed(#[from] Box<PathStop>),
}

impl CtrError {
    /// The same error as a [`ModelError`] (what the [`crate::jacobian::RobotModel`] trait
    /// returns; the tube number is dropped, the rule and value kept).
    pub fn to_model_error(&self) -> ModelError {
        let p = |name, value, requirement| ModelError::InvalidParameter {
            name,
            value,
            requirement,
        };
        match self {
            CtrError::NoTubes => p("number of tubes", 0.0, "at least 1"),
            CtrError::InvalidTube {
                value, requirement, ..
            } => p("tube parameter", *value, requirement),
            CtrError::ConfigurationLength { got, .. } => {
                p("number of actuators", *got as f64, "2 × number of tubes")
            }
            CtrError::NonFiniteConfiguration { value, .. } => p("actuator value", *value, "finite"),
            CtrError::InsertionOrder { beta, .. } => p(
                "insertion β_i",
                *beta,
                "≤ β_{i+1} and ≤ 0 (β₁ ≤ … ≤ β_n ≤ 0)",
            ),
            CtrError::TipOrder { end, .. } => p(
                "tube tip β_i + L_i",
                *end,
                "≥ β_{i+1} + L_{i+1} (inner tubes reach at least as far)",
            ),
            CtrError::CurvedBehindBase { curved_start, .. } => p(
                "curved-part start β_i + Ls_i",
                *curved_start,
                "≥ 0 (no curved part behind s = 0)",
            ),
            CtrError::Model(e) => e.clone(),
            CtrError::Solve(SolveError::Model(e)) => e.clone(),
            CtrError::Solve(_) => p("solve", f64::NAN, "converged"),
            CtrError::PathFailed(stop) => p("quasi-static path parameter", stop.t, "reached"),
        }
    }
}
