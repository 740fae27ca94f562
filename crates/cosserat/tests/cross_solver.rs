//! The two solvers against the analytic references and against each other: the collocation
//! paper's Fig. 4 checks (elliptic integrals, pure moments), random wrenches on rods with
//! precurvature, distributed load and a base pose, rotation invariance, warm starts, the
//! continuation fallback and the typed non-convergence error.

use cosserat::reference::cantilever::{ElasticaCantilever, force_angle};
use cosserat::reference::pure_moment::PureMomentRod;
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::solver::{NewtonOptions, Termination};
use cosserat::{CrossSection, Material, Rod, RodSolver, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};

/// The collocation paper's rod (CONVENTIONS.md).
fn nitinol() -> Rod {
    cosserat::fixtures::paper_rod()
}

fn collocation(rod: &Rod, nodes: usize, order: MagnusOrder) -> CollocationSolver {
    CollocationSolver::new(
        rod,
        CollocationOptions {
            nodes,
            magnus_order: order,
            ..CollocationOptions::default()
        },
    )
    .unwrap()
}

fn shooting(rod: &Rod, tolerance: f64) -> ShootingSolver {
    ShootingSolver::new(
        rod,
        ShootingOptions::with_integrator(IntegratorKind::DormandPrince45 { tolerance }),
    )
    .unwrap()
}

/// A small deterministic generator (xorshift) so the random cases are reproducible.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(), self.uniform(), self.uniform()) * scale
    }
}

/// Both solvers at their default settings, with at most `max_iterations` Newton iterations per
/// attempt.
fn default_solvers_with_iterations(
    rod: &Rod,
    max_iterations: usize,
) -> (CollocationSolver, ShootingSolver) {
    let newton = NewtonOptions {
        max_iterations,
        ..NewtonOptions::default()
    };
    let c = CollocationSolver::new(
        rod,
        CollocationOptions {
            newton,
            ..CollocationOptions::default()
        },
    )
    .unwrap();
    let s = ShootingSolver::new(
        rod,
        ShootingOptions {
            newton,
            ..ShootingOptions::default()
        },
    )
    .unwrap();
    (c, s)
}

/// The angle (rad) of `a⁻¹ b`, accurate near zero (unlike `acos` of the trace).
fn angle(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    cosserat_lie::so3::log(&(a.inverse() * b)).norm()
}

fn tip_distance(a: &dyn RodSolver, b: &IsometryMatrix3<f64>) -> f64 {
    (a.world_from_tip().translation.vector - b.translation.vector).norm()
}

#[test]
fn both_solvers_hit_the_elliptic_tip_positions_of_fig_4a() {
    let rod = nitinol();
    let l = rod.length();
    let elastica = ElasticaCantilever::from_rod(&rod).unwrap();
    let phi = force_angle(1.0, 0.1).unwrap();
    let mut c = collocation(&rod, 10, MagnusOrder::Six);
    // Dormand–Prince at a tight tolerance (the single-rod issue's 1e-8 L check); the default
    // tolerance (1e-8) is checked to the same bound in `shooting_physics.rs`.
    let mut s = shooting(&rod, 1e-11);
    for degrees in [20.0_f64, 50.0, 80.0] {
        let exact = elastica.with_tip_angle(degrees.to_radians(), phi).unwrap();
        let load = Wrench::new(exact.force(), Vector3::zeros());
        c.solve_from_straight(&load).unwrap();
        s.solve_from_straight(&load).unwrap();
        let ec = tip_distance(&c, &exact.world_from_tip()) / l;
        let es = tip_distance(&s, &exact.world_from_tip()) / l;
        if degrees < 60.0 {
            assert!(
                ec < 1e-6,
                "{degrees}°: collocation n = 10 tip error {ec:.3e} L"
            );
        } else {
            // At 80° the n = 10 interpolant's own error is 2.7e-5 L — the paper's "0.003 % of
            // arc length" agreement; 1e-6 L takes n = 14 (spectral convergence, measured in
            // `collocation_converges_spectrally_to_the_shooting_reference`).
            assert!(
                ec < 3e-5,
                "{degrees}°: collocation n = 10 tip error {ec:.3e} L"
            );
            let mut fine = collocation(&rod, 14, MagnusOrder::Six);
            fine.solve_from_straight(&load).unwrap();
            let ef = tip_distance(&fine, &exact.world_from_tip()) / l;
            assert!(
                ef < 1e-6,
                "{degrees}°: collocation n = 14 tip error {ef:.3e} L"
            );
        }
        assert!(
            es < 1e-8,
            "{degrees}°: shooting (tolerance 1e-11) tip error {es:.3e} L"
        );
        // The tip rotation too: the tip tangent is turned by the tip angle.
        let er = angle(&c.world_from_tip().rotation, &exact.tip_rotation());
        assert!(
            er < 2e-4,
            "{degrees}°: collocation tip rotation error {er:.3e} rad"
        );
    }
}

#[test]
fn both_solvers_match_the_pure_moment_closed_form_along_the_rod() {
    let rod = nitinol();
    let l = rod.length();
    let ei = rod.stiffness().x;
    let mut c = collocation(&rod, 10, MagnusOrder::Six);
    let mut s = shooting(&rod, 1e-12);
    // Planar (constant curvature) and spatial (with the extra twist of a moment along the rod).
    for moment in [
        Vector3::new(-std::f64::consts::FRAC_PI_2 * ei / l, 0.0, 0.0),
        Vector3::new(0.1, -0.2, 0.05),
    ] {
        let exact = PureMomentRod::from_rod(&rod, moment).unwrap();
        let load = Wrench::new(Vector3::zeros(), moment);
        c.solve_from_straight(&load).unwrap();
        s.solve_from_straight(&load).unwrap();
        for k in 0..=8 {
            let at = l * k as f64 / 8.0;
            let t = exact.world_from_body(at).unwrap();
            for (solver, tol) in [(&c as &dyn RodSolver, 1e-9), (&s as &dyn RodSolver, 1e-9)] {
                let x = solver.sample(at).unwrap();
                let dp = (x.world_from_body.translation.vector - t.translation.vector).norm() / l;
                let dr = angle(&x.world_from_body.rotation, &t.rotation);
                assert!(
                    dp < tol && dr < tol,
                    "{}: s = {at}: {dp:.2e} L, {dr:.2e} rad",
                    solver.name()
                );
                let exact_u = exact.curvature(at).unwrap();
                let du = (x.curvature - exact_u).norm() / exact_u.norm();
                assert!(
                    du < 1e-9,
                    "{}: relative curvature error {du:.2e}",
                    solver.name()
                );
                // m(s) = l everywhere under a pure tip moment.
                assert!((x.internal_moment - moment).norm() < 1e-7 * moment.norm());
            }
        }
    }
}

#[test]
fn solvers_agree_on_random_wrenches_with_precurvature_gravity_and_base_pose() {
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.01, -0.02, 0.03),
        Rotation3::new(Vector3::new(0.3, -0.5, 0.2)),
    );
    let rod = Rod::builder(
        0.15,
        CrossSection::tube(0.4e-3, 0.8e-3).unwrap(),
        Material::new(60e9, 23.1e9).unwrap(),
    )
    .precurvature(Vector3::new(4.0, -1.0, 0.0))
    .gravity(6450.0, Vector3::new(0.0, 0.0, -9.81))
    .distributed_force(Vector3::new(0.02, 0.0, 0.0))
    .base_pose(base)
    .build()
    .unwrap();
    let l = rod.length();
    let mut c = collocation(&rod, 14, MagnusOrder::Six);
    let mut s = shooting(&rod, 1e-12);
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for _ in 0..8 {
        let load = Wrench::new(rng.vector(0.3), rng.vector(0.01));
        c.solve_from_straight(&load).unwrap();
        s.solve_from_straight(&load).unwrap();
        for k in 0..=4 {
            let at = l * k as f64 / 4.0;
            let (a, b) = (c.sample(at).unwrap(), s.sample(at).unwrap());
            let dp = (a.world_from_body.translation.vector - b.world_from_body.translation.vector)
                .norm()
                / l;
            let dr = angle(&a.world_from_body.rotation, &b.world_from_body.rotation);
            assert!(
                dp < 1e-7 && dr < 1e-6,
                "{load:?} at s = {at}: {dp:.2e} L, {dr:.2e} rad"
            );
        }
        // The base frame is the scenario's base pose.
        let b0 = s.sample(0.0).unwrap().world_from_body;
        assert!((b0.translation.vector - base.translation.vector).norm() < 1e-15);
    }
}

#[test]
fn rotating_base_and_loads_together_rotates_the_solution() {
    let q = Rotation3::new(Vector3::new(-0.4, 1.1, 0.7));
    let rod = nitinol();
    let turned = rod.with_base_pose(IsometryMatrix3::from_parts(Translation3::identity(), q));
    let load = Wrench::new(Vector3::new(0.4, -0.8, 0.3), Vector3::new(0.05, 0.1, -0.02));
    let turned_load = Wrench::new(q * load.force, q * load.moment);
    let solvers: [(Box<dyn RodSolver>, Box<dyn RodSolver>); 2] = [
        (
            Box::new(collocation(&rod, 10, MagnusOrder::Four)),
            Box::new(collocation(&turned, 10, MagnusOrder::Four)),
        ),
        (
            Box::new(shooting(&rod, 1e-11)),
            Box::new(shooting(&turned, 1e-11)),
        ),
    ];
    for (mut a, mut b) in solvers {
        a.solve_from_straight(&load).unwrap();
        b.solve_from_straight(&turned_load).unwrap();
        let (ta, tb) = (a.world_from_tip(), b.world_from_tip());
        let dp = (q * ta.translation.vector - tb.translation.vector).norm();
        let dr = angle(&(q * ta.rotation), &tb.rotation);
        assert!(
            dp < 1e-12 && dr < 1e-10,
            "{}: {dp:.2e} m, {dr:.2e} rad",
            a.name()
        );
    }
}

#[test]
fn zero_load_gives_the_straight_rod() {
    let rod = nitinol();
    let solvers: [Box<dyn RodSolver>; 2] = [
        Box::new(collocation(&rod, 6, MagnusOrder::Four)),
        Box::new(shooting(&rod, 1e-10)),
    ];
    for mut solver in solvers {
        let stats = solver.solve_from_straight(&Wrench::zero()).unwrap();
        assert!(stats.termination.converged());
        for k in 0..=4 {
            let at = rod.length() * k as f64 / 4.0;
            let x = solver.sample(at).unwrap();
            let p = x.world_from_body.translation.vector;
            assert!(
                (p - Vector3::new(0.0, 0.0, at)).norm() < 1e-15,
                "{}: {p:?}",
                solver.name()
            );
            assert!(x.world_from_body.rotation.angle() < 1e-15);
            assert!(x.curvature.norm() < 1e-15 && x.internal_moment.norm() < 1e-15);
        }
    }
}

#[test]
fn rotating_the_load_about_the_base_axis_rotates_the_solution() {
    // The rod is axisymmetric about its straight axis (base z), so turning the load by Rz(γ)
    // turns the whole equilibrium by Rz(γ).
    let rod = nitinol();
    let load = Wrench::new(
        Vector3::new(0.7, -0.4, 0.3),
        Vector3::new(0.08, 0.05, -0.03),
    );
    for gamma in [0.3_f64, 2.0, -2.9] {
        let q = Rotation3::from_axis_angle(&Vector3::z_axis(), gamma);
        let turned = Wrench::new(q * load.force, q * load.moment);
        let solvers: [Box<dyn RodSolver>; 2] = [
            Box::new(collocation(&rod, 10, MagnusOrder::Six)),
            Box::new(shooting(&rod, 1e-11)),
        ];
        for mut solver in solvers {
            solver.solve_from_straight(&load).unwrap();
            let (ta, sa) = (solver.world_from_tip(), solver.sample(0.07).unwrap());
            solver.solve_from_straight(&turned).unwrap();
            let (tb, sb) = (solver.world_from_tip(), solver.sample(0.07).unwrap());
            for (a, b) in [(ta, tb), (sa.world_from_body, sb.world_from_body)] {
                let dp = (q * a.translation.vector - b.translation.vector).norm();
                // R_b = Q R_a Qᵀ (so R_b(0) = I) and u_b = Q u_a, which solves the same
                // equations because K = diag(EI, EI, GJ) is invariant under Q = Rz(γ).
                let dr = angle(&(q * a.rotation * q.inverse()), &b.rotation);
                assert!(
                    dp < 1e-12 && dr < 1e-10,
                    "{} γ = {gamma}: {dp:.2e} m, {dr:.2e}",
                    solver.name()
                );
            }
        }
    }
}

#[test]
fn warm_starts_converge_in_few_iterations() {
    let rod = nitinol();
    let solvers: [Box<dyn RodSolver>; 2] = [
        Box::new(collocation(&rod, 10, MagnusOrder::Six)),
        Box::new(shooting(&rod, 1e-10)),
    ];
    for mut solver in solvers {
        let load = Wrench::new(Vector3::new(0.5, 1.0, -0.5), Vector3::new(0.0, 0.1, 0.05));
        let cold = solver.solve_from_straight(&load).unwrap();
        let warm = solver.solve(&load.scaled(1.02)).unwrap();
        assert!(warm.iterations <= 3, "{}: {warm:?}", solver.name());
        assert!(warm.iterations < cold.iterations, "{}", solver.name());
        assert_eq!(warm.continuation_steps, 0);
        // Re-solving the current load is free.
        let again = solver.solve(&load.scaled(1.02)).unwrap();
        assert!(again.iterations <= 1, "{}: {again:?}", solver.name());
    }
}

#[test]
fn large_load_changes_are_stepped_and_stay_on_the_natural_branch() {
    // The 80° elliptic case: solved in one Newton solve from the straight rod, shooting lands on a
    // looped branch with a smaller base curvature; load stepping follows the branch from zero load.
    let rod = nitinol();
    let exact = ElasticaCantilever::from_rod(&rod)
        .unwrap()
        .with_tip_angle(80f64.to_radians(), force_angle(1.0, 0.1).unwrap())
        .unwrap();
    let load = Wrench::new(exact.force(), Vector3::zeros());
    let steps = cosserat::solver::load_step_count(&rod, &Wrench::zero(), &load);
    assert_eq!(
        steps,
        7,
        "‖f‖ L²/EI = {}",
        cosserat::solver::load_change_size(&rod, &Wrench::zero(), &load)
    );
    let mut s = shooting(&rod, 1e-12);
    let mut c = collocation(&rod, 16, MagnusOrder::Six);
    for solver in [&mut s as &mut dyn RodSolver, &mut c] {
        let stats = solver.solve_from_straight(&load).unwrap();
        assert_eq!(stats.load_steps, 7);
        assert_eq!(stats.continuation_steps, 0);
        let e = tip_distance(solver, &exact.world_from_tip()) / rod.length();
        assert!(e < 1e-6, "{}: {e:.2e} L", solver.name());
    }
    // A small change is one step.
    let stats = s.solve(&load.scaled(1.01)).unwrap();
    assert_eq!(stats.load_steps, 1);
}

#[test]
fn continuation_rescues_a_solve_from_a_bad_state() {
    let rod = nitinol();
    let (mut c, mut s) = default_solvers_with_iterations(&rod, 6);
    let load = Wrench::new(Vector3::new(0.0, 1.5, 0.0), Vector3::new(0.1, 0.0, 0.0));
    for solver in [&mut c as &mut dyn RodSolver, &mut s] {
        // A current state far from any equilibrium (curvature 400 /m, tip wrench zero): the
        // warm-started solve fails within 6 iterations, the restart from the straight rod does not.
        let garbage = vec![400.0; solver.unknowns().len()];
        solver.set_unknowns(&garbage).unwrap();
        let stats = solver.solve(&load).unwrap();
        assert!(
            stats.continuation_steps >= 4,
            "{}: {stats:?}",
            solver.name()
        );
        assert!(stats.termination.converged());
    }
    let d = (c.world_from_tip().translation.vector - s.world_from_tip().translation.vector).norm();
    assert!(d < 1e-6 * rod.length(), "{d:.2e} m");
}

#[test]
fn non_convergence_is_a_typed_error_with_the_last_iterate() {
    let rod = nitinol();
    let (mut c, mut s) = default_solvers_with_iterations(&rod, 1);
    let load = Wrench::new(Vector3::new(0.0, 20.0, 2.0), Vector3::new(0.5, -0.5, 0.2));
    for solver in [&mut c as &mut dyn RodSolver, &mut s] {
        match solver.solve_from_straight(&load) {
            Err(SolveError::DidNotConverge {
                reason,
                residual_norm,
                last_iterate,
                continuation_tried,
                iterations,
            }) => {
                assert_eq!(reason, Termination::MaxIterations, "{}", solver.name());
                assert!(residual_norm > 1e-10 && residual_norm.is_finite());
                assert_eq!(last_iterate.len(), solver.unknowns().len());
                assert!(continuation_tried);
                assert!(iterations >= 2);
            }
            other => panic!("{}: expected DidNotConverge, got {other:?}", solver.name()),
        }
    }
    // Invalid loads are typed errors, not panics.
    let nan = Wrench::new(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    assert!(matches!(c.solve(&nan), Err(SolveError::Model(_))));
    assert!(matches!(s.solve(&nan), Err(SolveError::Model(_))));
}

#[test]
fn collocation_converges_spectrally_to_the_shooting_reference() {
    let rod = nitinol();
    let load = Wrench::new(Vector3::new(0.3, 1.0, 0.2), Vector3::new(0.05, -0.1, 0.02));
    let mut reference = shooting(&rod, 1e-13);
    reference.solve_from_straight(&load).unwrap();
    let tip = reference.world_from_tip();
    let mut errors = Vec::new();
    for nodes in [4, 6, 8, 10, 12] {
        let mut c = collocation(&rod, nodes, MagnusOrder::Six);
        c.solve_from_straight(&load).unwrap();
        errors.push(tip_distance(&c, &tip) / rod.length());
    }
    // Geometric decrease until the reference's own accuracy.
    for w in errors.windows(2) {
        assert!(w[1] < w[0] * 0.5 || w[1] < 1e-10, "{errors:?}");
    }
    assert!(errors[4] < 1e-8, "{errors:?}");
}
