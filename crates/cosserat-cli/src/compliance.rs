//! `--compliance dp|ivp-fd|bvp-fd|ift`: the tip (and sample) compliance of a solved rod by one of
//! the Jacobian paper's three methods, through the general model form (`cosserat::jacobian`), or
//! by the implicit-function theorem on the collocation solution.
//!
//! The rod solver's solution seeds the model's shooting unknowns u(0), so the Jacobian solver's
//! BVP solve is a one- or two-iteration polish at its own (tight) integrator setting; the
//! compliance is then computed at that solution.

use crate::args::ComplianceArg;
use crate::solvers::Settings;
use anyhow::{Context, Result, bail};
use cosserat::jacobian::{
    JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver, RodModel,
};
use cosserat::solver::collocation::CollocationSolver;
use cosserat::{RodSolver, Wrench};
use nalgebra::Matrix6;

impl ComplianceArg {
    /// The Jacobian paper's method (`None` for the collocation IFT).
    pub fn method(self) -> Option<JacobianMethod> {
        match self {
            Self::Dp => Some(JacobianMethod::DerivativePropagation),
            Self::IvpFd => Some(JacobianMethod::IvpFiniteDifferences),
            Self::BvpFd => Some(JacobianMethod::BvpFiniteDifferences),
            Self::Ift => None,
        }
    }

    /// The name used in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dp => "dp",
            Self::IvpFd => "ivp-fd",
            Self::BvpFd => "bvp-fd",
            Self::Ift => "ift",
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

/// The compliance at the tip and at each sample arc length.
pub struct Compliances {
    /// At the tip.
    pub tip: Matrix6<f64>,
    /// At each requested arc length, in order.
    pub samples: Vec<Matrix6<f64>>,
    /// The stability test, where the method's pass ran it (derivative propagation).
    pub stability: Option<cosserat::jacobian::Stability>,
}

/// Where the compliance comes from: the general model form's solver for the Jacobian paper's
/// methods, or a collocation solver for the implicit-function theorem.
pub enum Engine<'m> {
    /// Derivative propagation or finite differences on the rod model.
    Jacobian(JacobianMethod, Box<JacobianSolver<'m, RodModel>>),
    /// The collocation solution's own compliance.
    Collocation(Box<CollocationSolver>),
}

impl<'m> Engine<'m> {
    /// The engine for `method`; `model` is the rod model of `rod`, `arc_lengths` the samples.
    pub fn new(
        method: ComplianceArg,
        settings: &Settings,
        model: &'m RodModel,
        arc_lengths: &[f64],
    ) -> Result<Self> {
        match method.method() {
            Some(m) => Ok(Self::Jacobian(
                m,
                Box::new(JacobianSolver::new(model, options(arc_lengths))?),
            )),
            None => {
                let Some(o) = crate::solvers::collocation_options(settings) else {
                    bail!("--compliance ift needs --method collocation");
                };
                Ok(Self::Collocation(Box::new(CollocationSolver::new(
                    model.rod(),
                    o,
                )?)))
            }
        }
    }

    /// Whether derivative propagation also runs the stability test in its pass.
    pub fn set_stability_test(&mut self, on: bool) {
        if let Self::Jacobian(_, j) = self {
            j.set_stability_test(on);
        }
    }

    /// Compliance of `rod_solver`'s current solution for `wrench` at the tip and `arc_lengths`.
    pub fn compute(
        &mut self,
        rod_solver: &dyn RodSolver,
        wrench: &Wrench,
        arc_lengths: &[f64],
    ) -> Result<Compliances> {
        match self {
            Self::Jacobian(method, jacobian) => {
                let u0 = rod_solver.sample(0.0)?.curvature;
                jacobian.set_unknowns(u0.as_slice())?;
                jacobian
                    .solve(&BASE_TWIST, wrench)
                    .context("the compliance's shooting solve")?;
                let r: JacobianResult =
                    jacobian.jacobian_at_solution(*method, &BASE_TWIST, wrench)?;
                Ok(Compliances {
                    tip: r.tip.compliance,
                    samples: r.samples.iter().map(|p| p.compliance).collect(),
                    stability: r.stability,
                })
            }
            Self::Collocation(c) => {
                // The same discretisation as the rod solver: its unknowns already solve it.
                c.set_unknowns(rod_solver.unknowns())?;
                c.solve_from_current(wrench)
                    .context("the compliance's collocation solve")?;
                let mut samples = Vec::with_capacity(arc_lengths.len());
                for &s in arc_lengths {
                    samples.push(c.compliance_at(s)?.compliance);
                }
                Ok(Compliances {
                    tip: c.compliance()?,
                    samples,
                    stability: None,
                })
            }
        }
    }
}
