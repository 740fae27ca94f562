//! The one load/parameter continuation of the crate: a schedule of equal-step ramps and the
//! driver that walks them, used by every rod solver ([`super::RodSolver::solve`]) and by the
//! general model form's [`crate::jacobian::JacobianSolver::solve`] (hence the CTR's warm
//! solves).
//!
//! A *path* runs from a start state at `t = 0` to the requested problem at `t = 1` (for a load
//! continuation, the wrench `w(t) = w₀ + t (w₁ − w₀)`). A *ramp* of n steps solves
//! `t = 1/n, 2/n, …, 1` in turn, each warm-started from the last. The driver tries the ramps of
//! a schedule in order — the first from the current state, every later one after
//! [`Path::restart`] — and stops at the first ramp that arrives. A step that does not converge,
//! or whose start point cannot be integrated ([`SolveError::retryable`]), ends its ramp; any
//! other error (an invalid model or load) ends the continuation at once.
//!
//! Every Newton iteration of every step of every ramp is counted ([`Continuation`]), so a
//! caller reports what the solve cost, not what its last step cost.
//!
//! (The CTR's cold solves follow the quasi-static path of `ctr/solver/path.rs` instead: a
//! different problem — the physical path from the aligned robot with fold detection — not a
//! retry schedule.)

use crate::SolveError;

/// Load-step counts tried, in order, by the continuation fallback of [`super::RodSolver::solve`]
/// (each at least the [`super::load_step_count`] of the full load) and of
/// [`crate::jacobian::JacobianSolver::solve`], after the first attempt failed.
pub const CONTINUATION_SCHEDULE: [usize; 3] = [4, 16, 64];

/// What one step (or a whole continuation) cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct StepCost {
    /// Newton/LM iterations.
    pub iterations: usize,
    /// Residual evaluations (of the steps that converged; a failed step reports iterations
    /// only).
    pub residual_evaluations: usize,
    /// Jacobian evaluations (as `residual_evaluations`).
    pub jacobian_evaluations: usize,
}

impl StepCost {
    fn add(&mut self, other: &StepCost) {
        self.iterations += other.iterations;
        self.residual_evaluations += other.residual_evaluations;
        self.jacobian_evaluations += other.jacobian_evaluations;
    }
}

/// A path from a start state (`t = 0`) to the requested problem (`t = 1`).
pub(crate) trait Path {
    /// Returns to the path's start before ramp `ramp` (≥ 1: a retry); may change the start
    /// (the rod solvers retry from the straight rod).
    fn restart(&mut self, ramp: usize);

    /// Solves at `t = k / steps` (`k = steps` exactly the requested problem) from the current
    /// state, leaving the solution (or the last iterate) as the current state.
    fn step(&mut self, k: usize, steps: usize) -> Result<StepCost, SolveError>;
}

/// How a continuation went.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Continuation {
    /// The cost over every step of every ramp tried.
    pub cost: StepCost,
    /// Steps solved (or attempted), over every ramp.
    pub steps: usize,
    /// Ramps tried (1: the first ramp arrived).
    pub ramps: usize,
    /// Steps of the ramp that arrived (0 while none has).
    pub arrived_in: usize,
}

/// Walks the ramps of `schedule` (step counts, the first tried from the current state) until one
/// arrives at `t = 1`. On failure, returns the last step's error with its iteration count
/// replaced by the total ([`with_totals`]) and the statistics.
pub(crate) fn follow<P: Path + ?Sized>(
    path: &mut P,
    schedule: impl IntoIterator<Item = usize>,
) -> Result<Continuation, (SolveError, Continuation)> {
    let mut c = Continuation::default();
    let mut last = None;
    for (ramp, steps) in schedule.into_iter().enumerate() {
        let steps = steps.max(1);
        if ramp > 0 {
            path.restart(ramp);
        }
        c.ramps += 1;
        let mut arrived = true;
        for k in 1..=steps {
            c.steps += 1;
            match path.step(k, steps) {
                Ok(cost) => c.cost.add(&cost),
                Err(e) if e.retryable() => {
                    if let SolveError::DidNotConverge { iterations, .. } = e {
                        c.cost.iterations += iterations;
                    }
                    last = Some(e);
                    arrived = false;
                    break;
                }
                Err(e) => return Err((with_totals(e, &c), c)),
            }
        }
        if arrived {
            c.arrived_in = steps;
            return Ok(c);
        }
    }
    let e = last.unwrap_or(SolveError::DidNotConverge {
        reason: super::Termination::Stalled,
        iterations: 0,
        residual_norm: f64::NAN,
        last_iterate: Vec::new(),
        continuation_tried: false,
    });
    Err((with_totals(e, &c), c))
}

/// `e` with the continuation's totals: a [`SolveError::DidNotConverge`] reports the iterations
/// of every step tried and whether a retry ramp ran (`continuation_tried`); other errors are
/// returned as they are.
pub(crate) fn with_totals(e: SolveError, c: &Continuation) -> SolveError {
    match e {
        SolveError::DidNotConverge {
            reason,
            residual_norm,
            last_iterate,
            continuation_tried,
            ..
        } => SolveError::DidNotConverge {
            reason,
            iterations: c.cost.iterations,
            residual_norm,
            last_iterate,
            continuation_tried: continuation_tried || c.ramps > 1,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Termination;

    /// A path whose steps converge only when they are at most `max_dt` long, spending
    /// `10 · dt` iterations (rounded up) per step.
    struct Toy {
        max_dt: f64,
        restarts: Vec<usize>,
        fatal_at: Option<usize>,
    }

    impl Path for Toy {
        fn restart(&mut self, ramp: usize) {
            self.restarts.push(ramp);
        }
        fn step(&mut self, k: usize, steps: usize) -> Result<StepCost, SolveError> {
            let dt = 1.0 / steps as f64;
            if self.fatal_at == Some(steps) {
                return Err(SolveError::SingularShootingJacobian {
                    pivot: 0.0,
                    largest_entry: 1.0,
                });
            }
            let iterations = (10.0 * dt).ceil() as usize;
            if dt > self.max_dt {
                return Err(SolveError::DidNotConverge {
                    reason: Termination::MaxIterations,
                    iterations,
                    residual_norm: 1.0,
                    last_iterate: vec![k as f64],
                    continuation_tried: false,
                });
            }
            Ok(StepCost {
                iterations,
                residual_evaluations: iterations + 1,
                jacobian_evaluations: iterations + 1,
            })
        }
    }

    #[test]
    fn counts_every_iteration_of_every_ramp_and_reports_the_ramp_that_arrived() {
        let mut toy = Toy {
            max_dt: 0.1,
            restarts: Vec::new(),
            fatal_at: None,
        };
        let c = follow(&mut toy, [1, 4, 16]).unwrap();
        // Ramp 1: one failed step of 10 iterations; ramp 4: the first step fails (3); ramp
        // 16: 16 steps of 1 iteration.
        assert_eq!(c.cost.iterations, 10 + 3 + 16);
        assert_eq!(c.cost.residual_evaluations, 16 * 2);
        assert_eq!((c.steps, c.ramps, c.arrived_in), (1 + 1 + 16, 3, 16));
        assert_eq!(toy.restarts, vec![1, 2]);
    }

    #[test]
    fn a_failed_continuation_reports_the_total_and_that_it_retried() {
        let mut toy = Toy {
            max_dt: 0.01,
            restarts: Vec::new(),
            fatal_at: None,
        };
        let (e, c) = follow(&mut toy, [1, 4]).unwrap_err();
        match e {
            SolveError::DidNotConverge {
                iterations,
                continuation_tried,
                last_iterate,
                ..
            } => {
                assert_eq!(iterations, 10 + 3);
                assert!(continuation_tried);
                assert_eq!(last_iterate, vec![1.0]);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!((c.ramps, c.arrived_in), (2, 0));
        // A single ramp that fails is not a continuation.
        let (e, _) = follow(&mut toy, [1]).unwrap_err();
        assert!(matches!(
            e,
            SolveError::DidNotConverge {
                continuation_tried: false,
                iterations: 10,
                ..
            }
        ));
    }

    #[test]
    fn a_final_error_stops_the_continuation() {
        let mut toy = Toy {
            max_dt: 0.01,
            restarts: Vec::new(),
            fatal_at: Some(4),
        };
        let (e, c) = follow(&mut toy, [1, 4, 16]).unwrap_err();
        assert!(matches!(e, SolveError::SingularShootingJacobian { .. }));
        assert_eq!(c.ramps, 2);
        assert_eq!(toy.restarts, vec![1]);
    }
}
