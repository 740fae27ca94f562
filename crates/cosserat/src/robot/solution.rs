//! What every robot solver returns: one solution type, [`RobotSolution`] (aliases
//! `CtrSolution`, `TdcrSolution`), and one type of a solution with its sensitivities,
//! [`RobotJacobians`] (aliases `CtrJacobians`, `TdcrJacobians`). Every solver fills every field.

use crate::jacobian::{JacobianResult, Stability};
use crate::solver::newton::NewtonReport;
use nalgebra::IsometryMatrix3;

/// A solved configuration of a robot ([`crate::ctr::CtrSolver`], [`crate::tdcr::TdcrSolver`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSolution {
    /// The solved unknowns as `CONVENTIONS.md` lists them: for the CTR
    /// `y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0)`; for the TDCR `(v(0), u(0))` (Cosserat) or
    /// `(n(0) in the body frame, u(0))` (Kirchhoff; the model's state is `(n, u)` for both:
    /// [`crate::tdcr::TdcrSolver::model_unknowns`]).
    pub unknowns: Vec<f64>,
    /// The arc length of the tip (m): the CTR's tube 1's `ℓ = β₁ + L₁` (it moves with the
    /// translations `β`), the TDCR's backbone length `L`.
    pub tip_arc_length: f64,
    /// The tip frame `g(ℓ)`, world frame.
    pub world_from_tip: IsometryMatrix3<f64>,
    /// How the last Newton solve (the one at the target that gave the solution) ended and what
    /// it cost.
    pub report: NewtonReport,
    /// Newton iterations of this solve: those of the solve at the target that gave the
    /// solution (the Newton iterations over every step of its wrench ramp, or the quasi-Newton
    /// steps of the warm path), of every Newton solve of a quasi-static path before it (the
    /// cold path, a warm move's path past a fold; `crate::robot::path`) and, for the TDCR, of
    /// every attempt before (Newton from the prediction, from the statics guess).
    pub iterations: usize,
    /// Steps of the quasi-static paths this solve followed (the cold path, a warm move's path
    /// past a fold; 0 for a warm solve that converged directly).
    pub continuation_steps: usize,
    /// Whether the solve ran from the straight robot: it started cold (a new solver, after a
    /// reset or a `solve_from_straight`), or a warm solve fell back to the cold path (the TDCR
    /// when Newton and its continuation from the last solution failed; the CTR when a snap's
    /// move turned a tube by more than π).
    pub cold: bool,
    /// Whether the quasi-Newton warm path ([`RobotOptions::fast_forward`]) gave up and the full
    /// solve ran instead (the TDCR: Newton, then continuation, then the cold path; the CTR:
    /// the Newton solve with load continuation). The TDCR tries that path on warm solves only;
    /// the CTR on every solve with `fast_forward`, a cold one from the end of its path.
    ///
    /// [`RobotOptions::fast_forward`]: super::RobotOptions::fast_forward
    pub warm_fallback: bool,
    /// The elastic-stability test ([`crate::jacobian::stability`]: the conjugate-point
    /// criterion); `None` when it was not run
    /// ([`RobotOptions::stability_check`](super::RobotOptions::stability_check) off).
    pub stability: Option<Stability>,
    /// Where the solve's quasi-static path crossed a fold and jumped to another branch: the path
    /// parameter of the first jump, `None` on a continuous path. CTR: for a cold solve
    /// ([`crate::ctr::CtrSolver::solve_from_straight`]) `t ∈ (0, 2]` (rotations for `t ≤ 1`, then
    /// the wrench); for a warm solve, the fraction `t ∈ (0, 1]` of the move from the last
    /// `(q, w)` (see [`crate::ctr::CtrSolver::solve`]). TDCR: `λ ∈ (0, 1]` of the path that gave
    /// the solution (the wrench ramp after the tensions, the joint path of tensions and wrench, or
    /// a warm move from the last solution; [`crate::tdcr::TdcrSolver::solve`]).
    pub snapped: Option<f64>,
}

impl RobotSolution {
    /// The stability flag: `Some(true)` when the test ran and found no conjugate point.
    pub fn stable(&self) -> Option<bool> {
        self.stability.map(|s| s.stable)
    }

    /// An empty solution for a solver's `solve_into` to fill; until then it reads as not
    /// converged (no iterations, residual NaN).
    pub fn empty() -> Self {
        Self {
            unknowns: Vec::new(),
            tip_arc_length: 0.0,
            world_from_tip: IsometryMatrix3::identity(),
            report: NewtonReport::not_run(),
            iterations: 0,
            continuation_steps: 0,
            cold: false,
            warm_fallback: false,
            stability: None,
            snapped: None,
        }
    }
}

/// A solved configuration with its Jacobians and compliance.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotJacobians {
    /// The solution (its `stability` is evaluated where the test is on).
    pub solution: RobotSolution,
    /// `J^s` (6 × the actuators: for the CTR 2n columns α₁…α_n then β₁…β_n, for the TDCR one
    /// per tendon), `C^s` (6 × 6), `∂p/∂q` (3 × the actuators), `∂p/∂w` at the tip and at the
    /// options' [`arc_lengths`](super::RobotOptions::arc_lengths), with the cost.
    pub sensitivities: JacobianResult,
}

impl RobotJacobians {
    /// An empty result for a solver's `compute_into` to fill (see [`RobotSolution::empty`]).
    pub fn empty() -> Self {
        Self {
            solution: RobotSolution::empty(),
            sensitivities: JacobianResult::empty(),
        }
    }
}
