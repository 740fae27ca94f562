//! Cold solves: which equilibrium comes back. A concentric-tube robot is multi-stable over much
//! of its workspace, so a cold solve (no warm state: a new solver, after
//! [`CtrSolver::reset`]) follows the quasi-static path a real robot takes to the target, on the
//! path follower every robot shares (`crate::robot::path`: secant steps that must stay on
//! their branch — no fold crossed, stable under conservative loads —, halved to a fold, then the
//! landing on the equilibrium the robot snaps to):
//!
//! 1. from the aligned, unloaded robot (every `α_i = α₁`, the target insertions): its equilibrium
//!    is torsion-free and unique;
//! 2. each tube's relative rotation goes the short way, `α_i(t) = α₁ + t Δ_i` with
//!    `Δ_i = α_i − α₁` wrapped to `(−π, π]`, for the path parameter `t ∈ [0, 1]`;
//! 3. then the wrench: `w(t) = (t − 1) w` for `t ∈ [1, 2]`.
//!
//! The CTR's own landing starts, after the release of the holding load, the branch's end and the
//! straight robot, are the branch's end with one torsion pushed either way by growing amounts (a
//! torsional snap moves the torsions by a sizeable fraction of the tubes' curvature). The
//! solution reports the path parameter of the first jump ([`RobotSolution::snapped`](crate::robot::RobotSolution::snapped)). A loaded
//! cold solve whose path stopped then takes the phases in the other order — the wrench on the
//! aligned robot (`t ∈ [0, 1]`), then the rotations (`t ∈ [1, 2]`; `snapped` is then on this
//! path's parameter), where the first met a fold it could not land past (not the snap or step
//! limit): such a fold need not be on that path (1 of 10,000 random Table I configurations under
//! 0.2 N, seed 404, which this order solves). Where both stop, the error is
//! [`CtrError::PathFailed`]: for each order the path parameter, the phase, what failed and the
//! test the last step failed.
//!
//! A warm solve (along a trajectory) starts Newton from the last solution. Where that fails, or
//! comes back on an unstable equilibrium from a stable last one under conservative loads, the
//! move crossed a fold and the robot snapped on the way: the solve then follows the straight
//! path from the last `(q, w)` to the target by the same rules (`t ∈ [0, 1]`), landing past the
//! fold as above — with, as a last resort, the equilibrium the cold path reaches there — and
//! reports the fraction of the move where it snapped.

use super::{CtrError, CtrSolver};
use crate::Wrench;
use crate::ctr::{CtrModel, PathFailure};
use crate::jacobian::RobotModel;
use crate::robot::path::{Homotopy, PathEnd, PathFollower, PathHooks, Straight};
use std::f64::consts::PI;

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

/// A cold solve's path: the relative rotations the short way (`t ∈ [0, 1]`), then the wrench
/// (`t ∈ [1, 2]`); or, with `wrench_first`, the other way round.
struct Cold<'a> {
    target: &'a [f64],
    wrench: &'a Wrench,
    delta: Vec<f64>,
    n: usize,
    wrench_first: bool,
}

impl Homotopy for Cold<'_> {
    fn at(&self, t: f64, q: &mut [f64]) -> Wrench {
        let (r, load) = if self.wrench_first {
            ((t - 1.0).clamp(0.0, 1.0), t.min(1.0))
        } else {
            (t.min(1.0), (t - 1.0).clamp(0.0, 1.0))
        };
        q.copy_from_slice(self.target);
        for i in 1..self.n {
            q[i] = self.target[0] + r * self.delta[i];
        }
        self.wrench.scaled(load)
    }

    fn phase(&self, t: f64) -> &'static str {
        if (t < 1.0) != self.wrench_first {
            "rotations"
        } else {
            "wrench"
        }
    }

    fn phase_end(&self) -> f64 {
        1.0
    }
}

/// The CTR's pieces of a path: its landing starts (the torsions pushed either way) and, on a
/// warm path, the cold path's equilibrium as the last resort past a fold.
struct CtrHooks {
    warm: bool,
}

impl<'m> PathHooks<'m, CtrModel, CtrError> for CtrHooks {
    fn landing_starts(
        &mut self,
        follower: &mut PathFollower<'m, CtrModel>,
        _q: &[f64],
        _w: &Wrench,
        from: &[f64],
        starts: &mut Vec<Vec<f64>>,
    ) {
        let scale = follower.scale();
        for a in [0.1, 0.25, 0.5, 1.0] {
            for j in 2..from.len() {
                for sign in [1.0, -1.0] {
                    let mut x = from.to_vec();
                    x[j] += sign * a * scale[j];
                    starts.push(x);
                }
            }
        }
    }

    fn last_resort(
        &mut self,
        follower: &mut PathFollower<'m, CtrModel>,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<Vec<f64>>, CtrError> {
        if !self.warm {
            return Ok(None);
        }
        Ok(Some(cold_path(follower, q, w)?.x))
    }
}

/// The cold path to `(q, w)` on `follower` (module docs): its end (an equilibrium of `(q, w)`
/// up to 2π in the rotations) and where it first snapped.
fn cold_path(
    follower: &mut PathFollower<'_, CtrModel>,
    q: &[f64],
    w: &Wrench,
) -> Result<PathEnd, CtrError> {
    let n = follower.js.model().tubes();
    let rotates = (1..n).any(|i| wrap(q[i] - q[0]) != 0.0);
    let loads = w.force != nalgebra::Vector3::zeros() || w.moment != nalgebra::Vector3::zeros();
    match cold_path_in_order(follower, q, w, false, rotates, loads) {
        // The other order, where it is another path and this one met a fold it could not
        // land past (not the snap or step limit: a path that wild is not rescued by the
        // order, and a second one would double the cost of a failure).
        Err(CtrError::PathFailed(mut stop))
            if rotates && loads && matches!(stop.failure, PathFailure::NoLanding { .. }) =>
        {
            match cold_path_in_order(follower, q, w, true, rotates, loads) {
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
    follower: &mut PathFollower<'_, CtrModel>,
    q: &[f64],
    w: &Wrench,
    wrench_first: bool,
    rotates: bool,
    loads: bool,
) -> Result<PathEnd, CtrError> {
    let n = follower.js.model().tubes();
    let m = follower.js.model().unknown_dim();
    let path = Cold {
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
    // The aligned, unloaded robot.
    let t: f64 = if skip_first { 1.0 } else { 0.0 };
    let start = follower.start(&path, t, &vec![0.0; m])?;
    follower.follow(&path, &mut CtrHooks { warm: false }, start, t_end)
}

impl CtrSolver<'_> {
    /// The cold path to `(q, w)` (module docs); leaves the unknowns at the path's end (an
    /// equilibrium of `(q, w)` up to 2π in the rotations) and returns where it first snapped.
    pub(super) fn cold_path(&mut self, q: &[f64], w: &Wrench) -> Result<Option<f64>, CtrError> {
        let end = cold_path(&mut self.path, q, w)?;
        self.js.set_unknowns(&end.x)?;
        Ok(end.snapped)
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
        let path = Straight {
            from,
            to: (q, w),
            phase: "warm move",
        };
        let start = crate::robot::path::PathPoint {
            t: 0.0,
            x: from_x.to_vec(),
        };
        let end = self
            .path
            .follow(&path, &mut CtrHooks { warm: true }, start, 1.0)?;
        self.js.set_unknowns(&end.x)?;
        Ok(end.snapped)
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
