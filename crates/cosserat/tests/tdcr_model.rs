//! The TDCR model against physics and finite differences: every partial (both rod theories,
//! every routing, interior tendon ends and routing kinks), the closed-form constant curvature of
//! one straight tendon, an axial tendon, zero tension = the bare rod, helical routing against an
//! independent RK4 integration written here.

use cosserat::jacobian::{Integrator, Point, RobotModel, check_model_partials};
use cosserat::solver::RodSolver;
use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};
use cosserat::tdcr::{
    RodKind, Routing, Segment, TdcrError, TdcrModel, TdcrOptions, TdcrSolver, Tendon, TendonEnd,
    TendonRobot,
};
use cosserat::{CrossSection, Material, Wrench};
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Vector3};

/// A small deterministic generator (tests only).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }

    fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }
}

fn section() -> CrossSection {
    CrossSection::solid(0.7e-3).unwrap()
}

fn material() -> Material {
    Material::from_poisson(54e9, 0.3).unwrap()
}

/// Every routing at once: straight ending inside, helical, converging ending at an arbitrary s,
/// straight-then-helix (a kink in r′), general, axial; gravity and precurvature.
fn general_robot() -> TendonRobot {
    TendonRobot::builder(section(), material())
        .segment(Segment::new(0.15).with_disks(5))
        .segment(Segment::new(0.1).with_disks(4))
        .segment(Segment::new(0.05))
        .tendon(Tendon::straight(0.01, 0.3, TendonEnd::SegmentEnd(0)))
        .tendon(Tendon::helical(0.008, -1.0, 12.0, TendonEnd::SegmentEnd(2)))
        .tendon(Tendon::converging(
            0.012,
            0.005,
            2.0,
            TendonEnd::ArcLength(0.22),
        ))
        .tendon(
            Tendon::straight(0.009, 4.0, TendonEnd::SegmentEnd(2))
                .then(0.08, Routing::Helical { twist_rate: -9.0 }),
        )
        .tendon(Tendon::new(
            0.004,
            1.0,
            Routing::General {
                twist_rate: 5.0,
                offset_rate: 0.02,
            },
            TendonEnd::SegmentEnd(1),
        ))
        .tendon(Tendon::straight(0.0, 0.0, TendonEnd::SegmentEnd(2)))
        .gravity(6450.0, Vector3::new(0.0, -9.81, 0.0))
        .precurvature(Vector3::new(0.5, -0.3, 0.0))
        .build()
        .unwrap()
}

#[test]
fn every_partial_matches_central_differences() {
    let robot = general_robot();
    let mut rng = Lcg(11);
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(robot.clone(), kind);
        let breaks = model.breakpoint_list().to_vec();
        // 0, 0.08 (kink), 0.15 (end), 0.22 (end), 0.25 (end), 0.3.
        assert_eq!(breaks.len(), 6, "{breaks:?}");
        for trial in 0..4 {
            for seg in 0..breaks.len() - 1 {
                let s = breaks[seg] + (0.2 + 0.6 * rng.next()) * (breaks[seg + 1] - breaks[seg]);
                // The state is (n, u) for both rod theories (n in N, body frame).
                let first = [rng.sym(5.0), rng.sym(5.0), rng.sym(20.0)];
                let state = [
                    first[0],
                    first[1],
                    first[2],
                    rng.sym(8.0),
                    rng.sym(8.0),
                    rng.sym(3.0),
                ];
                let tau: Vec<f64> = (0..6).map(|_| 10.0 * rng.next()).collect();
                let g = se3::exp(&Twist::new(
                    Vector3::new(rng.sym(1.0), rng.sym(1.0), rng.sym(1.0)),
                    Vector3::new(rng.sym(0.1), rng.sym(0.1), rng.sym(0.1)),
                ));
                let w = Wrench::new(
                    Vector3::new(rng.sym(1.0), rng.sym(1.0), rng.sym(1.0)),
                    Vector3::new(rng.sym(0.05), rng.sym(0.05), rng.sym(0.05)),
                );
                let at = Point {
                    segment: seg,
                    s,
                    state: &state,
                    world_from_body: &g,
                    actuators: &tau,
                    wrench: &w,
                };
                let c = check_model_partials(&model, &at, &state, 1e-6).unwrap();
                assert!(
                    c.max() < 1e-6,
                    "{kind:?} trial {trial} segment {seg}: {c:?}"
                );
                assert!(c.transition > 0.0 || breaks.len() == 2);
            }
        }
    }
}

/// At a tendon end the jump is the ending tendon's point load: with only that tendon, on the
/// Kirchhoff rod, `n⁺ = n⁻ + τ t⁻` and `m⁺ = m⁻ + r × τ t⁻` (so `u` jumps by `K_bt⁻¹` of it).
#[test]
fn transitions_conserve_the_total_wrench() {
    let robot = TendonRobot::builder(section(), material())
        .segment(Segment::new(0.1))
        .segment(Segment::new(0.1))
        .tendon(Tendon::straight(0.01, 0.0, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    let model = TdcrModel::new(robot, RodKind::Kirchhoff);
    let (_, kbt) = model.stiffness();
    let y = [0.3, -0.2, -4.0, 2.0, -1.0, 0.5];
    let tau = [5.0];
    let g = IsometryMatrix3::identity();
    let w = Wrench::zero();
    let at = Point {
        segment: 0,
        s: 0.1,
        state: &y,
        world_from_body: &g,
        actuators: &tau,
        wrench: &w,
    };
    let mut out = [0.0; 6];
    model.transition(1, &at, &mut out);
    let u = Vector3::new(y[3], y[4], y[5]);
    let r = Vector3::new(0.01, 0.0, 0.0);
    let pd = Vector3::z() + u.cross(&r);
    let t = pd / pd.norm();
    for d in 0..3 {
        assert!((out[d] - (y[d] + tau[0] * t[d])).abs() < 1e-12);
    }
    let dm = r.cross(&t) * tau[0];
    for d in 0..3 {
        assert!((out[3 + d] - (y[3 + d] + dm[d] / kbt[d])).abs() < 1e-9);
    }
}

fn solve(
    robot: &TendonRobot,
    kind: RodKind,
    tau: &[f64],
    w: &Wrench,
    options: TdcrOptions,
) -> (IsometryMatrix3<f64>, Vec<f64>) {
    let model = TdcrModel::new(robot.clone(), kind);
    let mut solver = TdcrSolver::new(&model, options).unwrap();
    let sol = solver.solve(tau, w).unwrap();
    (sol.world_from_tip, sol.unknowns)
}

fn tight() -> TdcrOptions {
    TdcrOptions {
        integrator: Integrator::Rk45 { step: 1e-3 },
        ..TdcrOptions::reference()
    }
}

/// One straight tendon at offset d, angle φ, ending at the tip of a Kirchhoff rod.
///
/// Derivation: with `u = κ (−sin φ, cos φ, 0)` constant (a planar arc bending towards the
/// tendon) and `v = e₃`, the tendon runs parallel to the arc at radius `1/κ − d` from its centre:
/// `ṗ = e₃ + u × r = (1 − κ d) e₃`, so `t = e₃` and `A = τ (I − e₃e₃ᵀ)/(1 − κd)`, `w = u × ṗ`
/// is along the arc normal and `a = A(u × ṗ) = τ κ (normal)`: the tendon presses on the backbone
/// with `τ κ` per length towards the centre, and the backbone force `n = −τ e₃` (the tip
/// condition `n + τ t = 0`) is a constant compression: in `n′ = −û n − a`,
/// `û n = −τ u × e₃` cancels `a = τ u × e₃`. In the moment balance
/// `m′ + û m + ê₃ n + r̂ a = 0` with `m = EI u` constant: `û m = 0`, `ê₃ n = 0`, and
/// `r × a = 0` (`u × e₃ = κ (cos φ, sin φ, 0)` is parallel to r). So the arc is an
/// equilibrium, and the tip condition `m(L) + r × τ e₃ = 0` gives
/// `EI κ (−sin φ, cos φ, 0) = −τ d (cos φ, sin φ, 0) × e₃ = τ d (−sin φ, cos φ, 0)`:
///
/// ```text
/// κ = τ d / (E I)
/// ```
///
/// With shear and extension the same arc holds with `v = (1 − τ/(EA)) e₃` (the compression
/// `n = −τ e₃` strains the axis; shear stays zero since `n` has no shear component), so the arc
/// keeps its curvature `κ = τ d / EI` per unit arc length of the *undeformed* rod but is
/// shortened: `p′ = R v`, tip angle `θ = κ L`, arc length `(1 − τ/EA) L`, radius
/// `(1 − τ/EA)/κ` in space.
#[test]
fn single_straight_tendon_gives_constant_curvature() {
    let (d, phi, l, tau) = (0.01, 0.7, 0.25, 3.0);
    let robot = TendonRobot::builder(section(), material())
        .segment(Segment::new(l))
        .tendon(Tendon::straight(d, phi, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    let ei = material().youngs_modulus() * section().second_moment_of_area();
    let ea = material().youngs_modulus() * section().area();
    let kappa = tau * d / ei;
    let axis = Vector3::new(-phi.sin(), phi.cos(), 0.0);
    for (kind, stretch) in [
        (RodKind::Kirchhoff, 1.0),
        (RodKind::Cosserat, 1.0 - tau / ea),
    ] {
        let (tip, unknowns) = solve(&robot, kind, &[tau], &Wrench::zero(), tight());
        // Closed form: a circle in the plane normal to `axis`, bending towards the tendon.
        let theta = kappa * l;
        let rot = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), theta);
        let radius = stretch / kappa;
        let towards = Vector3::new(phi.cos(), phi.sin(), 0.0);
        let p = towards * radius * (1.0 - theta.cos()) + Vector3::z() * radius * theta.sin();
        let err_p = (tip.translation.vector - p).norm();
        let err_r = (tip.rotation.matrix() - rot.matrix()).norm();
        assert!(err_p < 1e-9, "{kind:?}: tip error {err_p:e} m");
        assert!(err_r < 1e-9, "{kind:?}: rotation error {err_r:e}");
        assert!((unknowns[3] - kappa * axis.x).abs() < 1e-8 * kappa);
        assert!((unknowns[4] - kappa * axis.y).abs() < 1e-8 * kappa);
        if kind == RodKind::Kirchhoff {
            // n(0) = −τ e₃ in the body frame.
            assert!((unknowns[2] + tau).abs() < 1e-8 * tau);
        } else {
            assert!((unknowns[2] - stretch).abs() < 1e-12);
        }
    }
}

#[test]
fn axial_tendon_bends_nothing() {
    let l = 0.3;
    let robot = TendonRobot::builder(section(), material())
        .segment(Segment::new(0.1))
        .segment(Segment::new(0.2))
        .tendon(Tendon::straight(0.0, 1.3, TendonEnd::SegmentEnd(1)))
        .tendon(Tendon::straight(0.0, 0.0, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    let ea = material().youngs_modulus() * section().area();
    let tau = [20.0, 7.0];
    for kind in [RodKind::Kirchhoff, RodKind::Cosserat] {
        let (tip, _) = solve(&robot, kind, &tau, &Wrench::zero(), tight());
        // Straight: first 0.1 m under τ₁ + τ₂, the rest under τ₁.
        let z = match kind {
            RodKind::Kirchhoff => l,
            RodKind::Cosserat => 0.1 * (1.0 - 27.0 / ea) + 0.2 * (1.0 - 20.0 / ea),
        };
        let err = (tip.translation.vector - Vector3::z() * z).norm();
        assert!(err < 1e-12, "{kind:?}: {err:e}");
        assert!((tip.rotation.matrix() - Matrix3::identity()).norm() < 1e-12);
    }
}

#[test]
fn zero_tension_is_the_bare_rod() {
    let robot = general_robot();
    let w = Wrench::new(
        Vector3::new(0.05, -0.1, 0.02),
        Vector3::new(0.002, 0.0, -0.001),
    );
    let mut shooting = ShootingSolver::new(robot.backbone(), ShootingOptions::default()).unwrap();
    shooting.solve_from_straight(&w).unwrap();
    let reference = shooting.world_from_tip();
    let (tip, _) = solve(&robot, RodKind::Kirchhoff, &[0.0; 6], &w, tight());
    let err = (tip.translation.vector - reference.translation.vector).norm();
    assert!(err < 1e-8, "tip {err:e} m");
    assert!((tip.rotation.matrix() - reference.rotation.matrix()).norm() < 1e-7);
    // The Cosserat backbone is slightly softer (shear, extension), not more.
    let (tip_c, _) = solve(&robot, RodKind::Cosserat, &[0.0; 6], &w, tight());
    let diff = (tip_c.translation.vector - reference.translation.vector).norm();
    assert!(diff > 0.0 && diff < 1e-5, "{diff:e}");
}

/// R&W's Cosserat ODE with one helical tendon ending at the tip, written out from the paper's
/// eqs. (A, B, G, H, a, b, c, d) with plain 6 × 6 Gaussian elimination and classical RK4 on
/// (p, R, v, u), shooting by forward differences: independent of the model's code path.
mod reference {
    use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

    pub struct Helix {
        pub d: f64,
        pub phi0: f64,
        pub omega: f64,
        pub tau: f64,
        pub kse: Vector3<f64>,
        pub kbt: Vector3<f64>,
    }

    fn hat(a: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
    }

    impl Helix {
        fn r(&self, s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
            let ph = self.phi0 + self.omega * s;
            let (d, w) = (self.d, self.omega);
            (
                Vector3::new(d * ph.cos(), d * ph.sin(), 0.0),
                Vector3::new(-d * w * ph.sin(), d * w * ph.cos(), 0.0),
                Vector3::new(-d * w * w * ph.cos(), -d * w * w * ph.sin(), 0.0),
            )
        }

        /// (v′, u′) at s.
        fn rates(
            &self,
            s: f64,
            v: &Vector3<f64>,
            u: &Vector3<f64>,
        ) -> (Vector3<f64>, Vector3<f64>) {
            let (r, dr, ddr) = self.r(s);
            let pb = hat(u) * r + dr + v;
            let np = pb.norm();
            let ai = -self.tau * hat(&pb) * hat(&pb) / np.powi(3);
            let bi = hat(&r) * ai;
            let g = -ai * hat(&r);
            let h = -bi * hat(&r);
            let a = ai * (hat(u) * pb + hat(u) * dr + ddr);
            let b = hat(&r) * a;
            let kse = Matrix3::from_diagonal(&self.kse);
            let kbt = Matrix3::from_diagonal(&self.kbt);
            let c = -hat(u) * kbt * u - hat(v) * kse * (v - Vector3::z()) - b;
            let d = -hat(u) * kse * (v - Vector3::z()) - a;
            let mut m = Matrix6::zeros();
            m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(kse + ai));
            m.fixed_view_mut::<3, 3>(0, 3).copy_from(&g);
            m.fixed_view_mut::<3, 3>(3, 0).copy_from(&bi);
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(kbt + h));
            let rhs = Vector6::new(d.x, d.y, d.z, c.x, c.y, c.z);
            let x = m.full_piv_lu().solve(&rhs).unwrap();
            (x.fixed_rows::<3>(0).into(), x.fixed_rows::<3>(3).into())
        }

        /// Integrates (p, R, v, u) from y0 = (v, u) over [0, l] with n RK4 steps (R as a
        /// 3 × 3 matrix, re-orthonormalised at the end); returns the tip residual and pose.
        pub fn shoot(
            &self,
            y0: &[f64; 6],
            l: f64,
            n: usize,
        ) -> ([f64; 6], Vector3<f64>, Matrix3<f64>) {
            type S = (Vector3<f64>, Matrix3<f64>, Vector3<f64>, Vector3<f64>);
            let f = |s: f64, x: &S| -> S {
                let (_, r, v, u) = x;
                let (dv, du) = self.rates(s, v, u);
                (r * v, r * hat(u), dv, du)
            };
            let add = |x: &S, k: &S, h: f64| -> S {
                (x.0 + k.0 * h, x.1 + k.1 * h, x.2 + k.2 * h, x.3 + k.3 * h)
            };
            let mut x: S = (
                Vector3::zeros(),
                Matrix3::identity(),
                Vector3::new(y0[0], y0[1], y0[2]),
                Vector3::new(y0[3], y0[4], y0[5]),
            );
            let h = l / n as f64;
            for i in 0..n {
                let s = i as f64 * h;
                let k1 = f(s, &x);
                let k2 = f(s + h / 2.0, &add(&x, &k1, h / 2.0));
                let k3 = f(s + h / 2.0, &add(&x, &k2, h / 2.0));
                let k4 = f(s + h, &add(&x, &k3, h));
                x = (
                    x.0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0),
                    x.1 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0),
                    x.2 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (h / 6.0),
                    x.3 + (k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3) * (h / 6.0),
                );
            }
            let (p, r, v, u) = x;
            // Tip: n = −τ ṗ/‖ṗ‖, m = −τ r × ṗ/‖ṗ‖ (R&W's tip conditions, no external load).
            let (rr, dr, _) = self.r(l);
            let pb = hat(&u) * rr + dr + v;
            let t = pb / pb.norm();
            let nb = Vector3::from_iterator(
                (0..3).map(|i| self.kse[i] * (v[i] - if i == 2 { 1.0 } else { 0.0 })),
            );
            let mb = self.kbt.component_mul(&u);
            let bf = (nb + t * self.tau).component_div(&self.kse);
            let bm = (mb + rr.cross(&t) * self.tau).component_div(&self.kbt);
            ([bf.x, bf.y, bf.z, bm.x, bm.y, bm.z], p, r)
        }
    }
}

#[test]
fn helical_tendon_matches_an_independent_rk4() {
    let (d, phi0, omega, tau, l) = (0.008, 0.4, 10.0, 2.0, 0.2);
    let robot = TendonRobot::builder(section(), material())
        .segment(Segment::new(l))
        .tendon(Tendon::helical(d, phi0, omega, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    let model = TdcrModel::new(robot.clone(), RodKind::Cosserat);
    let (kse, kbt) = model.stiffness();
    let (tip, unknowns) = solve(&robot, RodKind::Cosserat, &[tau], &Wrench::zero(), tight());
    let helix = reference::Helix {
        d,
        phi0,
        omega,
        tau,
        kse,
        kbt,
    };
    // Newton on the reference's own residual, forward differences, from the model's answer
    // perturbed (so the reference finds its own root).
    let mut y: [f64; 6] = std::array::from_fn(|i| unknowns[i] * (1.0 + 1e-6));
    let n = 800;
    for _ in 0..20 {
        let (b, _, _) = helix.shoot(&y, l, n);
        let mut jac = nalgebra::Matrix6::zeros();
        for c in 0..6 {
            let mut yp = y;
            let h = 1e-7 * if c < 3 { 1e-2 } else { 1.0 };
            yp[c] += h;
            let (bp, _, _) = helix.shoot(&yp, l, n);
            for r in 0..6 {
                jac[(r, c)] = (bp[r] - b[r]) / h;
            }
        }
        let dy = jac
            .lu()
            .solve(&nalgebra::Vector6::from_column_slice(&b))
            .unwrap();
        for i in 0..6 {
            y[i] -= dy[i];
        }
        if dy.amax() < 1e-14 {
            break;
        }
    }
    let (_, p_ref, r_ref) = helix.shoot(&y, l, n);
    let err = (tip.translation.vector - p_ref).norm();
    assert!(
        err < 1e-8,
        "tip {err:e} m; tip at {:?}",
        tip.translation.vector
    );
    assert!((tip.rotation.matrix() - r_ref).norm() < 1e-7);
    // It really bends and twists (a helix pulls the tip out of any plane).
    assert!(tip.translation.vector.xy().norm() > 0.01);
    let _ = so3::hat(&Vector3::x());
}

#[test]
fn invalid_input_is_a_typed_error() {
    let b = || TendonRobot::builder(section(), material()).segment(Segment::new(0.1));
    assert_eq!(
        TendonRobot::builder(section(), material()).build(),
        Err(TdcrError::NoSegments)
    );
    assert!(matches!(
        b().segment(Segment::new(-1.0)).build(),
        Err(TdcrError::InvalidSegment {
            segment: 2,
            field: "length",
            ..
        })
    ));
    assert!(matches!(
        b().tendon(Tendon::straight(0.01, 0.0, TendonEnd::SegmentEnd(3)))
            .build(),
        Err(TdcrError::InvalidTendon { tendon: 1, .. })
    ));
    assert!(matches!(
        b().tendon(Tendon::straight(-0.01, 0.0, TendonEnd::SegmentEnd(0)))
            .build(),
        Err(TdcrError::InvalidTendon {
            field: "offset",
            ..
        })
    ));
    assert!(matches!(
        b().tendon(Tendon::straight(0.01, 0.0, TendonEnd::ArcLength(0.2)))
            .build(),
        Err(TdcrError::InvalidTendon {
            field: "end arc length",
            ..
        })
    ));
    assert!(matches!(
        b().tendon(Tendon::new(
            0.01,
            0.0,
            Routing::General {
                twist_rate: 0.0,
                offset_rate: -1.0
            },
            TendonEnd::SegmentEnd(0)
        ))
        .build(),
        Err(TdcrError::InvalidTendon { .. })
    ));
    let robot = b()
        .tendon(Tendon::straight(0.01, 0.0, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    let model = TdcrModel::new(robot, RodKind::Cosserat);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    assert_eq!(
        solver.solve(&[-1.0], &Wrench::zero()).unwrap_err(),
        TdcrError::InvalidTension {
            tendon: 1,
            value: -1.0
        }
    );
    assert!(matches!(
        solver.solve(&[1.0, 2.0], &Wrench::zero()),
        Err(TdcrError::ActuationLength {
            expected: 1,
            got: 2
        })
    ));
    assert!(solver.solve(&[f64::NAN], &Wrench::zero()).is_err());
    let bad = TdcrOptions {
        min_continuation_step: 0.0,
        ..TdcrOptions::default()
    };
    assert!(TdcrSolver::new(&model, bad).is_err());
}
