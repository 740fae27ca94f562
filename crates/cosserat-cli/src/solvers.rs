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
        #[serde(skip_serializing_if = "Option::is_none")]
        steps: Option<usize>,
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

/// Fixed-step count used by rk4/ab4 when `--step` is not given.
pub const DEFAULT_FIXED_STEPS: usize = 200;

/// Validates `args` for `rod` and returns the settings they describe.
pub fn settings(args: &SolverArgs, rod: &Rod) -> Result<Settings> {
    Ok(match args.method {
        Method::Collocation => {
            if args.step.is_some() || args.tolerance.is_some() {
                bail!("--step and --tolerance apply to --method shooting only");
            }
            if !matches!(args.magnus_order, 4 | 6) {
                bail!("--magnus-order must be 4 or 6, got {}", args.magnus_order);
            }
            Settings::Collocation {
                nodes: args.nodes,
                magnus_order: args.magnus_order,
                omitted_equation: match args.omitted_equation {
                    OmittedArg::NearestBase => "nearest-base",
                    OmittedArg::NearestTip => "nearest-tip",
                },
            }
        }
        Method::Shooting => match args.integrator {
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
                    tolerance: Some(tolerance),
                }
            }
            IntegratorArg::Rk4 | IntegratorArg::Ab4 => {
                if let Some(t) = args.tolerance {
                    bail!("--tolerance {t} applies to dp45 only; use --step with rk4 and ab4");
                }
                let steps = match args.step {
                    None => DEFAULT_FIXED_STEPS,
                    Some(h) if h.is_finite() && h > 0.0 => {
                        let n = (rod.length() / h).ceil();
                        if n > 1e7 {
                            bail!("--step {h} gives {n} steps over L = {} m", rod.length());
                        }
                        n.max(1.0) as usize
                    }
                    Some(h) => bail!("--step must be finite and > 0, got {h}"),
                };
                let integrator = if args.integrator == IntegratorArg::Rk4 {
                    "rk4"
                } else {
                    "ab4"
                };
                Settings::Shooting {
                    integrator,
                    steps: Some(steps),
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
