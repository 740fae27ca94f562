//! The layer between a robot model in the general form ([`crate::jacobian::RobotModel`]) and its
//! user that every robot shares (issue 18): so far the warm path along a trajectory
//! ([`warm`]: the history of solutions and the branch's tangent, the predictor chain, the
//! quasi-Newton forward solve with an exact refresh of `B_u` when it stalls, and the warm
//! compute by derivative propagation predicted from the tangent) and the shape pass
//! ([`shape`]: the plain passes over the propagator, with the robot's extra states and samples
//! added by its visitor). The CTR and the TDCR solvers keep what is theirs — validation,
//! conventions, the model's own guess, the cold paths — and call it.

pub(crate) mod shape;
pub(crate) mod warm;
