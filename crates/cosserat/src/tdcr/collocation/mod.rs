//! A second solver for the Kirchhoff tendon-driven robot: Chebyshev collocation on the
//! curvature with Magnus-expansion frames (Orekhov & Simaan's method, the rod version of which
//! is [`crate::solver::collocation`]), one polynomial per interval between breakpoints, and a
//! closed-form gradient of the residual.
//!
//! # The equations collocated
//! The Kirchhoff TDCR of [`super::model`] (`v ≡ e₃`, state `(n, u)`, body frame) has the
//! first integral of its force balance: cut the robot at s; the backbone's `n` and every tendon
//! that passes the cut (`τ_i t_i`) carry the tip force `F` (world frame), so without a
//! distributed load
//!
//! ```text
//! n(s) = Rᵀ(s) F − Σ_{i∈S(s)} τ_i t_i(u(s)),     t_i = ṗ_i/‖ṗ_i‖,  ṗ_i = e₃ + u × r_i + r_i′
//! ```
//!
//! exactly (differentiate: `n′ + û n + Σ A_i w_i = 0`, the model's force row, since
//! `A_i w_i = τ_i (t_i′ + u × t_i)`). The force is therefore not an unknown: the only unknown
//! field is the curvature `u(s)`, and the moment row of the model, written implicitly in `u′`,
//!
//! ```text
//! E(u, u′, R) = K u′ + u × m + e₃ × n + Σ_i r_i × (A_i w_i) = 0,
//! m = K (u − u*),  A_i = τ_i (I − t_i t_iᵀ)/ρ_i,  w_i = u × ṗ_i + u × r_i′ + r_i″ + u′ × r_i
//! ```
//!
//! is collocated (it is `(K + H) u′ = −(û m + ê₃ n + Σ r̂_i a_i)` of the model docs before
//! solving for `u′`). No force unknowns, no force equations.
//!
//! # Intervals and unknowns
//! The breakpoints of the model ([`TdcrModel::breakpoint_list`]: 0, tendon ends, routing kinks,
//! L) cut `[0, L]` into K intervals; the solution is smooth inside each and not across them. On
//! interval k, `u(s)` is the degree-n polynomial through its values at the n + 1 zeros of
//! `T_{n+1}` mapped to the interval
//! ([`ChebyshevGrid`](crate::solver::collocation::ChebyshevGrid)). The unknowns are these nodal
//! values, interval-major then node-major: `x[3 (k (n+1) + j) + a] = u_a(c_{kj})` (1/m),
//! `3 K (n+1)` in all ([`TdcrCollocationSolver::unknowns`]).
//!
//! # Residual
//! Per interval, n + 1 vector equations (3 rows each, in the order of the unknowns):
//! * `E` at nodes `c_1 … c_n` (node `c_0`, nearest the interval's start, is left out as in the
//!   rod's default [`crate::solver::collocation::OmittedEquation::NearestBase`]), with
//!   `u′ = D_n u` and R from the Magnus product, scaled by `L²/EI`;
//! * the condition at the interval's distal end, scaled by `L/EI`, on the tendon-augmented
//!   moment `W_M(u; S) = K (u − u*) + Σ_{i∈S} τ_i r_i × t_i(u)` (the moment part of the
//!   model's total `W`, whose force part is continuous by construction above):
//!   - at an interior breakpoint `b`, the jump condition `W_M(u(b⁻); S⁻) = W_M(u(b⁺); S⁺)`
//!     with `u(b^∓)` from the two intervals' interpolants and `r_i, r_i′` on each side's
//!     routing piece (a tendon that ends at b leaves S; its point force and moment are this
//!     jump);
//!   - at the tip, `W_M(u(L); S_L) = Rᵀ(L) L_tip`.
//!
//! # Frames
//! `T′ = T X`, `X = (u, e₃)`, by the product of 4th- or 6th-order Magnus exponentials over the
//! n + 2 steps `b_k → c_{k0} → … → c_{kn} → b_{k+1}` of each interval
//! ([`crate::solver::collocation::MagnusScheme::rotation_with_derivative`] for R in the
//! residual, [`crate::solver::collocation::MagnusScheme::psi`] and the SE(3) exponential for the
//! poses after a solve). The solve runs in the base frame; the world-frame tip wrench is rotated
//! into it once. The grid, the Magnus tables and sweep, the poses and the frame at any s are the
//! rod's collocation kernel (`solver/collocation/piecewise.rs`), here over K intervals; the rod
//! is its one-interval, tendon-free case.
//!
//! # Convergence of the Magnus expansion
//! As for the rod (collocation paper eqs. 29–32): after every solve the solver evaluates
//! `∫ ‖X‖_F ds`, `‖X‖_F = √(2‖u‖² + 1)`, on every step of every interval
//! ([`TdcrCollocationSolver::step_integrals`]) and reports the first step at or above π in
//! [`TdcrCollocationSolution::magnus_bound`] (steps counted base to tip, n + 2 per interval). The
//! bound is sufficient, not necessary, so it is a warning, not an error.
//!
//! # Gradient (closed form)
//! As in the rod solver: with `δR_k = R_k θ̂_k`, `θ_k = Q_kᵀ θ_{k−1} + J_r(ψ_k) δψ_k` over the
//! Magnus steps, the Gauss-point curvatures linear in the nodal values. At a node,
//!
//! ```text
//! ∂E/∂u′ = K − Σ r̂_i A_i r̂_i
//! ∂E/∂u  = û K − m̂ + ê₃ Σ A_i r̂_i + Σ r̂_i (−D_i(w_i) r̂_i + A_i ∂w_i/∂u),
//!          ∂w_i/∂u = −ṗ̂_i − û r̂_i − r̂_i′
//! ∂E/∂θ  = ê₃ (Rᵀ F)^
//! ∂W_M/∂u = K − Σ r̂_i A_i r̂_i,     ∂(Rᵀ L_tip)/∂θ = (Rᵀ L_tip)^
//! ```
//!
//! with `D_i(x)` the derivative of `A_i x` with respect to `ṗ_i` ([`super::model`]). The
//! `tdcr_collocation` tests check it against central differences.
//!
//! # Solving
//! Newton with line search and Levenberg–Marquardt fallback ([`crate::solver::newton`]), warm
//! from the last solution; if there is none, or the warm solve fails, cold from the straight
//! rod (`u ≡ u*`): tensions and wrench scaled by λ, and λ walked 0 → 1 by the adaptive walk of
//! the crate's one continuation driver (`solver/continuation.rs`) — λ = 1 at once first, then
//! half the step from the last λ solved after a failure and twice the step after a success,
//! down to [`TdcrCollocationOptions::min_continuation_step`]. The adaptive walk rather than
//! the rod solvers' equal-step ramps, because it measured better here (issue 18): on the cold
//! solves of the `tdcr_collocation` tests both converge on every case, the adaptive walk in 413
//! iterations and 45 λ steps, ramps of 1, 4, 16 and 64 steps in 469 and 59. Every iteration of
//! every step, failed ones included, is counted ([`TdcrCollocationSolution::iterations`]). A
//! warm solve allocates nothing ([`TdcrCollocationSolver::solve_into`]).
//!
//! # Limits
//! Kirchhoff rod only (the Cosserat rod's `v` would be a second field) and no distributed load
//! (`n` would need the integral of the load along the unknown shape): both are
//! [`TdcrCollocationError`]s at construction.
//!
//! # Example
//! ```
//! use cosserat::tdcr::collocation::{TdcrCollocationOptions, TdcrCollocationSolver};
//! use cosserat::tdcr::{RodKind, TdcrModel, TendonRobot};
//! use cosserat::Wrench;
//!
//! let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
//! let mut solver = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default())?;
//! let r = solver.solve(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], &Wrench::zero())?;
//! // Tendon 1 sits at 90° (body +y): pulling it bends the robot towards +y.
//! assert!(r.world_from_tip.translation.y > 0.01);
//! # Ok::<(), cosserat::tdcr::collocation::TdcrCollocationError>(())
//! ```

mod residual;

use super::{RodKind, TdcrError, TdcrModel};
use crate::solver::MagnusBoundWarning;
use crate::solver::collocation::MagnusOrder;
use crate::solver::collocation::piecewise::MagnusFrames;
use crate::solver::continuation::{self, Adaptive, Backtrack, Continuation, StepCost};
use crate::solver::newton::{self, NewtonOptions, NewtonReport, NewtonWorkspace};
use crate::{SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};
use residual::{System, Tables};

/// Fewest polynomial degree n per interval (3 nodes).
pub const MIN_NODES: usize = 2;
/// Largest polynomial degree n per interval.
pub const MAX_NODES: usize = 40;

/// Options of [`TdcrCollocationSolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TdcrCollocationOptions {
    /// Polynomial degree n of the curvature on each interval (n + 1 nodes per interval),
    /// `MIN_NODES ≤ n ≤ MAX_NODES`; default 10 (on the benchmark robot under a 0.2 N tip force
    /// ~4e-9 m mean tip error; see `docs/which-solver.md`).
    pub nodes: usize,
    /// Magnus order of each step; default [`MagnusOrder::Six`].
    pub magnus_order: MagnusOrder,
    /// Newton options (tolerance on the 2-norm of the dimensionless residual; default 1e-10).
    pub newton: NewtonOptions,
    /// Smallest λ step of a cold solve's continuation (module docs, "Solving"): a failed step
    /// that would be halved below it ends the solve with [`SolveError::DidNotConverge`]. In
    /// (0, 1]; default 1/4096 (above ½, a cold solve is the one try at the full load).
    pub min_continuation_step: f64,
}

impl Default for TdcrCollocationOptions {
    fn default() -> Self {
        Self {
            nodes: 10,
            magnus_order: MagnusOrder::Six,
            newton: NewtonOptions {
                residual_tolerance: 1e-10,
                max_iterations: 30,
                ..NewtonOptions::default()
            },
            min_continuation_step: 1.0 / 4096.0,
        }
    }
}

impl TdcrCollocationOptions {
    fn validate(&self) -> Result<(), crate::ModelError> {
        use crate::ModelError::InvalidOption;
        if !(MIN_NODES..=MAX_NODES).contains(&self.nodes) {
            return Err(InvalidOption {
                name: "nodes",
                value: self.nodes as f64,
                requirement: "the polynomial degree per interval must be in [2, 40]",
            });
        }
        let tol = self.newton.residual_tolerance;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(InvalidOption {
                name: "newton.residual_tolerance",
                value: tol,
                requirement: "finite and > 0",
            });
        }
        if self.newton.max_iterations == 0 {
            return Err(InvalidOption {
                name: "newton.max_iterations",
                value: 0.0,
                requirement: "at least 1",
            });
        }
        let h = self.min_continuation_step;
        if !(h.is_finite() && h > 0.0 && h <= 1.0) {
            return Err(InvalidOption {
                name: "min_continuation_step",
                value: h,
                requirement: "finite and in (0, 1]",
            });
        }
        Ok(())
    }
}

/// Why the collocation solver refused a model, an input or a query, or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TdcrCollocationError {
    /// The model is not the Kirchhoff rod.
    #[error("the TDCR collocation solver needs the Kirchhoff rod (RodKind::Kirchhoff)")]
    NotKirchhoff,
    /// The robot carries a distributed load, which this solver does not model.
    #[error(
        "the TDCR collocation solver does not support distributed loads, got {force_per_length:?} N/m"
    )]
    DistributedLoad {
        /// The robot's world-frame force per length (N/m).
        force_per_length: [f64; 3],
    },
    /// A tip wrench with a non-finite component.
    #[error("the tip wrench must be finite, got force {force:?} N and moment {moment:?} N m")]
    NonFiniteWrench {
        /// Force (N).
        force: [f64; 3],
        /// Moment (N m).
        moment: [f64; 3],
    },
    /// A slice of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// What the slice holds.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An arc length outside `[0, L]` (or not finite).
    #[error("arc length {s} m is outside the robot [0, {length}] m")]
    ArcLength {
        /// The offending arc length (m).
        s: f64,
        /// Robot length (m).
        length: f64,
    },
    /// A query that needs a solution before any solve succeeded.
    #[error("no solution yet: solve first")]
    NoSolution,
    /// An invalid option or tension, or a failed solve.
    #[error(transparent)]
    Tdcr(#[from] TdcrError),
}

impl From<crate::ModelError> for TdcrCollocationError {
    fn from(e: crate::ModelError) -> Self {
        Self::Tdcr(TdcrError::Model(e))
    }
}

impl From<SolveError> for TdcrCollocationError {
    fn from(e: SolveError) -> Self {
        Self::Tdcr(TdcrError::Solve(e))
    }
}

/// A solved equilibrium of [`TdcrCollocationSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct TdcrCollocationSolution {
    /// The nodal curvatures (module docs' layout), 1/m.
    pub unknowns: Vec<f64>,
    /// The base state in the shooting solver's convention for the Kirchhoff rod
    /// (`CONVENTIONS.md`): `(n(0), u(0))`, body frame, N and 1/m.
    pub base_state: [f64; 6],
    /// Tip pose.
    pub world_from_tip: IsometryMatrix3<f64>,
    /// The last Newton solve.
    pub report: NewtonReport,
    /// Newton iterations over all attempts: the warm try and every λ step of the cold
    /// continuation, failed steps included.
    pub iterations: usize,
    /// λ steps the cold continuation solved (1: the full load at once from the straight rod;
    /// failed steps are not counted here but their iterations are in
    /// [`Self::iterations`]); 0 for a warm solve that converged.
    pub continuation_steps: usize,
    /// Whether the solve started from the straight rod (no solution or the warm start failed).
    pub cold: bool,
    /// The Magnus convergence check of the solution (as the rod's
    /// [`crate::solver::SolveStats::magnus_bound`]): the first step, counted base to tip over
    /// all intervals, whose `∫ ‖X‖_F ds` reaches π, or `None`
    /// ([`TdcrCollocationSolver::magnus_bound`]).
    pub magnus_bound: Option<MagnusBoundWarning>,
}

impl TdcrCollocationSolution {
    /// An empty solution to [`TdcrCollocationSolver::solve_into`].
    pub fn empty() -> Self {
        Self {
            unknowns: Vec::new(),
            base_state: [0.0; 6],
            world_from_tip: IsometryMatrix3::identity(),
            report: NewtonReport::not_run(),
            iterations: 0,
            continuation_steps: 0,
            cold: false,
            magnus_bound: None,
        }
    }
}

/// World-frame backbone frames of [`TdcrCollocationSolver::frames`].
#[derive(Clone, Debug, PartialEq)]
pub struct TdcrCollocationFrames {
    /// At the requested arc lengths, in their order.
    pub at: Vec<IsometryMatrix3<f64>>,
    /// At the disks, base to tip.
    pub disks: Vec<IsometryMatrix3<f64>>,
}

/// Chebyshev collocation + Magnus solver of a Kirchhoff [`TdcrModel`] (module docs).
#[derive(Clone, Debug)]
pub struct TdcrCollocationSolver<'m> {
    model: &'m TdcrModel,
    options: TdcrCollocationOptions,
    tables: Tables,
    theta: Vec<Matrix3<f64>>,
    x: Vec<f64>,
    /// The unknowns before the last continuation step, to go back to after a failed one.
    x_saved: Vec<f64>,
    tau: Vec<f64>,
    tau_scaled: Vec<f64>,
    newton: NewtonWorkspace,
    /// Base-frame poses at the Magnus step boundaries (`n + 3` per interval) and the
    /// convergence integrals of the steps, of the current unknowns.
    frames: MagnusFrames,
    solved: bool,
}

impl<'m> TdcrCollocationSolver<'m> {
    /// A solver for a Kirchhoff model, in the straight state.
    ///
    /// # Errors
    /// [`TdcrCollocationError::NotKirchhoff`], [`TdcrCollocationError::DistributedLoad`], or an
    /// invalid option ([`crate::ModelError::InvalidOption`] inside [`TdcrError::Model`]).
    pub fn new(
        model: &'m TdcrModel,
        options: TdcrCollocationOptions,
    ) -> Result<Self, TdcrCollocationError> {
        if model.kind() != RodKind::Kirchhoff {
            return Err(TdcrCollocationError::NotKirchhoff);
        }
        let fd = model.robot().backbone().distributed_force();
        if fd != Vector3::zeros() {
            return Err(TdcrCollocationError::DistributedLoad {
                force_per_length: [fd.x, fd.y, fd.z],
            });
        }
        options.validate()?;
        let tables = Tables::new(model, options.nodes, options.magnus_order);
        let dim = tables.dim();
        let nodes = dim / 3;
        let tendons = model.robot().tendon_count();
        let mut s = Self {
            model,
            options,
            theta: vec![Matrix3::zeros(); nodes],
            x: vec![0.0; dim],
            x_saved: vec![0.0; dim],
            tau: vec![0.0; tendons],
            tau_scaled: vec![0.0; tendons],
            newton: NewtonWorkspace::new(dim),
            frames: MagnusFrames::new(&tables.pw),
            tables,
            solved: false,
        };
        s.reset();
        Ok(s)
    }

    /// The model.
    pub fn model(&self) -> &'m TdcrModel {
        self.model
    }

    /// The options.
    pub fn options(&self) -> &TdcrCollocationOptions {
        &self.options
    }

    /// Number of unknowns, `3 K (n + 1)`.
    pub fn dim(&self) -> usize {
        self.tables.dim()
    }

    /// The arc lengths of the collocation nodes (m), in the order of the unknowns.
    pub fn node_arc_lengths(&self) -> Vec<f64> {
        self.tables
            .pw
            .intervals
            .iter()
            .flat_map(|iv| iv.grid.nodes().iter().map(move |c| iv.start + c))
            .collect()
    }

    /// The current nodal curvatures (module docs' layout).
    pub fn unknowns(&self) -> &[f64] {
        &self.x
    }

    /// Back to the straight (unloaded) state `u ≡ u*`; the next solve is cold.
    pub fn reset(&mut self) {
        let u = self.tables.u_star;
        for c in self.x.chunks_exact_mut(3) {
            c.copy_from_slice(u.as_slice());
        }
        self.solved = false;
        self.update_poses();
    }

    /// Sets the unknowns (e.g. a saved solution); the next solve is warm from them.
    ///
    /// # Errors
    /// [`TdcrCollocationError::Length`] if `x` does not have [`Self::dim`] entries.
    pub fn set_unknowns(&mut self, x: &[f64]) -> Result<(), TdcrCollocationError> {
        if x.len() != self.x.len() {
            return Err(TdcrCollocationError::Length {
                what: "unknowns",
                expected: self.x.len(),
                got: x.len(),
            });
        }
        self.x.copy_from_slice(x);
        self.solved = true;
        self.update_poses();
        Ok(())
    }

    fn check_inputs(&self, tensions: &[f64], w: &Wrench) -> Result<(), TdcrCollocationError> {
        self.model.robot().check_tensions(tensions)?;
        let ok = w.force.iter().chain(w.moment.iter()).all(|v| v.is_finite());
        if !ok {
            return Err(TdcrCollocationError::NonFiniteWrench {
                force: [w.force.x, w.force.y, w.force.z],
                moment: [w.moment.x, w.moment.y, w.moment.z],
            });
        }
        Ok(())
    }

    /// The tip wrench in the base frame.
    fn base_load(&self, w: &Wrench) -> (Vector3<f64>, Vector3<f64>) {
        let r = self.model.robot().backbone().world_from_base().rotation;
        (
            r.inverse_transform_vector(&w.force),
            r.inverse_transform_vector(&w.moment),
        )
    }

    /// The dimensionless residual of the module docs at unknowns `x` and, when `jacobian` is
    /// given (row-major, [`Self::dim`]²), its closed-form Jacobian. Does not change the state.
    ///
    /// # Errors
    /// Invalid tensions or wrench, or slices of the wrong length.
    pub fn residual(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        x: &[f64],
        residual: &mut [f64],
        jacobian: Option<&mut [f64]>,
    ) -> Result<(), TdcrCollocationError> {
        self.check_inputs(tensions, w)?;
        let n = self.dim();
        for (what, got, expected) in [
            ("unknowns", x.len(), n),
            ("residual", residual.len(), n),
            (
                "jacobian",
                jacobian.as_ref().map_or(n * n, |j| j.len()),
                n * n,
            ),
        ] {
            if got != expected {
                return Err(TdcrCollocationError::Length {
                    what,
                    expected,
                    got,
                });
            }
        }
        let (force, moment) = self.base_load(w);
        residual::evaluate(
            &self.tables,
            tensions,
            &force,
            &moment,
            &mut self.theta,
            x,
            residual,
            jacobian,
        );
        Ok(())
    }

    /// Solves for `tensions` (N, ≥ 0, one per tendon) and the world-frame tip wrench `w`: warm
    /// from the last solution, else (or if that fails) by continuation from the straight rod.
    ///
    /// # Errors
    /// Invalid inputs, or [`SolveError::DidNotConverge`] (inside [`TdcrError::Solve`]) with the
    /// last step's iterate, the iterations of the cold continuation and `continuation_tried`
    /// when it tried a shorter step; the unknowns are then those of the last λ solved (the
    /// straight rod if none) and the next solve is cold.
    pub fn solve(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
    ) -> Result<TdcrCollocationSolution, TdcrCollocationError> {
        let mut out = TdcrCollocationSolution::empty();
        self.solve_into(tensions, w, &mut out)?;
        Ok(out)
    }

    /// A cold solve: [`Self::reset`], then [`Self::solve`].
    ///
    /// # Errors
    /// As [`Self::solve`].
    pub fn solve_from_straight(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
    ) -> Result<TdcrCollocationSolution, TdcrCollocationError> {
        self.reset();
        self.solve(tensions, w)
    }

    /// [`Self::solve`] into an existing solution; a warm solve that converges directly
    /// allocates nothing (once `out` has held a solution).
    ///
    /// # Errors
    /// As [`Self::solve`].
    pub fn solve_into(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrCollocationSolution,
    ) -> Result<(), TdcrCollocationError> {
        self.check_inputs(tensions, w)?;
        self.tau.copy_from_slice(tensions);
        let mut iterations = 0;
        let mut continuation_steps = 0;
        let mut cold = !self.solved;
        let mut report = None;
        if self.solved {
            let r = self.newton_at(1.0, w);
            iterations += r.iterations;
            if r.termination.converged() {
                report = Some(r);
            } else {
                cold = true;
            }
        }
        let report = match report {
            Some(r) => r,
            None => {
                self.reset();
                let (r, c) = self.continuation(w)?;
                iterations += c.cost.iterations;
                continuation_steps = c.arrived_in;
                r
            }
        };
        self.solved = true;
        self.update_poses();
        out.unknowns.clear();
        out.unknowns.extend_from_slice(&self.x);
        out.base_state = self.base_state(w);
        out.world_from_tip = self.world_from_tip();
        out.report = report;
        out.iterations = iterations;
        out.continuation_steps = continuation_steps;
        out.cold = cold;
        out.magnus_bound = self.magnus_bound();
        Ok(())
    }

    /// One Newton solve at load factor λ from the current unknowns.
    fn newton_at(&mut self, lambda: f64, w: &Wrench) -> NewtonReport {
        for (o, t) in self.tau_scaled.iter_mut().zip(&self.tau) {
            *o = lambda * t;
        }
        let (force, moment) = self.base_load(w);
        let mut system = System {
            tables: &self.tables,
            tau: &self.tau_scaled,
            force: force * lambda,
            moment: moment * lambda,
            theta: &mut self.theta,
        };
        newton::solve(
            &mut system,
            &mut self.x,
            &self.options.newton,
            &mut self.newton,
        )
    }

    /// The cold solve, `λ: 0 → 1` from the current (straight) state, on the crate's adaptive
    /// continuation walk ([`continuation::follow_adaptive`]): first the whole load at once,
    /// halving a failed step and doubling after a success, down to steps of
    /// [`TdcrCollocationOptions::min_continuation_step`]. Returns the last step's report and
    /// the walk's statistics; on failure the unknowns are those of the last λ solved.
    fn continuation(
        &mut self,
        w: &Wrench,
    ) -> Result<(NewtonReport, Continuation), TdcrCollocationError> {
        let schedule = Adaptive {
            first: 1.0,
            smallest: self.options.min_continuation_step,
        };
        let mut path = LoadPath {
            solver: self,
            w,
            last: None,
        };
        let c = continuation::follow_adaptive(&mut path, schedule).map_err(|(e, _)| e)?;
        let report = path
            .last
            .expect("a walk that arrived solved at least one step");
        Ok((report, c))
    }

    /// `(n(0), u(0))` of the current unknowns for the tip wrench `w` and the last tensions.
    fn base_state(&self, w: &Wrench) -> [f64; 6] {
        let u = self.tables.pw.start_value(&self.x, 0);
        let (force, _) = self.base_load(w);
        let start = &self.tables.tendons[0].start_tendons;
        let n = residual::backbone_force(start, &self.tau, &u, &force);
        [n.x, n.y, n.z, u.x, u.y, u.z]
    }

    /// Recomputes the poses at the Magnus step boundaries and the step integrals from the
    /// unknowns.
    fn update_poses(&mut self) {
        self.frames.refresh(&self.tables.pw, &self.x);
    }

    /// `∫ ‖X‖_F ds` over each Magnus step of the current unknowns, base to tip (n + 2 steps per
    /// interval), by the step's Gauss–Legendre rule, `‖X‖_F = √(2‖u‖² + 1)` (collocation paper
    /// eq. 31).
    pub fn step_integrals(&self) -> &[f64] {
        self.frames.step_integrals()
    }

    /// The convergence check of the collocation paper's eqs. 29–32 on the current unknowns: the
    /// first Magnus step (base to tip over all intervals) whose `∫ ‖X‖_F ds` reaches π, the
    /// sufficient bound of Moan & Niesen, or `None`. A warning, not an error: the bound is
    /// sufficient, not necessary. Every solve stores it in
    /// [`TdcrCollocationSolution::magnus_bound`].
    pub fn magnus_bound(&self) -> Option<MagnusBoundWarning> {
        self.frames.magnus_bound()
    }

    /// The world-frame tip pose of the current unknowns.
    pub fn world_from_tip(&self) -> IsometryMatrix3<f64> {
        self.model.robot().backbone().world_from_base() * self.frames.tip()
    }

    /// `Ok` for a finite s in `[0, L]`, else [`TdcrCollocationError::ArcLength`].
    fn check_arc_length(&self, s: f64) -> Result<(), TdcrCollocationError> {
        let length = self.model.robot().length();
        if s.is_finite() && (0.0..=length).contains(&s) {
            Ok(())
        } else {
            Err(TdcrCollocationError::ArcLength { s, length })
        }
    }

    /// The world-frame backbone frame at arc length s of the current unknowns (a partial Magnus
    /// step from the nearest step boundary, on the interval that holds s; the distal one at a
    /// breakpoint, which changes nothing: frames are continuous).
    ///
    /// # Errors
    /// [`TdcrCollocationError::ArcLength`] if s is outside `[0, L]`.
    pub fn frame_at(&self, s: f64) -> Result<IsometryMatrix3<f64>, TdcrCollocationError> {
        self.check_arc_length(s)?;
        let local = self.frames.frame_at(&self.tables.pw, &self.x, s);
        Ok(self.model.robot().backbone().world_from_base() * local)
    }

    /// Frames at each arc length of `s` and at each disk ([`super::TendonRobot::disks`]).
    ///
    /// # Errors
    /// As [`Self::frame_at`].
    pub fn frames(&self, s: &[f64]) -> Result<TdcrCollocationFrames, TdcrCollocationError> {
        let frames = |list: &[f64]| {
            list.iter()
                .map(|&si| self.frame_at(si))
                .collect::<Result<Vec<_>, _>>()
        };
        Ok(TdcrCollocationFrames {
            at: frames(s)?,
            disks: frames(self.model.robot().disks())?,
        })
    }

    /// The body-frame curvature `u(s)` of the current unknowns (1/m; the distal interval's
    /// interpolant at a breakpoint).
    ///
    /// # Errors
    /// As [`Self::frame_at`].
    pub fn curvature_at(&self, s: f64) -> Result<Vector3<f64>, TdcrCollocationError> {
        self.check_arc_length(s)?;
        Ok(self.tables.pw.curvature(&self.x, s))
    }
}

/// The load path of a cold solve: tensions and tip wrench scaled by `λ = t`, from the straight
/// rod (`u ≡ u*`) at `λ = 0`.
struct LoadPath<'s, 'm> {
    solver: &'s mut TdcrCollocationSolver<'m>,
    w: &'s Wrench,
    /// The report of the last step that converged.
    last: Option<NewtonReport>,
}

impl continuation::Path for LoadPath<'_, '_> {
    // The adaptive walk never restarts; a ramp would start again from the straight rod.
    fn restart(&mut self, _ramp: usize) {
        self.solver.reset();
    }

    fn step(&mut self, t: f64) -> Result<StepCost, SolveError> {
        let s = &mut *self.solver;
        s.x_saved.copy_from_slice(&s.x);
        let r = s.newton_at(t, self.w);
        if !r.termination.converged() {
            return Err(SolveError::DidNotConverge {
                reason: r.termination,
                iterations: r.iterations,
                residual_norm: r.residual_norm,
                last_iterate: s.x.clone(),
                continuation_tried: false,
            });
        }
        self.last = Some(r);
        Ok(StepCost {
            iterations: r.iterations,
            residual_evaluations: r.residual_evaluations,
            jacobian_evaluations: r.jacobian_evaluations,
        })
    }
}

impl Backtrack for LoadPath<'_, '_> {
    fn back(&mut self) {
        let s = &mut *self.solver;
        s.x.copy_from_slice(&s.x_saved);
    }
}
