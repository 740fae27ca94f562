//! Spectral convergence of the collocation solver on the collocation paper's rod and agreement
//! with an independent fine RK4 shooting solution (in `collocation_support.rs`).

#[path = "collocation_support.rs"]
mod support;

use cosserat::solver::RodSolver;
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::{Rod, Wrench};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};
use support::{general_rod, integrate_to, paper_rod, rk4_shooting};

fn solve(rod: &Rod, n: usize, order: MagnusOrder, w: &Wrench) -> CollocationSolver {
    let mut s = CollocationSolver::new(
        rod,
        CollocationOptions {
            nodes: n,
            magnus_order: order,
            ..Default::default()
        },
    )
    .unwrap();
    s.solve(w).unwrap();
    s
}

fn tip_gap(a: &IsometryMatrix3<f64>, b: &IsometryMatrix3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// The 50° load of the collocation paper's elliptic-integral validation (Fig. 4a).
fn paper_50_degree_load() -> Wrench {
    Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::zeros())
}

#[test]
fn tip_position_converges_spectrally_in_n() {
    let rod = paper_rod();
    let w = paper_50_degree_load();
    let l = rod.length();
    for order in [MagnusOrder::Four, MagnusOrder::Six] {
        let tips: Vec<_> = (2..=16)
            .step_by(2)
            .map(|n| solve(&rod, n, order, &w).world_from_tip())
            .collect();
        let gaps: Vec<f64> = tips.windows(2).map(|t| tip_gap(&t[0], &t[1]) / l).collect();
        let shown: Vec<String> = gaps.iter().map(|g| format!("{g:.2e}")).collect();
        eprintln!("{order:?}: |p_n(L) − p_(n+2)(L)| / L for n = 2, 4, …, 14: {shown:?}");
        match order {
            // Spectral (geometric) decrease until the sixth-order Magnus error is reached.
            MagnusOrder::Six => {
                for g in gaps.windows(2) {
                    assert!(g[1] < g[0] / 3.0 || g[1] < 1e-9, "{order:?}: {gaps:?}");
                }
            }
            // Fourth order: spectral at first, then the O(h⁴) Magnus error takes over (as in the
            // paper's Table III, where n ≥ 8 stops improving for order 4): still monotone.
            MagnusOrder::Four => {
                assert!(
                    gaps[1] < gaps[0] / 3.0 && gaps[2] < gaps[1] / 3.0,
                    "{gaps:?}"
                );
                for g in gaps.windows(2) {
                    assert!(g[1] < g[0], "{order:?}: {gaps:?}");
                }
            }
        }
    }
}

#[test]
fn n16_matches_fine_rk4_shooting_on_the_50_degree_load() {
    let rod = paper_rod();
    let w = paper_50_degree_load();
    let l = rod.length();
    let s = solve(&rod, 16, MagnusOrder::Six, &w);
    let (p, r, u0) = rk4_shooting(&rod, &w, s.sample(0.0).unwrap().curvature, 2000).unwrap();
    let tip = s.world_from_tip();
    let ep = (tip.translation.vector - p).norm() / l;
    let er = (tip.rotation.matrix() - r).norm();
    eprintln!("n = 16 vs RK4: e_p = {ep:.2e} L, ‖ΔR‖_F = {er:.2e}");
    assert!(ep < 1e-9, "{ep:e}");
    assert!(er < 1e-8, "{er:e}");
    // Between the nodes as well: pose and curvature at interior arc lengths.
    for q in [0.037, 0.1, 0.1234, 0.19] {
        let (pq, rq, uq) = integrate_to(&rod, &w, &u0, q, 2000);
        let sq = s.sample(q).unwrap();
        assert!(
            (sq.world_from_body.translation.vector - pq).norm() < 1e-9 * l,
            "s = {q}"
        );
        assert!(
            (sq.world_from_body.rotation.matrix() - rq).norm() < 1e-8,
            "s = {q}"
        );
        assert!(
            (sq.curvature - uq).norm() < 1e-6 * uq.norm(),
            "s = {q}: {} vs {uq}",
            sq.curvature
        );
    }
    // Tip angle 50° (the elliptic-integral case): the tangent's angle from the base axis.
    let tangent = tip.rotation * Vector3::z();
    let angle = tangent.y.atan2(tangent.z).to_degrees();
    eprintln!("tip angle under the 50° elliptic-integral load: {angle:.4}°");
    assert!((angle - 50.0).abs() < 0.1, "{angle}");
}

#[test]
fn spatial_load_with_distributed_force_matches_rk4_shooting() {
    let rod = general_rod();
    let l = rod.length();
    let w = Wrench::new(
        Vector3::new(0.3, -0.6, 0.2),
        Vector3::new(0.01, 0.02, -0.015),
    );
    for (n, order, tol) in [(16, MagnusOrder::Six, 1e-9), (12, MagnusOrder::Four, 1e-6)] {
        let s = solve(&rod, n, order, &w);
        let (p, r, _) = rk4_shooting(&rod, &w, s.sample(0.0).unwrap().curvature, 2000).unwrap();
        let tip = s.world_from_tip();
        let ep = (tip.translation.vector - p).norm() / l;
        let er = (tip.rotation.matrix() - r).norm();
        eprintln!("general rod, n = {n}, {order:?}: e_p = {ep:.2e} L, ‖ΔR‖_F = {er:.2e}");
        assert!(ep < tol && er < 10.0 * tol, "n = {n}: {ep:e} {er:e}");
    }
}

#[test]
fn combined_benchmark_load_matches_rk4_shooting() {
    // One of the paper's 729 benchmark wrenches, with a rotated base.
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.0, 0.0, 0.0),
        Rotation3::from_scaled_axis(Vector3::new(0.0, 0.5, 0.0)),
    );
    let rod = paper_rod().with_base_pose(base);
    let w = Wrench::new(Vector3::new(1.0, -1.0, 1.0), Vector3::new(0.5, 0.0, -0.5));
    let s = solve(&rod, 16, MagnusOrder::Six, &w);
    let (p, _, _) = rk4_shooting(&rod, &w, s.sample(0.0).unwrap().curvature, 2000).unwrap();
    let ep = (s.world_from_tip().translation.vector - p).norm() / rod.length();
    eprintln!("combined load, n = 16: e_p = {ep:.2e} L");
    assert!(ep < 1e-8, "{ep:e}");
}

#[test]
fn elliptic_integral_loads_give_20_50_80_degree_tip_angles() {
    // Collocation paper, sec. VII / Fig. 4a: forces from the elliptic-integral solution for tip
    // angles 20°, 50°, 80° (printed to three digits, so the angles agree to a few hundredths).
    let rod = paper_rod();
    for (fy, fz, angle) in [(1.04, 0.104, 20.0), (3.63, 0.362, 50.0), (18.9, 1.89, 80.0)] {
        let w = Wrench::new(Vector3::new(0.0, fy, fz), Vector3::zeros());
        let s = solve(&rod, 10, MagnusOrder::Six, &w);
        let tangent = s.world_from_tip().rotation * Vector3::z();
        let got = tangent.y.atan2(tangent.z).to_degrees();
        let (p, _, _) = rk4_shooting(&rod, &w, s.sample(0.0).unwrap().curvature, 2000).unwrap();
        let ep = (s.world_from_tip().translation.vector - p).norm() / rod.length();
        eprintln!(
            "f = [0, {fy}, {fz}] N: tip angle {got:.4}° (elliptic {angle}°), n = 10 vs RK4 e_p = {ep:.2e} L"
        );
        assert!((got - angle).abs() < 0.1, "{got}");
        // The paper: agreement with shooting within 0.003 % of L for n = 10.
        assert!(ep < 3e-5, "{ep:e}");
    }
}
