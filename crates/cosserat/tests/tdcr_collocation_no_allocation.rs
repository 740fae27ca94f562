//! A warm solve of the TDCR collocation solver allocates nothing: a counting global allocator
//! in this test binary records every allocation made while it runs (with and without a tip
//! force, so several Newton iterations run too).

use cosserat::Wrench;
use cosserat::solver::collocation::MagnusOrder;
use cosserat::tdcr::collocation::{
    TdcrCollocationOptions, TdcrCollocationSolution, TdcrCollocationSolver,
};
use cosserat::tdcr::{RodKind, TdcrModel, TendonRobot};
use nalgebra::Vector3;

mod counting_alloc;

use counting_alloc::allocations;

#[test]
fn warm_collocation_solves_allocate_nothing() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        for force in [Vector3::zeros(), Vector3::new(0.2, -0.1, 0.0)] {
            let w = Wrench::new(force, Vector3::zeros());
            let options = TdcrCollocationOptions {
                magnus_order: order,
                ..Default::default()
            };
            let mut solver = TdcrCollocationSolver::new(&model, options).unwrap();
            let mut out = TdcrCollocationSolution::empty();
            solver
                .solve_into(&[5.0, 1.0, 0.0, 2.0, 3.0, 0.0], &w, &mut out)
                .unwrap();
            let before = allocations();
            let mut iterations = 0;
            for k in 0..50 {
                let t = 0.05 * k as f64;
                let tau = [5.0 + t.sin(), 1.0, 0.5 * t, 2.0, 3.0 + t.cos(), 0.0];
                solver.solve_into(&tau, &w, &mut out).unwrap();
                assert!(!out.cold);
                iterations += out.iterations;
            }
            let n = allocations() - before;
            assert_eq!(
                n, 0,
                "{order:?}, force {force:?}: {n} allocations in 50 warm solves"
            );
            assert!(iterations >= 50, "every warm solve takes a Newton step");
        }
    }
}
