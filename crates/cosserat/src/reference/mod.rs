//! Analytic references ("oracles") for testing the numerical solvers.
//!
//! * [`elliptic`]: Legendre's elliptic integrals `K(m)`, `E(m)`, `F(φ|m)`, `E(φ|m)` in the
//!   parameter convention `m = k²`.
//! * [`cantilever`]: the planar large-deflection cantilever under a world-fixed tip force (the
//!   elastica), solved by elliptic integrals; the collocation paper's Fig. 4(a) validation.
//! * [`pure_moment`]: the straight rod with `K = diag(a, a, c)` under a pure tip moment, in closed
//!   form on SE(3) (constant curvature plus a uniform body twist); the collocation paper's
//!   Fig. 4(b).
//!
//! These depend on nothing but the rod's parameters and never call a solver.

pub mod cantilever;
pub mod elliptic;
pub mod pure_moment;

pub use cantilever::{ElasticaCantilever, ElasticaSolution};
pub use pure_moment::PureMomentRod;
