//! Loads applied to the rod. Distributed loads live on the [`crate::Rod`]; the tip wrench is
//! given per solve, since it is what changes from one solve to the next in a control loop.

use crate::ModelError;
use nalgebra::{Vector3, Vector6};

/// A wrench applied at the rod's tip, **world frame**: force `f` (N) and moment `l` (N·m).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    /// Force in the world frame (N).
    pub force: Vector3<f64>,
    /// Moment in the world frame (N·m).
    pub moment: Vector3<f64>,
}

impl Wrench {
    /// A wrench from its world-frame force and moment.
    pub fn new(force: Vector3<f64>, moment: Vector3<f64>) -> Self {
        Self { force, moment }
    }

    /// The zero wrench.
    pub fn zero() -> Self {
        Self::default()
    }

    /// The 6-vector `[f; l]` (force first, `CONVENTIONS.md`).
    pub fn to_force_first(&self) -> Vector6<f64> {
        Vector6::new(
            self.force.x,
            self.force.y,
            self.force.z,
            self.moment.x,
            self.moment.y,
            self.moment.z,
        )
    }

    /// The wrench of a force-first 6-vector `[f; l]`.
    pub fn from_force_first(w: &Vector6<f64>) -> Self {
        Self {
            force: Vector3::new(w[0], w[1], w[2]),
            moment: Vector3::new(w[3], w[4], w[5]),
        }
    }

    /// The wrench scaled by `k` (load continuation, ramps).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            force: self.force * k,
            moment: self.moment * k,
        }
    }

    /// Checks that every component is finite.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, v) in [("tip force", &self.force), ("tip moment", &self.moment)] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(ModelError::InvalidParameter {
                    name,
                    value: *x,
                    requirement: "finite",
                });
            }
        }
        Ok(())
    }
}
