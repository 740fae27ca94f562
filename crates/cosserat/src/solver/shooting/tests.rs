//! Unit tests of the shooting solver's internals: the variational Jacobian against central
//! finite differences of the residual.

use super::*;
use crate::{CrossSection, Material};
use variational::{JACOBI_DIM, STATE_DIM};

/// A small deterministic generator (64-bit LCG) for reproducible "random" test states.
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(), self.uniform(), self.uniform()) * scale
    }
}

fn paper_rod(precurvature: Vector3<f64>, distributed: Vector3<f64>) -> Rod {
    Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(precurvature)
    .distributed_force(distributed)
    .base_pose(IsometryMatrix3::new(
        Vector3::new(0.1, -0.2, 0.3),
        Vector3::new(0.3, -0.5, 0.8),
    ))
    .build()
    .unwrap()
}

/// Central differences of the residual, step `h` per unknown.
fn fd_jacobian(solver: &mut ShootingSolver, w: &Wrench, u0: &Vector3<f64>, h: f64) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for k in 0..3 {
        let mut up = *u0;
        let mut um = *u0;
        up[k] += h;
        um[k] -= h;
        let rp = solver.residual_and_jacobian(w, &up).unwrap().0;
        let rm = solver.residual_and_jacobian(w, &um).unwrap().0;
        j.set_column(k, &((rp - rm) / (2.0 * h)));
    }
    j
}

#[test]
fn variational_jacobian_matches_central_differences() {
    let mut rng = Lcg(7);
    let fine = ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 200 });
    for case in 0..6 {
        let (u_star, f_d) = match case % 3 {
            0 => (Vector3::zeros(), Vector3::zeros()),
            1 => (rng.vector(8.0), Vector3::zeros()),
            _ => (rng.vector(8.0), rng.vector(5.0)),
        };
        let rod = paper_rod(u_star, f_d);
        let w = Wrench::new(rng.vector(1.0), rng.vector(0.3));
        let u0 = rng.vector(15.0);
        for options in [
            fine,
            ShootingOptions::default(),
            ShootingOptions::with_integrator(IntegratorKind::AdamsBashforth4 { steps: 200 }),
        ] {
            let mut solver = ShootingSolver::new(&rod, options).unwrap();
            let (_, jac) = solver.residual_and_jacobian(&w, &u0).unwrap();
            // Finite differences always on the fine fixed grid, whose residual is smooth in u0.
            let mut fd_solver = ShootingSolver::new(&rod, fine).unwrap();
            let fd = fd_jacobian(&mut fd_solver, &w, &u0, 1e-4);
            let err = (jac - fd).norm() / fd.norm();
            assert!(
                err < 1e-6,
                "case {case} {:?}: relative error {err:e}\n{jac}\n{fd}",
                options.integrator
            );
        }
    }
}

#[test]
fn residual_is_zero_for_the_unloaded_rod() {
    let u_star = Vector3::new(3.0, -2.0, 1.0);
    let rod = paper_rod(u_star, Vector3::zeros());
    let mut solver = ShootingSolver::new(&rod, ShootingOptions::default()).unwrap();
    let (r, _) = solver
        .residual_and_jacobian(&Wrench::zero(), &u_star)
        .unwrap();
    assert!(r.norm() < 1e-13, "{r}");
}

#[test]
fn tip_sensitivities_match_central_differences() {
    let mut rng = Lcg(11);
    let rod = paper_rod(rng.vector(6.0), rng.vector(3.0));
    let fine = ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 200 });
    let mut s = ShootingSolver::new(&rod, fine).unwrap();
    let w = Wrench::new(rng.vector(1.0), rng.vector(0.3));
    s.solve(&w).unwrap();
    let x0 = Vector3::from_column_slice(s.unknowns());
    let sens = s.tip_sensitivities().unwrap();
    let tip0 = s.world_from_tip();
    let h = 1e-4;
    for k in 0..3 {
        let mut tips = [tip0; 2];
        for (i, sign) in [1.0, -1.0].into_iter().enumerate() {
            let mut x = x0;
            x[k] += sign * h;
            s.set_unknowns(x.as_slice()).unwrap();
            tips[i] = s.world_from_tip();
        }
        let dp = (tips[0].translation.vector - tips[1].translation.vector) / (2.0 * h);
        // Body-frame rotation derivative: (R₀ᵀ (R₊ − R₋) / 2h)^∨.
        let dr = tip0.rotation.matrix().transpose()
            * (tips[0].rotation.matrix() - tips[1].rotation.matrix())
            / (2.0 * h);
        let dtheta = cosserat_lie::so3::vee(&dr);
        let ep = (dp - sens.position_in_world.column(k)).norm() / sens.position_in_world.norm();
        let et = (dtheta - sens.rotation_in_body.column(k)).norm() / sens.rotation_in_body.norm();
        assert!(ep < 1e-6 && et < 1e-6, "column {k}: {ep:e} {et:e}");
    }
}

/// The passes' vector parts are prefixes of one state (`variational`): a plain pass, a Newton
/// pass (`Θ`, `U`) and a full one (`P` too) take the same steps and agree bit for bit on what
/// they share — the sensitivities never feed back into `(u, p)`, nor `P` into `Θ`, `U`.
#[test]
fn the_three_passes_agree_bit_for_bit_on_their_common_prefix() {
    let mut rng = Lcg(5);
    let rod = paper_rod(rng.vector(6.0), rng.vector(3.0));
    let w = Wrench::new(rng.vector(1.0), rng.vector(0.3));
    let u0 = rng.vector(10.0);
    for kind in [
        IntegratorKind::DormandPrince45 { tolerance: 1e-8 },
        IntegratorKind::Rk4 { steps: 50 },
        IntegratorKind::AdamsBashforth4 { steps: 50 },
    ] {
        let eq = RodEquations::new(&rod, &w);
        let mut ws = IntegratorWorkspace::new(VECTOR_DIM);
        let mut tip = |sens| tip_state(&mut ws, &eq, &kind, &u0, sens, None).unwrap();
        let (plain, jacobi, all) = (
            tip(Sensitivities::None),
            tip(Sensitivities::Jacobi),
            tip(Sensitivities::All),
        );
        assert_eq!(plain.r, jacobi.r, "{kind:?}");
        assert_eq!(jacobi.r, all.r, "{kind:?}");
        assert_eq!(plain.y[..STATE_DIM], all.y[..STATE_DIM], "{kind:?}");
        assert_eq!(jacobi.y[..JACOBI_DIM], all.y[..JACOBI_DIM], "{kind:?}");
    }
}
