//! The shooting ODE (collocation paper eq. 4, generalised) and its variational equations.
//!
//! # State
//! The integrated state is the rotation `R(s) ∈ SO(3)` (kept on the group by the integrators) and
//! the vector part [`Vector`] `y = (u, p, Θ, U, P)`:
//!
//! * `u` (1/m), `p` (m): body-frame curvature and position, **base frame** (the solver integrates
//!   in the rod's base frame, `R(0) = I`, `p(0) = 0`, and maps the result by `world_from_base`);
//! * `Θ, U, P` (3 × 3 each, column j for unknown `u_j(0)`): the sensitivities of the body-frame
//!   rotation perturbation δθ (`R → R exp(δθ^)`), of `u` and of `p` with respect to `u(0)`.
//!
//! One pass, three lengths of the vector part, each a prefix of the next: [`STATE_DIM`] = 6
//! `(u, p)` for a plain pass; [`JACOBI_DIM`] = 24 `(u, p, Θ, U)` for the Newton Jacobian (which
//! needs `Θ(L)`, `U(L)` only) and the conjugate-point test (`jacobian/rod_pass.rs`, whose
//! `B_u(s)` needs `Θ`, `U` and, for the distal loads' lever arms, `p`); [`VECTOR_DIM`] = 33 with
//! `P` for [`super::ShootingSolver::tip_sensitivities`]. The sensitivities never feed back into
//! `(u, p)`, so the three passes take the same steps and give the same `(R, u, p)`.
//!
//! # Equations
//! With the base-frame internal force `n(s) = F + f_d (L − s)` (closed form, since tip force and
//! distributed force are known) and `m_b = K (u − u*)`, `n_b = Rᵀ n`:
//!
//! * `p' = R e₃`, `R' = R û`,
//! * `u' = g(u, R) = −K⁻¹ ( û m_b + ê₃ n_b )`.
//!
//! Perturbing `R → R exp(δθ^)`, `u → u + δu` and keeping first-order terms:
//!
//! * `δθ' = δu − û δθ`  (from `(R exp(δθ^))' = R exp(δθ^) (u + δu)^`),
//! * `δp' = R (δθ × e₃) = −R ê₃ δθ`,
//! * `δu' = ∂g/∂u δu + ∂g/∂θ δθ`, with
//!   `∂g/∂u = −K⁻¹ ( û K − m̂_b )` (from `δ(u × m_b) = u × K δu + δu × m_b`) and
//!   `∂g/∂θ = −K⁻¹ ê₃ n̂_b` (from `δ(Rᵀ n) = −δθ × n_b = n_b × δθ`).
//!
//! The initial sensitivities are `Θ(0) = P(0) = 0`, `U(0) = I`.

use cosserat_lie::so3::hat;
use nalgebra::{Matrix3, Vector3};

/// Length of the vector part `y = (u, p, Θ, U, P)`.
pub(crate) const VECTOR_DIM: usize = 33;

/// Length of the vector part without sensitivities, `(u, p)`.
pub(crate) const STATE_DIM: usize = 6;

/// Length of the vector part with the sensitivities of the rotation and the curvature,
/// `(u, p, Θ, U)`: the Newton passes' and the conjugate-point test's.
pub(crate) const JACOBI_DIM: usize = 24;

/// The vector part of the state: `[u (0..3), p (3..6), Θ (6..15), U (15..24), P (24..33)]`, each
/// 3 × 3 block column-major (column j = derivative with respect to `u_j(0)`).
pub(crate) type Vector = [f64; VECTOR_DIM];

/// Offsets of the blocks in [`Vector`].
pub(crate) const U: usize = 0;
pub(crate) const P: usize = 3;
pub(crate) const THETA_SENS: usize = 6;
pub(crate) const U_SENS: usize = 15;
pub(crate) const P_SENS: usize = 24;

/// The right-hand side of the shooting ODE for one rod and one load, in the base frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RodEquations {
    /// Rod length L (m).
    pub length: f64,
    /// Diagonal of K (N·m²).
    pub stiffness: Vector3<f64>,
    /// Body-frame precurvature u* (1/m).
    pub precurvature: Vector3<f64>,
    /// Tip force, base frame (N).
    pub tip_force: Vector3<f64>,
    /// Tip moment, base frame (N·m).
    pub tip_moment: Vector3<f64>,
    /// Distributed force per length, base frame (N/m).
    pub distributed_force: Vector3<f64>,
}

/// Reads the 3 × 3 block at `offset` (column-major).
#[inline]
pub(crate) fn block(y: &[f64], offset: usize) -> Matrix3<f64> {
    Matrix3::from_column_slice(&y[offset..offset + 9])
}

/// Writes the 3 × 3 block at `offset` (column-major).
#[inline]
pub(crate) fn set_block(y: &mut [f64], offset: usize, m: &Matrix3<f64>) {
    y[offset..offset + 9].copy_from_slice(m.as_slice());
}

/// Reads the 3-vector at `offset`.
#[inline]
pub(crate) fn vec3(y: &[f64], offset: usize) -> Vector3<f64> {
    Vector3::new(y[offset], y[offset + 1], y[offset + 2])
}

impl RodEquations {
    /// The equations of `rod` under the world-frame `wrench`, rotated into the base frame.
    pub fn new(rod: &crate::Rod, wrench: &crate::Wrench) -> Self {
        let rb = rod.world_from_base().rotation.matrix();
        Self {
            length: rod.length(),
            stiffness: rod.stiffness(),
            precurvature: rod.precurvature(),
            tip_force: rb.tr_mul(&wrench.force),
            tip_moment: rb.tr_mul(&wrench.moment),
            distributed_force: rb.tr_mul(&rod.distributed_force()),
        }
    }

    /// The equations of `rod` under the world-frame `wrench` in the world frame, loads as they
    /// are: the general model form's ([`crate::jacobian::RodModel`], whose pass integrates the
    /// world-frame pose).
    pub fn in_world(rod: &crate::Rod, wrench: &crate::Wrench) -> Self {
        Self {
            length: rod.length(),
            stiffness: rod.stiffness(),
            precurvature: rod.precurvature(),
            tip_force: wrench.force,
            tip_moment: wrench.moment,
            distributed_force: rod.distributed_force(),
        }
    }

    /// Internal force `n(s) = F + f_d (L − s)` in the equations' frame (the base frame, or the
    /// world frame for [`Self::in_world`]).
    #[inline]
    pub fn internal_force(&self, s: f64) -> Vector3<f64> {
        self.tip_force + self.distributed_force * (self.length - s)
    }

    /// The a-priori bound `‖l‖ + L ‖F‖ + ½ L² ‖f_d‖` on `‖m(s)‖` of any equilibrium.
    pub fn base_moment_bound(&self) -> f64 {
        self.tip_moment.norm()
            + self.length * self.tip_force.norm()
            + 0.5 * self.length * self.length * self.distributed_force.norm()
    }

    /// The initial vector part for `u(0) = u0`: `p = 0`, `Θ = P = 0`, `U = I`.
    pub fn initial(&self, u0: &Vector3<f64>) -> Vector {
        let mut y = [0.0; VECTOR_DIM];
        y[U..U + 3].copy_from_slice(u0.as_slice());
        set_block(&mut y, U_SENS, &Matrix3::identity());
        y
    }

    /// `u′ = −K⁻¹ (u × m_b + e₃ × n_b)` at s for rotation `r` and curvature `u`, with the
    /// body-frame moment `m_b` and force `n_b` it came from (shared by [`Self::rhs`] and the
    /// rod's conjugate-point pass).
    #[inline]
    pub(crate) fn curvature_rate(
        &self,
        s: f64,
        r: &Matrix3<f64>,
        u: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let k = &self.stiffness;
        let m_b = k.component_mul(&(u - self.precurvature));
        let n_b = r.tr_mul(&self.internal_force(s));
        let du = -(u.cross(&m_b) + Vector3::z().cross(&n_b)).component_div(k);
        (du, m_b, n_b)
    }

    /// `û K − m̂_b`, so that `∂u′/∂u = −K⁻¹ (û K − m̂_b)` (from `δ(u × m_b) = u × K δu + δu ×
    /// m_b`): shared by [`Self::sensitivity_rates`] and the general model form's
    /// `∂f/∂y`.
    #[inline]
    pub(crate) fn stiffness_coupling(&self, u: &Vector3<f64>, m_b: &Vector3<f64>) -> Matrix3<f64> {
        let k = &self.stiffness;
        // Scale the columns of û by K.
        let mut uk = hat(u);
        for j in 0..3 {
            for i in 0..3 {
                uk[(i, j)] *= k[j];
            }
        }
        uk - hat(m_b)
    }

    /// The curvature the tip condition asks for at the tip rotation `r_tip`:
    /// `u* + K⁻¹ R(L)ᵀ l` (collocation paper eq. 5 with precurvature).
    #[inline]
    pub(crate) fn tip_curvature(&self, r_tip: &Matrix3<f64>) -> Vector3<f64> {
        self.precurvature
            + r_tip
                .tr_mul(&self.tip_moment)
                .component_div(&self.stiffness)
    }

    /// The rates of the sensitivities `Θ = ∂θ/∂u(0)` (body-frame rotation) and
    /// `U = ∂u/∂u(0)` at the point of [`Self::curvature_rate`]: `Θ′ = U − û Θ` and
    /// `U′ = −K⁻¹ ((û K − m̂_b) U + ê₃ n̂_b Θ)`.
    #[inline]
    pub(crate) fn sensitivity_rates(
        &self,
        u: &Vector3<f64>,
        m_b: &Vector3<f64>,
        n_b: &Vector3<f64>,
        theta: &Matrix3<f64>,
        us: &Matrix3<f64>,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let k = &self.stiffness;
        let u_hat = hat(u);
        // −K⁻¹ (û K − m̂_b): the coupling, then its rows (times U) scaled by −K⁻¹ below.
        let dg_du = self.stiffness_coupling(u, m_b);
        // ê₃ n̂_b = n_b e₃ᵀ − (e₃ · n_b) I (the BAC–CAB rule for e₃ × (n_b × ·)).
        let mut e3_nb = Matrix3::zeros();
        e3_nb.set_column(2, n_b);
        for i in 0..3 {
            e3_nb[(i, i)] -= n_b.z;
        }
        let mut du_rhs = dg_du * us + e3_nb * theta;
        for i in 0..3 {
            let inv = -1.0 / k[i];
            for j in 0..3 {
                du_rhs[(i, j)] *= inv;
            }
        }
        (us - u_hat * theta, du_rhs)
    }

    /// `dy = y' = f(s, R, y)` for `y = (u, p)` ([`STATE_DIM`] components), `(u, p, Θ, U)`
    /// ([`JACOBI_DIM`]) or all [`VECTOR_DIM`].
    #[inline]
    pub fn rhs(&self, s: f64, r: &Matrix3<f64>, y: &[f64], dy: &mut [f64]) {
        let u = vec3(y, U);
        let (du, m_b, n_b) = self.curvature_rate(s, r, &u);
        dy[U..U + 3].copy_from_slice(du.as_slice());
        for i in 0..3 {
            dy[P + i] = r[(i, 2)];
        }
        if y.len() >= JACOBI_DIM {
            let theta = block(y, THETA_SENS);
            let (dtheta, du_rhs) =
                self.sensitivity_rates(&u, &m_b, &n_b, &theta, &block(y, U_SENS));
            set_block(dy, THETA_SENS, &dtheta);
            set_block(dy, U_SENS, &du_rhs);
        }
        if y.len() == VECTOR_DIM {
            let theta = block(y, THETA_SENS);
            // −R ê₃ Θ: ê₃ v = (−v_y, v_x, 0).
            let mut e3_theta = Matrix3::zeros();
            for j in 0..3 {
                e3_theta[(0, j)] = -theta[(1, j)];
                e3_theta[(1, j)] = theta[(0, j)];
            }
            set_block(dy, P_SENS, &(-(r * e3_theta)));
        }
    }

    /// The dimensionless boundary residual `r = L (u(L) − u* − K⁻¹ R(L)ᵀ l)` (tip condition,
    /// collocation paper eq. 5 with precurvature) and, from the sensitivities, its Jacobian
    /// `∂r/∂u(0) = L (U(L) − K⁻¹ l̂_b Θ(L))` with `l_b = R(L)ᵀ l` (from
    /// `δ(Rᵀ l) = −δθ × l_b = l̂_b δθ`).
    pub fn residual(&self, r_tip: &Matrix3<f64>, y_tip: &[f64]) -> (Vector3<f64>, Matrix3<f64>) {
        let l_b = r_tip.tr_mul(&self.tip_moment);
        let res = (vec3(y_tip, U) - self.tip_curvature(r_tip)) * self.length;
        let k_inv = Matrix3::from_diagonal(&self.stiffness.map(|x| 1.0 / x));
        let jac =
            (block(y_tip, U_SENS) - k_inv * hat(&l_b) * block(y_tip, THETA_SENS)) * self.length;
        (res, jac)
    }
}
