//! The plain IVP pass of the TDCR solver: tip pose, distal residual, samples along s and the
//! tendon lengths.

use super::TdcrSample;
use crate::integrate::{IntegratorWorkspace, LieSystem};
use crate::jacobian::{Integrator, Point, RobotModel};
use crate::tdcr::{TdcrError, TdcrModel};
use crate::{SolveError, Termination, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// The plain pass of the shape output: `x = (p, y, ℓ_1 … ℓ_m)`, `ℓ_i′ = ‖ṗ_i‖` where tendon i is
/// present.
#[derive(Clone, Debug)]
pub(super) struct ShapePass {
    ws: IntegratorWorkspace,
    x: Vec<f64>,
    breaks: Vec<f64>,
    order: Vec<usize>,
    y_minus: [f64; 6],
    /// The distal residual b of the last pass.
    pub(super) residual: [f64; 6],
}

struct ShapeRhs<'a> {
    model: &'a TdcrModel,
    segment: usize,
    q: &'a [f64],
    w: &'a Wrench,
}

fn pose_of(r: &Matrix3<f64>, p: &[f64]) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        Rotation3::from_matrix_unchecked(*r),
    )
}

impl LieSystem for ShapeRhs<'_> {
    fn rhs(
        &mut self,
        s: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    ) {
        let pose = pose_of(rotation, &x[..3]);
        let y = &x[3..9];
        let (v, _) = self.model.strain_and_force(y);
        let u = Vector3::new(y[3], y[4], y[5]);
        *omega = u;
        let dp = rotation * v;
        dx[..3].copy_from_slice(dp.as_slice());
        let at = Point {
            segment: self.segment,
            s,
            state: y,
            world_from_body: &pose,
            actuators: self.q,
            wrench: self.w,
        };
        self.model.derivative(&at, &mut dx[3..9]);
        dx[9..].fill(0.0);
        for &(i, p) in self.model.active(self.segment) {
            let (_, _, rho) = self.model.tendon_point(i, p, s, &v, &u);
            dx[9 + i] = rho;
        }
    }
}

impl ShapePass {
    pub(super) fn new(tendons: usize) -> Self {
        Self {
            ws: IntegratorWorkspace::new(9 + tendons),
            x: vec![0.0; 9 + tendons],
            breaks: Vec::new(),
            order: Vec::new(),
            y_minus: [0.0; 6],
            residual: [0.0; 6],
        }
    }

    /// The tendon lengths of the last pass.
    pub(super) fn lengths(&self) -> &[f64] {
        &self.x[9..]
    }

    fn sample(&self, model: &TdcrModel, s: f64, r: &Matrix3<f64>, seg: usize) -> TdcrSample {
        let g = pose_of(r, &self.x[..3]);
        let y = &self.x[3..9];
        let (v, n) = model.strain_and_force(y);
        let robot = model.robot();
        let _ = seg;
        TdcrSample {
            s,
            world_from_body: g,
            strain: v,
            curvature: Vector3::new(y[3], y[4], y[5]),
            force_in_body: n,
            tendon_points: (0..robot.tendon_count())
                .map(|i| {
                    robot
                        .tendon_offset(i, s)
                        .map(|o| g.translation.vector + r * o.r)
                })
                .collect(),
        }
    }

    /// One plain pass from `unknowns`; records samples at `samples` when `out` is given.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
        &mut self,
        model: &TdcrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        mut out: Option<&mut Vec<TdcrSample>>,
    ) -> Result<IsometryMatrix3<f64>, TdcrError> {
        model.breakpoints(q, &mut self.breaks)?;
        let ell = *self.breaks.last().unwrap_or(&0.0);
        let slack = 1e-12 * ell.max(1.0);
        self.order.clear();
        self.order.extend(0..samples.len());
        self.order
            .sort_by(|&a, &b| samples[a].total_cmp(&samples[b]));
        self.ws.reset_adaptive_step();
        let mut recorded: Vec<Option<TdcrSample>> = Vec::new();
        if out.is_some() {
            recorded.resize(samples.len(), None);
        }
        let g0 = model.base_pose(unknowns, q, w);
        let mut rotation = *g0.rotation.matrix();
        self.x.fill(0.0);
        self.x[..3].copy_from_slice(g0.translation.vector.as_slice());
        model.base_state(unknowns, q, w, &mut self.x[3..9]);
        let segments = self.breaks.len() - 1;
        let mut next = 0;
        for seg in 0..segments {
            let (s0, s1) = (self.breaks[seg], self.breaks[seg + 1]);
            if seg > 0 {
                let pose = pose_of(&rotation, &self.x[..3]);
                self.y_minus.copy_from_slice(&self.x[3..9]);
                let at = Point {
                    segment: seg - 1,
                    s: s0,
                    state: &self.y_minus,
                    world_from_body: &pose,
                    actuators: q,
                    wrench: w,
                };
                model.transition(seg, &at, &mut self.x[3..9]);
            }
            let mut s = s0;
            loop {
                while next < samples.len() && samples[self.order[next]] <= s + slack {
                    let idx = self.order[next];
                    if out.is_some() {
                        recorded[idx] = Some(self.sample(model, samples[idx], &rotation, seg));
                    }
                    next += 1;
                }
                let target = if next < samples.len() && samples[self.order[next]] < s1 - slack {
                    samples[self.order[next]]
                } else {
                    s1
                };
                if target <= s {
                    break;
                }
                let mut rhs = ShapeRhs {
                    model,
                    segment: seg,
                    q,
                    w,
                };
                self.ws
                    .advance(integrator, &mut rhs, s, target, &mut rotation, &mut self.x)
                    .map_err(|_| {
                        TdcrError::Solve(SolveError::DidNotConverge {
                            reason: Termination::NonFinite,
                            iterations: 0,
                            residual_norm: f64::NAN,
                            last_iterate: unknowns.to_vec(),
                            continuation_tried: false,
                        })
                    })?;
                s = target;
                if s >= s1 {
                    break;
                }
            }
        }
        while next < samples.len() {
            let idx = self.order[next];
            if out.is_some() {
                recorded[idx] = Some(self.sample(model, samples[idx], &rotation, segments - 1));
            }
            next += 1;
        }
        if let Some(o) = out.as_mut() {
            o.clear();
            o.extend(recorded.into_iter().flatten());
        }
        let tip = pose_of(&rotation, &self.x[..3]);
        self.y_minus.copy_from_slice(&self.x[3..9]);
        let at = Point {
            segment: segments - 1,
            s: ell,
            state: &self.y_minus,
            world_from_body: &tip,
            actuators: q,
            wrench: w,
        };
        model.residual(&at, &mut self.residual);
        Ok(tip)
    }
}
