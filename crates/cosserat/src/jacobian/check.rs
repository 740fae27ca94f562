//! Every partial derivative a [`RobotModel`] supplies, against central differences.

use super::fd::twist_difference;
use super::model::{BasePartials, Partials, Point, RobotModel};
use crate::{ModelError, Wrench};
use cosserat_lie::{Twist, se3};
use nalgebra::{DMatrix, IsometryMatrix3, Vector3};

/// Largest error of each group of partials, relative to the largest entry of the group
/// (`max |A − A_fd| / max |A|`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartialsCheck {
    /// `∂ξ/∂y`.
    pub body_twist: f64,
    /// `∂f/∂y`, `∂f/∂g`, `∂f/∂q`, `∂f/∂w`.
    pub derivative: f64,
    /// `∂H/∂(y_u, q, w)` and `∂h/∂(y_u, q, w)`.
    pub base: f64,
    /// `∂b/∂y`, `∂b/∂g`, `∂b/∂q`, `∂b/∂w`.
    pub residual: f64,
    /// `∂f_t/∂(y, g, q, w)` of every interior breakpoint (0 without transitions).
    pub transition: f64,
}

impl PartialsCheck {
    /// The largest of the five.
    pub fn max(&self) -> f64 {
        [
            self.body_twist,
            self.derivative,
            self.base,
            self.residual,
            self.transition,
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }
}

fn rel_error(analytic: &DMatrix<f64>, fd: &DMatrix<f64>) -> f64 {
    group_error(&[(analytic, fd)])
}

/// `max |A − A_fd|` over a group of blocks, relative to the largest entry of the group, so a
/// block that is exactly zero is judged against the scale of its siblings.
fn group_error(blocks: &[(&DMatrix<f64>, &DMatrix<f64>)]) -> f64 {
    let scale = blocks
        .iter()
        .fold(0.0f64, |m, (a, f)| m.max(a.amax()).max(f.amax()));
    if scale == 0.0 {
        return 0.0;
    }
    blocks
        .iter()
        .fold(0.0f64, |m, (a, f)| m.max((*a - *f).amax()))
        / scale
}

/// Central differences of a vector function of `(y, g, q, w)` at `at` with `rows` outputs,
/// compared with `analytic`; returns the worst relative error over the four blocks.
fn check_function<M: RobotModel + ?Sized>(
    model: &M,
    at: &Point<'_>,
    rows: usize,
    step: f64,
    analytic: &Partials,
    eval: &dyn Fn(&Point<'_>, &mut [f64]),
) -> f64 {
    let n = at.state.len();
    let nq = at.actuators.len();
    let mut fd = Partials::zeros(rows, n, nq);
    let (mut plus, mut minus) = (vec![0.0; rows], vec![0.0; rows]);
    let mut y = at.state.to_vec();
    for c in 0..n {
        let h = step * at.state[c].abs().max(1.0);
        y[c] = at.state[c] + h;
        eval(&Point { state: &y, ..*at }, &mut plus);
        y[c] = at.state[c] - h;
        eval(&Point { state: &y, ..*at }, &mut minus);
        y[c] = at.state[c];
        for r in 0..rows {
            fd.wrt_state[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    let scale_p = 1.0 + at.world_from_body.translation.vector.norm();
    for c in 0..6 {
        let h = if c < 3 { step * scale_p } else { step };
        let mut dir = [0.0; 6];
        dir[c] = 1.0;
        let tw = |e: f64| {
            Twist::new(
                Vector3::new(dir[3], dir[4], dir[5]) * e,
                Vector3::new(dir[0], dir[1], dir[2]) * e,
            )
        };
        let gp = se3::exp(&tw(h)) * at.world_from_body;
        let gm = se3::exp(&tw(-h)) * at.world_from_body;
        eval(
            &Point {
                world_from_body: &gp,
                ..*at
            },
            &mut plus,
        );
        eval(
            &Point {
                world_from_body: &gm,
                ..*at
            },
            &mut minus,
        );
        for r in 0..rows {
            fd.wrt_pose[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    let mut qs = vec![1.0; nq];
    model.actuator_scales(&mut qs);
    let mut q = at.actuators.to_vec();
    for c in 0..nq {
        let h = step * qs[c];
        q[c] = at.actuators[c] + h;
        eval(
            &Point {
                actuators: &q,
                ..*at
            },
            &mut plus,
        );
        q[c] = at.actuators[c] - h;
        eval(
            &Point {
                actuators: &q,
                ..*at
            },
            &mut minus,
        );
        q[c] = at.actuators[c];
        for r in 0..rows {
            fd.wrt_actuators[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    let ws = model.wrench_scales();
    let w0 = at.wrench.to_force_first();
    for c in 0..6 {
        let h = step * ws[c];
        let mut wv = w0;
        wv[c] += h;
        let wp = Wrench::from_force_first(&wv);
        wv[c] -= 2.0 * h;
        let wm = Wrench::from_force_first(&wv);
        eval(&Point { wrench: &wp, ..*at }, &mut plus);
        eval(&Point { wrench: &wm, ..*at }, &mut minus);
        for r in 0..rows {
            fd.wrt_wrench[(r, c)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    group_error(&[
        (&analytic.wrt_state, &fd.wrt_state),
        (&analytic.wrt_pose, &fd.wrt_pose),
        (&analytic.wrt_actuators, &fd.wrt_actuators),
        (&analytic.wrt_wrench, &fd.wrt_wrench),
    ])
}

/// Checks every partial of `model` at the point `at` (its state, pose, actuators and wrench;
/// `at.segment` is the segment of `f`, the residual is checked at the same point in the last
/// segment, each transition at the same point with segment `k − 1`) and of the base maps at
/// `unknowns`, with central differences of relative step `step` (about 1e-6 suits `f64`). A
/// wrench component the model excludes from the IVP ([`RobotModel::wrench_enters_ivp`]) counts
/// as zero in `∂f/∂w`, `∂f_t/∂w`, `∂H/∂w` and `∂h/∂w`, so a dependence it has there shows as an
/// error.
///
/// Errors if a slice's length differs from the model's sizes or `step` is not in (0, 1).
pub fn check_model_partials<M: RobotModel + ?Sized>(
    model: &M,
    at: &Point<'_>,
    unknowns: &[f64],
    step: f64,
) -> Result<PartialsCheck, ModelError> {
    let (n, m, nq) = (model.state_dim(), model.unknown_dim(), model.actuator_dim());
    for (name, len, want) in [
        ("state length", at.state.len(), n),
        ("unknowns length", unknowns.len(), m),
        ("actuators length", at.actuators.len(), nq),
    ] {
        if len != want {
            return Err(ModelError::InvalidParameter {
                name,
                value: len as f64,
                requirement: "equal to the model's dimension",
            });
        }
    }
    if !(step.is_finite() && step > 0.0 && step < 1.0) {
        return Err(ModelError::InvalidOption {
            name: "step",
            value: step,
            requirement: "finite and in (0, 1)",
        });
    }

    // ξ(y)
    let mut xi_y = DMatrix::zeros(6, n);
    model.body_twist_jacobian(at.segment, at.state, &mut xi_y);
    let mut xi_fd = DMatrix::zeros(6, n);
    let mut y = at.state.to_vec();
    for c in 0..n {
        let h = step * at.state[c].abs().max(1.0);
        y[c] = at.state[c] + h;
        let p = model.body_twist(at.segment, &y).to_linear_first();
        y[c] = at.state[c] - h;
        let q = model.body_twist(at.segment, &y).to_linear_first();
        y[c] = at.state[c];
        xi_fd.column_mut(c).copy_from(&((p - q) / (2.0 * h)));
    }
    let body_twist = rel_error(&xi_y, &xi_fd);

    // A wrench component excluded from the IVP must not enter f, the transitions or H, h.
    let enters = model.wrench_enters_ivp();
    let exclude = |m: &mut DMatrix<f64>| {
        for (c, &e) in enters.iter().enumerate() {
            if !e {
                m.column_mut(c).fill(0.0);
            }
        }
    };

    // f
    let mut fp = Partials::zeros(n, n, nq);
    model.derivative_partials(at, &mut fp);
    exclude(&mut fp.wrt_wrench);
    let derivative = check_function(model, at, n, step, &fp, &|p, out| model.derivative(p, out));

    // b, in the last segment
    let mut breaks = Vec::new();
    let segments = match model.breakpoints(at.actuators, &mut breaks) {
        Ok(()) => breaks.len().saturating_sub(1),
        Err(_) => 1,
    };
    let at_tip = Point {
        segment: segments.saturating_sub(1),
        ..*at
    };
    let mut bp = Partials::zeros(m, n, nq);
    model.residual_partials(&at_tip, &mut bp);
    let residual = check_function(model, &at_tip, m, step, &bp, &|p, out| {
        model.residual(p, out)
    });

    // transitions
    let mut transition = 0.0f64;
    for k in 1..segments {
        let at_k = Point {
            segment: k - 1,
            ..*at
        };
        let mut tp = Partials::zeros(n, n, nq);
        model.transition_partials(k, &at_k, &mut tp);
        exclude(&mut tp.wrt_wrench);
        let e = check_function(model, &at_k, n, step, &tp, &|p, out| {
            model.transition(k, p, out)
        });
        transition = transition.max(e);
    }

    // H and h
    let mut base = BasePartials::zeros(n, m, nq);
    model.base_partials(unknowns, at.actuators, at.wrench, &mut base);
    exclude(&mut base.pose_wrt_wrench);
    exclude(&mut base.state_wrt_wrench);
    let mut fd = BasePartials::zeros(n, m, nq);
    let mut us = vec![1.0; m];
    model.unknown_scales(&mut us);
    let mut qs = vec![1.0; nq];
    model.actuator_scales(&mut qs);
    let ws = model.wrench_scales();
    let g0 = model.base_pose(unknowns, at.actuators, at.wrench);
    let (mut hp, mut hm) = (vec![0.0; n], vec![0.0; n]);
    let mut column =
        |u: &[f64], q: &[f64], w: &Wrench, u2: &[f64], q2: &[f64], w2: &Wrench, h: f64| {
            let gp: IsometryMatrix3<f64> = model.base_pose(u, q, w);
            let gm = model.base_pose(u2, q2, w2);
            model.base_state(u, q, w, &mut hp);
            model.base_state(u2, q2, w2, &mut hm);
            let pose = twist_difference(&gp, &gm, &g0, 2.0 * h);
            let state: Vec<f64> = hp
                .iter()
                .zip(&hm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect();
            (pose, state)
        };
    let mut u = unknowns.to_vec();
    for c in 0..m {
        let h = step * us[c];
        let mut u2 = u.clone();
        u[c] += h;
        u2[c] -= h;
        let (pc, sc) = column(&u, at.actuators, at.wrench, &u2, at.actuators, at.wrench, h);
        u[c] = unknowns[c];
        fd.pose_wrt_unknowns.column_mut(c).copy_from(&pc);
        fd.state_wrt_unknowns.column_mut(c).copy_from_slice(&sc);
    }
    let mut q = at.actuators.to_vec();
    for c in 0..nq {
        let h = step * qs[c];
        let mut q2 = q.clone();
        q[c] += h;
        q2[c] -= h;
        let (pc, sc) = column(unknowns, &q, at.wrench, unknowns, &q2, at.wrench, h);
        q[c] = at.actuators[c];
        fd.pose_wrt_actuators.column_mut(c).copy_from(&pc);
        fd.state_wrt_actuators.column_mut(c).copy_from_slice(&sc);
    }
    for c in 0..6 {
        let h = step * ws[c];
        let mut wv = at.wrench.to_force_first();
        wv[c] += h;
        let wp = Wrench::from_force_first(&wv);
        wv[c] -= 2.0 * h;
        let wm = Wrench::from_force_first(&wv);
        let (pc, sc) = column(unknowns, at.actuators, &wp, unknowns, at.actuators, &wm, h);
        fd.pose_wrt_wrench.column_mut(c).copy_from(&pc);
        fd.state_wrt_wrench.column_mut(c).copy_from_slice(&sc);
    }
    let base_err = group_error(&[
        (&base.pose_wrt_unknowns, &fd.pose_wrt_unknowns),
        (&base.pose_wrt_actuators, &fd.pose_wrt_actuators),
        (&base.pose_wrt_wrench, &fd.pose_wrt_wrench),
        (&base.state_wrt_unknowns, &fd.state_wrt_unknowns),
        (&base.state_wrt_actuators, &fd.state_wrt_actuators),
        (&base.state_wrt_wrench, &fd.state_wrt_wrench),
    ]);

    Ok(PartialsCheck {
        body_twist,
        derivative,
        base: base_err,
        residual,
        transition,
    })
}
