//! The shooting solver against physics: closed-form shapes (straight rod, precurved arc, pure
//! moment), Euler–Bernoulli small deflection, the elliptic-integral cantilever, and rotation
//! invariance. The rod is the collocation paper's: E = 70 GPa, ν = 0.3, radius 1 mm, L = 0.2 m.

use approx::assert_relative_eq;
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{CrossSection, Material, Rod, RodBuilder, RodSolver, Wrench};
use cosserat_lie::so3;
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};

const L: f64 = 0.2;

fn builder() -> RodBuilder {
    Rod::builder(
        L,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
}

fn paper_rod() -> Rod {
    builder().build().unwrap()
}

/// Dormand–Prince at a tight tolerance: these tests check the physics to 1e-10.
fn solver(rod: &Rod) -> ShootingSolver {
    ShootingSolver::new(rod, tight()).unwrap()
}

fn tight() -> ShootingOptions {
    ShootingOptions::with_integrator(IntegratorKind::DormandPrince45 { tolerance: 1e-11 })
}

#[test]
fn unloaded_straight_rod_is_exact() {
    let rod = paper_rod();
    let mut s = solver(&rod);
    let stats = s.solve_from_straight(&Wrench::zero()).unwrap();
    assert_eq!(stats.iterations, 0);
    assert_eq!(s.unknowns(), &[0.0, 0.0, 0.0]);
    let tip = s.world_from_tip();
    assert_relative_eq!(
        tip.translation.vector,
        Vector3::new(0.0, 0.0, L),
        epsilon = 1e-15
    );
    assert_relative_eq!(*tip.rotation.matrix(), Matrix3::identity(), epsilon = 1e-15);
    let mid = s.sample(0.5 * L).unwrap();
    assert_relative_eq!(
        mid.world_from_body.translation.vector.z,
        0.5 * L,
        epsilon = 1e-15
    );
}

/// With no load the curvature stays u*, so `R(s) = exp(s û*)` and
/// `p(s) = ∫₀ˢ exp(σ û*) e₃ dσ = s J_l(s u*) e₃` (a circular helix; an arc without torsion).
#[test]
fn precurved_unloaded_rod_follows_the_closed_form() {
    for u_star in [Vector3::new(10.0, 0.0, 0.0), Vector3::new(4.0, -7.0, 3.0)] {
        let rod = builder().precurvature(u_star).build().unwrap();
        // (options, tolerance on p / L and R): DP45 at 1e-11 is good to a few 1e-12;
        // at 50 steps (h |u*| ≈ 0.04) RK4's error is about
        // 1e-9, AB4's (error constant 251/720) about 1e-7.
        for (options, tol) in [
            (tight(), 1e-9),
            (
                ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 50 }),
                1e-8,
            ),
            (
                ShootingOptions::with_integrator(IntegratorKind::AdamsBashforth4 { steps: 50 }),
                1e-6,
            ),
        ] {
            let mut s = ShootingSolver::new(&rod, options).unwrap();
            s.solve_from_straight(&Wrench::zero()).unwrap();
            assert_relative_eq!(
                Vector3::from_column_slice(s.unknowns()),
                u_star,
                epsilon = 1e-12
            );
            for &si in &[0.0, 0.037, 0.1, 0.163, L] {
                let x = s.sample(si).unwrap();
                let p = so3::left_jacobian(&(u_star * si)) * Vector3::z() * si;
                let r = so3::exp_matrix(&(u_star * si));
                assert_relative_eq!(x.world_from_body.translation.vector, p, epsilon = tol * L);
                assert_relative_eq!(*x.world_from_body.rotation.matrix(), r, epsilon = tol);
                // Unloaded, u' = −K⁻¹ û K (u − u*) vanishes at u = u*: exact for every method.
                assert_relative_eq!(x.curvature, u_star, epsilon = 1e-12);
                assert_relative_eq!(x.internal_moment, Vector3::zeros(), epsilon = 1e-12);
            }
        }
    }
}

/// A small tip force F ⟂ rod: Euler–Bernoulli gives the tip deflection F L³/(3EI) and slope
/// F L²/(2EI); the geometric nonlinearity changes them by O((δ/L)²) ≈ 1e-7 here.
#[test]
fn small_load_cantilever_matches_euler_bernoulli() {
    let rod = paper_rod();
    let ei = rod.stiffness().x;
    let f = 1e-3;
    let mut s = solver(&rod);
    s.solve(&Wrench::new(Vector3::new(0.0, f, 0.0), Vector3::zeros()))
        .unwrap();
    let tip = s.world_from_tip();
    let deflection = f * L.powi(3) / (3.0 * ei);
    assert_relative_eq!(tip.translation.vector.y, deflection, max_relative = 1e-5);
    assert!(tip.translation.vector.x.abs() < 1e-15);
    let slope = (tip.rotation * Vector3::z()).y;
    assert_relative_eq!(slope, f * L * L / (2.0 * ei), max_relative = 1e-5);
}

/// A world-frame tip moment l ⟂ rod bends it into a circular arc of radius EI/|l|, exactly:
/// every sample must lie on that circle, in the plane ⟂ l, with the arc's rotation.
#[test]
fn pure_planar_moment_gives_a_circular_arc() {
    let rod = paper_rod();
    let ei = rod.stiffness().x;
    let mut s = solver(&rod);
    for (magnitude, angle) in [(0.05, 0.0), (0.2, 1.0), (0.5, -2.5), (0.9, 2.0)] {
        let axis = Vector3::new(f64::cos(angle), f64::sin(angle), 0.0);
        let l = axis * magnitude;
        s.solve(&Wrench::new(Vector3::zeros(), l)).unwrap();
        let kappa = magnitude / ei;
        assert_relative_eq!(
            Vector3::from_column_slice(s.unknowns()),
            axis * kappa,
            epsilon = 1e-10 * kappa
        );
        for &si in &[0.05, 0.11, L] {
            let x = s.sample(si).unwrap();
            let r = so3::exp_matrix(&(axis * (kappa * si)));
            let p = so3::left_jacobian(&(axis * (kappa * si))) * Vector3::z() * si;
            assert_relative_eq!(x.world_from_body.translation.vector, p, epsilon = 1e-10 * L);
            assert_relative_eq!(*x.world_from_body.rotation.matrix(), r, epsilon = 1e-10);
            // The centre of curvature is at distance EI/l from every point.
            let centre = axis.cross(&Vector3::z()) / kappa;
            let radius = (x.world_from_body.translation.vector - centre).norm();
            assert_relative_eq!(radius, ei / magnitude, max_relative = 1e-10);
            assert_relative_eq!(x.internal_moment, l, epsilon = 1e-10 * magnitude);
        }
    }
}

/// The large-deflection cantilever under a tip force P ⟂ the undeformed rod (Bisshopp & Drucker
/// 1945), for tip angle φ_L: with `m = k² = (1 + sin φ_L)/2` and `sin γ₀ = 1/(√2 k)`,
/// `√(P/EI) L = K(m) − F(γ₀, m)`, the tip deflection along P is
/// `L − 2 √(EI/P) (E(m) − E(γ₀, m))` and along the rod `√(2 EI sin φ_L / P)`.
/// Returns (P, deflection along P, along the rod).
fn elliptic_cantilever(ei: f64, tip_angle: f64) -> (f64, f64, f64) {
    let m = 0.5 * (1.0 + tip_angle.sin());
    let gamma0 = (1.0 / (2.0 * m).sqrt()).asin();
    let alpha = ellip::ellipk(m).unwrap() - ellip::ellipf(gamma0, m).unwrap();
    let p = ei * alpha * alpha / (L * L);
    let e = ellip::ellipe(m).unwrap() - ellip::ellipeinc(gamma0, m).unwrap();
    let lateral = L - 2.0 * (ei / p).sqrt() * e;
    let axial = (2.0 * ei * tip_angle.sin() / p).sqrt();
    (p, lateral, axial)
}

#[test]
fn default_solve_matches_the_elliptic_cantilever_to_1e8_l() {
    let rod = paper_rod();
    let ei = rod.stiffness().x;
    let mut s = ShootingSolver::new(&rod, ShootingOptions::default()).unwrap();
    for degrees in [20.0f64, 50.0, 80.0] {
        let phi = degrees.to_radians();
        let (p, lateral, axial) = elliptic_cantilever(ei, phi);
        s.solve_from_straight(&Wrench::new(Vector3::new(0.0, p, 0.0), Vector3::zeros()))
            .unwrap();
        let tip = s.world_from_tip();
        let err = (tip.translation.vector - Vector3::new(0.0, lateral, axial)).norm() / L;
        assert!(err < 1e-8, "{degrees}°: tip position error {err:e} L");
        let t = tip.rotation * Vector3::z();
        assert_relative_eq!(t.y.atan2(t.z), phi, epsilon = 1e-8);
    }
}

/// A rigid motion `Q` of the base together with the rotated loads (tip wrench and distributed
/// force) moves the whole solution by `Q`.
#[test]
fn rotating_base_and_loads_together_rotates_the_solution() {
    let f_d = Vector3::new(0.3, -1.0, 0.4);
    let u_star = Vector3::new(2.0, -1.0, 0.5);
    let w = Wrench::new(Vector3::new(0.4, -0.7, 0.2), Vector3::new(0.05, 0.1, -0.08));
    let q = IsometryMatrix3::new(Vector3::new(0.5, -0.1, 1.0), Vector3::new(0.7, -1.9, 0.4));
    let qr = *q.rotation.matrix();
    let plain = builder()
        .precurvature(u_star)
        .distributed_force(f_d)
        .build()
        .unwrap();
    let moved = builder()
        .precurvature(u_star)
        .distributed_force(qr * f_d)
        .base_pose(q)
        .build()
        .unwrap();
    let w_moved = Wrench::new(qr * w.force, qr * w.moment);
    let mut a = solver(&plain);
    let mut b = solver(&moved);
    a.solve(&w).unwrap();
    b.solve(&w_moved).unwrap();
    assert_relative_eq!(
        Vector3::from_column_slice(a.unknowns()),
        Vector3::from_column_slice(b.unknowns()),
        epsilon = 1e-9
    );
    for &si in &[0.0, 0.07, L] {
        let (xa, xb) = (a.sample(si).unwrap(), b.sample(si).unwrap());
        let expected = q * xa.world_from_body;
        assert_relative_eq!(
            xb.world_from_body.translation.vector,
            expected.translation.vector,
            epsilon = 1e-12
        );
        assert_relative_eq!(
            *xb.world_from_body.rotation.matrix(),
            *expected.rotation.matrix(),
            epsilon = 1e-12
        );
        assert_relative_eq!(xb.internal_force, qr * xa.internal_force, epsilon = 1e-12);
        assert_relative_eq!(xb.internal_moment, qr * xa.internal_moment, epsilon = 1e-10);
        assert_relative_eq!(xb.curvature, xa.curvature, epsilon = 1e-9);
    }
    let (ta, tb) = (a.world_from_tip(), b.world_from_tip());
    assert_relative_eq!(
        tb.translation.vector,
        (q * ta).translation.vector,
        epsilon = 1e-12
    );
}

/// The solved state satisfies the tip condition m(L) = l and the internal force n(L) = F.
#[test]
fn solution_satisfies_the_tip_wrench_with_distributed_load() {
    let rod = builder()
        .precurvature(Vector3::new(3.0, 0.0, 1.0))
        .gravity(6450.0, Vector3::new(0.0, 0.0, -9.81))
        .distributed_force(Vector3::new(2.0, 0.0, 0.0))
        .build()
        .unwrap();
    let w = Wrench::new(Vector3::new(0.5, 0.2, -0.3), Vector3::new(0.0, 0.1, 0.2));
    let mut s = solver(&rod);
    let stats = s.solve(&w).unwrap();
    assert!(stats.residual_norm <= 1e-10);
    let tip = s.sample(L).unwrap();
    assert_relative_eq!(tip.internal_moment, w.moment, epsilon = 1e-10);
    assert_relative_eq!(tip.internal_force, w.force, epsilon = 1e-15);
    let base = s.sample(0.0).unwrap();
    assert_relative_eq!(
        base.internal_force,
        w.force + rod.distributed_force() * L,
        epsilon = 1e-14
    );
    // Global moment balance about the base: m(0) = l + p(L) × F + ∫ p(s) × f_d ds.
    let n = 200;
    let xs: Vec<f64> = (0..=n).map(|i| L * i as f64 / n as f64).collect();
    let samples = s.samples(&xs).unwrap();
    let mut integral = Vector3::zeros();
    for i in 0..n {
        // Simpson on pairs would be nicer; the trapezoid is ample at this resolution.
        let a = samples[i].world_from_body.translation.vector;
        let b = samples[i + 1].world_from_body.translation.vector;
        integral += (a.cross(&rod.distributed_force()) + b.cross(&rod.distributed_force()))
            * (0.5 * L / n as f64);
    }
    let p_tip = tip.world_from_body.translation.vector;
    let expected = w.moment + p_tip.cross(&w.force) + integral;
    assert_relative_eq!(base.internal_moment, expected, epsilon = 1e-6);
}
