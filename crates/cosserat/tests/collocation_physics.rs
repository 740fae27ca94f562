//! The collocation solver against physics with closed-form answers: the straight and the
//! precurved unloaded rod, constant curvature under a pure moment, the small-load Euler–Bernoulli
//! cantilever; plus warm starts, base-pose invariance, sampling and the Magnus bound check.

#[path = "collocation_support.rs"]
mod support;

use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::solver::{NewtonOptions, RodSolver};
use cosserat::{CrossSection, Material, ModelError, Rod, SolveError, Wrench};
use cosserat_lie::{Twist, se3};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};
use support::{general_rod, paper_rod};

fn solver(rod: &Rod, n: usize, order: MagnusOrder) -> CollocationSolver {
    CollocationSolver::new(
        rod,
        CollocationOptions {
            nodes: n,
            magnus_order: order,
            ..Default::default()
        },
    )
    .unwrap()
}

fn pose_distance(a: &IsometryMatrix3<f64>, b: &IsometryMatrix3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
        + (a.rotation.matrix() - b.rotation.matrix()).norm()
}

/// Constant-curvature arc `world_from_base · exp(s (u, e₃))`.
fn arc(rod: &Rod, u: &Vector3<f64>, s: f64) -> IsometryMatrix3<f64> {
    rod.world_from_base() * se3::exp(&Twist::new(u * s, Vector3::z() * s))
}

#[test]
fn straight_rod_without_load() {
    let rod = paper_rod();
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        let mut s = solver(&rod, 6, order);
        let stats = s.solve(&Wrench::zero()).unwrap();
        assert_eq!(stats.iterations, 0);
        assert!(stats.magnus_bound.is_none());
        for q in [0.0, 0.013, 0.1, 0.2] {
            let p = s.sample(q).unwrap();
            assert!(
                (p.world_from_body.translation.vector - Vector3::new(0.0, 0.0, q)).norm() < 1e-16
            );
            assert!(p.curvature.norm() == 0.0);
        }
    }
}

#[test]
fn precurved_rod_without_load_is_an_exact_arc() {
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.1, 0.0, -0.3),
        Rotation3::from_scaled_axis(Vector3::new(0.2, 1.0, -0.4)),
    );
    let u_star = Vector3::new(6.0, -4.0, 2.5);
    let rod = Rod::builder(
        0.3,
        CrossSection::tube(0.5e-3, 1e-3).unwrap(),
        Material::new(60e9, 23.1e9).unwrap(),
    )
    .precurvature(u_star)
    .base_pose(base)
    .build()
    .unwrap();
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        let mut s = solver(&rod, 5, order);
        let stats = s.solve(&Wrench::zero()).unwrap();
        assert_eq!(
            stats.iterations, 0,
            "u = u* solves the unloaded rod exactly"
        );
        for q in [0.0, 0.02, 0.15, 0.2999, 0.3] {
            let d = pose_distance(
                &s.sample(q).unwrap().world_from_body,
                &arc(&rod, &u_star, q),
            );
            assert!(d < 1e-14, "s = {q}: {d:e}");
        }
    }
}

#[test]
fn pure_moment_gives_a_circular_arc() {
    let rod = paper_rod();
    let ei = rod.stiffness().x;
    let gj = rod.stiffness().z;
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        for (n, moment) in [
            (2, Vector3::new(0.2, 0.0, 0.0)),
            (10, Vector3::new(0.0, -0.5, 0.0)),
            (6, Vector3::new(0.3, 0.0, 0.0)),
        ] {
            let mut s = solver(&rod, n, order);
            let stats = s.solve(&Wrench::new(Vector3::zeros(), moment)).unwrap();
            // u = K⁻¹ l is constant: the base frame is the world frame, and for a bending moment
            // u × K u = 0 (EI is the same about x and y), so u' = 0 and R(L)ᵀ l = l.
            let u = Vector3::new(moment.x / ei, moment.y / ei, moment.z / gj);
            for (k, c) in s.unknowns().chunks(3).enumerate() {
                assert!(
                    (Vector3::from_column_slice(c) - u).norm() < 1e-9 * u.norm(),
                    "node {k}"
                );
            }
            for q in [0.0, 0.05, 0.123, 0.2] {
                let d = pose_distance(&s.sample(q).unwrap().world_from_body, &arc(&rod, &u, q));
                assert!(d < 1e-12, "n = {n}, {order:?}, s = {q}: {d:e}");
            }
            assert!(stats.magnus_bound.is_none());
        }
    }
}

#[test]
fn pure_moment_with_a_rotated_base() {
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.0, 0.5, 0.1),
        Rotation3::from_scaled_axis(Vector3::new(-0.3, 0.8, 0.6)),
    );
    let rod = paper_rod().with_base_pose(base);
    let l_base = Vector3::new(0.1, -0.25, 0.0);
    let mut s = solver(&rod, 8, MagnusOrder::Six);
    s.solve(&Wrench::new(Vector3::zeros(), base.rotation * l_base))
        .unwrap();
    let u = l_base / rod.stiffness().x;
    let d = pose_distance(&s.world_from_tip(), &arc(&rod, &u, 0.2));
    assert!(d < 1e-12, "{d:e}");
}

#[test]
fn small_tip_force_matches_euler_bernoulli() {
    let rod = paper_rod();
    let ei = rod.stiffness().x;
    let l = rod.length();
    // Tip deflection δ = F L³ / (3 EI) ≈ 1e-5 L; geometric nonlinearity is O((δ/L)²).
    let f = 3.0 * ei * 1e-5 / (l * l);
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        let mut s = solver(&rod, 6, order);
        s.solve(&Wrench::new(Vector3::new(0.0, f, 0.0), Vector3::zeros()))
            .unwrap();
        let tip = s.world_from_tip();
        let delta = f * l.powi(3) / (3.0 * ei);
        assert!(
            (tip.translation.vector.y - delta).abs() < 1e-6 * delta,
            "{}",
            tip.translation.vector.y
        );
        // Tip slope F L² / (2 EI), and the curvature F (L − s)/EI along the rod.
        let slope = tip.rotation * Vector3::z();
        assert!((slope.y - f * l * l / (2.0 * ei)).abs() < 1e-6 * f * l * l / (2.0 * ei));
        for q in [0.0, 0.07, 0.15] {
            let k = s.sample(q).unwrap().curvature;
            assert!(
                (-k.x - f * (l - q) / ei).abs() < 1e-6 * f * l / ei,
                "s = {q}: {k}"
            );
        }
    }
}

#[test]
fn warm_start_converges_in_few_iterations() {
    let rod = paper_rod();
    let mut s = solver(&rod, 10, MagnusOrder::Six);
    let w = Wrench::new(Vector3::new(0.5, -1.0, 0.3), Vector3::new(0.1, 0.0, -0.05));
    let cold = s.solve(&w).unwrap();
    let again = s.solve(&w).unwrap();
    assert_eq!(again.iterations, 0);
    let warm = s.solve(&w.scaled(1.02)).unwrap();
    assert!(warm.iterations <= 3, "{warm:?}");
    assert!(
        warm.iterations < cold.iterations,
        "cold {cold:?}, warm {warm:?}"
    );
    assert_eq!(s.tip_wrench(), w.scaled(1.02));
}

#[test]
fn base_pose_only_moves_the_solution() {
    let rod0 = paper_rod();
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.3, -0.1, 0.2),
        Rotation3::from_scaled_axis(Vector3::new(1.2, -0.4, 0.3)),
    );
    let rod1 = rod0.with_base_pose(base);
    let w0 = Wrench::new(Vector3::new(1.0, 0.5, -1.0), Vector3::new(0.0, 0.3, 0.2));
    let w1 = Wrench::new(base.rotation * w0.force, base.rotation * w0.moment);
    let (mut s0, mut s1) = (
        solver(&rod0, 8, MagnusOrder::Six),
        solver(&rod1, 8, MagnusOrder::Six),
    );
    s0.solve(&w0).unwrap();
    s1.solve(&w1).unwrap();
    for q in [0.0, 0.031, 0.2] {
        let a = base * s0.sample(q).unwrap().world_from_body;
        let b = s1.sample(q).unwrap().world_from_body;
        assert!(pose_distance(&a, &b) < 1e-12);
    }
    for (a, b) in s0.unknowns().iter().zip(s1.unknowns()) {
        assert!((a - b).abs() < 1e-9 * (1.0 + a.abs()));
    }
}

#[test]
fn samples_are_consistent_with_nodes_tip_and_loads() {
    let rod = general_rod();
    let mut s = solver(&rod, 7, MagnusOrder::Six);
    let w = Wrench::new(
        Vector3::new(0.2, -0.4, 0.1),
        Vector3::new(0.01, 0.02, -0.01),
    );
    s.solve(&w).unwrap();
    let l = rod.length();
    let tip = s.sample(l).unwrap();
    assert!(pose_distance(&tip.world_from_body, &s.world_from_tip()) < 1e-15);
    // Tip moment and force are the applied wrench (eq. 5; n(L) = F).
    assert!((tip.internal_moment - w.moment).norm() < 1e-8 * w.moment.norm());
    assert!((tip.internal_force - w.force).norm() < 1e-15);
    // At a node the curvature is the unknown; across a node the pose is continuous.
    let c = s.grid().nodes()[3];
    let at = s.sample(c).unwrap();
    assert_eq!(at.curvature.as_slice(), &s.unknowns()[9..12]);
    for ds in [1e-9, -1e-9] {
        let near = s.sample(c + ds).unwrap();
        assert!(pose_distance(&near.world_from_body, &at.world_from_body) < 1e-8);
    }
    // Out of range is an error, not a panic or a clamp.
    assert!(matches!(
        s.sample(1.01 * l),
        Err(ModelError::ArcLengthOutOfRange { .. })
    ));
    assert!(s.sample(f64::NAN).is_err());
}

#[test]
fn unknowns_round_trip_and_validate() {
    let rod = paper_rod();
    let mut s = solver(&rod, 4, MagnusOrder::Four);
    s.solve(&Wrench::new(Vector3::new(0.0, 1.0, 0.0), Vector3::zeros()))
        .unwrap();
    let saved = s.unknowns().to_vec();
    let tip = s.world_from_tip();
    s.reset();
    assert!(s.unknowns().iter().all(|&v| v == 0.0));
    s.set_unknowns(&saved).unwrap();
    assert!(pose_distance(&s.world_from_tip(), &tip) == 0.0);
    assert!(matches!(
        s.set_unknowns(&saved[1..]),
        Err(ModelError::InvalidOption { .. })
    ));
}

#[test]
fn failure_reports_the_last_iterate_and_continuation_rescues() {
    let rod = paper_rod();
    let options = CollocationOptions {
        nodes: 6,
        newton: NewtonOptions {
            max_iterations: 4,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut s = CollocationSolver::new(&rod, options).unwrap();
    let w = Wrench::new(Vector3::new(0.0, 4.0, 0.4), Vector3::zeros());
    match s.solve_from_current(&w) {
        Err(SolveError::DidNotConverge {
            last_iterate,
            iterations,
            continuation_tried,
            ..
        }) => {
            assert_eq!(last_iterate.len(), 21);
            assert_eq!(iterations, 4);
            assert!(!continuation_tried);
        }
        other => panic!("expected a failure, got {other:?}"),
    }
    // From the straight rod the load is stepped in (‖f‖ L²/EI ≈ 2.9 > MAX_LOAD_STEP).
    let stats = s.solve_from_straight(&w).unwrap();
    assert!(
        stats.load_steps > 1 || stats.continuation_steps > 0,
        "{stats:?}"
    );
}

#[test]
fn magnus_bound_is_flagged_for_long_steps() {
    let rod = paper_rod();
    // κ = 30 /m: with n = 2 the middle steps (86.6 mm) give ∫‖X‖_F = 0.0866 √(2·30² + 1) > π.
    let kappa = 30.0;
    let w = Wrench::new(
        Vector3::zeros(),
        Vector3::new(kappa * rod.stiffness().x, 0.0, 0.0),
    );
    let mut coarse = solver(&rod, 2, MagnusOrder::Six);
    let warning = coarse
        .solve(&w)
        .unwrap()
        .magnus_bound
        .expect("bound exceeded");
    assert_eq!(warning.step, 1);
    let expected = coarse.grid().max_step() * (2.0 * kappa * kappa + 1.0).sqrt();
    assert!((warning.integral - expected).abs() < 1e-9);
    assert!((warning.worst_integral - expected).abs() < 1e-9);
    let mut fine = solver(&rod, 10, MagnusOrder::Six);
    assert!(fine.solve(&w).unwrap().magnus_bound.is_none());
    assert!(
        fine.step_integrals()
            .iter()
            .all(|&v| v < std::f64::consts::PI)
    );
}
