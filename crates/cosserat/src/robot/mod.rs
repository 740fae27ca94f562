//! The layer between a robot model in the general form ([`crate::jacobian::RobotModel`]) and its
//! user that every robot shares (issue 18): one options type, [`RobotOptions`], with the robot's
//! defaults ([`RobotDefaults`]; `CtrOptions`, `TdcrOptions` are aliases), one solution type,
//! [`RobotSolution`], and one solution with its sensitivities, [`RobotJacobians`] (aliases
//! `CtrSolution`, `TdcrSolution`, `CtrJacobians`, `TdcrJacobians`); and, inside the crate, the
//! warm path along a trajectory (`warm`: the history of solutions and the branch's tangent, the
//! predictor chain, the quasi-Newton forward solve with an exact refresh of `B_u` when it
//! stalls, and the warm compute by derivative propagation predicted from the tangent). The CTR
//! and the TDCR solvers keep what is theirs — validation, conventions, the model's own guess,
//! the cold paths — and call it.

mod options;
mod solution;
pub(crate) mod warm;

pub use options::{RobotDefaults, RobotOptions};
pub use solution::{RobotJacobians, RobotSolution};
