//! `cosserat`: the numerical core of the Cosserat-rod solvers.
//!
//! * [`rod`]: the validated rod model (geometry, material, precurvature, distributed load, base
//!   pose) and its equilibrium equations.
//! * [`load`]: the tip wrench.
//! * [`solver`]: the [`solver::RodSolver`] interface shared by the solvers, their statistics and
//!   errors, and the Newton/Levenberg–Marquardt kernel; [`solver::shooting`] and
//!   [`solver::collocation`] are the two independent solvers.
//! * [`fixtures`]: the papers' test rods and loads, shared by tests, benches and the CLI.
//! * [`metrics`]: the papers' error metrics and the collocation paper's benchmark load set.
//! * [`reference`](mod@reference): analytic oracles (elliptic integrals, the large-deflection cantilever,
//!   constant curvature under a pure moment).
//!
//! This crate does no file or terminal I/O and never prints; frames, units and orderings follow
//! `CONVENTIONS.md` (SI units, world-frame loads, body-frame curvature, linear-first six-vectors).

pub mod error;
pub mod fixtures;
pub mod load;
pub mod metrics;
pub mod reference;
pub mod rod;
pub mod solver;

pub use error::{ModelError, SolveError};
pub use load::Wrench;
pub use rod::{CrossSection, Material, Rod, RodBuilder};
pub use solver::{RodSample, RodSolver, SolveStats, Termination};
