//! The TDCR solver's plain passes — the shape output, the tendon lengths and the residual
//! checks of predictions — as the shared shape pass ([`crate::robot::shape`]) with the TDCR's
//! [`SampleVisitor`]: it integrates the tendon lengths `ℓ_i′ = ‖ṗ_i‖` (where tendon i is
//! present) and builds a [`TdcrSample`] at every requested arc length. The lengths are left out
//! of the adaptive error norm and samples come from the integrator's dense output, so a shape
//! pass takes the steps of the pass with the same columns from the same unknowns: its tip, last
//! disk and tip sample are that pass's tip, bit for bit.

use super::TdcrSample;
use crate::Wrench;
use crate::jacobian::Point;
use crate::robot::shape::SampleVisitor;
use crate::tdcr::{TdcrError, TdcrModel};
use nalgebra::Vector3;

/// The plain passes of the TDCR solver: the shared shape pass with the TDCR's visitor (its
/// extra states at the end are the tendon lengths).
pub(crate) type ShapePass<'m> = crate::robot::shape::ShapePass<'m, TdcrModel, TendonLengths>;

/// Integrates the tendon lengths and builds a [`TdcrSample`].
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct TendonLengths;

impl SampleVisitor<TdcrModel> for TendonLengths {
    type Sample = TdcrSample;
    type Error = TdcrError;

    fn extra_dim(&self, model: &TdcrModel) -> usize {
        model.robot().tendon_count()
    }

    fn base(&self, _: &TdcrModel, _: &[f64], _: &[f64], _: &Wrench, extra: &mut [f64]) {
        extra.fill(0.0);
    }

    fn rhs(&self, model: &TdcrModel, at: &Point<'_>, _extra: &[f64], dx: &mut [f64]) {
        let y = at.state;
        let (v, _) = model.strain_and_force(y);
        let u = Vector3::new(y[3], y[4], y[5]);
        dx.fill(0.0);
        for &(i, p) in model.active(at.segment) {
            let (_, _, rho) = model.tendon_point(i, p, at.s, &v, &u);
            dx[i] = rho;
        }
    }

    fn sample(
        &self,
        model: &TdcrModel,
        s: f64,
        _breaks: &[f64],
        at: &Point<'_>,
        _extra: &[f64],
    ) -> TdcrSample {
        let g = *at.world_from_body;
        let y = at.state;
        let (v, n) = model.strain_and_force(y);
        let robot = model.robot();
        let r = g.rotation.matrix();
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jacobian::Integrator;
    use crate::jacobian::propagation::{Columns, Propagator, Shot};
    use crate::tdcr::{RodKind, TendonRobot};

    /// The shape pass is the propagator's pass plus the tendon lengths: with the adaptive
    /// integrator (whose steps would shift if the lengths entered the error norm, as they did in
    /// the TDCR's own segment loop, or if samples cut the steps) the tip and the residual equal
    /// the propagator's pass without samples bit for bit, for the plain pass and the
    /// derivative-propagation one, and the tip sample is the tip.
    #[test]
    fn the_shape_pass_takes_the_solve_pass_steps_exactly() {
        for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
            let model = TdcrModel::new(TendonRobot::benchmark(), kind);
            let q = [0.0, 1.5, 0.0, 2.0, 0.0, 0.5];
            let w = Wrench::new(Vector3::new(0.1, 0.0, -0.2), Vector3::new(0.0, 0.01, 0.0));
            let u = [0.05, -0.1, 0.3, 1.0, -2.0, 0.1];
            let ell = model.robot().length();
            let samples = [ell, 0.5 * ell, 0.0, 0.123, 0.2];
            for integrator in [
                Integrator::adaptive(1e-4, 1e-4),
                Integrator::Rk45 { step: 1.5e-2 },
                Integrator::AdamsBashforth4 { step: 1e-2 },
            ] {
                for columns in [Columns::None, Columns::All] {
                    let mut pass = ShapePass::new(&model, integrator).unwrap();
                    let mut prop = Propagator::new(&model, integrator).unwrap();
                    let mut shot = Shot::new();
                    prop.shoot(&u, &q, &w, columns, &[], &mut shot).unwrap();
                    let mut out = Vec::new();
                    let tip = pass
                        .run(columns, &u, &q, &w, &samples, Some(&mut out))
                        .unwrap();
                    let name = integrator.name();
                    assert_eq!(tip, shot.tip, "{name} {columns:?}");
                    assert_eq!(pass.last_residual(), shot.residual.as_slice());
                    assert_eq!(out.len(), samples.len());
                    assert_eq!(out[0].world_from_body, shot.tip, "{name} {columns:?}");
                    for (k, sample) in out.iter().enumerate() {
                        assert_eq!(sample.s, samples[k]);
                    }
                    // Tendons 1–3 end at 0.2 m: no point past it.
                    assert!(out[0].tendon_points[0].is_none());
                    assert!(out[4].tendon_points[0].is_some());
                    // The lengths do not depend on the samples either.
                    let lengths = pass.extra_at_end().to_vec();
                    pass.run(columns, &u, &q, &w, &[], None).unwrap();
                    assert_eq!(pass.extra_at_end(), lengths.as_slice());
                }
            }
            // The lengths are those of the tendons' paths: the polygons through their points
            // at N samples of a tight pass fall short by O(N⁻²).
            let tight = Integrator::adaptive(1e-12, 1e-12);
            let mut pass = ShapePass::new(&model, tight).unwrap();
            let mut gaps = Vec::new();
            for n in [200, 400] {
                let fine: Vec<f64> = (0..=n).map(|k| ell * k as f64 / n as f64).collect();
                let mut out = Vec::new();
                pass.run(Columns::None, &u, &q, &w, &fine, Some(&mut out))
                    .unwrap();
                let gap: Vec<f64> = (0..6)
                    .map(|i| {
                        let polygon: f64 = out
                            .windows(2)
                            .filter_map(|p| {
                                Some((p[1].tendon_points[i]? - p[0].tendon_points[i]?).norm())
                            })
                            .sum();
                        pass.extra_at_end()[i] - polygon
                    })
                    .collect();
                gaps.push(gap);
            }
            for i in 0..6 {
                let (g1, g2) = (gaps[0][i], gaps[1][i]);
                assert!(
                    g1 > 0.0 && g1 < 1e-4 * pass.extra_at_end()[i],
                    "tendon {i}: {g1:e}"
                );
                assert!(
                    (g1 / g2 - 4.0).abs() < 0.3,
                    "tendon {i}: gaps {g1:e} {g2:e}"
                );
            }
        }
    }
}
