//! A warm TDCR solve and a warm compute by derivative propagation allocate nothing: a counting
//! global allocator in this test binary records every allocation made while they run (with
//! and without a tip force, so Newton iterations run too).

use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot};
use nalgebra::Vector3;

mod counting_alloc;

use counting_alloc::allocations;

fn tensions(k: usize) -> [f64; 6] {
    let t = 0.02 * k as f64;
    [5.0 + t.sin(), 1.0, 0.5 * t, 2.0, 3.0 + t.cos(), 0.0]
}

#[test]
fn warm_solves_and_computes_allocate_nothing() {
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(TendonRobot::benchmark(), kind);
        for integrator in [
            Integrator::Rk45 { step: 5e-3 },
            Integrator::AdamsBashforth4 { step: 5e-3 },
        ] {
            for force in [Vector3::zeros(), Vector3::new(0.1, -0.05, 0.0)] {
                let w = Wrench::new(force, Vector3::zeros());
                let options = TdcrOptions {
                    integrator,
                    ..TdcrOptions::default()
                };
                let mut solver = TdcrSolver::new(&model, options).unwrap();
                let mut sol = TdcrSolution::empty();
                let mut jac = TdcrJacobians::empty();
                // Shape the buffers (first calls may allocate).
                for k in 0..3 {
                    solver.solve_into(&tensions(k), &w, &mut sol).unwrap();
                    solver
                        .compute_into(
                            JacobianMethod::DerivativePropagation,
                            &tensions(k),
                            &w,
                            &mut jac,
                        )
                        .unwrap();
                }
                let before = allocations();
                let mut iterations = 0;
                for k in 3..23 {
                    solver.solve_into(&tensions(k), &w, &mut sol).unwrap();
                    iterations += sol.iterations;
                    solver
                        .compute_into(
                            JacobianMethod::DerivativePropagation,
                            &tensions(k),
                            &w,
                            &mut jac,
                        )
                        .unwrap();
                }
                let n = allocations() - before;
                assert_eq!(
                    n, 0,
                    "{kind:?} {integrator:?} f = {force:?}: {n} allocations"
                );
                assert!(force == Vector3::zeros() || iterations > 0);
            }
        }
    }
}
