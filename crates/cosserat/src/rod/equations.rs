//! The equilibrium equations of the rod (collocation paper eq. 4, generalised).
//!
//! With world-frame internal force `n(s)` and moment `m(s) = R K (u − u*)`, equilibrium without a
//! distributed moment reads `n' + f_d = 0`, `m' + p' × n = 0`. Since the tip force `F` and the
//! distributed force `f_d` are known, `n(s) = F + f_d (L − s)` in closed form, and the moment
//! balance gives the curvature equation
//!
//! `u' = −K⁻¹ ( û K (u − u*) + ê₃ Rᵀ n(s) )`
//!
//! (eq. 4 of the collocation paper for `u* = 0`, `f_d = 0`), with the tip condition (eq. 5)
//! `u(L) = u* + K⁻¹ Rᵀ(L) l`, `l` the world-frame tip moment.

use super::Rod;
use nalgebra::{Matrix3, Vector3};

impl Rod {
    /// World-frame internal force `n(s) = F + f_d (L − s)` for the world-frame tip force `F`.
    #[inline]
    pub fn internal_force(&self, s: f64, tip_force: &Vector3<f64>) -> Vector3<f64> {
        tip_force + self.distributed_force * (self.length - s)
    }

    /// World-frame internal moment `m = R K (u − u*)` at a point with rotation `R` and curvature `u`.
    #[inline]
    pub fn internal_moment(&self, rotation: &Matrix3<f64>, u: &Vector3<f64>) -> Vector3<f64> {
        rotation * self.stiffness.component_mul(&(u - self.precurvature))
    }

    /// `u' = −K⁻¹ ( û K (u − u*) + ê₃ Rᵀ n )` for the world-frame internal force `n`.
    #[inline]
    pub fn curvature_rate(
        &self,
        u: &Vector3<f64>,
        rotation: &Matrix3<f64>,
        internal_force: &Vector3<f64>,
    ) -> Vector3<f64> {
        let m_body = self.stiffness.component_mul(&(u - self.precurvature));
        let n_body = rotation.tr_mul(internal_force);
        let rhs = u.cross(&m_body) + Vector3::z().cross(&n_body);
        -rhs.component_div(&self.stiffness)
    }

    /// Tip curvature from the tip condition (eq. 5): `u(L) = u* + K⁻¹ Rᵀ(L) l`.
    #[inline]
    pub fn tip_curvature(
        &self,
        tip_rotation: &Matrix3<f64>,
        tip_moment: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.precurvature
            + tip_rotation
                .tr_mul(tip_moment)
                .component_div(&self.stiffness)
    }
}
