//! A straight rod under a pure tip moment, in closed form on SE(3).
//!
//! # Derivation
//! With no force (`n ≡ 0`) the moment balance `m' + p' × n = 0` makes the world-frame internal
//! moment constant, `m(s) = l` (the world-frame tip moment). With `m = R K u`, a straight rod
//! (`u* = 0`) and `K = diag(a, a, c)` (`a = EI`, `c = GJ`), the body curvature is
//! `u(s) = K⁻¹ R(s)ᵀ l`. Work in the base frame, `l_b = R(0)ᵀ l`, and try
//!
//! `R(s) = exp(s ŵ) Rz(β s)` with `w = l_b / a`.
//!
//! Then `Rᵀ l_b = Rz(−βs) exp(−s ŵ) l_b = Rz(−βs) l_b` (`w ∥ l_b`), and
//! `R' = R (Rz(−βs) w + β e₃)^`, so `u = Rz(−βs) l_b / a + β e₃`. Matching
//! `K⁻¹ Rz(−βs) l_b` (whose xy part is `(Rz(−βs) l_b)_xy / a`, z part `l_bz / c`, because Rz
//! keeps the z component) requires
//!
//! `β = l_bz (a − c) / (a c)`, so `u_z = l_bz / c`.
//!
//! The centreline `p' = R e₃ = exp(s ŵ) e₃` integrates to `p(s) = J_l(s w) s e₃`, which is the
//! translation of the SE(3) exponential of the body twist `(angular w, linear e₃)`:
//!
//! `world_from_body(s) = world_from_base · exp(s (w, e₃)) · (Rz(β s), 0)`.
//!
//! The centreline is a helix (a circle when `l_bz = 0`: radius `a / ‖l‖` in the plane normal to
//! `l`), and the material frame spins about the tangent at the extra rate β relative to the
//! frame that `exp(s ŵ)` carries. For `a = c` (β = 0) the whole frame is a single exponential.
//!
//! # Example: the circular arc
//! ```
//! use approx::assert_relative_eq;
//! use cosserat::reference::PureMomentRod;
//! use nalgebra::Vector3;
//! let (a, c, mx) = (0.05, 0.04, 0.1);
//! let rod = PureMomentRod::new(0.2, Vector3::new(a, a, c), Vector3::new(mx, 0.0, 0.0))?;
//! let rho = a / mx; // radius 0.5 m; a positive l_x bends the rod toward −y
//! let p = rod.world_from_body(0.2)?.translation.vector;
//! assert_relative_eq!(p, Vector3::new(0.0, -rho * (1.0 - (0.2 / rho).cos()), rho * (0.2 / rho).sin()), epsilon = 1e-15);
//! # Ok::<(), cosserat::ModelError>(())
//! ```

use super::cantilever::require_plain_rod;
use crate::rod::positive;
use crate::{ModelError, Rod, Wrench};
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{IsometryMatrix3, Translation3, Vector3};

/// A straight rod (length `L`, `K = diag(a, a, c)`) clamped at its base and loaded by a pure
/// world-frame tip moment `l`; see the [module docs](self) for the closed form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PureMomentRod {
    length: f64,
    stiffness: Vector3<f64>,
    tip_moment: Vector3<f64>,
    world_from_base: IsometryMatrix3<f64>,
    /// `w = l_b / a` (1/m), base frame.
    bend_rate: Vector3<f64>,
    /// `β = l_bz (a − c) / (a c)` (rad/m).
    extra_twist_rate: f64,
}

impl PureMomentRod {
    /// The rod with identity base pose: length `L` (m), the stiffness diagonal `(a, a, c)` (N·m²)
    /// and the world-frame tip moment `l` (N·m).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] unless `L` and the stiffnesses are finite and positive,
    /// `K_yy = K_xx` (to 1e-12 relative: the closed form needs equal bending stiffnesses) and `l`
    /// is finite.
    pub fn new(
        length: f64,
        stiffness: Vector3<f64>,
        tip_moment: Vector3<f64>,
    ) -> Result<Self, ModelError> {
        Self::with_base_pose(length, stiffness, tip_moment, IsometryMatrix3::identity())
    }

    /// The reference for a [`Rod`] (its length, stiffness and base pose) under the world-frame tip
    /// moment `l` (N·m).
    ///
    /// # Errors
    /// As [`PureMomentRod::new`], and [`ModelError::InvalidParameter`] if the rod has a
    /// precurvature or a distributed load.
    pub fn from_rod(rod: &Rod, tip_moment: Vector3<f64>) -> Result<Self, ModelError> {
        require_plain_rod(rod)?;
        Self::with_base_pose(
            rod.length(),
            rod.stiffness(),
            tip_moment,
            *rod.world_from_base(),
        )
    }

    fn with_base_pose(
        length: f64,
        stiffness: Vector3<f64>,
        tip_moment: Vector3<f64>,
        world_from_base: IsometryMatrix3<f64>,
    ) -> Result<Self, ModelError> {
        positive("length", length)?;
        positive("stiffness.x", stiffness.x)?;
        positive("stiffness.y", stiffness.y)?;
        positive("stiffness.z", stiffness.z)?;
        if (stiffness.y - stiffness.x).abs() > 1e-12 * stiffness.x {
            return Err(ModelError::InvalidParameter {
                name: "stiffness.y",
                value: stiffness.y,
                requirement: "equal to stiffness.x (K = diag(a, a, c): equal bending stiffnesses)",
            });
        }
        if let Some(v) = tip_moment.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "tip_moment",
                value: *v,
                requirement: "finite",
            });
        }
        let (a, c) = (stiffness.x, stiffness.z);
        let l_base = world_from_base.rotation.inverse() * tip_moment;
        Ok(Self {
            length,
            stiffness,
            tip_moment,
            world_from_base,
            bend_rate: l_base / a,
            extra_twist_rate: l_base.z * (a - c) / (a * c),
        })
    }

    /// Length `L` (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The stiffness diagonal `(a, a, c)` (N·m²).
    pub fn stiffness(&self) -> Vector3<f64> {
        self.stiffness
    }

    /// The world-frame tip moment `l` (N·m), which is also the internal moment `m(s)` everywhere.
    pub fn tip_moment(&self) -> Vector3<f64> {
        self.tip_moment
    }

    /// The world-frame tip wrench `(0, l)`: the load to hand a numerical solver.
    pub fn tip_wrench(&self) -> Wrench {
        Wrench::new(Vector3::zeros(), self.tip_moment)
    }

    /// The world-frame internal moment `m(s) = l` (N·m), the same at every `s`.
    pub fn internal_moment(&self) -> Vector3<f64> {
        self.tip_moment
    }

    /// The rate `β = l_bz (a − c) / (a c)` (rad/m) at which the material frame turns about the
    /// tangent relative to the frame `exp(s ŵ)`.
    pub fn extra_twist_rate(&self) -> f64 {
        self.extra_twist_rate
    }

    /// The constant curvature of the centreline, `‖l_b,xy‖ / a` (1/m): the norm of the
    /// bending part of `u`.
    pub fn centreline_bending_curvature(&self) -> f64 {
        self.bend_rate.xy().norm()
    }

    fn check_s(&self, s: f64) -> Result<f64, ModelError> {
        let slack = 1e-12 * self.length;
        if s.is_finite() && s >= -slack && s <= self.length + slack {
            Ok(s.clamp(0.0, self.length))
        } else {
            Err(ModelError::ArcLengthOutOfRange {
                s,
                length: self.length,
            })
        }
    }

    /// `world_from_base · exp(s (w, e₃)) · (Rz(βs), 0)` for an `s` already checked.
    fn pose(&self, s: f64) -> IsometryMatrix3<f64> {
        let screw = se3::exp(&Twist::new(self.bend_rate * s, Vector3::z() * s));
        let spin = so3::exp(&(Vector3::z() * (self.extra_twist_rate * s)));
        self.world_from_base * screw * IsometryMatrix3::from_parts(Translation3::identity(), spin)
    }

    /// The material frame `world_from_body(s) = world_from_base · exp(s (w, e₃)) · (Rz(βs), 0)`.
    ///
    /// # Errors
    /// [`ModelError::ArcLengthOutOfRange`] unless `s ∈ [0, L]` (1e-12 L slack).
    pub fn world_from_body(&self, s: f64) -> Result<IsometryMatrix3<f64>, ModelError> {
        Ok(self.pose(self.check_s(s)?))
    }

    /// The pose of the tip, `world_from_body(L)`.
    pub fn world_from_tip(&self) -> IsometryMatrix3<f64> {
        self.pose(self.length)
    }

    /// Body-frame curvature `u(s) = ((Rz(−βs) l_b)_x / a, (Rz(−βs) l_b)_y / a, l_bz / c)`, equal
    /// to `K⁻¹ R(s)ᵀ l` (1/m).
    ///
    /// # Errors
    /// [`ModelError::ArcLengthOutOfRange`] unless `s ∈ [0, L]` (1e-12 L slack).
    pub fn curvature(&self, s: f64) -> Result<Vector3<f64>, ModelError> {
        let s = self.check_s(s)?;
        let (sn, cs) = (self.extra_twist_rate * s).sin_cos();
        let w = self.bend_rate;
        let a = self.stiffness.x;
        let l_bz = w.z * a;
        // Rz(−βs) (w_x, w_y): rotate the bending part back by βs.
        Ok(Vector3::new(
            cs * w.x + sn * w.y,
            -sn * w.x + cs * w.y,
            l_bz / self.stiffness.z,
        ))
    }
}
