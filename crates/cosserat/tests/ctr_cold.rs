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
    // A saved solution's unknowns give the same equilibrium warm, without a path. (At most one
    // iteration: the compute's pass carries the sensitivities in its adaptive error norm, so a
    // plain pass at the same unknowns takes other steps and its residual differs by the
    // integration error, which may exceed the 1e-12 Newton tolerance.)
    let mut again = CtrSolver::new(&model, options()).unwrap();
    again.set_unknowns(&r.solution.unknowns).unwrap();
    let w = again.solve(&q, &down()).unwrap();
    assert!(w.report.iterations <= 1, "{:?}", w.report);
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

/// A warm trajectory that rotates one tube of a bistable two-tube robot (both tubes curved over
/// their whole length, L√c = 1.4 × π/2: past the snapping threshold) through a full turn: the
/// robot snaps once past α = π. Every solve must come back on a stable equilibrium, the snap
/// must be reported at the step where it happens, and the state after it must be the one the
/// cold path finds there (the untwisted branch is unique away from α = π).
#[test]
fn a_warm_trajectory_through_a_snap_lands_on_the_stable_branch() {
    use cosserat::ctr::Tube;
    use std::f64::consts::PI;
    let tube = |length: f64, od: f64, id: f64, curvature: f64| Tube {
        inner_diameter: id,
        outer_diameter: od,
        straight_length: 0.0,
        curved_length: length,
        curvature,
        youngs_modulus: 60e9,
        shear_modulus: 60e9 / (2.0 * 1.33),
    };
    let (od1, id1, od2, id2) = (1.0e-3, 0.8e-3, 1.4e-3, 1.2e-3);
    let (k1, k2) = (12.0, 9.0);
    let probe = [tube(1.0, od1, id1, k1), tube(1.0, od2, id2, k2)];
    let (ei1, ei2) = (probe[0].bending_stiffness(), probe[1].bending_stiffness());
    let (j1, j2) = (
        probe[0].torsional_stiffness(),
        probe[1].torsional_stiffness(),
    );
    let c = k1 * k2 * (ei1 * ei2 / (ei1 + ei2)) * (1.0 / j1 + 1.0 / j2);
    let length = 1.4 * 0.5 * PI / c.sqrt();
    let robot =
        CtrRobot::new(vec![tube(length, od1, id1, k1), tube(length, od2, id2, k2)]).unwrap();
    let model = CtrModel::new(robot);
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    let mut cold = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    let steps = 200;
    let mut snaps = Vec::new();
    for k in 0..=steps {
        let alpha = 2.0 * PI * k as f64 / steps as f64;
        let q = [0.0, alpha, 0.0, 0.0];
        let r = solver
            .solve(&q, &Wrench::zero())
            .unwrap_or_else(|e| panic!("step {k}, α = {alpha}: {e}"));
        assert_eq!(
            r.stable(),
            Some(true),
            "step {k}, α = {alpha}: {:?}",
            r.stability
        );
        if let Some(t) = r.snapped {
            assert!(t > 0.0 && t <= 1.0, "step {k}: snapped at {t}");
            snaps.push(k);
        }
        // Away from α = π the stable equilibrium is unique up to the winding: the tip agrees
        // with the cold solve's.
        if (alpha - PI).abs() > 0.6 {
            let c = cold.solve_from_straight(&q, &Wrench::zero()).unwrap();
            let d =
                (c.world_from_tip.translation.vector - r.world_from_tip.translation.vector).norm();
            assert!(
                d < 1e-6,
                "step {k}, α = {alpha}: {d:e} m from the cold solve"
            );
        }
    }
    assert_eq!(snaps.len(), 1, "snaps at steps {snaps:?}");
    assert!(snaps[0] > steps / 2, "snapped at step {} (α ≤ π)", snaps[0]);
}
