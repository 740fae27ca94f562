//! Integrators for ODEs on SO(3) × ℝᴺ: `R′ = R ω̂(s, R, x)`, `x′ = F(s, R, x)`.
//!
//! The robot models' states are a rotation (the backbone frame) and Euclidean vectors (position,
//! model states, and in derivative propagation the sensitivity matrices E and V). The Euclidean
//! part is integrated by the method as written; the rotation by the Runge–Kutta–Munthe-Kaas
//! construction (Munthe-Kaas 1998; Hairer, Lubich & Wanner, *Geometric Numerical Integration*,
//! §IV.8): within a step `R = R_n exp(θ̂)` with `θ(s_n) = 0` and
//! `θ′ = J_r⁻¹(θ) ω` (the right-Jacobian form of `dexp⁻¹`, see [`cosserat_lie::so3`]), an ODE in
//! ℝ³ that the same tableau integrates; so each method keeps its order on the group.
//!
//! Methods (the Jacobian paper's Table II, plus an adaptive one for accuracy work):
//! * [`Integrator::Rk45`]: the Dormand–Prince 5(4) pair used at a fixed step with its 5th-order
//!   weights ([`DORMAND_PRINCE_54`]);
//! * [`Integrator::Rk23`]: the Bogacki–Shampine 3(2) pair at a fixed step, 3rd-order weights
//!   ([`BOGACKI_SHAMPINE_32`]);
//! * [`Integrator::Rk4`]: classical RK4 ([`CLASSICAL_RK4`]) at a fixed step.
//! * [`Integrator::AdamsBashforth4`]: 4-step Adams–Bashforth, started by classical RK4
//!   ([`CLASSICAL_RK4`]); on SO(3) in the coordinates `θ` centred at the current point, the past
//!   rates mapped by `θ_{n−j} = log(R_nᵀ R_{n−j})` and `J_r⁻¹(θ_{n−j})` (variable-coordinate
//!   Lie-group multistep, Faltinsen, Marthinsen & Munthe-Kaas 2001);
//! * [`Integrator::AdaptiveDormandPrince`]: Dormand–Prince 5(4) with error control (local
//!   extrapolation, Hairer–Nørsett–Wanner I, §II.4).
//!
//! Fixed-step methods divide each interval between stops (segment ends, requested arc lengths)
//! into `⌈length / step⌉` equal steps; the multistep method restarts at every stop.

use crate::ModelError;
use crate::solver::shooting;
use cosserat_lie::so3;
use nalgebra::{Matrix3, Vector3};

/// A Butcher tableau with an optional embedded lower-order solution.
#[derive(Debug)]
pub struct ButcherTableau {
    /// Name and source of the coefficients.
    pub name: &'static str,
    /// Nodes `c_i`.
    pub c: &'static [f64],
    /// Lower-triangular coefficients: row i holds `a_{i0} … a_{i,i−1}` (entries from `a_{ii}` on,
    /// if present, are zero).
    pub a: &'static [&'static [f64]],
    /// Weights `b_i` of the propagated solution.
    pub b: &'static [f64],
    /// Weights `b̂_i` of the embedded solution used for the error estimate, if any.
    pub b_embedded: Option<&'static [f64]>,
    /// Order of the propagated solution.
    pub order: usize,
}

impl ButcherTableau {
    /// Stages a fixed step needs: up to the last non-zero weight (the FSAL stage of
    /// Dormand–Prince and Bogacki–Shampine only serves the error estimate).
    pub fn fixed_step_stages(&self) -> usize {
        self.b.iter().rposition(|&b| b != 0.0).map_or(0, |i| i + 1)
    }
}

/// Dormand–Prince 5(4) with its 5th-order propagated weights and 4th-order embedded ones: the
/// coefficients of [`shooting::DORMAND_PRINCE_45`] (one set of numbers for both solvers).
pub const DORMAND_PRINCE_54: ButcherTableau = ButcherTableau {
    name: "Dormand–Prince 5(4) (Dormand & Prince 1980)",
    c: &shooting::DORMAND_PRINCE_45.c,
    a: &[
        &shooting::DORMAND_PRINCE_45.a[0],
        &shooting::DORMAND_PRINCE_45.a[1],
        &shooting::DORMAND_PRINCE_45.a[2],
        &shooting::DORMAND_PRINCE_45.a[3],
        &shooting::DORMAND_PRINCE_45.a[4],
        &shooting::DORMAND_PRINCE_45.a[5],
        &shooting::DORMAND_PRINCE_45.a[6],
    ],
    b: &shooting::DORMAND_PRINCE_45.b,
    b_embedded: Some(&shooting::DORMAND_PRINCE_45_EMBEDDED),
    order: 5,
};

/// Bogacki & Shampine, "A 3(2) pair of Runge–Kutta formulas", Appl. Math. Lett. 2 (1989);
/// 3rd-order propagated weights, 2nd-order embedded.
pub const BOGACKI_SHAMPINE_32: ButcherTableau = ButcherTableau {
    name: "Bogacki–Shampine 3(2) (Bogacki & Shampine 1989)",
    c: &[0.0, 0.5, 0.75, 1.0],
    a: &[
        &[],
        &[0.5],
        &[0.0, 0.75],
        &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    ],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    b_embedded: Some(&[7.0 / 24.0, 0.25, 1.0 / 3.0, 0.125]),
    order: 3,
};

/// The classical 4th-order Runge–Kutta method (Kutta 1901), used to start Adams–Bashforth: the
/// coefficients of [`shooting::RK4`].
pub const CLASSICAL_RK4: ButcherTableau = ButcherTableau {
    name: "classical Runge–Kutta 4 (Kutta 1901)",
    c: &shooting::RK4.c,
    a: &[
        &shooting::RK4.a[0],
        &shooting::RK4.a[1],
        &shooting::RK4.a[2],
        &shooting::RK4.a[3],
    ],
    b: &shooting::RK4.b,
    b_embedded: None,
    order: 4,
};

/// Adams–Bashforth 4 weights for `f_n, f_{n−1}, f_{n−2}, f_{n−3}` (Hairer–Nørsett–Wanner I,
/// §III.1): `(55, −59, 37, −9) / 24`, shared with the shooting solver.
pub use crate::solver::shooting::ADAMS_BASHFORTH_4;

/// The integration method and its step (arc length, m) or tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Dormand–Prince 5(4) at a fixed step, 5th-order weights (the paper's "RK 4/5").
    Rk45 {
        /// Maximum step (m); each interval is split into equal steps no longer than this.
        step: f64,
    },
    /// Bogacki–Shampine 3(2) at a fixed step, 3rd-order weights (the paper's "RK 2/3").
    Rk23 {
        /// Maximum step (m).
        step: f64,
    },
    /// Classical 4th-order Runge–Kutta at a fixed step (not in the paper's Table II; the scheme
    /// of most CTR codes).
    Rk4 {
        /// Maximum step (m).
        step: f64,
    },
    /// Adams–Bashforth 4 at a fixed step, started by classical RK4 (the paper's "AB 4").
    AdamsBashforth4 {
        /// Maximum step (m).
        step: f64,
    },
    /// Dormand–Prince 5(4) with error control.
    AdaptiveDormandPrince {
        /// Relative tolerance.
        relative_tolerance: f64,
        /// Absolute tolerance.
        absolute_tolerance: f64,
        /// Step limit per interval.
        max_steps: usize,
    },
}

impl Default for Integrator {
    /// The tight default: Dormand–Prince 5 at a fixed 1 mm step.
    fn default() -> Self {
        Integrator::Rk45 { step: 1e-3 }
    }
}

impl Integrator {
    /// The adaptive Dormand–Prince integrator with the given tolerances and a limit of
    /// [`Self::ADAPTIVE_MAX_STEPS`] steps per interval: a physical pass of a continuum robot
    /// takes a few hundred even at 1e-12, while a wild Newton trial (a guess far from any
    /// equilibrium) would otherwise crawl on with ever smaller steps instead of failing fast.
    pub fn adaptive(relative_tolerance: f64, absolute_tolerance: f64) -> Self {
        Integrator::AdaptiveDormandPrince {
            relative_tolerance,
            absolute_tolerance,
            max_steps: Self::ADAPTIVE_MAX_STEPS,
        }
    }

    /// The step limit per interval of [`Self::adaptive`].
    pub const ADAPTIVE_MAX_STEPS: usize = 5_000;

    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Rk45 { .. } => "RK 4/5 (Dormand–Prince 5, fixed step)",
            Integrator::Rk23 { .. } => "RK 2/3 (Bogacki–Shampine 3, fixed step)",
            Integrator::Rk4 { .. } => "RK 4 (classical, fixed step)",
            Integrator::AdamsBashforth4 { .. } => "AB 4 (Adams–Bashforth 4, fixed step)",
            Integrator::AdaptiveDormandPrince { .. } => "adaptive Dormand–Prince 5(4)",
        }
    }

    /// Checks the options: steps finite and > 0, tolerances finite and > 0, step limit ≥ 1.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name, value, requirement| {
            Err(ModelError::InvalidOption {
                name,
                value,
                requirement,
            })
        };
        match *self {
            Integrator::Rk45 { step }
            | Integrator::Rk23 { step }
            | Integrator::Rk4 { step }
            | Integrator::AdamsBashforth4 { step } => {
                if !(step.is_finite() && step > 0.0) {
                    return bad("integrator step", step, "finite and > 0");
                }
            }
            Integrator::AdaptiveDormandPrince {
                relative_tolerance,
                absolute_tolerance,
                max_steps,
            } => {
                if !(relative_tolerance.is_finite() && relative_tolerance > 0.0) {
                    return bad("relative_tolerance", relative_tolerance, "finite and > 0");
                }
                if !(absolute_tolerance.is_finite() && absolute_tolerance > 0.0) {
                    return bad("absolute_tolerance", absolute_tolerance, "finite and > 0");
                }
                if max_steps == 0 {
                    return bad("max_steps", 0.0, "at least 1");
                }
            }
        }
        Ok(())
    }
}

/// An ODE on SO(3) × ℝᴺ: `R′ = R ω̂`, `x′ = F`.
pub(crate) trait LieSystem {
    /// Writes the body angular rate ω and `x′` at `(s, R, x)`.
    fn rhs(
        &mut self,
        s: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    );

    /// Called after every accepted step with the new point `(s, R, x)` (default: nothing).
    fn accepted(&mut self, s: f64, rotation: &Matrix3<f64>, x: &[f64]) {
        let _ = (s, rotation, x);
    }
}

/// Why an integration failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum IntegrationFailure {
    /// The state became NaN or infinite.
    NonFinite,
    /// The adaptive step limit was reached, or the step fell below the rounding level.
    StepLimit,
}

const MAX_STAGES: usize = 7;

/// Reusable buffers of the integrators for systems of one size.
#[derive(Clone, Debug)]
pub(crate) struct IntegratorWorkspace {
    n: usize,
    k_x: Vec<f64>,
    k_theta: [Vector3<f64>; MAX_STAGES],
    x_stage: Vec<f64>,
    x_err: Vec<f64>,
    x_new: Vec<f64>,
    // Adams–Bashforth history (most recent first): raw rates and rotations.
    hist_dx: Vec<f64>,
    hist_omega: [Vector3<f64>; 4],
    hist_r: [Matrix3<f64>; 4],
    /// Right-hand-side evaluations since creation.
    pub(crate) rhs_evaluations: usize,
    /// Accepted steps since creation.
    pub(crate) steps: usize,
    /// The last accepted adaptive step (reused as the first guess of the next interval).
    last_adaptive_step: f64,
}

impl IntegratorWorkspace {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            k_x: vec![0.0; MAX_STAGES * n],
            k_theta: [Vector3::zeros(); MAX_STAGES],
            x_stage: vec![0.0; n],
            x_err: vec![0.0; n],
            x_new: vec![0.0; n],
            hist_dx: vec![0.0; 4 * n],
            hist_omega: [Vector3::zeros(); 4],
            hist_r: [Matrix3::identity(); 4],
            rhs_evaluations: 0,
            steps: 0,
            last_adaptive_step: 0.0,
        }
    }

    /// Forgets the adaptive step carried from interval to interval, so that a pass depends on
    /// its inputs only (not on the passes before it).
    pub(crate) fn reset_adaptive_step(&mut self) {
        self.last_adaptive_step = 0.0;
    }

    /// Resizes the buffers for systems of dimension `n` (no allocation when it shrinks or
    /// stays).
    pub(crate) fn resize(&mut self, n: usize) {
        if n != self.n {
            self.n = n;
            self.k_x.resize(MAX_STAGES * n, 0.0);
            self.x_stage.resize(n, 0.0);
            self.x_err.resize(n, 0.0);
            self.x_new.resize(n, 0.0);
            self.hist_dx.resize(4 * n, 0.0);
        }
    }

    /// One explicit Runge–Kutta–Munthe-Kaas step of size h from `(s, R, x)`, the new state in
    /// `x_new` / the returned rotation. With `error`, also the embedded error estimate in
    /// `x_err` (Euclidean part) and the returned θ-error.
    #[allow(clippy::too_many_arguments)]
    fn rk_step<S: LieSystem>(
        &mut self,
        sys: &mut S,
        tab: &ButcherTableau,
        stages: usize,
        s: f64,
        h: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        error: bool,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let n = self.n;
        let mut omega = Vector3::zeros();
        for i in 0..stages {
            // The first stage (no weights) reads x itself.
            let (theta, any) =
                weighted_sum(&mut self.x_stage, x, h, tab.a[i], &self.k_x, &self.k_theta);
            let r_stage = if i == 0 {
                *rotation
            } else {
                rotation * so3::exp_matrix(&theta)
            };
            let (head, tail) = self.k_x.split_at_mut(i * n);
            let _ = head;
            let x_in: &[f64] = if any { &self.x_stage } else { x };
            sys.rhs(s + tab.c[i] * h, &r_stage, x_in, &mut omega, &mut tail[..n]);
            self.rhs_evaluations += 1;
            self.k_theta[i] = if i == 0 {
                omega
            } else {
                so3::right_jacobian_inverse(&theta) * omega
            };
        }
        let (theta, any) = weighted_sum(
            &mut self.x_new,
            x,
            h,
            &tab.b[..stages],
            &self.k_x,
            &self.k_theta,
        );
        if !any {
            self.x_new.copy_from_slice(x);
        }
        let mut theta_err = Vector3::zeros();
        if error {
            if let Some(be) = tab.b_embedded {
                self.x_err.fill(0.0);
                for i in 0..stages {
                    let hd = h * (tab.b[i] - be[i]);
                    if hd != 0.0 {
                        theta_err += self.k_theta[i] * hd;
                        let k = &self.k_x[i * n..(i + 1) * n];
                        for (xe, kv) in self.x_err.iter_mut().zip(k) {
                            *xe += hd * kv;
                        }
                    }
                }
            }
        }
        (rotation * so3::exp_matrix(&theta), theta_err)
    }

    /// Integrates from `s0` to `s1` (> s0), updating `rotation` and `x` in place.
    pub(crate) fn advance<S: LieSystem>(
        &mut self,
        method: &Integrator,
        sys: &mut S,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) -> Result<(), IntegrationFailure> {
        debug_assert_eq!(x.len(), self.n);
        let length = s1 - s0;
        if length <= 0.0 {
            return Ok(());
        }
        match *method {
            Integrator::Rk45 { step } => {
                self.fixed_rk(sys, &DORMAND_PRINCE_54, step, s0, s1, rotation, x)
            }
            Integrator::Rk23 { step } => {
                self.fixed_rk(sys, &BOGACKI_SHAMPINE_32, step, s0, s1, rotation, x)
            }
            Integrator::Rk4 { step } => {
                self.fixed_rk(sys, &CLASSICAL_RK4, step, s0, s1, rotation, x)
            }
            Integrator::AdamsBashforth4 { step } => {
                self.adams_bashforth(sys, step, s0, s1, rotation, x)
            }
            Integrator::AdaptiveDormandPrince {
                relative_tolerance,
                absolute_tolerance,
                max_steps,
            } => self.adaptive(
                sys,
                relative_tolerance,
                absolute_tolerance,
                max_steps,
                s0,
                s1,
                rotation,
                x,
            ),
        }
    }

    fn step_count(length: f64, step: f64) -> usize {
        ((length / step) * (1.0 - 1e-12)).ceil().max(1.0) as usize
    }

    #[allow(clippy::too_many_arguments)]
    fn fixed_rk<S: LieSystem>(
        &mut self,
        sys: &mut S,
        tab: &ButcherTableau,
        step: f64,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) -> Result<(), IntegrationFailure> {
        let steps = Self::step_count(s1 - s0, step);
        let h = (s1 - s0) / steps as f64;
        let stages = tab.fixed_step_stages();
        for k in 0..steps {
            let s = s0 + k as f64 * h;
            let (r_new, _) = self.rk_step(sys, tab, stages, s, h, rotation, x, false);
            *rotation = r_new;
            x.copy_from_slice(&self.x_new);
            self.steps += 1;
            sys.accepted(s + h, rotation, x);
        }
        finite(rotation, x)
    }

    fn adams_bashforth<S: LieSystem>(
        &mut self,
        sys: &mut S,
        step: f64,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) -> Result<(), IntegrationFailure> {
        let n = self.n;
        let steps = Self::step_count(s1 - s0, step);
        let h = (s1 - s0) / steps as f64;
        let mut omega = Vector3::zeros();
        // The history is a ring: entry `(k − j) mod 4` holds the rate j steps back.
        let slot = |k: usize, j: usize| (k + 4 - j) % 4;
        for k in 0..steps {
            let s = s0 + k as f64 * h;
            let now = slot(k, 0);
            if k < 3 {
                // Start-up: classical RK4. Its first stage is the rate at the current point,
                // which becomes the history entry.
                let (r_new, _) = self.rk_step(sys, &CLASSICAL_RK4, 4, s, h, rotation, x, false);
                self.hist_dx[now * n..(now + 1) * n].copy_from_slice(&self.k_x[..n]);
                self.hist_omega[now] = self.k_theta[0];
                self.hist_r[now] = *rotation;
                *rotation = r_new;
                x.copy_from_slice(&self.x_new);
            } else {
                sys.rhs(
                    s,
                    rotation,
                    x,
                    &mut omega,
                    &mut self.hist_dx[now * n..(now + 1) * n],
                );
                self.rhs_evaluations += 1;
                self.hist_omega[now] = omega;
                self.hist_r[now] = *rotation;
                let mut theta = omega * (h * ADAMS_BASHFORTH_4[0]);
                for j in 1..4 {
                    // Rate of θ at the past point, in coordinates centred at R_n.
                    let past = slot(k, j);
                    let rel = rotation.tr_mul(&self.hist_r[past]);
                    let th = so3::log(&nalgebra::Rotation3::from_matrix_unchecked(rel));
                    theta += so3::right_jacobian_inverse(&th)
                        * self.hist_omega[past]
                        * (h * ADAMS_BASHFORTH_4[j]);
                }
                let c = ADAMS_BASHFORTH_4.map(|b| h * b);
                let d = |j: usize| {
                    let i = slot(k, j);
                    &self.hist_dx[i * n..(i + 1) * n]
                };
                let (d0, d1, d2, d3) = (d(0), d(1), d(2), d(3));
                for i in 0..n {
                    x[i] += c[0] * d0[i] + c[1] * d1[i] + c[2] * d2[i] + c[3] * d3[i];
                }
                *rotation *= so3::exp_matrix(&theta);
            }
            self.steps += 1;
            sys.accepted(s + h, rotation, x);
        }
        finite(rotation, x)
    }

    #[allow(clippy::too_many_arguments)]
    fn adaptive<S: LieSystem>(
        &mut self,
        sys: &mut S,
        rtol: f64,
        atol: f64,
        max_steps: usize,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) -> Result<(), IntegrationFailure> {
        let tab = &DORMAND_PRINCE_54;
        let length = s1 - s0;
        let mut h = if self.last_adaptive_step > 0.0 {
            self.last_adaptive_step.min(length)
        } else {
            (length * 0.01).max(1e-6 * length)
        };
        let mut s = s0;
        let mut taken = 0;
        while s < s1 {
            if taken >= max_steps {
                return Err(IntegrationFailure::StepLimit);
            }
            let last = s + h >= s1 - 1e-12 * length;
            if last {
                h = s1 - s;
            }
            let (r_new, theta_err) = self.rk_step(sys, tab, 7, s, h, rotation, x, true);
            // RMS of the scaled error over θ (scale 1 rad) and x.
            let mut sum = 0.0;
            for i in 0..3 {
                let sc = atol + rtol;
                sum += (theta_err[i] / sc).powi(2);
            }
            for i in 0..self.n {
                let sc = atol + rtol * x[i].abs().max(self.x_new[i].abs());
                sum += (self.x_err[i] / sc).powi(2);
            }
            let err = (sum / (self.n + 3) as f64).sqrt();
            if !err.is_finite() {
                return Err(IntegrationFailure::NonFinite);
            }
            taken += 1;
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if err <= 1.0 {
                s = if last { s1 } else { s + h };
                *rotation = r_new;
                x.copy_from_slice(&self.x_new);
                self.steps += 1;
                sys.accepted(s, rotation, x);
                if !last {
                    self.last_adaptive_step = h;
                }
                h *= factor;
            } else {
                h *= factor.min(1.0);
                if h < 1e-14 * length.max(1.0) {
                    return Err(IntegrationFailure::StepLimit);
                }
            }
        }
        finite(rotation, x)
    }
}

/// `out = x + h Σ_j w_j k_j` over the non-zero weights (the first term fused with the copy)
/// and `θ = h Σ_j w_j kθ_j`, for stage rates `k_j` stored one after another in `k_x`; `false`,
/// with `out` untouched, when every weight is zero.
fn weighted_sum(
    out: &mut [f64],
    x: &[f64],
    h: f64,
    weights: &[f64],
    k_x: &[f64],
    k_theta: &[Vector3<f64>],
) -> (Vector3<f64>, bool) {
    let n = out.len();
    let mut theta = Vector3::zeros();
    let mut any = false;
    for (j, &w) in weights.iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        let hw = h * w;
        theta += k_theta[j] * hw;
        let k = &k_x[j * n..(j + 1) * n];
        if any {
            for (o, kv) in out.iter_mut().zip(k) {
                *o += hw * kv;
            }
        } else {
            for ((o, xv), kv) in out.iter_mut().zip(x).zip(k) {
                *o = xv + hw * kv;
            }
            any = true;
        }
    }
    (theta, any)
}

fn finite(rotation: &Matrix3<f64>, x: &[f64]) -> Result<(), IntegrationFailure> {
    if rotation.iter().chain(x.iter()).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(IntegrationFailure::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `R′ = R û` with constant u and `x′ = (R e₃, −x_3)`: a helix and an exponential decay.
    struct Helix;
    impl LieSystem for Helix {
        fn rhs(
            &mut self,
            _s: f64,
            r: &Matrix3<f64>,
            x: &[f64],
            w: &mut Vector3<f64>,
            dx: &mut [f64],
        ) {
            *w = Vector3::new(3.0, -1.0, 2.0);
            let t = r.column(2);
            dx[0] = t[0];
            dx[1] = t[1];
            dx[2] = t[2];
            dx[3] = -x[3];
        }
    }

    fn run(method: Integrator) -> (Matrix3<f64>, Vec<f64>) {
        let mut ws = IntegratorWorkspace::new(4);
        let mut r = Matrix3::identity();
        let mut x = vec![0.0, 0.0, 0.0, 1.0];
        ws.advance(&method, &mut Helix, 0.0, 1.0, &mut r, &mut x)
            .unwrap();
        (r, x)
    }

    #[test]
    fn every_method_reaches_its_order_on_a_helix() {
        let u = Vector3::new(3.0, -1.0, 2.0);
        let exact_r = so3::exp_matrix(&u);
        let exact_p = so3::left_jacobian(&u) * Vector3::z();
        let err = |m: Integrator| {
            let (r, x) = run(m);
            (r - exact_r).norm()
                + (Vector3::new(x[0], x[1], x[2]) - exact_p).norm()
                + (x[3] - (-1.0f64).exp()).abs()
        };
        for (make, order) in [
            (Integrator::Rk45 { step: 0.0 } as Integrator, 5.0),
            (Integrator::Rk23 { step: 0.0 }, 3.0),
            (Integrator::Rk4 { step: 0.0 }, 4.0),
            (Integrator::AdamsBashforth4 { step: 0.0 }, 4.0),
        ] {
            let with = |h: f64| match make {
                Integrator::Rk45 { .. } => Integrator::Rk45 { step: h },
                Integrator::Rk23 { .. } => Integrator::Rk23 { step: h },
                Integrator::Rk4 { .. } => Integrator::Rk4 { step: h },
                _ => Integrator::AdamsBashforth4 { step: h },
            };
            let (e1, e2) = (err(with(0.02)), err(with(0.01)));
            let observed = (e1 / e2).log2();
            assert!(
                (observed - order).abs() < 0.5,
                "{}: errors {e1:e} {e2:e}, observed order {observed}",
                make.name()
            );
        }
        let e = err(Integrator::adaptive(1e-11, 1e-13));
        assert!(e < 1e-9, "adaptive error {e:e}");
    }

    #[test]
    fn invalid_options_are_errors() {
        assert!(Integrator::Rk45 { step: 0.0 }.validate().is_err());
        assert!(Integrator::Rk23 { step: f64::NAN }.validate().is_err());
        assert!(Integrator::adaptive(-1.0, 1e-9).validate().is_err());
        assert!(Integrator::default().validate().is_ok());
    }
}
