//! The plain IVP pass of the CTR solver's shape output and quasi-Newton residuals.

use crate::ctr::{CtrError, CtrModel, CtrSample};
use crate::integrate::{IntegratorWorkspace, LieSystem};
use crate::jacobian::{Integrator, Point, RobotModel};
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// The plain IVP pass of the shape output: `x = (p, y, ψ₁)`, `ψ₁′ = u₁z`.
#[derive(Clone, Debug)]
pub(super) struct ShapePass {
    pub(super) ws: IntegratorWorkspace,
    pub(super) x: Vec<f64>,
    pub(super) breaks: Vec<f64>,
    pub(super) order: Vec<usize>,
    pub(super) y_minus: Vec<f64>,
}

pub(super) struct ShapeRhs<'a> {
    pub(super) model: &'a CtrModel,
    pub(super) segment: usize,
    pub(super) q: &'a [f64],
    pub(super) w: &'a Wrench,
    pub(super) n: usize,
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
        let n = self.n;
        let pose = pose_of(rotation, &x[..3]);
        let y = &x[3..3 + n];
        let b = self.model.bending_index();
        *omega = Vector3::new(y[b], y[b + 1], y[b + 2]);
        let dp = rotation.column(2);
        dx[..3].copy_from_slice(dp.as_slice());
        let at = Point {
            segment: self.segment,
            s,
            state: y,
            world_from_body: &pose,
            actuators: self.q,
            wrench: self.w,
        };
        self.model.derivative(&at, &mut dx[3..3 + n]);
        dx[3 + n] = y[b + 2];
    }
}

pub(super) fn pose_of(r: &Matrix3<f64>, p: &[f64]) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        Rotation3::from_matrix_unchecked(*r),
    )
}

impl ShapePass {
    pub(super) fn new(model: &CtrModel) -> Self {
        let n = model.state_dim();
        Self {
            ws: IntegratorWorkspace::new(4 + n),
            x: vec![0.0; 4 + n],
            breaks: Vec::new(),
            order: Vec::new(),
            y_minus: vec![0.0; n],
        }
    }

    pub(super) fn sample(
        &self,
        model: &CtrModel,
        s: f64,
        r: &Matrix3<f64>,
        q: &[f64],
        seg: usize,
    ) -> CtrSample {
        let t = model.tubes();
        let n = model.state_dim();
        let y = &self.x[3..3 + n];
        let b = model.bending_index();
        let psi1 = self.x[3 + n];
        let robot = model.robot();
        CtrSample {
            s,
            world_from_body: pose_of(r, &self.x[..3]),
            curvature: Vector3::new(y[b], y[b + 1], y[b + 2]),
            angles: (0..t)
                .map(|j| if j == 0 { psi1 } else { psi1 + y[j - 1] })
                .collect(),
            torsions: (0..t).map(|j| y[model.torsion_index(j)]).collect(),
            present: (0..t)
                .map(|j| {
                    let end = q[t + j] + robot.tubes()[j].length();
                    end > self.breaks[seg] + 1e-12
                })
                .collect(),
        }
    }

    /// A plain pass without samples: the distal residual into `residual`, the tip pose back.
    pub(super) fn shoot(
        &mut self,
        model: &CtrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        residual: &mut [f64],
    ) -> Result<IsometryMatrix3<f64>, CtrError> {
        let mut none = Vec::new();
        let tip = self.run(model, integrator, unknowns, q, w, &[], &mut none)?;
        let n = model.state_dim();
        let at = Point {
            segment: self.breaks.len() - 2,
            s: *self.breaks.last().unwrap_or(&0.0),
            state: &self.x[3..3 + n],
            world_from_body: &tip,
            actuators: q,
            wrench: w,
        };
        model.residual(&at, residual);
        Ok(tip)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
        &mut self,
        model: &CtrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        out: &mut Vec<CtrSample>,
    ) -> Result<IsometryMatrix3<f64>, CtrError> {
        let n = model.state_dim();
        model.breakpoints(q, &mut self.breaks)?;
        let ell = *self.breaks.last().unwrap_or(&0.0);
        let slack = 1e-12 * ell.max(1.0);
        for &s in samples {
            if !(s.is_finite() && s >= -slack && s <= ell + slack) {
                return Err(ModelError::ArcLengthOutOfRange { s, length: ell }.into());
            }
        }
        self.order.clear();
        self.order.extend(0..samples.len());
        self.order
            .sort_by(|&a, &b| samples[a].total_cmp(&samples[b]));
        out.clear();
        // The pass depends on its inputs only (as the propagator's).
        self.ws.reset_adaptive_step();
        let mut recorded: Vec<Option<CtrSample>> = vec![None; samples.len()];
        let g0 = model.base_pose(unknowns, q, w);
        let mut rotation = *g0.rotation.matrix();
        self.x.fill(0.0);
        model.base_state(unknowns, q, w, &mut self.x[3..3 + n]);
        let t = model.tubes();
        self.x[3 + n] = q[0] - q[t] * unknowns[2];
        let segments = self.breaks.len() - 1;
        let mut next = 0;
        for seg in 0..segments {
            let (s0, s1) = (self.breaks[seg], self.breaks[seg + 1]);
            if seg > 0 {
                let pose = pose_of(&rotation, &self.x[..3]);
                self.y_minus.copy_from_slice(&self.x[3..3 + n]);
                let at = Point {
                    segment: seg - 1,
                    s: s0,
                    state: &self.y_minus,
                    world_from_body: &pose,
                    actuators: q,
                    wrench: w,
                };
                model.transition(seg, &at, &mut self.x[3..3 + n]);
            }
            let mut s = s0;
            loop {
                while next < samples.len() && samples[self.order[next]] <= s + slack {
                    let idx = self.order[next];
                    recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, seg));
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
                    n,
                };
                self.ws
                    .advance(integrator, &mut rhs, s, target, &mut rotation, &mut self.x)
                    .map_err(|e| CtrError::Solve(SolveError::integration(e, unknowns)))?;
                s = target;
                if s >= s1 {
                    break;
                }
            }
        }
        while next < samples.len() {
            let idx = self.order[next];
            recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, segments - 1));
            next += 1;
        }
        out.extend(recorded.into_iter().flatten());
        Ok(pose_of(&rotation, &self.x[..3]))
    }
}
