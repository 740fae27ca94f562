//! Tendon-displacement (length) control with slack.
//!
//! # The problem
//! The displacement `q_i` (m) is how far tendon i has been pulled in at the base, measured from
//! the reference configuration — the straight, unloaded robot — where its length is
//! `ℓ⁰_i = ∫₀^σ ‖e₃ + r_i′(s)‖ ds` (the integrand is `√(1 + ρ′² + ρ²ω²)`, integrated by
//! Simpson's rule on each routing piece). The free length beyond the base is then
//! `ℓ⁰_i − q_i`, and each tendon is either
//!
//! ```text
//! taut:   τ_i ≥ 0  and  ℓ_i(τ) = ℓ⁰_i − q_i
//! slack:  τ_i = 0  and  ℓ_i(τ) ≤ ℓ⁰_i − q_i      (its path is no longer than the tendon)
//! ```
//!
//! where `ℓ_i(τ)` is the path length `∫ ‖p_i′‖ ds` of the equilibrium under the tensions τ
//! (and the wrench), shear and extension of the backbone included.
//!
//! # The method
//! An active-set Newton iteration on the tensions of the taut tendons: `∂ℓ/∂τ` by forward
//! differences of warm re-solves (one per taut tendon and iteration), a tendon whose tension
//! would become negative is made slack (τ = 0), a slack tendon whose path grows longer than the
//! tendon is made taut again. Converged when every taut tendon's length is within 1 nm of its
//! target, every slack one no longer, and every tension ≥ 0.

use super::{TdcrSolution, TdcrSolver};
use crate::jacobian::RobotModel;
use crate::solver::Termination;
use crate::tdcr::TdcrError;
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{DMatrix, DVector};

/// Length tolerance of the displacement solve (m).
const LENGTH_TOLERANCE: f64 = 1e-9;

/// Outer (active-set Newton) iterations before giving up.
const MAX_OUTER: usize = 40;

/// Simpson intervals per routing piece for the reference lengths.
const SIMPSON: usize = 64;

/// An equilibrium under tendon displacements.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplacementSolution {
    /// The equilibrium (for the tensions below).
    pub solution: TdcrSolution,
    /// The tensions found (N), one per tendon; 0 for a slack tendon.
    pub tensions: Vec<f64>,
    /// Which tendons are slack (τ = 0, path shorter than the tendon).
    pub slack: Vec<bool>,
    /// Each tendon's path length at the equilibrium (m).
    pub tendon_lengths: Vec<f64>,
    /// Each tendon's reference length `ℓ⁰_i` (m): the straight, unloaded robot's.
    pub reference_lengths: Vec<f64>,
    /// The largest length error of a taut tendon (m).
    pub length_residual: f64,
    /// Active-set Newton iterations.
    pub iterations: usize,
    /// Equilibrium solves over all iterations (the finite differences included).
    pub solves: usize,
}

impl TdcrSolver<'_> {
    /// Each tendon's length on the straight, unloaded robot (m).
    pub fn reference_lengths(&self) -> Vec<f64> {
        let robot = self.model.robot();
        (0..robot.tendon_count())
            .map(|i| {
                robot.tendon_paths().get(i).map_or(0.0, |t| {
                    t.pieces
                        .iter()
                        .map(|p| {
                            let h = (p.end - p.start) / SIMPSON as f64;
                            let f = |s: f64| {
                                let o = p.offset(s);
                                (nalgebra::Vector3::z() + o.dr).norm()
                            };
                            let mut acc = f(p.start) + f(p.end);
                            for k in 1..SIMPSON {
                                let wgt = if k % 2 == 1 { 4.0 } else { 2.0 };
                                acc += wgt * f(p.start + k as f64 * h);
                            }
                            acc * h / 3.0
                        })
                        .sum()
                })
            })
            .collect()
    }

    /// Tendon lengths at the equilibrium for `tau`, warm-started; counts the solve.
    fn lengths_at(
        &mut self,
        tau: &[f64],
        w: &Wrench,
        sol: &mut TdcrSolution,
        solves: &mut usize,
        out: &mut [f64],
    ) -> Result<(), TdcrError> {
        *solves += 1;
        self.solve_only(tau, w, sol, true)?;
        let unknowns: Vec<f64> = self.js.unknowns().to_vec();
        self.pass.run_unsampled(&unknowns, tau, w)?;
        out.copy_from_slice(self.pass.extra_at_end());
        Ok(())
    }

    /// Solves for tendon displacements `displacements` (m, pulled in at the base, one per
    /// tendon; negative values release a tendon) and tip wrench `w`, with slack (module docs).
    /// Warm-starts from the last solution's tensions. Not allocation-free (its Newton system
    /// is dense and sized by the taut set).
    ///
    /// ```
    /// use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolver, TendonRobot};
    /// use cosserat::Wrench;
    ///
    /// let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    /// let mut solver = TdcrSolver::new(&model, TdcrOptions::default())?;
    /// // Pull tendon 1 by 1 mm and release the others (all but tendon 4, which runs beside
    /// // tendon 1 and goes slack on the inside of the bend).
    /// let q = [1e-3, -1e-3, -1e-3, 0.0, -1e-3, -1e-3];
    /// let r = solver.solve_displacements(&q, &Wrench::zero())?;
    /// assert!(r.tensions[0] > 0.0 && !r.slack[0]);
    /// assert_eq!(r.slack[1..], [true; 5]);
    /// assert!(r.length_residual < 1e-9);
    /// # Ok::<(), cosserat::tdcr::TdcrError>(())
    /// ```
    pub fn solve_displacements(
        &mut self,
        displacements: &[f64],
        w: &Wrench,
    ) -> Result<DisplacementSolution, TdcrError> {
        let m = self.model.actuator_dim();
        if displacements.len() != m {
            return Err(TdcrError::ActuationLength {
                expected: m,
                got: displacements.len(),
            });
        }
        if let Some(v) = displacements.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "tendon displacement",
                value: *v,
                requirement: "finite",
            }
            .into());
        }
        w.validate()?;
        let reference = self.reference_lengths();
        let target: Vec<f64> = reference
            .iter()
            .zip(displacements)
            .map(|(l, q)| l - q)
            .collect();
        let mut tau: Vec<f64> = if self.anchor.warm {
            self.anchor.q.clone()
        } else {
            vec![0.0; m]
        };
        let mut taut: Vec<bool> = tau
            .iter()
            .zip(displacements)
            .map(|(t, q)| *t > 0.0 || *q > 0.0)
            .collect();
        let mut sol = TdcrSolution::empty();
        let (mut lengths, mut probe) = (vec![0.0; m], vec![0.0; m]);
        let mut solves = 0;
        let scales = self.scales.0.clone();
        let mut last_residual = f64::NAN;
        for iteration in 1..=MAX_OUTER {
            self.lengths_at(&tau, w, &mut sol, &mut solves, &mut lengths)?;
            let g: Vec<f64> = lengths.iter().zip(&target).map(|(l, t)| l - t).collect();
            // A slack tendon whose path is longer than the tendon must carry tension.
            let mut changed = false;
            for i in 0..m {
                if !taut[i] && g[i] > LENGTH_TOLERANCE {
                    taut[i] = true;
                    changed = true;
                }
            }
            let residual = (0..m)
                .filter(|&i| taut[i])
                .fold(0.0f64, |r, i| r.max(g[i].abs()));
            last_residual = residual;
            if !changed && residual <= LENGTH_TOLERANCE {
                let stability = if self.options.stability_check {
                    Some(self.js.stability_at_solution(&tau, w)?)
                } else {
                    None
                };
                sol.stability = stability;
                return Ok(DisplacementSolution {
                    solution: sol,
                    slack: taut.iter().map(|t| !t).collect(),
                    tensions: tau,
                    tendon_lengths: lengths,
                    reference_lengths: reference,
                    length_residual: residual,
                    iterations: iteration,
                    solves,
                });
            }
            // Newton on the taut set: ∂ℓ_A/∂τ_A by forward differences.
            let active: Vec<usize> = (0..m).filter(|&i| taut[i]).collect();
            let k = active.len();
            let mut jac = DMatrix::zeros(k, k);
            for (c, &j) in active.iter().enumerate() {
                let h = 1e-5 * scales[j].max(tau[j]);
                let mut tp = tau.clone();
                tp[j] += h;
                self.lengths_at(&tp, w, &mut sol, &mut solves, &mut probe)?;
                for (r, &i) in active.iter().enumerate() {
                    jac[(r, c)] = (probe[i] - lengths[i]) / h;
                }
            }
            let rhs = DVector::from_iterator(k, active.iter().map(|&i| -g[i]));
            let Some(step) = jac.lu().solve(&rhs) else {
                return Err(SolveError::SingularShootingJacobian {
                    pivot: 0.0,
                    largest_entry: f64::NAN,
                }
                .into());
            };
            for (r, &i) in active.iter().enumerate() {
                tau[i] += step[r];
                if tau[i] < 0.0 {
                    // It would have to push: slack.
                    tau[i] = 0.0;
                    taut[i] = false;
                }
            }
        }
        Err(SolveError::DidNotConverge {
            reason: Termination::MaxIterations,
            iterations: MAX_OUTER,
            residual_norm: last_residual,
            last_iterate: tau,
            continuation_tried: false,
        }
        .into())
    }
}
