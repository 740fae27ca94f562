//! The TDCR's pieces of the quasi-static path every robot shares ([`crate::robot::path`]): the
//! statics predictor of a path step, and the landing's pushes along the direction in which the
//! shooting Jacobian is nearest singular (the direction the branches part in at a fold).

use super::LANDING_PUSHES;
use super::shape::ShapePass;
use crate::Wrench;
use crate::jacobian::RobotModel;
use crate::robot::path::{Homotopy, PathFollower, PathHooks, PathPoint};
use crate::robot::warm::PlainPass;
use crate::tdcr::{TdcrError, TdcrModel};
use nalgebra::Vector3;

/// The defect of the statics guess at a path point, and the tip it was taken with.
type Defect = ([f64; 6], Vector3<f64>);

/// The TDCR's hooks on a path.
pub(super) struct TdcrPath<'a, 'm> {
    pub(super) model: &'m TdcrModel,
    /// A plain pass on the path's integrator.
    pub(super) pass: &'a mut ShapePass<'m>,
    /// The tips of the last two path points whose tips were needed: `(t, tip)`.
    pub(super) tips: [Option<(f64, Vector3<f64>)>; 2],
}

impl TdcrPath<'_, '_> {
    /// The tip of the path point `p` (one plain pass, unless it is one of the last two).
    fn tip(
        &mut self,
        path: &dyn Homotopy,
        p: &PathPoint,
    ) -> Result<Option<Vector3<f64>>, TdcrError> {
        if let Some((_, tip)) = self.tips.iter().flatten().find(|(t, _)| *t == p.t) {
            return Ok(Some(*tip));
        }
        let mut q = vec![0.0; self.model.actuator_dim()];
        let w = path.at(p.t, &mut q);
        let mut r = [0.0; 6];
        let Some(g) = self.pass.residual(&p.x, &q, &w, &mut r)? else {
            return Ok(None);
        };
        let tip = g.translation.vector;
        self.tips = [Some((p.t, tip)), self.tips[0]];
        Ok(Some(tip))
    }

    /// The defect of the statics guess at the path point `p` with its tip: `x − guess`.
    fn defect(&mut self, path: &dyn Homotopy, p: &PathPoint) -> Result<Option<Defect>, TdcrError> {
        let Some(tip) = self.tip(path, p)? else {
            return Ok(None);
        };
        let mut q = vec![0.0; self.model.actuator_dim()];
        let w = path.at(p.t, &mut q);
        Ok(self
            .model
            .base_guess(&q, &w, &tip)
            .map(|g| (std::array::from_fn(|i| p.x[i] - g[i]), tip)))
    }
}

impl<'m> PathHooks<'m, TdcrModel, TdcrError> for TdcrPath<'_, 'm> {
    /// The statics guess at the step's end ([`TdcrModel::base_guess`]) plus its defect (what
    /// the guess misses: the tip's motion under the load, the distributed load's moment), the
    /// tip for the tip force's lever arm and the defect both extrapolated along the secant of
    /// the last two points (taken at the last point alone at a path's start): exact without
    /// loads, and what the load adds moves smoothly along the path.
    fn predict(
        &mut self,
        _follower: &mut PathFollower<'m, TdcrModel>,
        path: &dyn Homotopy,
        t: f64,
        q: &[f64],
        w: &Wrench,
        last: &PathPoint,
        before: Option<&PathPoint>,
        pred: &mut [f64],
    ) -> Result<bool, TdcrError> {
        let Some((mut defect, mut tip)) = self.defect(path, last)? else {
            return Ok(false);
        };
        if let Some(b) = before {
            if let Some((d0, tip0)) = self.defect(path, b)? {
                let r = (t - last.t) / (last.t - b.t);
                for i in 0..6 {
                    defect[i] += r * (defect[i] - d0[i]);
                }
                tip += (tip - tip0) * r;
            }
        }
        let Some(guess) = self.model.base_guess(q, w, &tip) else {
            return Ok(false);
        };
        for i in 0..6 {
            pred[i] = guess[i] + defect[i];
        }
        Ok(true)
    }

    /// The branch's end pushed either way along the right singular vector of the smallest
    /// singular value of `B_u` there (in the unknowns' natural scales), at growing distances.
    fn landing_starts(
        &mut self,
        follower: &mut PathFollower<'m, TdcrModel>,
        q: &[f64],
        w: &Wrench,
        from: &[f64],
        starts: &mut Vec<Vec<f64>>,
    ) {
        let (mut r, mut b) = ([0.0; 6], [0.0; 36]);
        let ok = follower
            .js
            .residual_and_shooting_jacobian(from, q, w, &mut r, &mut b);
        if !matches!(ok, Ok(true)) {
            return;
        }
        let scale = follower.scale();
        let bu = nalgebra::Matrix6::from_fn(|r, c| b[r * 6 + c] * scale[c]);
        let Some(v_t) = bu.try_svd(false, true, 1e-14, 500).and_then(|svd| {
            let k = svd.singular_values.imin();
            svd.v_t.map(|v| (k, v))
        }) else {
            return;
        };
        let (k, v_t) = v_t;
        for size in LANDING_PUSHES {
            for sign in [1.0, -1.0] {
                starts.push(
                    (0..6)
                        .map(|c| from[c] + sign * size * v_t[(k, c)] * scale[c])
                        .collect(),
                );
            }
        }
    }
}
