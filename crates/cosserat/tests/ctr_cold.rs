//! Cold CTR solves: the quasi-static path from the aligned, unloaded robot returns a stable
//! equilibrium, reports snap-throughs, goes the short way round, and lets a saved solution's
//! unknowns pick the branch.

use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver, SplitMix64, random_configurations};
use cosserat::jacobian::{Integrator, JacobianMethod};
use nalgebra::Vector3;
use std::f64::consts::PI;

fn down() -> Wrench {
    Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros())
}

fn options() -> CtrOptions {
    CtrOptions {
        integrator: Integrator::adaptive(1e-10, 1e-10),
        ..CtrOptions::default()
    }
}

/// A stable configuration under 0.4 N along −z on which the former cold solve (Newton from the
/// straight guess with wrench ramps) crawled for ~40 s and failed: the path snaps once in the
/// rotations and ends on a stable equilibrium.
#[test]
fn the_reported_failure_converges_on_a_stable_equilibrium_after_a_snap() {
    let model = CtrModel::new(CtrRobot::table1());
    let mut solver = CtrSolver::new(&model, options()).unwrap();
    let q = [-2.9025, 2.3639, -0.2028, -0.23054, -0.18080, -0.045236];
    let r = solver
        .compute(JacobianMethod::DerivativePropagation, &q, &down())
        .unwrap();
    assert!(r.solution.report.termination.converged());
    assert_eq!(
        r.solution.stable(),
        Some(true),
        "{:?}",
        r.solution.stability
    );
    let t = r.solution.snapped.expect("the path crosses a fold");
    assert!(t > 0.0 && t <= 1.0, "snapped at {t}: in the rotations");
    // A saved solution's unknowns give the same equilibrium warm, without iterations.
    let mut again = CtrSolver::new(&model, options()).unwrap();
    again.set_unknowns(&r.solution.unknowns).unwrap();
    let w = again.solve(&q, &down()).unwrap();
    assert_eq!(w.report.iterations, 0);
    assert!(w.snapped.is_none());
    let d =
        (w.world_from_tip.translation.vector - r.solution.world_from_tip.translation.vector).norm();
    assert!(d < 1e-9, "{d:e}");
}

#[test]
fn cold_solves_of_random_configurations_converge_on_stable_equilibria() {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let mut solver = CtrSolver::new(&model, options()).unwrap();
    let mut rng = SplitMix64::new(11);
    for q in random_configurations(&robot, 12, &mut rng) {
        for w in [Wrench::zero(), down()] {
            solver.reset();
            let r = solver.solve(&q, &w).unwrap();
            assert!(r.report.termination.converged());
            let s = r.stability.unwrap();
            assert!(s.stable, "q = {q:?}, w = {w:?}: {s:?}");
        }
    }
}

#[test]
fn relative_rotations_go_the_short_way() {
    let model = CtrModel::new(CtrRobot::table1());
    let mut solver = CtrSolver::new(&model, options()).unwrap();
    let q = [0.4, 0.4 + 1.5 * PI, 0.4 - 0.5 * PI, -0.25, -0.15, -0.05];
    let short = [0.4, 0.4 - 0.5 * PI, 0.4 - 0.5 * PI, -0.25, -0.15, -0.05];
    let a = solver.solve(&q, &down()).unwrap();
    solver.reset();
    let b = solver.solve(&short, &down()).unwrap();
    let d = (a.world_from_tip.translation.vector - b.world_from_tip.translation.vector).norm();
    assert!(d < 1e-9, "{d:e}");
}
