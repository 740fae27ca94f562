//! The types every robot shares (`cosserat::robot`): `CtrOptions` and `TdcrOptions` are one
//! `RobotOptions` with each robot's defaults, and both solvers fill every field of the one
//! `RobotSolution`.

use cosserat::Wrench;
use cosserat::ctr::{Ctr, CtrModel, CtrOptions, CtrRobot, CtrSolution, CtrSolver};
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::robot::{RobotJacobians, RobotOptions, RobotSolution};
use cosserat::tdcr::{
    RodKind, Tdcr, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot,
};
use nalgebra::Vector3;
use std::marker::PhantomData;

/// The defaults are each robot's as they were before the types were shared.
#[test]
fn each_robot_keeps_its_defaults() {
    let c = CtrOptions::default();
    assert_eq!(c.integrator, Integrator::adaptive(1e-10, 1e-10));
    assert_eq!(c.newton.residual_tolerance, 1e-12);
    assert!(c.stability_check && c.fast_forward && c.arc_lengths.is_empty());
    assert_eq!(
        (CtrOptions::DEFAULT_TOLERANCE, CtrOptions::DEFAULT_STEP),
        (1e-10, 0.01)
    );
    assert_eq!(
        CtrOptions::paper(c.integrator).newton.residual_tolerance,
        1e-9
    );
    assert_eq!(CtrOptions::reference().newton.residual_tolerance, 1e-11);

    let t = TdcrOptions::default();
    assert_eq!(t.integrator, Integrator::Rk45 { step: 0.04 });
    assert_eq!(TdcrOptions::DEFAULT_STEP, 0.04);
    let n = t.newton;
    assert_eq!(
        (n.residual_tolerance, n.max_iterations, n.max_step),
        (1e-8, 30, 2.0)
    );
    assert_eq!(t.min_continuation_step, 1.0 / 256.0);
    assert_eq!(CtrOptions::default().min_continuation_step, 1.0 / 256.0);
    assert!(t.stability_check && t.fast_forward && t.arc_lengths.is_empty());
    assert_eq!(TdcrOptions::reference().newton.max_iterations, 30);

    // The marker is a public field: a literal names it, a record update takes it.
    let literal: RobotOptions<Ctr> = RobotOptions {
        integrator: Integrator::Rk45 { step: 0.01 },
        robot: PhantomData,
        ..CtrOptions::default()
    };
    assert_eq!(literal.clone(), literal);
    assert_ne!(literal, CtrOptions::default());
    assert!(format!("{literal:?}").contains("Rk45"));
    let _: RobotOptions<Tdcr> = TdcrOptions {
        ..TdcrOptions::default()
    };
}

/// Both solvers check the shared options: a smallest continuation step outside (0, 1] is
/// refused by the CTR's solver too.
#[test]
fn every_robot_validates_its_options() {
    let bad = CtrOptions {
        min_continuation_step: 0.0,
        ..CtrOptions::default()
    };
    assert!(bad.validate().is_err());
    let model = CtrModel::new(CtrRobot::table1());
    assert!(CtrSolver::new(&model, bad).is_err());
    assert!(CtrOptions::default().validate().is_ok());
}

/// The CTR fills the fields it used not to have: `iterations` (its solve at the target's, as
/// the report counts them, plus its cold path's), `cold`, `warm_fallback` and
/// `continuation_steps` (the cold path's steps; none on a warm solve).
#[test]
fn the_ctr_fills_every_field() {
    let model = CtrModel::new(CtrRobot::table1());
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    let q = [0.0, 1.0, -0.5, -0.25, -0.15, -0.05];
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.1), Vector3::zeros());
    let first: CtrSolution = solver.solve(&q, &w).unwrap();
    assert!(first.cold && first.report.termination.converged());
    // The cold path turns tube 2 by 1 rad from the aligned robot: it takes steps.
    assert!(first.iterations > first.report.iterations, "{first:?}");
    assert!(first.continuation_steps >= 4, "{first:?}");
    assert_eq!(
        first.tip_arc_length,
        model.robot().tip_arc_length(&q).unwrap()
    );
    let q2 = [0.01, 1.0, -0.5, -0.25, -0.15, -0.05];
    let warm = solver.solve(&q2, &w).unwrap();
    assert!(!warm.cold && !warm.warm_fallback, "{warm:?}");
    assert_eq!(warm.iterations, warm.report.iterations);
    assert_eq!(warm.continuation_steps, 0);
    let mut out = RobotJacobians::empty();
    solver
        .compute_into(JacobianMethod::DerivativePropagation, &q, &w, &mut out)
        .unwrap();
    assert!(!out.solution.cold && out.solution.stable() == Some(true));
    // A move the quasi-Newton path makes in a few steps, and one it cannot make: the full
    // solve runs, and says so.
    let near = solver
        .solve(&[1.5, 2.5, -0.5, -0.2, -0.15, -0.05], &w)
        .unwrap();
    assert!(!near.warm_fallback && !near.cold, "{near:?}");
    let far = solver
        .solve(&[3.0, -2.0, -0.5, -0.2, -0.15, -0.05], &w)
        .unwrap();
    assert!(far.report.termination.converged());
    assert!(far.warm_fallback && !far.cold, "{far:?}");
    assert_eq!(far.iterations, far.report.iterations);
    // A reset makes the next solve cold again.
    solver.reset();
    assert!(solver.solve(&q, &w).unwrap().cold);
}

/// The TDCR fills the fields it used not to have: `tip_arc_length` (its length) and `snapped`
/// (None on a continuous path; under a compressive tip load, the load fraction where the robot
/// buckled: the Euler load of the fixed–free column, π² EI / (4 L²)).
#[test]
fn the_tdcr_fills_every_field() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let tau = [0.0, 0.0, 0.0, 3.0, 1.0, 0.0];
    let w = Wrench::new(Vector3::new(0.1, 0.0, 0.0), Vector3::zeros());
    let s: TdcrSolution = solver.solve(&tau, &w).unwrap();
    assert!(s.cold && s.snapped.is_none());
    assert_eq!(s.tip_arc_length, model.robot().length());
    let mut out = RobotSolution::empty();
    solver.solve_into(&tau, &w, &mut out).unwrap();
    assert!(!out.cold && out.tip_arc_length == model.robot().length());
    let j = solver
        .compute(JacobianMethod::DerivativePropagation, &tau, &w)
        .unwrap();
    assert_eq!(j.solution.tip_arc_length, model.robot().length());

    // 1 N down the axis with a 1 mN imperfection: the cold path (the load ramped on the
    // unactuated robot) stays straight up to the Euler load, then the robot buckles sideways.
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let load = Wrench::new(Vector3::new(1e-3, 0.0, -1.0), Vector3::zeros());
    let s = solver.solve(&[0.0; 6], &load).unwrap();
    let ei = 54e9 * std::f64::consts::PI * 0.7e-3_f64.powi(4) / 4.0;
    let euler = std::f64::consts::PI.powi(2) * ei / (4.0 * 0.4 * 0.4);
    let at = s.snapped.expect("the robot buckles on the way");
    assert!(
        (at - euler).abs() < 0.01,
        "buckled at {at}, Euler load {euler} N"
    );
    assert!(s.stable() == Some(true) && s.world_from_tip.translation.x > 0.1);
    assert!(s.continuation_steps > 0 && s.iterations > s.report.iterations);
}
