//! The rod model: an inextensible, unshearable Kirchhoff rod of uniform section.
//!
//! A [`Rod`] is immutable and validated at construction ([`RodBuilder::build`]); solvers hold a
//! copy and keep their mutable state in their own workspaces.
//!
//! Frames (`CONVENTIONS.md`): the base frame `world_from_base` sits at s = 0 and the undeformed,
//! straight rod runs along its +z axis. Curvature `u(s)` is body-frame (`R' = R û`, `p' = R e₃`),
//! the precurvature `u*` is body-frame and constant, the distributed force is world-frame per metre.

mod equations;
mod section;

pub use section::{CrossSection, Material};

use crate::ModelError;
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};

/// A validated rod model.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::{CrossSection, Material, Rod};
///
/// // The collocation paper's rod: solid Nitinol, 2 mm diameter, 200 mm long, E = 70 GPa, ν = 0.3.
/// let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
/// let ei = 70e9 * std::f64::consts::PI * 1e-12 / 4.0;
/// assert_relative_eq!(rod.stiffness().x, ei, max_relative = 1e-14);
/// assert_relative_eq!(rod.stiffness().z, 70e9 / 2.6 * 2.0 * std::f64::consts::PI * 1e-12 / 4.0, max_relative = 1e-14);
/// # Ok::<(), cosserat::ModelError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Rod {
    length: f64,
    section: CrossSection,
    material: Material,
    precurvature: Vector3<f64>,
    distributed_force: Vector3<f64>,
    world_from_base: IsometryMatrix3<f64>,
    /// diag(EI, EI, GJ)
    stiffness: Vector3<f64>,
}

/// Builder for [`Rod`]: required parameters up front, optional ones by method, checked in
/// [`RodBuilder::build`].
#[derive(Clone, Debug)]
pub struct RodBuilder {
    length: f64,
    section: CrossSection,
    material: Material,
    precurvature: Vector3<f64>,
    distributed_force: Vector3<f64>,
    gravity: Option<(f64, Vector3<f64>)>,
    world_from_base: IsometryMatrix3<f64>,
}

impl RodBuilder {
    /// Constant body-frame precurvature `u*` (1/m).
    pub fn precurvature(mut self, u_star: Vector3<f64>) -> Self {
        self.precurvature = u_star;
        self
    }

    /// A uniform distributed force per unit length, world frame (N/m). Adds to gravity if both
    /// are given.
    pub fn distributed_force(mut self, force_per_length: Vector3<f64>) -> Self {
        self.distributed_force = force_per_length;
        self
    }

    /// Gravity from a density (kg/m³) and an acceleration vector (m/s², world frame):
    /// the distributed force `ρ A g`.
    pub fn gravity(mut self, density: f64, acceleration: Vector3<f64>) -> Self {
        self.gravity = Some((density, acceleration));
        self
    }

    /// The pose of the rod's base (s = 0) in the world frame.
    pub fn base_pose(mut self, world_from_base: IsometryMatrix3<f64>) -> Self {
        self.world_from_base = world_from_base;
        self
    }

    /// Validates and builds the rod.
    pub fn build(self) -> Result<Rod, ModelError> {
        positive("length", self.length)?;
        finite_vector("precurvature", &self.precurvature)?;
        finite_vector("distributed_force", &self.distributed_force)?;
        let base = &self.world_from_base;
        finite_vector("base position", &base.translation.vector)?;
        let r = base.rotation.matrix();
        if let Some(x) = r.iter().find(|x| !x.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "base rotation",
                value: *x,
                requirement: "finite",
            });
        }
        let orth = (r.transpose() * r - Matrix3::identity()).norm();
        if orth > 1e-9 || r.determinant() <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "base rotation (‖RᵀR − I‖)",
                value: orth,
                requirement: "a proper rotation (‖RᵀR − I‖ ≤ 1e-9, det R = +1)",
            });
        }
        let mut distributed_force = self.distributed_force;
        if let Some((density, g)) = self.gravity {
            if !(density.is_finite() && density >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "density",
                    value: density,
                    requirement: "finite and ≥ 0",
                });
            }
            finite_vector("gravity", &g)?;
            distributed_force += g * (density * self.section.area());
        }
        finite_vector("distributed force (with gravity)", &distributed_force)?;
        let i = self.section.second_moment_of_area();
        let j = self.section.polar_moment_of_area();
        let stiffness = Vector3::new(
            self.material.youngs_modulus() * i,
            self.material.youngs_modulus() * i,
            self.material.shear_modulus() * j,
        );
        // Valid radii and moduli can still multiply to 0 or ∞ (a radius of 1e-300 m: r⁴
        // underflows), which no solver can use.
        positive("bending stiffness E I (N m²)", stiffness.x)?;
        positive("torsional stiffness G J (N m²)", stiffness.z)?;
        Ok(Rod {
            length: self.length,
            section: self.section,
            material: self.material,
            precurvature: self.precurvature,
            distributed_force,
            world_from_base: self.world_from_base,
            stiffness,
        })
    }
}

impl Rod {
    /// Starts a builder with the required parameters: length (m), cross-section, material.
    pub fn builder(length: f64, section: CrossSection, material: Material) -> RodBuilder {
        RodBuilder {
            length,
            section,
            material,
            precurvature: Vector3::zeros(),
            distributed_force: Vector3::zeros(),
            gravity: None,
            world_from_base: IsometryMatrix3::identity(),
        }
    }

    /// Length L (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The cross-section.
    pub fn section(&self) -> &CrossSection {
        &self.section
    }

    /// The material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// The diagonal of the stiffness `K = diag(EI, EI, GJ)` (N·m²).
    pub fn stiffness(&self) -> Vector3<f64> {
        self.stiffness
    }

    /// Body-frame precurvature `u*` (1/m).
    pub fn precurvature(&self) -> Vector3<f64> {
        self.precurvature
    }

    /// World-frame distributed force per unit length (N/m), gravity included.
    pub fn distributed_force(&self) -> Vector3<f64> {
        self.distributed_force
    }

    /// Pose of the base (s = 0) in the world frame.
    pub fn world_from_base(&self) -> &IsometryMatrix3<f64> {
        &self.world_from_base
    }

    /// Checks that `s` lies in `[0, L]` (with a relative slack of 1e-12 for rounding).
    pub fn check_arc_length(&self, s: f64) -> Result<f64, ModelError> {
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

    /// The rod as it would be with another base pose (used for base-pose Jacobians and the
    /// rotation-invariance tests).
    pub fn with_base_pose(&self, world_from_base: IsometryMatrix3<f64>) -> Rod {
        Rod {
            world_from_base,
            ..self.clone()
        }
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            requirement: "finite and > 0",
        })
    }
}

fn finite_vector(name: &'static str, v: &Vector3<f64>) -> Result<(), ModelError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(ModelError::InvalidParameter {
            name,
            value: *x,
            requirement: "finite",
        }),
        None => Ok(()),
    }
}
