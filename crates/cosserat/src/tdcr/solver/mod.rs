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
//! ([`TdcrSolution::warm_fallback`](RobotSolution::warm_fallback)): Newton from the prediction below, then the quasi-static
//! path from the last solution, then the cold path. That prediction is the statics guess plus
//! the defect the guess had at the last solution, both moved along the secant of the last two
//! solutions when the new actuation continues their direction.
//!
//! # Cold solves
//! From the straight robot: the statics guess at the target, checked by one plain pass (exact
//! without loads). Otherwise the cold path runs on the quasi-static path follower every robot
//! shares (`crate::robot::path`, on Dormand–Prince at a fixed `L/20`, whose tip error on the
//! benchmark robot is well below a micrometre), and Newton on the configured integrator
//! finishes from its end. Under a load a robot can have several equilibria (a strongly pulled
//! robot under a tip force can fold over), so the cold path tries, in order, until one ends on
//! a **stable** equilibrium (the conjugate-point test):
//! 1. Newton from the statics guess at the target;
//! 2. the tensions alone (exact by statics), then the wrench ramped `λ w`;
//! 3. the joint path `λ (τ, w)`, `λ: 0 → 1`, from the straight robot (tensions and load growing
//!    together).
//!
//! The paths' steps (at most ½, halved on failure down to
//! [`TdcrOptions::min_continuation_step`](RobotOptions::min_continuation_step)) start from the statics guess at the step's end plus
//! the defect it had at the last point, and must stay on their branch: no fold crossed, stable
//! under conservative loads. Where the step falls below the smallest, the branch ends at a fold
//! and the robot snaps: the path lands on the equilibrium the robot jumps to (Newton from the
//! branch's end, from the straight robot and from the branch's end pushed either way along the
//! direction in which the shooting Jacobian is nearest singular — the direction the branches
//! part in —, then the release of the holding load: in that order, because on a buckling column
//! the release spent passes the pushes do not need, 0.30 → 0.14 s) and goes on from there. If none is stable,
//! the first converged one is returned (and reported unstable); if none converges, the last
//! failure: a path's is [`TdcrError::PathFailed`] (where, the phase, what failed, the test the
//! last step failed). A warm solve that fails first follows the straight path from the last
//! solution to the new target by the same rules, then the cold path.
//! Every Newton iteration of every step is counted in [`TdcrSolution::iterations`](RobotSolution::iterations), every path
//! step in [`TdcrSolution::continuation_steps`](RobotSolution::continuation_steps).

mod displacement;
mod path;
pub(crate) mod shape;

pub use displacement::DisplacementSolution;
use path::TdcrPath;
use shape::ShapePass;

use super::{RodKind, TdcrError, TdcrModel};
use crate::jacobian::propagation::Columns;
use crate::jacobian::{Integrator, JacobianMethod, JacobianOptions, JacobianSolver, RobotModel};
use crate::robot::path::{Homotopy, PathEnd, PathFollower, Straight};
use crate::robot::warm::{self, Warm};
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
/// its [`RobotOptions::min_continuation_step`] is the smallest step of its paths (module docs), its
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
    /// The paths' follower and solver: Dormand–Prince at a fixed L/20 (its solution seeds
    /// `js`).
    path: PathFollower<'m, TdcrModel>,
    /// A plain pass on the path's integrator: the tips of the path's predictions.
    path_pass: ShapePass<'m>,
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
    /// The shared warm path along a trajectory (its plain pass is `pass`'s, the propagator's
    /// without the visitor, so its residual is the one Newton converges).
    warm: Warm,
}

/// The first (and largest) step of the TDCR's paths.
const FIRST_PATH_STEP: f64 = 0.5;
/// The landing's pushes along the parting direction, in the unknowns' natural scales.
const LANDING_PUSHES: [f64; 4] = [0.3, 1.0, 3.0, 8.0];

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
        let coarse = Integrator::Rk45 {
            step: model.robot().length() / 20.0,
        };
        let path = PathFollower::new(
            model,
            JacobianOptions {
                integrator: coarse,
                arc_lengths: Vec::new(),
                ..options.jacobian_options()
            },
            (FIRST_PATH_STEP, options.min_continuation_step),
            true,
            false,
        )?;
        let path_pass = ShapePass::new(model, coarse)?;
        js.set_stability_test(options.stability_check);
        let m = model.robot().tendon_count();
        let integrator = options.integrator;
        let mut s = Self {
            model,
            options,
            js,
            path,
            path_pass,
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
        out.snapped = None;
        if self.anchor.warm && quasi_newton && self.options.fast_forward {
            let guess = self.statics_guess(tensions, w);
            let tol = self.options.newton.residual_tolerance;
            let (js, plain) = (&mut self.js, &mut self.pass);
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
            // The path from the last solution, then Newton on the solver's integrator from
            // its end.
            if let Ok(end) = self.warm_path(tensions, w, out) {
                if let Ok(r) = self.attempt(&end.x, tensions, w, out) {
                    out.snapped = end.snapped;
                    return self.finish(tensions, w, r, out);
                }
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
        // The cold path on the path's integrator, then Newton on the solver's from its end.
        let end = self.cold_path(tensions, w, out)?;
        let r = self.attempt(&end.x, tensions, w, out)?;
        out.snapped = end.snapped;
        self.finish(tensions, w, r, out)
    }

    /// The cold path from the straight robot (module docs) on the path follower: the first
    /// stable equilibrium of Newton from the statics guess, of the tensions first and then the
    /// load, and of the joint tension-and-load path from the straight robot; else the first
    /// converged one (reported unstable), else the last failure. Returns its end.
    fn cold_path(
        &mut self,
        tensions: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<PathEnd, TdcrError> {
        let loaded = self.loaded(w);
        let m = tensions.len();
        let zero = Wrench::zero();
        let straight = vec![0.0; m];
        let mut first: Option<PathEnd> = None;
        let mut failure: Option<TdcrError> = None;
        for candidate in 0..3 {
            let r = match candidate {
                // Newton from the statics guess at the target.
                0 => {
                    let guess = self.predict(tensions, w);
                    self.path.js.set_unknowns(&guess)?;
                    let newton = self.options.newton;
                    self.path
                        .solve_once(tensions, w, &newton)
                        .map(|()| PathEnd {
                            x: self.path.js.unknowns().to_vec(),
                            snapped: None,
                        })
                        .map_err(TdcrError::from)
                }
                // The tensions alone (exact by statics without distributed loads), then the
                // wrench; without a wrench this is the joint path again.
                1 if *w == zero => continue,
                1 => {
                    let guess = self.predict(tensions, &zero);
                    let path = Straight {
                        from: (tensions, zero),
                        to: (tensions, w),
                        phase: "load",
                    };
                    self.follow(&path, &guess)
                }
                // `λ (τ, w)`, `λ: 0 → 1`, from the straight robot.
                _ => {
                    let path = Straight {
                        from: (&straight, zero),
                        to: (tensions, w),
                        phase: "tensions and load",
                    };
                    self.follow(&path, &[0.0; 6])
                }
            };
            let (iterations, steps) = self.path.take_counts();
            out.iterations += iterations;
            out.continuation_steps += steps;
            match r {
                Ok(end) => {
                    // Under no load the equilibrium is the IVP's and the first one is it.
                    let stable =
                        !loaded || self.path.stability(tensions, w)?.is_some_and(|s| s.stable);
                    if stable {
                        return Ok(end);
                    }
                    first.get_or_insert(end);
                }
                Err(TdcrError::Solve(e)) if e.retryable() => failure = Some(TdcrError::Solve(e)),
                Err(e @ TdcrError::PathFailed(_)) => failure = Some(e),
                Err(e) => return Err(e),
            }
        }
        match (first, failure) {
            (Some(end), _) => Ok(end),
            (None, Some(e)) => Err(e),
            (None, None) => Err(TdcrError::Solve(SolveError::DidNotConverge {
                reason: Termination::MaxIterations,
                iterations: out.iterations,
                residual_norm: f64::NAN,
                last_iterate: Vec::new(),
                continuation_tried: true,
            })),
        }
    }

    /// The path from the last solution (the anchor) to `(q, w)` on the path follower: its end.
    fn warm_path(
        &mut self,
        q: &[f64],
        w: &Wrench,
        out: &mut TdcrSolution,
    ) -> Result<PathEnd, TdcrError> {
        let (from_q, from_w, from_x) = (self.anchor.q.clone(), self.anchor.w, self.anchor.y);
        let path = Straight {
            from: (&from_q, from_w),
            to: (q, w),
            phase: "warm move",
        };
        let r = self.follow(&path, &from_x);
        let (iterations, steps) = self.path.take_counts();
        out.iterations += iterations;
        out.continuation_steps += steps;
        r
    }

    /// Follows `path` from its start, polished from `x0` on the follower, to its end (the
    /// landing starts and the predictor are the TDCR's: [`TdcrPath`]).
    fn follow(&mut self, path: &dyn Homotopy, x0: &[f64]) -> Result<PathEnd, TdcrError> {
        let start = self.path.start(path, 0.0, x0)?;
        let mut hooks = TdcrPath {
            model: self.model,
            pass: &mut self.path_pass,
            tips: [None; 2],
        };
        self.path.follow(path, &mut hooks, start, 1.0)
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
        guess: &[f64],
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<NewtonReport>, TdcrError> {
        self.js.set_unknowns(guess)?;
        self.pass_tip = None;
        let tip = self.pass.run_unsampled(guess, q, w);
        let Ok(tip) = tip else { return Ok(None) };
        let norm = warm::norm(self.pass.last_residual());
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
        guess: &[f64],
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

    /// Makes the current unknowns (a solution for `(q, w)`) the anchor: its tip by one plain
    /// pass (unless the last pass was at them) and its defect.
    fn set_anchor(&mut self, q: &[f64], w: &Wrench) -> Result<IsometryMatrix3<f64>, TdcrError> {
        let mut y = [0.0; 6];
        y.copy_from_slice(self.js.unknowns());
        let tip = match self.pass_tip.take() {
            Some(t) => t,
            None => self.pass.run_unsampled(&y, q, w)?,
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
        let (js, plain) = (&mut self.js, &mut self.pass);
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
        sol.snapped = None;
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
        self.pass.run(
            self.shape_columns,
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
            tendon_lengths: self.pass.extra_at_end().to_vec(),
        })
    }
}
