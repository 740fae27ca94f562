//! The shooting BVP solve and the three Jacobian methods, over one reusable workspace.

use super::fd::{assemble, assemble_into, boundary_solve, boundary_solve_into, twist_difference};
use super::propagation::{Columns, Propagator, Shot, ShotFailure};
use super::{
    DifferenceScheme, JacobianMethod, JacobianOptions, JacobianResult, JacobianStats,
    PointSensitivity, RobotModel, ShootingJacobian,
};
use crate::solver::continuation::{self, StepCost};
use crate::solver::newton::{self, NewtonReport, NewtonWorkspace, NonlinearSystem};
use crate::solver::{CONTINUATION_SCHEDULE, NewtonOptions, Termination};
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{DMatrix, IsometryMatrix3, Vector3};

/// Forward-difference step (relative to the unknowns' scales) of the finite-difference shooting
/// Jacobian.
const SHOOTING_FD_STEP: f64 = 1e-7;

/// Solves a [`RobotModel`]'s BVP by shooting and computes its Jacobians and compliance
/// matrices; holds every buffer, so repeated calls (a control loop) reuse them.
///
/// Its *current unknowns* `y_u` are the last solution (zero at creation); [`Self::solve`]
/// starts from them.
///
/// Requested arc lengths ([`JacobianOptions::arc_lengths`]) are fixed values of s: they must lie
/// in the model's domain `[s₀(q), ℓ(q)]`, also for the perturbed actuators of the
/// finite-difference methods (keep them off a moving end). At a moving interior breakpoint the
/// sensitivity is the one of the distal segment (g(s) at fixed s has a kink there).
///
/// # Example
/// A control loop: the solver is built once, each step warm-starts from the last solution.
/// ```
/// use cosserat::jacobian::{JacobianMethod, JacobianOptions, JacobianSolver, RodModel};
/// use cosserat::{CrossSection, Material, Rod, Wrench};
/// use nalgebra::Vector3;
///
/// let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
/// let model = RodModel::new(rod);
/// let options = JacobianOptions { arc_lengths: vec![0.1], ..JacobianOptions::default() };
/// let mut solver = JacobianSolver::new(&model, options)?;
/// let q = [0.0; 6]; // base twist (the rod model's actuators)
/// for k in 1..=3 {
///     let w = Wrench::new(Vector3::new(0.2 * k as f64, 0.0, 0.0), Vector3::zeros());
///     let r = solver.compute(JacobianMethod::DerivativePropagation, &q, &w)?;
///     assert_eq!((r.stats.bvp_solves, r.stats.ivp_integrations), (1, 0));
///     // The tip moves as C^s says: compare with a re-solve under a slightly larger force.
///     let dp_dfx = r.tip.position_compliance.column(0).into_owned();
///     let h = 1e-6;
///     let w2 = Wrench::new(w.force + Vector3::x() * h, w.moment);
///     let r2 = solver.compute(JacobianMethod::DerivativePropagation, &q, &w2)?;
///     let fd = (r2.tip.world_from_body.translation.vector - r.tip.world_from_body.translation.vector) / h;
///     assert!((fd - dp_dfx).norm() < 1e-4 * dp_dfx.norm());
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct JacobianSolver<'m, M: RobotModel + ?Sized> {
    prop: Propagator<'m, M>,
    options: JacobianOptions,
    unknowns: Vec<f64>,
    start: Vec<f64>,
    shot: Shot,
    full: Shot,
    probe: Shot,
    /// The last stability pass.
    cut: Shot,
    /// Whether derivative propagation also runs the stability test (default true).
    stability_test: bool,
    plus: Shot,
    minus: Shot,
    newton_ws: NewtonWorkspace,
    unknown_scales: Vec<f64>,
    actuator_scales: Vec<f64>,
    x_probe: Vec<f64>,
    q_work: Vec<f64>,
    u_work: Vec<f64>,
    bvp_solves: usize,
    newton_iterations: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
    x_bc: DMatrix<f64>,
}

/// The shooting residual `b(y_u)` and its Jacobian `B_u`.
struct Shooting<'a, 'm, M: RobotModel + ?Sized> {
    prop: &'a mut Propagator<'m, M>,
    q: &'a [f64],
    w: &'a Wrench,
    samples: &'a [f64],
    mode: ShootingJacobian,
    scales: &'a [f64],
    shot: &'a mut Shot,
    probe: &'a mut Shot,
    x_probe: &'a mut Vec<f64>,
    failure: Option<ShotFailure>,
}

impl<M: RobotModel + ?Sized> NonlinearSystem for Shooting<'_, '_, M> {
    fn dim(&self) -> usize {
        self.prop.m
    }

    fn evaluate(&mut self, x: &[f64], residual: &mut [f64], jacobian: Option<&mut [f64]>) {
        let m = self.prop.m;
        let columns = match (&jacobian, self.mode) {
            (Some(_), ShootingJacobian::Propagation) => Columns::Unknowns,
            _ => Columns::None,
        };
        if let Err(e) = self
            .prop
            .shoot(x, self.q, self.w, columns, self.samples, self.shot)
        {
            residual.fill(f64::NAN);
            self.failure = Some(e);
            return;
        }
        residual.copy_from_slice(&self.shot.residual);
        let Some(jac) = jacobian else { return };
        match self.mode {
            ShootingJacobian::Propagation => {
                for r in 0..m {
                    for c in 0..m {
                        jac[r * m + c] = self.shot.b[(r, c)];
                    }
                }
            }
            ShootingJacobian::FiniteDifference => {
                for c in 0..m {
                    self.x_probe.clear();
                    self.x_probe.extend_from_slice(x);
                    let h = SHOOTING_FD_STEP * self.scales[c];
                    self.x_probe[c] += h;
                    if let Err(e) = self.prop.shoot(
                        self.x_probe,
                        self.q,
                        self.w,
                        Columns::None,
                        self.samples,
                        self.probe,
                    ) {
                        residual.fill(f64::NAN);
                        self.failure = Some(e);
                        return;
                    }
                    for r in 0..m {
                        jac[r * m + c] = (self.probe.residual[r] - residual[r]) / h;
                    }
                }
            }
        }
    }
}

/// The wrench path of [`JacobianSolver::solve`]: `w(t) = t w` at fixed actuators, every ramp
/// from the unknowns the solve started from.
struct WrenchPath<'s, 'm, M: RobotModel + ?Sized> {
    solver: &'s mut JacobianSolver<'m, M>,
    q: &'s [f64],
    w: &'s Wrench,
    /// The report of the last step that converged.
    last: Option<NewtonReport>,
}

impl<M: RobotModel + ?Sized> continuation::Path for WrenchPath<'_, '_, M> {
    fn restart(&mut self, _ramp: usize) {
        let js = &mut *self.solver;
        js.unknowns.copy_from_slice(&js.start);
    }

    fn step(&mut self, t: f64) -> Result<StepCost, SolveError> {
        let w = if t == 1.0 { *self.w } else { self.w.scaled(t) };
        let r = self.solver.newton(self.q, &w)?;
        self.last = Some(r);
        Ok(StepCost {
            iterations: r.iterations,
            residual_evaluations: r.residual_evaluations,
            jacobian_evaluations: r.jacobian_evaluations,
        })
    }
}

/// `∂p(ℓ)/∂y_u` (3 × m, row-major) into `out` from a pass whose unknowns' columns start at
/// `first`: each column's tip twist `[v; ω]` moves the tip point by `v + ω × p(ℓ)`.
fn tip_position_jacobian(shot: &Shot, first: usize, m: usize, out: &mut [f64]) {
    let (p, e) = (shot.tip.translation.vector, &shot.tip_e);
    for k in 0..m {
        let c = first + k;
        let v = Vector3::new(e[(0, c)], e[(1, c)], e[(2, c)]);
        let w = Vector3::new(e[(3, c)], e[(4, c)], e[(5, c)]);
        let dp = v + w.cross(&p);
        for i in 0..3 {
            out[i * m + k] = dp[i];
        }
    }
}

fn shot_error(e: ShotFailure, last: &[f64]) -> SolveError {
    match e {
        ShotFailure::Model(e) => SolveError::Model(e),
        ShotFailure::Integration(e) => SolveError::integration(e, last),
    }
}

impl<'m, M: RobotModel + ?Sized> JacobianSolver<'m, M> {
    /// A solver for `model` with validated `options`; the current unknowns start at zero.
    pub fn new(model: &'m M, options: JacobianOptions) -> Result<Self, ModelError> {
        options.validate()?;
        let prop = Propagator::new(model, options.integrator)?;
        let (m, nq) = (prop.m, prop.nq);
        let mut unknown_scales = vec![1.0; m];
        model.unknown_scales(&mut unknown_scales);
        let mut actuator_scales = vec![1.0; nq];
        model.actuator_scales(&mut actuator_scales);
        Ok(Self {
            prop,
            options,
            unknowns: vec![0.0; m],
            start: vec![0.0; m],
            shot: Shot::new(),
            full: Shot::new(),
            probe: Shot::new(),
            cut: Shot::new(),
            stability_test: true,
            plus: Shot::new(),
            minus: Shot::new(),
            newton_ws: NewtonWorkspace::new(m),
            unknown_scales,
            actuator_scales,
            x_probe: Vec::with_capacity(m),
            q_work: vec![0.0; nq],
            u_work: vec![0.0; m],
            bvp_solves: 0,
            newton_iterations: 0,
            lu: vec![0.0; m * m],
            piv: vec![0; m],
            x_bc: DMatrix::zeros(m, nq + 6),
        })
    }

    /// The model.
    pub fn model(&self) -> &'m M {
        self.prop.model
    }

    /// The options.
    pub fn options(&self) -> &JacobianOptions {
        &self.options
    }

    /// The current unknowns `y_u` (the last solution).
    pub fn unknowns(&self) -> &[f64] {
        &self.unknowns
    }

    /// Overwrites the current unknowns (e.g. a guess, or a saved solution).
    pub fn set_unknowns(&mut self, unknowns: &[f64]) -> Result<(), ModelError> {
        crate::solver::check_unknowns(
            unknowns,
            self.unknowns.len(),
            "equal in number to the model's unknown_dim()",
        )?;
        self.unknowns.copy_from_slice(unknowns);
        Ok(())
    }

    fn check_inputs(&self, q: &[f64], w: &Wrench) -> Result<(), ModelError> {
        w.validate()?;
        if q.len() != self.prop.nq {
            return Err(ModelError::InvalidParameter {
                name: "number of actuators",
                value: q.len() as f64,
                requirement: "equal to the model's actuator_dim()",
            });
        }
        if let Some(v) = q.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "actuator value",
                value: *v,
                requirement: "finite",
            });
        }
        Ok(())
    }

    /// One Newton solve of `b(y_u) = 0` from the current unknowns, leaving the result (or the
    /// last iterate) in them and the last pass in `self.shot`.
    fn newton(&mut self, q: &[f64], w: &Wrench) -> Result<NewtonReport, SolveError> {
        self.bvp_solves += 1;
        let mut sys = Shooting {
            prop: &mut self.prop,
            q,
            w,
            samples: &self.options.arc_lengths,
            mode: self.options.shooting_jacobian,
            scales: &self.unknown_scales,
            shot: &mut self.shot,
            probe: &mut self.probe,
            x_probe: &mut self.x_probe,
            failure: None,
        };
        let report = newton::solve(
            &mut sys,
            &mut self.unknowns,
            &self.options.newton,
            &mut self.newton_ws,
        );
        self.newton_iterations += report.iterations;
        match sys.failure {
            Some(ShotFailure::Model(e)) => return Err(SolveError::Model(e)),
            // Newton stops with a non-finite residual only at its start point (a trial that
            // fails to integrate is a rejected step): the start could not be integrated.
            Some(ShotFailure::Integration(e)) if report.termination == Termination::NonFinite => {
                return Err(SolveError::integration(e, &self.unknowns));
            }
            _ => {}
        }
        if report.termination.converged() {
            // The last evaluation is the accepted iterate unless a rejected trial came after it
            // (never on convergence: convergence is tested right after an accepted step).
            Ok(report)
        } else {
            Err(SolveError::DidNotConverge {
                reason: report.termination,
                iterations: report.iterations,
                residual_norm: report.residual_norm,
                last_iterate: self.unknowns.clone(),
                continuation_tried: false,
            })
        }
    }

    /// One Newton solve of the BVP from the current unknowns with the Newton options `newton`
    /// (instead of [`JacobianOptions::newton`]) and no load continuation: a step of a
    /// continuation path. On failure the unknowns are the last iterate.
    pub fn solve_once(
        &mut self,
        q: &[f64],
        w: &Wrench,
        newton: &NewtonOptions,
    ) -> Result<NewtonReport, SolveError> {
        self.check_inputs(q, w)?;
        let saved = std::mem::replace(&mut self.options.newton, *newton);
        let r = self.newton(q, w);
        self.options.newton = saved;
        r
    }

    /// [`Self::solve_once`] with the stability test ([`super::stability`]) in every Newton pass:
    /// on convergence also the verdict of the equilibrium found, from the last pass (which is
    /// at the accepted iterate), without a pass of its own; `None` where the passes carry no
    /// unknowns' sensitivities (a finite-difference `B_u`).
    pub(crate) fn solve_once_with_stability(
        &mut self,
        q: &[f64],
        w: &Wrench,
        newton: &NewtonOptions,
    ) -> Result<(NewtonReport, Option<super::Stability>), SolveError> {
        // Every pass records the cut robot; only the last (the equilibrium's) is decided.
        self.prop.track_stability = true;
        self.prop.defer_stability = true;
        self.prop.forget_stability();
        let r = self.solve_once(q, w, newton);
        self.prop.track_stability = false;
        self.prop.defer_stability = false;
        let report = r?;
        let stability = self.prop.last_stability(w);
        Ok((report, stability))
    }

    /// The residual `b(x)` and `B_u(x)` (row-major m × m, by [`JacobianOptions::shooting_jacobian`])
    /// at `x` by one pass, as a Newton iteration evaluates them; `Ok(false)` when the pass fails
    /// to integrate or either is not finite. The current unknowns are left as they were.
    pub(crate) fn residual_and_shooting_jacobian(
        &mut self,
        x: &[f64],
        q: &[f64],
        w: &Wrench,
        residual: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<bool, SolveError> {
        self.check_inputs(q, w)?;
        let mut sys = Shooting {
            prop: &mut self.prop,
            q,
            w,
            samples: &[],
            mode: self.options.shooting_jacobian,
            scales: &self.unknown_scales,
            shot: &mut self.shot,
            probe: &mut self.probe,
            x_probe: &mut self.x_probe,
            failure: None,
        };
        sys.evaluate(x, residual, Some(jacobian));
        match sys.failure {
            Some(ShotFailure::Model(e)) => Err(SolveError::Model(e)),
            Some(ShotFailure::Integration(_)) => Ok(false),
            None => Ok(residual
                .iter()
                .chain(jacobian.iter())
                .all(|v| v.is_finite())),
        }
    }

    /// Solves the BVP for actuators `q` and tip wrench `w`, warm-started from the current
    /// unknowns; if that fails (no convergence, or a start that cannot be integrated), retries
    /// from the same start with the wrench ramped in [`CONTINUATION_SCHEDULE`] equal steps (the
    /// crate's one continuation driver, `solver/continuation.rs`; not for a zero wrench, which
    /// a ramp cannot change).
    ///
    /// The report's termination and residual norm are the last step's; its iterations and
    /// evaluations count every step of every ramp tried (so does a
    /// [`SolveError::DidNotConverge`]'s `iterations`).
    pub fn solve(&mut self, q: &[f64], w: &Wrench) -> Result<NewtonReport, SolveError> {
        self.check_inputs(q, w)?;
        self.start.copy_from_slice(&self.unknowns);
        let zero = w.force == nalgebra::Vector3::zeros() && w.moment == nalgebra::Vector3::zeros();
        let retries: &[usize] = if zero { &[] } else { &CONTINUATION_SCHEDULE };
        let mut path = WrenchPath {
            solver: self,
            q,
            w,
            last: None,
        };
        let schedule = std::iter::once(1).chain(retries.iter().copied());
        let c = continuation::follow(&mut path, schedule).map_err(|(e, _)| e)?;
        let mut report = path
            .last
            .expect("a ramp that arrived solved at least one step");
        report.iterations = c.cost.iterations;
        report.residual_evaluations = c.cost.residual_evaluations;
        report.jacobian_evaluations = c.cost.jacobian_evaluations;
        Ok(report)
    }

    /// [`Self::solve`] then [`Self::jacobian_at_solution`].
    pub fn compute(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
    ) -> Result<JacobianResult, SolveError> {
        let before = self.counters();
        self.solve(q, w)?;
        let mut r = self.jacobian_at_solution(method, q, w)?;
        r.stats = self.stats_since(method, before);
        Ok(r)
    }

    fn counters(&self) -> (usize, usize, usize, usize, usize) {
        (
            self.prop.plain_passes,
            self.prop.augmented_passes,
            self.bvp_solves,
            self.newton_iterations,
            self.prop.rhs_evaluations(),
        )
    }

    fn stats_since(
        &self,
        method: JacobianMethod,
        before: (usize, usize, usize, usize, usize),
    ) -> JacobianStats {
        let now = self.counters();
        JacobianStats {
            method,
            ivp_integrations: now.0 - before.0,
            augmented_integrations: now.1 - before.1,
            bvp_solves: now.2 - before.2,
            newton_iterations: now.3 - before.3,
            rhs_evaluations: now.4 - before.4,
        }
    }

    /// `J^s`, `C^s` and the point Jacobians at the tip and at the requested arc lengths, for a
    /// configuration whose BVP the current unknowns already solve (after [`Self::solve`]).
    /// BVP finite differences warm-start each perturbed solve from them and leave them as they
    /// were.
    pub fn jacobian_at_solution(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
    ) -> Result<JacobianResult, SolveError> {
        let mut out = JacobianResult::empty();
        self.jacobian_at_solution_into(method, q, w, &mut out)?;
        Ok(out)
    }

    /// [`Self::jacobian_at_solution`] into an existing result: with derivative propagation
    /// and a result of the same shape (the previous call's), nothing is allocated.
    pub fn jacobian_at_solution_into(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
        out: &mut JacobianResult,
    ) -> Result<(), SolveError> {
        self.check_inputs(q, w)?;
        let before = self.counters();
        match method {
            JacobianMethod::DerivativePropagation => self.propagation(q, w, out)?,
            JacobianMethod::IvpFiniteDifferences => {
                let (tip, samples) = self.ivp_differences(q, w)?;
                out.tip = tip;
                out.samples = samples;
            }
            JacobianMethod::BvpFiniteDifferences => {
                let (tip, samples) = self.bvp_differences(q, w)?;
                out.tip = tip;
                out.samples = samples;
            }
        }
        out.unknowns.clear();
        out.unknowns.extend_from_slice(&self.unknowns);
        out.stats = self.stats_since(method, before);
        Ok(())
    }

    /// Whether [`JacobianMethod::DerivativePropagation`] also runs the stability test in its
    /// pass (default true; it costs a few percent of the pass).
    pub fn set_stability_test(&mut self, on: bool) {
        self.stability_test = on;
    }

    /// The stability test ([`super::stability`]) of the equilibrium that the current unknowns
    /// solve (after [`Self::solve`]): one pass with the unknowns' sensitivities only.
    pub fn stability_at_solution(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<super::Stability, SolveError> {
        self.check_inputs(q, w)?;
        self.prop.track_stability = true;
        let shot = self
            .prop
            .shoot(&self.unknowns, q, w, Columns::Unknowns, &[], &mut self.cut);
        self.prop.track_stability = false;
        shot.map_err(|e| shot_error(e, &self.unknowns))?;
        self.cut
            .stability
            .ok_or_else(|| SolveError::DidNotConverge {
                reason: Termination::NonFinite,
                iterations: 0,
                residual_norm: f64::NAN,
                last_iterate: self.unknowns.clone(),
                continuation_tried: false,
            })
    }

    /// The distal residual `b` of the last derivative-propagation pass (at the unknowns it was
    /// run from).
    pub(crate) fn propagated_residual(&self) -> &[f64] {
        &self.full.residual
    }

    /// `B_u = ∂b/∂y_u` of the last derivative-propagation pass, row-major m × m, into `out`.
    pub(crate) fn propagated_shooting_jacobian(&self, out: &mut [f64]) {
        let (nq, m) = (self.prop.nq, self.prop.m);
        for r in 0..m {
            for c in 0..m {
                out[r * m + c] = self.full.b[(r, nq + 6 + c)];
            }
        }
    }

    /// `B_u` (row-major m × m) and `∂p(ℓ)/∂y_u` (3 × m) at the unknowns `x` by one pass with
    /// the unknowns' sensitivity columns only (what a quasi-Newton path refreshes); false if
    /// the pass fails or they are not finite. Leaves the solver's unknowns alone.
    pub(crate) fn unknown_sensitivities(
        &mut self,
        x: &[f64],
        q: &[f64],
        w: &Wrench,
        b: &mut [f64],
        tip: &mut [f64],
    ) -> Result<bool, SolveError> {
        self.check_inputs(q, w)?;
        let m = self.prop.m;
        match self
            .prop
            .shoot(x, q, w, Columns::Unknowns, &[], &mut self.shot)
        {
            Ok(()) => {}
            Err(ShotFailure::Model(e)) => return Err(SolveError::Model(e)),
            Err(ShotFailure::Integration(_)) => return Ok(false),
        }
        for c in 0..m {
            for r in 0..m {
                b[r * m + c] = self.shot.b[(r, c)];
            }
        }
        tip_position_jacobian(&self.shot, 0, m, tip);
        Ok(b.iter().chain(tip.iter()).all(|v| v.is_finite()))
    }

    /// The tip position `p(ℓ)` of the last derivative-propagation pass, and `∂p(ℓ)/∂y_u`
    /// (3 × m, row-major) into `out`.
    pub(crate) fn propagated_tip_position(&self, out: &mut [f64]) -> Vector3<f64> {
        let (nq, m) = (self.prop.nq, self.prop.m);
        tip_position_jacobian(&self.full, nq + 6, m, out);
        self.full.tip.translation.vector
    }

    /// `X = B_u⁻¹ [B_q B_w]` of the last derivative-propagation pass (m × (n_q + 6)): the
    /// unknowns move with the actuators and the wrench as `∂y_u/∂(q, w) = −X`.
    pub(crate) fn propagated_boundary_solution(&self) -> &DMatrix<f64> {
        &self.x_bc
    }

    fn tip_arc_length(&mut self, q: &[f64]) -> Result<f64, SolveError> {
        Ok(*self.prop.breakpoints(q)?.last().unwrap_or(&0.0))
    }

    /// Derivative propagation: one augmented pass, then eqs. 8–9, into `out`.
    fn propagation(
        &mut self,
        q: &[f64],
        w: &Wrench,
        out: &mut JacobianResult,
    ) -> Result<(), SolveError> {
        let (nq, m) = (self.prop.nq, self.prop.m);
        self.prop.track_stability = self.stability_test;
        let shot = self.prop.shoot(
            &self.unknowns,
            q,
            w,
            Columns::All,
            &self.options.arc_lengths,
            &mut self.full,
        );
        self.prop.track_stability = false;
        shot.map_err(|e| shot_error(e, &self.unknowns))?;
        out.stability = self.full.stability;
        boundary_solve_into(
            &self.full.b,
            nq,
            m,
            &mut self.lu,
            &mut self.piv,
            &mut self.x_bc,
        )?;
        let ell = self.tip_arc_length(q)?;
        assemble_into(
            ell,
            &self.full.tip,
            &self.full.tip_e,
            &self.x_bc,
            nq,
            m,
            &mut out.tip,
        );
        let ns = self.options.arc_lengths.len();
        out.samples.truncate(ns);
        while out.samples.len() < ns {
            out.samples.push(PointSensitivity::empty());
        }
        for (i, &s) in self.options.arc_lengths.iter().enumerate() {
            assemble_into(
                s,
                &self.full.sample_poses[i],
                &self.full.sample_e[i],
                &self.x_bc,
                nq,
                m,
                &mut out.samples[i],
            );
        }
        Ok(())
    }

    /// The step of parameter j of `z = (q, w, y_u)`.
    fn step(&self, j: usize) -> f64 {
        let (nq, rel) = (self.prop.nq, self.options.finite_difference.relative_step);
        let scale = if j < nq {
            self.actuator_scales[j]
        } else if j < nq + 6 {
            self.prop.model.wrench_scales()[j - nq]
        } else {
            self.unknown_scales[j - nq - 6]
        };
        rel * scale
    }

    /// `(q, w, y_u)` with parameter j moved by `delta`, into the work buffers.
    fn perturbed(&mut self, q: &[f64], w: &Wrench, j: usize, delta: f64) -> Wrench {
        let nq = self.prop.nq;
        self.q_work.copy_from_slice(q);
        self.u_work.copy_from_slice(&self.unknowns);
        let mut wv = w.to_force_first();
        if j < nq {
            self.q_work[j] += delta;
        } else if j < nq + 6 {
            wv[j - nq] += delta;
        } else {
            self.u_work[j - nq - 6] += delta;
        }
        Wrench::from_force_first(&wv)
    }

    /// IVP finite differences (sec. IV): E and B column by column from perturbed IVPs.
    fn ivp_differences(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<(PointSensitivity, Vec<PointSensitivity>), SolveError> {
        let (nq, m) = (self.prop.nq, self.prop.m);
        let nz = nq + 6 + m;
        let ns = self.options.arc_lengths.len();
        let samples = std::mem::take(&mut self.options.arc_lengths);
        let result = (|| {
            self.prop
                .shoot(
                    &self.unknowns,
                    q,
                    w,
                    Columns::None,
                    &samples,
                    &mut self.shot,
                )
                .map_err(|e| shot_error(e, &self.unknowns))?;
            let mut b = DMatrix::zeros(m, nz);
            let mut e_tip = DMatrix::zeros(6, nz);
            let mut e_samples = vec![DMatrix::zeros(6, nz); ns];
            let central = self.options.finite_difference.scheme == DifferenceScheme::Central;
            for j in 0..nz {
                let h = self.step(j);
                let wp = self.perturbed(q, w, j, h);
                self.prop
                    .shoot(
                        &self.u_work,
                        &self.q_work,
                        &wp,
                        Columns::None,
                        &samples,
                        &mut self.plus,
                    )
                    .map_err(|e| shot_error(e, &self.unknowns))?;
                let minus = if central {
                    let wm = self.perturbed(q, w, j, -h);
                    self.prop
                        .shoot(
                            &self.u_work,
                            &self.q_work,
                            &wm,
                            Columns::None,
                            &samples,
                            &mut self.minus,
                        )
                        .map_err(|e| shot_error(e, &self.unknowns))?;
                    &self.minus
                } else {
                    &self.shot
                };
                let d = if central { 2.0 * h } else { h };
                let col = twist_difference(&self.plus.tip, &minus.tip, &self.shot.tip, d);
                e_tip.column_mut(j).copy_from(&col);
                for i in 0..ns {
                    let col = twist_difference(
                        &self.plus.sample_poses[i],
                        &minus.sample_poses[i],
                        &self.shot.sample_poses[i],
                        d,
                    );
                    e_samples[i].column_mut(j).copy_from(&col);
                }
                for r in 0..m {
                    b[(r, j)] = (self.plus.residual[r] - minus.residual[r]) / d;
                }
            }
            let x = boundary_solve(&b, nq, m)?;
            let ell = self.tip_arc_length(q)?;
            let tip = assemble(ell, &self.shot.tip, &e_tip, &x, nq, m);
            let out = samples
                .iter()
                .enumerate()
                .map(|(i, &s)| assemble(s, &self.shot.sample_poses[i], &e_samples[i], &x, nq, m))
                .collect();
            Ok((tip, out))
        })();
        self.options.arc_lengths = samples;
        result
    }

    /// BVP finite differences (eq. 4): the BVP re-solved for each perturbed `q_i`, `w_i`.
    fn bvp_differences(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<(PointSensitivity, Vec<PointSensitivity>), SolveError> {
        let nq = self.prop.nq;
        let ns = self.options.arc_lengths.len();
        let nominal_unknowns = self.unknowns.clone();
        self.prop
            .shoot(
                &self.unknowns,
                q,
                w,
                Columns::None,
                &self.options.arc_lengths,
                &mut self.shot,
            )
            .map_err(|e| shot_error(e, &self.unknowns))?;
        let nominal_tip = self.shot.tip;
        let nominal_samples: Vec<IsometryMatrix3<f64>> = self.shot.sample_poses.clone();
        let central = self.options.finite_difference.scheme == DifferenceScheme::Central;
        let mut cols_tip = DMatrix::zeros(6, nq + 6);
        let mut cols_samples = vec![DMatrix::zeros(6, nq + 6); ns];
        let result = (|| {
            for j in 0..nq + 6 {
                let h = self.step(j);
                let wp = self.perturbed(q, w, j, h);
                let qp = self.q_work.clone();
                self.unknowns.copy_from_slice(&nominal_unknowns);
                self.newton(&qp, &wp)?;
                std::mem::swap(&mut self.plus, &mut self.shot);
                if central {
                    let wm = self.perturbed(q, w, j, -h);
                    let qm = self.q_work.clone();
                    self.unknowns.copy_from_slice(&nominal_unknowns);
                    self.newton(&qm, &wm)?;
                    std::mem::swap(&mut self.minus, &mut self.shot);
                }
                let d = if central { 2.0 * h } else { h };
                let (minus_tip, minus_samples) = if central {
                    (&self.minus.tip, &self.minus.sample_poses)
                } else {
                    (&nominal_tip, &nominal_samples)
                };
                let col = twist_difference(&self.plus.tip, minus_tip, &nominal_tip, d);
                cols_tip.column_mut(j).copy_from(&col);
                for i in 0..ns {
                    let col = twist_difference(
                        &self.plus.sample_poses[i],
                        &minus_samples[i],
                        &nominal_samples[i],
                        d,
                    );
                    cols_samples[i].column_mut(j).copy_from(&col);
                }
            }
            Ok::<(), SolveError>(())
        })();
        self.unknowns.copy_from_slice(&nominal_unknowns);
        result?;
        // Direct differences give J and C without eqs. 8–9: assemble with an empty E_u.
        let zero_x = DMatrix::zeros(0, nq + 6);
        let ell = self.tip_arc_length(q)?;
        let tip = assemble(ell, &nominal_tip, &cols_tip, &zero_x, nq, 0);
        let samples = self
            .options
            .arc_lengths
            .iter()
            .enumerate()
            .map(|(i, &s)| assemble(s, &nominal_samples[i], &cols_samples[i], &zero_x, nq, 0))
            .collect();
        Ok((tip, samples))
    }
}
