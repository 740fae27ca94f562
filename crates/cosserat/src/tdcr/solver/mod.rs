//! The TDCR solver: warm-started shooting solves over [`JacobianSolver`], cold solves by
//! tension/load continuation from the straight robot, shapes with disks and tendon paths, and
//! `J`, `C` by any of the three methods with the stability test.
//!
//! # Warm solves
//! A warm solve (after a solve or [`TdcrSolver::set_unknowns`]) takes the shared warm path of
//! every robot (`crate::robot::warm`, [`TdcrOptions::fast_forward`](RobotOptions::fast_forward)): the robot's guess is the
//! statics guess [`TdcrModel::base_guess`] at the last solution's tip, exact without a tip
//! wrench or distributed load (the BVP is then an IVP and a solve is one plain pass); along a
//! trajectory the warm path adds the defect of that guess (what statics with a fixed tip missed:
//! the tip's motion under a load, the distributed load's moment), extrapolated by the Lagrange
//! fit of the last solutions' defects, evaluates it by one plain pass of the propagator (the
//! pass Newton converges) and accepts it at the Newton tolerance, else takes quasi-Newton steps
//! with the last `B_u` (Broyden updates, refreshed exactly when a step stalls). A warm
//! [`TdcrSolver::compute_into`] by derivative propagation does the same with the point expected
//! to meet the tolerance evaluated by the derivative-propagation pass itself (J, C and the
//! stability test from that pass): the unloaded robot's solve + J + C + stability test is one
//! pass, a loaded one typically one plain pass and one augmented.
//!
//! If the warm path does not converge, the full solve runs and the solution says so
//! ([`TdcrSolution::warm_fallback`](RobotSolution::warm_fallback)): Newton from the prediction below, then the continuation
//! from the last solution, then the cold path. That prediction (also every continuation step's)
//! is the statics guess plus the defect the guess had at the last solution, both moved along the
//! secant of the last two solutions when the new actuation continues their direction.
//!
//! # Cold solves
//! From the straight robot: the statics guess at the target, checked by one plain pass (exact
//! without loads). Otherwise the path below runs on a coarse solver (Dormand–Prince at a fixed
//! `L/20`, whose tip error on the benchmark robot is well below a micrometre), and Newton on the
//! configured integrator finishes from its solution. Under a load a robot can have several
//! equilibria (a strongly pulled robot under a tip force can fold over), so the path tries, in
//! order, until one ends on a **stable** equilibrium (the conjugate-point test on the coarse
//! solver):
//! 1. Newton from the statics guess at the target;
//! 2. the tensions alone (exact by statics), then the wrench ramped `λ w`;
//! 3. the joint path `λ (τ, w)`, `λ: 0 → 1`, from the straight robot (tensions and load growing
//!    together), in steps of at most ¼ with the stability test at each: where the branch loses
//!    stability (located to a step of 1/256), the robot snaps, and the path lands on the stable
//!    equilibrium that Newton reaches from the unstable one pushed either way along the
//!    direction in which the shooting Jacobian is nearest singular, and goes on from there.
//!
//! If none is stable, the first converged one is returned (and reported unstable); if none
//! converges, the last failure. A continuation's first step tries `λ = ½`; a failed step is
//! halved, a converged one doubles the next (at most to what is left), each starting from the
//! prediction above. Below a step of [`TdcrOptions::min_continuation_step`](RobotOptions::min_continuation_step) it fails with the
//! last step's residual ([`crate::SolveError::DidNotConverge`], `continuation_tried: true`).
//! A warm solve that fails first runs the same continuation from the last solution to the new
//! target, then the cold path.
//! Every Newton iteration of every step is counted in [`TdcrSolution::iterations`](RobotSolution::iterations).

mod displacement;
mod shape;

pub use displacement::DisplacementSolution;
use shape::ShapePass;

use super::{RodKind, TdcrError, TdcrModel};
use crate::jacobian::propagation::Columns;
use crate::jacobian::{
    Integrator, JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver, RobotModel,
};
use crate::robot::warm::{ModelPass, Warm};
use crate::robot::{RobotDefaults, RobotJacobians, RobotOptions, RobotSolution};
use crate::solver::newton::NewtonReport;
use crate::solver::{NewtonOptions, Termination};
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};

/// The tendon-driven robot as a type: the marker whose [`RobotDefaults`] give
/// [`TdcrOptions`] its defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Tdcr;

impl RobotDefaults for Tdcr {
    /// Dormand–Prince 5 at the fixed step [`TdcrOptions::DEFAULT_STEP`] (its precision:
    /// [`RobotOptions::integrator`]).
    fn integrator() -> Integrator {
        Integrator::Rk45 {
            step: TdcrOptions::DEFAULT_STEP,
        }
    }

    /// Newton to a residual of 1e-8 in the scaled units of the residual, at most 30
    /// iterations, step cap 2 in those units.
    fn newton() -> NewtonOptions {
        NewtonOptions {
            residual_tolerance: 1e-8,
            max_iterations: 30,
            max_step: 2.0,
            ..NewtonOptions::default()
        }
    }
}

/// Options of [`TdcrSolver`]: the shared [`RobotOptions`] with the TDCR's defaults ([`Tdcr`]);
/// its [`RobotOptions::min_continuation_step`] bounds the continuations (module docs), its
/// [`RobotOptions::fast_forward`] the warm path (module docs, [`RobotSolution::warm_fallback`]).
pub type TdcrOptions = RobotOptions<Tdcr>;

impl RobotOptions<Tdcr> {
    /// The default fixed step (m) of the TDCR's fixed-step integrators (see
    /// [`RobotOptions::integrator`]).
    pub const DEFAULT_STEP: f64 = 0.04;

    /// A tight reference: adaptive Dormand–Prince 5(4) at tolerances 1e-12 and Newton to 1e-11
    /// (the integration error of the residual is ~1e-12).
    pub fn reference() -> Self {
        Self {
            integrator: Integrator::AdaptiveDormandPrince {
                relative_tolerance: 1e-12,
                absolute_tolerance: 1e-12,
                max_steps: 20_000,
            },
            newton: NewtonOptions {
                residual_tolerance: 1e-11,
                ..Self::default().newton
            },
            ..Self::default()
        }
    }
}

/// A solved equilibrium of [`TdcrSolver`]: the shared [`RobotSolution`] (its fields say what
/// each means for the TDCR).
pub type TdcrSolution = RobotSolution;

/// A solution with its Jacobians and compliance: the shared [`RobotJacobians`] (`J^s` 6 × m,
/// columns the tendons; `∂p/∂τ` 3 × m).
pub type TdcrJacobians = RobotJacobians;

/// The robot at one arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct TdcrSample {
    /// Arc length (m).
    pub s: f64,
    /// Backbone frame, world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Strain `v` (body frame; `e₃` for the Kirchhoff rod).
    pub strain: Vector3<f64>,
    /// Curvature `u` (body frame, 1/m).
    pub curvature: Vector3<f64>,
    /// Backbone internal force `n`, body frame (N).
    pub force_in_body: Vector3<f64>,
    /// World position of each tendon at s, `p + R r_i(s)`; `None` past its end.
    pub tendon_points: Vec<Option<Vector3<f64>>>,
}

/// The shape of a solved robot.
#[derive(Clone, Debug, PartialEq)]
pub struct TdcrShape {
    /// At the requested arc lengths, in their order.
    pub samples: Vec<TdcrSample>,
    /// At the robot's disks, in order along s.
    pub disks: Vec<TdcrSample>,
    /// Each tendon's length from the base to its end, `∫₀^σ ‖p_i′‖ ds` (m).
    pub tendon_lengths: Vec<f64>,
}

/// Solves a [`TdcrModel`] for tensions and world-frame tip wrenches, warm-started from the last
/// solution.
///
/// # Example
/// ```
/// use cosserat::jacobian::JacobianMethod;
/// use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolver, TendonRobot};
/// use cosserat::Wrench;
///
/// let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
/// let mut solver = TdcrSolver::new(&model, TdcrOptions::default())?;
/// let r = solver.compute(JacobianMethod::DerivativePropagation, &[0.0, 0.0, 0.0, 3.0, 1.0, 0.0], &Wrench::zero())?;
/// assert_eq!(r.sensitivities.tip.jacobian.shape(), (6, 6));
/// assert_eq!(r.solution.stable(), Some(true));
/// # Ok::<(), cosserat::tdcr::TdcrError>(())
/// ```
#[derive(Debug)]
pub struct TdcrSolver<'m> {
    model: &'m TdcrModel,
    options: TdcrOptions,
    js: JacobianSolver<'m, TdcrModel>,
    /// The cold path's solver: Dormand–Prince at a fixed L/20 (its solution seeds `js`).
    coarse: JacobianSolver<'m, TdcrModel>,
    /// The last solution (or the straight robot when cold): the next solve's start.
    anchor: Anchor,
    /// Natural scales of the actuators and the wrench (the metric of the path secant).
    scales: (Vec<f64>, [f64; 6]),
    /// The tip of the last plain pass, when it was at the current unknowns.
    pass_tip: Option<IsometryMatrix3<f64>>,
    pass: ShapePass<'m>,
    /// The columns of the pass whose tip the current solution reports (all after a compute
    /// by derivative propagation, else none): the shape pass takes its steps.
    shape_columns: Columns,
    /// The shared warm path along a trajectory and its plain pass (the propagator's, so its
    /// residual is the one Newton converges).
    warm: Warm,
    plain: ModelPass<'m, TdcrModel>,
}

/// The joint path's first (and largest) step in λ.
const FIRST_PATH_STEP: f64 = 0.25;
/// Where the joint path loses stability, the step in λ it is located to.
const LOCATE_STEP: f64 = 1.0 / 256.0;
/// At most this many snaps per path.
const MAX_SNAPS: usize = 4;
/// The landing's pushes along the parting direction, in the unknowns' natural scales.
const LANDING_PUSHES: [f64; 4] = [0.3, 1.0, 3.0, 8.0];

/// The starts of a cold path, in the order tried.
#[derive(Clone, Copy, Debug)]
enum ColdCandidate {
    /// Newton from the statics guess at the target.
    Direct,
    /// The tensions alone (exact by statics), then the wrench.
    TensionsFirst,
    /// `λ (τ, w)`, `λ: 0 → 1`, from the straight robot, landing past a loss of stability.
    Joint,
}

/// A solved point that predicts the next: actuation, wrench, unknowns, tip and the defect of
/// the statics guess there.
#[derive(Clone, Debug)]
struct Anchor {
    q: Vec<f64>,
    w: Wrench,
    y: [f64; 6],
    tip: Vector3<f64>,
    defect: [f64; 6],
    warm: bool,
    /// The anchor before (for the secant of the defect along a path), if any.
    prev_q: Vec<f64>,
    prev_w: Wrench,
    prev_defect: [f64; 6],
    prev_tip: Vector3<f64>,
    has_prev: bool,
}

impl<'m> TdcrSolver<'m> {
    /// A solver for `model` with validated `options`, cold (straight robot).
    pub fn new(model: &'m TdcrModel, options: TdcrOptions) -> Result<Self, TdcrError> {
        options.validate()?;
        let mut js = JacobianSolver::new(model, options.jacobian_options())?;
        let coarse = JacobianSolver::new(
            model,
            JacobianOptions {
                integrator: Integrator::Rk45 {
                    step: model.robot().length() / 20.0,
                },
                arc_lengths: Vec::new(),
                ..options.jacobian_options()
            },
        )?;
        js.set_stability_test(options.stability_check);
        let plain = ModelPass::new(model, options.integrator)?;
        let m = model.robot().tendon_count();
        let integrator = options.integrator;
        let mut s = Self {
            model,
            options,
            js,
            coarse,
            anchor: Anchor {
                q: vec![0.0; m],
                w: Wrench::zero(),
                y: [0.0; 6],
                tip: Vector3::zeros(),
                defect: [0.0; 6],
                warm: false,
                prev_q: vec![0.0; m],
                prev_w: Wrench::zero(),
                prev_defect: [0.0; 6],
                prev_tip: Vector3::zeros(),
                has_prev: false,
            },
            scales: {
                let mut q = vec![1.0; m];
                model.actuator_scales(&mut q);
                (q, model.wrench_scales())
            },
            pass_tip: None,
            pass: ShapePass::new(model, integrator)?,
            shape_columns: Columns::None,
            warm: Warm::new(model),
            plain,
        };
        s.reset();
        Ok(s)
    }

    /// The model.
    pub fn model(&self) -> &'m TdcrModel {
        self.model
    }

    /// The options.
    pub fn options(&self) -> &TdcrOptions {
        &self.options
    }

    /// The current unknowns (the last solution; the next solve starts from them).
    /// The current unknowns in the layout of `CONVENTIONS.md` ([`TdcrSolution::unknowns`](RobotSolution::unknowns)).
    pub fn unknowns(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(6);
        self.to_conventional(self.js.unknowns(), &mut out);
        out
    }

    /// The current state `(n(0), u(0))` of the model (the shooting unknowns internally, `n` in
    /// the body frame for both rod theories).
    pub fn model_unknowns(&self) -> &[f64] {
        self.js.unknowns()
    }

    /// Overwrites the current unknowns (a saved solution's [`TdcrSolution::unknowns`](RobotSolution::unknowns), in that
    /// layout) for the actuation and wrench they solve, and makes the next solve warm from them.
    pub fn set_unknowns(
        &mut self,
        unknowns: &[f64],
        tensions: &[f64],
        wrench: &Wrench,
    ) -> Result<(), TdcrError> {
        self.model.robot().check_tensions(tensions)?;
        wrench.validate()?;
        if unknowns.len() != 6 || unknowns.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "unknowns",
                value: unknowns.len() as f64,
                requirement: "6 finite numbers",
            }
            .into());
        }
        let mut y = [0.0; 6];
        y.copy_from_slice(unknowns);
        if self.model.kind() == RodKind::Cosserat {
            let (k_se, _) = self.model.stiffness();
            for d in 0..3 {
                let e = if d == 2 { 1.0 } else { 0.0 };
                y[d] = k_se[d] * (unknowns[d] - e);
            }
        }
        self.js.set_unknowns(&y)?;
        self.pass_tip = None;
        self.shape_columns = Columns::None;
        self.warm.forget_trajectory();
        self.set_anchor(tensions, wrench)?;
        Ok(())
    }

    /// Forgets the warm state: the unknowns go back to the straight robot and the next solve is
    /// cold.
    pub fn reset(&mut self) {
        let straight = self.straight();
        // Six entries: cannot fail.
        let _ = self.js.set_unknowns(&straight);
        let g0 = self.model.robot().backbone().world_from_base();
        let a = &mut self.anchor;
        a.q.fill(0.0);
        a.w = Wrench::zero();
        a.y = straight;
        a.tip = g0.translation.vector + g0.rotation * Vector3::z() * self.model.robot().length();
        a.defect = [0.0; 6];
        a.warm = false;
        a.has_prev = false;
        self.pass_tip = None;
        self.warm.clear();
    }

    fn straight(&self) -> [f64; 6] {
        [0.0; 6]
    }

    /// The model's state `(n, u)` as the unknowns of `CONVENTIONS.md`: `(v, u)` for the
    /// Cosserat rod (`v = e₃ + K_se⁻¹ n`), `(n, u)` for the Kirchhoff rod.
    fn to_conventional(&self, y: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(y);
        if self.model.kind() == RodKind::Cosserat {
            let (v, _) = self.model.strain_and_force(y);
            out[..3].copy_from_slice(v.as_slice());
        }
    }

    /// Solves for `tensions` (N, one per tendon, ≥ 0) and tip wrench `w`: warm from the last
    /// solution, else (or if that fails) by continuation (module docs).
    pub fn solve(&mut self, tensions: &[f64], w: &Wrench) -> Result<TdcrSolution, TdcrError> {
        let mut out = TdcrSolution::empty();
        self.solve_into(tensions, w, &mut out)?;
        Ok(out)
    }

    /// A cold solve: [`Self::reset`], then [`Self::solve`].
    pub fn solve_from_straight(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
    ) -> Result<TdcrSolution, TdcrError> {
        self.reset();
        self.solve(tensions, w)
    }

    /// [`Self::solve`] into an existing solution: a warm solve that converges directly
    /// allocates nothing.
    pub fn solve_into(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<(), TdcrError> {
        self.solve_only(tensions, w, out, true)?;
        out.stability = if self.options.stability_check {
            Some(self.js.stability_at_solution(tensions, w)?)
        } else {
            None
        };
        Ok(())
    }

    /// The solve: with `quasi_newton` (and [`TdcrOptions::fast_forward`](RobotOptions::fast_forward)) a warm one first takes
    /// the shared quasi-Newton path; then Newton from the prediction, continuation from the last
    /// solution, and the cold path.
    fn solve_only(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
        quasi_newton: bool,
    ) -> Result<(), TdcrError> {
        self.model.robot().check_tensions(tensions)?;
        w.validate()?;
        out.iterations = 0;
        out.continuation_steps = 0;
        out.cold = !self.anchor.warm;
        self.shape_columns = Columns::None;
        out.warm_fallback = false;
        if self.anchor.warm && quasi_newton && self.options.fast_forward {
            let guess = self.statics_guess(tensions, w);
            let tol = self.options.newton.residual_tolerance;
            let (js, plain) = (&mut self.js, &mut self.plain);
            if let Some((r, tip)) =
                self.warm
                    .quasi_newton(js, plain, tol, tensions, w, Some(&guess))?
            {
                out.iterations = r.iterations;
                self.pass_tip = Some(tip);
                return self.finish(tensions, w, r, out);
            }
            self.warm.forget_after_failure();
            out.warm_fallback = true;
        }
        if self.anchor.warm {
            let guess = self.predict(tensions, w);
            match self.attempt(&guess, tensions, w, out) {
                Ok(r) => return self.finish(tensions, w, r, out),
                Err(TdcrError::Solve(e)) if e.retryable() => {}
                Err(e) => return Err(e),
            }
            // Continuation from the last solution.
            if let Ok(r) = self.continuation(tensions, w, out, false) {
                return self.finish(tensions, w, r, out);
            }
            out.cold = true;
        }
        self.reset();
        // The statics guess at the target, checked by one plain pass (exact without loads; under
        // a load it is an equilibrium only in special cases, e.g. the straight robot under an
        // axial force, which must also be stable).
        let guess = self.predict(tensions, w);
        if let Some(r) = self.check(&guess, tensions, w)? {
            if !self.loaded(w) || self.is_stable(tensions, w) {
                return self.finish(tensions, w, r, out);
            }
        }
        // The cold path on the coarse solver, then Newton on the fine one from its solution.
        let fine = self.options.integrator;
        self.options.integrator = self.coarse.options().integrator;
        std::mem::swap(&mut self.js, &mut self.coarse);
        let path = self.cold_path(tensions, w, out);
        std::mem::swap(&mut self.js, &mut self.coarse);
        self.options.integrator = fine;
        path?;
        let mut y = [0.0; 6];
        y.copy_from_slice(self.coarse.unknowns());
        let r = self.attempt(&y, tensions, w, out)?;
        self.finish(tensions, w, r, out)
    }

    /// The cold path from the straight robot (module docs), on the current `js`: the first
    /// stable equilibrium of Newton from the statics guess, the tensions first and then the
    /// load, and the joint tension-and-load path from the straight robot; else the first
    /// converged one (reported unstable), else the last failure.
    fn cold_path(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<NewtonReport, TdcrError> {
        let mut first: Option<([f64; 6], NewtonReport)> = None;
        let mut failure: Option<TdcrError> = None;
        for candidate in [
            ColdCandidate::Direct,
            ColdCandidate::TensionsFirst,
            ColdCandidate::Joint,
        ] {
            let r = match candidate {
                ColdCandidate::Direct => {
                    let guess = self.predict(tensions, w);
                    self.attempt(&guess, tensions, w, out)
                }
                ColdCandidate::Joint => {
                    self.reset();
                    self.continuation(tensions, w, out, true)
                }
                ColdCandidate::TensionsFirst => {
                    // Without a wrench this is the joint path again.
                    let zero = Wrench::zero();
                    if *w == zero {
                        continue;
                    }
                    self.reset();
                    let guess = self.predict(tensions, &zero);
                    if self.attempt(&guess, tensions, &zero, out).is_ok() {
                        self.set_anchor(tensions, &zero)?;
                    } else {
                        self.reset();
                    }
                    self.continuation(tensions, w, out, false)
                }
            };
            match r {
                Ok(r) => {
                    // Under no load the equilibrium is the IVP's and the first one is it.
                    if !self.loaded(w) || self.is_stable(tensions, w) {
                        return Ok(r);
                    }
                    if first.is_none() {
                        let mut y = [0.0; 6];
                        y.copy_from_slice(self.js.unknowns());
                        first = Some((y, r));
                    }
                }
                Err(TdcrError::Solve(e)) if e.retryable() => failure = Some(TdcrError::Solve(e)),
                Err(e) => return Err(e),
            }
        }
        match first {
            Some((y, r)) => {
                self.js.set_unknowns(&y)?;
                self.pass_tip = None;
                Ok(r)
            }
            None => Err(
                failure.unwrap_or(TdcrError::Solve(SolveError::DidNotConverge {
                    reason: Termination::MaxIterations,
                    iterations: out.iterations,
                    residual_norm: f64::NAN,
                    last_iterate: Vec::new(),
                    continuation_tried: true,
                })),
            ),
        }
    }

    /// Whether a tip wrench or a distributed load acts (without, the equilibrium is the IVP's).
    fn loaded(&self, w: &Wrench) -> bool {
        *w != Wrench::zero()
            || self.model.robot().backbone().distributed_force() != Vector3::zeros()
    }

    /// Whether the current unknowns (a solution for `(q, w)`) are a stable equilibrium.
    fn is_stable(&mut self, q: &[f64], w: &Wrench) -> bool {
        self.js.stability_at_solution(q, w).is_ok_and(|s| s.stable)
    }

    /// Where the path's branch has just lost stability at `(q, w)` (the current unknowns, an
    /// unstable solution near the critical point): the stable equilibrium the robot snaps to, by
    /// Newton from the unstable one pushed either way along the direction in which the shooting
    /// Jacobian `B_u` is (nearly) singular — the direction the branches part in — at growing
    /// distances. `None` if none is found (the path then goes on along the unstable branch).
    fn land(
        &mut self,
        q: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<Option<NewtonReport>, TdcrError> {
        let mut y_u = [0.0; 6];
        y_u.copy_from_slice(self.js.unknowns());
        let mut sens = JacobianResult::empty();
        if self
            .js
            .jacobian_at_solution_into(JacobianMethod::DerivativePropagation, q, w, &mut sens)
            .is_err()
        {
            return Ok(None);
        }
        let mut b = [0.0; 36];
        self.js.propagated_shooting_jacobian(&mut b);
        let mut scale = [0.0; 6];
        self.model.unknown_scales(&mut scale);
        // B_u in the unknowns' natural scales; its right singular vector of the smallest
        // singular value.
        let bu = nalgebra::Matrix6::from_fn(|r, c| b[r * 6 + c] * scale[c]);
        if !bu.iter().all(|x| x.is_finite()) {
            return Ok(None);
        }
        let Some(svd) = bu.try_svd(false, true, 1e-14, 500) else {
            return Ok(None);
        };
        let Some(v_t) = svd.v_t else {
            return Ok(None);
        };
        let k = svd.singular_values.imin();
        let dir: [f64; 6] = std::array::from_fn(|c| v_t[(k, c)] * scale[c]);
        for size in LANDING_PUSHES {
            for sign in [1.0, -1.0] {
                let start: [f64; 6] = std::array::from_fn(|c| y_u[c] + sign * size * dir[c]);
                let Ok(r) = self.attempt(&start, q, w, out) else {
                    continue;
                };
                let moved =
                    (0..6).any(|c| ((self.js.unknowns()[c] - y_u[c]) / scale[c]).abs() > 1e-6);
                if moved && self.is_stable(q, w) {
                    return Ok(Some(r));
                }
            }
        }
        self.js.set_unknowns(&y_u)?;
        Ok(None)
    }

    /// The robot's guess of the shared warm path: the statics guess
    /// ([`TdcrModel::base_guess`]) with the tip force's lever arm at the last solution's tip
    /// (refined as its unknowns are for the predictor, [`Warm::refined_tip`]), exact without
    /// loads; the warm path extrapolates its defect along the trajectory.
    fn statics_guess(&self, q: &[f64], w: &Wrench) -> [f64; 6] {
        let tip = self.warm.refined_tip().unwrap_or(self.anchor.tip);
        self.model.base_guess(q, w, &tip).unwrap_or(self.anchor.y)
    }

    /// The starting guess for `(q, w)` from the anchor: the statics guess
    /// ([`TdcrModel::base_guess`]) with the anchor's tip, corrected by the anchor's defect
    /// (what the guess missed there: the distributed load's moment, the tip's motion).
    fn predict(&self, q: &[f64], w: &Wrench) -> [f64; 6] {
        let a = &self.anchor;
        let mut defect = a.defect;
        let mut tip = a.tip;
        if a.has_prev {
            // Along a path the defect changes smoothly: its secant, projected on the step.
            let (qs, ws) = &self.scales;
            let (wn, wa, wp) = (
                w.to_force_first(),
                a.w.to_force_first(),
                a.prev_w.to_force_first(),
            );
            let (mut dot, mut nn, mut ll) = (0.0, 0.0, 0.0);
            let mut acc = |new: f64, last: f64| {
                dot += new * last;
                nn += new * new;
                ll += last * last;
            };
            for i in 0..q.len() {
                acc((q[i] - a.q[i]) / qs[i], (a.q[i] - a.prev_q[i]) / qs[i]);
            }
            for i in 0..6 {
                acc((wn[i] - wa[i]) / ws[i], (wa[i] - wp[i]) / ws[i]);
            }
            if ll > 0.0 && dot > 0.9 * (nn * ll).sqrt() {
                let alpha = (dot / ll).min(2.0);
                for (d, p) in defect.iter_mut().zip(&a.prev_defect) {
                    *d += alpha * (*d - p);
                }
                tip += (a.tip - a.prev_tip) * alpha;
            }
        }
        match self.model.base_guess(q, w, &tip) {
            Some(g) => std::array::from_fn(|i| g[i] + defect[i]),
            None => a.y,
        }
    }

    /// One plain pass at `guess` (made the current unknowns): a report if it meets the
    /// tolerance.
    fn check(
        &mut self,
        guess: &[f64; 6],
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<NewtonReport>, TdcrError> {
        self.js.set_unknowns(guess)?;
        self.pass_tip = None;
        let tip = self
            .pass
            .run(&self.options.integrator, guess, q, w, &[], None);
        let Ok(tip) = tip else { return Ok(None) };
        let norm = self.pass.residual.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm <= self.options.newton.residual_tolerance {
            self.pass_tip = Some(tip);
            return Ok(Some(NewtonReport {
                termination: Termination::ResidualTolerance,
                iterations: 0,
                residual_norm: norm,
                residual_evaluations: 1,
                jacobian_evaluations: 0,
            }));
        }
        Ok(None)
    }

    /// [`Self::check`], else Newton from `guess`.
    fn attempt(
        &mut self,
        guess: &[f64; 6],
        q: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<NewtonReport, TdcrError> {
        if let Some(r) = self.check(guess, q, w)? {
            return Ok(r);
        }
        self.pass_tip = None;
        let newton = self.options.newton;
        let r = self.js.solve_once(q, w, &newton);
        match &r {
            Ok(r) => out.iterations += r.iterations,
            Err(SolveError::DidNotConverge { iterations, .. }) => out.iterations += iterations,
            Err(_) => {}
        }
        Ok(r?)
    }

    /// The continuation from the anchor to `(q1, w1)` (module docs); the anchor follows each
    /// converged step. `guarded`: the joint path of a cold solve, in steps of at most
    /// [`FIRST_PATH_STEP`] with the stability test at every step: where the branch it follows
    /// loses stability (located to a step of [`LOCATE_STEP`]), the robot snaps, and the path
    /// lands on a stable equilibrium just past that point ([`Self::land`]) and goes on from
    /// there.
    fn continuation(
        &mut self,
        q1: &[f64],
        w1: &Wrench,
        out: &mut TdcrSolution,
        guarded: bool,
    ) -> Result<NewtonReport, TdcrError> {
        let min = self.options.min_continuation_step;
        let q0 = self.anchor.q.clone();
        let w0 = self.anchor.w;
        let max_step = if guarded { FIRST_PATH_STEP } else { 1.0 };
        let (mut lam, mut step) = (0.0f64, max_step.min(0.5));
        let mut stable = true;
        let mut snaps = 0;
        let mut qt = vec![0.0; q1.len()];
        loop {
            let target = (lam + step).min(1.0);
            for (q, (a, b)) in qt.iter_mut().zip(q0.iter().zip(q1)) {
                *q = a + target * (b - a);
            }
            let wt = Wrench::new(
                w0.force + (w1.force - w0.force) * target,
                w0.moment + (w1.moment - w0.moment) * target,
            );
            out.continuation_steps += 1;
            let guess = self.predict(&qt, &wt);
            match self.attempt(&guess, &qt, &wt, out) {
                Ok(mut r) => {
                    if guarded && stable && !self.is_stable(&qt, &wt) {
                        if step > LOCATE_STEP {
                            step *= 0.5;
                            continue;
                        }
                        // Stability is lost between λ and the target: the robot snaps.
                        let landed = if snaps < MAX_SNAPS {
                            self.land(&qt, &wt, out)?
                        } else {
                            None
                        };
                        match landed {
                            Some(l) => {
                                snaps += 1;
                                r = l;
                            }
                            None => stable = false,
                        }
                    }
                    if target >= 1.0 {
                        return Ok(r);
                    }
                    self.set_anchor(&qt, &wt)?;
                    lam = target;
                    step = (2.0 * step).min(max_step).min(1.0 - lam);
                }
                Err(TdcrError::Solve(e)) if e.retryable() => {
                    step *= 0.5;
                    if step < min {
                        return Err(self.continuation_failure(e, out));
                    }
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// A continuation that gave up: back to its last point, and the last step's failure as
    /// [`SolveError::DidNotConverge`] with `continuation_tried`.
    fn continuation_failure(&mut self, e: SolveError, out: &TdcrSolution) -> TdcrError {
        let (reason, residual_norm, last_iterate) = match e {
            SolveError::DidNotConverge {
                reason,
                residual_norm,
                last_iterate,
                ..
            } => (reason, residual_norm, last_iterate),
            // A step whose start cannot be integrated: a non-finite residual.
            SolveError::IntegrationFailed { unknowns, .. } => {
                (Termination::NonFinite, f64::NAN, unknowns)
            }
            _ => (Termination::NonFinite, f64::NAN, Vec::new()),
        };
        let y = self.anchor.y;
        if let Err(e) = self.js.set_unknowns(&y) {
            return e.into();
        }
        TdcrError::Solve(SolveError::DidNotConverge {
            reason,
            iterations: out.iterations,
            residual_norm,
            last_iterate,
            continuation_tried: true,
        })
    }

    /// Makes the current unknowns (a solution for `(q, w)`) the anchor: its tip by one plain
    /// pass (unless the last pass was at them) and its defect.
    fn set_anchor(&mut self, q: &[f64], w: &Wrench) -> Result<IsometryMatrix3<f64>, TdcrError> {
        let mut y = [0.0; 6];
        y.copy_from_slice(self.js.unknowns());
        let tip = match self.pass_tip.take() {
            Some(t) => t,
            None => self
                .pass
                .run(&self.options.integrator, &y, q, w, &[], None)?,
        };
        let a = &mut self.anchor;
        if a.warm {
            std::mem::swap(&mut a.prev_q, &mut a.q);
            a.prev_w = a.w;
            a.prev_defect = a.defect;
            a.prev_tip = a.tip;
            a.has_prev = true;
        }
        a.q.clear();
        a.q.extend_from_slice(q);
        a.w = *w;
        a.y = y;
        a.tip = tip.translation.vector;
        a.defect = match self.model.base_guess(q, w, &a.tip) {
            Some(g) => std::array::from_fn(|i| y[i] - g[i]),
            None => [0.0; 6],
        };
        a.warm = true;
        Ok(tip)
    }

    fn finish(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        report: NewtonReport,
        out: &mut TdcrSolution,
    ) -> Result<(), TdcrError> {
        out.world_from_tip = self.set_anchor(tensions, w)?;
        out.report = report;
        out.tip_arc_length = self.model.robot().length();
        out.snapped = None;
        let mut u = std::mem::take(&mut out.unknowns);
        self.to_conventional(self.js.unknowns(), &mut u);
        out.unknowns = u;
        Ok(())
    }

    /// Solves, then `J^s`, `C^s` and the point Jacobians by `method` at the tip and at
    /// [`TdcrOptions::arc_lengths`](RobotOptions::arc_lengths), with the stability test.
    pub fn compute(
        &mut self,
        method: JacobianMethod,
        tensions: &[f64],
        w: &Wrench,
    ) -> Result<TdcrJacobians, TdcrError> {
        let mut out = TdcrJacobians::empty();
        self.compute_into(method, tensions, w, &mut out)?;
        Ok(out)
    }

    /// [`Self::compute`] into an existing result: a warm compute by derivative propagation
    /// allocates nothing. With [`TdcrOptions::fast_forward`](RobotOptions::fast_forward), a warm compute by derivative
    /// propagation takes the shared warm path (`crate::robot::warm`): predicted from the
    /// branch's tangent, quasi-Newton with plain passes, and the derivative-propagation pass
    /// evaluating the point expected to meet the tolerance — along a smooth trajectory, solve +
    /// J + C (+ the stability test) in one pass; if it does not converge, the full solve
    /// ([`TdcrSolution::warm_fallback`](RobotSolution::warm_fallback)).
    pub fn compute_into(
        &mut self,
        method: JacobianMethod,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrJacobians,
    ) -> Result<(), TdcrError> {
        let dp = method == JacobianMethod::DerivativePropagation;
        let learn = dp && self.options.fast_forward;
        let mut fallback = false;
        if learn && self.anchor.warm {
            if self.warm_compute(tensions, w, out)? {
                self.shape_columns = Columns::All;
                return Ok(());
            }
            fallback = true;
        }
        self.solve_only(tensions, w, &mut out.solution, !learn)?;
        out.solution.warm_fallback |= fallback;
        self.js
            .jacobian_at_solution_into(method, tensions, w, &mut out.sensitivities)?;
        if learn {
            self.warm.learn(&self.js, tensions, w);
        }
        out.solution.world_from_tip = out.sensitivities.tip.world_from_body;
        self.shape_columns = match method {
            JacobianMethod::DerivativePropagation => Columns::All,
            _ => Columns::None,
        };
        out.solution.stability = match (self.options.stability_check, method) {
            (false, _) => None,
            (true, JacobianMethod::DerivativePropagation) => out.sensitivities.stability,
            (true, _) => Some(self.js.stability_at_solution(tensions, w)?),
        };
        Ok(())
    }

    /// The warm compute by derivative propagation on the shared warm path; whether it
    /// converged (else the unknowns are as they were, for the full solve).
    fn warm_compute(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrJacobians,
    ) -> Result<bool, TdcrError> {
        self.model.robot().check_tensions(tensions)?;
        w.validate()?;
        let guess = self.statics_guess(tensions, w);
        let tol = self.options.newton.residual_tolerance;
        let (js, plain) = (&mut self.js, &mut self.plain);
        let Some(report) = self
            .warm
            .compute(js, plain, tol, tensions, w, Some(&guess))?
        else {
            self.warm.forget_after_failure();
            return Ok(false);
        };
        self.warm.take_result(&mut out.sensitivities);
        self.warm.learn(&self.js, tensions, w);
        let sol = &mut out.solution;
        sol.iterations = report.iterations;
        sol.continuation_steps = 0;
        sol.cold = false;
        sol.warm_fallback = false;
        self.pass_tip = Some(out.sensitivities.tip.world_from_body);
        self.finish(tensions, w, report, sol)?;
        sol.stability = if self.options.stability_check {
            out.sensitivities.stability
        } else {
            None
        };
        Ok(true)
    }

    /// The shape of the current solution (call after a solve with the same `tensions`, `w`):
    /// frames, strains, forces and tendon points at `arc_lengths` and at the disks, and the
    /// tendon lengths. One pass with the steps of the one that gave the solution's tip (plain,
    /// or after a compute by derivative propagation that pass): the last disk, and a sample at
    /// L, are [`TdcrSolution::world_from_tip`](RobotSolution::world_from_tip) exactly.
    pub fn shape(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        arc_lengths: &[f64],
    ) -> Result<TdcrShape, TdcrError> {
        self.model.robot().check_tensions(tensions)?;
        let l = self.model.robot().length();
        let mut all: Vec<f64> = arc_lengths.to_vec();
        for &s in &all {
            if !(s.is_finite() && s >= 0.0 && s <= l) {
                return Err(ModelError::ArcLengthOutOfRange { s, length: l }.into());
            }
        }
        let nreq = all.len();
        all.extend_from_slice(self.model.robot().disks());
        let mut samples = Vec::new();
        self.pass.run_with(
            self.shape_columns,
            &self.options.integrator,
            self.js.unknowns(),
            tensions,
            w,
            &all,
            Some(&mut samples),
        )?;
        let disks = samples.split_off(nreq);
        Ok(TdcrShape {
            samples,
            disks,
            tendon_lengths: self.pass.lengths().to_vec(),
        })
    }
}
