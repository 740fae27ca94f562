//! A warm solve allocates nothing: a counting global allocator in this test binary records every
//! allocation made while warm-started solves run, for each solver and integrator.

use cosserat::fixtures::{CTR_TRAJECTORY_CENTRE, combined_wrench, ctr_trajectory, paper_rod};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{RodSolver, Wrench};

mod counting_alloc;

use counting_alloc::allocations;

fn allocations_during(solver: &mut dyn RodSolver, loads: &[Wrench]) -> usize {
    let before = allocations();
    for w in loads {
        let stats = solver.solve(w).expect("warm solve converges");
        assert!(stats.iterations <= 6);
    }
    allocations() - before
}

fn sequence() -> Vec<Wrench> {
    let w = combined_wrench();
    (0..20).map(|k| w.scaled(0.9 + 0.01 * k as f64)).collect()
}

#[test]
fn warm_collocation_solves_allocate_nothing() {
    let rod = paper_rod();
    for (nodes, magnus_order) in [(6, MagnusOrder::Four), (10, MagnusOrder::Six)] {
        let options = CollocationOptions {
            nodes,
            magnus_order,
            ..CollocationOptions::default()
        };
        let mut solver = CollocationSolver::new(&rod, options).unwrap();
        solver.solve(&combined_wrench().scaled(0.9)).unwrap();
        let n = allocations_during(&mut solver, &sequence());
        assert_eq!(
            n, 0,
            "collocation n = {nodes}: {n} allocations in 20 warm solves"
        );
    }
}

#[test]
fn warm_shooting_solves_allocate_nothing() {
    let rod = paper_rod();
    for integrator in [
        IntegratorKind::Rk4 { steps: 50 },
        IntegratorKind::AdamsBashforth4 { steps: 50 },
        IntegratorKind::DormandPrince45 { tolerance: 1e-8 },
    ] {
        let mut solver =
            ShootingSolver::new(&rod, ShootingOptions::with_integrator(integrator)).unwrap();
        solver.solve(&combined_wrench().scaled(0.9)).unwrap();
        let n = allocations_during(&mut solver, &sequence());
        assert_eq!(
            n, 0,
            "shooting {integrator:?}: {n} allocations in 20 warm solves"
        );
    }
}

/// The concentric-tube robot's warm solves and solve + J + C (derivative propagation) along a
/// trajectory, into the previous result, at the Jacobian paper's setting and with the adaptive
/// integrator.
#[test]
fn warm_ctr_solves_and_computes_allocate_nothing() {
    use cosserat::ctr::{CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolution, CtrSolver};
    use cosserat::jacobian::{Integrator, JacobianMethod};
    let model = CtrModel::new(CtrRobot::table1());
    let w = Wrench::new(
        nalgebra::Vector3::new(0.0, 0.0, -0.4),
        nalgebra::Vector3::zeros(),
    );
    for integrator in [
        Integrator::AdamsBashforth4 { step: 0.01 },
        Integrator::adaptive(1e-10, 1e-10),
    ] {
        let mut solver = CtrSolver::new(&model, CtrOptions::paper(integrator)).unwrap();
        let (mut solution, mut full) = (CtrSolution::empty(), CtrJacobians::empty());
        let mut q = [0.0; 6];
        let mut step = |k: usize| {
            ctr_trajectory(&CTR_TRAJECTORY_CENTRE, 1e-3, k, &mut q);
            solver.solve_into(&q, &w, &mut solution).unwrap();
            solver
                .compute_into(JacobianMethod::DerivativePropagation, &q, &w, &mut full)
                .unwrap();
        };
        // Warm-up: the buffers take their shapes, the predictors their history.
        (0..10).for_each(&mut step);
        let before = allocations();
        (10..30).for_each(&mut step);
        let n = allocations() - before;
        assert_eq!(
            n,
            0,
            "{}: {n} allocations in 40 warm CTR calls",
            integrator.name()
        );
        assert_eq!(solution.stable(), Some(true));
    }
}

#[test]
fn the_counter_counts() {
    let before = allocations();
    let v = std::hint::black_box(vec![1.0f64; 16]);
    assert!(allocations() > before);
    drop(v);
}

#[test]
fn rod_stability_tests_allocate_nothing() {
    use cosserat::jacobian::{RodModel, RodStability};
    let rod = paper_rod();
    let model = RodModel::new(rod.clone());
    let mut test = RodStability::new(&model).unwrap();
    let mut solver = CollocationSolver::new(&rod, CollocationOptions::default()).unwrap();
    // Clear (the coarse pass decides), and a load whose margin dips below the track's dip level
    // (the fine pass with its path test for hidden conjugate points decides).
    let near = Wrench::new(
        nalgebra::Vector3::new(1.0, -1.0, -1.0),
        nalgebra::Vector3::new(0.0, -0.5, -0.5),
    );
    let loads = [combined_wrench(), near];
    for w in &loads {
        solver.solve(w).unwrap();
        test.test(&solver, w).unwrap();
    }
    let fine_before = test.fine_passes();
    let mut verdicts = Vec::with_capacity(loads.len());
    let before = allocations();
    for w in &loads {
        solver.solve(w).unwrap();
        verdicts.push(test.test(&solver, w).unwrap().stable);
    }
    let n = allocations() - before;
    assert_eq!(n, 0, "{n} allocations in {} stability tests", loads.len());
    assert_eq!(verdicts, [true, true]);
    assert_eq!(test.fine_passes() - fine_before, 1);
}
