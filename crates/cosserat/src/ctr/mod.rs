//! Concentric-tube robots (CTR): the externally loaded, torsionally compliant model of Rucker,
//! Jones & Webster (2010) as written in the Jacobian paper's eq. 17, in the general model form
//! of [`crate::jacobian`], so that all three Jacobian methods apply.
//!
//! * [`CtrRobot`], [`Tube`]: the validated robot description and the validity rules of a
//!   configuration `q = (α₁ … α_n, β₁ … β_n)` (`CONVENTIONS.md`); [`CtrRobot::table1`] is the
//!   Jacobian paper's Table I robot.
//! * [`CtrModel`]: the model (states, segments, transitions, base/distal conditions and every
//!   partial; see [`model`]).
//! * [`CtrSolver`]: warm-started solves, shapes along s ([`CtrSample`]), `J^s`, `C^s`, `∂p/∂q`
//!   at any s by any [`crate::jacobian::JacobianMethod`], and the elastic-stability test ([`crate::jacobian::stability`]).
//! * [`table2_configurations`]: the 100 evenly distributed valid configurations of the
//!   Table II timing study.
//! * [`servo`]: damped-least-squares resolved-rate servoing along a letter "V" (Figs. 2–3).
//!
//! Frames: tube 1's material frame is the backbone frame; s = 0 is the entry point; the tip
//! wrench acts at tube 1's tip `s = β₁ + L₁`, world frame; `J^s` columns are α₁…α_n then
//! β₁…β_n, rows `[v; ω]`.

mod error;
pub mod model;
mod robot;
mod sample;
pub mod servo;
mod solver;

pub use crate::error::{PathFailure, PathStop, StepRejection};
pub use error::CtrError;
pub use model::CtrModel;
pub use robot::{CtrRobot, Tube};
pub use sample::{SplitMix64, random_configurations, table2_configurations};
pub use solver::{
    Ctr, CtrJacobians, CtrOptions, CtrSample, CtrSolution, CtrSolver, compliance_test,
};
