//! `cosserat`: the numerical core of the Cosserat-rod solvers.
//!
//! * [`rod`]: the validated rod model (geometry, material, precurvature, distributed load, base
//!   pose) and its equilibrium equations.
//! * [`load`]: the tip wrench.
//! * [`solver`]: the [`solver::RodSolver`] interface shared by the solvers, their statistics and
//!   errors, and the Newton/Levenberg–Marquardt kernel; [`solver::shooting`] and
//!   [`solver::collocation`] are the two independent solvers.
//! * [`fixtures`]: the papers' test rods and loads, shared by tests, benches and the CLI.
//! * [`integrate`]: the Lie-group integrators on SO(3) × ℝᴺ (Runge–Kutta–Munthe-Kaas with
//!   tableaus as data, adaptive Dormand–Prince, Adams–Bashforth 4 with a Magnus rotation step)
//!   that every solver uses.
//! * [`jacobian`]: the Jacobian paper's general model form, with BVP/IVP finite differences and
//!   derivative propagation for spatial Jacobians and compliance matrices along the robot.
//! * [`ctr`]: concentric-tube robots (Rucker–Jones–Webster model, Jacobians, servoing).
//! * [`tdcr`]: tendon-driven continuum robots (Rucker–Webster model with general routing,
//!   Cosserat or Kirchhoff backbone; Jacobians, compliance, stability, cold continuation).
//! * [`robot`]: what every robot solver shares: one options type with the robot's defaults, one
//!   solution type, one type of a solution with its sensitivities (and the warm path inside).
//! * [`metrics`]: the papers' error metrics and the collocation paper's benchmark load set.
//! * [`reference`](mod@reference): analytic oracles (elliptic integrals, the large-deflection cantilever,
//!   constant curvature under a pure moment).
//!
//! # Example
//! ```
//! use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
//! use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
//! use nalgebra::Vector3;
//!
//! let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
//! let mut solver = CollocationSolver::new(&rod, CollocationOptions::default())?;
//! let stats = solver.solve(&Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::zeros()))?;
//! let tip = solver.world_from_tip().translation.vector;
//! assert!(stats.termination.converged() && tip.y > 0.1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! This crate does no file or terminal I/O and never prints; frames, units and orderings follow
//! `CONVENTIONS.md` (SI units, world-frame loads, body-frame curvature, linear-first six-vectors).

pub mod ctr;
pub mod error;
pub mod fixtures;
pub mod integrate;
pub mod jacobian;
pub mod load;
pub mod metrics;
pub mod reference;
pub mod robot;
pub mod rod;
pub mod solver;
pub mod tdcr;

pub use error::{ModelError, SolveError};
pub use load::Wrench;
pub use rod::{CrossSection, Material, Rod, RodBuilder};
pub use solver::{RodSample, RodSolver, SolveStats, Termination};
