//! The one load/parameter continuation of the crate: a path from a start state to the requested
//! problem, and the two ways of walking it — a schedule of equal-step ramps and an adaptive walk
//! that halves a failed step and doubles after a success — with the counting both share. The
//! ramps serve every rod solver ([`super::RodSolver::solve`]) and the general model form's
//! [`crate::jacobian::JacobianSolver::solve`] (hence the CTR's warm solves); the adaptive walk
//! serves the Kirchhoff TDCR's collocation solver ([`crate::tdcr::collocation`]).
//!
//! A *path* runs from a start state at `t = 0` to the requested problem at `t = 1` (for a load
//! continuation, the wrench `w(t) = w₀ + t (w₁ − w₀)`); a *step* solves at one `t`, warm-started
//! from the current state ([`Path::step`]).
//!
//! * A *ramp* of n steps solves `t = 1/n, 2/n, …, 1` in turn. [`follow`] tries the ramps of a
//!   schedule in order — the first from the current state, every later one after
//!   [`Path::restart`] — and stops at the first ramp that arrives. A failed step ends its ramp.
//! * The *adaptive walk* ([`follow_adaptive`], on an [`Adaptive`] schedule) tries a first step
//!   (for the TDCR, the whole path at once), goes back to the last solved point after a failed
//!   step ([`Backtrack::back`]) and tries half the length, doubles the length after a success,
//!   and gives up once the length would fall below the schedule's smallest step. It spends
//!   short steps only where the path needs them and keeps what it solved, so on the TDCR
//!   collocation's cold solves it takes fewer iterations than the ramps (the measurement is in
//!   the [`crate::tdcr::collocation`] docs). It needs a path that can undo a failed step.
//!
//! In both, a step that does not converge, or whose start point cannot be integrated
//! ([`SolveError::retryable`]), counts as failed; any other error (an invalid model or load) ends
//! the continuation at once. Every Newton iteration of every step tried is counted
//! ([`Continuation`]), so a caller reports what the solve cost, not what its last step cost.
//!
//! (The CTR's and the TDCR's cold solves follow the quasi-static path of `robot/path.rs`
//! instead: a different problem — the physical path from the straight or aligned robot with
//! fold detection and landing — not a retry schedule.)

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

    /// Solves at `t ∈ (0, 1]` (`t = 1` exactly the requested problem) from the current state,
    /// leaving the solution (or the last iterate) as the current state.
    fn step(&mut self, t: f64) -> Result<StepCost, SolveError>;
}

/// A path that can undo a failed step, which the adaptive walk needs to retry a shorter one.
pub(crate) trait Backtrack: Path {
    /// Returns to the state before the last [`Path::step`] (which failed).
    fn back(&mut self);
}

/// The adaptive walk of [`follow_adaptive`]: step lengths in `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Adaptive {
    /// The first step's length (1: the whole path at once).
    pub first: f64,
    /// The smallest step length tried: a failure that would halve the length below it ends the
    /// walk.
    pub smallest: f64,
}

/// How a continuation went.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Continuation {
    /// The cost over every step tried.
    pub cost: StepCost,
    /// Steps solved (or attempted), over every ramp.
    pub steps: usize,
    /// Ramps tried (1: the first ramp arrived; the adaptive walk is one ramp).
    pub ramps: usize,
    /// Steps of the ramp that arrived, or steps the adaptive walk solved (0 while none has
    /// arrived).
    pub arrived_in: usize,
    /// Whether a step was tried after a failed one (a later ramp, or a shorter adaptive step):
    /// whether the continuation retried.
    pub retried: bool,
}

/// The outcome of one step as the walks see it: `Ok(true)` converged, `Ok(false)` failed and
/// may be retried (the error kept in `last`), `Err` ends the continuation. Counts the step and
/// its iterations into `c`, the same for both walks.
fn attempt<P: Path + ?Sized>(
    path: &mut P,
    t: f64,
    c: &mut Continuation,
    last: &mut Option<SolveError>,
) -> Result<bool, SolveError> {
    c.steps += 1;
    c.retried |= last.is_some();
    match path.step(t) {
        Ok(cost) => {
            c.cost.add(&cost);
            Ok(true)
        }
        Err(e) if e.retryable() => {
            if let SolveError::DidNotConverge { iterations, .. } = e {
                c.cost.iterations += iterations;
            }
            *last = Some(e);
            Ok(false)
        }
        Err(e) => Err(e),
    }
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
            match attempt(path, k as f64 / steps as f64, &mut c, &mut last) {
                Ok(true) => {}
                Ok(false) => {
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

/// Walks the path adaptively from the current state (module docs): a step of `schedule.first`,
/// then after a success one twice as long, after a failure (from the last solved point,
/// [`Backtrack::back`]) one half as long, the last step clipped to `t = 1`, until `t = 1` is
/// solved or the length would fall below `schedule.smallest`. On failure, returns the last
/// step's error with the totals ([`with_totals`]) and the statistics; the path is then back at
/// its last solved point.
pub(crate) fn follow_adaptive<P: Backtrack + ?Sized>(
    path: &mut P,
    schedule: Adaptive,
) -> Result<Continuation, (SolveError, Continuation)> {
    let mut c = Continuation {
        ramps: 1,
        ..Continuation::default()
    };
    let mut last = None;
    let (mut t, mut length) = (0.0f64, schedule.first);
    let mut solved = 0;
    loop {
        let target = (t + length).min(1.0);
        match attempt(path, target, &mut c, &mut last) {
            Ok(true) => {
                t = target;
                solved += 1;
                if t >= 1.0 {
                    c.arrived_in = solved;
                    return Ok(c);
                }
                length *= 2.0;
            }
            Ok(false) => {
                path.back();
                length *= 0.5;
                if length < schedule.smallest {
                    let e = last.take().expect("a failed step left its error");
                    return Err((with_totals(e, &c), c));
                }
            }
            Err(e) => return Err((with_totals(e, &c), c)),
        }
    }
}

/// `e` with the continuation's totals: a [`SolveError::DidNotConverge`] reports the iterations
/// of every step tried and whether the continuation retried (`continuation_tried`); other
/// errors are returned as they are.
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
            continuation_tried: continuation_tried || c.retried,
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
        /// The last `t` solved (0 at the start).
        t: f64,
        restarts: Vec<usize>,
        backs: usize,
        /// A step of this length fails with a final error.
        fatal_at: Option<f64>,
    }

    impl Toy {
        fn new(max_dt: f64, fatal_at: Option<f64>) -> Self {
            Self {
                max_dt,
                t: 0.0,
                restarts: Vec::new(),
                backs: 0,
                fatal_at,
            }
        }
    }

    impl Path for Toy {
        fn restart(&mut self, ramp: usize) {
            self.restarts.push(ramp);
            self.t = 0.0;
        }
        fn step(&mut self, t: f64) -> Result<StepCost, SolveError> {
            let dt = t - self.t;
            if self.fatal_at == Some(dt) {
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
                    last_iterate: vec![t],
                    continuation_tried: false,
                });
            }
            self.t = t;
            Ok(StepCost {
                iterations,
                residual_evaluations: iterations + 1,
                jacobian_evaluations: iterations + 1,
            })
        }
    }

    impl Backtrack for Toy {
        // The toy's state (`t`) only moves on a success, so there is nothing to undo.
        fn back(&mut self) {
            self.backs += 1;
        }
    }

    #[test]
    fn counts_every_iteration_of_every_ramp_and_reports_the_ramp_that_arrived() {
        let mut toy = Toy::new(0.1, None);
        let c = follow(&mut toy, [1, 4, 16]).unwrap();
        // Ramp 1: one failed step of 10 iterations; ramp 4: the first step fails (3); ramp
        // 16: 16 steps of 1 iteration.
        assert_eq!(c.cost.iterations, 10 + 3 + 16);
        assert_eq!(c.cost.residual_evaluations, 16 * 2);
        assert_eq!((c.steps, c.ramps, c.arrived_in), (1 + 1 + 16, 3, 16));
        assert!(c.retried);
        assert_eq!(toy.restarts, vec![1, 2]);
    }

    #[test]
    fn a_failed_continuation_reports_the_total_and_that_it_retried() {
        let mut toy = Toy::new(0.01, None);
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
                assert_eq!(last_iterate, vec![0.25]);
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
        let mut toy = Toy::new(0.01, Some(0.25));
        let (e, c) = follow(&mut toy, [1, 4, 16]).unwrap_err();
        assert!(matches!(e, SolveError::SingularShootingJacobian { .. }));
        assert_eq!(c.ramps, 2);
        assert_eq!(toy.restarts, vec![1]);
    }

    #[test]
    fn the_adaptive_walk_halves_after_a_failure_and_doubles_after_a_success() {
        let mut toy = Toy::new(0.3, None);
        let schedule = Adaptive {
            first: 1.0,
            smallest: 1.0 / 64.0,
        };
        let c = follow_adaptive(&mut toy, schedule).unwrap();
        // Tried: 1 ✗, ½ ✗, ¼ ✓, ¾ ✗ (½ long), ½ ✓, 1 ✗, ¾ ✓, 1 ✓ (clipped to ¼ long).
        assert_eq!(c.cost.iterations, 10 + 5 + 3 + 5 + 3 + 5 + 3 + 3);
        assert_eq!(c.cost.residual_evaluations, 4 * 4);
        assert_eq!((c.steps, c.ramps, c.arrived_in), (8, 1, 4));
        assert!(c.retried);
        assert_eq!(toy.backs, 4);
        assert!(toy.restarts.is_empty());
        // A path that solves at once is one step, no retry.
        let c = follow_adaptive(&mut Toy::new(1.0, None), schedule).unwrap();
        assert_eq!((c.steps, c.arrived_in, c.retried), (1, 1, false));
    }

    #[test]
    fn the_adaptive_walk_gives_up_below_its_smallest_step() {
        let schedule = Adaptive {
            first: 1.0,
            smallest: 0.3,
        };
        let mut toy = Toy::new(0.1, None);
        let (e, c) = follow_adaptive(&mut toy, schedule).unwrap_err();
        // Tried 1 and ½; ¼ would be below 0.3.
        match e {
            SolveError::DidNotConverge {
                iterations,
                continuation_tried,
                last_iterate,
                ..
            } => {
                assert_eq!(iterations, 10 + 5);
                assert!(continuation_tried);
                assert_eq!(last_iterate, vec![0.5]);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!((c.steps, c.arrived_in, toy.backs), (2, 0, 2));
        // With no shorter step allowed, one failed step is not a continuation.
        let schedule = Adaptive {
            first: 1.0,
            smallest: 1.0,
        };
        let (e, _) = follow_adaptive(&mut toy, schedule).unwrap_err();
        assert!(matches!(
            e,
            SolveError::DidNotConverge {
                continuation_tried: false,
                iterations: 10,
                ..
            }
        ));
        // A final error ends the walk at once.
        let mut toy = Toy::new(0.1, Some(0.5));
        let (e, c) = follow_adaptive(
            &mut toy,
            Adaptive {
                first: 1.0,
                smallest: 0.01,
            },
        )
        .unwrap_err();
        assert!(matches!(e, SolveError::SingularShootingJacobian { .. }));
        assert_eq!(c.steps, 2);
    }
}
