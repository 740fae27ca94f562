//! The single Kirchhoff rod ([`Rod`]) in the general model form, with its base pose as the
//! actuator.
//!
//! * states `y = u` (body-frame curvature, 3), all unknown at the base: `y_u = u(0)`;
//! * body twist `ξ = [v; ω] = [e₃; u]`;
//! * `f = u′ = −K⁻¹ ( û K (u − u*) + ê₃ Rᵀ n(s) )`, `n(s) = F + f_d (L − s)`;
//! * actuators `q = [v; ω]` (6), a world-frame twist that moves the base:
//!   `H(q) = (exp(ω̂) R_b, exp(ω̂) p_b + v)` — rotate about the world origin, then translate — so
//!   at `q = 0` the columns of `J^s` are the spatial twists produced by a world-frame base twist,
//!   and `(∂H/∂q H⁻¹)^∨ = [[I, v̂ J_l(ω)], [0, J_l(ω)]]` exactly (`J_l` the SO(3) left Jacobian);
//! * `b = u(L) − u* − K⁻¹ R(L)ᵀ l` (the tip moment condition), m = 3.
//!
//! Partials (spatial pose perturbation `R ↦ (I + δω̂) R`, so `δ(Rᵀ a) = Rᵀ â δω`):
//! `∂f/∂u = −K⁻¹ (û K − (K(u − u*))^)`, `∂f/∂g = [0 | −K⁻¹ ê₃ Rᵀ n̂]`,
//! `∂f/∂F = −K⁻¹ ê₃ Rᵀ`, `∂b/∂u = I`, `∂b/∂g = [0 | −K⁻¹ Rᵀ l̂]`, `∂b/∂l = −K⁻¹ Rᵀ`.
//!
//! `f`, `b` and `∂f/∂u` are the shooting solver's equations
//! ([`crate::solver::shooting`]'s `RodEquations`, taken in the world frame): one set of rod
//! equations for the shooting pass, the stability pass and this model form. The shooting
//! solver's own pass (fixed-size, with the unknowns' sensitivities only) is the rod's forward
//! engine — 1.5–2.7 times the rate of this form's general pass on the collocation paper's set —;
//! this form is what derivative propagation and the finite-difference methods need for `J`
//! and `C` (the actuator and wrench columns).

use super::model::{BasePartials, Partials, Point, RobotModel};
use super::{JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver};
use crate::solver::RodSolver;
use crate::solver::shooting::variational::RodEquations;
use crate::solver::shooting::{ShootingOptions, ShootingSolver};
use crate::{ModelError, Rod, SolveError, Wrench};
use cosserat_lie::{Twist, so3};
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Translation3, Vector3};

/// The rod as a [`RobotModel`] (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct RodModel {
    rod: Rod,
}

impl RodModel {
    /// The model of `rod`.
    pub fn new(rod: Rod) -> Self {
        Self { rod }
    }

    /// The rod.
    pub fn rod(&self) -> &Rod {
        &self.rod
    }

    fn k_inv(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.rod.stiffness().map(|k| 1.0 / k))
    }
}

fn vec3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

fn set_block(m: &mut DMatrix<f64>, r0: usize, c0: usize, b: &Matrix3<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            m[(r0 + i, c0 + j)] = b[(i, j)];
        }
    }
}

impl RobotModel for RodModel {
    fn state_dim(&self) -> usize {
        3
    }

    fn unknown_dim(&self) -> usize {
        3
    }

    fn actuator_dim(&self) -> usize {
        6
    }

    fn breakpoints(&self, _actuators: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError> {
        out.clear();
        out.extend_from_slice(&[0.0, self.rod.length()]);
        Ok(())
    }

    fn body_twist(&self, _segment: usize, state: &[f64]) -> Twist {
        Twist::new(vec3(state), Vector3::z())
    }

    fn body_twist_jacobian(&self, _segment: usize, _state: &[f64], out: &mut DMatrix<f64>) {
        for i in 0..3 {
            out[(3 + i, i)] = 1.0;
        }
    }

    fn base_pose(&self, _u: &[f64], q: &[f64], _w: &Wrench) -> IsometryMatrix3<f64> {
        let v = vec3(&q[..3]);
        let rot = so3::exp(&vec3(&q[3..6]));
        let b = self.rod.world_from_base();
        IsometryMatrix3::from_parts(
            Translation3::from(rot * b.translation.vector + v),
            rot * b.rotation,
        )
    }

    fn base_state(&self, unknowns: &[f64], _q: &[f64], _w: &Wrench, out: &mut [f64]) {
        out.copy_from_slice(unknowns);
    }

    fn base_partials(&self, _u: &[f64], q: &[f64], _w: &Wrench, out: &mut BasePartials) {
        let jl = so3::left_jacobian(&vec3(&q[3..6]));
        let vj = so3::hat(&vec3(&q[..3])) * jl;
        set_block(&mut out.pose_wrt_actuators, 0, 0, &Matrix3::identity());
        set_block(&mut out.pose_wrt_actuators, 0, 3, &vj);
        set_block(&mut out.pose_wrt_actuators, 3, 3, &jl);
        set_block(&mut out.state_wrt_unknowns, 0, 0, &Matrix3::identity());
    }

    fn distributed_force(&self, _at: &Point<'_>) -> Vector3<f64> {
        self.rod.distributed_force()
    }

    /// The tip force enters f; the tip moment enters the distal condition only.
    fn wrench_enters_ivp(&self) -> [bool; 6] {
        [true, true, true, false, false, false]
    }

    fn derivative(&self, at: &Point<'_>, out: &mut [f64]) {
        let eq = RodEquations::in_world(&self.rod, at.wrench);
        let (du, _, _) =
            eq.curvature_rate(at.s, at.world_from_body.rotation.matrix(), &vec3(at.state));
        out.copy_from_slice(du.as_slice());
    }

    fn derivative_partials(&self, at: &Point<'_>, out: &mut Partials) {
        // Written out entry by entry (K diagonal, ê₃ a row swap) — this runs at every stage of
        // derivative propagation.
        let eq = RodEquations::in_world(&self.rod, at.wrench);
        let u = vec3(at.state);
        let k = eq.stiffness;
        let r = at.world_from_body.rotation.matrix();
        let m = k.component_mul(&(u - eq.precurvature));
        let n = eq.internal_force(at.s);
        // ∂f/∂u = −K⁻¹ (û K − m̂)
        let uk = eq.stiffness_coupling(&u, &m);
        for i in 0..3 {
            for j in 0..3 {
                out.wrt_state[(i, j)] = -uk[(i, j)] / k[i];
            }
        }
        // ∂f/∂F = −K⁻¹ ê₃ Rᵀ: rows (R e₂)ᵀ/k₁, −(R e₁)ᵀ/k₂, 0; ∂f/∂ω = (∂f/∂F) n̂, row-wise
        // `a n̂ = (a × n)ᵀ`.
        let row0 = r.column(1).into_owned() / k[0];
        let row1 = -r.column(0).into_owned() / k[1];
        let g0 = row0.cross(&n);
        let g1 = row1.cross(&n);
        for j in 0..3 {
            out.wrt_wrench[(0, j)] = row0[j];
            out.wrt_wrench[(1, j)] = row1[j];
            out.wrt_pose[(0, 3 + j)] = g0[j];
            out.wrt_pose[(1, 3 + j)] = g1[j];
        }
    }

    fn residual(&self, at: &Point<'_>, out: &mut [f64]) {
        let eq = RodEquations::in_world(&self.rod, at.wrench);
        let u_tip = eq.tip_curvature(at.world_from_body.rotation.matrix());
        out.copy_from_slice((vec3(at.state) - u_tip).as_slice());
    }

    fn residual_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let k_inv = self.k_inv();
        let rt = at.world_from_body.rotation.matrix().transpose();
        set_block(&mut out.wrt_state, 0, 0, &Matrix3::identity());
        set_block(
            &mut out.wrt_pose,
            0,
            3,
            &(-k_inv * rt * so3::hat(&at.wrench.moment)),
        );
        set_block(&mut out.wrt_wrench, 0, 3, &(-k_inv * rt));
    }

    fn state_scales(&self, out: &mut [f64]) {
        // Curvatures on the rod's inverse length, as the shooting solver's norm.
        out.fill(1.0 / self.rod.length());
    }

    fn unknown_scales(&self, out: &mut [f64]) {
        out.fill(1.0 / self.rod.length());
    }

    fn actuator_scales(&self, out: &mut [f64]) {
        let l = self.rod.length();
        out.copy_from_slice(&[l, l, l, 1.0, 1.0, 1.0]);
    }

    fn wrench_scales(&self) -> [f64; 6] {
        let l = self.rod.length();
        let ei = self.rod.stiffness().x;
        let f = ei / (l * l);
        let m = ei / l;
        [f, f, f, m, m, m]
    }
}

/// The tip (and [`JacobianOptions::arc_lengths`]) Jacobian with respect to a world-frame twist
/// of the base (`q = 0`) and the compliance with respect to the world-frame tip wrench, at the
/// BVP solution for `wrench`, by `method`. The BVP is first solved by the shooting solver
/// ([`crate::solver::shooting::ShootingSolver`], default options), whose load stepping keeps it on
/// the equilibrium branch connected to the unloaded rod (a single Newton solve from the straight
/// rod can land on another branch: under the collocation paper's 80° load it converges to a
/// looped shape); its base curvature seeds this BVP solve.
///
/// This is what the collocation solver's implicit-function-theorem compliance is compared
/// with: `result.tip.compliance` (rows `[v; ω]`, columns `f_x … l_z`).
pub fn rod_compliance(
    rod: &Rod,
    wrench: &Wrench,
    method: JacobianMethod,
    options: &JacobianOptions,
) -> Result<JacobianResult, SolveError> {
    let mut shooting = ShootingSolver::new(rod, ShootingOptions::default())?;
    shooting.solve_from_straight(wrench)?;
    let model = RodModel::new(rod.clone());
    let mut solver = JacobianSolver::new(&model, options.clone())?;
    solver.set_unknowns(shooting.unknowns())?;
    solver.compute(method, &[0.0; 6], wrench)
}

/// The elastic-stability test ([`super::stability`]) of any rod solver's solution: the rod's
/// shooting unknowns `u(0)` seeded with the solution's base curvature, and the rod's own pass
/// with their sensitivities along s (`jacobian/rod_pass.rs`): a coarse pass (RKMK4, `L / 8`)
/// whose verdict stands when it is clear (no conjugate point, `det B_u(s) / det B_u(0) ≥ 0.55`
/// all along, its steps resolving the Jacobi fields), else a fine pass (RKMK4 at `L / 64`, the
/// general pass's grid, its margin within ~1e-7 of that pass's). After a shooting solve the
/// Newton's last pass, which integrated the same sensitivities, takes the coarse pass's place
/// ([`RodSolver::stability_record`]; by the same rule, and the coarse pass where its steps do
/// not resolve the fields). So the margin is resolved to ~1e-7 wherever it is below 0.55, and
/// to ~1e-2 above. Allocation-free.
///
/// ```
/// use cosserat::jacobian::{RodModel, RodStability};
/// use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
/// use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
/// use nalgebra::Vector3;
///
/// let rod = Rod::builder(0.2, CrossSection::solid(1e-3)?, Material::from_poisson(70e9, 0.3)?).build()?;
/// let model = RodModel::new(rod.clone());
/// let mut test = RodStability::new(&model)?;
/// let mut solver = CollocationSolver::new(&rod, CollocationOptions::default())?;
/// // Pulled sideways: stable.
/// let w = Wrench::new(Vector3::new(0.5, 0.0, 0.0), Vector3::zeros());
/// solver.solve(&w)?;
/// assert!(test.test(&solver, &w)?.stable);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct RodStability<'m> {
    model: &'m RodModel,
    pass: super::rod_pass::RodConjugatePass,
}

impl<'m> RodStability<'m> {
    /// The test for `model`'s rod.
    pub fn new(model: &'m RodModel) -> Result<Self, ModelError> {
        Ok(Self {
            model,
            pass: super::rod_pass::RodConjugatePass::default(),
        })
    }

    /// The stability of `rod_solver`'s current solution under `wrench` (the load it was solved
    /// for; a world-frame tip moment makes the loads non-conservative, see
    /// [`super::Stability::conservative`]). From the solver's record of its last pass where it
    /// has one for this state, this load and this model's rod ([`RodSolver::stability_record`]),
    /// else from [`Self::test_unknowns`] at the solution's base curvature.
    pub fn test(
        &mut self,
        rod_solver: &dyn RodSolver,
        wrench: &Wrench,
    ) -> Result<super::Stability, SolveError> {
        if let Some(record) = rod_solver.stability_record()
            && let Some(u0) = record.0.unknowns_for(wrench)
            && rod_solver.rod() == self.model.rod()
        {
            wrench.validate()?;
            return self
                .pass
                .test_recorded(self.model.rod(), wrench, record.0)
                .map_err(|e| SolveError::integration(e, u0.as_slice()));
        }
        let u0 = rod_solver.sample(0.0)?.curvature;
        self.test_unknowns(&u0, wrench)
    }

    /// The stability of the rod's equilibrium under `wrench` whose base curvature is `u0`
    /// (the shooting unknowns).
    pub fn test_unknowns(
        &mut self,
        u0: &Vector3<f64>,
        wrench: &Wrench,
    ) -> Result<super::Stability, SolveError> {
        wrench.validate()?;
        crate::solver::check_unknowns(u0.as_slice(), 3, "u(0), 3 values")?;
        self.pass
            .test(self.model.rod(), wrench, u0)
            .map_err(|e| SolveError::integration(e, u0.as_slice()))
    }

    /// How many tests so far needed the fine pass (the coarse verdict was not clear).
    pub fn fine_passes(&self) -> usize {
        self.pass.fine_passes
    }
}
