//! The CTR solver: warm-started shooting solves, shapes along s, Jacobians and compliance by
//! any of the three methods, and the stability test.

mod path;

use super::{CtrError, CtrModel};
use crate::jacobian::integrate::{IntegratorWorkspace, LieSystem};
use crate::jacobian::{
    FiniteDifference, Integrator, JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver,
    Point, PointSensitivity, RobotModel, ShootingJacobian, Stability,
};
use crate::solver::NewtonOptions;
use crate::solver::newton::NewtonReport;
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// Options of [`CtrSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct CtrOptions {
    /// The integrator (default: Dormand–Prince 5 at a fixed 1 mm step).
    pub integrator: Integrator,
    /// Newton options of the shooting solve (default: residual tolerance 1e-12 in 1/m).
    pub newton: NewtonOptions,
    /// Source of `B_u` in the Newton step (default: derivative propagation).
    pub shooting_jacobian: ShootingJacobian,
    /// Finite-difference settings of the IVP/BVP finite-difference methods (default central).
    pub finite_difference: FiniteDifference,
    /// Arc lengths (besides the tip) at which [`CtrSolver::compute`] also returns `J^s`, `C^s`
    /// and `∂p/∂q`; they must lie in `[0, β₁ + L₁]` for every configuration solved.
    pub arc_lengths: Vec<f64>,
    /// Whether every solve also runs the elastic-stability test ([`crate::jacobian::stability`],
    /// default true): in the derivative-propagation pass of a compute by that method (no extra
    /// pass), else one extra pass with the unknowns' sensitivities.
    pub stability_check: bool,
    /// Whether warm solves first try the quasi-Newton forward path (default true): from a
    /// prediction by the last solutions along the trajectory, plain IVP passes only, with the
    /// last solve's `B_u` updated by Broyden's rank-one formula
    /// (refreshed by forward differences when a step fails to reduce the residual), falling
    /// back to the full Newton solve (with `B_u` by [`CtrOptions::shooting_jacobian`] and load
    /// continuation) if it does not converge within 12 steps. [`CtrSolver::compute`] with
    /// derivative propagation then also predicts from the branch's tangent and lets the
    /// derivative-propagation pass evaluate a prediction expected within the tolerance.
    pub fast_forward: bool,
}

impl Default for CtrOptions {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk45 { step: 1e-3 },
            newton: NewtonOptions {
                residual_tolerance: 1e-12,
                ..NewtonOptions::default()
            },
            shooting_jacobian: ShootingJacobian::Propagation,
            finite_difference: FiniteDifference::central(),
            arc_lengths: Vec::new(),
            stability_check: true,
            fast_forward: true,
        }
    }
}

impl CtrOptions {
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

    fn jacobian_options(&self) -> JacobianOptions {
        JacobianOptions {
            integrator: self.integrator,
            newton: self.newton,
            shooting_jacobian: self.shooting_jacobian,
            finite_difference: self.finite_difference,
            arc_lengths: self.arc_lengths.clone(),
        }
    }
}

/// A solved configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrSolution {
    /// The solved unknowns `y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0)`.
    pub unknowns: Vec<f64>,
    /// Tube 1's tip arc length `ℓ = β₁ + L₁`.
    pub tip_arc_length: f64,
    /// The tip frame `g(ℓ)`, world frame.
    pub world_from_tip: IsometryMatrix3<f64>,
    /// How the Newton solve ended and what it cost.
    pub report: NewtonReport,
    /// The elastic-stability test ([`crate::jacobian::stability`]: the conjugate-point
    /// criterion); `None` when it was not run ([`CtrOptions::stability_check`] off).
    pub stability: Option<Stability>,
    /// Where a cold solve's quasi-static path ([`CtrSolver::solve_from_straight`]) crossed a
    /// fold and jumped to another branch: the path parameter `t ∈ (0, 2]` of the first jump
    /// (rotations for `t ≤ 1`, then the wrench); `None` on a continuous path or a warm solve.
    pub snapped: Option<f64>,
}

impl CtrSolution {
    /// The stability flag: `Some(true)` when the test ran and found no conjugate point.
    pub fn stable(&self) -> Option<bool> {
        self.stability.map(|s| s.stable)
    }
}

impl CtrSolution {
    /// An empty solution for [`CtrSolver::solve_into`] to fill; until then it reads as not
    /// converged (no iterations, residual NaN).
    pub fn empty() -> Self {
        Self {
            unknowns: Vec::new(),
            tip_arc_length: 0.0,
            world_from_tip: IsometryMatrix3::identity(),
            report: NewtonReport {
                termination: crate::solver::Termination::MaxIterations,
                iterations: 0,
                residual_norm: f64::NAN,
                residual_evaluations: 0,
                jacobian_evaluations: 0,
            },
            stability: None,
            snapped: None,
        }
    }
}

/// A solved configuration with its Jacobians and compliance.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrJacobians {
    /// The solution (its `stable` is always evaluated where the test applies).
    pub solution: CtrSolution,
    /// `J^s` (6 × 2n, columns α₁…α_n then β₁…β_n), `C^s` (6 × 6), `∂p/∂q`, `∂p/∂w` at the tip
    /// and at [`CtrOptions::arc_lengths`], with the cost.
    pub sensitivities: JacobianResult,
}

impl CtrJacobians {
    /// An empty result for [`CtrSolver::compute_into`] to fill (see [`CtrSolution::empty`]).
    pub fn empty() -> Self {
        Self {
            solution: CtrSolution::empty(),
            sensitivities: JacobianResult::empty(),
        }
    }
}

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
/// moment is not zero (the test does not apply), `Some(false)` when the smallest eigenvalue is
/// below `−1e-9 × ‖A‖`, else `Some(true)` (no instability detected).
/// It cannot see torsional snapping.
pub fn compliance_test(tip: &PointSensitivity, wrench: &Wrench) -> Option<bool> {
    if wrench.moment != Vector3::zeros() {
        return None;
    }
    let a: Matrix3<f64> = tip.position_compliance.fixed_columns::<3>(0).into_owned();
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
    /// The cold path's solver ([`path`]).
    path_js: JacobianSolver<'m, CtrModel>,
    pass: ShapePass,
    scratch: Vec<CtrSample>,
    quasi: Quasi,
    tangent: Tangent,
    /// The last derivative-propagation result of a warm path (swapped into the caller's).
    dp: JacobianResult,
    /// No warm state: the next solve follows the cold path ([`path`]).
    cold: bool,
}

/// Converged solutions the warm path's predictor keeps.
const HISTORY: usize = 4;

/// Buffers of the quasi-Newton forward path (all of length m or m × m, row-major).
#[derive(Clone, Debug)]
struct Quasi {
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
    /// The last [`HISTORY`] converged `(ζ, y_u)` of the warm path (the predictor), newest
    /// first, `y_u` refined by one more step.
    history: Vec<(Vec<f64>, Vec<f64>)>,
    /// The newest converged unknowns (a prediction applies only from there).
    last_solution: Vec<f64>,
    /// Scratch: the scaled `(q, w)` of a prediction.
    z: Vec<f64>,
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
    /// The two-point prediction of the point being solved and its step length `‖d‖`, if the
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
    fn new(model: &CtrModel) -> Self {
        let nq = model.actuator_dim();
        let mut scales = vec![1.0; nq];
        model.actuator_scales(&mut scales);
        scales.extend_from_slice(&model.wrench_scales());
        Self {
            solution: Vec::new(),
            points: Vec::with_capacity(2),
            pending: None,
            prediction: Vec::new(),
            defect: None,
            defect_error: Vec::new(),
            defect_before: None,
            defect_error_before: Vec::new(),
            d: vec![0.0; scales.len()],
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
    /// The derivative-propagation pass (its J and C in `CtrSolver::dp`).
    Augmented,
}

impl Quasi {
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
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `A x = b` (row-major m × m, copied into `lu`) by Gaussian elimination with partial
/// pivoting; false when singular.
fn lu_solve(a: &[f64], lu: &mut [f64], piv: &mut [usize], b: &mut [f64]) -> bool {
    let m = b.len();
    lu.copy_from_slice(a);
    for (i, p) in piv.iter_mut().enumerate() {
        *p = i;
    }
    for k in 0..m {
        let (mut best, mut arg) = (0.0, k);
        for i in k..m {
            let v = lu[i * m + k].abs();
            if v > best {
                best = v;
                arg = i;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        if arg != k {
            for j in 0..m {
                lu.swap(k * m + j, arg * m + j);
            }
            b.swap(k, arg);
            piv.swap(k, arg);
        }
        let d = lu[k * m + k];
        for i in k + 1..m {
            let f = lu[i * m + k] / d;
            if f != 0.0 {
                for j in k..m {
                    lu[i * m + j] -= f * lu[k * m + j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..m).rev() {
        let mut acc = b[k];
        for j in k + 1..m {
            acc -= lu[k * m + j] * b[j];
        }
        b[k] = acc / lu[k * m + k];
    }
    b.iter().all(|v| v.is_finite())
}

impl<'m> CtrSolver<'m> {
    /// A solver for `model` with validated `options`, starting from the straight,
    /// torsion-free guess.
    pub fn new(model: &'m CtrModel, options: CtrOptions) -> Result<Self, CtrError> {
        let mut js = JacobianSolver::new(model, options.jacobian_options())?;
        js.set_stability_test(options.stability_check);
        let path_js = JacobianSolver::new(
            model,
            JacobianOptions {
                integrator: path::PATH_INTEGRATOR,
                arc_lengths: Vec::new(),
                ..options.jacobian_options()
            },
        )?;
        Ok(Self {
            model,
            pass: ShapePass::new(model),
            options,
            js,
            path_js,
            scratch: Vec::new(),
            tangent: Tangent::new(model),
            dp: JacobianResult::empty(),
            cold: true,
            quasi: {
                let m = model.unknown_dim();
                let mut scales = vec![1.0; m];
                model.unknown_scales(&mut scales);
                Quasi {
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
                    last_solution: Vec::with_capacity(m),
                    z: Vec::new(),
                }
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
        self.quasi.history.clear();
        self.tangent.clear();
        self.js.set_unknowns(unknowns)?;
        self.cold = false;
        Ok(())
    }

    /// Forgets the warm state: the next solve is cold and follows the quasi-static path from
    /// the aligned, unloaded robot ([`Self::solve`]).
    pub fn reset(&mut self) {
        self.cold = true;
        self.quasi.history.clear();
        self.tangent.clear();
        self.quasi.have_b = false;
        let zeros = vec![0.0; self.model.unknown_dim()];
        // Length is right by construction.
        let _ = self.js.set_unknowns(&zeros);
    }

    /// Solves the BVP for `q` and `w`, leaving the solution as the next guess; runs the
    /// stability test when [`CtrOptions::stability_check`] is set.
    ///
    /// A warm solve (after a solve, or [`Self::set_unknowns`]) starts from the current unknowns
    /// (with wrench continuation on failure). A cold solve (a new solver, after
    /// [`Self::reset`]) returns the equilibrium a real robot reaches: it follows the
    /// quasi-static path from the aligned, unloaded robot — the relative rotations the short way
    /// to their targets, then the wrench — across any snap-through to the branch the robot
    /// jumps to ([`CtrSolution::snapped`]; the rule in full: the `path` module).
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
        let snapped = self.leave_cold(q, w)?;
        let (report, tip) = self.forward(q, w, false)?;
        self.cold = false;
        out.stability = if self.options.stability_check {
            Some(self.js.stability_at_solution(q, w)?)
        } else {
            None
        };
        out.snapped = snapped;
        out.world_from_tip = match tip {
            Some(t) => t,
            None => self.tip_pose(q, w)?,
        };
        out.unknowns.clear();
        out.unknowns.extend_from_slice(self.js.unknowns());
        out.tip_arc_length = self.model.robot().tip_arc_length(q);
        out.report = report;
        Ok(())
    }

    /// A cold solve: [`Self::reset`], then [`Self::solve`] (the quasi-static path).
    pub fn solve_from_straight(&mut self, q: &[f64], w: &Wrench) -> Result<CtrSolution, CtrError> {
        self.model.robot().validate_configuration(q)?;
        self.reset();
        self.solve(q, w)
    }

    /// If cold, runs the cold path to `(q, w)` and returns where it snapped; if the path fails,
    /// leaves the straight guess for the direct solve.
    fn leave_cold(&mut self, q: &[f64], w: &Wrench) -> Result<Option<f64>, CtrError> {
        if !self.cold {
            return Ok(None);
        }
        match self.cold_path(q, w) {
            Ok(snapped) => Ok(snapped),
            Err(CtrError::Solve(_)) => {
                self.js.set_unknowns(&vec![0.0; self.model.unknown_dim()])?;
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// Solves, then computes `J^s`, `C^s` and the point Jacobians by `method` at the tip and at
    /// [`CtrOptions::arc_lengths`], with the stability test.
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
        let snapped = self.leave_cold(q, w)?;
        let learn = method == JacobianMethod::DerivativePropagation && self.options.fast_forward;
        let warm = if learn {
            self.compute_warm(q, w)?
        } else {
            None
        };
        let report = match warm {
            Some(report) => {
                std::mem::swap(&mut out.sensitivities, &mut self.dp);
                report
            }
            None => {
                let (report, _) = self.forward(q, w, false)?;
                self.js
                    .jacobian_at_solution_into(method, q, w, &mut out.sensitivities)?;
                report
            }
        };
        if learn {
            // The exact B_u seeds the next quasi-Newton step; the solution refined by one more
            // Newton step (it met the tolerance, not zero) and X the next prediction.
            let qn = &mut self.quasi;
            self.js.propagated_shooting_jacobian(&mut qn.b);
            qn.have_b = true;
            qn.r.copy_from_slice(self.js.propagated_residual());
            if !qn.newton_step() {
                qn.dx.fill(0.0);
            }
            self.tangent.record(
                q,
                w,
                self.js.unknowns(),
                &qn.dx,
                self.js.propagated_boundary_solution(),
            );
        }
        let stability = match out.sensitivities.stability {
            Some(st) if self.options.stability_check => Some(st),
            _ if self.options.stability_check => Some(self.js.stability_at_solution(q, w)?),
            _ => None,
        };
        self.cold = false;
        let s = &mut out.solution;
        s.stability = stability;
        s.snapped = snapped;
        s.unknowns.clear();
        s.unknowns.extend_from_slice(self.js.unknowns());
        s.tip_arc_length = self.model.robot().tip_arc_length(q);
        s.world_from_tip = out.sensitivities.tip.world_from_body;
        s.report = report;
        Ok(())
    }

    /// The warm path of [`Self::compute`] with derivative propagation: predicts the unknowns
    /// from the branch ([`Tangent`], else the secant), then quasi-Newton with plain passes, except
    /// that an evaluation expected to land within the tolerance — the prediction, when the last
    /// one landed within half of it; a step, when the contraction of the last step says so — is
    /// the derivative-propagation pass itself, which then also yields `J` and `C` (and the exact
    /// `B_u` for the next step). `None` when it does not converge within 12 steps (the unknowns
    /// are then as they were, for the full solve).
    fn compute_warm(&mut self, q: &[f64], w: &Wrench) -> Result<Option<NewtonReport>, CtrError> {
        let tol = self.options.newton.residual_tolerance;
        self.quasi.start.copy_from_slice(self.js.unknowns());
        self.quasi.x.copy_from_slice(self.js.unknowns());
        let predicted = self.tangent.predict(q, w, &mut self.quasi.x);
        if !predicted {
            self.predict(q, w);
        }
        let direct = predicted && self.quasi.prediction_ok;
        let (mut evals, mut jac_evals, mut iterations) = (1, usize::from(direct), 0);
        let mut last_augmented = match self.evaluate(false, direct, q, w)? {
            Evaluation::Failed => return self.give_up(),
            Evaluation::Plain => false,
            Evaluation::Augmented => true,
        };
        let mut rn = norm(&self.quasi.r);
        if predicted {
            self.quasi.prediction_ok = rn <= 0.5 * tol;
        }
        while rn > tol {
            if iterations >= 12 || !self.quasi.have_b {
                return self.give_up();
            }
            iterations += 1;
            let qn = &mut self.quasi;
            if !qn.trial_step() {
                return self.give_up();
            }
            let augmented = qn.contraction.is_some_and(|rho| rho * rn <= 0.5 * tol);
            evals += 1;
            let trial = self.evaluate(true, augmented, q, w)?;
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
                return self.give_up();
            }
            qn.contraction = Some(rtn / rn);
            qn.x.copy_from_slice(&qn.xt);
            qn.r.copy_from_slice(&qn.rt);
            rn = rtn;
            last_augmented = matches!(trial, Evaluation::Augmented);
        }
        self.js.set_unknowns(&self.quasi.x)?;
        if !last_augmented {
            evals += 1;
            self.js.jacobian_at_solution_into(
                JacobianMethod::DerivativePropagation,
                q,
                w,
                &mut self.dp,
            )?;
        }
        self.remember(q, w);
        Ok(Some(NewtonReport {
            termination: crate::solver::Termination::ResidualTolerance,
            iterations,
            residual_norm: rn,
            residual_evaluations: evals,
            jacobian_evaluations: jac_evals,
        }))
    }

    /// Restores the unknowns a warm compute started from; `Ok(None)`.
    fn give_up(&mut self) -> Result<Option<NewtonReport>, CtrError> {
        self.quasi.prediction_ok = false;
        self.js.set_unknowns(&self.quasi.start)?;
        Ok(None)
    }

    /// The residual at `quasi.x` (or, with `trial`, at `quasi.xt`) into `quasi.r` (`quasi.rt`):
    /// by a plain pass, or with `augmented` by the derivative-propagation pass, which also sets
    /// `quasi.b` to the exact `B_u` there and leaves `J` and `C` in `dp`.
    fn evaluate(
        &mut self,
        trial: bool,
        augmented: bool,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Evaluation, CtrError> {
        if !augmented {
            return Ok(match self.residual_at(trial, q, w)? {
                Some(_) => Evaluation::Plain,
                None => Evaluation::Failed,
            });
        }
        let qn = &mut self.quasi;
        self.js.set_unknowns(if trial { &qn.xt } else { &qn.x })?;
        match self.js.jacobian_at_solution_into(
            JacobianMethod::DerivativePropagation,
            q,
            w,
            &mut self.dp,
        ) {
            Ok(()) => {
                let qn = &mut self.quasi;
                let out = if trial { &mut qn.rt } else { &mut qn.r };
                out.copy_from_slice(self.js.propagated_residual());
                if !out.iter().all(|v| v.is_finite()) {
                    return Ok(Evaluation::Failed);
                }
                self.js.propagated_shooting_jacobian(&mut qn.b);
                qn.have_b = true;
                Ok(Evaluation::Augmented)
            }
            Err(SolveError::Model(e)) => Err(e.into()),
            Err(_) => Ok(Evaluation::Failed),
        }
    }

    /// The forward solve: the quasi-Newton path if enabled and successful (with the tip pose
    /// of its last pass), else the full Newton solve.
    fn forward(
        &mut self,
        q: &[f64],
        w: &Wrench,
        predicted: bool,
    ) -> Result<(NewtonReport, Option<IsometryMatrix3<f64>>), CtrError> {
        if self.options.fast_forward {
            if let Some((report, tip)) = self.quasi_newton(q, w, predicted)? {
                return Ok((report, Some(tip)));
            }
            self.quasi.have_b = false;
            self.quasi.history.clear();
        }
        Ok((self.js.solve(q, w)?, None))
    }

    /// One plain pass: the residual at `x` into `r`, the tip pose returned; None if not finite.
    fn residual_at(
        &mut self,
        x_is_trial: bool,
        q: &[f64],
        w: &Wrench,
    ) -> Result<Option<IsometryMatrix3<f64>>, CtrError> {
        let qn = &mut self.quasi;
        let (x, r) = if x_is_trial {
            (&qn.xt, &mut qn.rt)
        } else {
            (&qn.x, &mut qn.r)
        };
        match self
            .pass
            .shoot(self.model, &self.options.integrator, x, q, w, r)
        {
            Ok(tip) if r.iter().all(|v| v.is_finite()) => Ok(Some(tip)),
            Ok(_) | Err(CtrError::Solve(_)) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// `B_u` by forward differences at `quasi.x` (residual `quasi.r`); false on failure.
    fn refresh_jacobian(&mut self, q: &[f64], w: &Wrench) -> Result<bool, CtrError> {
        let m = self.quasi.m;
        for c in 0..m {
            self.quasi.xt.copy_from_slice(&self.quasi.x);
            let h = 1e-7 * self.quasi.scales[c];
            self.quasi.xt[c] += h;
            if self.residual_at(true, q, w)?.is_none() {
                return Ok(false);
            }
            for i in 0..m {
                self.quasi.b[i * m + c] = (self.quasi.rt[i] - self.quasi.r[i]) / h;
            }
        }
        self.quasi.have_b = true;
        Ok(true)
    }

    /// The predictor of a warm solve along a trajectory, from the last converged solutions
    /// (each refined by one more quasi-Newton step), newest `(ζ₁, x₁)` first, `ζ = (q, w)`
    /// scaled as in [`Tangent`], while the current unknowns are still the newest solution. The
    /// solutions are placed along the last move `Δ = ζ₁ − ζ₀` at `t = ⟨ζ_k − ζ₁, Δ⟩ / ‖Δ‖²`
    /// (0, −1, …; the older ones kept while successive spacings stay within a factor of 5 of
    /// each other) and the target at `τ` likewise (clamped to [0, 2]); the prediction is their
    /// Lagrange polynomial at `τ` — with the four of [`HISTORY`], fourth-order accurate on a
    /// smooth trajectory.
    fn predict(&mut self, q: &[f64], w: &Wrench) {
        let mut z = std::mem::take(&mut self.quasi.z);
        self.tangent.scaled(q, w, &mut z);
        let qn = &mut self.quasi;
        if qn.history.len() >= 2 && qn.last_solution == qn.x {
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
                qn.x.fill(0.0);
                for k in 0..used {
                    let mut weight = 1.0;
                    for j in (0..used).filter(|&j| j != k) {
                        weight *= (tau - t[j]) / (t[k] - t[j]);
                    }
                    for (x, v) in qn.x.iter_mut().zip(&qn.history[k].1) {
                        *x += weight * v;
                    }
                }
            }
        }
        self.quasi.z = z;
    }

    /// Records the converged warm-path solution `quasi.x` (residual `quasi.r`) at `(q, w)` for
    /// the predictor, refined by one more step with the current `B_u` (no allocation once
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
        entry.1.extend(qn.x.iter().zip(&qn.dx).map(|(x, d)| x + d));
        qn.last_solution.clear();
        qn.last_solution.extend_from_slice(&qn.x);
        qn.history.insert(0, entry);
    }

    /// Broyden quasi-Newton from the current unknowns with plain passes only; `None` when it
    /// does not converge (the caller falls back to the full Newton solve).
    fn quasi_newton(
        &mut self,
        q: &[f64],
        w: &Wrench,
        predicted: bool,
    ) -> Result<Option<(NewtonReport, IsometryMatrix3<f64>)>, CtrError> {
        let m = self.quasi.m;
        let tol = self.options.newton.residual_tolerance;
        if !predicted {
            self.quasi.x.copy_from_slice(self.js.unknowns());
            self.predict(q, w);
        }
        let Some(mut tip) = self.residual_at(false, q, w)? else {
            return Ok(None);
        };
        let mut evals = 1;
        let mut jac_evals = 0;
        let mut rn = norm(&self.quasi.r);
        let mut iterations = 0;
        let mut refreshed = false;
        while rn > tol {
            if iterations >= 12 {
                return Ok(None);
            }
            if !self.quasi.have_b {
                if !self.refresh_jacobian(q, w)? {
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
            let trial = self.residual_at(true, q, w)?;
            evals += 1;
            let qn = &mut self.quasi;
            let rtn = norm(&qn.rt);
            match trial {
                Some(t) if rtn < 0.9 * rn || rtn <= tol => {
                    qn.broyden_update();
                    qn.x.copy_from_slice(&qn.xt);
                    qn.r.copy_from_slice(&qn.rt);
                    rn = rtn;
                    tip = t;
                    refreshed = false;
                }
                _ => {
                    if refreshed {
                        return Ok(None);
                    }
                    qn.have_b = false;
                }
            }
        }
        self.js.set_unknowns(&self.quasi.x)?;
        self.remember(q, w);
        Ok(Some((
            NewtonReport {
                termination: crate::solver::Termination::ResidualTolerance,
                iterations,
                residual_norm: rn,
                residual_evaluations: evals,
                jacobian_evaluations: jac_evals,
            },
            tip,
        )))
    }

    /// The tip pose for the current unknowns (one plain IVP pass).
    pub fn tip_pose(&mut self, q: &[f64], w: &Wrench) -> Result<IsometryMatrix3<f64>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = std::mem::take(&mut self.scratch);
        let u = self.js.unknowns().to_vec();
        let r = self.pass.run(
            self.model,
            &self.options.integrator,
            &u,
            q,
            w,
            &[],
            &mut out,
        );
        self.scratch = out;
        r
    }

    /// The robot at the arc lengths `arc_lengths` (each in `[0, β₁ + L₁]`, any order) for the
    /// current unknowns (call after [`Self::solve`]): frames, curvature, every tube's angle and
    /// torsion.
    pub fn shape(
        &mut self,
        q: &[f64],
        w: &Wrench,
        arc_lengths: &[f64],
    ) -> Result<Vec<CtrSample>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = Vec::with_capacity(arc_lengths.len());
        let u = self.js.unknowns().to_vec();
        self.pass.run(
            self.model,
            &self.options.integrator,
            &u,
            q,
            w,
            arc_lengths,
            &mut out,
        )?;
        Ok(out)
    }
}

/// The plain IVP pass of the shape output: `x = (p, y, ψ₁)`, `ψ₁′ = u₁z`.
#[derive(Clone, Debug)]
struct ShapePass {
    ws: IntegratorWorkspace,
    x: Vec<f64>,
    breaks: Vec<f64>,
    order: Vec<usize>,
    y_minus: Vec<f64>,
}

struct ShapeRhs<'a> {
    model: &'a CtrModel,
    segment: usize,
    q: &'a [f64],
    w: &'a Wrench,
    n: usize,
}

impl LieSystem for ShapeRhs<'_> {
    fn rhs(
        &mut self,
        s: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    ) {
        let n = self.n;
        let pose = pose_of(rotation, &x[..3]);
        let y = &x[3..3 + n];
        let b = self.model.bending_index();
        *omega = Vector3::new(y[b], y[b + 1], y[b + 2]);
        let dp = rotation.column(2);
        dx[..3].copy_from_slice(dp.as_slice());
        let at = Point {
            segment: self.segment,
            s,
            state: y,
            world_from_body: &pose,
            actuators: self.q,
            wrench: self.w,
        };
        self.model.derivative(&at, &mut dx[3..3 + n]);
        dx[3 + n] = y[b + 2];
    }
}

fn pose_of(r: &Matrix3<f64>, p: &[f64]) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        Rotation3::from_matrix_unchecked(*r),
    )
}

impl ShapePass {
    fn new(model: &CtrModel) -> Self {
        let n = model.state_dim();
        Self {
            ws: IntegratorWorkspace::new(4 + n),
            x: vec![0.0; 4 + n],
            breaks: Vec::new(),
            order: Vec::new(),
            y_minus: vec![0.0; n],
        }
    }

    fn sample(
        &self,
        model: &CtrModel,
        s: f64,
        r: &Matrix3<f64>,
        q: &[f64],
        seg: usize,
    ) -> CtrSample {
        let t = model.tubes();
        let n = model.state_dim();
        let y = &self.x[3..3 + n];
        let b = model.bending_index();
        let psi1 = self.x[3 + n];
        let robot = model.robot();
        CtrSample {
            s,
            world_from_body: pose_of(r, &self.x[..3]),
            curvature: Vector3::new(y[b], y[b + 1], y[b + 2]),
            angles: (0..t)
                .map(|j| if j == 0 { psi1 } else { psi1 + y[j - 1] })
                .collect(),
            torsions: (0..t).map(|j| y[model.torsion_index(j)]).collect(),
            present: (0..t)
                .map(|j| {
                    let end = q[t + j] + robot.tubes()[j].length();
                    end > self.breaks[seg] + 1e-12
                })
                .collect(),
        }
    }

    /// A plain pass without samples: the distal residual into `residual`, the tip pose back.
    fn shoot(
        &mut self,
        model: &CtrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        residual: &mut [f64],
    ) -> Result<IsometryMatrix3<f64>, CtrError> {
        let mut none = Vec::new();
        let tip = self.run(model, integrator, unknowns, q, w, &[], &mut none)?;
        let n = model.state_dim();
        let at = Point {
            segment: self.breaks.len() - 2,
            s: *self.breaks.last().unwrap_or(&0.0),
            state: &self.x[3..3 + n],
            world_from_body: &tip,
            actuators: q,
            wrench: w,
        };
        model.residual(&at, residual);
        Ok(tip)
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        model: &CtrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        out: &mut Vec<CtrSample>,
    ) -> Result<IsometryMatrix3<f64>, CtrError> {
        let n = model.state_dim();
        model.breakpoints(q, &mut self.breaks)?;
        let ell = *self.breaks.last().unwrap_or(&0.0);
        let slack = 1e-12 * ell.max(1.0);
        for &s in samples {
            if !(s.is_finite() && s >= -slack && s <= ell + slack) {
                return Err(ModelError::ArcLengthOutOfRange { s, length: ell }.into());
            }
        }
        self.order.clear();
        self.order.extend(0..samples.len());
        self.order
            .sort_by(|&a, &b| samples[a].total_cmp(&samples[b]));
        out.clear();
        // The pass depends on its inputs only (as the propagator's).
        self.ws.reset_adaptive_step();
        let mut recorded: Vec<Option<CtrSample>> = vec![None; samples.len()];
        let g0 = model.base_pose(unknowns, q, w);
        let mut rotation = *g0.rotation.matrix();
        self.x.fill(0.0);
        model.base_state(unknowns, q, w, &mut self.x[3..3 + n]);
        let t = model.tubes();
        self.x[3 + n] = q[0] - q[t] * unknowns[2];
        let segments = self.breaks.len() - 1;
        let mut next = 0;
        for seg in 0..segments {
            let (s0, s1) = (self.breaks[seg], self.breaks[seg + 1]);
            if seg > 0 {
                let pose = pose_of(&rotation, &self.x[..3]);
                self.y_minus.copy_from_slice(&self.x[3..3 + n]);
                let at = Point {
                    segment: seg - 1,
                    s: s0,
                    state: &self.y_minus,
                    world_from_body: &pose,
                    actuators: q,
                    wrench: w,
                };
                model.transition(seg, &at, &mut self.x[3..3 + n]);
            }
            let mut s = s0;
            loop {
                while next < samples.len() && samples[self.order[next]] <= s + slack {
                    let idx = self.order[next];
                    recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, seg));
                    next += 1;
                }
                let target = if next < samples.len() && samples[self.order[next]] < s1 - slack {
                    samples[self.order[next]]
                } else {
                    s1
                };
                if target <= s {
                    break;
                }
                let mut rhs = ShapeRhs {
                    model,
                    segment: seg,
                    q,
                    w,
                    n,
                };
                self.ws
                    .advance(integrator, &mut rhs, s, target, &mut rotation, &mut self.x)
                    .map_err(|_| {
                        CtrError::Solve(SolveError::DidNotConverge {
                            reason: crate::solver::Termination::NonFinite,
                            iterations: 0,
                            residual_norm: f64::NAN,
                            last_iterate: unknowns.to_vec(),
                            continuation_tried: false,
                        })
                    })?;
                s = target;
                if s >= s1 {
                    break;
                }
            }
        }
        while next < samples.len() {
            let idx = self.order[next];
            recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, segments - 1));
            next += 1;
        }
        out.extend(recorded.into_iter().flatten());
        Ok(pose_of(&rotation, &self.x[..3]))
    }
}
