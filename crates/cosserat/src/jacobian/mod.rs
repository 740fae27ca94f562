//! Jacobians and compliance matrices of loaded continuum robots (Rucker & Webster, "Computing
//! Jacobians and Compliance Matrices for Externally Loaded Continuum Robots").
//!
//! * [`model`]: the general model form (eqs. 1–3) as the trait [`RobotModel`]: states y, body
//!   twist ξ(y), `f`, base maps `H`/`h`, distal residual `b`, unknowns `y_u`, actuators `q`, tip
//!   wrench `w`, segments with moving breakpoints and transition maps, and all their partials.
//! * [`Integrator`] ([`crate::integrate`], shared with the rod's shooting solver): fixed-step
//!   RK 4/5 (Dormand–Prince), RK 2/3 (Bogacki–Shampine), Adams–Bashforth 4 and adaptive
//!   Dormand–Prince on SO(3) × ℝᴺ (the paper's Table II), tableaus as data.
//! * `propagation`: one pass of the IVP (eq. 5), optionally with derivative propagation
//!   (eqs. 13–16, transitions included).
//! * [`JacobianSolver`]: the shooting BVP solve (Newton on `b(y_u) = 0` with `B_u` from
//!   propagation or finite differences) and the three methods of [`JacobianMethod`]: BVP finite
//!   differences (eq. 4), IVP finite differences (sec. IV) and derivative propagation (sec. V),
//!   each giving `J^s(s)`, `C^s(s)` (eqs. 8–9) and `∂p/∂q` at the tip and at requested arc lengths.
//! * [`rod`]: the single Kirchhoff rod in this form, with the base pose as actuator, and
//!   [`rod_compliance`].
//! * [`check_model_partials`]: every model partial against central differences.
//!
//! Code map: `model.rs` (trait, partial-derivative holders) → `crate::integrate` (methods,
//! tableaus) → `propagation.rs` (one IVP pass, plain or augmented, segments and transitions) →
//! `solve.rs` (Newton shooting, the three methods) with `fd.rs` (finite-difference twists,
//! eqs. 8–9) → `rod.rs` (the single rod) and `check.rs` (partials against finite differences).
//! Invariants: no I/O; nothing panics on user input (options, actuators, wrench and arc lengths
//! are validated into [`crate::ModelError`]); after the first call of a given shape, the shooting
//! solve and derivative propagation ([`JacobianSolver::jacobian_at_solution_into`]) allocate
//! nothing.
//!
//! Frames and orderings (`CONVENTIONS.md`): `J^s` column i is `(∂g/∂q_i · g⁻¹)^∨` with rows
//! `[v; ω]`, `ω = (∂R/∂q_i Rᵀ)^∨`, `v = ∂p/∂q_i − ω × p`; `C^s` the same with respect to the
//! world-frame tip wrench, columns `f_x, f_y, f_z, l_x, l_y, l_z`.
//!
//! # Example
//! ```
//! use cosserat::jacobian::{rod_compliance, JacobianMethod, JacobianOptions};
//! use cosserat::{CrossSection, Material, Rod, Wrench};
//! use nalgebra::Vector3;
//!
//! let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
//! let ei = rod.stiffness().x;
//! // A tiny tip force: the compliance is Euler–Bernoulli's, ∂p_x/∂f_x = L³/(3EI).
//! let w = Wrench::new(Vector3::new(1e-6, 0.0, 0.0), Vector3::zeros());
//! let r = rod_compliance(&rod, &w, JacobianMethod::DerivativePropagation, &JacobianOptions::default())?;
//! let expected = 0.2f64.powi(3) / (3.0 * ei);
//! assert!((r.tip.position_compliance[(0, 0)] - expected).abs() < 1e-6 * expected);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod check;
mod fd;
pub mod model;
pub(crate) mod propagation;
pub mod rod;
pub(crate) mod rod_pass;
mod solve;
pub mod stability;

pub use crate::integrate::Integrator;
pub use check::{PartialsCheck, check_model_partials};
pub use model::{BasePartials, Partials, Point, RobotModel};
pub use rod::{RodModel, RodStability, rod_compliance};
pub use solve::JacobianSolver;
pub use stability::Stability;

use crate::ModelError;
use crate::solver::NewtonOptions;
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3x6, Matrix6};

/// The three ways of computing `J^s` and `C^s`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianMethod {
    /// Derivative propagation (sec. V): one integration of the IVP augmented with E and V.
    DerivativePropagation,
    /// IVP finite differences (sec. IV): `n_q + 6 + m` perturbed IVPs, then eqs. 8–9.
    IvpFiniteDifferences,
    /// BVP finite differences (eq. 4): the BVP re-solved for each perturbed `q_i` and `w_i`.
    BvpFiniteDifferences,
}

impl JacobianMethod {
    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::DerivativePropagation => "derivative propagation",
            Self::IvpFiniteDifferences => "IVP finite differences",
            Self::BvpFiniteDifferences => "BVP finite differences",
        }
    }
}

/// Forward or central differences.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DifferenceScheme {
    /// `(F(z + Δ) − F(z)) / Δ`: one extra evaluation per parameter (the paper's choice).
    Forward,
    /// `(F(z + Δ) − F(z − Δ)) / 2Δ`: two per parameter, error O(Δ²).
    Central,
}

/// Finite-difference settings: the step of parameter i is `relative_step × scale_i`, with the
/// model's natural scales ([`RobotModel::unknown_scales`] and friends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiniteDifference {
    /// Forward or central.
    pub scheme: DifferenceScheme,
    /// Step relative to each parameter's natural scale.
    pub relative_step: f64,
}

impl FiniteDifference {
    /// Forward differences with relative step 1e-7.
    pub fn forward() -> Self {
        Self {
            scheme: DifferenceScheme::Forward,
            relative_step: 1e-7,
        }
    }

    /// Central differences with relative step 1e-4.
    pub fn central() -> Self {
        Self {
            scheme: DifferenceScheme::Central,
            relative_step: 1e-4,
        }
    }
}

impl Default for FiniteDifference {
    fn default() -> Self {
        Self::central()
    }
}

/// Where the shooting Newton step gets `B_u = ∂b/∂y_u`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShootingJacobian {
    /// Derivative propagation of the `m` unknowns' columns (sec. V).
    Propagation,
    /// Forward differences: `m` extra IVPs per Jacobian (the classic shooting method the paper's
    /// sec. IV cost count assumes).
    FiniteDifference,
}

/// Options of [`JacobianSolver`] and [`rod_compliance`].
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianOptions {
    /// The integrator (default: Dormand–Prince 5 at a fixed 1 mm step).
    pub integrator: Integrator,
    /// Newton options of the shooting BVP solve (default: residual tolerance 1e-12).
    pub newton: NewtonOptions,
    /// Source of `B_u` in the Newton step.
    pub shooting_jacobian: ShootingJacobian,
    /// Finite-difference settings of the two finite-difference methods.
    pub finite_difference: FiniteDifference,
    /// Arc lengths (besides the tip) at which to return `J^s`, `C^s` and `∂p/∂q`.
    pub arc_lengths: Vec<f64>,
}

impl Default for JacobianOptions {
    fn default() -> Self {
        Self {
            integrator: Integrator::default(),
            newton: NewtonOptions {
                residual_tolerance: 1e-12,
                ..NewtonOptions::default()
            },
            shooting_jacobian: ShootingJacobian::Propagation,
            finite_difference: FiniteDifference::default(),
            arc_lengths: Vec::new(),
        }
    }
}

impl JacobianOptions {
    /// Checks every option (integrator steps and tolerances, Newton tolerance, FD step).
    pub fn validate(&self) -> Result<(), ModelError> {
        self.integrator.validate()?;
        let tol = self.newton.residual_tolerance;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(ModelError::InvalidOption {
                name: "newton.residual_tolerance",
                value: tol,
                requirement: "finite and > 0",
            });
        }
        let h = self.finite_difference.relative_step;
        if !(h.is_finite() && h > 0.0 && h < 1.0) {
            return Err(ModelError::InvalidOption {
                name: "finite_difference.relative_step",
                value: h,
                requirement: "finite and in (0, 1)",
            });
        }
        if let Some(s) = self.arc_lengths.iter().find(|s| !s.is_finite()) {
            return Err(ModelError::InvalidOption {
                name: "arc_lengths",
                value: *s,
                requirement: "finite",
            });
        }
        Ok(())
    }
}

/// `J^s`, `C^s` and the point Jacobians at one arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct PointSensitivity {
    /// Arc length s (the tip's is `ℓ(q)`).
    pub s: f64,
    /// The frame `g(s)`, world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Spatial Jacobian `J^s(s)`, 6 × n_q, rows `[v; ω]`.
    pub jacobian: DMatrix<f64>,
    /// Spatial compliance `C^s(s)`, rows `[v; ω]`, columns `f_x … l_z` (world frame).
    pub compliance: Matrix6<f64>,
    /// Point Jacobian `∂p/∂q` (3 × n_q): `v + ω × p` of each column of `J^s`.
    pub position_jacobian: DMatrix<f64>,
    /// `∂p/∂w` (3 × 6): the translational compliance of the point.
    pub position_compliance: Matrix3x6<f64>,
}

impl PointSensitivity {
    /// `[J^s C^s]`, 6 × (n_q + 6): the Jacobian and the compliance side by side, as compared
    /// against a reference in one relative norm.
    pub fn stacked(&self) -> DMatrix<f64> {
        let nq = self.jacobian.ncols();
        let mut m = DMatrix::zeros(6, nq + 6);
        m.columns_mut(0, nq).copy_from(&self.jacobian);
        m.columns_mut(nq, 6).copy_from(&self.compliance);
        m
    }
}

/// What a Jacobian computation cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JacobianStats {
    /// The method used.
    pub method: JacobianMethod,
    /// Plain IVP integrations.
    pub ivp_integrations: usize,
    /// Integrations with derivative propagation.
    pub augmented_integrations: usize,
    /// BVP (shooting) solves.
    pub bvp_solves: usize,
    /// Newton iterations over all BVP solves.
    pub newton_iterations: usize,
    /// Right-hand-side evaluations of the integrator.
    pub rhs_evaluations: usize,
}

/// The Jacobians and compliance matrices of a solved configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianResult {
    /// At the distal end `ℓ(q)`.
    pub tip: PointSensitivity,
    /// At [`JacobianOptions::arc_lengths`], in that order.
    pub samples: Vec<PointSensitivity>,
    /// The solved unknown base states `y_u`.
    pub unknowns: Vec<f64>,
    /// The stability test ([`stability`]), which derivative propagation runs in the same pass;
    /// `None` for the finite-difference methods.
    pub stability: Option<Stability>,
    /// What it cost.
    pub stats: JacobianStats,
}

impl JacobianResult {
    /// An empty result, for the `…_into` methods to fill (they reshape it once, then reuse it).
    pub fn empty() -> Self {
        Self {
            tip: PointSensitivity::empty(),
            samples: Vec::new(),
            unknowns: Vec::new(),
            stability: None,
            stats: JacobianStats {
                method: JacobianMethod::DerivativePropagation,
                ivp_integrations: 0,
                augmented_integrations: 0,
                bvp_solves: 0,
                newton_iterations: 0,
                rhs_evaluations: 0,
            },
        }
    }
}
