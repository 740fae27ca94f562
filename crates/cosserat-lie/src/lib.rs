//! Lie-group math for `cosserat`: SO(3) and SE(3) on top of nalgebra.
//!
//! This crate knows nothing about rods. It provides the maps the solvers need:
//! hat/vee, closed-form exponentials and logarithms with small-angle Taylor branches,
//! the SO(3) left/right Jacobians (`dexp`) and their inverses, and the SE(3) adjoints.
//!
//! # Conventions
//! * Rotations are [`nalgebra::Rotation3`], rigid transforms are
//!   [`nalgebra::IsometryMatrix3`] named `parent_from_child` (`world_from_tip`).
//! * A [`Twist`] has an `angular` part ω and a `linear` part v. Whenever a twist is written as a
//!   6-vector or acted on by a 6×6 matrix in this crate, the order is **linear first**,
//!   `[v; ω]`, as in `CONVENTIONS.md` and the Jacobian paper (`Ad_g = [[R, p̂R], [0, R]]`).
//!
//! # Example
//! ```
//! use approx::assert_relative_eq;
//! use cosserat_lie::so3;
//! use nalgebra::Vector3;
//!
//! let w = Vector3::new(0.3, -1.2, 2.0);
//! let r = so3::exp(&w);
//! assert_relative_eq!(so3::log(&r), w, epsilon = 1e-14);
//! ```

pub mod se3;
pub mod so3;

pub use se3::Twist;
