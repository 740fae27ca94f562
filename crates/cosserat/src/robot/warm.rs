//! The warm path of any robot solver along a trajectory, written once over
//! [`RobotModel`] and its [`JacobianSolver`]:
//!
//! * **the predictor chain**: the branch's tangent from the last derivative-propagation computes
//!   ([`Tangent`]: `∂y_u/∂(q, w) = −X`, with the last predictions' errors carried forward), else
//!   the Lagrange polynomial through the last converged solutions ([`Warm::predict`]), else the
//!   robot's own guess (the caller's: the CTR's last solution, the TDCR's statics guess with its
//!   defect);
//! * **quasi-Newton acceptance** ([`Warm::quasi_newton`]): the prediction is accepted after one
//!   plain pass when it meets the residual tolerance; else steps with the last `B_u` updated by
//!   Broyden's rank-one formula, and an exact refresh of `B_u` (forward differences) when a step
//!   fails to reduce the residual; `None` when even a refreshed step stalls, so the caller falls
//!   back to its full (cold) solve;
//! * **warm computes** ([`Warm::compute`]): the same with an evaluation expected to land within
//!   the tolerance done by the derivative-propagation pass itself, which then also yields `J`,
//!   `C` (and the exact `B_u`, and the tangent for the next prediction).
//!
//! The solution always meets the same residual tolerance as the full solve (the tolerance is the
//! caller's Newton tolerance, on the same 2-norm). All buffers are sized at creation: a warm
//! solve allocates nothing once [`HISTORY`] solutions and two tangent points are held.

use crate::jacobian::{JacobianMethod, JacobianResult, JacobianSolver, RobotModel};
use crate::solver::Termination;
use crate::solver::dense;
use crate::solver::newton::NewtonReport;
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{DMatrix, IsometryMatrix3, Vector3};

/// Converged solutions the predictor keeps.
pub(crate) const HISTORY: usize = 4;

/// Quasi-Newton steps before a warm solve gives up (and the caller's full solve runs).
pub(crate) const MAX_STEPS: usize = 12;

/// Solves after the last exact `B_u` (a refresh or a derivative-propagation pass) beyond
/// which a prediction that misses the tolerance refreshes `B_u` (and `T`) exactly before its
/// step. Broyden's updates keep `B_u` right only along the steps taken; the history's
/// refinement (and the tip of [`Warm::refined_tip`]) needs it right in every direction, and
/// along a trajectory whose predictions rarely need a step it drifts: on the TDCR under a
/// turning 0.2 N tip force the predictions' residuals grew from 1e-10 to 1e-8 within ~70
/// solves of an exact refresh.
const STALE_AFTER: usize = 16;

/// A robot's plain IVP pass: the distal residual at the unknowns `x` into `r`, the tip pose
/// back; `Ok(None)` when the pass fails to integrate or the residual is not finite (a rejected
/// trial), `Err` for an error of the inputs.
pub(crate) trait PlainPass {
    /// The robot's error type.
    type Error: From<ModelError>;

    /// One plain pass at `x` for `(q, w)`.
    fn residual(
        &mut self,
        x: &[f64],
        q: &[f64],
        w: &Wrench,
        r: &mut [f64],
    ) -> Result<Option<IsometryMatrix3<f64>>, Self::Error>;
}

/// Buffers of the quasi-Newton path (all of length m or m × m, row-major).
#[derive(Clone, Debug)]
pub(crate) struct Quasi {
    m: usize,
    /// The current `B_u` estimate and whether it is set.
    b: Vec<f64>,
    have_b: bool,
    lu: Vec<f64>,
    piv: Vec<usize>,
    x: Vec<f64>,
    xt: Vec<f64>,
    r: Vec<f64>,
    rt: Vec<f64>,
    dx: Vec<f64>,
    scales: Vec<f64>,
    /// The unknowns a warm compute started from (restored when it gives up).
    start: Vec<f64>,
    /// `‖r⁺‖ / ‖r‖` of the last step of a warm compute: how far the next step is expected to
    /// reduce the residual.
    contraction: Option<f64>,
    /// Whether the last prediction of a warm compute landed within half the tolerance
    /// (the next one then goes straight to the derivative-propagation pass).
    prediction_ok: bool,
    /// The last [`HISTORY`] converged `(ζ, y_u − g)` (the predictor), newest first, `y_u`
    /// refined by one more step, `g` the robot's guess there (zero without one): the defect of
    /// the guess, which the predictor extrapolates.
    history: Vec<(Vec<f64>, Vec<f64>)>,
    /// The robot's guess at the point being solved (zero without one).
    guess: Vec<f64>,
    /// The newest converged unknowns (a prediction applies only from there).
    last_solution: Vec<f64>,
    /// Scratch: the scaled `(q, w)` of a prediction.
    z: Vec<f64>,
    /// The tip positions of the passes at `x` and at `xt`.
    tip_x: Vector3<f64>,
    tip_xt: Vector3<f64>,
    /// `T ≈ ∂p(ℓ)/∂y_u` (3 × m, row-major) and whether it is set: exact after an exact refresh
    /// of `B_u` or a derivative-propagation pass, then updated by Broyden's formula along the
    /// quasi-Newton steps as `B_u` is.
    tip_sens: Vec<f64>,
    have_tip_sens: bool,
    /// Solves since `B_u` was last exact.
    b_age: usize,
    /// The fit's own errors along the trajectory ([`Warm::predict`]).
    fit: FitErrors,
    /// The newest solution's tip refined by the same step as its unknowns in the history
    /// (`p + T dx`): what a robot's guess may take from the last solution (see
    /// [`Warm::refined_tip`]).
    refined_tip: Option<Vector3<f64>>,
}

/// The errors of the Lagrange fit at the last two solutions it predicted, carried forward
/// (see [`Warm::predict`]): on a smooth trajectory the fit misses by an error that itself
/// varies smoothly.
#[derive(Clone, Debug)]
struct FitErrors {
    /// The raw fit at the point being solved, its step `‖ζ − ζ₁‖` and order (points used),
    /// if the solve started from one.
    pending: Option<(f64, usize)>,
    prediction: Vec<f64>,
    /// The error (refined solution − raw fit) at the newest solution, its step and order;
    /// the same at the one before.
    last: Option<(f64, usize)>,
    error: Vec<f64>,
    before: Option<(f64, usize)>,
    error_before: Vec<f64>,
    /// Whether `error` was recorded by the newest solve (so an exact refinement may redo it).
    fresh: bool,
}

impl FitErrors {
    fn new(m: usize) -> Self {
        Self {
            pending: None,
            prediction: vec![0.0; m],
            last: None,
            error: vec![0.0; m],
            before: None,
            error_before: vec![0.0; m],
            fresh: false,
        }
    }

    fn clear(&mut self) {
        self.pending = None;
        self.last = None;
        self.before = None;
        self.fresh = false;
    }

    /// After a converged solve whose refined solution is `refined`: its fit's error becomes
    /// the newest, or the chain breaks when the solve did not start from a fit.
    fn record(&mut self, refined: impl Iterator<Item = f64>) {
        match self.pending.take() {
            Some(step) => {
                std::mem::swap(&mut self.error, &mut self.error_before);
                self.before = self.last;
                for ((e, r), p) in self.error.iter_mut().zip(refined).zip(&self.prediction) {
                    *e = r - p;
                }
                self.last = Some(step);
                self.fresh = true;
            }
            None => self.clear(),
        }
    }

    /// The newest error again, from a better refinement of the same solution.
    fn redo(&mut self, refined: impl Iterator<Item = f64>) {
        if self.fresh {
            for ((e, r), p) in self.error.iter_mut().zip(refined).zip(&self.prediction) {
                *e = r - p;
            }
        }
    }

    /// Adds to the raw fit `x` (step `step`, order `order`) the last errors carried forward,
    /// as the error per `step^order` extrapolated linearly, when the last two errors are of
    /// the same order and agree within their size (a smooth trend, not noise, which is left
    /// alone).
    fn correct(&self, step: f64, order: usize, x: &mut [f64]) {
        let (Some((l1, o1)), Some((l0, o0))) = (self.last, self.before) else {
            return;
        };
        if o1 != order || o0 != order || l1 <= 0.0 || l0 <= 0.0 {
            return;
        }
        let p = i32::try_from(order).unwrap_or(4);
        let (f1, f0) = ((step / l1).powi(p), (step / l0).powi(p));
        let change: f64 = self
            .error
            .iter()
            .zip(&self.error_before)
            .map(|(a, b)| (f1 * a - f0 * b).powi(2))
            .sum();
        let size: f64 = self.error.iter().map(|a| (f1 * a).powi(2)).sum();
        if change < size {
            for ((xr, e1), e0) in x.iter_mut().zip(&self.error).zip(&self.error_before) {
                *xr += 2.0 * f1 * e1 - f0 * e0;
            }
        }
    }
}

/// The solution branch at the last two derivative-propagation computes: the predictor of the
/// next warm compute. Coordinates `ζ = (q, w)` divided by the model's natural scales, so that
/// the inner products below weigh angles, lengths and loads alike.
#[derive(Clone, Debug)]
struct Tangent {
    /// The newest point's solution (a prediction applies only from there).
    solution: Vec<f64>,
    /// `(ζ, y_u, ∂y_u/∂ζ)` (the last row-major m × (n_q + 6)), newest first, at most two; `y_u`
    /// refined by one Newton step beyond the solution.
    points: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// The step length `‖d‖` of the two-point prediction of the point being solved, if the
    /// solve started from one.
    pending: Option<f64>,
    prediction: Vec<f64>,
    /// The error of the newest point's two-point prediction and its step length, and the same
    /// for the point before.
    defect: Option<f64>,
    defect_error: Vec<f64>,
    defect_before: Option<f64>,
    defect_error_before: Vec<f64>,
    scales: Vec<f64>,
    d: Vec<f64>,
}

impl Tangent {
    fn new<M: RobotModel + ?Sized>(model: &M) -> Self {
        let nq = model.actuator_dim();
        let m = model.unknown_dim();
        let mut scales = vec![1.0; nq];
        model.actuator_scales(&mut scales);
        scales.extend_from_slice(&model.wrench_scales());
        let nz = scales.len();
        Self {
            solution: Vec::with_capacity(m),
            points: Vec::with_capacity(2),
            pending: None,
            prediction: Vec::with_capacity(m),
            defect: None,
            defect_error: Vec::with_capacity(m),
            defect_before: None,
            defect_error_before: Vec::with_capacity(m),
            d: vec![0.0; nz],
            scales,
        }
    }

    fn clear(&mut self) {
        self.solution.clear();
        self.points.clear();
        self.pending = None;
        self.defect = None;
        self.defect_before = None;
    }

    fn scaled(&self, q: &[f64], w: &Wrench, out: &mut Vec<f64>) {
        out.clear();
        out.extend(q.iter().chain(w.to_force_first().iter()));
        for (v, s) in out.iter_mut().zip(&self.scales) {
            *v /= s;
        }
    }

    /// Records the solution `x` at `(q, w)`, its Newton correction `dx` and
    /// `X = B_u⁻¹ [B_q B_w]` (no allocation once two points are held).
    fn record(&mut self, q: &[f64], w: &Wrench, x: &[f64], dx: &[f64], boundary: &DMatrix<f64>) {
        self.solution.clear();
        self.solution.extend_from_slice(x);
        let mut point = if self.points.len() == 2 {
            self.points.pop().unwrap_or_default()
        } else {
            Default::default()
        };
        self.scaled(q, w, &mut point.0);
        point.1.clear();
        point.1.extend(x.iter().zip(dx).map(|(a, b)| a + b));
        let (m, nz) = boundary.shape();
        point.2.clear();
        for r in 0..m {
            for c in 0..nz {
                point.2.push(-boundary[(r, c)] * self.scales[c]);
            }
        }
        std::mem::swap(&mut self.defect_error, &mut self.defect_error_before);
        self.defect_before = self.defect;
        self.defect = self.pending.take();
        if self.defect.is_some() {
            self.defect_error.clear();
            self.defect_error
                .extend(point.1.iter().zip(&self.prediction).map(|(a, b)| a - b));
        }
        self.points.insert(0, point);
    }

    /// The predicted unknowns at `(q, w)` into `x`, when the newest point's solution is `x`.
    /// With one point, the tangent step `y₁ + D₁ d` (`d = ζ − ζ₁`, `D = ∂y_u/∂ζ`). With two,
    /// along the last move `Δ = ζ₁ − ζ₀` (`τ = ⟨d, Δ⟩ / ‖Δ‖²`, clamped to [0, 2]) the quadratic
    /// through both solutions with the curvature from the change of the tangent, and the
    /// tangent across it:
    ///
    /// ```text
    /// y ≈ y₁ + τ (y₁ − y₀) + ½ τ (1 + τ) (D₁ − D₀) Δ + D₁ (d − τ Δ) + ‖d‖³ (2 g₁ − g₀)
    /// ```
    ///
    /// The solutions carry the discretisation's own dependence on ζ exactly; the propagated
    /// tangents (derivatives of the continuous model, off the discrete ones by the integration
    /// error) enter only through the curvature and the sideways terms. The last term carries the
    /// errors of the same prediction at the last two points forward as the third-order term they
    /// are: `g_k = e_k / ‖d_k‖³`, the error per cubed step, extrapolated linearly (`g₁` alone
    /// while the two differ by more than `g₁`'s size); on a smooth trajectory it changes little
    /// from step to step.
    fn predict(&mut self, q: &[f64], w: &Wrench, x: &mut [f64]) -> bool {
        self.pending = None;
        let Some((z1, x1, d1)) = self.points.first() else {
            return false;
        };
        if self.solution.as_slice() != x {
            return false;
        }
        x.copy_from_slice(x1);
        let mut d = std::mem::take(&mut self.d);
        self.scaled(q, w, &mut d);
        for (di, zi) in d.iter_mut().zip(z1) {
            *di -= zi;
        }
        let nz = d.len();
        let mv =
            |row: &[f64], v: &dyn Fn(usize) -> f64| (0..nz).map(|c| row[c] * v(c)).sum::<f64>();
        match self.points.get(1) {
            Some((z0, x0, d0)) => {
                let delta = |i: usize| z1[i] - z0[i];
                let den: f64 = (0..nz).map(|i| delta(i) * delta(i)).sum();
                let tau = if den > 0.0 {
                    ((0..nz).map(|i| d[i] * delta(i)).sum::<f64>() / den).clamp(0.0, 2.0)
                } else {
                    0.0
                };
                for (r, xr) in x.iter_mut().enumerate() {
                    let row1 = &d1[r * nz..(r + 1) * nz];
                    let row0 = &d0[r * nz..(r + 1) * nz];
                    let curvature = mv(row1, &delta) - mv(row0, &delta);
                    let sideways = mv(row1, &|c| d[c] - tau * delta(c));
                    *xr += tau * (x1[r] - x0[r]) + 0.5 * tau * (1.0 + tau) * curvature + sideways;
                }
                let step = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                self.prediction.clear();
                self.prediction.extend_from_slice(x);
                self.pending = Some(step);
                if let Some(last) = self.defect.filter(|&l| l > 0.0) {
                    // The error per cubed step, extrapolated linearly from the last two while
                    // they change by less than their size (else the last one alone).
                    let f1 = (step / last).powi(3);
                    let f0 = self
                        .defect_before
                        .filter(|&l| l > 0.0)
                        .map_or(0.0, |l| (step / l).powi(3));
                    let (e1, e0) = (&self.defect_error, &self.defect_error_before);
                    let smooth = f0 > 0.0 && {
                        let change: f64 = e1
                            .iter()
                            .zip(e0)
                            .map(|(a, b)| (f1 * a - f0 * b).powi(2))
                            .sum();
                        let size: f64 = e1.iter().map(|a| (f1 * a).powi(2)).sum();
                        change < size
                    };
                    for (r, xr) in x.iter_mut().enumerate() {
                        *xr += if smooth {
                            2.0 * f1 * e1[r] - f0 * e0[r]
                        } else {
                            f1 * e1[r]
                        };
                    }
                }
            }
            None => {
                for (r, xr) in x.iter_mut().enumerate() {
                    *xr += mv(&d1[r * nz..(r + 1) * nz], &|c| d[c]);
                }
            }
        }
        self.d = d;
        true
    }
}

/// How a residual evaluation of the warm compute went.
enum Evaluation {
    /// The pass failed or the residual is not finite.
    Failed,
    /// A plain pass.
    Plain,
    /// The derivative-propagation pass (its J and C for [`Warm::take_result`]).
    Augmented,
}

impl Quasi {
    fn new<M: RobotModel + ?Sized>(model: &M) -> Self {
        let m = model.unknown_dim();
        let mut scales = vec![1.0; m];
        model.unknown_scales(&mut scales);
        Self {
            m,
            b: vec![0.0; m * m],
            have_b: false,
            lu: vec![0.0; m * m],
            piv: vec![0; m],
            x: vec![0.0; m],
            xt: vec![0.0; m],
            r: vec![0.0; m],
            rt: vec![0.0; m],
            dx: vec![0.0; m],
            scales,
            start: vec![0.0; m],
            contraction: None,
            prediction_ok: false,
            history: Vec::with_capacity(HISTORY),
            guess: vec![0.0; m],
            last_solution: Vec::with_capacity(m),
            z: Vec::new(),
            tip_x: Vector3::zeros(),
            tip_xt: Vector3::zeros(),
            tip_sens: vec![0.0; 3 * m],
            have_tip_sens: false,
            b_age: 0,
            fit: FitErrors::new(m),
            refined_tip: None,
        }
    }

    /// The Newton step `dx = −B⁻¹ r`; false when B is unset or singular.
    fn newton_step(&mut self) -> bool {
        for (d, r) in self.dx.iter_mut().zip(&self.r) {
            *d = -r;
        }
        self.have_b && lu_solve(&self.b, &mut self.lu, &mut self.piv, &mut self.dx)
    }

    /// The trial `xt = x + dx` of the Newton step; false as [`Self::newton_step`].
    fn trial_step(&mut self) -> bool {
        if !self.newton_step() {
            return false;
        }
        for ((t, x), d) in self.xt.iter_mut().zip(&self.x).zip(&self.dx) {
            *t = x + d;
        }
        true
    }

    /// Broyden's rank-one update after the step `dx` from `x` (residual `r`) to `xt` (`rt`):
    /// `B += (Δr − B Δx) Δxᵀ / (Δxᵀ Δx)`.
    fn broyden_update(&mut self) {
        let m = self.m;
        let dd: f64 = self.dx.iter().map(|v| v * v).sum();
        if dd > 0.0 {
            for i in 0..m {
                let mut bdx = 0.0;
                for j in 0..m {
                    bdx += self.b[i * m + j] * self.dx[j];
                }
                let k = (self.rt[i] - self.r[i] - bdx) / dd;
                for j in 0..m {
                    self.b[i * m + j] += k * self.dx[j];
                }
            }
            if self.have_tip_sens {
                let dp = self.tip_xt - self.tip_x;
                for i in 0..3 {
                    let row = &mut self.tip_sens[i * m..(i + 1) * m];
                    let tdx: f64 = row.iter().zip(&self.dx).map(|(t, d)| t * d).sum();
                    let k = (dp[i] - tdx) / dd;
                    for (t, d) in row.iter_mut().zip(&self.dx) {
                        *t += k * d;
                    }
                }
            }
        }
    }
}

impl Quasi {
    /// The newest solution's tip `p + T dx` with the step `dx` that refined its unknowns (`p`
    /// alone without `T`).
    fn refine_tip(&mut self) {
        let mut p = self.tip_x;
        if self.have_tip_sens {
            let m = self.m;
            for (i, pi) in p.iter_mut().enumerate() {
                let row = &self.tip_sens[i * m..(i + 1) * m];
                *pi += row.iter().zip(&self.dx).map(|(t, d)| t * d).sum::<f64>();
            }
        }
        self.refined_tip = Some(p);
    }
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `A x = b` in place in `b` (A row-major m × m, copied into `lu`) by the crate's dense
/// LU ([`crate::solver::dense`]); false when A is singular to working precision (its relative
/// pivot test) or the solution is not finite.
pub(crate) fn lu_solve(a: &[f64], lu: &mut [f64], piv: &mut [usize], b: &mut [f64]) -> bool {
    let m = b.len();
    lu.copy_from_slice(a);
    if dense::lu_factor(lu, piv, m).is_err() {
        return false;
    }
    dense::lu_solve(lu, piv, m, b);
    b.iter().all(|v| v.is_finite())
}

fn converged(iterations: usize, rn: f64, evals: usize, jac_evals: usize) -> NewtonReport {
    NewtonReport {
        termination: Termination::ResidualTolerance,
        iterations,
        residual_norm: rn,
        residual_evaluations: evals,
        jacobian_evaluations: jac_evals,
    }
}

/// The warm state of a robot solver along a trajectory (module docs): the history of converged
/// solutions, the tangent, the quasi-Newton buffers and the last warm compute's J and C.
#[derive(Clone, Debug)]
pub(crate) struct Warm {
    quasi: Quasi,
    tangent: Tangent,
    /// The last derivative-propagation result of a warm compute.
    dp: JacobianResult,
}

impl Warm {
    /// The warm state of a solver of `model`: empty (the first solves have no prediction).
    pub(crate) fn new<M: RobotModel + ?Sized>(model: &M) -> Self {
        Self {
            quasi: Quasi::new(model),
            tangent: Tangent::new(model),
            dp: JacobianResult::empty(),
        }
    }

    /// Forgets the trajectory (the history and the tangent); keeps `B_u` as a first estimate.
    pub(crate) fn forget_trajectory(&mut self) {
        self.quasi.history.clear();
        self.quasi.refined_tip = None;
        self.quasi.fit.clear();
        self.tangent.clear();
    }

    /// Forgets everything: the trajectory and `B_u`.
    pub(crate) fn clear(&mut self) {
        self.forget_trajectory();
        self.quasi.have_b = false;
        self.quasi.have_tip_sens = false;
    }

    /// After a failed quasi-Newton solve: forgets `B_u` and the history of solutions.
    pub(crate) fn forget_after_failure(&mut self) {
        self.quasi.have_b = false;
        self.quasi.have_tip_sens = false;
        self.quasi.history.clear();
        self.quasi.refined_tip = None;
        self.quasi.fit.clear();
    }

    /// The newest solution's tip position refined by the step that refined its unknowns for
    /// the predictor (`p + T dx`, `T ≈ ∂p(ℓ)/∂y_u` exact after a derivative-propagation pass or
    /// an exact refresh, then Broyden-updated along the steps); `None` without a history.
    ///
    /// A robot's guess that uses the last solution's outputs (the TDCR's statics guess takes
    /// the tip force's lever arm from the last tip) must take them refined: the solution meets
    /// the tolerance, not zero, and its error would enter every defect of the history, which
    /// the fourth-order extrapolation amplifies ~15 times (under a 0.2 N tip force the TDCR's
    /// predictions then missed the tolerance by ~3× whatever the tolerance).
    pub(crate) fn refined_tip(&self) -> Option<Vector3<f64>> {
        self.quasi.refined_tip
    }

    /// Swaps the last warm compute's J and C into `out`.
    pub(crate) fn take_result(&mut self, out: &mut JacobianResult) {
        std::mem::swap(out, &mut self.dp);
    }

    /// The quasi-Newton forward solve for `(q, w)` from the prediction, plain passes only
    /// (module docs): the starting point is the Lagrange prediction from the history when the
    /// current unknowns of `js` are its newest solution, else `guess` if given, else those
    /// unknowns. On success the solution is set as the unknowns of `js` and recorded, and the
    /// report and the tip pose of the last pass come back; `None` when it does not converge
    /// within [`MAX_STEPS`] or stalls after an exact refresh of `B_u` (the unknowns of `js` are
    /// then unchanged, and the caller runs its full solve).
    pub(crate) fn quasi_newton<M, P>(
        &mut self,
        js: &mut JacobianSolver<'_, M>,
        pass: &mut P,
        tol: f64,
        q: &[f64],
        w: &Wrench,
        guess: Option<&[f64]>,
    ) -> Result<Option<(NewtonReport, IsometryMatrix3<f64>)>, P::Error>
    where
        M: RobotModel + ?Sized,
        P: PlainPass,
    {
        let m = self.quasi.m;
        self.quasi.x.copy_from_slice(js.unknowns());
        self.set_guess(guess);
        if !self.predict(q, w) {
            if let Some(g) = guess {
                self.quasi.x.copy_from_slice(g);
            }
        }
        let Some(mut tip) = self.residual_at(pass, false, q, w)? else {
            return Ok(None);
        };
        let mut evals = 1;
        let mut jac_evals = 0;
        let mut rn = norm(&self.quasi.r);
        let mut iterations = 0;
        let mut refreshed = false;
        while rn > tol {
            if iterations >= MAX_STEPS {
                return Ok(None);
            }
            if iterations == 0 && self.quasi.have_b && self.quasi.b_age > STALE_AFTER {
                // A stale B_u (and T): exact again by one pass with the unknowns' columns.
                let qn = &mut self.quasi;
                match js.unknown_sensitivities(&qn.x, q, w, &mut qn.b, &mut qn.tip_sens) {
                    Ok(true) => {
                        qn.b_age = 0;
                        evals += 1;
                        jac_evals += 1;
                        refreshed = true;
                    }
                    Ok(false) => qn.have_b = false,
                    Err(SolveError::Model(e)) => return Err(e.into()),
                    Err(_) => qn.have_b = false,
                }
            }
            if !self.quasi.have_b {
                if !self.refresh_jacobian(pass, q, w)? {
                    return Ok(None);
                }
                evals += m;
                jac_evals += 1;
                refreshed = true;
            }
            iterations += 1;
            let qn = &mut self.quasi;
            if !qn.trial_step() {
                if refreshed {
                    return Ok(None);
                }
                qn.have_b = false;
                continue;
            }
            let trial = self.residual_at(pass, true, q, w)?;
            evals += 1;
            let qn = &mut self.quasi;
            let rtn = norm(&qn.rt);
            match trial {
                Some(t) if rtn < 0.9 * rn || rtn <= tol => {
                    qn.broyden_update();
                    qn.x.copy_from_slice(&qn.xt);
                    qn.r.copy_from_slice(&qn.rt);
                    qn.tip_x = qn.tip_xt;
                    rn = rtn;
                    tip = t;
                    refreshed = false;
                }
                _ => {
                    // The step did not reduce the residual: refresh B_u exactly and retry;
                    // a refreshed step that stalls gives up.
                    if refreshed {
                        return Ok(None);
                    }
                    qn.have_b = false;
                }
            }
        }
        js.set_unknowns(&self.quasi.x)?;
        self.remember(q, w);
        Ok(Some((converged(iterations, rn, evals, jac_evals), tip)))
    }

    /// The warm compute by derivative propagation (module docs): predicts the unknowns from the
    /// branch's tangent, else as [`Self::quasi_newton`] does, then quasi-Newton with plain
    /// passes, except that an evaluation expected to land within the tolerance — the prediction,
    /// when the last one landed within half of it; a step, when the contraction of the last step
    /// says so — is the derivative-propagation pass itself, which then also yields `J` and `C`
    /// (in [`Self::take_result`]; the exact `B_u` for the next step). `None` when it does not
    /// converge within [`MAX_STEPS`] (the unknowns of `js` are then as they were, for the
    /// caller's full solve). Call [`Self::learn`] after every compute by derivative
    /// propagation, this one's or the full solve's.
    pub(crate) fn compute<M, P>(
        &mut self,
        js: &mut JacobianSolver<'_, M>,
        pass: &mut P,
        tol: f64,
        q: &[f64],
        w: &Wrench,
        guess: Option<&[f64]>,
    ) -> Result<Option<NewtonReport>, P::Error>
    where
        M: RobotModel + ?Sized,
        P: PlainPass,
    {
        self.quasi.start.copy_from_slice(js.unknowns());
        self.quasi.x.copy_from_slice(js.unknowns());
        self.set_guess(guess);
        // A robot's guess is extrapolated by its defect (exact where the guess is); without
        // one, the branch's tangent predicts, else the fit of the last solutions.
        let predicted = match guess {
            Some(g) => {
                if !self.predict(q, w) {
                    self.quasi.x.copy_from_slice(g);
                }
                true
            }
            None => {
                let tangent = self.tangent.predict(q, w, &mut self.quasi.x);
                if !tangent {
                    self.predict(q, w);
                }
                tangent
            }
        };
        let direct = predicted && self.quasi.prediction_ok;
        let (mut evals, mut jac_evals, mut iterations) = (1, usize::from(direct), 0);
        let mut last_augmented = match self.evaluate(js, pass, false, direct, q, w)? {
            Evaluation::Failed => return self.give_up(js),
            Evaluation::Plain => false,
            Evaluation::Augmented => true,
        };
        let mut rn = norm(&self.quasi.r);
        if predicted {
            self.quasi.prediction_ok = rn <= 0.5 * tol;
        }
        while rn > tol {
            if iterations >= MAX_STEPS || !self.quasi.have_b {
                return self.give_up(js);
            }
            iterations += 1;
            let qn = &mut self.quasi;
            if !qn.trial_step() {
                return self.give_up(js);
            }
            let augmented = qn.contraction.is_some_and(|rho| rho * rn <= 0.5 * tol);
            evals += 1;
            let trial = self.evaluate(js, pass, true, augmented, q, w)?;
            let qn = &mut self.quasi;
            let rtn = match trial {
                Evaluation::Failed => f64::INFINITY,
                Evaluation::Plain => {
                    qn.broyden_update();
                    norm(&qn.rt)
                }
                Evaluation::Augmented => {
                    jac_evals += 1;
                    norm(&qn.rt)
                }
            };
            if !(rtn < 0.9 * rn || rtn <= tol) {
                return self.give_up(js);
            }
            qn.contraction = Some(rtn / rn);
            qn.x.copy_from_slice(&qn.xt);
            qn.r.copy_from_slice(&qn.rt);
            qn.tip_x = qn.tip_xt;
            rn = rtn;
            last_augmented = matches!(trial, Evaluation::Augmented);
        }
        js.set_unknowns(&self.quasi.x)?;
        if !last_augmented {
            evals += 1;
            let dp = JacobianMethod::DerivativePropagation;
            match js.jacobian_at_solution_into(dp, q, w, &mut self.dp) {
                Ok(()) => {}
                Err(SolveError::Model(e)) => return Err(e.into()),
                Err(_) => return self.give_up(js),
            }
        }
        self.remember(q, w);
        Ok(Some(converged(iterations, rn, evals, jac_evals)))
    }

    /// After a compute by derivative propagation at the solution that `js` holds (its last
    /// pass): the exact `B_u` seeds the next quasi-Newton step; the solution refined by one more
    /// Newton step (it met the tolerance, not zero) and `X` are the tangent's next point.
    pub(crate) fn learn<M: RobotModel + ?Sized>(
        &mut self,
        js: &JacobianSolver<'_, M>,
        q: &[f64],
        w: &Wrench,
    ) {
        let qn = &mut self.quasi;
        js.propagated_shooting_jacobian(&mut qn.b);
        qn.have_b = true;
        qn.tip_x = js.propagated_tip_position(&mut qn.tip_sens);
        qn.have_tip_sens = true;
        qn.b_age = 0;
        qn.r.copy_from_slice(js.propagated_residual());
        if !qn.newton_step() {
            qn.dx.fill(0.0);
        }
        // The newest history entry and tip again, refined by the exact step.
        if qn.last_solution.as_slice() == js.unknowns() {
            if let Some((_, entry)) = qn.history.first_mut() {
                for (((e, x), d), g) in entry
                    .iter_mut()
                    .zip(js.unknowns())
                    .zip(&qn.dx)
                    .zip(&qn.guess)
                {
                    *e = x + d - g;
                }
            }
            qn.fit
                .redo(js.unknowns().iter().zip(&qn.dx).map(|(x, d)| x + d));
            qn.refine_tip();
        }
        self.tangent.record(
            q,
            w,
            js.unknowns(),
            &qn.dx,
            js.propagated_boundary_solution(),
        );
    }

    /// The robot's guess at the point being solved, zero without one.
    fn set_guess(&mut self, guess: Option<&[f64]>) {
        match guess {
            Some(g) => self.quasi.guess.copy_from_slice(g),
            None => self.quasi.guess.fill(0.0),
        }
    }

    /// Restores the unknowns a warm compute started from; `Ok(None)`.
    fn give_up<M: RobotModel + ?Sized, E: From<ModelError>>(
        &mut self,
        js: &mut JacobianSolver<'_, M>,
    ) -> Result<Option<NewtonReport>, E> {
        self.quasi.prediction_ok = false;
        js.set_unknowns(&self.quasi.start)?;
        Ok(None)
    }

    /// The residual at `quasi.x` (or, with `trial`, at `quasi.xt`) into `quasi.r` (`quasi.rt`):
    /// by a plain pass, or with `augmented` by the derivative-propagation pass, which also sets
    /// `quasi.b` to the exact `B_u` there and leaves `J` and `C` in `dp`.
    fn evaluate<M, P>(
        &mut self,
        js: &mut JacobianSolver<'_, M>,
        pass: &mut P,
        trial: bool,
        augmented: bool,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Evaluation, P::Error>
    where
        M: RobotModel + ?Sized,
        P: PlainPass,
    {
        if !augmented {
            return Ok(match self.residual_at(pass, trial, q, w)? {
                Some(_) => Evaluation::Plain,
                None => Evaluation::Failed,
            });
        }
        let qn = &mut self.quasi;
        js.set_unknowns(if trial { &qn.xt } else { &qn.x })?;
        match js.jacobian_at_solution_into(
            JacobianMethod::DerivativePropagation,
            q,
            w,
            &mut self.dp,
        ) {
            Ok(()) => {
                let qn = &mut self.quasi;
                let out = if trial { &mut qn.rt } else { &mut qn.r };
                out.copy_from_slice(js.propagated_residual());
                if !out.iter().all(|v| v.is_finite()) {
                    return Ok(Evaluation::Failed);
                }
                js.propagated_shooting_jacobian(&mut qn.b);
                qn.have_b = true;
                let tip = js.propagated_tip_position(&mut qn.tip_sens);
                qn.have_tip_sens = true;
                qn.b_age = 0;
                if trial {
                    qn.tip_xt = tip;
                } else {
                    qn.tip_x = tip;
                }
                Ok(Evaluation::Augmented)
            }
            Err(SolveError::Model(e)) => Err(e.into()),
            Err(_) => Ok(Evaluation::Failed),
        }
    }

    /// One plain pass: the residual at `x` (or `xt`) into `r` (`rt`), the tip pose returned;
    /// None if it fails.
    fn residual_at<P: PlainPass>(
        &mut self,
        pass: &mut P,
        x_is_trial: bool,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<IsometryMatrix3<f64>>, P::Error> {
        let qn = &mut self.quasi;
        let (x, r, tip) = if x_is_trial {
            (&qn.xt, &mut qn.rt, &mut qn.tip_xt)
        } else {
            (&qn.x, &mut qn.r, &mut qn.tip_x)
        };
        let pose = pass.residual(x, q, w, r)?;
        if let Some(g) = &pose {
            *tip = g.translation.vector;
        }
        Ok(pose)
    }

    /// The exact refresh: `B_u` by forward differences at `quasi.x` (residual `quasi.r`);
    /// false on failure.
    fn refresh_jacobian<P: PlainPass>(
        &mut self,
        pass: &mut P,
        q: &[f64],
        w: &Wrench,
    ) -> Result<bool, P::Error> {
        let m = self.quasi.m;
        for c in 0..m {
            self.quasi.xt.copy_from_slice(&self.quasi.x);
            let h = 1e-7 * self.quasi.scales[c];
            self.quasi.xt[c] += h;
            if self.residual_at(pass, true, q, w)?.is_none() {
                return Ok(false);
            }
            let qn = &mut self.quasi;
            for i in 0..m {
                qn.b[i * m + c] = (qn.rt[i] - qn.r[i]) / h;
            }
            let dp = (qn.tip_xt - qn.tip_x) / h;
            for i in 0..3 {
                qn.tip_sens[i * m + c] = dp[i];
            }
        }
        self.quasi.have_b = true;
        self.quasi.have_tip_sens = true;
        self.quasi.b_age = 0;
        Ok(true)
    }

    /// The predictor of a warm solve along a trajectory, from the last converged solutions
    /// (each refined by one more quasi-Newton step), newest `(ζ₁, x₁)` first, `ζ = (q, w)`
    /// scaled as in [`Tangent`], while `quasi.x` is still the newest solution. The
    /// solutions are placed along the last move `Δ = ζ₁ − ζ₀` at `t = ⟨ζ_k − ζ₁, Δ⟩ / ‖Δ‖²`
    /// (0, −1, …; the older ones kept while successive spacings stay within a factor of 5 of
    /// each other) and the target at `τ` likewise (clamped to [0, 2]); the prediction is their
    /// Lagrange polynomial at `τ` — with the four of [`HISTORY`], fourth-order accurate on a
    /// smooth trajectory. What is fitted is the defect of the robot's guess (the solutions
    /// themselves without one), added to the guess at the target: where the guess is exact
    /// (a TDCR without loads) so is the prediction, and where it captures the statics the
    /// defect varies far less than the solution. At the newest solution's own `(q, w)` the
    /// prediction is that solution. Returns whether it predicted (into `quasi.x`).
    fn predict(&mut self, q: &[f64], w: &Wrench) -> bool {
        let mut z = std::mem::take(&mut self.quasi.z);
        self.tangent.scaled(q, w, &mut z);
        let qn = &mut self.quasi;
        let mut predicted = false;
        qn.fit.pending = None;
        qn.fit.fresh = false;
        if qn.history.first().is_some_and(|(z1, _)| *z1 == z) && qn.last_solution == qn.x {
            // The point of the last solution again: that solution is the prediction.
            predicted = true;
        } else if qn.history.len() >= 2 && qn.last_solution == qn.x {
            let (z1, z0) = (&qn.history[0].0, &qn.history[1].0);
            let along = |a: &[f64], b: &[f64]| {
                (0..z.len())
                    .map(|i| (a[i] - b[i]) * (z1[i] - z0[i]))
                    .sum::<f64>()
            };
            let den = along(z1, z0);
            if den > 0.0 {
                let tau = (along(&z, z1) / den).clamp(0.0, 2.0);
                let mut t = [0.0, -1.0, 0.0, 0.0];
                let mut used = 2;
                while used < qn.history.len() {
                    let gap = along(&qn.history[used - 1].0, &qn.history[used].0) / den;
                    let last_gap = t[used - 2] - t[used - 1];
                    if !(gap >= 0.2 * last_gap && gap <= 5.0 * last_gap) {
                        break;
                    }
                    t[used] = t[used - 1] - gap;
                    used += 1;
                }
                qn.x.copy_from_slice(&qn.guess);
                for k in 0..used {
                    let mut weight = 1.0;
                    for j in (0..used).filter(|&j| j != k) {
                        weight *= (tau - t[j]) / (t[k] - t[j]);
                    }
                    for (x, v) in qn.x.iter_mut().zip(&qn.history[k].1) {
                        *x += weight * v;
                    }
                }
                // The fit's own error, carried forward from the last solutions.
                let step = z
                    .iter()
                    .zip(z1)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
                qn.fit.prediction.copy_from_slice(&qn.x);
                qn.fit.pending = Some((step, used));
                qn.fit.correct(step, used, &mut qn.x);
                predicted = true;
            }
        }
        self.quasi.z = z;
        predicted
    }

    /// Records the converged solution `quasi.x` (residual `quasi.r`) at `(q, w)` for the
    /// predictor, refined by one more step with the current `B_u` (no allocation once
    /// [`HISTORY`] are held).
    fn remember(&mut self, q: &[f64], w: &Wrench) {
        let mut entry = if self.quasi.history.len() == HISTORY {
            self.quasi.history.pop().unwrap_or_default()
        } else {
            Default::default()
        };
        self.tangent.scaled(q, w, &mut entry.0);
        let qn = &mut self.quasi;
        if !qn.newton_step() {
            qn.dx.fill(0.0);
        }
        entry.1.clear();
        entry.1.extend(
            qn.x.iter()
                .zip(&qn.dx)
                .zip(&qn.guess)
                .map(|((x, d), g)| x + d - g),
        );
        qn.fit.record(qn.x.iter().zip(&qn.dx).map(|(x, d)| x + d));
        qn.last_solution.clear();
        qn.last_solution.extend_from_slice(&qn.x);
        qn.history.insert(0, entry);
        qn.refine_tip();
        qn.b_age += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jacobian::{Integrator, JacobianOptions};
    use crate::tdcr::solver::shape::ShapePass;
    use crate::tdcr::{RodKind, TdcrError, TdcrModel, TendonRobot};
    use nalgebra::Vector3;

    /// A plain pass that counts its calls.
    struct Counting<'m> {
        inner: ShapePass<'m>,
        calls: usize,
    }

    impl PlainPass for Counting<'_> {
        type Error = TdcrError;
        fn residual(
            &mut self,
            x: &[f64],
            q: &[f64],
            w: &Wrench,
            r: &mut [f64],
        ) -> Result<Option<IsometryMatrix3<f64>>, TdcrError> {
            self.calls += 1;
            self.inner.residual(x, q, w, r)
        }
    }

    /// A quasi-Newton step with a `B_u` that points the wrong way does not reduce the
    /// residual: the path refreshes `B_u` exactly (m forward-difference passes, counted as a
    /// Jacobian evaluation) and converges to the tolerance; without that refresh it would stall
    /// and give up.
    #[test]
    fn a_stalled_quasi_newton_step_refreshes_b_exactly_and_converges() {
        let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
        let integrator = Integrator::Rk45 { step: 0.02 };
        let options = JacobianOptions {
            integrator,
            ..JacobianOptions::default()
        };
        let mut js = JacobianSolver::new(&model, options).unwrap();
        let mut pass = Counting {
            inner: ShapePass::new(&model, integrator).unwrap(),
            calls: 0,
        };
        let tau = [3.0, 1.0, 0.5, 2.0, 0.0, 1.5];
        let w = Wrench::new(Vector3::new(0.03, -0.02, 0.0), Vector3::zeros());
        let mut warm = Warm::new(&model);
        let m = model.unknown_dim();
        // A start near the solution: the statics guess at the straight robot's tip.
        let guess = model
            .base_guess(&tau, &w, &Vector3::new(0.0, 0.0, 0.4))
            .unwrap();
        // B = −(the exact B_u at the start): every step goes uphill.
        warm.quasi.x.copy_from_slice(&guess);
        assert!(
            pass.residual(&guess, &tau, &w, &mut warm.quasi.r)
                .unwrap()
                .is_some()
        );
        let r0 = norm(&warm.quasi.r);
        assert!(warm.refresh_jacobian(&mut pass, &tau, &w).unwrap());
        for b in &mut warm.quasi.b {
            *b = -*b;
        }
        pass.calls = 0;
        let tol = 1e-10;
        let (report, _) = warm
            .quasi_newton(&mut js, &mut pass, tol, &tau, &w, Some(&guess))
            .unwrap()
            .expect("converges after the exact refresh");
        assert!(r0 > 1e3 * tol, "the start must need steps: {r0:e}");
        assert!(report.residual_norm <= tol);
        assert!(
            report.jacobian_evaluations >= 1,
            "no exact refresh: {report:?}"
        );
        // The prediction, the uphill trial, the m refresh passes, then the steps.
        assert!(report.residual_evaluations >= 3 + m, "{report:?}");
        assert_eq!(report.residual_evaluations, pass.calls);
        // The solution is the one Newton converges to: its residual by a fresh pass.
        let mut r = vec![0.0; m];
        pass.residual(js.unknowns(), &tau, &w, &mut r).unwrap();
        assert!(norm(&r) <= tol);
    }

    /// After a warm compute and [`Warm::learn`] (exact `B_u` and `T`), the refined tip is the
    /// tip of a pass at the refined unknowns to second order in the step: for a solution off by
    /// 1e-6 of its unknowns, `p + T dx` lands within a thousandth of the tip's move.
    #[test]
    fn the_refined_tip_is_the_tip_at_the_refined_unknowns() {
        let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
        let integrator = Integrator::Rk45 { step: 0.04 };
        let options = JacobianOptions {
            integrator,
            ..JacobianOptions::default()
        };
        let mut js = JacobianSolver::new(&model, options).unwrap();
        let mut pass = ShapePass::new(&model, integrator).unwrap();
        let tau = [3.0, 1.0, 0.5, 2.0, 0.0, 1.5];
        let w = Wrench::new(Vector3::new(0.15, -0.1, 0.05), Vector3::zeros());
        js.solve(&tau, &w).unwrap();
        let off: Vec<f64> = js.unknowns().iter().map(|x| x * (1.0 + 1e-6)).collect();
        js.set_unknowns(&off).unwrap();
        let mut warm = Warm::new(&model);
        // A loose tolerance: the compute accepts the perturbed unknowns as they are.
        warm.compute(&mut js, &mut pass, 1.0, &tau, &w, None)
            .unwrap()
            .expect("accepted");
        warm.learn(&js, &tau, &w);
        let refined_tip = warm.refined_tip().expect("a history");
        let m = model.unknown_dim();
        let refined: Vec<f64> = off.iter().zip(&warm.quasi.dx).map(|(x, d)| x + d).collect();
        let mut r = vec![0.0; m];
        let at_off = pass.residual(&off, &tau, &w, &mut r).unwrap().unwrap();
        let r_off = norm(&r);
        let at_refined = pass.residual(&refined, &tau, &w, &mut r).unwrap().unwrap();
        assert!(
            norm(&r) < 1e-3 * r_off,
            "refined: {:e} from {r_off:e}",
            norm(&r)
        );
        let moved = (at_refined.translation.vector - at_off.translation.vector).norm();
        let miss = (refined_tip - at_refined.translation.vector).norm();
        assert!(
            moved > 1e-9,
            "the perturbation must move the tip: {moved:e}"
        );
        assert!(
            miss <= 1e-3 * moved,
            "refined tip off by {miss:e} (tip moved {moved:e})"
        );
    }

    /// A residual that no step can reduce (a pass blind to the unknowns): after the exact
    /// refresh the step is singular, so the path gives up (`None`, the caller's full solve
    /// runs) and leaves the solver's unknowns as they were.
    #[test]
    fn a_path_that_stalls_after_the_refresh_gives_up() {
        struct Blind;
        impl PlainPass for Blind {
            type Error = ModelError;
            fn residual(
                &mut self,
                _x: &[f64],
                _q: &[f64],
                _w: &Wrench,
                r: &mut [f64],
            ) -> Result<Option<IsometryMatrix3<f64>>, ModelError> {
                r.fill(1.0);
                Ok(Some(IsometryMatrix3::identity()))
            }
        }
        let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
        let mut js = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
        let start = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        js.set_unknowns(&start).unwrap();
        let mut warm = Warm::new(&model);
        let tau = [1.0; 6];
        let r = warm
            .quasi_newton(&mut js, &mut Blind, 1e-10, &tau, &Wrench::zero(), None)
            .unwrap();
        assert!(r.is_none());
        assert_eq!(js.unknowns(), start.as_slice());
    }
}
