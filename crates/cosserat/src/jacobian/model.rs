//! The general model form of the Jacobian paper (eqs. 1–3), as a trait a robot model implements.
//!
//! ```text
//! g′ = g ξ̂(y),          y′ = f(s, y, g, q, w)                 (eq. 1)
//! g(s₀) = H(y_u, q, w),  y(s₀) = h(y_u, q, w)                  (eq. 2)
//! b(y(ℓ), g(ℓ), q, w) = 0                                      (eq. 3)
//! ```
//!
//! generalised to several segments `[s_k, s_{k+1}]` along s (breakpoints that may move with the
//! actuators `q`), each with its own `f`, and transition maps `y⁺ = f_t(y⁻, g, q, w)` at the
//! interior breakpoints (the concentric-tube robot's tube ends and curvature steps). A model may
//! keep states that are inactive in a segment constant there (zero rows of `f`). That is also how
//! conditions at interior points enter `b`, which is evaluated at `ℓ` only: the concentric-tube
//! robot's `u_{i,z}(ℓ_i) = u*_{i,z}` at the end `ℓ_i` of tube i reads a `u_{i,z}` that is frozen
//! past `ℓ_i` — and the moving-transition rule of derivative propagation then gives the
//! sensitivity of `u_{i,z}(ℓ_i(q))` exactly.
//!
//! The trait is object safe (`&dyn RobotModel` works wherever a model is taken).
//!
//! Conventions of every partial derivative here:
//! * a derivative *with respect to the pose* `g` is taken along a **spatial** (world-frame)
//!   perturbation `g ↦ exp(ε Ê) g`, `E = [v; ω]` linear first: it is the paper's
//!   `∂(·)/∂vec(g) · vec(Ê g)` of eqs. 14–15 written as a matrix with 6 columns;
//! * the wrench `w = [f; l]` is world-frame, force first (`CONVENTIONS.md`);
//! * all buffers handed to the model are zeroed first, so a model writes only its non-zeros.
//!
//! The body twist `ξ` depends on `y` only (the paper's form); the model gives `∂ξ/∂y` as a 6 × n
//! matrix with rows `[v; ω]`.

use crate::{ModelError, Wrench};
use cosserat_lie::Twist;
use nalgebra::{DMatrix, IsometryMatrix3};

/// Where the model is evaluated: segment, arc length, state, pose, actuators, tip wrench.
#[derive(Clone, Copy, Debug)]
pub struct Point<'a> {
    /// Index of the segment (0-based) whose equations apply.
    pub segment: usize,
    /// Arc length s.
    pub s: f64,
    /// The state y (length [`RobotModel::state_dim`]).
    pub state: &'a [f64],
    /// The backbone frame `g(s)`, world frame.
    pub world_from_body: &'a IsometryMatrix3<f64>,
    /// The actuator values q.
    pub actuators: &'a [f64],
    /// The tip wrench w (world frame).
    pub wrench: &'a Wrench,
}

/// Partial derivatives of a vector function `F(y, g, q, w)` with `rows` components.
#[derive(Clone, Debug, PartialEq)]
pub struct Partials {
    /// `∂F/∂y`, rows × n.
    pub wrt_state: DMatrix<f64>,
    /// `∂F/∂g` along spatial twists `[v; ω]`, rows × 6.
    pub wrt_pose: DMatrix<f64>,
    /// `∂F/∂q`, rows × n_q.
    pub wrt_actuators: DMatrix<f64>,
    /// `∂F/∂w`, rows × 6, columns `f_x … l_z`.
    pub wrt_wrench: DMatrix<f64>,
}

impl Partials {
    /// Zero partials of a function with `rows` components for a model with `n` states and `nq`
    /// actuators.
    pub fn zeros(rows: usize, n: usize, nq: usize) -> Self {
        Self {
            wrt_state: DMatrix::zeros(rows, n),
            wrt_pose: DMatrix::zeros(rows, 6),
            wrt_actuators: DMatrix::zeros(rows, nq),
            wrt_wrench: DMatrix::zeros(rows, 6),
        }
    }

    /// Sets every entry to zero.
    pub fn clear(&mut self) {
        self.wrt_state.as_mut_slice().fill(0.0);
        self.wrt_pose.as_mut_slice().fill(0.0);
        self.wrt_actuators.as_mut_slice().fill(0.0);
        self.wrt_wrench.as_mut_slice().fill(0.0);
    }
}

/// Partial derivatives of the base conditions (eq. 2): `H` (pose, spatial, rows `[v; ω]`) and
/// `h` (the initial state, n rows), each with respect to `y_u`, `q` and `w`.
#[derive(Clone, Debug, PartialEq)]
pub struct BasePartials {
    /// `(∂H/∂y_u · H⁻¹)^∨`, 6 × m.
    pub pose_wrt_unknowns: DMatrix<f64>,
    /// `(∂H/∂q · H⁻¹)^∨`, 6 × n_q.
    pub pose_wrt_actuators: DMatrix<f64>,
    /// `(∂H/∂w · H⁻¹)^∨`, 6 × 6.
    pub pose_wrt_wrench: DMatrix<f64>,
    /// `∂h/∂y_u`, n × m.
    pub state_wrt_unknowns: DMatrix<f64>,
    /// `∂h/∂q`, n × n_q.
    pub state_wrt_actuators: DMatrix<f64>,
    /// `∂h/∂w`, n × 6.
    pub state_wrt_wrench: DMatrix<f64>,
}

impl BasePartials {
    /// Zero partials for a model with `n` states, `m` unknowns and `nq` actuators.
    pub fn zeros(n: usize, m: usize, nq: usize) -> Self {
        Self {
            pose_wrt_unknowns: DMatrix::zeros(6, m),
            pose_wrt_actuators: DMatrix::zeros(6, nq),
            pose_wrt_wrench: DMatrix::zeros(6, 6),
            state_wrt_unknowns: DMatrix::zeros(n, m),
            state_wrt_actuators: DMatrix::zeros(n, nq),
            state_wrt_wrench: DMatrix::zeros(n, 6),
        }
    }

    /// Sets every entry to zero.
    pub fn clear(&mut self) {
        for m in [
            &mut self.pose_wrt_unknowns,
            &mut self.pose_wrt_actuators,
            &mut self.pose_wrt_wrench,
            &mut self.state_wrt_unknowns,
            &mut self.state_wrt_actuators,
            &mut self.state_wrt_wrench,
        ] {
            m.as_mut_slice().fill(0.0);
        }
    }
}

/// A continuum-robot model in the general form of the Jacobian paper (eqs. 1–3).
///
/// Sizes: `n` states y, `m` unknown base states y_u (and as many distal residuals b), `n_q`
/// actuators q; the wrench w always has 6 components. The parameter vector of the IVP
/// sensitivities is ordered as the paper's `E = [E_q E_w E_u]`: `z = (q, w, y_u)`.
///
/// Every partial derivative is checked against finite differences by
/// [`crate::jacobian::check_model_partials`].
pub trait RobotModel {
    /// n: number of states y.
    fn state_dim(&self) -> usize;

    /// m: number of unknown base states y_u (= number of distal residuals b).
    fn unknown_dim(&self) -> usize;

    /// n_q: number of actuators q.
    fn actuator_dim(&self) -> usize;

    /// The breakpoints `s₀ < s₁ < … < s_K` for actuators `q` (segment k is `[s_k, s_{k+1}]`;
    /// `s_K = ℓ` is the distal end), written into `out` (cleared first). An invalid `q` is an
    /// error, not a panic.
    fn breakpoints(&self, actuators: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError>;

    /// `∂s_k/∂q` of breakpoint k, written into `gradient` (length n_q, zeroed first). The
    /// default leaves it zero: breakpoints that do not move.
    ///
    /// Meaning of a moving breakpoint in derivative propagation: k = 0 moves the base (the pose
    /// there is still `H`, so the rod ahead of a fixed s shortens or lengthens); an interior k
    /// moves a transition (the paper's moving-transition rule); k = K moves the distal end, where
    /// `b` is evaluated, and the *tip* sensitivity is then that of `g(ℓ(q))`. Sensitivities at
    /// requested arc lengths are always at fixed s.
    fn breakpoint_gradient(&self, k: usize, actuators: &[f64], gradient: &mut [f64]) {
        let _ = (k, actuators, gradient);
    }

    /// The body twist `ξ(y)` of segment `segment` (`g′ = g ξ̂`).
    fn body_twist(&self, segment: usize, state: &[f64]) -> Twist;

    /// `∂ξ/∂y`, 6 × n with rows `[v; ω]` (zeroed first).
    fn body_twist_jacobian(&self, segment: usize, state: &[f64], out: &mut DMatrix<f64>);

    /// The base pose `g(s₀) = H(y_u, q, w)`.
    fn base_pose(
        &self,
        unknowns: &[f64],
        actuators: &[f64],
        wrench: &Wrench,
    ) -> IsometryMatrix3<f64>;

    /// The initial state `y(s₀) = h(y_u, q, w)` (all n components; the unknown ones are
    /// typically copied from `y_u`).
    fn base_state(&self, unknowns: &[f64], actuators: &[f64], wrench: &Wrench, out: &mut [f64]);

    /// Partials of `H` and `h` (zeroed first).
    fn base_partials(
        &self,
        unknowns: &[f64],
        actuators: &[f64],
        wrench: &Wrench,
        out: &mut BasePartials,
    );

    /// `y′ = f(s, y, g, q, w)` in the point's segment.
    fn derivative(&self, at: &Point<'_>, out: &mut [f64]);

    /// Partials of `f` (n rows, zeroed first).
    fn derivative_partials(&self, at: &Point<'_>, out: &mut Partials);

    /// The transition map at interior breakpoint `k` (between segments `k − 1` and `k`):
    /// `y⁺ = f_t(y⁻, g, q, w)`; `at.segment` is `k − 1` and `at.state` is `y⁻`. The default is
    /// the identity (continuous states).
    fn transition(&self, k: usize, at: &Point<'_>, out: &mut [f64]) {
        let _ = k;
        out.copy_from_slice(at.state);
    }

    /// Partials of `f_t` (n rows, zeroed first). The default is that of the identity.
    fn transition_partials(&self, k: usize, at: &Point<'_>, out: &mut Partials) {
        let _ = (k, at);
        out.wrt_state.fill_with_identity();
    }

    /// The distal residual `b(y(ℓ), g(ℓ), q, w)` (m components); `at.segment` is the last one.
    fn residual(&self, at: &Point<'_>, out: &mut [f64]);

    /// Partials of `b` (m rows, zeroed first).
    fn residual_partials(&self, at: &Point<'_>, out: &mut Partials);

    /// Partials of the distal conditions of the stability test's cut robot at `at.s`
    /// (m rows, zeroed first; [`crate::jacobian::Stability`]): the robot on `[s₀, s]` carrying
    /// its distal part `[s, ℓ]` as a rigid body with the distal loads where they act. The
    /// conditions are the natural ones of the perturbations that leave the distal part's strains
    /// unchanged, with the tip wrench taken at s (the test adds the turning of the loads' lever
    /// arms through the `wrt_wrench` rows). The default is [`Self::residual_partials`]: a rod's
    /// distal conditions, the moment (and force) balance, are those of such a body. A model whose
    /// distal part has further degrees of freedom at a cut says which it holds fixed and which
    /// balance: the concentric-tube robot fixes the tubes' relative angles at s and balances the
    /// total torsion there ([`crate::ctr::CtrModel`]). At `s = ℓ` the conditions must be the
    /// residual's (the whole robot), so that the test's last `B(ℓ)` is the solve's `B_u`.
    fn cut_partials(&self, at: &Point<'_>, out: &mut Partials) {
        self.residual_partials(at, out);
    }

    /// The external distributed force per unit length at `at` (world frame, a dead load: N/m),
    /// zero by default. Only the stability test reads it: the cut robot at s carries the
    /// distal loads with their lever arms ([`crate::jacobian::Stability`]).
    fn distributed_force(&self, at: &Point<'_>) -> nalgebra::Vector3<f64> {
        let _ = at;
        nalgebra::Vector3::zeros()
    }

    /// Which wrench components `[f; l]` enter the initial value problem — `f`, the transitions
    /// or the base conditions `H`, `h` (default: all six). Derivative propagation integrates no
    /// sensitivity columns for the others (their E and V stay zero along s; they reach J and C
    /// through `∂b/∂w` alone), which saves work where the tip moment enters the distal
    /// condition only. [`crate::jacobian::check_model_partials`] treats the partials with respect
    /// to an excluded component as zero, so a wrong exclusion shows as an error there.
    fn wrench_enters_ivp(&self) -> [bool; 6] {
        [true; 6]
    }

    /// Natural scales of the states y (default 1): the adaptive integrator's absolute error
    /// scale of each (`--tolerance` bounds a step's error by `tol · (scale + |y|)`); give
    /// curvatures `1/length` and forces a natural force of the model.
    fn state_scales(&self, out: &mut [f64]) {
        out.fill(1.0);
    }

    /// Natural scales of the unknowns y_u, used to size finite-difference steps (default 1).
    fn unknown_scales(&self, out: &mut [f64]) {
        out.fill(1.0);
    }

    /// Natural scales of the actuators q (default 1).
    fn actuator_scales(&self, out: &mut [f64]) {
        out.fill(1.0);
    }

    /// Natural scales of the wrench components `[f; l]` (default 1 N and 1 N·m).
    fn wrench_scales(&self) -> [f64; 6] {
        [1.0; 6]
    }
}
