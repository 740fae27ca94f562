//! Typed errors of the concentric-tube robot: which tube, which field or rule, which values.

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
    PathFailed(Box<PathStop>),
}

/// Where and why a quasi-static path stopped ([`CtrError::PathFailed`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PathStop {
    /// The path parameter where it stopped (a cold path: the first phase for `t ≤ 1`, then the
    /// second; a warm path: the fraction of the move).
    pub t: f64,
    /// `"rotations"`, `"wrench"` (a cold path's phases, in the order taken), or `"warm move"`.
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

/// Why a quasi-static path stopped ([`CtrError::PathFailed`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PathFailure {
    /// The branch ends at a fold and no equilibrium was found just past it: Newton failed from
    /// every start and the release of the holding load found none.
    #[error(
        "no equilibrium past the fold (Newton from {newton_starts} starts and {release_passes} \
         passes releasing the holding load, stopped at {holding_load:.3e} 1/m)"
    )]
    NoLanding {
        /// Newton starts tried.
        newton_starts: usize,
        /// Passes of the release of the holding load.
        release_passes: usize,
        /// The holding load (a residual norm, 1/m) where the release stopped.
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

/// The test a path step failed ([`CtrError::PathFailed`]).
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
    #[error("Newton's correction {correction:.3e} 1/m exceeded {limit:.3e} 1/m (step {step:.3e})")]
    TooFar {
        /// The correction's ∞-norm (1/m).
        correction: f64,
        /// The largest allowed (1/m).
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
