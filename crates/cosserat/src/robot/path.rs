//! The one quasi-static path of every robot: follows a robot's [`Homotopy`] — its actuation and
//! wrench at each path parameter `t` — from an equilibrium to the path's end, on a solver of its
//! own ([`PathFollower`]), landing past every fold the way the robot snaps.
//!
//! Each step starts from the secant prediction of the last two path points and must converge
//! close to it (a short Newton correction, so that it cannot jump to a distant branch) without
//! crossing a fold: the sign of the whole robot's `det B_u(ℓ)`
//! ([`crate::jacobian::Stability::distal_ratio`]) must stay that of the last point, and under
//! conservative loads the point must be stable (the conjugate-point test,
//! [`crate::jacobian::stability`]); under a tip moment, which is not conservative, the sign
//! alone (the test is then a divergence test, and a path must be able to pass it). A step that
//! fails is halved. Where the step falls below [`MIN_STEP`] the path has reached a fold
//! (snap-through): the branch it followed ends there, and the path continues just past it on
//! the stable equilibrium the robot jumps to, and reports the path parameter of the first jump
//! ([`PathEnd::snapped`]). The landing is the first stable equilibrium of
//!
//! 1. the release of the holding load: just past the fold the branch's end `x₀` is still an
//!    equilibrium, but only under the extra distal load its residual `r₀ = b(x₀)` stands for
//!    (tip moments and torques, tip forces). The robot is followed while that load is released,
//!    `b(x) = μ r₀/‖r₀‖` from `μ = ‖r₀‖` to 0, by pseudo-arclength continuation in `(x, μ)`
//!    (a Newton homotopy that goes on round the turning points of μ, where the robot would
//!    snap again), every crossing of `μ = 0` polished by Newton. Newton from nearby starts
//!    stalls in the residual's valley at a fold (issue 17: every start failed on three of
//!    40,000 random Table I CTR configurations); the release moves along that valley to where
//!    it reaches zero (followed both ways from the branch's end);
//! 2. Newton from the branch's end, from the straight robot (zero unknowns) and from the
//!    robot's own pushes of the branch's end ([`PathHooks::landing_starts`]: the CTR's
//!    torsions, the TDCR's direction of the nearest-singular `B_u`).
//!
//! (in this order for the CTR; the TDCR tries the Newton starts first, `release_first`).
//!
//! If no stable equilibrium is found there, the path continues on the first unstable one; if
//! none at all, the robot's last resort ([`PathHooks::last_resort`]) or the path stops
//! ([`PathStop`]: where, the phase, what failed, the test the last step failed).
//!
//! The path's Newton solves record the stability test's cut robot in every pass and decide it
//! on the last (the equilibrium's), so a path step costs no pass of its own for the verdict.

use crate::error::{PathFailure, PathStop, StepRejection};
use crate::jacobian::{JacobianOptions, JacobianSolver, RobotModel, Stability};
use crate::robot::warm::{lu_solve, norm};
use crate::solver::NewtonOptions;
use crate::{ModelError, SolveError, Wrench};

/// The CTR's first path step (and its largest: a follower's `first_step`).
pub(crate) const FIRST_STEP: f64 = 0.25;
/// The default smallest path step ([`crate::robot::RobotOptions::min_continuation_step`]):
/// below it a path has reached a fold.
pub(crate) const MIN_STEP: f64 = 1.0 / 256.0;
/// At most this many path steps (a bound on the cost of a cold solve).
const MAX_STEPS: usize = 400;
/// At most this many snap-throughs per path: each landing tries many starts, so this bounds
/// the cost of a path through a wild region (a real robot's move snaps once or twice).
const MAX_SNAPS: usize = 8;

/// At most this many passes of one release of the holding load ([`PathFollower::release`]) the
/// way μ starts to decrease. On 2,000 random Table I CTR configurations, unloaded and under
/// 0.2 N (seed 505), the 288 releases that landed took 57 passes (median), 85 (90 %), 105 (99 %)
/// and 136 at most that way, but a budget of 150 lost landings that need more (seed 606: a fold
/// at t = 0.926 whose release lands after 150–300 passes, 98 ms → 510 ms through the other
/// starts).
const RELEASE_PASSES: usize = 300;
/// At most this many passes the other way: one of those 288 landed that way (after 6 passes);
/// the 15 that did not land spent both budgets, most of those solves' time at 300 each way.
const RELEASE_PASSES_BACK: usize = 100;
/// Corrector iterations per release step.
const RELEASE_CORRECTIONS: usize = 5;
/// Newton iterations per landing start. On 2,000 random Table I CTR configurations, unloaded
/// and under 0.2 N (seed 707), the starts that landed took 6–7 iterations and almost every start
/// that failed ran to the former limit of 20, most of a slow landing's time.
const LANDING_ITERATIONS: usize = 12;
/// The release gives up where an unknown exceeds this many times the unknowns' scale.
const RELEASE_BOUND: f64 = 50.0;

/// A robot's quasi-static path: the actuation and wrench at each path parameter `t`.
pub(crate) trait Homotopy {
    /// The actuation (into `q`) and the wrench at `t`.
    fn at(&self, t: f64, q: &mut [f64]) -> Wrench;

    /// The phase of the path at `t` (for errors).
    fn phase(&self, t: f64) -> &'static str;

    /// The parameter where one phase of the path ends and the next begins: steps stop there and
    /// predictions do not extrapolate across it (`∞`: one phase).
    fn phase_end(&self) -> f64 {
        f64::INFINITY
    }
}

/// A straight path `t ∈ [0, 1]` from one `(q, w)` to another: a warm solve's move, or a load
/// ramp at fixed actuation.
pub(crate) struct Straight<'a> {
    /// Where it starts.
    pub from: (&'a [f64], Wrench),
    /// Where it ends.
    pub to: (&'a [f64], &'a Wrench),
    /// Its phase's name.
    pub phase: &'static str,
}

impl Homotopy for Straight<'_> {
    fn at(&self, t: f64, q: &mut [f64]) -> Wrench {
        for (qi, (a, b)) in q.iter_mut().zip(self.from.0.iter().zip(self.to.0)) {
            *qi = a + t * (b - a);
        }
        let (w0, w1) = (&self.from.1, self.to.1);
        Wrench::new(
            w0.force + (w1.force - w0.force) * t,
            w0.moment + (w1.moment - w0.moment) * t,
        )
    }

    fn phase(&self, _t: f64) -> &'static str {
        self.phase
    }
}

/// What is the robot's on a path.
pub(crate) trait PathHooks<'m, M: RobotModel, E> {
    /// The robot's own prediction of the equilibrium at `path`'s point `t` (`q`, `w`) from the
    /// last path point (and the one before, in the same phase) into `pred`: whether it made one
    /// (else the secant of the last two points). Default: none.
    #[allow(clippy::too_many_arguments)]
    fn predict(
        &mut self,
        _follower: &mut PathFollower<'m, M>,
        _path: &dyn Homotopy,
        _t: f64,
        _q: &[f64],
        _w: &Wrench,
        _last: &PathPoint,
        _before: Option<&PathPoint>,
        _pred: &mut [f64],
    ) -> Result<bool, E> {
        Ok(false)
    }

    /// Landing starts besides the branch's end and the straight robot, from the branch's end
    /// `from` (`scale`: the unknowns' natural scales), in the order to try, appended to
    /// `starts`.
    fn landing_starts(
        &mut self,
        follower: &mut PathFollower<'m, M>,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        starts: &mut Vec<Vec<f64>>,
    );

    /// Where no equilibrium was found past a fold at `(q, w)`: another equilibrium there to go
    /// on from (in the follower's unknowns' layout), or `None` to stop the path. Default: stop.
    fn last_resort(
        &mut self,
        _follower: &mut PathFollower<'m, M>,
        _q: &[f64],
        _w: &Wrench,
    ) -> Result<Option<Vec<f64>>, E> {
        Ok(None)
    }
}

/// One point of a path: its parameter and solution.
#[derive(Clone, Debug)]
pub(crate) struct PathPoint {
    /// The path parameter.
    pub t: f64,
    /// The equilibrium's unknowns.
    pub x: Vec<f64>,
}

/// Where a path ended.
#[derive(Clone, Debug)]
pub(crate) struct PathEnd {
    /// The unknowns at the path's end.
    pub x: Vec<f64>,
    /// The path parameter of the first snap-through, if any.
    pub snapped: Option<f64>,
}

/// The Newton options of the path's steps, from the solver's (`max_step`: the step cap).
fn step_options(options: &NewtonOptions, max_step: f64) -> NewtonOptions {
    // A path step should converge in a few iterations from its prediction; one that does not is
    // halved rather than rescued by line search and damping. The user's iteration limit bounds
    // every Newton solve of the path too.
    NewtonOptions {
        residual_tolerance: 1e-8_f64.max(options.residual_tolerance),
        max_iterations: options.max_iterations.min(8),
        max_backtracks: 3,
        max_damping_steps: 4,
        max_step,
    }
}

/// The path's own solver (a robot's cold-path integrator) and the user's Newton options.
#[derive(Debug)]
pub(crate) struct PathFollower<'m, M: RobotModel> {
    /// The path's solver: its unknowns are the path's current point.
    pub js: JacobianSolver<'m, M>,
    /// The user's Newton options (their iteration limit bounds the landing's solves).
    newton: NewtonOptions,
    /// The unknowns' natural scales.
    scale: Vec<f64>,
    /// The largest of them.
    kmax: f64,
    /// What a step's Newton correction and the predicted move are measured in, per unknown
    /// (the ∞-norm of the correction divided by it): the largest scale for all (the CTR's
    /// unknowns are all curvatures), or each unknown's own scale (the TDCR's mix forces and
    /// curvatures).
    metric: Vec<f64>,
    /// Below this step the path has reached a fold.
    min_step: f64,
    /// The first step (and the largest).
    first_step: f64,
    /// Whether a landing tries the release of the holding load before the Newton starts.
    release_first: bool,
    /// The Newton step cap of a path step.
    max_step: f64,
    /// Newton iterations of every solve of the follower, and path steps of every path, since
    /// the robot last took them ([`Self::take_counts`]).
    iterations: usize,
    steps: usize,
}

impl<'m, M: RobotModel> PathFollower<'m, M> {
    /// A follower solving with `options` (the path's integrator, no arc lengths), the stability
    /// test recorded in its Newton passes; steps of at most `first_step` (the first), a fold
    /// where the step falls below `min_step`; `per_unknown`: corrections are measured in each unknown's own scale (else all in the
    /// largest, with the Newton step of a path step capped at half of it; else at the user's
    /// cap); `release_first`: a landing tries the release of the holding load before the
    /// Newton starts (else after them).
    pub(crate) fn new(
        model: &'m M,
        options: JacobianOptions,
        (first_step, min_step): (f64, f64),
        per_unknown: bool,
        release_first: bool,
    ) -> Result<Self, ModelError> {
        let newton = options.newton;
        let js = JacobianSolver::new(model, options)?;
        let mut scale = vec![1.0; model.unknown_dim()];
        model.unknown_scales(&mut scale);
        let kmax = scale.iter().fold(0.0f64, |a, &b| a.max(b));
        let (metric, max_step) = if per_unknown {
            (scale.clone(), newton.max_step)
        } else {
            (vec![kmax; scale.len()], 0.5 * kmax)
        };
        Ok(Self {
            js,
            newton,
            scale,
            kmax,
            metric,
            min_step,
            first_step,
            release_first,
            max_step,
            iterations: 0,
            steps: 0,
        })
    }

    /// The Newton iterations of the follower's solves and the steps of its paths since the
    /// last call (or since it was made).
    pub(crate) fn take_counts(&mut self) -> (usize, usize) {
        (
            std::mem::take(&mut self.iterations),
            std::mem::take(&mut self.steps),
        )
    }

    /// One Newton solve on the follower's solver from its unknowns, counted.
    pub(crate) fn solve_once(
        &mut self,
        q: &[f64],
        w: &Wrench,
        newton: &NewtonOptions,
    ) -> Result<(), SolveError> {
        let r = self.js.solve_once(q, w, newton);
        self.count(&r);
        r.map(|_| ())
    }

    fn count<T: Iterations>(&mut self, r: &Result<T, SolveError>) {
        self.iterations += match r {
            Ok(t) => t.iterations(),
            Err(SolveError::DidNotConverge { iterations, .. }) => *iterations,
            Err(_) => 0,
        };
    }

    /// The unknowns' natural scales.
    pub(crate) fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// The Newton options of a path step.
    pub(crate) fn step_newton(&self) -> NewtonOptions {
        step_options(&self.newton, self.max_step)
    }

    /// The equilibrium at `path`'s point `t` by one path-step Newton solve from `x0`: a path's
    /// start.
    pub(crate) fn start(
        &mut self,
        path: &dyn Homotopy,
        t: f64,
        x0: &[f64],
    ) -> Result<PathPoint, SolveError> {
        let mut q = vec![0.0; self.js.model().actuator_dim()];
        let w = path.at(t, &mut q);
        let newton = self.step_newton();
        self.js.set_unknowns(x0)?;
        self.solve_once(&q, &w, &newton)?;
        Ok(PathPoint {
            t,
            x: self.js.unknowns().to_vec(),
        })
    }

    /// Follows `path` from the equilibrium `last` to `t_end` (module docs); returns the
    /// unknowns at its end (also the follower's) and where it first snapped.
    pub(crate) fn follow<E, H>(
        &mut self,
        path: &dyn Homotopy,
        hooks: &mut H,
        mut last: PathPoint,
        t_end: f64,
    ) -> Result<PathEnd, E>
    where
        E: From<ModelError> + From<SolveError> + From<Box<PathStop>>,
        H: PathHooks<'m, M, E>,
    {
        let m = self.js.model().unknown_dim();
        let min_step = self.min_step;
        let step_newton = self.step_newton();
        let phase_end = path.phase_end();
        let mut t = last.t;
        let mut qt = vec![0.0; self.js.model().actuator_dim()];
        self.js.set_unknowns(&last.x)?;
        let w0 = path.at(t, &mut qt);
        let mut sign = self
            .stability(&qt, &w0)?
            .and_then(|s| s.fold_sign())
            .unwrap_or(true);
        let mut before: Option<PathPoint> = None;
        let first_step = self.first_step;
        let mut h = first_step;
        let mut snapped = None;
        let mut steps = 0;
        let mut snaps = 0;
        let mut pred = vec![0.0; m];
        let mut rejection = StepRejection::None;
        let failed = |t: f64, failure, rejection, steps, snaps, x: &[f64]| {
            Box::new(PathStop {
                t,
                phase: path.phase(t),
                failure,
                rejection,
                steps,
                snaps,
                last_iterate: x.to_vec(),
                other_order: None,
            })
        };
        while t < t_end {
            steps += 1;
            self.steps += 1;
            if steps > MAX_STEPS {
                let limit = MAX_STEPS;
                let failure = PathFailure::TooManySteps { limit };
                return Err(failed(t, failure, rejection, steps - 1, snaps, &last.x).into());
            }
            // Do not step across the end of a phase.
            let mut next = (t + h).min(t_end);
            if t < phase_end && next > phase_end {
                next = phase_end;
            }
            // A step cut short at the end of a phase is the step that a rejection halves.
            h = next - t;
            let wt = path.at(next, &mut qt);
            // Within a phase, the robot's prediction or the secant of the last two points
            // (extrapolated along a phase only from that phase's steps).
            let same_phase = |b: &PathPoint| next <= phase_end || b.t >= phase_end;
            let before_here = before.as_ref().filter(|b| last.t > b.t && same_phase(b));
            pred.copy_from_slice(&last.x);
            if !hooks.predict(self, path, next, &qt, &wt, &last, before_here, &mut pred)? {
                if let Some(b) = before_here {
                    let r = (next - last.t) / (last.t - b.t);
                    for i in 0..m {
                        pred[i] += r * (last.x[i] - b.x[i]);
                    }
                }
            }
            let predicted_move = self.distance(&pred, &last.x);
            let step = next - t;
            let limit = 0.1 + 0.5 * predicted_move;
            // Newton converges close to the prediction; no fold crossed: the branch's
            // `det B_u(ℓ)` keeps its sign; under conservative loads the point must also be
            // stable (a conjugate point between two steps).
            rejection = match self.step(&qt, &wt, &pred, &step_newton)? {
                None => StepRejection::NewtonFailed { step },
                Some((correction, _)) if correction > limit => StepRejection::TooFar {
                    correction,
                    limit,
                    step,
                },
                Some((_, stability)) => match stability {
                    Some(s) if s.fold_sign() != Some(sign) => StepRejection::FoldCrossed {
                        distal_ratio: s.distal_ratio,
                        step,
                    },
                    Some(s) if !s.stable && s.conservative => StepRejection::Unstable {
                        margin: s.margin,
                        step,
                    },
                    Some(_) => StepRejection::None,
                    None => StepRejection::FoldCrossed {
                        distal_ratio: f64::NAN,
                        step,
                    },
                },
            };
            if rejection == StepRejection::None {
                before = Some(std::mem::replace(
                    &mut last,
                    PathPoint {
                        t: next,
                        x: self.js.unknowns().to_vec(),
                    },
                ));
                t = next;
                h = (2.0 * h).min(first_step);
                continue;
            }
            h *= 0.5;
            if h >= min_step {
                continue;
            }
            // A fold: the branch ends between t and t + min_step; land on the branch the robot
            // jumps to, just past it.
            if snaps == MAX_SNAPS {
                let failure = PathFailure::TooManySnaps { limit: MAX_SNAPS };
                return Err(failed(t, failure, rejection, steps, snaps, &last.x).into());
            }
            let past = (t + min_step).min(t_end);
            let past = if t < phase_end && past > phase_end {
                phase_end
            } else {
                past
            };
            let wt = path.at(past, &mut qt);
            let x = match self.land_after_fold(hooks, &qt, &wt, &last.x, &step_newton)? {
                Ok(x) => x,
                Err(failure) => match hooks.last_resort(self, &qt, &wt)? {
                    Some(x) => x,
                    None => {
                        return Err(failed(t, failure, rejection, steps, snaps, &last.x).into());
                    }
                },
            };
            snaps += 1;
            self.js.set_unknowns(&x)?;
            sign = self
                .stability(&qt, &wt)?
                .and_then(|s| s.fold_sign())
                .unwrap_or(sign);
            snapped.get_or_insert(past);
            before = None;
            last = PathPoint { t: past, x };
            t = past;
            h = first_step / 4.0;
        }
        self.js.set_unknowns(&last.x)?;
        Ok(PathEnd { x: last.x, snapped })
    }

    /// `max_i |a_i − b_i| / metric_i`: how far apart two points of the path are.
    fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..a.len()).fold(0.0f64, |d, i| d.max((a[i] - b[i]).abs() / self.metric[i]))
    }

    /// One Newton solve from `start`; if it converged, the correction (in the metric) and the
    /// stability test of the equilibrium (from the Newton's last pass; `None` when that pass
    /// could not decide).
    fn step(
        &mut self,
        q: &[f64],
        w: &Wrench,
        start: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Option<(f64, Option<Stability>)>, ModelError> {
        self.js.set_unknowns(start)?;
        let r = self.js.solve_once_with_stability(q, w, newton);
        self.count(&r);
        match r {
            Ok((_, tracked)) => {
                let correction = self.distance(self.js.unknowns(), start);
                let stability = match tracked {
                    Some(s) => Some(s),
                    None => self.stability(q, w)?,
                };
                Ok(Some((correction, stability)))
            }
            Err(SolveError::Model(e)) => Err(e),
            Err(_) => Ok(None),
        }
    }

    /// The stability test of the equilibrium in the unknowns (`None` when its pass failed).
    pub(crate) fn stability(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<Stability>, ModelError> {
        match self.js.stability_at_solution(q, w) {
            Ok(s) => Ok(Some(s)),
            Err(SolveError::Model(e)) => Err(e),
            Err(_) => Ok(None),
        }
    }

    /// The equilibrium of `(q, w)` the robot jumps to from the end `from` of a branch: the
    /// first stable one of the release of the holding load from `from` ([`Self::release`]),
    /// of Newton from `from`, from the straight robot and from the robot's pushes of `from`
    /// (the release first or last as `release_first` says); else the first that converged
    /// (unstable); else what was tried.
    fn land_after_fold<E, H: PathHooks<'m, M, E>>(
        &mut self,
        hooks: &mut H,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Result<Vec<f64>, PathFailure>, ModelError> {
        let m = from.len();
        // At most LANDING_ITERATIONS per Newton start (a start that lands does so in a few).
        let free = NewtonOptions {
            max_iterations: self.newton.max_iterations.min(LANDING_ITERATIONS),
            max_damping_steps: 8,
            max_step: f64::INFINITY,
            ..*newton
        };
        let mut fallback = None;
        // Newton from the branch's end (a fold the step rule met early, or a branch that goes
        // on), from the straight robot, then from the robot's pushes.
        let mut starts = vec![from.to_vec(), vec![0.0; m]];
        hooks.landing_starts(self, q, w, from, &mut starts);
        let mut release = Release {
            landed: None,
            passes: 0,
            holding_load: f64::NAN,
        };
        // The CTR's release of the holding load comes first: on 1,500 random unloaded Table I
        // CTR configurations it landed at 114 of 117 folds, Newton from the branch's end (then
        // tried before it) at none, the torsion pushes at the other 3.
        if self.release_first {
            release = self.release(q, w, from, &free, &mut fallback)?;
            if let Some(x) = release.landed {
                return Ok(Ok(x));
            }
        }
        for start in &starts {
            if self.try_landing(q, w, start, &free, &mut fallback)? {
                return Ok(Ok(self.js.unknowns().to_vec()));
            }
        }
        if !self.release_first {
            release = self.release(q, w, from, &free, &mut fallback)?;
            if let Some(x) = release.landed {
                return Ok(Ok(x));
            }
        }
        Ok(fallback.ok_or(PathFailure::NoLanding {
            newton_starts: starts.len(),
            release_passes: release.passes,
            holding_load: release.holding_load,
        }))
    }

    /// Newton from `start`: true when it converged on a stable equilibrium (in the follower's
    /// unknowns); an unstable one is kept in `fallback` if it is the first.
    fn try_landing(
        &mut self,
        q: &[f64],
        w: &Wrench,
        start: &[f64],
        newton: &NewtonOptions,
        fallback: &mut Option<Vec<f64>>,
    ) -> Result<bool, ModelError> {
        let Some((_, stability)) = self.step(q, w, start, newton)? else {
            return Ok(false);
        };
        if stability.is_some_and(|s| s.stable) {
            return Ok(true);
        }
        fallback.get_or_insert_with(|| self.js.unknowns().to_vec());
        Ok(false)
    }

    /// The release of the holding load (module docs): past a fold the branch's end `from` is
    /// an equilibrium of `(q, w)` only under the extra distal load its residual `r₀ = b(from)`
    /// stands for. The robot is followed while that load is released, `b(x) = μ r₀ / ‖r₀‖`
    /// from `μ = ‖r₀‖` towards 0, by pseudo-arclength continuation in `(x, μ)` (which goes on
    /// round the turning points of μ, where the robot would snap again), and each crossing of
    /// `μ = 0` is polished by Newton: the first stable equilibrium is the landing, the first
    /// unstable one goes to `fallback`. A curve that comes back to `from` is a closed loop
    /// without a crossing (2 of 315 releases on 2,000 random CTR configurations, seed 707), and
    /// the release stops there. The curve is followed from `from` first the way μ starts to
    /// decrease, then the other way, at most [`RELEASE_PASSES`] and [`RELEASE_PASSES_BACK`]
    /// passes.
    fn release(
        &mut self,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        newton: &NewtonOptions,
        fallback: &mut Option<Vec<f64>>,
    ) -> Result<Release, ModelError> {
        let m = from.len();
        let n1 = m + 1;
        let kmax = self.kmax;
        let mut out = Release {
            landed: None,
            passes: 0,
            holding_load: f64::NAN,
        };
        let mut r = vec![0.0; m];
        let mut b = vec![0.0; m * m];
        out.passes += 1;
        if !self.eval_rb(q, w, from, &mut r, &mut b)? {
            return Ok(out);
        }
        let r0 = norm(&r);
        out.holding_load = r0;
        if !(r0.is_finite() && r0 > 0.0) {
            return Ok(out);
        }
        let e0: Vec<f64> = r.iter().map(|v| v / r0).collect();
        let from_z = |i: usize| if i < m { from[i] } else { r0 };
        let b0 = b.clone();
        let mut tangent = vec![0.0; n1];
        let mut a = vec![0.0; n1 * n1];
        let mut lu = vec![0.0; n1 * n1];
        let mut piv = vec![0; n1];
        let mut rhs = vec![0.0; n1];
        let (h_max, h_min) = (0.5 * kmax, 1e-4 * kmax);
        let tol = newton.residual_tolerance;
        // The tangent at z (r, b evaluated there): [B_u, −e₀; orientᵀ] t = [0; 1], normalised.
        let tangent_at = |b: &[f64],
                          orient: &[f64],
                          t: &mut [f64],
                          a: &mut [f64],
                          lu: &mut [f64],
                          piv: &mut [usize]| {
            fill_extended(a, b, &e0, orient, m);
            t.fill(0.0);
            t[m] = 1.0;
            if !lu_solve(a, lu, piv, t) {
                return false;
            }
            let nt = norm(t);
            t.iter_mut().for_each(|v| *v /= nt);
            true
        };
        let mut pred = vec![0.0; n1];
        let mut zt = vec![0.0; n1];
        let mut t_new = vec![0.0; n1];
        // Both ways along the curve from the branch's end: first the way μ starts to decrease
        // (at a fold the curve runs along B_u's null vector, and which way the robot goes is
        // not known beforehand).
        for way in [-1.0, 1.0] {
            // z = (x, μ), both in the residual's units.
            let mut z: Vec<f64> = from.iter().copied().chain([r0]).collect();
            let mut orient = vec![0.0; n1];
            orient[m] = way;
            if !tangent_at(&b0, &orient, &mut tangent, &mut a, &mut lu, &mut piv) {
                return Ok(out);
            }
            let budget = out.passes
                + if way < 0.0 {
                    RELEASE_PASSES
                } else {
                    RELEASE_PASSES_BACK
                };
            let h0 = 0.05 * kmax;
            let mut h = h0;
            // How far the curve has gone from the branch's end.
            let mut far = 0.0f64;
            while out.passes < budget {
                for i in 0..n1 {
                    pred[i] = z[i] + h * tangent[i];
                }
                zt.copy_from_slice(&pred);
                // The corrector: Newton on (b(x) − μ e₀, tᵀ(z − pred)) = 0.
                let mut converged = false;
                for _ in 0..RELEASE_CORRECTIONS {
                    out.passes += 1;
                    if !self.eval_rb(q, w, &zt[..m], &mut r, &mut b)? {
                        break;
                    }
                    for i in 0..m {
                        rhs[i] = -(r[i] - zt[m] * e0[i]);
                    }
                    if norm(&rhs[..m]) <= tol.max(1e-9 * r0) {
                        converged = true;
                        break;
                    }
                    rhs[m] = -(0..n1).map(|i| tangent[i] * (zt[i] - pred[i])).sum::<f64>();
                    fill_extended(&mut a, &b, &e0, &tangent, m);
                    if !lu_solve(&a, &mut lu, &mut piv, &mut rhs) {
                        break;
                    }
                    for i in 0..n1 {
                        zt[i] += rhs[i];
                    }
                }
                let moved = (0..n1).fold(0.0f64, |acc, i| acc.max((zt[i] - pred[i]).abs()));
                if !converged || moved > 0.5 * h {
                    h *= 0.5;
                    if h < h_min {
                        break;
                    }
                    continue;
                }
                // Accepted: the new tangent, oriented along the last one.
                if !tangent_at(&b, &tangent, &mut t_new, &mut a, &mut lu, &mut piv) {
                    break;
                }
                let (mu0, mu1) = (z[m], zt[m]);
                if (mu0 > 0.0) != (mu1 > 0.0) {
                    // A crossing of μ = 0: Newton from the interpolated point.
                    let f = mu0 / (mu0 - mu1);
                    let x: Vec<f64> = (0..m).map(|i| z[i] + f * (zt[i] - z[i])).collect();
                    out.passes += 1;
                    if self.try_landing(q, w, &x, newton, fallback)? {
                        out.landed = Some(self.js.unknowns().to_vec());
                        return Ok(out);
                    }
                }
                // Back at the branch's end after going away: the curve through it is a closed
                // loop without a crossing of μ = 0, and the other way is the same loop.
                let back = (0..n1).fold(0.0f64, |acc, i| acc.max((zt[i] - from_z(i)).abs()));
                far = far.max(back);
                if far >= 2.0 * h0 && back <= h0.min(0.25 * far) {
                    out.holding_load = zt[m];
                    return Ok(out);
                }
                z.copy_from_slice(&zt);
                std::mem::swap(&mut tangent, &mut t_new);
                out.holding_load = z[m];
                if z[..m].iter().any(|v| v.abs() > RELEASE_BOUND * kmax) {
                    break;
                }
                h = (2.0 * h).min(h_max);
            }
        }
        Ok(out)
    }

    /// The residual and `B_u` at `x` on the follower's solver; false when the pass failed.
    fn eval_rb(
        &mut self,
        q: &[f64],
        w: &Wrench,
        x: &[f64],
        r: &mut [f64],
        b: &mut [f64],
    ) -> Result<bool, ModelError> {
        match self.js.residual_and_shooting_jacobian(x, q, w, r, b) {
            Ok(ok) => Ok(ok),
            Err(SolveError::Model(e)) => Err(e),
            Err(_) => Ok(false),
        }
    }
}

/// What reports Newton iterations.
trait Iterations {
    fn iterations(&self) -> usize;
}

impl Iterations for crate::solver::newton::NewtonReport {
    fn iterations(&self) -> usize {
        self.iterations
    }
}

impl<T> Iterations for (crate::solver::newton::NewtonReport, T) {
    fn iterations(&self) -> usize {
        self.0.iterations
    }
}

/// What the release of the holding load found and what it cost.
struct Release {
    /// The stable equilibrium it landed on.
    landed: Option<Vec<f64>>,
    /// Passes spent.
    passes: usize,
    /// The holding load `μ` (a residual norm) where it stopped.
    holding_load: f64,
}

/// `[B_u, −e₀; lastᵀ]`, row-major (m + 1) × (m + 1), into `a`.
fn fill_extended(a: &mut [f64], b: &[f64], e0: &[f64], last: &[f64], m: usize) {
    let n1 = m + 1;
    for i in 0..m {
        a[i * n1..i * n1 + m].copy_from_slice(&b[i * m..(i + 1) * m]);
        a[i * n1 + m] = -e0[i];
    }
    a[m * n1..].copy_from_slice(last);
}
