//! Cross-sections and materials.

use super::positive;
use crate::ModelError;
use std::f64::consts::PI;

/// A uniform circular cross-section: solid or tube.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CrossSection {
    /// A solid circle of the given radius (m).
    Solid {
        /// Radius (m).
        radius: f64,
    },
    /// A tube (annulus) with inner and outer radius (m).
    Tube {
        /// Inner radius (m), `0 ≤ inner < outer`.
        inner_radius: f64,
        /// Outer radius (m).
        outer_radius: f64,
    },
}

impl CrossSection {
    /// A solid circular section of radius `radius` (m).
    pub fn solid(radius: f64) -> Result<Self, ModelError> {
        positive("radius", radius)?;
        Ok(Self::Solid { radius })
    }

    /// A tube of inner and outer radius (m).
    pub fn tube(inner_radius: f64, outer_radius: f64) -> Result<Self, ModelError> {
        positive("outer_radius", outer_radius)?;
        if !(inner_radius.is_finite() && inner_radius >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "inner_radius",
                value: inner_radius,
                requirement: "finite and ≥ 0",
            });
        }
        if inner_radius >= outer_radius {
            return Err(ModelError::TubeRadii {
                inner: inner_radius,
                outer: outer_radius,
            });
        }
        Ok(Self::Tube {
            inner_radius,
            outer_radius,
        })
    }

    fn radii(&self) -> (f64, f64) {
        match *self {
            Self::Solid { radius } => (0.0, radius),
            Self::Tube {
                inner_radius,
                outer_radius,
            } => (inner_radius, outer_radius),
        }
    }

    /// Outer radius (m).
    pub fn outer_radius(&self) -> f64 {
        self.radii().1
    }

    /// Area `π (r_o² − r_i²)` (m²).
    pub fn area(&self) -> f64 {
        let (ri, ro) = self.radii();
        PI * (ro * ro - ri * ri)
    }

    /// Second moment of area about a diameter, `I = π (r_o⁴ − r_i⁴) / 4` (m⁴).
    pub fn second_moment_of_area(&self) -> f64 {
        let (ri, ro) = self.radii();
        PI * (ro.powi(4) - ri.powi(4)) / 4.0
    }

    /// Polar moment of area `J = 2I` (m⁴).
    pub fn polar_moment_of_area(&self) -> f64 {
        2.0 * self.second_moment_of_area()
    }
}

/// A linear-elastic isotropic material: Young's modulus E and shear modulus G (Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    youngs_modulus: f64,
    shear_modulus: f64,
}

impl Material {
    /// From E and G (Pa), both finite and positive.
    pub fn new(youngs_modulus: f64, shear_modulus: f64) -> Result<Self, ModelError> {
        positive("youngs_modulus", youngs_modulus)?;
        positive("shear_modulus", shear_modulus)?;
        Ok(Self {
            youngs_modulus,
            shear_modulus,
        })
    }

    /// From E (Pa) and Poisson's ratio ν ∈ (−1, 0.5]: `G = E / (2 (1 + ν))`.
    pub fn from_poisson(youngs_modulus: f64, poisson_ratio: f64) -> Result<Self, ModelError> {
        positive("youngs_modulus", youngs_modulus)?;
        if !(poisson_ratio.is_finite() && poisson_ratio > -1.0 && poisson_ratio <= 0.5) {
            return Err(ModelError::InvalidParameter {
                name: "poisson_ratio",
                value: poisson_ratio,
                requirement: "in (-1, 0.5]",
            });
        }
        Self::new(
            youngs_modulus,
            youngs_modulus / (2.0 * (1.0 + poisson_ratio)),
        )
    }

    /// Young's modulus E (Pa).
    pub fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }

    /// Shear modulus G (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.shear_modulus
    }
}
