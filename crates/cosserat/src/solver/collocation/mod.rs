//! Chebyshev orthogonal collocation on the curvature with Magnus-expansion frames (Orekhov &
//! Simaan, "Solving Cosserat Rod Models via Collocation and the Magnus Expansion", secs. III–VI).
//!
//! # Unknowns
//! The body-frame curvature at the n + 1 zeros `c_0 < … < c_n` of `T_{n+1}` mapped to `[0, L]`
//! ([`ChebyshevGrid`]), node-major: `x[3k + a] = u_a(c_k)` (1/m), `a ∈ {x, y, z}`; 3(n + 1)
//! unknowns, as in the paper. Between the nodes, and at 0 and L, `u(s)` is the interpolating
//! polynomial of degree n (eqs. 8–9, 25–28).
//!
//! # Frames
//! `T(s)` solves `T' = T X(s)`, `X = (u(s), e₃)` (eqs. 2, 4), with `T(0)` the base. It is the
//! product of Magnus exponentials over the n + 2 steps `0 → c_0 → … → c_n → L` (eq. 24),
//! `T(c_k) = T(0) Π_{j≤k} exp(Ψ_j)`, each Ψ_j of order 4 or 6 ([`MagnusOrder`], eqs. 19–23) from
//! ν = 2 or 3 Gauss–Legendre values of the interpolant in the step. The paper's body twist is
//! `ξ = [u; e₃]` (angular first); here it is a [`Twist`](cosserat_lie::Twist) whose fields are named.
//!
//! The rod is solved in its base frame: the world-frame tip force `F`, tip moment `l` and
//! distributed force `f_d` are rotated into the base frame once per solve, and the world frame is
//! `world_from_base · T_local(s)` on output.
//!
//! # Residual (eq. 13)
//! The paper removes the last row of `D_n` so that the system is square: the curvature equation
//! `u' = g(u, R, n)` ([`Rod::curvature_rate`], `n(s) = F + f_d (L − s)`) is collocated at n of
//! the n + 1 nodes — `c_1 … c_n` by default, `c_0 … c_{n−1}` as in the paper (see
//! [`OmittedEquation`]) — (3n equations) and the tip condition `u(L) = u* + K⁻¹ Rᵀ(L) l` (eq. 5,
//! [`Rod::tip_curvature`], `u(L)` from the interpolant) closes it (3 equations): 3(n + 1)
//! equations for 3(n + 1) unknowns. The rows are made dimensionless,
//!
//! * `r_k = L² (Σ_j D_ij u(c_j) − g(u(c_i), R(c_i), n(c_i)))` for the k-th collocated node `c_i`,
//! * `r_n = L (u(L) − u* − K⁻¹ Rᵀ(L) l)`,
//!
//! node-major like the unknowns (`r[3k + a]`). (The paper stacks `vec(E)` column by column, all
//! x components first; the order changes nothing in the Newton iterates, and node-major keeps each
//! node's 3 × 3 Jacobian blocks contiguous.) The Newton tolerance
//! ([`NewtonOptions::residual_tolerance`]) applies to the 2-norm of this dimensionless residual.
//!
//! # Gradient
//! The residual depends on the unknowns directly (`D_n`, `g`'s `u`, `u(L)`) and through the node
//! rotations, which depend only on the angular parts of the Ψ_j. With `Q_j = exp(ψ_j)`, a change
//! `δψ_j` gives `δQ_j = Q_j (J_r(ψ_j) δψ_j)^` ([`so3::right_jacobian`]), so the body-frame rotation
//! perturbation `δR_k = R_k θ̂_k` obeys `θ_k = Q_kᵀ θ_{k−1} + J_r(ψ_k) δψ_k`. The Gauss-point
//! curvatures, hence the `Y_i` of eq. 21, are linear in the nodal values (interpolation weights
//! times `V⁻¹`), and `∂ψ/∂Y_i` is closed-form ([`MagnusScheme::rotation_with_derivative`]). Then
//! `∂g/∂θ = −K⁻¹ ê₃ (Rᵀ n)^`, `∂g/∂u = −K⁻¹ (û K − (K (u − u*))^)`, and
//! `∂(K⁻¹ Rᵀ l)/∂θ = K⁻¹ (Rᵀ l)^`. The integration tests check it against central differences.
//!
//! # Compliance
//! [`CollocationSolver::compliance`] and [`CollocationSolver::compliance_at`] differentiate the
//! solution by the implicit-function theorem, `dx/dw = −(∂r/∂x)⁻¹ ∂r/∂w`, reusing the gradient
//! above, and carry `dx/dw` through the product of Magnus exponentials with the SE(3) right
//! Jacobian (see `sensitivity.rs`).
//!
//! # Kernel
//! The grid and Magnus tables, the Magnus sweep of the residual with its rotation
//! sensitivities, the step poses, the bound integrals and the frame at any s are written once
//! over piecewise intervals (`piecewise.rs`) and shared with the Kirchhoff TDCR's collocation
//! ([`crate::tdcr::collocation`]); the rod is one interval `[0, L]` and keeps its rows of eq. 13,
//! its loads and its compliance.
//!
//! # Convergence of the Magnus expansion (eqs. 29–33)
//! The expansion converges on a step if `∫ ‖X‖₂ ds < π` (Moan & Niesen), which holds when
//! `∫ ‖X‖_F ds < π` with `‖X‖_F = √(2‖u‖² + 1)` (eqs. 30–32). After every solve the solver
//! evaluates `∫ ‖X‖_F ds` on each step with the step's Gauss–Legendre rule
//! ([`CollocationSolver::step_integrals`]) and reports the first step at or above π in
//! [`SolveStats::magnus_bound`]. The bound is sufficient, not necessary (the paper's Table II steps
//! exceed it without harm), so it is a warning, not an error. [`max_magnus_step`] and
//! [`max_magnus_step_for_strain`] give eq. 33 and the paper's Table I.
//!
//! # Example
//! ```
//! use approx::assert_relative_eq;
//! use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
//! use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
//! use nalgebra::Vector3;
//!
//! let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
//! let mut solver = CollocationSolver::new(&rod, CollocationOptions::default())?;
//! // A pure moment about x bends the rod into a circular arc of curvature l / EI.
//! let l = 0.05;
//! solver.solve(&Wrench::new(Vector3::zeros(), Vector3::new(l, 0.0, 0.0))).unwrap();
//! let kappa = l / rod.stiffness().x;
//! let tip = solver.world_from_tip().translation.vector;
//! assert_relative_eq!(tip.z, (kappa * 0.2).sin() / kappa, epsilon = 1e-12);
//! assert_relative_eq!(tip.y, -(1.0 - (kappa * 0.2).cos()) / kappa, epsilon = 1e-12);
//! # Ok::<(), cosserat::ModelError>(())
//! ```

mod chebyshev;
mod magnus;
pub(crate) mod piecewise;
mod sensitivity;

pub use chebyshev::{ChebyshevGrid, chebyshev_t};
pub use magnus::{MAX_POINTS, MagnusOrder, MagnusScheme, MagnusTerm};
pub use sensitivity::{CollocationCompliance, ComplianceError};

use super::newton::{self, NewtonOptions, NewtonWorkspace, NonlinearSystem};
use super::{MagnusBoundWarning, RodSample, RodSolver, SolveStats};
use crate::{ModelError, Rod, SolveError, Wrench};
use cosserat_lie::so3;
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};
use piecewise::{MagnusFrames, NodeAt, Piecewise, SweepVisitor, add_block, combine, node_u};
use std::f64::consts::PI;

/// Fewest collocation degree n accepted (n + 1 = 3 nodes).
pub const MIN_NODES: usize = 2;
/// Largest collocation degree n accepted; beyond it the dense Newton solve is pointless.
pub const MAX_NODES: usize = 64;

/// Options of [`CollocationSolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollocationOptions {
    /// Polynomial degree n of the curvature interpolant: n + 1 collocation nodes, the zeros of
    /// `T_{n+1}`. `MIN_NODES ≤ n ≤ MAX_NODES`; default 10 (the paper's most accurate setting).
    pub nodes: usize,
    /// Magnus order of each step; default [`MagnusOrder::Six`].
    pub magnus_order: MagnusOrder,
    /// Which node's curvature equation is left out to make eq. 13 square; default
    /// [`OmittedEquation::NearestBase`].
    pub omitted_equation: OmittedEquation,
    /// The Newton/LM options (tolerance on the dimensionless residual of the module docs).
    pub newton: NewtonOptions,
}

impl Default for CollocationOptions {
    fn default() -> Self {
        Self {
            nodes: 10,
            magnus_order: MagnusOrder::Six,
            omitted_equation: OmittedEquation::NearestBase,
            newton: NewtonOptions::default(),
        }
    }
}

/// The n + 1 nodes carry 3(n + 1) unknowns; the tip condition gives 3 equations, so the curvature
/// equation is collocated at n of the n + 1 nodes (eq. 13 removes one row of `D_n`). Which one is
/// left out changes the discrete solution (not its limit as n grows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OmittedEquation {
    /// Leave out the equation at `c_0`, the node nearest the base: the equations sit at
    /// `c_1 … c_n`, next to the tip condition. Measured on the paper's 2,187-solve set (order 6):
    /// mean tip errors 20× smaller at n = 6 and 2× smaller at n = 10 than
    /// [`OmittedEquation::NearestTip`], at the same cost.
    #[default]
    NearestBase,
    /// Leave out the equation at `c_n`, the node nearest the tip: the paper's eq. 13 with the
    /// nodes numbered from the base. It reproduces the maxima of the paper's Tables III and IV to
    /// about three digits.
    NearestTip,
}

impl OmittedEquation {
    /// Index of the first node whose equation is collocated (n equations from there on).
    fn first_node(self) -> usize {
        match self {
            Self::NearestBase => 1,
            Self::NearestTip => 0,
        }
    }
}

/// The largest Magnus step that guarantees convergence of the expansion when every curvature
/// component is bounded by `curvature_bound` β (1/m): `h_max = π / √(6β² + 1)` (collocation paper
/// eq. 33, from `∫ ‖X‖₂ ≤ ∫ ‖X‖_F < π`, eqs. 29–32, with `‖X‖_F = √(2‖u‖² + 1)`, eq. 31).
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::solver::collocation::max_magnus_step;
/// assert_relative_eq!(max_magnus_step(50.0), 0.025_65, epsilon = 1e-5); // Table I, r = 1 mm
/// ```
pub fn max_magnus_step(curvature_bound: f64) -> f64 {
    PI / (6.0 * curvature_bound * curvature_bound + 1.0).sqrt()
}

/// [`max_magnus_step`] for the curvature bound `β = ε / r` of a rod of outer radius `radius` (m)
/// whose bending strain may not exceed `strain` (collocation paper, Table I). The paper's table
/// title says 6 % but its numbers are for ε = 5 %, the strain its text quotes for Nitinol:
/// `max_magnus_step_for_strain(0.05, 1e-3)` is 25.65 mm.
pub fn max_magnus_step_for_strain(strain: f64, radius: f64) -> f64 {
    max_magnus_step(strain / radius)
}

/// Tip and distributed loads rotated into the base frame.
#[derive(Clone, Copy, Debug, Default)]
struct BaseLoad {
    force: Vector3<f64>,
    distributed: Vector3<f64>,
    moment: Vector3<f64>,
}

impl BaseLoad {
    fn new(rod: &Rod, w: &Wrench) -> Self {
        let r = rod.world_from_base().rotation;
        Self {
            force: r.inverse_transform_vector(&w.force),
            distributed: r.inverse_transform_vector(&rod.distributed_force()),
            moment: r.inverse_transform_vector(&w.moment),
        }
    }

    /// Base-frame internal force `n(s) = F + f_d (L − s)`.
    #[inline]
    fn internal_force(&self, length: f64, s: f64) -> Vector3<f64> {
        self.force + self.distributed * (length - s)
    }
}

/// The rows of eq. 13 (module docs), written during the Magnus sweep of the one interval
/// `[0, L]`: the collocated curvature equations and the tip condition.
struct RodRows<'a> {
    rod: &'a Rod,
    t: &'a Piecewise,
    load: &'a BaseLoad,
    x: &'a [f64],
    r: &'a mut [f64],
    jac: Option<&'a mut [f64]>,
    kinv: Matrix3<f64>,
    kmat: Matrix3<f64>,
}

impl SweepVisitor for RodRows<'_> {
    fn node(&mut self, at: NodeAt, rot: &Matrix3<f64>, theta: Option<&[Matrix3<f64>]>) {
        let (rod, t, x) = (self.rod, self.t, self.x);
        let m = t.m;
        let nn = t.dim();
        let length = rod.length();
        let l2 = length * length;
        let iv = &t.intervals[0];
        let d = iv.grid.differentiation_matrix();
        let (j, row) = (at.node, at.row);
        // Collocated curvature equation at c_j (step j ends at c_j).
        let uj = node_u(x, j);
        let s = iv.grid.nodes()[j];
        let nb = self.load.internal_force(length, s);
        let g = rod.curvature_rate(&uj, rot, &nb);
        let du = combine(x, 0, &d[j * m..(j + 1) * m]);
        let e = (du - g) * l2;
        self.r[3 * row..3 * row + 3].copy_from_slice(e.as_slice());
        if let (Some(jm), Some(theta)) = (self.jac.as_deref_mut(), theta) {
            let k = rod.stiffness();
            let u_star = rod.precurvature();
            let mb = k.component_mul(&(uj - u_star));
            let kinv = self.kinv;
            let dg_du = -kinv * (so3::hat(&uj) * self.kmat - so3::hat(&mb));
            let dg_dth = -kinv * so3::hat(&Vector3::z()) * so3::hat(&rot.tr_mul(&nb));
            for l in 0..m {
                let mut blk = -(dg_dth * theta[l]) * l2;
                let dl = d[j * m + l] * l2;
                for c in 0..3 {
                    blk[(c, c)] += dl;
                }
                if l == j {
                    blk -= dg_du * l2;
                }
                add_block(jm, nn, row, l, &blk);
            }
        }
    }

    fn interval_end(
        &mut self,
        _k: usize,
        row: usize,
        rot: &Matrix3<f64>,
        theta: Option<&[Matrix3<f64>]>,
    ) {
        // Tip condition (eq. 5) with u(L) from the interpolant (eqs. 26–28); `rot` is R(L).
        let (rod, t) = (self.rod, self.t);
        let (m, nn) = (t.m, t.dim());
        let length = rod.length();
        let tip_basis = &t.intervals[0].end_basis;
        let ul = t.end_value(self.x, 0);
        let ut = rod.tip_curvature(rot, &self.load.moment);
        let e = (ul - ut) * length;
        self.r[3 * row..3 * row + 3].copy_from_slice(e.as_slice());
        if let (Some(jm), Some(theta)) = (self.jac.as_deref_mut(), theta) {
            let dut_dth = self.kinv * so3::hat(&rot.tr_mul(&self.load.moment));
            for l in 0..m {
                let mut blk = -(dut_dth * theta[l]) * length;
                for c in 0..3 {
                    blk[(c, c)] += tip_basis[l] * length;
                }
                add_block(jm, nn, row, l, &blk);
            }
        }
    }
}

/// The dimensionless residual of eq. 13 (module docs) and, optionally, its Jacobian.
/// `theta` is scratch of n + 1 blocks.
fn evaluate_residual(
    rod: &Rod,
    t: &Piecewise,
    load: &BaseLoad,
    theta: &mut [Matrix3<f64>],
    x: &[f64],
    r: &mut [f64],
    mut jac: Option<&mut [f64]>,
) {
    let k = rod.stiffness();
    let with_jacobian = jac.is_some();
    if let Some(j) = jac.as_deref_mut() {
        j.fill(0.0);
    }
    let mut rows = RodRows {
        rod,
        t,
        load,
        x,
        r,
        jac,
        kinv: Matrix3::from_diagonal(&k.map(|v| 1.0 / v)),
        kmat: Matrix3::from_diagonal(&k),
    };
    t.sweep(x, with_jacobian.then_some(theta), &mut rows);
}

/// The residual system handed to the Newton kernel.
struct System<'a> {
    rod: &'a Rod,
    tables: &'a Piecewise,
    load: BaseLoad,
    theta: &'a mut [Matrix3<f64>],
}

impl NonlinearSystem for System<'_> {
    fn dim(&self) -> usize {
        self.tables.dim()
    }

    fn evaluate(&mut self, x: &[f64], residual: &mut [f64], jacobian: Option<&mut [f64]>) {
        evaluate_residual(
            self.rod,
            self.tables,
            &self.load,
            self.theta,
            x,
            residual,
            jacobian,
        );
    }
}

/// The collocation solver of one rod (module docs). Implements [`RodSolver`].
#[derive(Clone, Debug)]
pub struct CollocationSolver {
    rod: Rod,
    options: CollocationOptions,
    /// The one interval `[0, L]` and its Magnus tables.
    tables: Piecewise,
    theta: Vec<Matrix3<f64>>,
    x: Vec<f64>,
    newton: NewtonWorkspace,
    wrench: Wrench,
    /// Base-frame poses at the step boundaries `0, c_0, …, c_n, L` and `∫ ‖X‖_F ds` over each
    /// Magnus step, of the current state.
    frames: MagnusFrames,
    /// Buffers of the implicit-function-theorem compliance.
    sensitivity: sensitivity::SensitivityWorkspace,
}

impl CollocationSolver {
    /// A solver for `rod` with the given options, in the straight (unloaded) state.
    ///
    /// # Errors
    /// [`ModelError::InvalidOption`] if `options.nodes` is outside `[MIN_NODES, MAX_NODES]` or the
    /// Newton tolerance is not finite and positive.
    pub fn new(rod: &Rod, options: CollocationOptions) -> Result<Self, ModelError> {
        if !(MIN_NODES..=MAX_NODES).contains(&options.nodes) {
            return Err(ModelError::InvalidOption {
                name: "nodes",
                value: options.nodes as f64,
                requirement: "the collocation degree n must be in [2, 64]",
            });
        }
        let tol = options.newton.residual_tolerance;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(ModelError::InvalidOption {
                name: "newton.residual_tolerance",
                value: tol,
                requirement: "finite and > 0",
            });
        }
        let tables = Piecewise::new(
            &[0.0, rod.length()],
            options.nodes,
            options.magnus_order,
            options.omitted_equation.first_node(),
        );
        let m = tables.nodes();
        let mut solver = Self {
            rod: rod.clone(),
            options,
            theta: vec![Matrix3::zeros(); m],
            x: vec![0.0; 3 * m],
            newton: NewtonWorkspace::new(3 * m),
            wrench: Wrench::zero(),
            frames: MagnusFrames::new(&tables),
            tables,
            sensitivity: sensitivity::SensitivityWorkspace::new(3 * m),
        };
        solver.reset();
        Ok(solver)
    }

    /// The options this solver was built with.
    pub fn options(&self) -> &CollocationOptions {
        &self.options
    }

    /// The collocation grid (nodes, `D_n`, interpolation).
    pub fn grid(&self) -> &ChebyshevGrid {
        &self.tables.intervals[0].grid
    }

    /// The Magnus scheme of each step.
    pub fn magnus_scheme(&self) -> &'static MagnusScheme {
        self.tables.scheme
    }

    /// `∫ ‖X‖_F ds` over each of the n + 2 Magnus steps of the current state, by the step's
    /// Gauss–Legendre rule, `‖X‖_F = √(2‖u‖² + 1)` (eq. 31).
    pub fn step_integrals(&self) -> &[f64] {
        self.frames.step_integrals()
    }

    /// The convergence check of eqs. 29–32 on the current state: the first step whose
    /// `∫ ‖X‖_F ds` reaches π (the sufficient bound of Moan & Niesen), or `None`.
    pub fn magnus_bound(&self) -> Option<MagnusBoundWarning> {
        self.frames.magnus_bound()
    }

    /// The dimensionless residual of eq. 13 (module docs) at the unknowns `x` for the world-frame
    /// `tip_wrench`, and optionally its Jacobian (row-major `3(n+1) × 3(n+1)`). Does not change
    /// the current state; allocation-free.
    ///
    /// # Panics
    /// If a slice length differs from `3(n + 1)` (or its square for the Jacobian).
    pub fn residual(
        &mut self,
        tip_wrench: &Wrench,
        x: &[f64],
        residual: &mut [f64],
        jacobian: Option<&mut [f64]>,
    ) {
        let nn = self.x.len();
        assert!(
            x.len() == nn && residual.len() == nn,
            "residual size mismatch"
        );
        if let Some(j) = jacobian.as_deref() {
            assert_eq!(j.len(), nn * nn, "Jacobian size mismatch");
        }
        let load = BaseLoad::new(&self.rod, tip_wrench);
        evaluate_residual(
            &self.rod,
            &self.tables,
            &load,
            &mut self.theta,
            x,
            residual,
            jacobian,
        );
    }

    /// Recomputes the step poses and the bound integrals of the current unknowns.
    fn refresh(&mut self) {
        self.frames.refresh(&self.tables, &self.x);
    }

    fn stats(&self, report: &newton::NewtonReport) -> SolveStats {
        SolveStats {
            termination: report.termination,
            iterations: report.iterations,
            residual_norm: report.residual_norm,
            residual_evaluations: report.residual_evaluations,
            jacobian_evaluations: report.jacobian_evaluations,
            load_steps: 1,
            continuation_steps: 0,
            magnus_bound: self.magnus_bound(),
        }
    }
}

impl RodSolver for CollocationSolver {
    fn rod(&self) -> &Rod {
        &self.rod
    }

    fn name(&self) -> &'static str {
        "collocation"
    }

    fn solve_from_current(&mut self, tip_wrench: &Wrench) -> Result<SolveStats, SolveError> {
        tip_wrench.validate()?;
        let mut system = System {
            rod: &self.rod,
            tables: &self.tables,
            load: BaseLoad::new(&self.rod, tip_wrench),
            theta: &mut self.theta,
        };
        let report = newton::solve(
            &mut system,
            &mut self.x,
            &self.options.newton,
            &mut self.newton,
        );
        self.wrench = *tip_wrench;
        self.refresh();
        if report.termination.converged() {
            Ok(self.stats(&report))
        } else {
            Err(SolveError::DidNotConverge {
                reason: report.termination,
                iterations: report.iterations,
                residual_norm: report.residual_norm,
                last_iterate: self.x.clone(),
                continuation_tried: false,
            })
        }
    }

    fn reset(&mut self) {
        let u_star = self.rod.precurvature();
        for c in self.x.chunks_exact_mut(3) {
            c.copy_from_slice(u_star.as_slice());
        }
        self.wrench = Wrench::zero();
        self.refresh();
    }

    fn unknowns(&self) -> &[f64] {
        &self.x
    }

    fn set_unknowns(&mut self, x: &[f64]) -> Result<(), ModelError> {
        super::check_unknowns(x, self.x.len(), "3 (n + 1) curvature values, node-major")?;
        self.x.copy_from_slice(x);
        self.refresh();
        Ok(())
    }

    fn tip_wrench(&self) -> Wrench {
        self.wrench
    }

    fn world_from_tip(&self) -> IsometryMatrix3<f64> {
        self.rod.world_from_base() * self.frames.tip()
    }

    fn sample(&self, s: f64) -> Result<RodSample, ModelError> {
        let s = self.rod.check_arc_length(s)?;
        let local = self.frames.frame_at(&self.tables, &self.x, s);
        let world_from_body = self.rod.world_from_base() * local;
        let curvature = self.tables.curvature(&self.x, s);
        Ok(RodSample {
            s,
            world_from_body,
            curvature,
            internal_moment: self
                .rod
                .internal_moment(world_from_body.rotation.matrix(), &curvature),
            internal_force: self.rod.internal_force(s, &self.wrench.force),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CrossSection, Material};

    fn paper_rod() -> Rod {
        Rod::builder(
            0.2,
            CrossSection::solid(1e-3).unwrap(),
            Material::from_poisson(70e9, 0.3).unwrap(),
        )
        .build()
        .unwrap()
    }

    #[test]
    fn rejects_bad_node_counts() {
        for n in [0, 1, 65] {
            let o = CollocationOptions {
                nodes: n,
                ..Default::default()
            };
            assert!(matches!(
                CollocationSolver::new(&paper_rod(), o),
                Err(ModelError::InvalidOption { name: "nodes", .. })
            ));
        }
        for n in [2, 64] {
            let o = CollocationOptions {
                nodes: n,
                ..Default::default()
            };
            assert!(CollocationSolver::new(&paper_rod(), o).is_ok());
        }
    }

    #[test]
    fn table_i_max_steps() {
        // Collocation paper, Table I: β (1/m, as printed) → h_max (mm).
        for (beta, h) in [(50.0, 25.65), (25.0, 51.29), (16.67, 76.92), (12.5, 102.54)] {
            let got = max_magnus_step(beta) * 1e3;
            assert!((got - h).abs() < 0.01, "β = {beta}: {got}"); // the table truncates
        }
        // β = ε / r with ε = 5 %, r = 1 mm.
        assert!((max_magnus_step_for_strain(0.05, 1e-3) * 1e3 - 25.65).abs() < 0.006);
    }

    #[test]
    fn straight_rod_has_zero_residual_and_no_bound_warning() {
        let mut s = CollocationSolver::new(&paper_rod(), CollocationOptions::default()).unwrap();
        let stats = s.solve_from_current(&Wrench::zero()).unwrap();
        assert_eq!(stats.iterations, 0);
        assert!(stats.magnus_bound.is_none());
        let tip = s.world_from_tip();
        assert!((tip.translation.vector - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-15);
    }
}
