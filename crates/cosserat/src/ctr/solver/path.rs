//! Cold solves: which equilibrium comes back. A concentric-tube robot is multi-stable over much
//! of its workspace, so a cold solve (no warm state: a new solver, after
//! [`CtrSolver::reset`]) follows the quasi-static path a real robot takes to the target:
//!
//! 1. from the aligned, unloaded robot (every `α_i = α₁`, the target insertions): its equilibrium
//!    is torsion-free and unique;
//! 2. each tube's relative rotation goes the short way, `α_i(t) = α₁ + t Δ_i` with
//!    `Δ_i = α_i − α₁` wrapped to `(−π, π]`, for the path parameter `t ∈ [0, 1]`;
//! 3. then the wrench: `w(t) = (t − 1) w` for `t ∈ [1, 2]`.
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
//! ([`CtrSolution::snapped`]). The landing is the first stable equilibrium of
//!
//! 1. the release of the holding load: just past the fold the branch's end `x₀` is still an
//!    equilibrium, but only under the extra distal load its residual `r₀ = b(x₀)` stands for
//!    (tip moments and torques). The robot is followed while that load is released,
//!    `b(x) = μ r₀/‖r₀‖` from `μ = ‖r₀‖` to 0, by pseudo-arclength continuation in `(x, μ)`
//!    (a Newton homotopy that goes on round the turning points of μ, where the robot would
//!    snap again), every crossing of `μ = 0` polished by Newton. Newton from nearby starts
//!    stalls in the residual's valley at a fold (issue 17: every start failed on three of
//!    40,000 random Table I configurations); the release moves along that valley to where it
//!    reaches zero (followed both ways from the branch's end);
//! 2. Newton from the branch's end, from the straight robot and from the branch's end with its
//!    torsions pushed either way.
//!
//! If no stable equilibrium is found there, the path continues on the first unstable one, and
//! the solution says so; if none at all, the path stops. A loaded cold solve whose path stopped
//! then takes the phases in the other order — the wrench on the aligned robot (`t ∈ [0, 1]`),
//! then the rotations (`t ∈ [1, 2]`; `snapped` is then on this path's parameter), where the first
//! met a fold it could not land past (not the snap or step limit): such a fold need not be on
//! that path (1 of 10,000 random
//! Table I configurations under 0.2 N, seed 404, which this order solves). Where both stop, the
//! error is [`CtrError::PathFailed`]: for each order the path parameter, the phase, what failed
//! and the test the last step failed.
//!
//! The path's Newton solves record the stability test's cut robot in every pass and decide it
//! on the last (the equilibrium's), so a path step costs no pass of its own for the verdict.
//!
//! A warm solve (along a trajectory) starts Newton from the last solution. Where that fails, or
//! comes back on an unstable equilibrium from a stable last one under conservative loads, the
//! move crossed a fold and the robot snapped on the way: the solve then follows the straight
//! path from the last `(q, w)` to the target by the same rules (`t ∈ [0, 1]`), landing past the
//! fold as above — with, as a last resort, the equilibrium the cold path reaches there — and
//! reports the fraction of the move where it snapped.

use super::{CtrError, CtrSolver};
use crate::Wrench;
use crate::ctr::{PathFailure, PathStop, StepRejection};
use crate::jacobian::{RobotModel, Stability};
use crate::solver::NewtonOptions;
use std::f64::consts::PI;

/// The first path step (and the largest).
const FIRST_STEP: f64 = 0.25;
/// Below this step the path has reached a fold.
pub(super) const MIN_STEP: f64 = 1.0 / 256.0;
/// At most this many path steps (a bound on the cost of a cold solve).
const MAX_STEPS: usize = 400;
/// At most this many snap-throughs per path: each landing tries many starts, so this bounds
/// the cost of a path through a wild region (a real robot's move snaps once or twice).
const MAX_SNAPS: usize = 8;

/// At most this many passes of one release of the holding load ([`CtrSolver::release`]) the
/// way μ starts to decrease. On 2,000 random Table I configurations, unloaded and under 0.2 N
/// (seed 505), the 288 releases that landed took 57 passes (median), 85 (90 %), 105 (99 %) and
/// 136 at most that way, but a budget of 150 lost landings that need more (seed 606: a fold at
/// t = 0.926 whose release lands after 150–300 passes, 98 ms → 510 ms through the other starts).
const RELEASE_PASSES: usize = 300;
/// At most this many passes the other way: one of those 288 landed that way (after 6 passes);
/// the 15 that did not land spent both budgets, most of those solves' time at 300 each way.
const RELEASE_PASSES_BACK: usize = 100;
/// Corrector iterations per release step.
const RELEASE_CORRECTIONS: usize = 5;
/// Newton iterations per landing start. On 2,000 random Table I configurations, unloaded and
/// under 0.2 N (seed 707), the starts that landed took 6–7 iterations and almost every start
/// that failed ran to the former limit of 20, most of a slow landing's time.
const LANDING_ITERATIONS: usize = 12;
/// The release gives up where an unknown exceeds this many times the unknowns' scale.
const RELEASE_BOUND: f64 = 50.0;

/// The path's integrator: fixed-step Dormand–Prince 5 at 1 cm, whatever the solver's own (the
/// path only has to stay on its branch; its tip is within ~1e-9 m of a tight solve on the
/// Table I robot). The solve at the target then starts from the path's end.
pub(super) const PATH_INTEGRATOR: crate::jacobian::Integrator =
    crate::jacobian::Integrator::Rk45 { step: 0.01 };

/// `x` wrapped to `(−π, π]`.
fn wrap(x: f64) -> f64 {
    let y = (x + PI).rem_euclid(2.0 * PI) - PI;
    if y == -PI { PI } else { y }
}

/// One point of the path: its parameter and solution.
#[derive(Clone, Debug)]
struct PathPoint {
    t: f64,
    x: Vec<f64>,
}

/// A quasi-static path: the configuration and wrench at each path parameter t.
enum Path<'a> {
    /// A cold solve's: the relative rotations the short way (`t ∈ [0, 1]`), then the wrench
    /// (`t ∈ [1, 2]`); or, with `wrench_first`, the other way round.
    Cold {
        target: &'a [f64],
        wrench: &'a Wrench,
        delta: Vec<f64>,
        n: usize,
        wrench_first: bool,
    },
    /// A warm solve's, after the solve from the last solution failed or came back unstable:
    /// the straight line `t ∈ [0, 1]` from the last solved `(q, w)` to the target.
    Warm {
        from: (&'a [f64], Wrench),
        to: (&'a [f64], &'a Wrench),
    },
}

impl Path<'_> {
    fn at(&self, t: f64, q: &mut [f64]) -> Wrench {
        match self {
            Path::Cold {
                target,
                wrench,
                delta,
                n,
                wrench_first,
            } => {
                let (r, load) = if *wrench_first {
                    ((t - 1.0).clamp(0.0, 1.0), t.min(1.0))
                } else {
                    (t.min(1.0), (t - 1.0).clamp(0.0, 1.0))
                };
                q.copy_from_slice(target);
                for i in 1..*n {
                    q[i] = target[0] + r * delta[i];
                }
                wrench.scaled(load)
            }
            Path::Warm { from, to } => {
                for (qi, (a, b)) in q.iter_mut().zip(from.0.iter().zip(to.0)) {
                    *qi = a + t * (b - a);
                }
                Wrench::new(
                    from.1.force + (to.1.force - from.1.force) * t,
                    from.1.moment + (to.1.moment - from.1.moment) * t,
                )
            }
        }
    }

    /// The phase of the path at `t` (for errors).
    fn phase(&self, t: f64) -> &'static str {
        match self {
            Path::Cold { wrench_first, .. } if (t < 1.0) != *wrench_first => "rotations",
            Path::Cold { .. } => "wrench",
            Path::Warm { .. } => "warm move",
        }
    }

    /// The parameter where one phase of the path ends and the next begins: steps stop there and
    /// predictions do not extrapolate across it.
    fn phase_end(&self) -> f64 {
        match self {
            Path::Cold { .. } => 1.0,
            Path::Warm { .. } => f64::INFINITY,
        }
    }
}

/// The Newton options of the path's steps, from the solver's.
fn step_options(options: &NewtonOptions, kmax: f64) -> NewtonOptions {
    // A path step should converge in a few iterations from its prediction; one that does not is
    // halved rather than rescued by line search and damping. The user's iteration limit bounds
    // every Newton solve of the path too.
    NewtonOptions {
        residual_tolerance: 1e-8_f64.max(options.residual_tolerance),
        max_iterations: options.max_iterations.min(8),
        max_backtracks: 3,
        max_damping_steps: 4,
        max_step: 0.5 * kmax,
    }
}

impl CtrSolver<'_> {
    /// The cold path to `(q, w)` (module docs); leaves the unknowns at the path's end (an
    /// equilibrium of `(q, w)` up to 2π in the rotations) and returns where it first snapped.
    pub(super) fn cold_path(&mut self, q: &[f64], w: &Wrench) -> Result<Option<f64>, CtrError> {
        let n = self.model.tubes();
        let rotates = (1..n).any(|i| wrap(q[i] - q[0]) != 0.0);
        let loads = w.force != nalgebra::Vector3::zeros() || w.moment != nalgebra::Vector3::zeros();
        match self.cold_path_in_order(q, w, false, rotates, loads) {
            // The other order, where it is another path and this one met a fold it could not
            // land past (not the snap or step limit: a path that wild is not rescued by the
            // order, and a second one would double the cost of a failure).
            Err(CtrError::PathFailed(mut stop))
                if rotates && loads && matches!(stop.failure, PathFailure::NoLanding { .. }) =>
            {
                match self.cold_path_in_order(q, w, true, rotates, loads) {
                    Err(CtrError::PathFailed(other)) => {
                        stop.other_order = Some(other);
                        Err(CtrError::PathFailed(stop))
                    }
                    done => done,
                }
            }
            done => done,
        }
    }

    /// The cold path in one order of its phases (`rotates`: some relative rotation is not zero;
    /// `loads`: the wrench is not zero).
    fn cold_path_in_order(
        &mut self,
        q: &[f64],
        w: &Wrench,
        wrench_first: bool,
        rotates: bool,
        loads: bool,
    ) -> Result<Option<f64>, CtrError> {
        let n = self.model.tubes();
        let m = self.model.unknown_dim();
        let path = Path::Cold {
            target: q,
            wrench: w,
            delta: (0..n).map(|i| wrap(q[i] - q[0])).collect(),
            n,
            wrench_first,
        };
        // A phase with nothing to do is skipped.
        let (skip_first, skip_second) = if wrench_first {
            (!loads, !rotates)
        } else {
            (!rotates, !loads)
        };
        let t_end = if skip_second { 1.0 } else { 2.0 };
        let mut qt = q.to_vec();
        // The aligned, unloaded robot.
        let t: f64 = if skip_first { 1.0 } else { 0.0 };
        let w0 = path.at(t, &mut qt);
        let step_newton = step_options(&self.options.newton, self.path_scales().1);
        self.path_js.set_unknowns(&vec![0.0; m])?;
        self.path_js.solve_once(&qt, &w0, &step_newton)?;
        let start = PathPoint {
            t,
            x: self.path_js.unknowns().to_vec(),
        };
        self.follow(&path, start, t_end)
    }

    /// The warm path (module docs) from the last solution `from_x` of `from` to `(q, w)`; leaves
    /// the unknowns at its end and returns where it first snapped (the fraction of the move).
    pub(super) fn warm_path(
        &mut self,
        from: (&[f64], Wrench),
        from_x: &[f64],
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<f64>, CtrError> {
        let path = Path::Warm { from, to: (q, w) };
        let start = PathPoint {
            t: 0.0,
            x: from_x.to_vec(),
        };
        self.path_js.set_unknowns(from_x)?;
        self.follow(&path, start, 1.0)
    }

    /// The unknowns' scales and the largest of them.
    fn path_scales(&self) -> (Vec<f64>, f64) {
        let mut scale = vec![1.0; self.model.unknown_dim()];
        self.model.unknown_scales(&mut scale);
        let kmax = scale.iter().fold(0.0f64, |a, &b| a.max(b));
        (scale, kmax)
    }

    /// Follows `path` from the equilibrium `last` (in `path_js`'s unknowns too) to `t_end`
    /// (module docs); leaves the solver's unknowns at the end and returns where it first
    /// snapped.
    fn follow(
        &mut self,
        path: &Path<'_>,
        mut last: PathPoint,
        t_end: f64,
    ) -> Result<Option<f64>, CtrError> {
        let m = self.model.unknown_dim();
        let (scale, kmax) = self.path_scales();
        let step_newton = step_options(&self.options.newton, kmax);
        let phase_end = path.phase_end();
        let mut t = last.t;
        let mut qt = vec![0.0; self.model.actuator_dim()];
        let w0 = path.at(t, &mut qt);
        let mut sign = self
            .path_stability(&qt, &w0)?
            .and_then(|s| s.fold_sign())
            .unwrap_or(true);
        let mut before: Option<PathPoint> = None;
        let mut h = FIRST_STEP;
        let mut snapped = None;
        let mut steps = 0;
        let mut snaps = 0;
        let mut pred = vec![0.0; m];
        let mut rejection = StepRejection::None;
        let failed = |t: f64, failure, rejection, steps, snaps, x: &[f64]| {
            CtrError::PathFailed(Box::new(PathStop {
                t,
                phase: path.phase(t),
                failure,
                rejection,
                steps,
                snaps,
                last_iterate: x.to_vec(),
                other_order: None,
            }))
        };
        while t < t_end {
            steps += 1;
            if steps > MAX_STEPS {
                let limit = MAX_STEPS;
                let failure = PathFailure::TooManySteps { limit };
                return Err(failed(t, failure, rejection, steps - 1, snaps, &last.x));
            }
            // Do not step across the end of a phase (the rotations').
            let mut next = (t + h).min(t_end);
            if t < phase_end && next > phase_end {
                next = phase_end;
            }
            // A step cut short at the end of a phase is the step that a rejection halves.
            h = next - t;
            // The secant prediction within a phase.
            pred.copy_from_slice(&last.x);
            let mut predicted_move = 0.0f64;
            if let Some(b) = &before {
                // Extrapolate along the wrench only from wrench steps.
                if last.t > b.t && (next <= phase_end || b.t >= phase_end) {
                    let r = (next - last.t) / (last.t - b.t);
                    for i in 0..m {
                        pred[i] += r * (last.x[i] - b.x[i]);
                        predicted_move = predicted_move.max((pred[i] - last.x[i]).abs());
                    }
                }
            }
            let wt = path.at(next, &mut qt);
            let step = next - t;
            let limit = 0.1 * kmax + 0.5 * predicted_move;
            // Newton converges close to the prediction; no fold crossed: the branch's
            // `det B_u(ℓ)` keeps its sign; under conservative loads the point must also be
            // stable (a conjugate point between two steps).
            rejection = match self.path_step(&qt, &wt, &pred, &step_newton)? {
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
                        x: self.path_js.unknowns().to_vec(),
                    },
                ));
                t = next;
                h = (2.0 * h).min(FIRST_STEP);
                continue;
            }
            h *= 0.5;
            if h >= MIN_STEP {
                continue;
            }
            // A fold: the branch ends between t and t + MIN_STEP; land on the branch the robot
            // jumps to, just past it.
            if snaps == MAX_SNAPS {
                let failure = PathFailure::TooManySnaps { limit: MAX_SNAPS };
                return Err(failed(t, failure, rejection, steps, snaps, &last.x));
            }
            let past = (t + MIN_STEP).min(t_end);
            let past = if t < phase_end && past > phase_end {
                phase_end
            } else {
                past
            };
            let wt = path.at(past, &mut qt);
            let landing = self.land_after_fold(&qt, &wt, &last.x, &scale, &step_newton)?;
            let x = match landing {
                Ok(x) => x,
                // A warm path's last resort: the equilibrium the cold path reaches there.
                Err(_) if matches!(path, Path::Warm { .. }) => {
                    let wq = qt.clone();
                    self.cold_path(&wq, &wt)?;
                    self.js.unknowns().to_vec()
                }
                Err(failure) => {
                    return Err(failed(t, failure, rejection, steps, snaps, &last.x));
                }
            };
            snaps += 1;
            self.path_js.set_unknowns(&x)?;
            sign = self
                .path_stability(&qt, &wt)?
                .and_then(|s| s.fold_sign())
                .unwrap_or(sign);
            snapped.get_or_insert(past);
            before = None;
            last = PathPoint { t: past, x };
            t = past;
            h = FIRST_STEP / 4.0;
        }
        self.js.set_unknowns(&last.x)?;
        Ok(snapped)
    }

    /// One Newton solve from `start`; if it converged, the correction's ∞-norm and the
    /// stability test of the equilibrium (from the Newton's last pass; `None` when that pass
    /// could not decide).
    fn path_step(
        &mut self,
        q: &[f64],
        w: &Wrench,
        start: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Option<(f64, Option<Stability>)>, CtrError> {
        self.path_js.set_unknowns(start)?;
        match self.path_js.solve_once_with_stability(q, w, newton) {
            Ok((_, tracked)) => {
                let correction = self
                    .path_js
                    .unknowns()
                    .iter()
                    .zip(start)
                    .fold(0.0f64, |a, (x, s)| a.max((x - s).abs()));
                let stability = match tracked {
                    Some(s) => Some(s),
                    None => self.path_stability(q, w)?,
                };
                Ok(Some((correction, stability)))
            }
            Err(crate::SolveError::Model(e)) => Err(e.into()),
            Err(_) => Ok(None),
        }
    }

    /// The stability test of the equilibrium in the unknowns (`None` when its pass failed).
    fn path_stability(&mut self, q: &[f64], w: &Wrench) -> Result<Option<Stability>, CtrError> {
        match self.path_js.stability_at_solution(q, w) {
            Ok(s) => Ok(Some(s)),
            Err(crate::SolveError::Model(e)) => Err(e.into()),
            Err(_) => Ok(None),
        }
    }

    /// The equilibrium of `(q, w)` the robot jumps to from the end `from` of a branch: the
    /// first stable one of the release of the holding load from `from` ([`Self::release`]),
    /// of Newton from `from`, from the straight robot and from `from` with the torsions pushed
    /// either way (by fractions of the unknowns' `scale`); else the first that converged
    /// (unstable); else what was tried.
    fn land_after_fold(
        &mut self,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        scale: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Result<Vec<f64>, PathFailure>, CtrError> {
        let m = from.len();
        // At most LANDING_ITERATIONS per Newton start (a start that lands does so in a few).
        let free = NewtonOptions {
            max_iterations: self.options.newton.max_iterations.min(LANDING_ITERATIONS),
            max_damping_steps: 8,
            max_step: f64::INFINITY,
            ..*newton
        };
        let mut fallback = None;
        // The release of the holding load first: on 1,500 random unloaded Table I
        // configurations it landed at 114 of 117 folds, Newton from the branch's end (then tried
        // before it) at none, the torsion pushes at the other 3.
        let release = self.release(q, w, from, scale, &free, &mut fallback)?;
        if let Some(x) = release.landed {
            return Ok(Ok(x));
        }
        // Newton from the branch's end (a fold the step rule met early, or a branch that goes
        // on), from the straight robot, then from the branch's end with one torsion pushed
        // either way by growing amounts (a torsional snap moves the torsions by a sizeable
        // fraction of the tubes' curvature).
        let mut starts = vec![from.to_vec(), vec![0.0; m]];
        for a in [0.1, 0.25, 0.5, 1.0] {
            for j in 2..m {
                for sign in [1.0, -1.0] {
                    let mut x = from.to_vec();
                    x[j] += sign * a * scale[j];
                    starts.push(x);
                }
            }
        }
        for start in &starts {
            if self.try_landing(q, w, start, &free, &mut fallback)? {
                return Ok(Ok(self.path_js.unknowns().to_vec()));
            }
        }
        Ok(fallback.ok_or(PathFailure::NoLanding {
            newton_starts: starts.len(),
            release_passes: release.passes,
            holding_load: release.holding_load,
        }))
    }

    /// Newton from `start`: true when it converged on a stable equilibrium (in the path's
    /// unknowns); an unstable one is kept in `fallback` if it is the first.
    fn try_landing(
        &mut self,
        q: &[f64],
        w: &Wrench,
        start: &[f64],
        newton: &NewtonOptions,
        fallback: &mut Option<Vec<f64>>,
    ) -> Result<bool, CtrError> {
        let Some((_, stability)) = self.path_step(q, w, start, newton)? else {
            return Ok(false);
        };
        if stability.is_some_and(|s| s.stable) {
            return Ok(true);
        }
        fallback.get_or_insert_with(|| self.path_js.unknowns().to_vec());
        Ok(false)
    }

    /// The release of the holding load (module docs): past a fold the branch's end `from` is
    /// an equilibrium of `(q, w)` only under the extra distal load its residual `r₀ = b(from)`
    /// stands for. The robot is followed while that load is released, `b(x) = μ r₀ / ‖r₀‖`
    /// from `μ = ‖r₀‖` towards 0, by pseudo-arclength continuation in `(x, μ)` (which goes on
    /// round the turning points of μ, where the robot would snap again), and each crossing of
    /// `μ = 0` is polished by Newton: the first stable equilibrium is the landing, the first
    /// unstable one goes to `fallback`. A curve that comes back to `from` is a closed loop
    /// without a crossing (2 of 315 releases on 2,000 random configurations, seed 707), and the
    /// release stops there. The curve is followed from `from` first the way μ
    /// starts to decrease, then the other way, at most [`RELEASE_PASSES`] and
    /// [`RELEASE_PASSES_BACK`] passes.
    fn release(
        &mut self,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        scale: &[f64],
        newton: &NewtonOptions,
        fallback: &mut Option<Vec<f64>>,
    ) -> Result<Release, CtrError> {
        let m = from.len();
        let n1 = m + 1;
        let kmax = scale.iter().fold(0.0f64, |a, &b| a.max(b));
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
        let r0 = crate::robot::warm::norm(&r);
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
            if !crate::robot::warm::lu_solve(a, lu, piv, t) {
                return false;
            }
            let nt = crate::robot::warm::norm(t);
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
            // z = (x, μ), both in 1/m.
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
                    if crate::robot::warm::norm(&rhs[..m]) <= tol.max(1e-9 * r0) {
                        converged = true;
                        break;
                    }
                    rhs[m] = -(0..n1).map(|i| tangent[i] * (zt[i] - pred[i])).sum::<f64>();
                    fill_extended(&mut a, &b, &e0, &tangent, m);
                    if !crate::robot::warm::lu_solve(&a, &mut lu, &mut piv, &mut rhs) {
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
                        out.landed = Some(self.path_js.unknowns().to_vec());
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

    /// The residual and `B_u` at `x` on the path's solver; false when the pass failed.
    fn eval_rb(
        &mut self,
        q: &[f64],
        w: &Wrench,
        x: &[f64],
        r: &mut [f64],
        b: &mut [f64],
    ) -> Result<bool, CtrError> {
        match self.path_js.residual_and_shooting_jacobian(x, q, w, r, b) {
            Ok(ok) => Ok(ok),
            Err(crate::SolveError::Model(e)) => Err(e.into()),
            Err(_) => Ok(false),
        }
    }
}

/// What the release of the holding load found and what it cost.
struct Release {
    /// The stable equilibrium it landed on.
    landed: Option<Vec<f64>>,
    /// Passes spent.
    passes: usize,
    /// The holding load `μ` (the residual, 1/m) where it stopped.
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

#[cfg(test)]
mod tests {
    use super::wrap;
    use std::f64::consts::PI;

    #[test]
    fn rotations_go_the_short_way() {
        assert_eq!(wrap(0.5), 0.5);
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
    }
}
