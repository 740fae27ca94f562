//! The compliance of the collocation solution by the implicit-function theorem
//! (`CollocationSolver::compliance`, `compliance_at`) against (a) central differences of the
//! collocation solve itself, (b) derivative propagation of the Jacobian paper on the same rod,
//! (c) Euler–Bernoulli small-deflection values, (d) the symmetry of the force block under a
//! conservative load, (e) a precurved rod under a distributed load on a rotated base and (f)
//! interior arc lengths.

#[path = "collocation_support.rs"]
mod support;

use cosserat::jacobian::{
    Integrator, JacobianMethod, JacobianOptions, JacobianResult, rod_compliance,
};
use cosserat::solver::NewtonOptions;
use cosserat::solver::collocation::{
    CollocationCompliance, CollocationOptions, CollocationSolver, MagnusOrder, OmittedEquation,
};
use cosserat::{Rod, RodSolver, Wrench};
use cosserat_lie::so3;
use nalgebra::{IsometryMatrix3, Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};
use support::{general_rod, paper_rod};

fn solver(rod: &Rod, nodes: usize, order: MagnusOrder) -> CollocationSolver {
    solver_with(rod, nodes, order, OmittedEquation::default())
}

fn solver_with(
    rod: &Rod,
    nodes: usize,
    order: MagnusOrder,
    omitted_equation: OmittedEquation,
) -> CollocationSolver {
    CollocationSolver::new(
        rod,
        CollocationOptions {
            nodes,
            magnus_order: order,
            omitted_equation,
            newton: NewtonOptions {
                residual_tolerance: 1e-13,
                ..NewtonOptions::default()
            },
        },
    )
    .unwrap()
}

/// A general 3-D tip wrench: about 40° of tip rotation on the paper rod.
fn wrench_3d() -> Wrench {
    Wrench::new(
        Vector3::new(0.4, -0.3, 0.2),
        Vector3::new(0.02, 0.03, -0.01),
    )
}

fn rel(a: &Matrix6<f64>, b: &Matrix6<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn rel3(a: &Matrix3x6<f64>, b: &Matrix3x6<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// The wrench component c moved by `h`.
fn perturbed(w: &Wrench, c: usize, h: f64) -> Wrench {
    let mut v = Vector6::new(
        w.force.x, w.force.y, w.force.z, w.moment.x, w.moment.y, w.moment.z,
    );
    v[c] += h;
    Wrench::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    )
}

/// Central differences of the collocation solve at the arc lengths `s`: each wrench component
/// is moved by ± 1e-4 of its natural scale (`EI/L²`, `EI/L`) and the BVP re-solved from the
/// solution; the spatial column is `[∂p − ω × p; ω]` with `ω = (∂R Rᵀ)^∨`.
fn fd_compliance(
    solver: &mut CollocationSolver,
    w: &Wrench,
    s: &[f64],
) -> Vec<(Matrix6<f64>, Matrix3x6<f64>)> {
    let rod = solver.rod().clone();
    let (l, ei) = (rod.length(), rod.stiffness().x);
    solver.solve(w).unwrap();
    let x0 = solver.unknowns().to_vec();
    let g0: Vec<IsometryMatrix3<f64>> = s
        .iter()
        .map(|&s| solver.sample(s).unwrap().world_from_body)
        .collect();
    let mut out = vec![(Matrix6::zeros(), Matrix3x6::zeros()); s.len()];
    for c in 0..6 {
        let h = 1e-4 * if c < 3 { ei / (l * l) } else { ei / l };
        let mut poses = [Vec::new(), Vec::new()];
        for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
            solver.set_unknowns(&x0).unwrap();
            solver
                .solve_from_current(&perturbed(w, c, sign * h))
                .unwrap();
            poses[k] = s
                .iter()
                .map(|&s| solver.sample(s).unwrap().world_from_body)
                .collect();
        }
        for (i, g) in g0.iter().enumerate() {
            let (gp, gm) = (&poses[0][i], &poses[1][i]);
            let dp = (gp.translation.vector - gm.translation.vector) / (2.0 * h);
            let dr = (gp.rotation.matrix() - gm.rotation.matrix()) / (2.0 * h);
            let omega = so3::vee(&(dr * g.rotation.matrix().transpose()));
            let v = dp - omega.cross(&g.translation.vector);
            let col = Vector6::new(v.x, v.y, v.z, omega.x, omega.y, omega.z);
            out[i].0.set_column(c, &col);
            out[i].1.set_column(c, &dp);
        }
    }
    // Back to the unperturbed solution.
    solver.set_unknowns(&x0).unwrap();
    solver.solve_from_current(w).unwrap();
    out
}

/// DP5 at 0.5 mm: the integrator's own error is far below collocation's.
fn propagation_options(arc_lengths: &[f64]) -> JacobianOptions {
    JacobianOptions {
        integrator: Integrator::Rk45 { step: 5e-4 },
        arc_lengths: arc_lengths.to_vec(),
        ..JacobianOptions::default()
    }
}

/// Derivative propagation by [`rod_compliance`] (its shooting solve starts from the straight rod).
fn propagation(rod: &Rod, w: &Wrench, arc_lengths: &[f64]) -> JacobianResult {
    let opts = propagation_options(arc_lengths);
    rod_compliance(rod, w, JacobianMethod::DerivativePropagation, &opts).unwrap()
}

#[test]
fn matches_central_differences_of_the_collocation_solve() {
    for (name, rod, w, nodes, order, omitted) in [
        (
            "paper rod",
            paper_rod(),
            wrench_3d(),
            10,
            MagnusOrder::Six,
            OmittedEquation::NearestBase,
        ),
        (
            "paper rod, paper's eq. 13 rows",
            paper_rod(),
            wrench_3d(),
            8,
            MagnusOrder::Six,
            OmittedEquation::NearestTip,
        ),
        (
            "general rod",
            general_rod(),
            Wrench::new(
                Vector3::new(0.3, -0.5, 0.8),
                Vector3::new(0.02, -0.01, 0.03),
            ),
            7,
            MagnusOrder::Four,
            OmittedEquation::NearestBase,
        ),
    ] {
        let mut solver = solver_with(&rod, nodes, order, omitted);
        let l = rod.length();
        // The tip, a collocation node (a step boundary) and two points inside steps.
        let arc = [l, solver.grid().nodes()[3], 0.37 * l, 0.91 * l];
        let fd = fd_compliance(&mut solver, &w, &arc);
        let mut got = vec![
            CollocationCompliance {
                s: 0.0,
                world_from_body: IsometryMatrix3::identity(),
                compliance: Matrix6::zeros(),
                position_compliance: Matrix3x6::zeros(),
            };
            arc.len()
        ];
        solver.compliances_at(&arc, &mut got).unwrap();
        assert_eq!(solver.compliance().unwrap(), got[0].compliance);
        for (i, g) in got.iter().enumerate() {
            let (e, ep) = (
                rel(&g.compliance, &fd[i].0),
                rel3(&g.position_compliance, &fd[i].1),
            );
            eprintln!(
                "{name}, n = {nodes}, order {}: s = {:.4} m: IFT vs FD {e:.2e} (C^s), {ep:.2e} (∂p/∂w)",
                order.as_number(),
                arc[i]
            );
            assert!(e < 1e-6 && ep < 1e-6, "s = {}: {e:e} {ep:e}", arc[i]);
            let sample = solver.sample(arc[i]).unwrap().world_from_body;
            assert!((sample.to_homogeneous() - g.world_from_body.to_homogeneous()).norm() < 1e-14);
        }
    }
}

#[test]
fn agrees_with_derivative_propagation_to_the_discretisation_error() {
    let rod = paper_rod();
    // A general 3-D wrench and the collocation paper's 50° planar load.
    // The collocation paper's planar loads give tip angles of 50° and 80°.
    for (name, w, bounds) in [
        ("3-D wrench", wrench_3d(), (1e-6, 1e-8)),
        (
            "50° load",
            Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::zeros()),
            (1e-6, 1e-8),
        ),
        (
            "80° load",
            Wrench::new(Vector3::new(0.0, 18.9, 1.89), Vector3::zeros()),
            (1e-4, 1e-6),
        ),
    ] {
        let dp = propagation(&rod, &w, &[]);
        for (nodes, bound) in [(10, bounds.0), (16, bounds.1)] {
            let mut s = solver(&rod, nodes, MagnusOrder::Six);
            s.solve(&w).unwrap();
            let u0 = s.sample(0.0).unwrap().curvature;
            // Both on the branch connected to the unloaded rod (`rod_compliance` seeds its BVP
            // with the load-stepped shooting solution; a single Newton solve from the straight
            // rod lands on a looped branch under the 80° load).
            let gap = (dp.tip.world_from_body.translation.vector
                - s.world_from_tip().translation.vector)
                .norm();
            assert!(
                gap < 1e-3 * rod.length(),
                "{name}: tips {gap:.2e} m apart, u(0) {:?} vs {:?}",
                dp.unknowns,
                u0.as_slice()
            );
            let c = s.compliance().unwrap();
            let tip = s.compliance_at(rod.length()).unwrap();
            let e = rel(&c, &dp.tip.compliance);
            let ep = rel3(&tip.position_compliance, &dp.tip.position_compliance);
            let pose = (tip.world_from_body.translation.vector
                - dp.tip.world_from_body.translation.vector)
                .norm()
                / rod.length();
            eprintln!(
                "{name}, n = {nodes}: IFT vs derivative propagation {e:.2e} (C^s), {ep:.2e} (∂p/∂w); tip position {pose:.2e} L"
            );
            assert!(e < bound && ep < bound, "n = {nodes}: {e:e} {ep:e}");
        }
    }
}

#[test]
fn tiny_load_gives_euler_bernoulli_compliance() {
    let rod = paper_rod();
    let (l, ei, gj) = (rod.length(), rod.stiffness().x, rod.stiffness().z);
    let mut s = solver(&rod, 10, MagnusOrder::Six);
    s.solve(&Wrench::new(
        Vector3::new(1e-7, -1e-7, 0.0),
        Vector3::new(0.0, 1e-8, 0.0),
    ))
    .unwrap();
    let tip = s.compliance_at(l).unwrap();
    let (pc, c) = (&tip.position_compliance, &tip.compliance);
    let close = |a: f64, b: f64, what: &str| {
        assert!((a - b).abs() < 1e-6 * b.abs(), "{what}: {a:e} vs {b:e}");
    };
    let bend = l.powi(3) / (3.0 * ei);
    let couple = l * l / (2.0 * ei);
    close(pc[(0, 0)], bend, "∂p_x/∂f_x = L³/3EI");
    close(pc[(1, 1)], bend, "∂p_y/∂f_y = L³/3EI");
    close(pc[(1, 3)], -couple, "∂p_y/∂l_x = −L²/2EI");
    close(pc[(0, 4)], couple, "∂p_x/∂l_y = L²/2EI");
    close(c[(3, 1)], -couple, "∂ω_x/∂f_y = −L²/2EI");
    close(c[(4, 0)], couple, "∂ω_y/∂f_x = L²/2EI");
    close(c[(3, 3)], l / ei, "∂ω_x/∂l_x = L/EI");
    close(c[(5, 5)], l / gj, "∂ω_z/∂l_z = L/GJ");
    // Inextensible: the axial force does not move the tip.
    assert!(pc[(2, 2)].abs() < 1e-9 * bend);
    // At the base nothing moves.
    let base = s.compliance_at(0.0).unwrap();
    assert_eq!(base.compliance, Matrix6::zeros());
}

#[test]
fn force_block_is_symmetric_under_a_pure_force_and_not_with_a_moment() {
    let rod = paper_rod();
    let mut s = solver(&rod, 12, MagnusOrder::Six);
    let asym = |s: &mut CollocationSolver, w: &Wrench| {
        s.solve(w).unwrap();
        let tip = s.compliance_at(s.rod().length()).unwrap();
        let b: Matrix3<f64> = tip
            .position_compliance
            .fixed_view::<3, 3>(0, 0)
            .into_owned();
        (b - b.transpose()).norm() / b.norm()
    };
    let pure = Wrench::new(Vector3::new(1.0, -0.6, 0.4), Vector3::zeros());
    let a = asym(&mut s, &pure);
    eprintln!("pure force, n = 12: asymmetry of ∂p/∂f {a:.2e}");
    // The continuous problem is exactly symmetric; the collocation solution (not a variational
    // discretisation) to its discretisation error, which shrinks with n.
    assert!(a < 1e-8, "{a:e}");
    let a16 = asym(&mut solver(&rod, 16, MagnusOrder::Six), &pure);
    eprintln!("pure force, n = 16: asymmetry of ∂p/∂f {a16:.2e}");
    assert!(a16 < a, "{a16:e}");
    assert!(s.world_from_tip().translation.vector.x > 0.03); // large deflection
    // Gravity-like distributed forces are conservative too.
    let heavy = general_rod();
    let mut h = solver(&heavy, 12, MagnusOrder::Six);
    let a = asym(
        &mut h,
        &Wrench::new(Vector3::new(0.2, 0.1, -0.3), Vector3::zeros()),
    );
    eprintln!("precurved rod under a distributed force, n = 12: asymmetry of ∂p/∂f {a:.2e}");
    assert!(a < 1e-8, "{a:e}");
    // A world-fixed tip moment is not.
    let with_moment = Wrench::new(pure.force, Vector3::new(0.05, 0.08, -0.03));
    let a = asym(&mut s, &with_moment);
    eprintln!("with a tip moment: asymmetry of ∂p/∂f {a:.2e}");
    assert!(a > 1e-3, "{a:e}");
}

#[test]
fn precurved_loaded_rod_on_a_rotated_base_agrees_with_derivative_propagation() {
    let rod = general_rod();
    let w = Wrench::new(
        Vector3::new(0.3, -0.5, 0.8),
        Vector3::new(0.02, -0.01, 0.03),
    );
    let dp = propagation(&rod, &w, &[]);
    for (nodes, bound) in [(10, 1e-6), (16, 1e-8)] {
        let mut s = solver(&rod, nodes, MagnusOrder::Six);
        s.solve(&w).unwrap();
        let tip = s.compliance_at(rod.length()).unwrap();
        let e = rel(&tip.compliance, &dp.tip.compliance);
        let ep = rel3(&tip.position_compliance, &dp.tip.position_compliance);
        eprintln!(
            "general rod, n = {nodes}: IFT vs derivative propagation {e:.2e} (C^s), {ep:.2e} (∂p/∂w)"
        );
        assert!(e < bound && ep < bound, "n = {nodes}: {e:e} {ep:e}");
    }
}

#[test]
fn interior_arc_lengths_agree_with_derivative_propagation_samples() {
    let rod = general_rod();
    let l = rod.length();
    let w = wrench_3d();
    let mut s = solver(&rod, 16, MagnusOrder::Six);
    s.solve(&w).unwrap();
    let arc = [0.05 * l, s.grid().nodes()[5], 0.5 * l, 0.83 * l];
    let dp = propagation(&rod, &w, &arc);
    let mut got = vec![
        CollocationCompliance {
            s: 0.0,
            world_from_body: IsometryMatrix3::identity(),
            compliance: Matrix6::zeros(),
            position_compliance: Matrix3x6::zeros(),
        };
        arc.len()
    ];
    s.compliances_at(&arc, &mut got).unwrap();
    for (g, d) in got.iter().zip(&dp.samples) {
        assert_eq!(g.s, d.s);
        let e = rel(&g.compliance, &d.compliance);
        let ep = rel3(&g.position_compliance, &d.position_compliance);
        eprintln!(
            "s = {:.4} m: IFT vs derivative propagation {e:.2e} (C^s), {ep:.2e} (∂p/∂w)",
            g.s
        );
        assert!(e < 1e-8 && ep < 1e-8, "s = {}: {e:e} {ep:e}", g.s);
    }
    // Mismatched output lengths are an error, not a panic.
    assert!(s.compliances_at(&arc, &mut got[..2]).is_err());
}
