//! Turns the solver arguments into a validated library solver and a description of its settings.

use crate::args::{IntegratorArg, Method, OmittedArg, SolverArgs};
use anyhow::{Result, bail};
use cosserat::solver::NewtonOptions;
use cosserat::solver::collocation::{
    CollocationOptions, CollocationSolver, MagnusOrder, OmittedEquation,
};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{Rod, RodSolver};
use serde::Serialize;

/// The settings a solve ran with, as printed in JSON output and tables.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Settings {
    /// Collocation settings.
    Collocation {
        /// Polynomial degree n.
        nodes: usize,
        /// Magnus order, 4 or 6.
        magnus_order: u32,
        /// `nearest-base` (default) or `nearest-tip` (the paper's eq. 13).
        omitted_equation: &'static str,
    },
    /// Shooting settings.
    Shooting {
        /// `rk4`, `dp45` or `ab4`.
        integrator: &'static str,
        /// Fixed-step schemes: the number of steps.
        #[serde(skip)]
        steps: Option<usize>,
        /// Fixed-step schemes: the maximum step (m) that gave `steps` (`--step`), when known.
        #[serde(skip_serializing_if = "Option::is_none")]
        step: Option<f64>,
        /// Dormand–Prince: the local error tolerance.
        #[serde(skip_serializing_if = "Option::is_none")]
        tolerance: Option<f64>,
    },
}

impl Settings {
    /// Collocation with the default omitted equation.
    pub fn collocation(nodes: usize, magnus_order: u32) -> Self {
        Self::Collocation {
            nodes,
            magnus_order,
            omitted_equation: "nearest-base",
        }
    }

    /// Collocation exactly as the paper's eq. 13 (the equation nearest the tip left out).
    pub fn paper_collocation(nodes: usize, magnus_order: u32) -> Self {
        Self::Collocation {
            nodes,
            magnus_order,
            omitted_equation: "nearest-tip",
        }
    }
}

impl std::fmt::Display for Settings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Collocation {
                nodes,
                magnus_order,
                omitted_equation,
            } => {
                write!(f, "collocation n = {nodes}, Magnus order {magnus_order}")?;
                if *omitted_equation == "nearest-tip" {
                    write!(f, " (paper's eq. 13)")?;
                }
                Ok(())
            }
            Self::Shooting {
                integrator,
                steps,
                tolerance,
                ..
            } => {
                write!(f, "shooting {integrator}")?;
                if let Some(n) = steps {
                    write!(f, ", {n} steps")?;
                }
                if let Some(t) = tolerance {
                    write!(f, ", tolerance {t:e}")?;
                }
                Ok(())
            }
        }
    }
}

/// Dormand–Prince tolerance of the default shooting solve (the library's default: tip within
/// 1e-8 L of the elliptic-integral solution, mean e_p ≈ 3e-7 % on the paper's benchmark set).
pub const DEFAULT_DP45_TOLERANCE: f64 = ShootingOptions::DEFAULT_TOLERANCE;

/// Fixed-step count of rk4/ab4 on the collocation paper's 0.2 m rod at the default step.
pub const DEFAULT_FIXED_STEPS: usize = 200;

/// Validates `args` for `rod` and returns the settings they describe. An option of the other
/// method is an error, not silently ignored.
pub fn settings(args: &SolverArgs, rod: &Rod) -> Result<Settings> {
    let defaults = CollocationOptions::default();
    Ok(match args.method {
        Method::Collocation => {
            if args.integrator.is_some() || args.step.is_some() || args.tolerance.is_some() {
                bail!("--integrator, --step and --tolerance apply to --method shooting only");
            }
            let magnus_order = args.magnus_order.unwrap_or(match defaults.magnus_order {
                MagnusOrder::Four => 4,
                MagnusOrder::Six => 6,
            });
            if !matches!(magnus_order, 4 | 6) {
                bail!("--magnus-order must be 4 or 6, got {magnus_order}");
            }
            Settings::Collocation {
                nodes: args.nodes.unwrap_or(defaults.nodes),
                magnus_order,
                omitted_equation: match args.omitted_equation {
                    Some(OmittedArg::NearestTip) => "nearest-tip",
                    Some(OmittedArg::NearestBase) => "nearest-base",
                    None => match defaults.omitted_equation {
                        OmittedEquation::NearestTip => "nearest-tip",
                        OmittedEquation::NearestBase => "nearest-base",
                    },
                },
            }
        }
        Method::Shooting if args.nodes.is_some() || args.magnus_order.is_some() => {
            bail!("--nodes and --magnus-order apply to --method collocation only")
        }
        Method::Shooting if args.omitted_equation.is_some() => {
            bail!("--omitted-equation applies to --method collocation only")
        }
        Method::Shooting => match args.integrator.unwrap_or(IntegratorArg::Dp45) {
            IntegratorArg::Dp45 => {
                if let Some(h) = args.step {
                    bail!("--step {h} applies to the fixed-step integrators (rk4, ab4), not dp45");
                }
                let tolerance = args.tolerance.unwrap_or(DEFAULT_DP45_TOLERANCE);
                if !(tolerance.is_finite() && tolerance > 0.0) {
                    bail!("--tolerance must be finite and > 0, got {tolerance}");
                }
                Settings::Shooting {
                    integrator: "dp45",
                    steps: None,
                    step: None,
                    tolerance: Some(tolerance),
                }
            }
            IntegratorArg::Rk4 | IntegratorArg::Ab4 => {
                if let Some(t) = args.tolerance {
                    bail!("--tolerance {t} applies to dp45 only; use --step with rk4 and ab4");
                }
                let h = args.step.unwrap_or(ShootingOptions::DEFAULT_STEP);
                if !(h.is_finite() && h > 0.0) {
                    bail!("--step must be finite and > 0, got {h}");
                }
                if rod.length() / h > 1e7 {
                    bail!(
                        "--step {h} gives more than 1e7 steps over L = {} m",
                        rod.length()
                    );
                }
                let steps = ShootingOptions::step_count(rod.length(), h);
                let integrator = if args.integrator == Some(IntegratorArg::Rk4) {
                    "rk4"
                } else {
                    "ab4"
                };
                Settings::Shooting {
                    integrator,
                    steps: Some(steps),
                    step: Some(h),
                    tolerance: None,
                }
            }
        },
    })
}

/// The collocation options the settings describe (`None` for shooting).
pub fn collocation_options(settings: &Settings) -> Option<CollocationOptions> {
    match *settings {
        Settings::Collocation {
            nodes,
            magnus_order,
            omitted_equation,
        } => Some(collocation_options_of(
            nodes,
            magnus_order,
            omitted_equation,
        )),
        Settings::Shooting { .. } => None,
    }
}

fn collocation_options_of(
    nodes: usize,
    magnus_order: u32,
    omitted_equation: &str,
) -> CollocationOptions {
    CollocationOptions {
        nodes,
        magnus_order: if magnus_order == 4 {
            MagnusOrder::Four
        } else {
            MagnusOrder::Six
        },
        omitted_equation: if omitted_equation == "nearest-tip" {
            OmittedEquation::NearestTip
        } else {
            OmittedEquation::NearestBase
        },
        newton: NewtonOptions::default(),
    }
}

/// Builds the solver the settings describe, with default Newton options.
pub fn build(settings: &Settings, rod: &Rod) -> Result<Box<dyn RodSolver>> {
    build_with(settings, rod, NewtonOptions::default())
}

/// Builds the solver the settings describe with the given Newton options.
pub fn build_with(
    settings: &Settings,
    rod: &Rod,
    newton: NewtonOptions,
) -> Result<Box<dyn RodSolver>> {
    Ok(match *settings {
        Settings::Collocation {
            nodes,
            magnus_order,
            omitted_equation,
        } => {
            let options = CollocationOptions {
                newton,
                ..collocation_options_of(nodes, magnus_order, omitted_equation)
            };
            Box::new(CollocationSolver::new(rod, options)?)
        }
        Settings::Shooting {
            integrator,
            steps,
            tolerance,
            ..
        } => {
            let integrator = match (integrator, steps, tolerance) {
                ("rk4", Some(steps), _) => IntegratorKind::Rk4 { steps },
                ("ab4", Some(steps), _) => IntegratorKind::AdamsBashforth4 { steps },
                (_, _, Some(tolerance)) => IntegratorKind::DormandPrince45 { tolerance },
                _ => bail!("inconsistent shooting settings {settings}"),
            };
            let options = ShootingOptions { integrator, newton };
            Box::new(ShootingSolver::new(rod, options)?)
        }
    })
}

/// [`settings`] then [`build`].
pub fn from_args(args: &SolverArgs, rod: &Rod) -> Result<(Settings, Box<dyn RodSolver>)> {
    let s = settings(args, rod)?;
    if args.max_iterations == 0 {
        bail!("--max-iterations must be at least 1");
    }
    let newton = NewtonOptions {
        max_iterations: args.max_iterations,
        ..NewtonOptions::default()
    };
    let solver = build_with(&s, rod, newton)?;
    Ok((s, solver))
}
