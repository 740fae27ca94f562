//! The shooting solver: integrate the rod's ODE from the base for a guessed base curvature `u(0)`
//! and drive the tip condition to zero by Newton's method, with the exact Jacobian from the
//! variational equations.
//!
//! # Problem (collocation paper sec. II, eqs. 4–5, with precurvature and a distributed force)
//! `R' = R û`, `p' = R e₃`, `u' = −K⁻¹ ( û K (u − u*) + ê₃ Rᵀ n(s) )` with the internal force
//! `n(s) = F + f_d (L − s)` known in closed form, `R(0), p(0)` the base pose, and the tip condition
//! `u(L) = u* + K⁻¹ R(L)ᵀ l` for the world-frame tip wrench `(F, l)`.
//!
//! The solver integrates in the rod's **base frame** (`R(0) = I`, `p(0) = 0`, loads rotated by
//! `world_from_baseᵀ`) and maps results by `world_from_base`; the equations are frame-covariant, so
//! this equals integrating in the world frame, and keeps the base pose exact.
//!
//! # Unknowns and residual
//! Unknowns `[u₀ₓ, u₀ᵧ, u₀𝓏]` = `u(0)` (1/m, body frame). Residual: the dimensionless curvature
//! mismatch at the tip, `r = L (u(L) − u* − K⁻¹ R(L)ᵀ l)`. Scaling by L makes it a rotation angle
//! per rod length (a residual of ε changes the tip angle by about ε), independent of the
//! stiffness; a K-scaled moment mismatch would carry N·m and depend on the section. The Newton
//! tolerance ([`NewtonOptions::residual_tolerance`], default 1e-10) applies to its 2-norm.
//!
//! # Jacobian
//! `∂r/∂u(0)` comes from the variational equations (the `variational` module) integrated with
//! the same method on the same steps; no finite differences are used. It is the Jacobian of the
//! continuous problem, equal to that of the discrete residual up to the integrator's error.
//! Every pass with the sensitivities is recorded (thinned to at most 18 points) for the
//! stability test, which decides from the Newton's last pass, the solution's, without a pass of
//! its own ([`RodSolver::stability_record`], `jacobian/rod_pass.rs`).
//!
//! # Example
//! ```
//! use approx::assert_relative_eq;
//! use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};
//! use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
//! use nalgebra::Vector3;
//!
//! let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
//! let mut solver = ShootingSolver::new(&rod, ShootingOptions::default())?;
//! // A pure tip moment about x bends the rod into a circular arc of curvature l / EI.
//! let l = 0.05;
//! let stats = solver.solve(&Wrench::new(Vector3::zeros(), Vector3::new(l, 0.0, 0.0))).unwrap();
//! assert!(stats.termination.converged());
//! let kappa = l / rod.stiffness().x;
//! assert_relative_eq!(solver.unknowns()[0], kappa, max_relative = 1e-9);
//! let tip = solver.world_from_tip().translation.vector;
//! let (theta, radius) = (kappa * 0.2, 1.0 / kappa);
//! assert_relative_eq!(tip, Vector3::new(0.0, -radius * (1.0 - theta.cos()), radius * theta.sin()), epsilon = 1e-10);
//! # Ok::<(), cosserat::ModelError>(())
//! ```

mod integrators;
pub(crate) mod variational;

#[cfg(test)]
mod tests;

pub use integrators::IntegratorKind;

use crate::integrate::{IntegrationFailure, IntegratorWorkspace};
use integrators::{Sensitivities, State, integrate};
use variational::{P, RodEquations, U, VECTOR_DIM, vec3};

use super::newton::{self, NewtonOptions, NewtonWorkspace, NonlinearSystem};
use super::{RodSample, RodSolver, SolveStats, StabilityRecord};
use crate::jacobian::rod_pass::{PassRecord, RECORD_INTERVALS};
use crate::{ModelError, Rod, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// Options of the [`ShootingSolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShootingOptions {
    /// The integrator of the initial-value problem (default: adaptive Dormand–Prince 5(4) with
    /// tolerance [`ShootingOptions::DEFAULT_TOLERANCE`]).
    pub integrator: IntegratorKind,
    /// The Newton/LM options (default: [`NewtonOptions::default`], residual tolerance 1e-10).
    pub newton: NewtonOptions,
}

impl ShootingOptions {
    /// The default Dormand–Prince tolerance, chosen so the default solve puts the tip within
    /// 1e-8 L of the exact elliptic-integral solution with a wide margin. Measured on the
    /// collocation paper's rod (cantilever under a perpendicular tip force, tip angles 10°–80°),
    /// worst tip error / L for tolerance 1e-8, 1e-9, 1e-10, 1e-11, 1e-12:
    /// 9.3e-10, 7.8e-11, 7.9e-12, 8.5e-13, 3.2e-13, at relative warm-solve costs
    /// 0.5 : 0.7 : 1 : 1.6 : 2.9. On the paper's 2,187-solve set, 1e-8 gives a mean tip error of
    /// 3e-7 % of L (3e-9 L) at about 11,000 warm solves/s on one core — the single-rod issue's
    /// target is 1e-4 % at 5,000/s — so 1e-8 is the default; pass 1e-12 for a reference.
    pub const DEFAULT_TOLERANCE: f64 = 1e-8;

    /// The usual maximum step of the fixed-step integrators (m): 200 steps on the collocation
    /// paper's 0.2 m rod.
    pub const DEFAULT_STEP: f64 = 1e-3;

    /// The fixed-step count over a rod of `length` for the maximum step `step`: `⌈L / H⌉`.
    pub fn step_count(length: f64, step: f64) -> usize {
        ((length / step) * (1.0 - 1e-12)).ceil().max(1.0) as usize
    }

    /// Options with the given integrator and default Newton options.
    pub fn with_integrator(integrator: IntegratorKind) -> Self {
        Self {
            integrator,
            ..Self::default()
        }
    }

    /// The largest fixed step count [`Self::validate`] accepts: a million steps per pass (a pass
    /// of ~0.1 s; a solve takes tens of passes, a continuation hundreds).
    pub const MAX_STEPS: usize = 1_000_000;

    /// Checks every option: step counts in `[1, MAX_STEPS]`, tolerance finite in `[1e-15, 1)`,
    /// Newton residual tolerance finite and > 0.
    pub fn validate(&self) -> Result<(), ModelError> {
        match self.integrator {
            IntegratorKind::Rk4 { steps } | IntegratorKind::AdamsBashforth4 { steps } => {
                if !(1..=Self::MAX_STEPS).contains(&steps) {
                    return Err(ModelError::InvalidOption {
                        name: "integrator steps",
                        value: steps as f64,
                        requirement: "between 1 and 1000000 (ShootingOptions::MAX_STEPS)",
                    });
                }
            }
            IntegratorKind::DormandPrince45 { tolerance } => {
                if !(tolerance.is_finite() && (1e-15..1.0).contains(&tolerance)) {
                    return Err(ModelError::InvalidOption {
                        name: "integrator tolerance",
                        value: tolerance,
                        requirement: "finite and in [1e-15, 1)",
                    });
                }
            }
        }
        let tol = self.newton.residual_tolerance;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(ModelError::InvalidOption {
                name: "newton residual_tolerance",
                value: tol,
                requirement: "finite and > 0",
            });
        }
        Ok(())
    }
}

impl Default for ShootingOptions {
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::DormandPrince45 {
                tolerance: Self::DEFAULT_TOLERANCE,
            },
            newton: NewtonOptions::default(),
        }
    }
}

/// The shooting solver for one [`Rod`] (see the module docs).
///
/// Unknowns: `[u₀ₓ, u₀ᵧ, u₀𝓏]`, the body-frame curvature at the base (1/m). The straight state
/// ([`RodSolver::reset`]) is `u(0) = u*`, the unloaded solution. A warm solve allocates nothing.
///
/// # Safeguard: an a-priori bound on the base moment
/// Every equilibrium has `m(0) = l + ∫₀ᴸ p' × n ds`, so with `‖p'‖ = 1` and
/// `‖n(s)‖ ≤ ‖F‖ + ‖f_d‖ (L − s)`: `‖K (u(0) − u*)‖ = ‖m(0)‖ ≤ M = ‖l‖ + L ‖F‖ + ½ L² ‖f_d‖`.
/// Newton trial points with `‖K (u(0) − u*)‖ > max(2M, 1.5 ‖K (u_start − u*)‖)` are answered with a
/// non-finite residual without integrating, so the line search / Levenberg–Marquardt shortens the
/// step. Without it, a wild first step from the straight rod under a large load (u(0) ~ 10⁵ 1/m,
/// thousands of radians of twist) costs the adaptive integrator tens of thousands of steps.
#[derive(Clone, Debug)]
pub struct ShootingSolver {
    rod: Rod,
    options: ShootingOptions,
    unknowns: [f64; 3],
    wrench: Wrench,
    /// Base-frame tip pose of the current state.
    base_from_tip: (Matrix3<f64>, Vector3<f64>),
    newton: NewtonWorkspace,
    integration: IntegratorWorkspace,
    /// The last Newton pass with the sensitivities, for the stability test.
    record: PassRecord,
}

/// Derivatives of the tip state with respect to the unknowns `u(0)` (columns `u₀ₓ, u₀ᵧ, u₀𝓏`),
/// from the variational equations; see [`ShootingSolver::tip_sensitivities`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipSensitivities {
    /// `Θ(L)`: the tip rotation moves as `R(L) exp((Θ δu₀)^)` (tip body frame, rad per 1/m).
    pub rotation_in_body: Matrix3<f64>,
    /// `∂p(L)/∂u(0)`, world frame (m per 1/m).
    pub position_in_world: Matrix3<f64>,
    /// `∂u(L)/∂u(0)`, tip body frame (dimensionless).
    pub curvature: Matrix3<f64>,
}

/// The residual of one tip wrench, as a [`NonlinearSystem`] over `u(0)`.
struct BoundaryResidual<'a> {
    eq: RodEquations,
    integrator: &'a IntegratorKind,
    ws: &'a mut IntegratorWorkspace,
    /// Trial points with `‖K (u(0) − u*)‖` above this are rejected (non-finite residual) without
    /// integrating; see [`ShootingSolver`]'s docs.
    moment_bound: f64,
    /// The unknowns and base-frame tip pose of the last successful evaluation.
    last: Option<([f64; 3], Matrix3<f64>, Vector3<f64>)>,
    /// The unknowns and the failure of the last evaluation that failed to integrate.
    failure: Option<([f64; 3], IntegrationFailure)>,
    /// Where every pass with the sensitivities is recorded, and the world-frame wrench it is
    /// recorded under.
    record: &'a mut PassRecord,
    wrench: Wrench,
}

impl NonlinearSystem for BoundaryResidual<'_> {
    fn dim(&self) -> usize {
        3
    }

    fn evaluate(&mut self, x: &[f64], residual: &mut [f64], jacobian: Option<&mut [f64]>) {
        let u0 = Vector3::new(x[0], x[1], x[2]);
        let m0 = self
            .eq
            .stiffness
            .component_mul(&(u0 - self.eq.precurvature));
        let tip = if m0.norm() <= self.moment_bound {
            let variations = jacobian.is_some();
            let (sensitivities, record) = if variations {
                (Sensitivities::Jacobi, Some(&mut *self.record))
            } else {
                (Sensitivities::None, None)
            };
            let tip = tip_state(
                self.ws,
                &self.eq,
                self.integrator,
                &u0,
                sensitivities,
                record,
            );
            match tip {
                Err(e) => self.failure = Some(([x[0], x[1], x[2]], e)),
                Ok(_) if variations => self.record.finish(&self.wrench),
                Ok(_) => {}
            }
            tip.ok()
        } else {
            None
        };
        match tip {
            Some(tip) => {
                let (r, j) = self.eq.residual(&tip.r, &tip.y);
                residual.copy_from_slice(r.as_slice());
                if let Some(jac) = jacobian {
                    for a in 0..3 {
                        for b in 0..3 {
                            jac[a * 3 + b] = j[(a, b)];
                        }
                    }
                }
                self.last = Some(([x[0], x[1], x[2]], tip.r, vec3(&tip.y, P)));
            }
            None => {
                residual.fill(f64::NAN);
                if let Some(jac) = jacobian {
                    jac.fill(f64::NAN);
                }
            }
        }
    }
}

/// Integrates from the base to the tip.
fn tip_state(
    ws: &mut IntegratorWorkspace,
    eq: &RodEquations,
    integrator: &IntegratorKind,
    u0: &Vector3<f64>,
    sensitivities: Sensitivities,
    record: Option<&mut PassRecord>,
) -> Result<State, IntegrationFailure> {
    let init = State {
        s: 0.0,
        r: Matrix3::identity(),
        y: eq.initial(u0),
    };
    let mut tip = None;
    integrate(
        ws,
        integrator,
        eq,
        &init,
        &[eq.length],
        sensitivities,
        record,
        |_, st| tip = Some(*st),
    )?;
    // `integrate` visits its one target (the tip) whenever it returns Ok.
    Ok(tip.unwrap_or(init))
}

impl ShootingSolver {
    /// A solver for `rod`, in the straight state. Fails on invalid options
    /// ([`ShootingOptions::validate`]).
    pub fn new(rod: &Rod, options: ShootingOptions) -> Result<Self, ModelError> {
        options.validate()?;
        let mut solver = Self {
            rod: rod.clone(),
            options,
            unknowns: [0.0; 3],
            wrench: Wrench::zero(),
            base_from_tip: (Matrix3::identity(), Vector3::zeros()),
            newton: NewtonWorkspace::new(3),
            integration: IntegratorWorkspace::new(VECTOR_DIM),
            record: PassRecord::with_capacity(4 * RECORD_INTERVALS),
        };
        solver.reset();
        Ok(solver)
    }

    /// The options this solver was built with.
    pub fn options(&self) -> &ShootingOptions {
        &self.options
    }

    /// The equations for `wrench` (world frame) rotated into the base frame.
    fn equations(&self, wrench: &Wrench) -> RodEquations {
        RodEquations::new(&self.rod, wrench)
    }

    /// The boundary residual `r = L (u(L) − u* − K⁻¹ R(L)ᵀ l)` at `u(0) = u0` for the world-frame
    /// `tip_wrench`, and its exact Jacobian `∂r/∂u(0)` (variational equations). Does not change
    /// the solver's state (only its integration buffers).
    pub fn residual_and_jacobian(
        &mut self,
        tip_wrench: &Wrench,
        u0: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, Matrix3<f64>), SolveError> {
        tip_wrench.validate()?;
        let eq = self.equations(tip_wrench);
        let tip = tip_state(
            &mut self.integration,
            &eq,
            &self.options.integrator,
            u0,
            Sensitivities::Jacobi,
            None,
        )
        .map_err(|e| SolveError::integration(e, u0.as_slice()))?;
        Ok(eq.residual(&tip.r, &tip.y))
    }

    /// The sensitivities of the tip frame and curvature to `u(0)` at the current state (one
    /// integration with the variational equations, tip wrench fixed); `None` if the integration
    /// of the current state fails.
    pub fn tip_sensitivities(&mut self) -> Option<TipSensitivities> {
        let eq = self.equations(&self.wrench);
        let tip = tip_state(
            &mut self.integration,
            &eq,
            &self.options.integrator,
            &Vector3::from(self.unknowns),
            Sensitivities::All,
            None,
        )
        .ok()?;
        let rb = self.rod.world_from_base().rotation.matrix();
        Some(TipSensitivities {
            rotation_in_body: variational::block(&tip.y, variational::THETA_SENS),
            position_in_world: rb * variational::block(&tip.y, variational::P_SENS),
            curvature: variational::block(&tip.y, variational::U_SENS),
        })
    }

    /// Re-integrates the current state (no sensitivities) and caches its tip pose.
    fn refresh_tip(&mut self) {
        let eq = self.equations(&self.wrench);
        let u0 = Vector3::from(self.unknowns);
        self.base_from_tip = match tip_state(
            &mut self.integration,
            &eq,
            &self.options.integrator,
            &u0,
            Sensitivities::None,
            None,
        ) {
            Ok(tip) => (tip.r, vec3(&tip.y, P)),
            Err(_) => (
                Matrix3::from_element(f64::NAN),
                Vector3::from_element(f64::NAN),
            ),
        };
    }

    fn world_from_local(&self, r: &Matrix3<f64>, p: &Vector3<f64>) -> IsometryMatrix3<f64> {
        let local = IsometryMatrix3::from_parts(
            Translation3::from(*p),
            Rotation3::from_matrix_unchecked(*r),
        );
        self.rod.world_from_base() * local
    }

    fn sample_of(&self, st: &State) -> RodSample {
        let world_from_body = self.world_from_local(&st.r, &vec3(&st.y, P));
        let u = vec3(&st.y, U);
        RodSample {
            s: st.s,
            world_from_body,
            curvature: u,
            internal_moment: self
                .rod
                .internal_moment(world_from_body.rotation.matrix(), &u),
            internal_force: self.rod.internal_force(st.s, &self.wrench.force),
        }
    }
}

impl RodSolver for ShootingSolver {
    fn rod(&self) -> &Rod {
        &self.rod
    }

    fn name(&self) -> &'static str {
        "shooting"
    }

    fn solve_from_current(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        tip_wrench.validate()?;
        let eq = self.equations(tip_wrench);
        let mut x = self.unknowns;
        let start = eq
            .stiffness
            .component_mul(&(Vector3::from(x) - eq.precurvature))
            .norm();
        let mut system = BoundaryResidual {
            eq,
            integrator: &self.options.integrator,
            ws: &mut self.integration,
            moment_bound: (2.0 * eq.base_moment_bound()).max(1.5 * start),
            last: None,
            failure: None,
            record: &mut self.record,
            wrench: *tip_wrench,
        };
        let report = newton::solve(&mut system, &mut x, &self.options.newton, &mut self.newton);
        let last = system.last;
        // Newton stops with a non-finite residual only at its start point (a failed trial is
        // a rejected step): the start could not be integrated.
        let start_failure = match system.failure {
            Some((fx, e)) if fx == x && report.termination == super::Termination::NonFinite => {
                Some(e)
            }
            _ => None,
        };
        self.unknowns = x;
        self.wrench = *tip_wrench;
        match last {
            Some((lx, r, p)) if lx == x => self.base_from_tip = (r, p),
            _ => self.refresh_tip(),
        }
        if report.termination.converged() {
            Ok(SolveStats {
                termination: report.termination,
                iterations: report.iterations,
                residual_norm: report.residual_norm,
                residual_evaluations: report.residual_evaluations,
                jacobian_evaluations: report.jacobian_evaluations,
                load_steps: 1,
                continuation_steps: 0,
                magnus_bound: None,
            })
        } else if let Some(e) = start_failure {
            Err(SolveError::integration(e, &x))
        } else {
            Err(SolveError::DidNotConverge {
                reason: report.termination,
                iterations: report.iterations,
                residual_norm: report.residual_norm,
                last_iterate: x.to_vec(),
                continuation_tried: false,
            })
        }
    }

    fn reset(&mut self) {
        self.unknowns = self.rod.precurvature().into();
        self.wrench = Wrench::zero();
        self.refresh_tip();
    }

    fn unknowns(&self) -> &[f64] {
        &self.unknowns
    }

    fn set_unknowns(&mut self, x: &[f64]) -> Result<(), ModelError> {
        super::check_unknowns(x, 3, "exactly 3 unknowns [u0x, u0y, u0z]")?;
        self.unknowns.copy_from_slice(x);
        self.refresh_tip();
        Ok(())
    }

    fn tip_wrench(&self) -> Wrench {
        self.wrench
    }

    fn world_from_tip(&self) -> IsometryMatrix3<f64> {
        let (r, p) = &self.base_from_tip;
        self.world_from_local(r, p)
    }

    /// The Newton's last pass with the sensitivities, where it was the current state's (after a
    /// converged solve; not after [`RodSolver::reset`] or [`RodSolver::set_unknowns`] to other
    /// unknowns).
    fn stability_record(&self) -> Option<StabilityRecord<'_>> {
        let u0 = self.record.unknowns_for(&self.wrench)?;
        (u0.as_slice() == self.unknowns.as_slice()).then_some(StabilityRecord(&self.record))
    }

    fn sample(&self, s: f64) -> Result<RodSample, ModelError> {
        let mut out = self.samples(&[s])?;
        Ok(out.pop().expect("one sample per arc length"))
    }

    /// Samples in one integration pass (sorted internally; any order is accepted).
    fn samples(&self, arc_lengths: &[f64]) -> Result<Vec<RodSample>, ModelError> {
        let mut order: Vec<(usize, f64)> = Vec::with_capacity(arc_lengths.len());
        for (i, &s) in arc_lengths.iter().enumerate() {
            order.push((i, self.rod.check_arc_length(s)?));
        }
        order.sort_by(|a, b| a.1.total_cmp(&b.1));
        let sorted: Vec<f64> = order.iter().map(|o| o.1).collect();
        let eq = self.equations(&self.wrench);
        let init = State {
            s: 0.0,
            r: Matrix3::identity(),
            y: eq.initial(&Vector3::from(self.unknowns)),
        };
        let mut out = vec![None; arc_lengths.len()];
        // Sampling takes `&self`, so it integrates in buffers of its own.
        let mut ws = IntegratorWorkspace::new(VECTOR_DIM);
        let result = integrate(
            &mut ws,
            &self.options.integrator,
            &eq,
            &init,
            &sorted,
            Sensitivities::None,
            None,
            |k, st| {
                out[order[k].0] = Some(self.sample_of(st));
            },
        );
        if result.is_err() {
            return Err(ModelError::InvalidParameter {
                name: "unknowns (integration of the current state failed)",
                value: self.unknowns.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
                requirement: "a state the integrator can follow to the tip",
            });
        }
        Ok(out
            .into_iter()
            .map(|o| o.expect("every target visited"))
            .collect())
    }
}
