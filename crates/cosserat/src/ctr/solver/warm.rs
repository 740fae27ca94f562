//! The CTR's use of the shared warm path ([`crate::robot::warm`]): its plain pass is the shape
//! pass's ([`crate::robot::shape`]), its guess the last solution, and a warm solve whose
//! quasi-Newton path gives up falls back to the full Newton solve (with load continuation).

use super::{CtrError, CtrSolver};
use crate::Wrench;
use crate::solver::newton::NewtonReport;
use nalgebra::IsometryMatrix3;

impl CtrSolver<'_> {
    /// The warm path of [`Self::compute`] with derivative propagation
    /// ([`crate::robot::warm::Warm::compute`]); its J and C are then in `self.warm`.
    pub(super) fn compute_warm(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<NewtonReport>, CtrError> {
        let tol = self.options.newton.residual_tolerance;
        self.warm
            .compute(&mut self.js, &mut self.pass, tol, q, w, None)
    }

    /// The forward solve: the quasi-Newton path if enabled and successful (with the tip pose
    /// of its last pass), else the full Newton solve (marked in `warm_fallback` when the
    /// quasi-Newton path gave up).
    pub(super) fn forward(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<(NewtonReport, Option<IsometryMatrix3<f64>>), CtrError> {
        if self.options.fast_forward {
            let tol = self.options.newton.residual_tolerance;
            if let Some((report, tip)) =
                self.warm
                    .quasi_newton(&mut self.js, &mut self.pass, tol, q, w, None)?
            {
                return Ok((report, Some(tip)));
            }
            self.warm.forget_after_failure();
            self.warm_fallback = true;
        }
        Ok((self.js.solve(q, w)?, None))
    }
}
