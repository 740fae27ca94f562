//! The layer between a robot model in the general form ([`crate::jacobian::RobotModel`]) and its
//! user that every robot shares (issue 18): one options type, [`RobotOptions`], with the robot's
//! defaults ([`RobotDefaults`]; `CtrOptions`, `TdcrOptions` are aliases), one solution type,
//! [`RobotSolution`], and one solution with its sensitivities, [`RobotJacobians`] (aliases
//! `CtrSolution`, `TdcrSolution`, `CtrJacobians`, `TdcrJacobians`); and, inside the crate, the
//! quasi-static path with its fold test and landing (`path`: the cold paths and a failed warm
//! move, with the robot's homotopy, predictor and landing starts as hooks), the warm path along
//! a trajectory (`warm`: the history of solutions and the branch's tangent, the predictor chain,
//! the quasi-Newton forward solve with an exact refresh of `B_u` when it stalls, and the warm
//! compute by derivative propagation predicted from the tangent) and the shape pass (`shape`:
//! the plain passes over the propagator, with the robot's extra states and samples added by its
//! visitor). The CTR and the TDCR solvers keep what is theirs — validation, conventions, the
//! model's own guess, its homotopies, its samples — and call it.

mod options;
pub(crate) mod path;
pub(crate) mod shape;
mod solution;
pub(crate) mod warm;

pub use options::{RobotDefaults, RobotOptions};
pub use solution::{RobotJacobians, RobotSolution};
