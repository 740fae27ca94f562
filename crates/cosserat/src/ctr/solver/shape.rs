//! The CTR solver's plain passes — the shape output and the quasi-Newton residuals — as the
//! shared shape pass ([`crate::robot::shape`]) with the CTR's [`SampleVisitor`]: it adds tube
//! 1's angle ψ₁ (`ψ₁′ = u₁z`, `ψ₁(0) = α₁ − β₁ u₁z(0)`) and builds a [`CtrSample`] at every
//! requested arc length. ψ₁ is left out of the adaptive error norm and samples come from the
//! integrator's dense output, so a shape pass takes the steps of the pass with the same
//! columns from the same unknowns: same tip, same residual, and a sample at the tip is the tip.

use crate::Wrench;
use crate::ctr::{CtrError, CtrModel, CtrSample};
use crate::jacobian::Point;
use crate::robot::shape::SampleVisitor;
use nalgebra::Vector3;

/// The plain passes of the CTR solver: the shared shape pass with the CTR's visitor.
pub(super) type ShapePass<'m> = crate::robot::shape::ShapePass<'m, CtrModel, TubeAngle>;

/// Integrates tube 1's angle ψ₁ and builds a [`CtrSample`].
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct TubeAngle;

impl SampleVisitor<CtrModel> for TubeAngle {
    type Sample = CtrSample;
    type Error = CtrError;

    fn extra_dim(&self, _model: &CtrModel) -> usize {
        1
    }

    fn base(&self, model: &CtrModel, unknowns: &[f64], q: &[f64], _w: &Wrench, extra: &mut [f64]) {
        // ψ₁(0) = α₁ − β₁ u₁z(0) (CONVENTIONS.md), u₁z(0) the third unknown.
        extra[0] = q[0] - q[model.tubes()] * unknowns[2];
    }

    fn rhs(&self, model: &CtrModel, at: &Point<'_>, _extra: &[f64], dx: &mut [f64]) {
        dx[0] = at.state[model.bending_index() + 2];
    }

    fn sample(
        &self,
        model: &CtrModel,
        s: f64,
        breaks: &[f64],
        at: &Point<'_>,
        extra: &[f64],
    ) -> CtrSample {
        let t = model.tubes();
        let y = at.state;
        let b = model.bending_index();
        let psi1 = extra[0];
        let robot = model.robot();
        let segment_start = breaks[at.segment];
        CtrSample {
            s,
            world_from_body: *at.world_from_body,
            curvature: Vector3::new(y[b], y[b + 1], y[b + 2]),
            angles: (0..t)
                .map(|j| match model.theta_index(j) {
                    Some(k) => psi1 + y[k],
                    None => psi1,
                })
                .collect(),
            torsions: (0..t).map(|j| y[model.torsion_index(j)]).collect(),
            present: (0..t)
                .map(|j| {
                    let end = at.actuators[t + j] + robot.tubes()[j].length();
                    end > segment_start + 1e-12
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ctr::CtrRobot;
    use crate::jacobian::Integrator;
    use crate::jacobian::propagation::{Columns, Propagator, Shot};
    use crate::robot::warm::PlainPass;

    /// The shape pass is the residual pass plus ψ₁: with the adaptive integrator (whose steps
    /// would shift if ψ₁ entered the error norm, as it did in the CTR's own segment loop, or if
    /// samples cut the steps) the tip and the residual agree with the propagator's pass
    /// *without* samples bit for bit, in any sample order, for the plain and the
    /// derivative-propagation columns, and a sample at the tip is the tip; the poses at the
    /// samples are the propagator's; angles start at ψ_i(0) = α_i − β_i u_iz(0).
    #[test]
    fn the_shape_pass_takes_the_plain_pass_steps_exactly() {
        let model = CtrModel::new(CtrRobot::table1());
        let q = [0.3, 1.0, -0.5, -0.25, -0.15, -0.05];
        let w = Wrench::new(Vector3::new(0.05, 0.0, -0.1), Vector3::zeros());
        let u = [2.0, -1.0, 0.7, -0.3, 0.4];
        for integrator in [
            Integrator::adaptive(1e-8, 1e-8),
            Integrator::adaptive(1e-4, 1e-4),
            Integrator::Rk45 { step: 1e-2 },
            Integrator::AdamsBashforth4 { step: 1e-2 },
        ] {
            for columns in [Columns::None, Columns::All] {
                let name = integrator.name();
                let mut pass = ShapePass::new(&model, integrator).unwrap();
                let mut prop = Propagator::new(&model, integrator).unwrap();
                let ell = q[3] + model.robot().tubes()[0].length();
                let samples = [ell, 0.5 * ell, 0.0, 0.123, 0.1];
                let mut plain = Shot::new();
                prop.shoot(&u, &q, &w, columns, &[], &mut plain).unwrap();
                let mut shot = Shot::new();
                prop.shoot(&u, &q, &w, columns, &samples, &mut shot)
                    .unwrap();
                assert_eq!(shot.tip, plain.tip, "{name} {columns:?}");
                let mut out = Vec::new();
                let tip = pass
                    .run(columns, &u, &q, &w, &samples, Some(&mut out))
                    .unwrap();
                assert_eq!(tip, plain.tip, "{name} {columns:?}");
                assert_eq!(out[0].world_from_body, plain.tip, "{name} {columns:?}");
                assert_eq!(out.len(), samples.len());
                for (k, sample) in out.iter().enumerate() {
                    assert_eq!(sample.s, samples[k]);
                    assert_eq!(sample.world_from_body, shot.sample_poses[k], "sample {k}");
                }
                if columns == Columns::All {
                    continue;
                }
                // Without samples (the quasi-Newton residual pass): the plain pass.
                let mut residual = [0.0; 5];
                assert_eq!(
                    pass.residual(&u, &q, &w, &mut residual).unwrap(),
                    Some(plain.tip)
                );
                assert_eq!(residual.as_slice(), plain.residual.as_slice());
                assert_eq!(
                    pass.run(columns, &u, &q, &w, &[], Some(&mut out)).unwrap(),
                    plain.tip
                );
                let mut out = Vec::new();
                pass.run(columns, &u, &q, &w, &samples, Some(&mut out))
                    .unwrap();
                let at_base = &out[2];
                assert_eq!(at_base.angles[0], q[0] - q[3] * u[2]);
                assert!((at_base.angles[1] - (q[1] - q[4] * u[3])).abs() < 1e-12);
                assert!(at_base.present.iter().all(|&p| p));
                // Only tube 1 reaches its tip.
                assert_eq!(out[0].present, vec![true, false, false]);
            }
        }
    }
}
