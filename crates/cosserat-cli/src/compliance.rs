//! `--compliance dp|ivp-fd|bvp-fd`: the tip (and sample) compliance of a solved rod by one of the
//! Jacobian paper's three methods, through the general model form (`cosserat::jacobian`).
//!
//! The rod solver's solution seeds the model's shooting unknowns u(0), so the Jacobian solver's
//! BVP solve is a one- or two-iteration polish at its own (tight) integrator setting; the
//! compliance is then computed at that solution.

use crate::args::ComplianceArg;
use anyhow::{Context, Result};
use cosserat::jacobian::{
    JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver, RodModel,
};
use cosserat::{RodSolver, Wrench};
use nalgebra::Matrix6;

impl ComplianceArg {
    /// The library method.
    pub fn method(self) -> JacobianMethod {
        match self {
            Self::Dp => JacobianMethod::DerivativePropagation,
            Self::IvpFd => JacobianMethod::IvpFiniteDifferences,
            Self::BvpFd => JacobianMethod::BvpFiniteDifferences,
        }
    }

    /// The name used in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dp => "dp",
            Self::IvpFd => "ivp-fd",
            Self::BvpFd => "bvp-fd",
        }
    }
}

/// Rows of a 6 × 6 matrix.
pub fn rows6(m: &Matrix6<f64>) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Options of the Jacobian solver: the library defaults (Dormand–Prince 5 at a fixed 1 mm step,
/// Newton tolerance 1e-12) with `arc_lengths` as the sample points.
pub fn options(arc_lengths: &[f64]) -> JacobianOptions {
    JacobianOptions {
        arc_lengths: arc_lengths.to_vec(),
        ..JacobianOptions::default()
    }
}

/// The base-pose actuators of the rod model, at the rod's own base pose: the zero twist.
pub const BASE_TWIST: [f64; 6] = [0.0; 6];

/// Compliance of `rod_solver`'s current solution for `wrench`, using `jacobian` (built for
/// `model`, a `RodModel` of the same rod).
pub fn compute(
    jacobian: &mut JacobianSolver<'_, RodModel>,
    method: ComplianceArg,
    rod_solver: &dyn RodSolver,
    wrench: &Wrench,
) -> Result<JacobianResult> {
    let u0 = rod_solver.sample(0.0)?.curvature;
    jacobian.set_unknowns(u0.as_slice())?;
    jacobian
        .solve(&BASE_TWIST, wrench)
        .context("the compliance's shooting solve")?;
    Ok(jacobian.jacobian_at_solution(method.method(), &BASE_TWIST, wrench)?)
}
