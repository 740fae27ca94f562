//! The TDCR collocation + Magnus solver: its closed-form gradient against central differences,
//! agreement with the shooting solver (Kirchhoff) on the benchmark robot with convergence in
//! the node count, the bare rod at zero tension, the closed-form constant curvature of one
//! straight tendon, warm and cold solves, the cold solve's adaptive λ walk, typed errors; one
//! tendon-free interval against the rod at the same degree, the Magnus convergence bound.

use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::tdcr::collocation::{
    TdcrCollocationError, TdcrCollocationOptions, TdcrCollocationSolver,
};
use cosserat::tdcr::{
    RodKind, Routing, Segment, TdcrModel, TdcrOptions, TdcrSolver, Tendon, TendonEnd, TendonRobot,
};
use cosserat::{CrossSection, Material, RodSolver, Wrench};
use nalgebra::Vector3;

/// A robot with every routing: helical, converging, a kink (straight then helical), a tendon
/// ending inside a segment, precurvature.
fn general_robot() -> TendonRobot {
    TendonRobot::builder(
        CrossSection::solid(0.7e-3).unwrap(),
        Material::from_poisson(54e9, 0.3).unwrap(),
    )
    .segment(Segment::new(0.15).with_disks(5))
    .segment(Segment::new(0.15).with_disks(5))
    .tendon(Tendon::helical(0.008, 0.3, 6.0, TendonEnd::SegmentEnd(1)))
    .tendon(Tendon::converging(
        0.01,
        0.004,
        2.0,
        TendonEnd::SegmentEnd(0),
    ))
    .tendon(
        Tendon::straight(0.009, -1.9, TendonEnd::SegmentEnd(1))
            .then(0.1, Routing::Helical { twist_rate: -4.0 }),
    )
    .tendon(Tendon::straight(0.01, 4.0, TendonEnd::ArcLength(0.22)))
    .precurvature(Vector3::new(0.5, -0.3, 0.0))
    .build()
    .unwrap()
}

fn tip_error(a: &nalgebra::IsometryMatrix3<f64>, b: &nalgebra::IsometryMatrix3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// The closed-form Jacobian of the residual equals central differences, at a loaded,
/// non-trivial state (not a solution), on the general robot and on the benchmark robot, for
/// both Magnus orders.
#[test]
fn closed_form_gradient_matches_central_differences() {
    for (robot, tau) in [
        (general_robot(), vec![3.0, 2.0, 1.5, 4.0]),
        (TendonRobot::benchmark(), vec![4.0, 0.5, 0.0, 1.0, 0.0, 2.5]),
    ] {
        let model = TdcrModel::new(robot, RodKind::Kirchhoff);
        for order in [MagnusOrder::Four, MagnusOrder::Six] {
            let options = TdcrCollocationOptions {
                nodes: 5,
                magnus_order: order,
                ..Default::default()
            };
            let mut solver = TdcrCollocationSolver::new(&model, options).unwrap();
            let w = Wrench::new(
                Vector3::new(0.3, -0.2, 0.1),
                Vector3::new(0.01, 0.02, -0.01),
            );
            let n = solver.dim();
            let x: Vec<f64> = (0..n)
                .map(|i| 3.0 * ((i as f64) * 0.7).sin() + 0.5 * (i % 3) as f64)
                .collect();
            let mut r = vec![0.0; n];
            let mut jac = vec![0.0; n * n];
            solver
                .residual(&tau, &w, &x, &mut r, Some(&mut jac))
                .unwrap();
            let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
            let h = 1e-6;
            let mut worst = 0.0f64;
            let scale = jac.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for j in 0..n {
                let mut xp = x.clone();
                xp[j] += h;
                solver.residual(&tau, &w, &xp, &mut rp, None).unwrap();
                xp[j] -= 2.0 * h;
                solver.residual(&tau, &w, &xp, &mut rm, None).unwrap();
                for i in 0..n {
                    let fd = (rp[i] - rm[i]) / (2.0 * h);
                    worst = worst.max((fd - jac[i * n + j]).abs());
                }
            }
            assert!(
                worst < 1e-6 * scale,
                "{order:?}: worst |FD − closed form| {worst:e} against max entry {scale:e}"
            );
        }
    }
}

fn shooting_reference(model: &TdcrModel) -> TdcrSolver<'_> {
    TdcrSolver::new(
        model,
        TdcrOptions {
            stability_check: false,
            ..TdcrOptions::reference()
        },
    )
    .unwrap()
}

/// Agreement with shooting (adaptive Dormand–Prince 1e-12) on the benchmark robot, Kirchhoff:
/// tip, base state and a mid-robot frame for several tension vectors (one segment fully pulled
/// at 10–30 N) and with a tip force, where the error falls with the node count.
#[test]
fn agrees_with_shooting_on_the_benchmark_robot() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    let mut shooting = shooting_reference(&model);
    let mut coll = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    let zero = Wrench::zero();
    for tau in [
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [10.0, 10.0, 10.0, 0.0, 0.0, 0.0],
        [30.0, 30.0, 30.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 20.0, 20.0, 20.0],
        [5.0, 0.0, 12.0, 0.0, 25.0, 3.0],
        [0.0, 30.0, 0.0, 30.0, 0.0, 0.0],
    ] {
        let s = shooting.solve_from_straight(&tau, &zero).unwrap();
        let c = coll.solve_from_straight(&tau, &zero).unwrap();
        let e = tip_error(&s.world_from_tip, &c.world_from_tip);
        assert!(e < 1e-9, "{tau:?}: tip error {e:e} m");
        for (a, b) in c.base_state.iter().zip(&s.unknowns) {
            assert!(
                (a - b).abs() < 1e-7 * (1.0 + b.abs()),
                "{tau:?}: base state"
            );
        }
    }
    // With a tip force the curvature is no longer piecewise constant: errors fall with n.
    let tau = [6.0, 0.0, 2.0, 0.0, 4.0, 0.0];
    let w = Wrench::new(Vector3::new(0.4, -0.3, -0.2), Vector3::new(0.0, 0.01, 0.0));
    let s = shooting.solve_from_straight(&tau, &w).unwrap();
    let mut errors = Vec::new();
    for nodes in [3, 4, 6, 8, 10, 14] {
        let options = TdcrCollocationOptions {
            nodes,
            ..Default::default()
        };
        let mut coll = TdcrCollocationSolver::new(&model, options).unwrap();
        let c = coll.solve(&tau, &w).unwrap();
        errors.push(tip_error(&s.world_from_tip, &c.world_from_tip));
    }
    for k in 1..errors.len() {
        assert!(
            errors[k] < errors[k - 1] || errors[k] < 1e-10,
            "tip errors do not fall with the node count: {errors:?}"
        );
    }
    assert!(
        errors[0] > 1e-6,
        "n = 3 should be visibly inexact: {errors:?}"
    );
    assert!(errors[5] < 1e-9, "n = 14: {errors:?}");
    // Frames inside the robot agree too (at the disks and between them).
    let options = TdcrCollocationOptions {
        nodes: 14,
        ..Default::default()
    };
    let mut coll = TdcrCollocationSolver::new(&model, options).unwrap();
    coll.solve(&tau, &w).unwrap();
    let shape = shooting.shape(&tau, &w, &[0.05, 0.2, 0.31]).unwrap();
    let frames = coll.frames(&[0.05, 0.2, 0.31]).unwrap();
    let disks = frames.disks;
    let frames = frames.at;
    for (f, sample) in frames.iter().zip(&shape.samples) {
        let e = tip_error(f, &sample.world_from_body);
        assert!(e < 1e-9, "frame at {} m: {e:e}", sample.s);
        let r = (f.rotation.matrix() - sample.world_from_body.rotation.matrix()).norm();
        assert!(r < 1e-8, "frame at {} m: rotation {r:e}", sample.s);
    }
    assert_eq!(disks.len(), 20);
    let e = tip_error(&disks[19], &coll.world_from_tip());
    assert!(e < 1e-15, "the last disk is the tip: {e:e}");
}

/// The general robot (helical, converging, kinked routing, a tendon ending mid-segment,
/// precurvature) against shooting, with a tip force.
#[test]
fn agrees_with_shooting_with_general_routing() {
    let model = TdcrModel::new(general_robot(), RodKind::Kirchhoff);
    let mut shooting = shooting_reference(&model);
    let options = TdcrCollocationOptions {
        nodes: 12,
        ..Default::default()
    };
    let mut coll = TdcrCollocationSolver::new(&model, options).unwrap();
    let tau = [3.0, 2.0, 1.5, 4.0];
    for w in [
        Wrench::zero(),
        Wrench::new(Vector3::new(0.2, 0.1, -0.3), Vector3::zeros()),
    ] {
        let s = shooting.solve_from_straight(&tau, &w).unwrap();
        let c = coll.solve_from_straight(&tau, &w).unwrap();
        let e = tip_error(&s.world_from_tip, &c.world_from_tip);
        assert!(e < 1e-8, "general routing: tip error {e:e} m");
    }
}

/// Zero tension is the bare rod: the rod's own collocation solver under the same tip wrench.
#[test]
fn zero_tension_is_the_bare_rod() {
    let robot = TendonRobot::benchmark();
    let model = TdcrModel::new(robot.clone(), RodKind::Kirchhoff);
    let options = TdcrCollocationOptions {
        nodes: 14,
        ..Default::default()
    };
    let mut coll = TdcrCollocationSolver::new(&model, options).unwrap();
    let w = Wrench::new(Vector3::new(0.3, 0.2, -0.1), Vector3::new(0.0, 0.0, 0.005));
    let c = coll.solve(&[0.0; 6], &w).unwrap();
    let mut rod = CollocationSolver::new(
        robot.backbone(),
        CollocationOptions {
            nodes: 30,
            ..Default::default()
        },
    )
    .unwrap();
    rod.solve(&w).unwrap();
    let e = tip_error(&rod.world_from_tip(), &c.world_from_tip);
    assert!(e < 1e-9, "bare rod: tip error {e:e} m");
    let rot = (rod.world_from_tip().rotation.matrix() - c.world_from_tip.rotation.matrix()).norm();
    assert!(rot < 1e-9, "bare rod: tip rotation error {rot:e} rad");
}

/// A one-segment robot whose only tendon is straight and ends at the tip.
fn one_interval_robot() -> TendonRobot {
    TendonRobot::builder(
        CrossSection::solid(0.7e-3).unwrap(),
        Material::from_poisson(54e9, 0.3).unwrap(),
    )
    .segment(Segment::new(0.25).with_disks(4))
    .tendon(Tendon::straight(0.008, 0.0, TendonEnd::SegmentEnd(0)))
    .build()
    .unwrap()
}

/// One interval and no tension is the rod at the same degree: the breakpoints are {0, L}, and
/// the TDCR's discretisation (nodes, the equation left out at c_0, the Magnus steps) is the
/// rod's default one, so the two solve the same equations (scaled differently) through the
/// same collocation kernel: frames, curvature and Magnus step integrals agree to the Newton
/// tolerance, for both Magnus orders and two degrees.
#[test]
fn one_tendon_free_interval_is_the_rod_at_the_same_degree() {
    let robot = one_interval_robot();
    let model = TdcrModel::new(robot.clone(), RodKind::Kirchhoff);
    assert_eq!(model.breakpoint_list(), &[0.0, 0.25]);
    let w = Wrench::new(
        Vector3::new(0.05, -0.03, 0.01),
        Vector3::new(0.002, 0.0, 0.001),
    );
    let newton = cosserat::solver::newton::NewtonOptions {
        residual_tolerance: 1e-12,
        ..TdcrCollocationOptions::default().newton
    };
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        for n in [6, 10] {
            let options = TdcrCollocationOptions {
                nodes: n,
                magnus_order: order,
                newton,
                ..Default::default()
            };
            let mut coll = TdcrCollocationSolver::new(&model, options).unwrap();
            let c = coll.solve(&[0.0], &w).unwrap();
            let mut rod = CollocationSolver::new(
                robot.backbone(),
                CollocationOptions {
                    nodes: n,
                    magnus_order: order,
                    newton,
                    ..Default::default()
                },
            )
            .unwrap();
            let stats = rod.solve(&w).unwrap();
            assert_eq!(c.magnus_bound, stats.magnus_bound);
            let bent = rod.world_from_tip().translation.vector - Vector3::new(0.0, 0.0, 0.25);
            assert!(bent.norm() > 0.02, "the load bends the rod: {bent:?}");
            let e = tip_error(&rod.world_from_tip(), &c.world_from_tip);
            assert!(e < 1e-12, "order {order:?}, n = {n}: tip error {e:e} m");
            for s in [0.0, 0.013, 0.1, 0.2, 0.25] {
                let a = rod.sample(s).unwrap();
                let b = coll.frame_at(s).unwrap();
                let rot = (a.world_from_body.rotation.matrix() - b.rotation.matrix()).norm();
                assert!(
                    tip_error(&a.world_from_body, &b) < 1e-12 && rot < 1e-11,
                    "s = {s}"
                );
                let du = (a.curvature - coll.curvature_at(s).unwrap()).norm();
                assert!(du < 1e-9, "s = {s}: curvature {du:e} 1/m");
            }
            let (ri, ci) = (rod.step_integrals(), coll.step_integrals());
            assert_eq!(ri.len(), ci.len());
            for (a, b) in ri.iter().zip(ci) {
                assert!((a - b).abs() < 1e-12, "step integrals {ri:?} vs {ci:?}");
            }
        }
    }
}

/// The Magnus convergence bound (collocation paper eqs. 29–32) is checked as for the rod: with
/// n = 2 on one 0.25 m interval the middle step is ~108 mm, so the constant curvature κ = 30 /m
/// of one straight tendon (`κ = τ d / EI`) gives `∫ ‖X‖_F = h √(2κ² + 1) > π` there; n = 10
/// clears it. On a multi-interval robot the integrals cover every step of every interval, and
/// in the straight state (`u ≡ u*`) they add up to `L √(2‖u*‖² + 1)`.
#[test]
fn magnus_bound_is_flagged_for_long_steps() {
    let robot = one_interval_robot();
    let ei = robot.backbone().stiffness().x;
    let model = TdcrModel::new(robot, RodKind::Kirchhoff);
    let kappa = 30.0;
    let tau = [kappa * ei / 0.008];
    let coarse_options = TdcrCollocationOptions {
        nodes: 2,
        ..Default::default()
    };
    let mut coarse = TdcrCollocationSolver::new(&model, coarse_options).unwrap();
    let c = coarse.solve(&tau, &Wrench::zero()).unwrap();
    let warning = c.magnus_bound.expect("bound exceeded");
    assert_eq!(Some(warning), coarse.magnus_bound());
    assert_eq!(warning.step, 1);
    let grid = cosserat::solver::collocation::ChebyshevGrid::new(2, 0.25);
    let expected = grid.max_step() * (2.0 * kappa * kappa + 1.0).sqrt();
    assert!(expected > std::f64::consts::PI);
    assert!((warning.integral - expected).abs() < 1e-9, "{warning:?}");
    assert!((warning.worst_integral - expected).abs() < 1e-9);
    let mut fine = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    let f = fine.solve(&tau, &Wrench::zero()).unwrap();
    assert!(f.magnus_bound.is_none());
    assert!(
        fine.step_integrals()
            .iter()
            .all(|&v| v > 0.0 && v < std::f64::consts::PI)
    );

    let model = TdcrModel::new(general_robot(), RodKind::Kirchhoff);
    let n = 5;
    let options = TdcrCollocationOptions {
        nodes: n,
        ..Default::default()
    };
    let mut solver = TdcrCollocationSolver::new(&model, options).unwrap();
    let intervals = model.breakpoint_list().len() - 1;
    assert!(intervals > 2);
    assert_eq!(solver.step_integrals().len(), intervals * (n + 2));
    let straight = model.robot().length()
        * (2.0 * model.robot().backbone().precurvature().norm_squared() + 1.0).sqrt();
    let total: f64 = solver.step_integrals().iter().sum();
    assert!((total - straight).abs() < 1e-14, "{total} vs {straight}");
    assert!(solver.magnus_bound().is_none());
    let c = solver
        .solve(&[3.0, 2.0, 1.5, 4.0], &Wrench::zero())
        .unwrap();
    assert_eq!(c.magnus_bound, None);
    let total: f64 = solver.step_integrals().iter().sum();
    assert!((total - straight).abs() > 1e-6, "{total} vs {straight}");
}

/// One straight tendon at offset d on a Kirchhoff rod: `K u + τ r × t = 0` with `t = e₃` gives
/// the constant curvature `κ = τ d / EI` about the axis perpendicular to the offset (the
/// tendon's compression `n = −τ e₃` does not shorten an inextensible rod), a circular arc.
#[test]
fn one_straight_tendon_gives_the_closed_form_arc() {
    let robot = TendonRobot::benchmark();
    let ei = robot.backbone().stiffness().x;
    let model = TdcrModel::new(robot, RodKind::Kirchhoff);
    let mut coll = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    for tau4 in [1.0, 7.0, 15.0] {
        // Tendon 4: segment 2's tendon at 90° (body +y, d = 10 mm), running the whole robot.
        let c = coll
            .solve(&[0.0, 0.0, 0.0, tau4, 0.0, 0.0], &Wrench::zero())
            .unwrap();
        let kappa = tau4 * 0.01 / ei;
        let l = 0.4;
        let p = c.world_from_tip.translation.vector;
        let expected = Vector3::new(
            0.0,
            (1.0 - (kappa * l).cos()) / kappa,
            (kappa * l).sin() / kappa,
        );
        let e = (p - expected).norm();
        assert!(
            e < 1e-12,
            "τ = {tau4} N: tip {p:?} vs arc {expected:?} ({e:e} m)"
        );
        let u = coll.curvature_at(0.3).unwrap();
        assert!((u - Vector3::new(-kappa, 0.0, 0.0)).norm() < 1e-9 * kappa);
    }
}

/// Warm starts along a path take fewer iterations than cold ones and give the same answer;
/// the cold start by continuation handles 30 N on one segment plus a 1 N tip force.
#[test]
fn warm_and_cold_solves() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    let mut warm = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    let mut cold = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    let w = Wrench::new(Vector3::new(0.0, 0.5, 0.0), Vector3::zeros());
    let (mut warm_its, mut cold_its) = (0, 0);
    for k in 0..20 {
        let t = k as f64 * 0.5;
        let tau = [t, 0.0, 0.5 * t, 0.0, t, 0.0];
        let a = warm.solve(&tau, &w).unwrap();
        let b = cold.solve_from_straight(&tau, &w).unwrap();
        assert!(b.cold);
        if k > 0 {
            assert!(!a.cold);
            warm_its += a.iterations;
            cold_its += b.iterations;
        }
        assert!(tip_error(&a.world_from_tip, &b.world_from_tip) < 1e-10);
    }
    assert!(warm_its < cold_its, "warm {warm_its} vs cold {cold_its}");
    let hard = [30.0, 30.0, 0.0, 0.0, 0.0, 0.0];
    let w = Wrench::new(Vector3::new(1.0, 0.0, 0.0), Vector3::zeros());
    let options = TdcrCollocationOptions {
        nodes: 24,
        ..Default::default()
    };
    let mut cold = TdcrCollocationSolver::new(&model, options).unwrap();
    let c = cold.solve_from_straight(&hard, &w).unwrap();
    assert!(c.cold && c.continuation_steps >= 1);
    let mut shooting = shooting_reference(&model);
    let s = shooting.solve_from_straight(&hard, &w).unwrap();
    let e = tip_error(&s.world_from_tip, &c.world_from_tip);
    // The hardest case of issue 12 (F L²/EI ≈ 16, |u| up to ~30 1/m): 24 nodes per interval
    // give ~1e-8 m.
    assert!(e < 5e-8, "30 N + 1 N tip force: tip error {e:e} m");
}

/// The cold solve walks λ by the crate's adaptive continuation (`solver/continuation.rs`): under
/// a tip force the full load from the straight rod fails, ½ then 1 converge, and the iterations
/// count the failed step too. `min_continuation_step` bounds the walk: ½ still allows that
/// walk; above ½ the one try at the full load is all, and it fails without a continuation.
#[test]
fn cold_solves_walk_lambda_adaptively_down_to_the_smallest_step() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    let tau = [6.0, 0.0, 2.0, 0.0, 4.0, 0.0];
    let w = Wrench::new(Vector3::new(0.4, -0.3, -0.2), Vector3::new(0.0, 0.01, 0.0));
    let solve = |min_continuation_step: f64| {
        let options = TdcrCollocationOptions {
            min_continuation_step,
            ..Default::default()
        };
        TdcrCollocationSolver::new(&model, options)
            .unwrap()
            .solve(&tau, &w)
    };
    let c = solve(1.0 / 4096.0).unwrap();
    assert!(c.cold);
    assert_eq!(c.continuation_steps, 2);
    let max_iterations = TdcrCollocationOptions::default().newton.max_iterations;
    assert!(
        c.iterations > max_iterations + c.report.iterations,
        "{} iterations, the last step {}",
        c.iterations,
        c.report.iterations
    );
    let half = solve(0.5).unwrap();
    assert_eq!(
        (half.iterations, half.continuation_steps),
        (c.iterations, 2)
    );
    match solve(0.75) {
        Err(TdcrCollocationError::Tdcr(cosserat::tdcr::TdcrError::Solve(
            cosserat::SolveError::DidNotConverge {
                continuation_tried,
                iterations,
                ..
            },
        ))) => {
            assert!(!continuation_tried);
            assert_eq!(iterations, max_iterations);
        }
        other => panic!("expected DidNotConverge, got {other:?}"),
    }
}

/// Typed errors: the Cosserat model, a distributed load, bad options, bad tensions, a
/// non-finite wrench, an arc length off the robot, wrong slice lengths.
#[test]
fn rejects_invalid_input_with_typed_errors() {
    let cosserat = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    assert_eq!(
        TdcrCollocationSolver::new(&cosserat, TdcrCollocationOptions::default()).unwrap_err(),
        TdcrCollocationError::NotKirchhoff
    );
    let heavy = TendonRobot::builder(
        CrossSection::solid(0.7e-3).unwrap(),
        Material::from_poisson(54e9, 0.3).unwrap(),
    )
    .segment(Segment::new(0.2))
    .tendon(Tendon::straight(0.01, 0.0, TendonEnd::SegmentEnd(0)))
    .distributed_force(Vector3::new(0.0, -1.0, 0.0))
    .build()
    .unwrap();
    let heavy = TdcrModel::new(heavy, RodKind::Kirchhoff);
    assert!(matches!(
        TdcrCollocationSolver::new(&heavy, TdcrCollocationOptions::default()),
        Err(TdcrCollocationError::DistributedLoad { .. })
    ));
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    for nodes in [0, 1, 41] {
        let o = TdcrCollocationOptions {
            nodes,
            ..Default::default()
        };
        assert!(matches!(
            TdcrCollocationSolver::new(&model, o),
            Err(TdcrCollocationError::Tdcr(_))
        ));
    }
    let mut s = TdcrCollocationSolver::new(&model, TdcrCollocationOptions::default()).unwrap();
    assert!(s.solve(&[1.0; 5], &Wrench::zero()).is_err());
    assert!(
        s.solve(&[-1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &Wrench::zero())
            .is_err()
    );
    assert!(s.solve(&[f64::NAN; 6], &Wrench::zero()).is_err());
    let bad = Wrench::new(Vector3::new(f64::INFINITY, 0.0, 0.0), Vector3::zeros());
    assert!(matches!(
        s.solve(&[0.0; 6], &bad),
        Err(TdcrCollocationError::NonFiniteWrench { .. })
    ));
    assert!(matches!(
        s.frame_at(0.5),
        Err(TdcrCollocationError::ArcLength { .. })
    ));
    assert!(s.frame_at(f64::NAN).is_err());
    assert!(matches!(
        s.set_unknowns(&[0.0; 3]),
        Err(TdcrCollocationError::Length { .. })
    ));
    // A failed solve is an error with the residual, not a panic: under a tip force one Newton
    // iteration cannot reach the tolerance from the straight rod, and continuation may not
    // shorten λ steps below 1. (Tensions alone on straight tendons are a linear problem for
    // the Kirchhoff rod, `t_i ≡ e₃`, which one Newton step solves exactly.)
    let o = TdcrCollocationOptions {
        newton: cosserat::solver::NewtonOptions {
            max_iterations: 1,
            ..Default::default()
        },
        min_continuation_step: 1.0,
        ..Default::default()
    };
    let mut s = TdcrCollocationSolver::new(&model, o).unwrap();
    let w = Wrench::new(Vector3::new(1.0, 0.0, 0.0), Vector3::zeros());
    match s.solve(&[30.0, 30.0, 0.0, 0.0, 0.0, 0.0], &w) {
        Err(TdcrCollocationError::Tdcr(cosserat::tdcr::TdcrError::Solve(
            cosserat::SolveError::DidNotConverge {
                residual_norm,
                last_iterate,
                ..
            },
        ))) => {
            assert!(residual_norm > 1e-10);
            assert_eq!(last_iterate.len(), s.dim());
        }
        other => panic!("expected DidNotConverge, got {other:?}"),
    }
}
