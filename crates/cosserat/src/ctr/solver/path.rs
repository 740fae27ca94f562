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
//! the stable equilibrium the robot jumps to — the first stable one of Newton from the last
//! path point, from the straight robot and from the last point with its torsions pushed either
//! way — and reports the path parameter of the first jump ([`CtrSolution::snapped`]). If no
//! stable equilibrium is found there, the path continues on the unstable one, and the solution
//! says so.
//!
//! A warm solve (along a trajectory) starts Newton from the last solution. Where that fails, or
//! comes back on an unstable equilibrium from a stable last one under conservative loads, the
//! move crossed a fold and the robot snapped on the way: the solve then follows the straight
//! path from the last `(q, w)` to the target by the same rules (`t ∈ [0, 1]`), landing past the
//! fold as above — with, as a last resort, the equilibrium the cold path reaches there — and
//! reports the fraction of the move where it snapped.

use super::{CtrError, CtrSolver};
use crate::Wrench;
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
    /// (`t ∈ [1, 2]`).
    Cold {
        target: &'a [f64],
        wrench: &'a Wrench,
        delta: Vec<f64>,
        n: usize,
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
            } => {
                q.copy_from_slice(target);
                let r = t.min(1.0);
                for i in 1..*n {
                    q[i] = target[0] + r * delta[i];
                }
                wrench.scaled((t - 1.0).clamp(0.0, 1.0))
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
        let m = self.model.unknown_dim();
        let path = Path::Cold {
            target: q,
            wrench: w,
            delta: (0..n).map(|i| wrap(q[i] - q[0])).collect(),
            n,
        };
        let rotates = (1..n).any(|i| wrap(q[i] - q[0]) != 0.0);
        let loads = w.force != nalgebra::Vector3::zeros() || w.moment != nalgebra::Vector3::zeros();
        let t_end = if loads { 2.0 } else { 1.0 };
        let mut qt = q.to_vec();
        // The aligned, unloaded robot.
        let t: f64 = if rotates { 0.0 } else { 1.0 };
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
        while t < t_end {
            steps += 1;
            if steps > MAX_STEPS {
                return Err(CtrError::Solve(crate::SolveError::DidNotConverge {
                    reason: crate::solver::Termination::MaxIterations,
                    iterations: steps,
                    residual_norm: f64::NAN,
                    last_iterate: last.x.clone(),
                    continuation_tried: true,
                }));
            }
            // Do not step across the end of a phase (the rotations').
            let mut next = (t + h).min(t_end);
            if t < phase_end && next > phase_end {
                next = phase_end;
            }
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
            let close = self
                .path_step(&qt, &wt, &pred, &step_newton)?
                .is_some_and(|correction| correction <= 0.1 * kmax + 0.5 * predicted_move);
            // No fold crossed: the branch's `det B_u(ℓ)` keeps its sign; under conservative
            // loads the point must also be stable (a conjugate point between two steps).
            let ok = close
                && self
                    .path_stability(&qt, &wt)?
                    .is_some_and(|s| s.fold_sign() == Some(sign) && (s.stable || !s.conservative));
            if ok {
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
            snaps += 1;
            if snaps > MAX_SNAPS {
                return Err(CtrError::Solve(crate::SolveError::DidNotConverge {
                    reason: crate::solver::Termination::Stalled,
                    iterations: steps,
                    residual_norm: f64::NAN,
                    last_iterate: last.x.clone(),
                    continuation_tried: true,
                }));
            }
            let past = (t + MIN_STEP).min(t_end);
            let past = if t < phase_end && past > phase_end {
                phase_end
            } else {
                past
            };
            let wt = path.at(past, &mut qt);
            let x = match self.land_after_fold(&qt, &wt, &last.x, &scale, &step_newton) {
                Ok(x) => x,
                // A warm path's last resort: the equilibrium the cold path reaches there.
                Err(CtrError::Solve(_)) if matches!(path, Path::Warm { .. }) => {
                    let wq = qt.clone();
                    self.cold_path(&wq, &wt)?;
                    self.js.unknowns().to_vec()
                }
                Err(e) => return Err(e),
            };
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

    /// One Newton solve from `start`; the correction's ∞-norm if it converged.
    fn path_step(
        &mut self,
        q: &[f64],
        w: &Wrench,
        start: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Option<f64>, CtrError> {
        self.path_js.set_unknowns(start)?;
        match self.path_js.solve_once(q, w, newton) {
            Ok(_) => Ok(Some(
                self.path_js
                    .unknowns()
                    .iter()
                    .zip(start)
                    .fold(0.0f64, |a, (x, s)| a.max((x - s).abs())),
            )),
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

    /// The equilibrium of `(q, w)` the robot jumps to from the end `from` of a branch: the first
    /// stable one of Newton from `from`, from the straight robot, and from `from` with the
    /// torsions pushed either way (by fractions of the unknowns' `scale`); else the first that
    /// converged (unstable); else an error.
    fn land_after_fold(
        &mut self,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        scale: &[f64],
        newton: &NewtonOptions,
    ) -> Result<Vec<f64>, CtrError> {
        let m = from.len();
        let free = NewtonOptions {
            max_iterations: self.options.newton.max_iterations.min(20),
            max_damping_steps: 8,
            max_step: f64::INFINITY,
            ..*newton
        };
        // Newton from the branch's end, from the straight robot, then from the branch's end
        // with one torsion pushed either way by growing amounts (a torsional snap moves the
        // torsions by a sizeable fraction of the tubes' curvature).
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
        let mut fallback = None;
        for start in &starts {
            if self.path_step(q, w, start, &free)?.is_none() {
                continue;
            }
            if self.path_stability(q, w)?.is_some_and(|s| s.stable) {
                return Ok(self.path_js.unknowns().to_vec());
            }
            fallback.get_or_insert_with(|| self.path_js.unknowns().to_vec());
        }
        fallback.ok_or_else(|| {
            CtrError::Solve(crate::SolveError::DidNotConverge {
                reason: crate::solver::Termination::Stalled,
                iterations: 0,
                residual_norm: f64::NAN,
                last_iterate: from.to_vec(),
                continuation_tried: true,
            })
        })
    }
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
