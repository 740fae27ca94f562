//! The collocation kernel shared by every Chebyshev + Magnus solver: the rod
//! ([`super::CollocationSolver`], one interval) and the Kirchhoff TDCR
//! ([`crate::tdcr::collocation::TdcrCollocationSolver`], one interval per pair of breakpoints).
//!
//! # What it holds
//! * [`Piecewise`]: the intervals `[b_k, b_{k+1}]` of `[0, L]`, each with its Chebyshev grid
//!   (n + 1 nodes, the zeros of `T_{n+1}` mapped to the interval) and the tables of its n + 2
//!   Magnus steps `b_k → c_{k0} → … → c_{kn} → b_{k+1}`: the interpolation weights that turn
//!   the nodal curvatures into the `Y_i` of eq. 21 and into the Gauss-point curvatures, and the
//!   interpolant at the interval's ends. The unknowns are the nodal curvatures, interval-major
//!   then node-major: `x[3 (k (n+1) + j) + a] = u_a(c_{kj})`.
//! * [`Piecewise::sweep`]: the Magnus product `R(c) = Π exp(ψ_j)` over all steps, base to tip,
//!   with the rotation sensitivities `θ` of the closed-form gradient
//!   (`δR = R θ̂`, `θ_k = Q_kᵀ θ_{k−1} + J_r(ψ_k) δψ_k`), handing each collocated node and each
//!   interval's distal end to a [`SweepVisitor`] that writes the solver's own residual rows.
//! * [`MagnusFrames`]: the SE(3) poses at the step boundaries of a state, its `∫ ‖X‖_F ds` per
//!   step and the convergence check of eqs. 29–32 ([`MagnusBoundWarning`]), and the frame at
//!   any arc length by a last partial Magnus step.
//!
//! What stays with each solver is its residual (the visitor), its loads and its options: the rod
//! is one interval whose rows are eq. 13; the TDCR adds the tendon terms per interval and the
//! jump conditions at the breakpoints.

use super::{ChebyshevGrid, MAX_POINTS, MagnusOrder, MagnusScheme};
use crate::solver::MagnusBoundWarning;
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};
use std::f64::consts::PI;

/// The curvature of node `g` (global node index) in the node-major unknowns `x`.
#[inline]
pub(crate) fn node_u(x: &[f64], g: usize) -> Vector3<f64> {
    Vector3::new(x[3 * g], x[3 * g + 1], x[3 * g + 2])
}

/// `Σ_l w_l u(c_{g0+l})`: a linear combination of the nodal curvatures of one interval
/// (interpolation, differentiation, Magnus weights), in the order of `w`.
#[inline]
pub(crate) fn combine(x: &[f64], g0: usize, w: &[f64]) -> Vector3<f64> {
    let mut a = Vector3::zeros();
    for (l, wl) in w.iter().enumerate() {
        a += node_u(x, g0 + l) * *wl;
    }
    a
}

/// Adds `b` into the 3 × 3 block at block row `bi`, block column `bj` of the row-major
/// `nn × nn` matrix `jac`.
#[inline]
pub(crate) fn add_block(jac: &mut [f64], nn: usize, bi: usize, bj: usize, b: &Matrix3<f64>) {
    for a in 0..3 {
        let row = &mut jac[(3 * bi + a) * nn + 3 * bj..][..3];
        for c in 0..3 {
            row[c] += b[(a, c)];
        }
    }
}

/// The fixed tables of one interval `[start, start + h]`.
#[derive(Clone, Debug)]
pub(crate) struct Interval {
    /// Arc length of the interval's start (m).
    pub(crate) start: f64,
    /// The grid on `[0, h]` (local arc length `s − start`).
    pub(crate) grid: ChebyshevGrid,
    /// `h_j` of the n + 2 Magnus steps.
    pub(crate) step_len: Vec<f64>,
    /// `y_weights[(j ν + i) m + l]`: the angular part of `Y_i` of step j is `Σ_l · u(c_l)`
    /// (interpolation to the Gauss points, times `h_j V⁻¹`).
    pub(crate) y_weights: Vec<f64>,
    /// `linear_y[j ν + i]`: the linear part of `Y_i` of step j is `· e₃` (`h_j Σ_k V⁻¹_{ik}`).
    pub(crate) linear_y: Vec<f64>,
    /// `quad_basis[(j ν + k) m + l]`: `u(q_jk) = Σ_l · u(c_l)` at Gauss point k of step j.
    pub(crate) quad_basis: Vec<f64>,
    /// `ℓ_l(0)`: the interpolant at the interval's start.
    pub(crate) start_basis: Vec<f64>,
    /// `ℓ_l(h)`: the interpolant at the interval's end.
    pub(crate) end_basis: Vec<f64>,
}

impl Interval {
    fn new(start: f64, length: f64, n: usize, scheme: &MagnusScheme) -> Self {
        let grid = ChebyshevGrid::new(n, length);
        let (m, nu, steps) = (n + 1, scheme.points(), grid.step_count());
        let mut step_len = vec![0.0; steps];
        let mut y_weights = vec![0.0; steps * nu * m];
        let mut linear_y = vec![0.0; steps * nu];
        let mut quad_basis = vec![0.0; steps * nu * m];
        for j in 0..steps {
            let a = grid.step_boundary(j);
            let h = grid.step_boundary(j + 1) - a;
            step_len[j] = h;
            for k in 0..nu {
                let row = (j * nu + k) * m;
                grid.lagrange_basis(a + scheme.nodes[k] * h, &mut quad_basis[row..row + m]);
            }
            for i in 0..nu {
                let vinv = &scheme.vandermonde_inverse[i * nu..(i + 1) * nu];
                linear_y[j * nu + i] = h * vinv.iter().sum::<f64>();
                for l in 0..m {
                    y_weights[(j * nu + i) * m + l] = h
                        * (0..nu)
                            .map(|k| vinv[k] * quad_basis[(j * nu + k) * m + l])
                            .sum::<f64>();
                }
            }
        }
        let mut start_basis = vec![0.0; m];
        let mut end_basis = vec![0.0; m];
        grid.lagrange_basis(0.0, &mut start_basis);
        grid.lagrange_basis(length, &mut end_basis);
        Self {
            start,
            grid,
            step_len,
            y_weights,
            linear_y,
            quad_basis,
            start_basis,
            end_basis,
        }
    }

    /// Number of Magnus steps, n + 2.
    #[inline]
    pub(crate) fn steps(&self) -> usize {
        self.step_len.len()
    }

    /// The interpolation weights of `Y_i` of step j (angular part), `m` of them.
    #[inline]
    pub(crate) fn y_row(&self, j: usize, i: usize, nu: usize) -> &[f64] {
        let m = self.start_basis.len();
        &self.y_weights[(j * nu + i) * m..][..m]
    }
}

/// The intervals of a piecewise-polynomial curvature and their Magnus tables (module docs).
#[derive(Clone, Debug)]
pub(crate) struct Piecewise {
    /// The intervals, base to tip.
    pub(crate) intervals: Vec<Interval>,
    /// The Magnus scheme of every step.
    pub(crate) scheme: &'static MagnusScheme,
    /// Nodes per interval, n + 1.
    pub(crate) m: usize,
    /// On each interval the curvature equation is collocated at nodes
    /// `first_equation … first_equation + n − 1` (one of the n + 1 is left out).
    pub(crate) first_equation: usize,
}

impl Piecewise {
    /// The tables for the intervals between consecutive `breaks` (at least two, increasing),
    /// degree n per interval, Magnus order `order`, equations from node `first_equation`
    /// (0 or 1).
    pub(crate) fn new(breaks: &[f64], n: usize, order: MagnusOrder, first_equation: usize) -> Self {
        let scheme = order.scheme();
        let intervals = breaks
            .windows(2)
            .map(|b| Interval::new(b[0], b[1] - b[0], n, scheme))
            .collect();
        Self {
            intervals,
            scheme,
            m: n + 1,
            first_equation,
        }
    }

    /// Polynomial degree n per interval.
    #[inline]
    pub(crate) fn degree(&self) -> usize {
        self.m - 1
    }

    /// Number of unknowns, `3 K (n + 1)`.
    #[inline]
    pub(crate) fn dim(&self) -> usize {
        3 * self.m * self.intervals.len()
    }

    /// Number of nodes, `K (n + 1)`.
    #[inline]
    pub(crate) fn nodes(&self) -> usize {
        self.m * self.intervals.len()
    }

    /// Number of Magnus steps, `K (n + 2)`.
    #[inline]
    pub(crate) fn steps(&self) -> usize {
        (self.m + 1) * self.intervals.len()
    }

    /// Number of step-boundary poses, `K (n + 3)` (each interval starts with its own copy of the
    /// previous interval's end).
    #[inline]
    pub(crate) fn pose_count(&self) -> usize {
        (self.m + 2) * self.intervals.len()
    }

    /// The interval that holds s (the distal one at a breakpoint; the first below 0).
    #[inline]
    pub(crate) fn interval_of(&self, s: f64) -> usize {
        self.intervals
            .iter()
            .rposition(|iv| s >= iv.start)
            .unwrap_or(0)
    }

    /// `u(s)` of the unknowns `x`: the interpolant of the interval that holds s (not
    /// range-checked).
    pub(crate) fn curvature(&self, x: &[f64], s: f64) -> Vector3<f64> {
        let k = self.interval_of(s);
        let iv = &self.intervals[k];
        let g0 = k * self.m;
        iv.grid
            .interpolate_vector(s - iv.start, |l| node_u(x, g0 + l))
    }

    /// `u` at the start of interval k (its own interpolant).
    #[inline]
    pub(crate) fn start_value(&self, x: &[f64], k: usize) -> Vector3<f64> {
        combine(x, k * self.m, &self.intervals[k].start_basis)
    }

    /// `u` at the end of interval k (its own interpolant).
    #[inline]
    pub(crate) fn end_value(&self, x: &[f64], k: usize) -> Vector3<f64> {
        combine(x, k * self.m, &self.intervals[k].end_basis)
    }

    /// The Magnus sweep of the residual: the base-frame rotation at every step boundary of the
    /// unknowns `x`, base to tip, and, when `theta` is given (one block per node), the rotation
    /// sensitivities `θ_l = ∂R/∂u(c_l)` in the body frame (`δR = R θ̂`,
    /// `θ ← Q_jᵀ θ + J_r(ψ_j) ∂ψ_j/∂u_l`). Calls `visitor.node` at each collocated node (step j
    /// ends at node j) and `visitor.interval_end` at each interval's distal end. Allocation-free.
    pub(crate) fn sweep<V: SweepVisitor>(
        &self,
        x: &[f64],
        mut theta: Option<&mut [Matrix3<f64>]>,
        visitor: &mut V,
    ) {
        let (m, n, nu) = (self.m, self.m - 1, self.scheme.points());
        let first = self.first_equation;
        if let Some(th) = theta.as_deref_mut() {
            th.fill(Matrix3::zeros());
        }
        let mut rot = Matrix3::identity();
        for (k, iv) in self.intervals.iter().enumerate() {
            let g0 = k * m;
            // Nodes up to the end of this interval carry a rotation sensitivity.
            let live = g0 + m;
            for j in 0..iv.steps() {
                let mut a = [Vector3::zeros(); MAX_POINTS];
                for (i, ai) in a.iter_mut().enumerate().take(nu) {
                    *ai = combine(x, g0, iv.y_row(j, i, nu));
                }
                let mut dpsi = [Matrix3::zeros(); MAX_POINTS];
                let psi = self.scheme.rotation_with_derivative(&a[..nu], &mut dpsi);
                let q = so3::exp_matrix(&psi);
                rot *= q;
                if let Some(theta) = theta.as_deref_mut() {
                    let jr = so3::right_jacobian(&psi);
                    let mut b = [Matrix3::zeros(); MAX_POINTS];
                    for i in 0..nu {
                        b[i] = jr * dpsi[i];
                    }
                    let qt = q.transpose();
                    for th in theta[..g0].iter_mut() {
                        *th = qt * *th;
                    }
                    for l in 0..m {
                        let mut th = qt * theta[g0 + l];
                        for i in 0..nu {
                            th += b[i] * iv.y_weights[(j * nu + i) * m + l];
                        }
                        theta[g0 + l] = th;
                    }
                }
                if (first..first + n).contains(&j) {
                    let at = NodeAt {
                        interval: k,
                        node: j,
                        row: g0 + j - first,
                    };
                    visitor.node(at, &rot, theta.as_deref().map(|t| &t[..live]));
                }
            }
            visitor.interval_end(k, g0 + n, &rot, theta.as_deref().map(|t| &t[..live]));
        }
    }
}

/// A collocated node handed to [`SweepVisitor::node`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeAt {
    /// The interval k.
    pub(crate) interval: usize,
    /// The node j within the interval (the global node is `k (n + 1) + j`).
    pub(crate) node: usize,
    /// The block row (3 residual rows) of its equation.
    pub(crate) row: usize,
}

/// The solver-specific rows of a residual, written during [`Piecewise::sweep`].
pub(crate) trait SweepVisitor {
    /// The curvature equation at a collocated node; `rot` is `R(c)` (base frame), `theta` the
    /// rotation sensitivities of the nodes up to the end of the node's interval (`None` without
    /// a Jacobian).
    fn node(&mut self, at: NodeAt, rot: &Matrix3<f64>, theta: Option<&[Matrix3<f64>]>);

    /// The condition at the distal end of interval k, block row `row` (`rot` and `theta` as in
    /// [`SweepVisitor::node`], at the end of the interval).
    fn interval_end(
        &mut self,
        k: usize,
        row: usize,
        rot: &Matrix3<f64>,
        theta: Option<&[Matrix3<f64>]>,
    );
}

/// The SE(3) frames of a state: the poses at the Magnus step boundaries and the convergence
/// integrals of the steps (module docs). Sized once for its [`Piecewise`].
#[derive(Clone, Debug)]
pub(crate) struct MagnusFrames {
    /// Base-frame poses at the step boundaries, `n + 3` per interval (index `k (n + 3) + j`).
    poses: Vec<IsometryMatrix3<f64>>,
    /// `∫ ‖X‖_F ds` over each step, `n + 2` per interval, base to tip.
    step_integrals: Vec<f64>,
}

impl MagnusFrames {
    /// Identity poses and zero integrals, sized for `t`.
    pub(crate) fn new(t: &Piecewise) -> Self {
        Self {
            poses: vec![IsometryMatrix3::identity(); t.pose_count()],
            step_integrals: vec![0.0; t.steps()],
        }
    }

    /// Recomputes the poses (Ψ of the full se(3) scheme, SE(3) exponential) and the step
    /// integrals (`‖X‖_F = √(2‖u‖² + 1)`, eq. 31, by the step's Gauss–Legendre rule) of the
    /// unknowns `x`. Allocation-free.
    pub(crate) fn refresh(&mut self, t: &Piecewise, x: &[f64]) {
        let (m, nu) = (t.m, t.scheme.points());
        let mut pose = IsometryMatrix3::identity();
        for (k, iv) in t.intervals.iter().enumerate() {
            let g0 = k * m;
            let p0 = k * (m + 2);
            let i0 = k * (m + 1);
            self.poses[p0] = pose;
            let mut y = [Twist::default(); MAX_POINTS];
            for j in 0..iv.steps() {
                for (i, yi) in y.iter_mut().enumerate().take(nu) {
                    let a = combine(x, g0, iv.y_row(j, i, nu));
                    *yi = Twist::new(a, Vector3::z() * iv.linear_y[j * nu + i]);
                }
                pose *= se3::exp(&t.scheme.psi(&y[..nu]));
                self.poses[p0 + j + 1] = pose;
                let mut integral = 0.0;
                for q in 0..nu {
                    let u = combine(x, g0, &iv.quad_basis[(j * nu + q) * m..][..m]);
                    integral += t.scheme.weights[q] * (2.0 * u.norm_squared() + 1.0).sqrt();
                }
                self.step_integrals[i0 + j] = integral * iv.step_len[j];
            }
        }
    }

    /// The base-frame poses at the step boundaries (`k (n + 3) + j`: boundary j of interval k).
    #[inline]
    pub(crate) fn poses(&self) -> &[IsometryMatrix3<f64>] {
        &self.poses
    }

    /// The base-frame tip pose.
    #[inline]
    pub(crate) fn tip(&self) -> IsometryMatrix3<f64> {
        self.poses[self.poses.len() - 1]
    }

    /// `∫ ‖X‖_F ds` over each Magnus step, base to tip.
    #[inline]
    pub(crate) fn step_integrals(&self) -> &[f64] {
        &self.step_integrals
    }

    /// The convergence check of eqs. 29–32: the first step whose `∫ ‖X‖_F ds` reaches π (the
    /// sufficient bound of Moan & Niesen), or `None`.
    pub(crate) fn magnus_bound(&self) -> Option<MagnusBoundWarning> {
        let worst = self.step_integrals.iter().copied().fold(0.0, f64::max);
        self.step_integrals
            .iter()
            .position(|&v| v >= PI || v.is_nan())
            .map(|step| MagnusBoundWarning {
                step,
                integral: self.step_integrals[step],
                worst_integral: worst,
            })
    }

    /// The base-frame pose at arc length s (in `[0, L]`, not checked) of the unknowns `x` (the
    /// state of the last [`MagnusFrames::refresh`]): the stored pose at a step boundary, else a
    /// partial Magnus step from the last boundary below s, on the interval that holds s.
    pub(crate) fn frame_at(&self, t: &Piecewise, x: &[f64], s: f64) -> IsometryMatrix3<f64> {
        let at = t.locate(s);
        let pose = self.poses[at.interval * (t.m + 2) + at.boundary];
        if at.partial {
            let iv = &t.intervals[at.interval];
            let grid = &iv.grid;
            let g0 = at.interval * t.m;
            let a = grid.step_boundary(at.boundary);
            let psi = t.scheme.rod_step(a, at.local - a, |q| {
                grid.interpolate_vector(q, |l| node_u(x, g0 + l))
            });
            pose * se3::exp(&psi)
        } else {
            pose
        }
    }
}

/// Where an arc length falls on the Magnus steps ([`Piecewise::locate`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepAt {
    /// The interval that holds s (the distal one at a breakpoint).
    pub(crate) interval: usize,
    /// The step boundary (within the interval) at s, or the last one below s.
    pub(crate) boundary: usize,
    /// `s − start` of the interval, clamped to `[0, h]`.
    pub(crate) local: f64,
    /// Whether s lies strictly inside the step that starts at `boundary` (a partial step from
    /// there reaches s); otherwise s is that boundary.
    pub(crate) partial: bool,
}

impl Piecewise {
    /// Where s (in `[0, L]`, not checked) falls: its interval, the step boundary at or below it
    /// and whether a partial step remains.
    pub(crate) fn locate(&self, s: f64) -> StepAt {
        let k = self.interval_of(s);
        let iv = &self.intervals[k];
        let grid = &iv.grid;
        let local = (s - iv.start).clamp(0.0, grid.length());
        // The step containing s: the last boundary at or below s.
        let j = (0..iv.steps())
            .rev()
            .find(|&j| grid.step_boundary(j) <= local)
            .unwrap_or(0);
        let (boundary, partial) = if local == grid.step_boundary(j) {
            (j, false)
        } else if local == grid.step_boundary(j + 1) {
            (j + 1, false)
        } else {
            (j, true)
        };
        StepAt {
            interval: k,
            boundary,
            local,
            partial,
        }
    }
}
