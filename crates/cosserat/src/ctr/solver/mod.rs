//! The CTR solver: warm-started shooting solves, shapes along s, Jacobians and compliance by
//! any of the three methods, and the stability test.

mod path;
mod shape;
mod warm;

use shape::ShapePass;

use super::{CtrError, CtrModel};
use crate::Wrench;
use crate::jacobian::propagation::Columns;
use crate::jacobian::{
    Integrator, JacobianMethod, JacobianOptions, JacobianSolver, PointSensitivity, RobotModel,
    Stability,
};
use crate::robot::path::PathFollower;
use crate::robot::warm::Warm;
use crate::robot::{RobotDefaults, RobotJacobians, RobotOptions, RobotSolution};
use crate::solver::NewtonOptions;
use crate::solver::newton::NewtonReport;
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};

/// The concentric-tube robot as a type: the marker whose [`RobotDefaults`] give
/// [`CtrOptions`] its defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Ctr;

impl RobotDefaults for Ctr {
    /// Adaptive Dormand–Prince 5(4) at [`CtrOptions::DEFAULT_TOLERANCE`] (relative and
    /// absolute).
    fn integrator() -> Integrator {
        Integrator::adaptive(CtrOptions::DEFAULT_TOLERANCE, CtrOptions::DEFAULT_TOLERANCE)
    }

    /// Newton to a residual of 1e-12 1/m.
    fn newton() -> NewtonOptions {
        NewtonOptions {
            residual_tolerance: 1e-12,
            ..NewtonOptions::default()
        }
    }
}

/// Options of [`CtrSolver`]: the shared [`RobotOptions`] with the CTR's defaults ([`Ctr`]).
/// `CtrOptions::default()` is accuracy first: adaptive Dormand–Prince at 1e-10 (tip within
/// ~1e-11 m of a 1e-12 reference on the Table I robot), Newton to 1e-12 1/m, the stability test
/// on, the quasi-Newton warm path on (a warm solve falls back to the full Newton solve, with
/// `B_u` by [`RobotOptions::shooting_jacobian`] and load continuation; a compute by derivative
/// propagation also predicts from the branch's tangent). The CLI's `ctr` commands use these
/// unless told otherwise. [`RobotOptions::min_continuation_step`] is the smallest step of its
/// quasi-static paths (the `path` module).
pub type CtrOptions = RobotOptions<Ctr>;

impl RobotOptions<Ctr> {
    /// The default tolerance (relative and absolute) of the CTR's adaptive integrator.
    pub const DEFAULT_TOLERANCE: f64 = 1e-10;

    /// The usual step of the CTR's fixed-step integrators (m): the Jacobian paper's Table II
    /// setting.
    pub const DEFAULT_STEP: f64 = 0.01;

    /// The paper's setting (Table II): `integrator` (give it the 0.01 m step), Newton stopped
    /// at a residual of 1e-9 1/m — its effect on the tip (< 1e-9 m) is far below the
    /// integration error of a 0.01 m step (~1e-5 m, see the `ctr_table2` example).
    pub fn paper(integrator: Integrator) -> Self {
        Self {
            integrator,
            newton: NewtonOptions {
                residual_tolerance: 1e-9,
                ..NewtonOptions::default()
            },
            ..Self::default()
        }
    }

    /// The accurate reference: adaptive Dormand–Prince 5(4), tolerances 1e-12, at most 5,000
    /// steps per interval (a wild Newton trial fails fast instead of crawling), Newton
    /// tolerance 1e-11.
    pub fn reference() -> Self {
        Self {
            integrator: Integrator::AdaptiveDormandPrince {
                relative_tolerance: 1e-12,
                absolute_tolerance: 1e-12,
                max_steps: 5_000,
            },
            newton: NewtonOptions {
                residual_tolerance: 1e-11,
                ..NewtonOptions::default()
            },
            ..Self::default()
        }
    }
}

/// A solved configuration of [`CtrSolver`]: the shared [`RobotSolution`] (its fields say what
/// each means for the CTR).
pub type CtrSolution = RobotSolution;

/// A solved configuration with its Jacobians and compliance: the shared [`RobotJacobians`]
/// (`J^s` 6 × 2n, columns α₁…α_n then β₁…β_n).
pub type CtrJacobians = RobotJacobians;

/// The robot at one arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrSample {
    /// Arc length s (m).
    pub s: f64,
    /// Backbone frame `g(s)` (tube 1's material frame), world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Backbone curvature `u₁(s)` in the body frame (1/m).
    pub curvature: Vector3<f64>,
    /// Each tube's angle `ψ_i(s) = ψ₁(s) + θ_i(s)` (rad), `ψ₁(s) = ψ₁(0) + ∫₀ˢ u₁z`; frozen
    /// beyond a tube's tip.
    pub angles: Vec<f64>,
    /// Each tube's torsion `u_iz(s)` (1/m); frozen beyond a tube's tip (where it is 0).
    pub torsions: Vec<f64>,
    /// Whether tube i is present at s.
    pub present: Vec<bool>,
}

/// A cheaper, one-sided signal (the solutions' flag comes from the full test,
/// [`crate::jacobian::stability`]): under a pure tip force `A = ∂p/∂f` (the translational block of `C^s` at
/// the tip, `position_compliance` columns `f_x, f_y, f_z`) is symmetric at an equilibrium of a
/// conservative load (it is the inverse of a reduced Hessian of the potential energy); a negative
/// eigenvalue of its symmetric part proves the equilibrium unstable. Returns `None` when the tip
/// moment is not zero (the test does not apply) or when `A` has a NaN or infinite entry (no
/// verdict: a failed compliance is not evidence of instability), `Some(false)` when the
/// smallest eigenvalue is below `−1e-9 × ‖A‖`, else `Some(true)` (no instability detected).
/// It cannot see torsional snapping.
pub fn compliance_test(tip: &PointSensitivity, wrench: &Wrench) -> Option<bool> {
    if wrench.moment != Vector3::zeros() {
        return None;
    }
    let a: Matrix3<f64> = tip.position_compliance.fixed_columns::<3>(0).into_owned();
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let sym = (a + a.transpose()) * 0.5;
    let eig = sym.symmetric_eigenvalues();
    let scale = eig.amax();
    Some(eig.min() >= -1e-9 * scale)
}

/// Solves a [`CtrModel`] for configurations `q` and world-frame tip wrenches `w`, warm-started
/// from the last solution, with shapes along s and Jacobians by any of the three methods.
///
/// # Example
/// ```
/// use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver};
/// use cosserat::jacobian::JacobianMethod;
/// use cosserat::Wrench;
/// use nalgebra::Vector3;
///
/// let model = CtrModel::new(CtrRobot::table1());
/// let mut solver = CtrSolver::new(&model, CtrOptions::default())?;
/// let q = [0.0, 1.0, -0.5, -0.25, -0.15, -0.05];
/// let w = Wrench::new(Vector3::new(0.0, 0.0, -0.1), Vector3::zeros());
/// let r = solver.compute(JacobianMethod::DerivativePropagation, &q, &w)?;
/// assert_eq!(r.sensitivities.tip.jacobian.shape(), (6, 6));
/// assert_eq!(r.solution.stable(), Some(true));
/// # Ok::<(), cosserat::ctr::CtrError>(())
/// ```
#[derive(Debug)]
pub struct CtrSolver<'m> {
    model: &'m CtrModel,
    options: CtrOptions,
    js: JacobianSolver<'m, CtrModel>,
    /// The cold and warm paths' follower and solver ([`path`]).
    path: PathFollower<'m, CtrModel>,
    pass: ShapePass<'m>,
    /// The columns of the pass whose tip the current solution reports (all after a compute
    /// by derivative propagation, else none): the shape pass takes its steps.
    shape_columns: Columns,
    scratch: Vec<CtrSample>,
    /// The shared warm path: history, tangent, quasi-Newton buffers, the last warm J and C.
    warm: Warm,
    /// No warm state: the next solve follows the cold path ([`path`]).
    cold: bool,
    /// Whether a forward solve of the current call fell back from the quasi-Newton warm path
    /// to the full solve ([`RobotSolution::warm_fallback`]).
    warm_fallback: bool,
    /// The last solve's configuration, wrench, solution and verdict: where a warm solve's path
    /// starts when the solve from it fails or comes back unstable ([`path`]).
    previous: Previous,
}

/// The last solved `(q, w)`, its unknowns and whether it was stable under conservative loads.
#[derive(Clone, Debug)]
struct Previous {
    q: Vec<f64>,
    w: Wrench,
    x: Vec<f64>,
    stable: bool,
    /// Whether the fields hold a solve's (not after `reset` or `set_unknowns`).
    valid: bool,
}

impl Previous {
    fn record(&mut self, q: &[f64], w: &Wrench, x: &[f64], stability: Option<Stability>) {
        self.q.clear();
        self.q.extend_from_slice(q);
        self.w = *w;
        self.x.clear();
        self.x.extend_from_slice(x);
        self.stable = stability.is_some_and(|s| s.stable && s.conservative);
        self.valid = true;
    }
}

impl<'m> CtrSolver<'m> {
    /// A solver for `model` with validated `options`, starting from the straight,
    /// torsion-free guess.
    pub fn new(model: &'m CtrModel, options: CtrOptions) -> Result<Self, CtrError> {
        options.validate()?;
        let mut js = JacobianSolver::new(model, options.jacobian_options())?;
        js.set_stability_test(options.stability_check);
        let path = PathFollower::new(
            model,
            JacobianOptions {
                integrator: path::PATH_INTEGRATOR,
                arc_lengths: Vec::new(),
                ..options.jacobian_options()
            },
            (
                crate::robot::path::FIRST_STEP,
                options.min_continuation_step,
            ),
            false,
            true,
        )?;
        Ok(Self {
            model,
            pass: ShapePass::new(model, options.integrator)?,
            shape_columns: Columns::None,
            options,
            js,
            path,
            scratch: Vec::new(),
            warm: Warm::new(model),
            cold: true,
            warm_fallback: false,
            previous: Previous {
                q: Vec::with_capacity(model.actuator_dim()),
                w: Wrench::zero(),
                x: Vec::with_capacity(model.unknown_dim()),
                stable: false,
                valid: false,
            },
        })
    }

    /// The model.
    pub fn model(&self) -> &'m CtrModel {
        self.model
    }

    /// The options.
    pub fn options(&self) -> &CtrOptions {
        &self.options
    }

    /// The current unknowns (the last solution, the next initial guess).
    pub fn unknowns(&self) -> &[f64] {
        self.js.unknowns()
    }

    /// Overwrites the current unknowns (a saved solution's `unknowns`, or a guess): the next
    /// solve starts Newton from them (a warm solve), which picks the branch.
    pub fn set_unknowns(&mut self, unknowns: &[f64]) -> Result<(), CtrError> {
        self.previous.valid = false;
        self.warm.forget_trajectory();
        self.js.set_unknowns(unknowns)?;
        self.cold = false;
        self.shape_columns = Columns::None;
        Ok(())
    }

    /// Forgets the warm state: the next solve is cold and follows the quasi-static path from
    /// the aligned, unloaded robot ([`Self::solve`]).
    pub fn reset(&mut self) {
        self.cold = true;
        self.previous.valid = false;
        self.warm.clear();
        let zeros = vec![0.0; self.model.unknown_dim()];
        // Length is right by construction.
        let _ = self.js.set_unknowns(&zeros);
    }

    /// Solves the BVP for `q` and `w`, leaving the solution as the next guess; runs the
    /// stability test when [`RobotOptions::stability_check`] is set.
    ///
    /// A warm solve (after a solve, or [`Self::set_unknowns`]) starts from the current unknowns
    /// (with wrench continuation on failure); after a solve, where that fails or comes back
    /// unstable from a stable last solution, the robot snapped on the way: the solve follows
    /// the straight path from the last `(q, w)` and lands as a cold path does. A cold solve (a new solver, after
    /// [`Self::reset`]) returns the equilibrium a real robot reaches: it follows the
    /// quasi-static path from the aligned, unloaded robot — the relative rotations the short way
    /// to their targets, then the wrench — across any snap-through to the branch the robot
    /// jumps to ([`RobotSolution::snapped`]; the rule in full: the `path` module).
    pub fn solve(&mut self, q: &[f64], w: &Wrench) -> Result<CtrSolution, CtrError> {
        let mut out = CtrSolution::empty();
        self.solve_into(q, w, &mut out)?;
        Ok(out)
    }

    /// [`Self::solve`] into an existing solution (the last call's): a warm solve then allocates
    /// nothing.
    pub fn solve_into(
        &mut self,
        q: &[f64],
        w: &Wrench,
        out: &mut CtrSolution,
    ) -> Result<(), CtrError> {
        self.model.robot().validate_configuration(q)?;
        let (((report, tip), stability), cold, snapped) =
            self.on_its_path(q, w, |s| s.forward_tested(q, w), |d| d.1)?;
        self.cold = false;
        self.shape_columns = Columns::None;
        out.stability = stability;
        out.snapped = snapped;
        let (path_iterations, path_steps) = self.path.take_counts();
        out.iterations = report.iterations + path_iterations;
        out.continuation_steps = path_steps;
        out.cold = cold;
        out.warm_fallback = self.warm_fallback;
        out.world_from_tip = match tip {
            Some(t) => t,
            None => self.tip_pose(q, w)?,
        };
        out.unknowns.clear();
        out.unknowns.extend_from_slice(self.js.unknowns());
        out.tip_arc_length = self.model.robot().tip_arc_length(q)?;
        out.report = report;
        self.previous.record(q, w, self.js.unknowns(), stability);
        Ok(())
    }

    /// The forward solve and, when enabled, the stability test.
    #[allow(clippy::type_complexity)]
    fn forward_tested(
        &mut self,
        q: &[f64],
        w: &Wrench,
    ) -> Result<
        (
            (NewtonReport, Option<IsometryMatrix3<f64>>),
            Option<Stability>,
        ),
        CtrError,
    > {
        let done = self.forward(q, w)?;
        let stability = if self.options.stability_check {
            Some(self.js.stability_at_solution(q, w)?)
        } else {
            None
        };
        Ok((done, stability))
    }

    /// The solve at `(q, w)` by `attempt` (the forward solve or the compute, with the stability
    /// test) on the robot's path: after the cold path when cold; where a warm one fails, or
    /// comes back unstable (`stability` of its result) from a stable last solution, the move
    /// crossed a fold, and `attempt` runs again after the path from the last solve. Its result,
    /// whether the solve ran from the straight robot, and where it snapped.
    fn on_its_path<T>(
        &mut self,
        q: &[f64],
        w: &Wrench,
        mut attempt: impl FnMut(&mut Self) -> Result<T, CtrError>,
        stability: impl Fn(&T) -> Option<Stability>,
    ) -> Result<(T, bool, Option<f64>), CtrError> {
        let warm = !self.cold && self.previous.valid;
        let mut cold = self.cold;
        self.warm_fallback = false;
        self.path.take_counts();
        let mut snapped = self.leave_cold(q, w)?;
        let done = match attempt(self) {
            Err(CtrError::Solve(_)) if warm => None,
            Ok(done) if warm && self.lost_stability(stability(&done)) => None,
            done => Some(done?),
        };
        let done = match done {
            Some(done) => done,
            None => {
                cold = self.turns_past_pi(q);
                snapped = self.snap_from_previous(q, w)?;
                attempt(self)?
            }
        };
        Ok((done, cold, snapped))
    }

    /// Whether a warm solve from a stable last solution came back unstable under conservative
    /// loads: it crossed a fold, where the robot snaps.
    fn lost_stability(&self, stability: Option<Stability>) -> bool {
        self.previous.stable && stability.is_some_and(|s| s.conservative && !s.stable)
    }

    /// The warm path ([`path`]) from the last solve to `(q, w)`; returns where it snapped. A
    /// move that turns a tube by more than π relative to the last solve is no trajectory step:
    /// it follows the cold path instead (whose path parameter `snapped` then is).
    fn snap_from_previous(&mut self, q: &[f64], w: &Wrench) -> Result<Option<f64>, CtrError> {
        self.warm.clear();
        if self.turns_past_pi(q) {
            return self.cold_path(q, w);
        }
        let from_q = self.previous.q.clone();
        let from_x = self.previous.x.clone();
        self.warm_path((&from_q, self.previous.w), &from_x, q, w)
    }

    /// Whether `q` turns a tube by more than π relative to the last solve (a snap's move then
    /// follows the cold path).
    fn turns_past_pi(&self, q: &[f64]) -> bool {
        let n = self.model.tubes();
        (0..n).any(|i| (q[i] - self.previous.q[i]).abs() > std::f64::consts::PI)
    }

    /// A cold solve: [`Self::reset`], then [`Self::solve`] (the quasi-static path).
    pub fn solve_from_straight(&mut self, q: &[f64], w: &Wrench) -> Result<CtrSolution, CtrError> {
        self.model.robot().validate_configuration(q)?;
        self.reset();
        self.solve(q, w)
    }

    /// If cold, runs the cold path to `(q, w)` and returns where it snapped. If the path fails
    /// (no equilibrium found past a fold), one Newton solve from the straight guess at the target
    /// is the last resort; if that fails too, the path's failure ([`CtrError::PathFailed`]:
    /// where and why) is the error (reported at once: no load continuation, whose cost on a
    /// configuration without a reachable equilibrium is unbounded in practice).
    fn leave_cold(&mut self, q: &[f64], w: &Wrench) -> Result<Option<f64>, CtrError> {
        if !self.cold {
            return Ok(None);
        }
        let path_error = match self.cold_path(q, w) {
            Ok(snapped) => return Ok(snapped),
            Err(e @ CtrError::PathFailed(_)) => Some(e),
            Err(CtrError::Solve(_)) => None,
            Err(e) => return Err(e),
        };
        self.js.set_unknowns(&vec![0.0; self.model.unknown_dim()])?;
        let newton = self.options.newton;
        match self.js.solve_once(q, w, &newton) {
            Ok(_) => Ok(None),
            Err(crate::SolveError::Model(e)) => Err(e.into()),
            Err(e) => Err(path_error.unwrap_or(e.into())),
        }
    }

    /// Solves, then computes `J^s`, `C^s` and the point Jacobians by `method` at the tip and at
    /// [`RobotOptions::arc_lengths`], with the stability test.
    pub fn compute(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
    ) -> Result<CtrJacobians, CtrError> {
        let mut out = CtrJacobians::empty();
        self.compute_into(method, q, w, &mut out)?;
        Ok(out)
    }

    /// [`Self::compute`] into an existing result (the last call's): a warm compute by
    /// derivative propagation then allocates nothing. A control loop:
    ///
    /// ```
    /// use cosserat::Wrench;
    /// use cosserat::ctr::{CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolver};
    /// use cosserat::jacobian::{Integrator, JacobianMethod};
    ///
    /// let model = CtrModel::new(CtrRobot::table1());
    /// let options = CtrOptions::paper(Integrator::AdamsBashforth4 { step: 0.01 });
    /// let mut solver = CtrSolver::new(&model, options)?;
    /// let mut out = CtrJacobians::empty(); // reused by every call
    /// for k in 0..50 {
    ///     let t = 1e-3 * k as f64;
    ///     let q = [0.3 * t.sin(), 0.5 + 0.2 * t, -0.5, -0.25, -0.15, -0.05];
    ///     solver.compute_into(JacobianMethod::DerivativePropagation, &q, &Wrench::zero(), &mut out)?;
    ///     let (j, c) = (&out.sensitivities.tip.jacobian, &out.sensitivities.tip.compliance);
    ///     assert_eq!((j.shape(), c.shape()), ((6, 6), (6, 6)));
    /// }
    /// // Along a slow trajectory, a solve + J + C is one derivative-propagation pass.
    /// assert_eq!(out.solution.report.residual_evaluations, 1);
    /// # Ok::<(), cosserat::ctr::CtrError>(())
    /// ```
    pub fn compute_into(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
        out: &mut CtrJacobians,
    ) -> Result<(), CtrError> {
        self.model.robot().validate_configuration(q)?;
        let ((report, stability), cold, snapped) =
            self.on_its_path(q, w, |s| s.compute_tested(method, q, w, out), |d| d.1)?;
        self.cold = false;
        let s = &mut out.solution;
        s.stability = stability;
        s.snapped = snapped;
        let (path_iterations, path_steps) = self.path.take_counts();
        s.iterations = report.iterations + path_iterations;
        s.continuation_steps = path_steps;
        s.cold = cold;
        s.warm_fallback = self.warm_fallback;
        s.unknowns.clear();
        s.unknowns.extend_from_slice(self.js.unknowns());
        s.tip_arc_length = self.model.robot().tip_arc_length(q)?;
        s.world_from_tip = out.sensitivities.tip.world_from_body;
        self.shape_columns = match method {
            JacobianMethod::DerivativePropagation => Columns::All,
            _ => Columns::None,
        };
        s.report = report;
        self.previous.record(q, w, self.js.unknowns(), stability);
        Ok(())
    }

    /// The solve, J and C by `method`, and the stability test when enabled.
    fn compute_tested(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
        out: &mut CtrJacobians,
    ) -> Result<(NewtonReport, Option<Stability>), CtrError> {
        let learn = method == JacobianMethod::DerivativePropagation && self.options.fast_forward;
        let warm = if learn {
            self.compute_warm(q, w)?
        } else {
            None
        };
        let report = match warm {
            Some(report) => {
                self.warm.take_result(&mut out.sensitivities);
                report
            }
            None => {
                let (report, _) = self.forward(q, w)?;
                self.js
                    .jacobian_at_solution_into(method, q, w, &mut out.sensitivities)?;
                report
            }
        };
        if learn {
            self.warm.learn(&self.js, q, w);
        }
        let stability = match out.sensitivities.stability {
            Some(st) if self.options.stability_check => Some(st),
            _ if self.options.stability_check => Some(self.js.stability_at_solution(q, w)?),
            _ => None,
        };
        Ok((report, stability))
    }

    /// The tip pose for the current unknowns (one plain IVP pass).
    pub fn tip_pose(&mut self, q: &[f64], w: &Wrench) -> Result<IsometryMatrix3<f64>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = std::mem::take(&mut self.scratch);
        let u = self.js.unknowns().to_vec();
        let r = self.pass.run(Columns::None, &u, q, w, &[], Some(&mut out));
        self.scratch = out;
        r
    }

    /// The robot at the arc lengths `arc_lengths` (each in `[0, β₁ + L₁]`, any order) for the
    /// current unknowns (call after [`Self::solve`]): frames, curvature, every tube's angle and
    /// torsion. One pass with the steps of the one that gave the solution's tip (plain, or after
    /// a compute by derivative propagation that pass): a sample at `β₁ + L₁` is
    /// [`RobotSolution::world_from_tip`] exactly.
    pub fn shape(
        &mut self,
        q: &[f64],
        w: &Wrench,
        arc_lengths: &[f64],
    ) -> Result<Vec<CtrSample>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = Vec::with_capacity(arc_lengths.len());
        let u = self.js.unknowns().to_vec();
        self.pass
            .run(self.shape_columns, &u, q, w, arc_lengths, Some(&mut out))?;
        Ok(out)
    }
}
