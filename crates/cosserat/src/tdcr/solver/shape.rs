//! The TDCR solver's plain passes — the shape output, the tendon lengths and the residual
//! checks of predictions — as a mode of the one propagator ([`crate::jacobian::propagation`]):
//! the same segment loop, transitions, guards, adaptive-step handling and error norm as the
//! solve's own passes, with a [`PassVisitor`] that integrates the tendon lengths
//! `ℓ_i′ = ‖ṗ_i‖` (where tendon i is present) and records a [`TdcrSample`] at every requested
//! arc length. The lengths are left out of the adaptive error norm and samples come from the
//! integrator's dense output, so a shape pass takes the steps of the pass with the same columns
//! from the same unknowns: its tip, last disk and tip sample are that pass's tip, bit for bit.

use super::TdcrSample;
use crate::jacobian::propagation::{Columns, PassVisitor, Propagator, Shot, ShotFailure};
use crate::jacobian::{Integrator, Point};
use crate::tdcr::{TdcrError, TdcrModel};
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};

/// The plain passes of the TDCR solver, over one propagator and its buffers.
#[derive(Clone, Debug)]
pub(super) struct ShapePass<'m> {
    prop: Propagator<'m, TdcrModel>,
    shot: Shot,
    /// The tendon lengths at the end of the last pass.
    lengths: Vec<f64>,
    /// The samples of the last shape pass, in request order (reused).
    recorded: Vec<Option<TdcrSample>>,
    /// The distal residual b of the last pass.
    pub(super) residual: [f64; 6],
}

/// Integrates the tendon lengths and records the samples of a shape pass.
struct Recorder<'a> {
    model: &'a TdcrModel,
    /// Where the samples go, when they are wanted.
    out: Option<&'a mut [Option<TdcrSample>]>,
    lengths: &'a mut [f64],
}

impl PassVisitor<TdcrModel> for Recorder<'_> {
    fn extra_dim(&self) -> usize {
        self.lengths.len()
    }

    fn base(&mut self, _unknowns: &[f64], _q: &[f64], _w: &Wrench, extra: &mut [f64]) {
        extra.fill(0.0);
    }

    fn rhs(&mut self, at: &Point<'_>, _extra: &[f64], dx: &mut [f64]) {
        let y = at.state;
        let (v, _) = self.model.strain_and_force(y);
        let u = Vector3::new(y[3], y[4], y[5]);
        dx.fill(0.0);
        for &(i, p) in self.model.active(at.segment) {
            let (_, _, rho) = self.model.tendon_point(i, p, at.s, &v, &u);
            dx[i] = rho;
        }
    }

    fn sample(&mut self, index: usize, s: f64, _breaks: &[f64], at: &Point<'_>, _extra: &[f64]) {
        let Some(out) = self.out.as_deref_mut() else {
            return;
        };
        let g = *at.world_from_body;
        let y = at.state;
        let (v, n) = self.model.strain_and_force(y);
        let robot = self.model.robot();
        let r = g.rotation.matrix();
        out[index] = Some(TdcrSample {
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
        });
    }

    fn end(&mut self, _at: &Point<'_>, extra: &[f64]) {
        self.lengths.copy_from_slice(extra);
    }
}

fn pass_error(e: ShotFailure, unknowns: &[f64]) -> TdcrError {
    match e {
        ShotFailure::Model(e) => TdcrError::Model(e),
        ShotFailure::Integration(e) => TdcrError::Solve(SolveError::integration(e, unknowns)),
    }
}

impl<'m> ShapePass<'m> {
    pub(super) fn new(model: &'m TdcrModel, integrator: Integrator) -> Result<Self, ModelError> {
        Ok(Self {
            prop: Propagator::new(model, integrator)?,
            shot: Shot::new(),
            lengths: vec![0.0; model.robot().tendon_count()],
            recorded: Vec::new(),
            residual: [0.0; 6],
        })
    }

    /// The tendon lengths of the last pass.
    pub(super) fn lengths(&self) -> &[f64] {
        &self.lengths
    }

    /// One plain pass from `unknowns` with `integrator` (the solver's, or its coarse one on a
    /// cold path); records samples at `samples` (any order) into `out` (in request order) when
    /// it is given. The tip pose back, the residual in [`Self::residual`], the tendon lengths
    /// in [`Self::lengths`].
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
        &mut self,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        out: Option<&mut Vec<TdcrSample>>,
    ) -> Result<IsometryMatrix3<f64>, TdcrError> {
        self.run_with(Columns::None, integrator, unknowns, q, w, samples, out)
    }

    /// [`Self::run`] as a pass with the sensitivity `columns`: the steps (and so the tip) of
    /// the solve's pass with those columns, for the shape of a solution whose tip came from a
    /// derivative-propagation pass.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run_with(
        &mut self,
        columns: Columns,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        mut out: Option<&mut Vec<TdcrSample>>,
    ) -> Result<IsometryMatrix3<f64>, TdcrError> {
        self.prop.integrator = *integrator;
        let wanted = out.is_some();
        self.recorded.clear();
        if wanted {
            self.recorded.resize(samples.len(), None);
        }
        let model = self.prop.model;
        let mut recorder = Recorder {
            model,
            out: wanted.then_some(self.recorded.as_mut_slice()),
            lengths: &mut self.lengths,
        };
        self.prop
            .shoot_visiting(
                unknowns,
                q,
                w,
                columns,
                samples,
                &mut self.shot,
                Some(&mut recorder),
            )
            .map_err(|e| pass_error(e, unknowns))?;
        self.residual.copy_from_slice(&self.shot.residual);
        if let Some(o) = out.as_mut() {
            o.clear();
            o.extend(self.recorded.drain(..).flatten());
        }
        Ok(self.shot.tip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tdcr::{RodKind, TendonRobot};
    use nalgebra::Vector3;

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
                        .run_with(columns, &integrator, &u, &q, &w, &samples, Some(&mut out))
                        .unwrap();
                    let name = integrator.name();
                    assert_eq!(tip, shot.tip, "{name} {columns:?}");
                    assert_eq!(pass.residual.as_slice(), shot.residual.as_slice());
                    assert_eq!(out.len(), samples.len());
                    assert_eq!(out[0].world_from_body, shot.tip, "{name} {columns:?}");
                    for (k, sample) in out.iter().enumerate() {
                        assert_eq!(sample.s, samples[k]);
                    }
                    // Tendons 1–3 end at 0.2 m: no point past it.
                    assert!(out[0].tendon_points[0].is_none());
                    assert!(out[4].tendon_points[0].is_some());
                    // The lengths do not depend on the samples either.
                    let lengths = pass.lengths().to_vec();
                    pass.run_with(columns, &integrator, &u, &q, &w, &[], None)
                        .unwrap();
                    assert_eq!(pass.lengths(), lengths.as_slice());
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
                pass.run(&tight, &u, &q, &w, &fine, Some(&mut out)).unwrap();
                let gap: Vec<f64> = (0..6)
                    .map(|i| {
                        let polygon: f64 = out
                            .windows(2)
                            .filter_map(|p| {
                                Some((p[1].tendon_points[i]? - p[0].tendon_points[i]?).norm())
                            })
                            .sum();
                        pass.lengths()[i] - polygon
                    })
                    .collect();
                gaps.push(gap);
            }
            for i in 0..6 {
                let (g1, g2) = (gaps[0][i], gaps[1][i]);
                assert!(
                    g1 > 0.0 && g1 < 1e-4 * pass.lengths()[i],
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
