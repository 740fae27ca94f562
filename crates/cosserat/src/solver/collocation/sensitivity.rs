//! The compliance of the collocation solution by the implicit-function theorem on eq. 13.
//!
//! # Unknowns with respect to the tip wrench
//! At a solution, `r(x, w) = 0` with `x` the 3(n + 1) nodal curvatures and `w = [f; l]` the
//! world-frame tip wrench, so `dx/dw = −(∂r/∂x)⁻¹ ∂r/∂w`. `∂r/∂x` is the closed-form gradient of
//! the residual (module docs of [`super`], `# Gradient`), factored once by the dense LU of the
//! Newton kernel. The residual depends on `w` directly only through the base-frame loads
//! `F = R_bᵀ f`, `l_b = R_bᵀ l` (`R_b` the base rotation), with `R_k` the base-frame rotation at
//! the collocated node `c_k` and `R(L)` at the tip:
//!
//! * curvature rows, `r_k = L² (D u − g)`, `g = −K⁻¹ (û K (u − u*) + ê₃ R_kᵀ n)`,
//!   `n = F + f_d (L − c_k)`: `∂r_k/∂f = L² K⁻¹ ê₃ (R_b R_k)ᵀ`, `∂r_k/∂l = 0`;
//! * tip rows, `r_n = L (u(L) − u* − K⁻¹ R(L)ᵀ l_b)`: `∂r_n/∂l = −L K⁻¹ (R_b R(L))ᵀ`,
//!   `∂r_n/∂f = 0`.
//!
//! # Pose with respect to the unknowns
//! `T(s) = T(0) Π exp(Ψ_j)` (eq. 24). With the body-frame perturbation `δT = T ε̂` and
//! `d exp(Ψ) = exp(Ψ) (J_r(Ψ) δΨ)^` ([`se3::right_jacobian`], linear-first), one step
//! `T_{j+1} = T_j exp(Ψ_j)` gives
//!
//! `ε_{j+1} = Ad_{exp(−Ψ_j)} ε_j + J_r^{SE(3)}(Ψ_j) δΨ_j`, `ε_0 = 0` (the base is fixed).
//!
//! `δΨ_j` is the full se(3) derivative of eq. 22/23 ([`MagnusScheme::psi_derivative`]): the
//! angular parts of the `Y_i` are linear in the nodal curvatures (the `y_weights` interpolation
//! tables), their linear parts are constant (`h_j Σ V⁻¹ e₃`), and the commutator terms carry
//! the angular change into the linear part of Ψ. A point s inside step j takes a last partial
//! Magnus step from its start to s, whose Gauss-point curvatures are the interpolant (linear in
//! the nodal values too). Each of the six wrench columns is propagated as one twist.
//!
//! # Spatial convention (`CONVENTIONS.md`)
//! With the world pose `g = (R, p) = world_from_base · T(s)` and `δg = g ε̂`, the spatial
//! column is `Ad_g ε`: `ω = R ε_ω = (∂R Rᵀ)^∨`, `v = R ε_v + p × R ε_ω = ∂p − ω × p`, rows
//! `[v; ω]`, columns `f_x … l_z`. The position compliance is `∂p/∂w = R ε_v`.
//!
//! # Cost
//! One Jacobian evaluation, one LU of size 3(n + 1), six triangular solves and one pass over the
//! n + 2 Magnus steps with six tangent twists; allocation-free (buffers live in the solver).

use super::piecewise::{combine, node_u};
use super::{BaseLoad, CollocationSolver, MAX_POINTS, MagnusScheme, evaluate_residual};
use crate::ModelError;
use crate::solver::dense::{lu_factor, lu_solve};
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{IsometryMatrix3, Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};

/// The compliance of the collocation solution at one arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollocationCompliance {
    /// Arc length s (m).
    pub s: f64,
    /// The frame `g(s)`, world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Spatial compliance `C^s(s)`: column i is `(∂g/∂w_i · g⁻¹)^∨`, rows `[v; ω]`, columns
    /// `f_x, f_y, f_z, l_x, l_y, l_z` (world-frame tip wrench).
    pub compliance: Matrix6<f64>,
    /// `∂p/∂w` (3 × 6): the translational compliance of the point.
    pub position_compliance: Matrix3x6<f64>,
}

/// Why the compliance could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComplianceError {
    /// The current unknowns do not solve eq. 13 (e.g. after a failed solve), so the
    /// implicit-function theorem does not apply there.
    #[error(
        "the current state is not a collocation solution: residual norm {residual_norm:.3e} > {limit:.3e}"
    )]
    NotASolution {
        /// 2-norm of the dimensionless residual at the current unknowns.
        residual_norm: f64,
        /// The limit (10 × the Newton tolerance).
        limit: f64,
    },
    /// `∂r/∂x` is singular (a bifurcation or a limit point of the equilibrium path).
    #[error(
        "the collocation Jacobian ∂r/∂x is singular to working precision: pivot {pivot:.3e} of \
         column {column} against largest entry {largest_entry:.3e} (threshold n ε × largest entry)"
    )]
    SingularJacobian {
        /// The column (0-based) of the rejected pivot of the LU factorisation.
        column: usize,
        /// The rejected pivot.
        pivot: f64,
        /// The largest entry of `∂r/∂x`, the scale of the relative pivot test.
        largest_entry: f64,
    },
    /// An arc length outside the rod.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Buffers of the compliance computation (sized once with the solver).
#[derive(Clone, Debug)]
pub(super) struct SensitivityWorkspace {
    /// `∂r/∂x`, then its LU factors (row-major, nn × nn).
    lu: Vec<f64>,
    piv: Vec<usize>,
    residual: Vec<f64>,
    /// `dx/dw`, column-major nn × 6: `dx[c nn + i] = ∂x_i/∂w_c`.
    dx: Vec<f64>,
}

impl SensitivityWorkspace {
    pub(super) fn new(nn: usize) -> Self {
        Self {
            lu: vec![0.0; nn * nn],
            piv: vec![0; nn],
            residual: vec![0.0; nn],
            dx: vec![0.0; 6 * nn],
        }
    }
}

/// The six tangent twists (one per wrench component) of the body-frame pose perturbation.
type Tangents = [Twist; 6];

/// `ε ← Ad_{exp(−Ψ)} ε + J_r(Ψ) δΨ_c` for each column c, with `δΨ_c` from `δY` by
/// [`MagnusScheme::psi_with_derivatives`]; returns `exp(Ψ)`.
fn magnus_step_tangents(
    scheme: &MagnusScheme,
    y: &[Twist],
    dy: &[[Twist; MAX_POINTS]; 6],
    eps: &mut Tangents,
) -> IsometryMatrix3<f64> {
    let mut dpsi = [Twist::default(); 6];
    let psi = scheme.psi_with_derivatives(y, dy, &mut dpsi);
    let step = se3::exp(&psi);
    let back = step.inverse();
    let jr = se3::right_jacobian(&psi);
    for (e, d) in eps.iter_mut().zip(dpsi.iter()) {
        let moved = se3::adjoint_act(&back, e).to_linear_first() + jr * d.to_linear_first();
        *e = Twist::from_linear_first(&moved);
    }
    step
}

impl CollocationSolver {
    /// The spatial compliance `C^s(L)` at the tip of the current solution (module docs of
    /// `sensitivity`): rows `[v; ω]`, columns `f_x … l_z`, world frame. Allocation-free.
    ///
    /// # Errors
    /// [`ComplianceError::NotASolution`] if the current unknowns do not satisfy eq. 13 to
    /// 10 × the Newton tolerance, [`ComplianceError::SingularJacobian`] at a singular point.
    ///
    /// # Example
    /// ```
    /// use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
    /// use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
    /// use nalgebra::Vector3;
    ///
    /// let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
    /// let mut solver = CollocationSolver::new(&rod, CollocationOptions::default())?;
    /// solver.solve(&Wrench::new(Vector3::new(1e-6, 0.0, 0.0), Vector3::zeros())).unwrap();
    /// let c = solver.compliance().unwrap();
    /// // Euler–Bernoulli: ∂p_x/∂f_x = L³/(3EI), ∂ω_y/∂f_x = L²/(2EI); with the tip at
    /// // p = (0, 0, L) the spatial row is v_x = ∂p_x − (ω × p)_x = L³/(3EI) − L³/(2EI).
    /// let (l, ei) = (0.2f64, rod.stiffness().x);
    /// assert!((c[(4, 0)] - l * l / (2.0 * ei)).abs() < 1e-6 * l * l / ei);
    /// assert!((c[(0, 0)] + l.powi(3) / (6.0 * ei)).abs() < 1e-6 * l.powi(3) / ei);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn compliance(&mut self) -> Result<Matrix6<f64>, ComplianceError> {
        let length = self.rod.length();
        Ok(self.compliance_at(length)?.compliance)
    }

    /// The spatial and positional compliance at arc length `s ∈ [0, L]` of the current solution.
    /// Allocation-free.
    ///
    /// # Errors
    /// As [`CollocationSolver::compliance`], and [`ComplianceError::Model`] for s outside the rod.
    pub fn compliance_at(&mut self, s: f64) -> Result<CollocationCompliance, ComplianceError> {
        let s = self.rod.check_arc_length(s)?;
        self.solve_unknowns_sensitivity()?;
        Ok(self.propagate_to(s))
    }

    /// [`CollocationSolver::compliance_at`] at each of `arc_lengths`, written into `out` (same
    /// length), with one factorisation for all of them and, for increasing arc lengths, one
    /// pass over the Magnus steps (a decrease restarts the pass from the base). Allocation-free.
    ///
    /// # Errors
    /// As [`CollocationSolver::compliance_at`]; `ModelError::InvalidOption` if the lengths of
    /// `arc_lengths` and `out` differ. Nothing is written on error.
    pub fn compliances_at(
        &mut self,
        arc_lengths: &[f64],
        out: &mut [CollocationCompliance],
    ) -> Result<(), ComplianceError> {
        if arc_lengths.len() != out.len() {
            return Err(ModelError::InvalidOption {
                name: "out (length)",
                value: out.len() as f64,
                requirement: "one output per arc length",
            }
            .into());
        }
        for &s in arc_lengths {
            self.rod.check_arc_length(s)?;
        }
        self.solve_unknowns_sensitivity()?;
        let mut cursor = Cursor::default();
        for (o, &s) in out.iter_mut().zip(arc_lengths) {
            let s = self.rod.check_arc_length(s)?;
            *o = self.point(&mut cursor, s);
        }
        Ok(())
    }

    /// `dx/dw` of the current solution: the sensitivity of the nodal curvatures (the unknowns,
    /// node-major) to the world-frame tip wrench, column-major `3(n + 1) × 6`
    /// (`out[c · 3(n + 1) + i] = ∂x_i/∂w_c`, c over `f_x … l_z`). Allocation-free.
    ///
    /// # Errors
    /// As [`CollocationSolver::compliance`].
    pub fn unknowns_sensitivity(&mut self) -> Result<&[f64], ComplianceError> {
        self.solve_unknowns_sensitivity()?;
        Ok(&self.sensitivity.dx)
    }

    /// `dx/dw = −(∂r/∂x)⁻¹ ∂r/∂w` into `self.sensitivity.dx` (module docs).
    fn solve_unknowns_sensitivity(&mut self) -> Result<(), ComplianceError> {
        let nn = self.x.len();
        let n = self.tables.degree();
        let length = self.rod.length();
        let load = BaseLoad::new(&self.rod, &self.wrench);
        let ws = &mut self.sensitivity;
        evaluate_residual(
            &self.rod,
            &self.tables,
            &load,
            &mut self.theta,
            &self.x,
            &mut ws.residual,
            Some(&mut ws.lu),
        );
        let residual_norm = ws.residual.iter().map(|v| v * v).sum::<f64>().sqrt();
        let limit = 10.0 * self.options.newton.residual_tolerance;
        if residual_norm > limit || residual_norm.is_nan() {
            return Err(ComplianceError::NotASolution {
                residual_norm,
                limit,
            });
        }
        lu_factor(&mut ws.lu, &mut ws.piv, nn).map_err(|e| ComplianceError::SingularJacobian {
            column: e.column,
            pivot: e.pivot,
            largest_entry: e.scale,
        })?;
        // Right-hand sides −∂r/∂w.
        ws.dx.fill(0.0);
        let k_inv = Matrix3::from_diagonal(&self.rod.stiffness().map(|v| 1.0 / v));
        let base = self.rod.world_from_base().rotation.matrix();
        let e3 = so3::hat(&Vector3::z());
        let first = self.tables.first_equation;
        for row in 0..n {
            let node = first + row;
            let r_world = base * self.frames.poses()[node + 1].rotation.matrix();
            let df = k_inv * e3 * r_world.transpose() * (length * length);
            for c in 0..3 {
                for a in 0..3 {
                    ws.dx[c * nn + 3 * row + a] = -df[(a, c)];
                }
            }
        }
        let r_tip = base * self.frames.tip().rotation.matrix();
        let dl = -k_inv * r_tip.transpose() * length;
        for c in 0..3 {
            for a in 0..3 {
                ws.dx[(3 + c) * nn + 3 * n + a] = -dl[(a, c)];
            }
        }
        for c in 0..6 {
            lu_solve(&ws.lu, &ws.piv, nn, &mut ws.dx[c * nn..(c + 1) * nn]);
        }
        Ok(())
    }

    /// The nodal curvature change of wrench column c at node l.
    #[inline]
    fn node_du(&self, c: usize, l: usize) -> Vector3<f64> {
        let nn = self.x.len();
        node_u(&self.sensitivity.dx[c * nn..(c + 1) * nn], l)
    }

    /// The compliance at `s` (already range-checked) from `self.sensitivity.dx`.
    fn propagate_to(&self, s: f64) -> CollocationCompliance {
        let mut cursor = Cursor::default();
        self.point(&mut cursor, s)
    }

    /// The compliance at `s`, advancing `cursor` over the full steps below s (restarting it from
    /// the base if it is already past them).
    fn point(&self, cursor: &mut Cursor, s: f64) -> CollocationCompliance {
        let t = &self.tables.intervals[0];
        let scheme = self.tables.scheme;
        let nu = scheme.points();
        // The full steps below s, as in `sample` (one interval: the local arc length is s).
        let at = self.tables.locate(s);
        let (full_steps, partial) = (at.boundary, at.partial);
        if cursor.steps_done > full_steps {
            *cursor = Cursor::default();
        }
        let mut y = [Twist::default(); MAX_POINTS];
        let mut dy = [[Twist::default(); MAX_POINTS]; 6];
        for j in cursor.steps_done..full_steps {
            let nn = self.x.len();
            for i in 0..nu {
                let w = t.y_row(j, i, nu);
                let a = combine(&self.x, 0, w);
                y[i] = Twist::new(a, Vector3::z() * t.linear_y[j * nu + i]);
                for (c, dyc) in dy.iter_mut().enumerate() {
                    let da = combine(&self.sensitivity.dx[c * nn..(c + 1) * nn], 0, w);
                    dyc[i] = Twist::new(da, Vector3::zeros());
                }
            }
            magnus_step_tangents(scheme, &y[..nu], &dy, &mut cursor.eps);
        }
        cursor.steps_done = full_steps;
        let mut eps = cursor.eps;
        let mut local = self.frames.poses()[full_steps];
        if partial {
            // Partial step [a, s]: X_k = h (u(q_k), e₃), Y = V⁻¹ X, δX_k = h (δu(q_k), 0).
            let a = t.grid.step_boundary(full_steps);
            let h = s - a;
            let mut x = [Twist::default(); MAX_POINTS];
            let mut dx = [[Twist::default(); MAX_POINTS]; 6];
            for k in 0..nu {
                let q = a + scheme.nodes[k] * h;
                let u = t.grid.interpolate_vector(q, |l| node_u(&self.x, l));
                x[k] = Twist::new(u * h, Vector3::z() * h);
                for (c, dxc) in dx.iter_mut().enumerate() {
                    let du = t.grid.interpolate_vector(q, |l| self.node_du(c, l));
                    dxc[k] = Twist::new(du * h, Vector3::zeros());
                }
            }
            scheme.change_of_basis(&x[..nu], &mut y[..nu]);
            for c in 0..6 {
                scheme.change_of_basis(&dx[c][..nu], &mut dy[c][..nu]);
            }
            local *= magnus_step_tangents(scheme, &y[..nu], &dy, &mut eps);
        }
        let g = self.rod.world_from_base() * local;
        let mut compliance = Matrix6::zeros();
        let mut position_compliance = Matrix3x6::zeros();
        for (c, e) in eps.iter().enumerate() {
            let col: Vector6<f64> = se3::adjoint_act(&g, e).to_linear_first();
            compliance.set_column(c, &col);
            position_compliance.set_column(c, &(g.rotation * e.linear));
        }
        CollocationCompliance {
            s,
            world_from_body: g,
            compliance,
            position_compliance,
        }
    }
}

/// A pass over the Magnus steps: the tangents ε after the first `steps_done` full steps.
#[derive(Clone, Copy, Default)]
struct Cursor {
    steps_done: usize,
    eps: Tangents,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::RodSolver;
    use crate::solver::collocation::MagnusOrder;

    #[test]
    fn psi_derivative_matches_finite_differences() {
        for order in [MagnusOrder::Four, MagnusOrder::Six] {
            let scheme = order.scheme();
            let nu = scheme.points();
            let y = [
                Twist::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(0.1, 0.0, 0.9)),
                Twist::new(Vector3::new(-0.1, 0.4, 0.2), Vector3::new(0.0, -0.3, 0.2)),
                Twist::new(Vector3::new(0.25, 0.1, -0.3), Vector3::new(0.2, 0.1, -0.1)),
            ];
            let dy = [
                Twist::new(Vector3::new(0.7, 0.1, -0.2), Vector3::new(-0.3, 0.5, 0.1)),
                Twist::new(Vector3::new(-0.4, 0.3, 0.6), Vector3::new(0.2, 0.2, -0.6)),
                Twist::new(Vector3::new(0.1, -0.8, 0.2), Vector3::new(0.4, -0.1, 0.3)),
            ];
            let h = 1e-6;
            let mut yp = y;
            let mut ym = y;
            for i in 0..nu {
                yp[i] = y[i] + dy[i].scale(h);
                ym[i] = y[i] - dy[i].scale(h);
            }
            let fd = (scheme.psi(&yp[..nu]) - scheme.psi(&ym[..nu])).scale(0.5 / h);
            let got = scheme.psi_derivative(&y[..nu], &dy[..nu]);
            let err = (fd.to_linear_first() - got.to_linear_first()).norm();
            assert!(err < 1e-9, "order {}: {err:.2e}", scheme.order);
            // The shared-bracket form gives the same Ψ and derivatives.
            let mut dirs = [[Twist::default(); MAX_POINTS]; 2];
            dirs[0][..nu].copy_from_slice(&dy[..nu]);
            dirs[1][..nu].copy_from_slice(&y[..nu]);
            let mut out = [Twist::default(); 2];
            let psi = scheme.psi_with_derivatives(&y[..nu], &dirs, &mut out);
            assert_eq!(psi, scheme.psi(&y[..nu]));
            assert_eq!(out[0], got);
            assert_eq!(out[1], scheme.psi_derivative(&y[..nu], &y[..nu]));
        }
    }

    #[test]
    fn unsolved_state_is_rejected() {
        let rod = crate::Rod::builder(
            0.2,
            crate::CrossSection::solid(1e-3).unwrap(),
            crate::Material::from_poisson(70e9, 0.3).unwrap(),
        )
        .build()
        .unwrap();
        let mut s = CollocationSolver::new(&rod, Default::default()).unwrap();
        let x = vec![1.0; s.unknowns().len()];
        s.set_unknowns(&x).unwrap();
        assert!(matches!(
            s.compliance(),
            Err(ComplianceError::NotASolution { .. })
        ));
        s.reset();
        assert!(s.compliance().is_ok());
        assert!(matches!(
            s.compliance_at(0.3),
            Err(ComplianceError::Model(
                ModelError::ArcLengthOutOfRange { .. }
            ))
        ));
    }
}
