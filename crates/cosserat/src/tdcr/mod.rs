//! Tendon-driven continuum robots (Rucker & Webster, IEEE T-RO 27(6), 2011): one backbone rod
//! (Cosserat with shear and extension, or Kirchhoff), any number of segments and tendons with
//! general routing, in the general model form so that the three Jacobian methods, compliance
//! and the stability test of [`crate::jacobian`] apply unchanged.
//!
//! * [`robot`]: the validated [`TendonRobot`] (backbone, segments and disks, tendons with their
//!   routing `r(s)`, `r′(s)`, `r″(s)`), and [`TendonRobot::benchmark`], the robot of Rao, Peyron,
//!   Lilge & Burgner-Kahrs (2021);
//! * [`model`]: [`TdcrModel`], the [`crate::jacobian::RobotModel`] (the equations and every
//!   partial derivative are written out there);
//! * [`solver`]: [`TdcrSolver`], warm-started and cold (tension/load continuation) solves,
//!   shapes, tendon paths and lengths, `J`, `C`, the stability flag; tendon-displacement
//!   (length) control with slack ([`TdcrSolver::solve_displacements`]);
//! * [`collocation`]: [`TdcrCollocationSolver`], Chebyshev collocation + Magnus for the
//!   Kirchhoff robot, with its residual's gradient in closed form.
//!
//! Conventions (`CONVENTIONS.md`): tensions `τ_i ≥ 0` (N) in tendon order are the actuators;
//! `J` is 6 × m with rows `[v; ω]` (world frame, spatial), `C` 6 × 6 with columns
//! `f_x … l_z`; the unknowns are `(v(0), u(0))` (Cosserat) or `(n(0), u(0))` (Kirchhoff, `n` in
//! the body frame).
//!
//! # Example
//! ```
//! use cosserat::tdcr::{TdcrModel, TdcrOptions, TdcrSolver, TendonRobot, RodKind};
//! use cosserat::Wrench;
//!
//! let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
//! let mut solver = TdcrSolver::new(&model, TdcrOptions::default())?;
//! let tensions = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let r = solver.solve(&tensions, &Wrench::zero())?;
//! // Tendon 1 sits at 90° (body +y): pulling it bends the robot towards +y.
//! assert!(r.world_from_tip.translation.y > 0.01);
//! # Ok::<(), cosserat::tdcr::TdcrError>(())
//! ```

pub mod collocation;
mod error;
pub mod model;
pub mod robot;
pub mod solver;

pub use crate::error::{PathFailure, PathStop, StepRejection};
pub use collocation::{
    TdcrCollocationError, TdcrCollocationFrames, TdcrCollocationOptions, TdcrCollocationSolution,
    TdcrCollocationSolver,
};
pub use error::TdcrError;
pub use model::{RodKind, TdcrModel};
pub use robot::{
    Routing, Segment, Tendon, TendonEnd, TendonOffset, TendonRobot, TendonRobotBuilder,
};
pub use solver::{
    DisplacementSolution, Tdcr, TdcrJacobians, TdcrOptions, TdcrSample, TdcrShape, TdcrSolution,
    TdcrSolver,
};
