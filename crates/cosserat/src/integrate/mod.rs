//! Integrators for ODEs on SO(3) × ℝᴺ, `R′ = R ω̂(s, R, x)`, `x′ = F(s, R, x)`: one
//! implementation for every solver (the rod's shooting solver and the general model form's
//! passes).
//!
//! The robot models' states are a rotation (the backbone frame) and Euclidean vectors (position,
//! model states, and in the Newton and derivative-propagation passes the sensitivities). The
//! rotation is advanced only by exponentials, so `R` stays on SO(3) to rounding, whatever the
//! step.
//!
//! # Runge–Kutta–Munthe-Kaas (RKMK)
//! Within a step from `(R₀, x₀)` the rotation is written in exponential coordinates about the
//! step's start, `R = R₀ exp(θ̂)`; a body-frame rate `R′ = R ω̂` then reads `θ′ = J_r⁻¹(θ) ω`
//! (the right-Jacobian form of `dexp⁻¹`, [`cosserat_lie::so3`]), an ODE on ℝ³ × ℝᴺ which an
//! explicit tableau `(c, A, b)` ([`ButcherTableau`]) integrates from `θ = 0`:
//!
//! `Θᵢ = h Σⱼ aᵢⱼ kθⱼ`, `Xᵢ = x₀ + h Σⱼ aᵢⱼ kxⱼ`, `kθᵢ = J_r⁻¹(Θᵢ) ω(Xᵢ)`,
//! `kxᵢ = F(s₀ + cᵢ h, R₀ exp(Θ̂ᵢ), Xᵢ)`, and `R₁ = R₀ exp(h Σ bᵢ kθᵢ)`, `x₁ = x₀ + h Σ bᵢ kxᵢ`.
//!
//! Munthe-Kaas (BIT 38, 1998; Hairer, Lubich & Wanner, *Geometric Numerical Integration*,
//! §IV.8) shows that the method keeps the tableau's classical order; the full `dexp⁻¹` (closed
//! form, not a truncated commutator series) is used, so no truncation order needs matching.
//!
//! # Lie-group Adams–Bashforth 4
//! On uniform steps h, after three RKMK4 start-up steps:
//! * vector part, the classical AB4: `x₁ = x₀ + h/24 (55 F₀ − 59 F₋₁ + 37 F₋₂ − 9 F₋₃)`;
//! * rotation, a 4th-order Magnus step (Iserles & Nørsett 1999) of the linear ODE
//!   `R′ = R ω̂(s)` along the solution: the body rate on the step is extrapolated by the cubic
//!   through the four past rates `ω₀ … ω₋₃`, evaluated at the two Gauss–Legendre points
//!   `c = ½ ∓ √3/6` (`ω_a`, `ω_b`), and `R₁ = R₀ exp(Ω̂)`,
//!   `Ω = h/2 (ω_a + ω_b) + (√3/12) h² ω_a × ω_b`.
//!
//! Both parts have local error O(h⁵), so the method is 4th order; one right-hand side per step
//! after start-up, and no logarithms (the past rates need no change of coordinates).
//!
//! # Adaptive Dormand–Prince 5(4)
//! RKMK with the Dormand–Prince pair, propagating the 5th-order solution (local extrapolation,
//! Hairer, Nørsett & Wanner I, §II.4) and estimating the error with the embedded 4th-order one;
//! the system defines the error norm (the rod's shooting solver has its own; default the RMS of the
//! components scaled by `atol + rtol |value|`). Steps follow `h ← h · clamp(0.9 e^{−1/5}, 0.2, 5)`
//! (no growth right after a rejection); a step that would leave a sliver (< 1 % of h) before
//! the interval's end is stretched to it; the last stage is the next step's first (FSAL).
//!
//! # Where the steps fall
//! A pass integrates interval by interval, `[s₀, s₁]` between segment ends (where a model's
//! right-hand side may jump): fixed-step methods take `⌈(s₁ − s₀)/step⌉` equal steps and the
//! multistep method starts afresh in every interval; the adaptive step carries over from
//! interval to interval within a pass. The rod's shooting solver marches one uniform grid over
//! the whole rod ([`crate::solver::shooting`]).
//!
//! # Samples never move the steps
//! Arc lengths requested inside an interval (`IntegratorWorkspace::advance_sampled`) are not
//! interval ends: the steps are those of the same interval without them, so the state at the
//! interval's end (the tip) is the same bit for bit whether or not samples were asked for.
//! * Adaptive Dormand–Prince: the state at a sample is the continuous extension of the step
//!   that contains it ([`DORMAND_PRINCE_45_DENSE`], order 4: local error O(h⁵), globally as
//!   accurate as the steps' ends), on the group as RKMK: `θ(σ) = h Σ wᵢ(σ) kθᵢ` from the
//!   step's stage increments `kθᵢ = J_r⁻¹(Θᵢ) ωᵢ`, `R(σ) = R₀ exp(θ̂(σ))` (on SO(3) to
//!   rounding), `x(σ) = x₀ + h Σ wᵢ(σ) kxᵢ`. No extra right-hand-side evaluations.
//! * Fixed steps: a partial step of the same tableau from the grid point before the sample
//!   (RKMK4 for Adams–Bashforth 4), off the march: the method's own order, one step's
//!   evaluations per sample.

mod tableau;

pub use tableau::{
    ADAMS_BASHFORTH_4, BOGACKI_SHAMPINE_32, ButcherTableau, DORMAND_PRINCE_45,
    DORMAND_PRINCE_45_DENSE, DORMAND_PRINCE_45_EMBEDDED, RK4, dormand_prince_45_dense_weights,
};

use crate::ModelError;
use cosserat_lie::so3;
use nalgebra::{Matrix3, Vector3};

/// The integration method and its step (arc length, m) or tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Dormand–Prince 5(4) at a fixed step, 5th-order weights (the Jacobian paper's "RK 4/5").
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
    /// Lie-group Adams–Bashforth 4 at a fixed step, started by classical RK4 (the paper's
    /// "AB 4").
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

    /// The smallest fixed step [`Self::validate`] accepts (m): 1 µm, a million steps per metre
    /// of robot in every pass. A finer step is not a resolution anyone needs but a run of hours
    /// (a step of 1e-300 would even overflow the step count).
    pub const MIN_FIXED_STEP: f64 = 1e-6;

    /// Checks the options: fixed steps finite and ≥ [`Self::MIN_FIXED_STEP`], tolerances finite
    /// and > 0, step limit ≥ 1.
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
                if !(step.is_finite() && step >= Self::MIN_FIXED_STEP) {
                    return bad(
                        "integrator step",
                        step,
                        "finite and ≥ 1e-6 m (MIN_FIXED_STEP: a finer step means ≥ 10⁶ steps per metre and pass)",
                    );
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

/// The error estimate of one adaptive step, handed to [`LieSystem::error_norm`].
pub(crate) struct StepError<'a> {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// The step's rotation increment θ (`R₁ = R₀ exp(θ̂)`).
    pub theta: &'a Vector3<f64>,
    /// The error estimate of θ.
    pub theta_err: &'a Vector3<f64>,
    /// The Euclidean state at the step's start and end.
    pub x0: &'a [f64],
    /// The Euclidean state at the step's end.
    pub x1: &'a [f64],
    /// The error estimate of the Euclidean state.
    pub x_err: &'a [f64],
}

impl StepError<'_> {
    /// The RMS over θ (scale `atol + rtol`, 1 rad) and every component of x (scale
    /// `atol + rtol max(|x₀|, |x₁|)`).
    pub(crate) fn rms(&self) -> f64 {
        let sc = self.atol + self.rtol;
        let mut sum: f64 = self.theta_err.iter().map(|e| (e / sc).powi(2)).sum();
        for ((e, a), b) in self.x_err.iter().zip(self.x0).zip(self.x1) {
            let sc = self.atol + self.rtol * a.abs().max(b.abs());
            sum += (e / sc).powi(2);
        }
        (sum / (self.x_err.len() + 3) as f64).sqrt()
    }

    /// The norm every solver's adaptive integration uses (the one meaning of `--tolerance`):
    /// the max over the rotation increment θ (scale 1 rad) and the first `scales.len()`
    /// components of x, each error divided by `atol · scale + rtol · max(|x₀|, |x₁|)`; the
    /// components after them (sensitivities, a visitor's extra states) do not choose the
    /// steps. NaN if any error is not finite.
    pub(crate) fn scaled_max(&self, scales: &[f64]) -> f64 {
        let mut norm = 0.0f64;
        for i in 0..3 {
            let v = self.theta_err[i].abs() / (self.atol + self.rtol * self.theta[i].abs());
            if v.is_nan() {
                return f64::NAN;
            }
            norm = norm.max(v);
        }
        for (i, &scale) in scales.iter().enumerate() {
            let w = self.atol * scale + self.rtol * self.x0[i].abs().max(self.x1[i].abs());
            let v = self.x_err[i].abs() / w;
            if v.is_nan() {
                return f64::NAN;
            }
            norm = norm.max(v);
        }
        norm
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

    /// The scaled norm of an adaptive step's error estimate (≤ 1 accepts; default
    /// [`StepError::rms`]). A NaN is a failure of the integration.
    fn error_norm(&self, e: &StepError<'_>) -> f64 {
        e.rms()
    }
}

/// Why an integration failed ([`IntegrationFailure::reason`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationFailureReason {
    /// The state (or an adaptive step's error estimate) became NaN or infinite.
    NonFinite,
    /// The adaptive integrator took its step limit without reaching the interval's end.
    StepLimit {
        /// The limit (steps per interval, accepted and rejected).
        max_steps: usize,
    },
    /// A fixed step would need more than 10⁷ steps over one interval (a robot
    /// kilometres long).
    TooManyFixedSteps {
        /// The steps the interval would need.
        steps: f64,
    },
    /// The adaptive step fell below its floor `1e-14 · max(interval, |s₁|)` (m): the error
    /// control cannot be met at the rounding level, e.g. near a singularity of the ODE.
    StepUnderflow {
        /// The step the controller proposed (m).
        step: f64,
        /// The floor it fell below (m).
        min_step: f64,
    },
}

impl std::fmt::Display for IntegrationFailureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::NonFinite => f.write_str("the state became non-finite"),
            Self::TooManyFixedSteps { steps } => write!(
                f,
                "the fixed step needs {steps:.3e} steps over the interval, more than \
                 {MAX_FIXED_STEPS}"
            ),
            Self::StepLimit { max_steps } => {
                write!(
                    f,
                    "the adaptive step limit of {max_steps} steps was reached"
                )
            }
            Self::StepUnderflow { step, min_step } => write!(
                f,
                "the adaptive step {step:.3e} m fell below its floor {min_step:.3e} m"
            ),
        }
    }
}

/// An integration that failed: where and why. `s` is the last arc length the adaptive
/// integrator accepted; for a fixed-step pass, the end of the step whose frame (rotation or
/// position) became non-finite, or the end of the interval at which another state was found
/// non-finite (the whole state is checked once per interval).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("integration failed at s = {s:.6e} m: {reason}")]
pub struct IntegrationFailure {
    /// Arc length (m) at which the integration failed.
    pub s: f64,
    /// Why it failed.
    pub reason: IntegrationFailureReason,
}

impl IntegrationFailure {
    /// A non-finite state at `s`.
    pub(crate) fn non_finite(s: f64) -> Self {
        Self {
            s,
            reason: IntegrationFailureReason::NonFinite,
        }
    }
}

const MAX_STAGES: usize = 7;

/// Reusable buffers of the integrators for systems of up to one size.
#[derive(Clone, Debug)]
pub(crate) struct IntegratorWorkspace {
    n: usize,
    /// Stage rates `kx_i`, one after another.
    k_x: Vec<f64>,
    k_theta: [Vector3<f64>; MAX_STAGES],
    /// The raw body rate ω of the last stage of the last Runge–Kutta step (at the new point
    /// for a first-same-as-last tableau).
    omega_last: Vector3<f64>,
    x_stage: Vec<f64>,
    x_err: Vec<f64>,
    x_new: Vec<f64>,
    /// Adams–Bashforth history, a ring of raw rates (`hist_head` newest, `hist_len` filled).
    hist_dx: Vec<f64>,
    hist_omega: [Vector3<f64>; 4],
    hist_len: usize,
    hist_head: usize,
    /// Cubic extrapolation weights at the two Gauss points.
    gauss: [[f64; 4]; 2],
    /// Right-hand-side evaluations since creation.
    pub(crate) rhs_evaluations: usize,
    /// Accepted steps since creation.
    pub(crate) steps: usize,
    /// The adaptive step proposed last (the first guess of the next interval; 0: none).
    last_adaptive_step: f64,
    /// The states at the points of the last [`Self::advance_sampled`], one after another
    /// (`n` each), and their rotations.
    sample_x: Vec<f64>,
    sample_r: Vec<Matrix3<f64>>,
}

impl IntegratorWorkspace {
    pub(crate) fn new(n: usize) -> Self {
        let r = 3f64.sqrt() / 6.0;
        Self {
            n,
            k_x: vec![0.0; MAX_STAGES * n],
            k_theta: [Vector3::zeros(); MAX_STAGES],
            omega_last: Vector3::zeros(),
            x_stage: vec![0.0; n],
            x_err: vec![0.0; n],
            x_new: vec![0.0; n],
            hist_dx: vec![0.0; 4 * n],
            hist_omega: [Vector3::zeros(); 4],
            hist_len: 0,
            hist_head: 0,
            gauss: [
                tableau::extrapolation_weights(0.5 - r),
                tableau::extrapolation_weights(0.5 + r),
            ],
            rhs_evaluations: 0,
            steps: 0,
            last_adaptive_step: 0.0,
            sample_x: Vec::new(),
            sample_r: Vec::new(),
        }
    }

    /// Forgets the adaptive step carried from interval to interval, so that a pass depends on
    /// its inputs only (not on the passes before it).
    pub(crate) fn reset_adaptive_step(&mut self) {
        self.last_adaptive_step = 0.0;
    }

    /// Sets the system dimension to `n` (no allocation unless it exceeds every earlier one).
    pub(crate) fn resize(&mut self, n: usize) {
        if n != self.n {
            self.n = n;
            self.k_x.resize(MAX_STAGES * n, 0.0);
            self.x_stage.resize(n, 0.0);
            self.x_err.resize(n, 0.0);
            self.x_new.resize(n, 0.0);
            self.hist_dx.resize(4 * n, 0.0);
            self.hist_len = 0;
        }
    }

    /// The Euclidean state at the end of the last [`Self::rk_step`].
    pub(crate) fn new_state(&self) -> &[f64] {
        &self.x_new
    }

    /// One explicit RKMK step of `tab` (its first `stages` stages) of size h from `(s, R, x)`:
    /// returns the new rotation and the step's θ; the new Euclidean state is in
    /// [`Self::new_state`]. With `first_ready`, stage 0 (the rate at `(s, R, x)`) is already in
    /// place (`k_x[..n]`, `k_theta[0]`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rk_step<Y: LieSystem + ?Sized, const S: usize>(
        &mut self,
        sys: &mut Y,
        tab: &ButcherTableau<S>,
        stages: usize,
        first_ready: bool,
        s: f64,
        h: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let n = self.n;
        debug_assert_eq!(x.len(), n);
        let mut omega = Vector3::zeros();
        for i in 0..stages {
            if i == 0 {
                if !first_ready {
                    sys.rhs(s, rotation, x, &mut omega, &mut self.k_x[..n]);
                    self.rhs_evaluations += 1;
                    self.k_theta[0] = omega;
                    self.omega_last = omega;
                }
                continue;
            }
            let (theta, any) = weighted_sum(
                &mut self.x_stage,
                x,
                h,
                &tab.a[i][..i],
                &self.k_x,
                &self.k_theta,
            );
            let r_stage = rotation * so3::exp_matrix(&theta);
            let x_in: &[f64] = if any { &self.x_stage } else { x };
            let k = &mut self.k_x[i * n..(i + 1) * n];
            sys.rhs(s + tab.c[i] * h, &r_stage, x_in, &mut omega, k);
            self.rhs_evaluations += 1;
            self.k_theta[i] = so3::right_jacobian_inverse(&theta) * omega;
            self.omega_last = omega;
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
        (rotation * so3::exp_matrix(&theta), theta)
    }

    /// The embedded error estimate `h Σ (bᵢ − b̂ᵢ) kᵢ` of the last [`Self::rk_step`]: θ's is
    /// returned, x's is left in `x_err`.
    fn embedded_error<const S: usize>(
        &mut self,
        tab: &ButcherTableau<S>,
        stages: usize,
        h: f64,
    ) -> Vector3<f64> {
        let n = self.n;
        let mut theta_err = Vector3::zeros();
        self.x_err.fill(0.0);
        if let Some(be) = tab.b_embedded {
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
        theta_err
    }

    /// Starts a new Adams–Bashforth march: the next three [`Self::ab4_step`]s are RKMK4
    /// start-up steps.
    pub(crate) fn ab4_restart(&mut self) {
        self.hist_len = 0;
    }

    /// One step of the Lie-group Adams–Bashforth 4 of size h from `(s, R, x)`, in place. The
    /// history holds the rates of the march's earlier steps, which must have had the same h.
    pub(crate) fn ab4_step<Y: LieSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        s: f64,
        h: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) {
        let n = self.n;
        let now = (self.hist_head + 1) % 4;
        let mut omega = Vector3::zeros();
        sys.rhs(
            s,
            rotation,
            x,
            &mut omega,
            &mut self.hist_dx[now * n..(now + 1) * n],
        );
        self.rhs_evaluations += 1;
        self.hist_omega[now] = omega;
        self.hist_head = now;
        self.hist_len = (self.hist_len + 1).min(4);
        if self.hist_len < 4 {
            // Start-up: RKMK4, whose first stage is the rate just stored.
            self.k_x[..n].copy_from_slice(&self.hist_dx[now * n..(now + 1) * n]);
            self.k_theta[0] = omega;
            let (r_new, _) = self.rk_step(sys, &RK4, 4, true, s, h, rotation, x);
            *rotation = r_new;
            x.copy_from_slice(&self.x_new);
        } else {
            let slot = |j: usize| (now + 4 - j) % 4;
            let c = ADAMS_BASHFORTH_4.map(|b| h * b);
            let d = |j: usize| {
                let i = slot(j);
                &self.hist_dx[i * n..(i + 1) * n]
            };
            let (d0, d1, d2, d3) = (d(0), d(1), d(2), d(3));
            for i in 0..n {
                x[i] += c[0] * d0[i] + c[1] * d1[i] + c[2] * d2[i] + c[3] * d3[i];
            }
            let mut wa = Vector3::zeros();
            let mut wb = Vector3::zeros();
            for j in 0..4 {
                let w = &self.hist_omega[slot(j)];
                wa += w * self.gauss[0][j];
                wb += w * self.gauss[1][j];
            }
            let omega_step = (wa + wb) * (0.5 * h) + wa.cross(&wb) * (3f64.sqrt() / 12.0 * h * h);
            *rotation *= so3::exp_matrix(&omega_step);
        }
        self.steps += 1;
    }

    /// Integrates from `s0` to `s1` (> s0), updating `rotation` and `x` in place (see the
    /// module docs for where the steps fall).
    pub(crate) fn advance<Y: LieSystem + ?Sized>(
        &mut self,
        method: &Integrator,
        sys: &mut Y,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
    ) -> Result<(), IntegrationFailure> {
        self.advance_sampled(method, sys, s0, s1, rotation, x, &[])
    }

    /// [`Self::advance`] that also gives the state at each of `points` (ascending, in
    /// `[s0, s1]`), read back by [`Self::sampled`], without changing the steps: the end state
    /// is the one of [`Self::advance`] bit for bit (module docs, "Samples never move the
    /// steps"). A point at the start (end) of a step gets that point's state exactly.
    /// Allocation-free once the sample buffers have held as many points of this dimension.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn advance_sampled<Y: LieSystem + ?Sized>(
        &mut self,
        method: &Integrator,
        sys: &mut Y,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
        points: &[f64],
    ) -> Result<(), IntegrationFailure> {
        let n = self.n;
        debug_assert_eq!(x.len(), n);
        debug_assert!(points.windows(2).all(|p| p[0] <= p[1]));
        self.sample_x.resize(points.len() * n, 0.0);
        self.sample_r.resize(points.len(), Matrix3::identity());
        if s1 - s0 <= 0.0 {
            self.sample_rest(0, rotation, x);
            return Ok(());
        }
        let result = match *method {
            Integrator::Rk45 { step } => {
                self.fixed_rk(sys, &DORMAND_PRINCE_45, step, s0, s1, rotation, x, points)
            }
            Integrator::Rk23 { step } => {
                self.fixed_rk(sys, &BOGACKI_SHAMPINE_32, step, s0, s1, rotation, x, points)
            }
            Integrator::Rk4 { step } => self.fixed_rk(sys, &RK4, step, s0, s1, rotation, x, points),
            Integrator::AdamsBashforth4 { step } => {
                let steps = step_count(s0, s1 - s0, step)?;
                let h = (s1 - s0) / steps as f64;
                self.ab4_restart();
                let mut next = 0;
                for k in 0..steps {
                    let s = s0 + k as f64 * h;
                    let s_new = if k + 1 == steps { s1 } else { s + h };
                    next = self.partial_steps(sys, &RK4, 4, s, s_new, rotation, x, points, next);
                    self.ab4_step(sys, s, h, rotation, x);
                    finite_frame(s_new, rotation, x)?;
                    sys.accepted(s_new, rotation, x);
                }
                self.sample_rest(next, rotation, x);
                finite(s1, rotation, x)
            }
            Integrator::AdaptiveDormandPrince {
                relative_tolerance,
                absolute_tolerance,
                max_steps,
            } => self.adaptive(
                sys,
                (relative_tolerance, absolute_tolerance),
                max_steps,
                (s0, s1),
                rotation,
                x,
                points,
            ),
        };
        result?;
        // A sample between steps is not checked by the march (a visitor's states are not in
        // the error norm): every one, here.
        for (k, &p) in points.iter().enumerate() {
            let (r, xs) = self.sampled(k);
            finite(p, r, xs)?;
        }
        Ok(())
    }

    /// The state at point `k` of the last [`Self::advance_sampled`]: rotation and Euclidean
    /// part.
    pub(crate) fn sampled(&self, k: usize) -> (&Matrix3<f64>, &[f64]) {
        let n = self.n;
        (&self.sample_r[k], &self.sample_x[k * n..(k + 1) * n])
    }

    /// Sample `k` := the state `(rotation, x)`.
    fn sample_here(&mut self, k: usize, rotation: &Matrix3<f64>, x: &[f64]) {
        let n = self.n;
        self.sample_r[k] = *rotation;
        self.sample_x[k * n..(k + 1) * n].copy_from_slice(x);
    }

    /// The samples from `k` on := the state `(rotation, x)` (the interval's end).
    fn sample_rest(&mut self, k: usize, rotation: &Matrix3<f64>, x: &[f64]) {
        for j in k..self.sample_r.len() {
            self.sample_here(j, rotation, x);
        }
    }

    /// The samples `next, …` that lie before `s_new` (the end of the fixed step from `s`), by
    /// partial steps of `tab` from `(s, R, x)` (a sample at s is that state); returns the first
    /// sample not taken.
    #[allow(clippy::too_many_arguments)]
    fn partial_steps<Y: LieSystem + ?Sized, const S: usize>(
        &mut self,
        sys: &mut Y,
        tab: &ButcherTableau<S>,
        stages: usize,
        s: f64,
        s_new: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        points: &[f64],
        mut next: usize,
    ) -> usize {
        let n = self.n;
        while next < points.len() && points[next] < s_new {
            let d = points[next] - s;
            if d > 0.0 {
                let (r, _) = self.rk_step(sys, tab, stages, false, s, d, rotation, x);
                self.sample_r[next] = r;
                self.sample_x[next * n..(next + 1) * n].copy_from_slice(&self.x_new);
            } else {
                self.sample_here(next, rotation, x);
            }
            next += 1;
        }
        next
    }

    /// Sample `k` at `s₀ + σh` inside the accepted adaptive step of size h from `(R₀, x₀)`,
    /// whose stages are in `k_x`, `k_theta` (before the first-same-as-last shift): the
    /// continuous extension ([`DORMAND_PRINCE_45_DENSE`]) in the step's exponential
    /// coordinates.
    fn dense_sample(&mut self, k: usize, sigma: f64, h: f64, r0: &Matrix3<f64>, x0: &[f64]) {
        let n = self.n;
        let w = dormand_prince_45_dense_weights(sigma);
        let out = &mut self.sample_x[k * n..(k + 1) * n];
        let (theta, any) = weighted_sum(out, x0, h, &w, &self.k_x, &self.k_theta);
        if any {
            self.sample_r[k] = r0 * so3::exp_matrix(&theta);
        } else {
            self.sample_here(k, r0, x0);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn fixed_rk<Y: LieSystem + ?Sized, const S: usize>(
        &mut self,
        sys: &mut Y,
        tab: &ButcherTableau<S>,
        step: f64,
        s0: f64,
        s1: f64,
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
        points: &[f64],
    ) -> Result<(), IntegrationFailure> {
        let steps = step_count(s0, s1 - s0, step)?;
        let h = (s1 - s0) / steps as f64;
        let stages = tab.fixed_step_stages();
        let mut next = 0;
        for k in 0..steps {
            let s = s0 + k as f64 * h;
            let s_new = if k + 1 == steps { s1 } else { s + h };
            next = self.partial_steps(sys, tab, stages, s, s_new, rotation, x, points, next);
            let (r_new, _) = self.rk_step(sys, tab, stages, false, s, h, rotation, x);
            *rotation = r_new;
            x.copy_from_slice(&self.x_new);
            self.steps += 1;
            finite_frame(s_new, rotation, x)?;
            sys.accepted(s_new, rotation, x);
        }
        self.sample_rest(next, rotation, x);
        finite(s1, rotation, x)
    }

    #[allow(clippy::too_many_arguments)]
    fn adaptive<Y: LieSystem + ?Sized>(
        &mut self,
        sys: &mut Y,
        (rtol, atol): (f64, f64),
        max_steps: usize,
        (s0, s1): (f64, f64),
        rotation: &mut Matrix3<f64>,
        x: &mut [f64],
        points: &[f64],
    ) -> Result<(), IntegrationFailure> {
        let tab = &DORMAND_PRINCE_45;
        let n = self.n;
        let length = s1 - s0;
        let h_min = 1e-14 * length.max(s1.abs());
        let mut h = if self.last_adaptive_step > 0.0 {
            self.last_adaptive_step
        } else {
            length * rtol.powf(0.2)
        }
        .min(length);
        let mut s = s0;
        let mut taken = 0;
        let mut first_ready = false;
        let mut rejected_last = false;
        let mut next = 0;
        while s < s1 {
            if taken >= max_steps {
                return Err(IntegrationFailure {
                    s,
                    reason: IntegrationFailureReason::StepLimit { max_steps },
                });
            }
            if h < h_min {
                return Err(IntegrationFailure {
                    s,
                    reason: IntegrationFailureReason::StepUnderflow {
                        step: h,
                        min_step: h_min,
                    },
                });
            }
            let remaining = s1 - s;
            // Stretch a step that would leave a sliver (< 1 % of h) before the end.
            let (h_try, lands) = if h >= 0.99 * remaining {
                (remaining, true)
            } else {
                (h, false)
            };
            let (r_new, theta) = self.rk_step(sys, tab, 7, first_ready, s, h_try, rotation, x);
            first_ready = true;
            let theta_err = self.embedded_error(tab, 7, h_try);
            let e = sys.error_norm(&StepError {
                rtol,
                atol,
                theta: &theta,
                theta_err: &theta_err,
                x0: x,
                x1: &self.x_new,
                x_err: &self.x_err,
            });
            if !e.is_finite() {
                // The trial step from s produced it; s is the last point reached.
                return Err(IntegrationFailure::non_finite(s));
            }
            taken += 1;
            if e <= 1.0 {
                let s_new = if lands { s1 } else { s + h_try };
                // The samples inside the step, from its continuous extension (before the
                // state and the first stage move on).
                while next < points.len() && points[next] < s_new {
                    let sigma = ((points[next] - s) / h_try).clamp(0.0, 1.0);
                    self.dense_sample(next, sigma, h_try, rotation, x);
                    next += 1;
                }
                s = s_new;
                *rotation = r_new;
                x.copy_from_slice(&self.x_new);
                // First same as last: the last stage is the rate at the new point.
                self.k_x.copy_within(6 * n..7 * n, 0);
                self.k_theta[0] = self.omega_last;
                self.steps += 1;
                sys.accepted(s, rotation, x);
                let grow = if e == 0.0 {
                    5.0
                } else {
                    (0.9 * e.powf(-0.2)).clamp(0.2, 5.0)
                };
                let grow = if rejected_last { grow.min(1.0) } else { grow };
                // Keep the controller's proposal when the step was clipped to the end.
                h = if lands {
                    h.max(h_try * grow)
                } else {
                    h_try * grow
                };
                rejected_last = false;
            } else {
                h = h_try * (0.9 * e.powf(-0.2)).clamp(0.2, 1.0);
                rejected_last = true;
            }
        }
        self.last_adaptive_step = h;
        self.sample_rest(next, rotation, x);
        finite(s1, rotation, x)
    }
}

/// Equal steps no longer than `step` over `length` (at least one), or the step limit failure
/// beyond [`MAX_FIXED_STEPS`] (a robot kilometres long, or a step of nanometres).
pub(crate) fn step_count(s0: f64, length: f64, step: f64) -> Result<usize, IntegrationFailure> {
    let n = ((length / step) * (1.0 - 1e-12)).ceil().max(1.0);
    if n.is_finite() && n <= MAX_FIXED_STEPS as f64 {
        Ok(n as usize)
    } else {
        Err(IntegrationFailure {
            s: s0,
            reason: IntegrationFailureReason::TooManyFixedSteps { steps: n },
        })
    }
}

/// The most steps a fixed-step method takes over one interval.
pub(crate) const MAX_FIXED_STEPS: usize = 10_000_000;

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

/// `Ok` if the frame — the rotation and the first three states (the position, in every system
/// here) — is finite at `s`: the check after every fixed step, which locates a failure at the
/// step that produced it. The whole state is checked at the end of each interval ([`finite`]);
/// a non-finite model state reaches the frame within a step, since the frame's rates are
/// the model's curvature.
#[inline(always)]
#[allow(clippy::eq_op)] // `v − v` is the probe: 0 for finite v, NaN otherwise.
pub(crate) fn finite_frame(
    s: f64,
    rotation: &Matrix3<f64>,
    x: &[f64],
) -> Result<(), IntegrationFailure> {
    let probe = rotation
        .as_slice()
        .iter()
        .chain(&x[..x.len().min(3)])
        .fold(0.0, |acc, v| acc + (v - v));
    if probe == 0.0 {
        Ok(())
    } else {
        Err(IntegrationFailure::non_finite(s))
    }
}

/// `Ok` if the rotation and the state are finite at `s`. Branch-free and in four independent
/// lanes (`v − v` is NaN exactly for a non-finite v, 0 otherwise), so it vectorises.
#[inline]
#[allow(clippy::eq_op)] // `v − v` is the probe: 0 for finite v, NaN otherwise.
pub(crate) fn finite(s: f64, rotation: &Matrix3<f64>, x: &[f64]) -> Result<(), IntegrationFailure> {
    let mut lanes = [0.0f64; 4];
    let mut add = |v: &[f64]| {
        let chunks = v.chunks_exact(4);
        let tail = chunks.remainder();
        for c in chunks {
            for k in 0..4 {
                lanes[k] += c[k] - c[k];
            }
        }
        for (k, t) in tail.iter().enumerate() {
            lanes[k] += t - t;
        }
    };
    add(rotation.as_slice());
    add(x);
    if lanes.iter().sum::<f64>() == 0.0 {
        Ok(())
    } else {
        Err(IntegrationFailure::non_finite(s))
    }
}

#[cfg(test)]
mod tests;
