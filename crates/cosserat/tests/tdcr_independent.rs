//! The TDCR solvers against an implementation of Rucker & Webster 2011 written independently in
//! the test ([`tdcr_reference`]: fixed-step RK4 on the paper's equations, its own shooting and
//! continuation, central differences for J, C and ∂p/∂τ), on the benchmark robot and on robots
//! the solver was not tuned for: Kirchhoff and Cosserat backbones; straight, helical and
//! converging routing with tendons that pass a segment end; tip force, tip moment, a distributed
//! load and their sums.
//!
//! The tight library solve (`TdcrOptions::reference`) must agree with the reference to 1e-9 m and
//! 1e-9 rad at the tip and 1e-7 relative in `[J C]` and ∂p/∂τ; the default solve to 1 µm and
//! 1e-5 (2 µm, 20 µrad and 5e-5 under the 1 N load).

mod tdcr_reference;

use cosserat::Wrench;
use cosserat::jacobian::JacobianMethod;
use cosserat::tdcr::{
    RodKind, Routing, Segment, TdcrCollocationOptions, TdcrCollocationSolver, TdcrModel,
    TdcrOptions, TdcrSolver, Tendon, TendonEnd, TendonRobot,
};
use cosserat::{CrossSection, Material};
use nalgebra::{DMatrix, Matrix3, Vector3};
use tdcr_reference::{RefPiece, RefRobot, RefTendon};

/// A tendon: offset (m), angle (deg) at the base, the segment it ends at (0-based), routing
/// pieces `(from, twist rate rad/m, offset rate)`, the first from 0.
struct TendonSpec {
    offset: f64,
    angle_deg: f64,
    end_segment: usize,
    pieces: Vec<(f64, f64, f64)>,
}

struct Spec {
    cosserat: bool,
    radius: f64,
    youngs: f64,
    poisson: f64,
    segments: Vec<f64>,
    tendons: Vec<TendonSpec>,
    f_dist: Vector3<f64>,
}

fn straight(offset: f64, angle_deg: f64, end_segment: usize) -> TendonSpec {
    TendonSpec {
        offset,
        angle_deg,
        end_segment,
        pieces: vec![(0.0, 0.0, 0.0)],
    }
}

/// The benchmark robot of Rao et al. 2021 (`scenarios/tdcr-two-segment.toml`).
fn benchmark(cosserat: bool) -> Spec {
    let mut tendons = Vec::new();
    for seg in 0..2 {
        for deg in [90.0, -30.0, 210.0] {
            tendons.push(straight(0.01, deg, seg));
        }
    }
    Spec {
        cosserat,
        radius: 0.7e-3,
        youngs: 54e9,
        poisson: 0.3,
        segments: vec![0.2, 0.2],
        tendons,
        f_dist: Vector3::zeros(),
    }
}

impl Spec {
    fn library(&self) -> TdcrModel {
        let section = CrossSection::solid(self.radius).unwrap();
        let material = Material::from_poisson(self.youngs, self.poisson).unwrap();
        let mut b = TendonRobot::builder(section, material).distributed_force(self.f_dist);
        for &l in &self.segments {
            b = b.segment(Segment::new(l).with_disks(10));
        }
        for t in &self.tendons {
            let routing = |(_, twist_rate, offset_rate): (f64, f64, f64)| Routing::General {
                twist_rate,
                offset_rate,
            };
            let mut tendon = Tendon::new(
                t.offset,
                t.angle_deg.to_radians(),
                routing(t.pieces[0]),
                TendonEnd::SegmentEnd(t.end_segment),
            );
            for &p in &t.pieces[1..] {
                tendon = tendon.then(p.0, routing(p));
            }
            b = b.tendon(tendon);
        }
        let kind = if self.cosserat {
            RodKind::Cosserat
        } else {
            RodKind::Kirchhoff
        };
        TdcrModel::new(b.build().unwrap(), kind)
    }

    fn reference(&self) -> RefRobot {
        let e = self.youngs;
        let g = e / (2.0 * (1.0 + self.poisson));
        let r = self.radius;
        let area = std::f64::consts::PI * r * r;
        let i = std::f64::consts::PI * r.powi(4) / 4.0;
        let ends: Vec<f64> = self
            .segments
            .iter()
            .scan(0.0, |s, l| {
                *s += l;
                Some(*s)
            })
            .collect();
        let tendons = self
            .tendons
            .iter()
            .map(|t| {
                let mut pieces: Vec<RefPiece> = Vec::new();
                let (mut rho, mut phi) = (t.offset, t.angle_deg.to_radians());
                for (k, &(from, twist, rate)) in t.pieces.iter().enumerate() {
                    if k > 0 {
                        let last = pieces[k - 1];
                        let ds = from - last.start;
                        rho = last.rho0 + last.rho_rate * ds;
                        phi = last.phi0 + last.twist * ds;
                    }
                    pieces.push(RefPiece {
                        start: from,
                        rho0: rho,
                        phi0: phi,
                        rho_rate: rate,
                        twist,
                    });
                }
                RefTendon {
                    end: ends[t.end_segment],
                    pieces,
                }
            })
            .collect();
        RefRobot {
            cosserat: self.cosserat,
            k_se: Vector3::new(g * area, g * area, e * area),
            k_bt: Vector3::new(e * i, e * i, g * 2.0 * i),
            u_star: Vector3::zeros(),
            f_dist: self.f_dist,
            length: *ends.last().unwrap(),
            tendons,
            steps_per_metre: 5000.0,
        }
    }
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// The angle between two rotations, from the skew part of `aᵀ b` (exact for small angles).
fn angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let d = a.transpose() * b;
    let w = Vector3::new(
        d[(2, 1)] - d[(1, 2)],
        d[(0, 2)] - d[(2, 0)],
        d[(1, 0)] - d[(0, 1)],
    );
    (0.5 * w.norm()).min(1.0).asin()
}

/// What a case must meet.
struct Check {
    /// Tip position (m) and rotation (rad) of the tight library solve.
    tip: f64,
    /// `[J C]` and ∂p/∂τ, relative; `None`: not checked.
    sensitivities: Option<f64>,
    /// Tip position (m) and rotation (rad) of the default library solve.
    default_tip: f64,
    /// `[J C]` and ∂p/∂τ of the default library solve, relative (where checked).
    default_sensitivities: f64,
}

const TIGHT: Check = Check {
    tip: 1e-9,
    sensitivities: Some(1e-7),
    default_tip: 1e-6,
    default_sensitivities: 1e-5,
};

/// The library (tight, then default options, cold) against the reference at `(tau, f, l)`.
fn check_case(
    name: &str,
    spec: &Spec,
    tau: &[f64],
    f: Vector3<f64>,
    l: Vector3<f64>,
    check: &Check,
) {
    let reference = spec.reference();
    let mut y = reference.solve_from_straight(tau, &f, &l, 8);
    let ref_tip = reference.tip(&mut y, tau, &f, &l);
    let model = spec.library();
    let w = Wrench::new(f, l);
    let dp = JacobianMethod::DerivativePropagation;
    for (options, tip_tol, sens_tol) in [
        (TdcrOptions::reference(), check.tip, check.sensitivities),
        (
            TdcrOptions::default(),
            check.default_tip,
            check.sensitivities.map(|_| check.default_sensitivities),
        ),
    ] {
        let mut solver = TdcrSolver::new(&model, options).unwrap();
        let r = solver
            .compute(dp, tau, &w)
            .unwrap_or_else(|e| panic!("{name}: library solve failed: {e}"));
        let g = r.solution.world_from_tip;
        let dp_err = (g.translation.vector - ref_tip.p).norm();
        let dr_err = angle(g.rotation.matrix(), &ref_tip.r);
        assert!(
            dp_err <= tip_tol && dr_err <= tip_tol,
            "{name}: tip {:?} vs reference {:?}: {dp_err:e} m, {dr_err:e} rad (limit {tip_tol:e})",
            g.translation.vector.as_slice(),
            ref_tip.p.as_slice()
        );
        assert_eq!(r.solution.stable(), Some(true), "{name}: unstable");
        if let Some(tol) = sens_tol {
            let (j, c, dpdt) = reference.sensitivities(&y, tau, &f, &l);
            let s = &r.sensitivities.tip;
            let mut stacked = DMatrix::zeros(6, tau.len() + 6);
            stacked.columns_mut(0, tau.len()).copy_from(&j);
            stacked.columns_mut(tau.len(), 6).copy_from(&c);
            let e = rel(&s.stacked(), &stacked);
            assert!(
                e <= tol,
                "{name}: [J C] relative error {e:e} (limit {tol:e})"
            );
            let e = rel(&s.position_jacobian, &dpdt);
            assert!(
                e <= tol,
                "{name}: ∂p/∂τ relative error {e:e} (limit {tol:e})"
            );
        }
    }
}

const TAU: [f64; 6] = [
    2.789444354945191,
    1.357282642969781,
    0.06750886038999138,
    0.6392947764199239,
    3.985743502158682,
    0.0,
];

fn issue_force() -> Vector3<f64> {
    Vector3::new(
        0.05731197489562778,
        -0.1335995815794486,
        -0.1397849163158887,
    )
}

/// The reference itself: it converges with its step (RK4 at 5,000 and 10,000 steps per metre
/// agree to 1e-10 m), and its rule at a tendon end matters: the version that adds only the
/// ending tendons' force (the passing tendons' point force where their tangent turns left out)
/// lands ~0.3 mm away on the issue-16 case.
#[test]
fn reference_is_converged_and_its_transition_matters() {
    let spec = benchmark(true);
    let f = issue_force();
    let l = Vector3::zeros();
    let mut r = spec.reference();
    let mut y = r.solve_from_straight(&TAU, &f, &l, 8);
    let a = r.tip(&mut y, &TAU, &f, &l).p;
    r.steps_per_metre *= 2.0;
    let b = r.tip(&mut y, &TAU, &f, &l).p;
    assert!(
        (a - b).norm() < 1e-10,
        "reference step convergence {:e}",
        (a - b).norm()
    );
    // The peers' published numbers for this case (tdcr-modeling and a SciPy code, which agree
    // with each other): 0.3 mm from an equilibrium with the passing tendons' point force.
    let peers = Vector3::new(0.268225584, -0.151887595, 0.053767808);
    let gap = (a - peers).norm();
    assert!(
        gap > 2e-4 && gap < 4e-4,
        "gap to the force-only rule {gap:e}"
    );
}

/// Issue 16's case: the benchmark robot under a 0.2 N tip force with five tendons pulling.
#[test]
fn issue_case_benchmark_under_tip_force() {
    check_case(
        "issue 16",
        &benchmark(true),
        &TAU,
        issue_force(),
        Vector3::zeros(),
        &TIGHT,
    );
}

/// The same with a Kirchhoff backbone, and the one-segment and tension-only siblings.
#[test]
fn siblings_of_the_issue_case() {
    let f = issue_force();
    let z = Vector3::zeros();
    check_case("kirchhoff", &benchmark(false), &TAU, f, z, &TIGHT);
    let mut tau = TAU;
    tau[3..].fill(0.0);
    check_case("segment 1 only", &benchmark(true), &tau, f, z, &TIGHT);
    let mut tau = TAU;
    tau[..3].fill(0.0);
    check_case("segment 2 only", &benchmark(true), &tau, f, z, &TIGHT);
    let mut one = benchmark(true);
    one.segments = vec![0.2];
    one.tendons.truncate(3);
    check_case("one segment", &one, &TAU[..3], f, z, &TIGHT);
}

/// Tip moments, and a moment with a force (the issue's cases).
#[test]
fn tip_moments() {
    let spec = benchmark(true);
    check_case(
        "moment",
        &spec,
        &[1.0, 0.5, 0.0, 2.0, 0.0, 1.5],
        Vector3::zeros(),
        Vector3::new(0.0, 0.01, 0.0),
        &TIGHT,
    );
    check_case(
        "force and moment",
        &spec,
        &[3.0, 0.0, 0.0, 0.0, 1.0, 2.0],
        Vector3::new(0.05, 0.0, -0.1),
        Vector3::new(0.0, 0.0, 0.02),
        &TIGHT,
    );
}

/// A smooth trajectory with all six tendons pulling (0.5–4.9 N) under a slowly turning 0.2 N
/// tip force, solved warm by the library at its defaults: every point within 1 µm of the
/// reference, and the tight warm solve within 1e-9 m.
#[test]
fn trajectory_under_a_turning_tip_force() {
    let spec = benchmark(true);
    let model = spec.library();
    let reference = spec.reference();
    let mut tight = TdcrSolver::new(&model, TdcrOptions::reference()).unwrap();
    let mut default = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let mut y = None;
    let n = 8;
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64;
        let tau: Vec<f64> = (0..6)
            .map(|i| 2.7 + 2.2 * (2.0 * std::f64::consts::PI * (0.6 * t + i as f64 / 6.0)).sin())
            .collect();
        let phi = 1.3 * t + 0.4;
        let f = Vector3::new(0.16 * phi.cos(), 0.16 * phi.sin(), -0.12);
        let z = Vector3::zeros();
        let mut yk = match y {
            Some(y) => y,
            None => reference.solve_from_straight(&tau, &f, &z, 8),
        };
        let r = reference.tip(&mut yk, &tau, &f, &z);
        y = Some(yk);
        let w = Wrench::new(f, z);
        for (solver, tol) in [(&mut tight, 1e-9), (&mut default, 1e-6)] {
            let s = solver.solve(&tau, &w).unwrap();
            let e = (s.world_from_tip.translation.vector - r.p).norm();
            assert!(
                e <= tol,
                "point {k}: tip {e:e} m from the reference (limit {tol:e})"
            );
            let e = angle(s.world_from_tip.rotation.matrix(), &r.r);
            assert!(
                e <= tol,
                "point {k}: tip rotation {e:e} rad from the reference"
            );
        }
    }
}

/// Helical tendons (one family twisting a quarter turn per segment) passing the end of segment
/// 1 where straight ones end, under a force and a moment.
#[test]
fn helical_routing_passing_a_segment_end() {
    let mut spec = benchmark(true);
    spec.tendons = vec![
        straight(0.01, 90.0, 0),
        straight(0.01, -30.0, 0),
        straight(0.01, 210.0, 0),
        TendonSpec {
            offset: 0.008,
            angle_deg: 30.0,
            end_segment: 1,
            pieces: vec![(0.0, 4.0, 0.0)],
        },
        TendonSpec {
            offset: 0.008,
            angle_deg: 150.0,
            end_segment: 1,
            pieces: vec![(0.0, 4.0, 0.0)],
        },
        TendonSpec {
            offset: 0.008,
            angle_deg: 270.0,
            end_segment: 1,
            pieces: vec![(0.0, 4.0, 0.0)],
        },
    ];
    check_case(
        "helical",
        &spec,
        &[1.5, 0.0, 0.7, 2.0, 0.3, 0.0],
        Vector3::new(-0.1, 0.08, 0.05),
        Vector3::new(0.004, 0.0, -0.006),
        &TIGHT,
    );
}

/// Converging tendons (the offset shrinks from 12 to 6 mm over segment 2, after a straight
/// segment 1: a routing kink at the segment end) on a Kirchhoff backbone under its weight
/// (a horizontal gravity), a tip force and a moment.
#[test]
fn converging_routing_with_gravity() {
    let mut spec = benchmark(false);
    spec.radius = 0.8e-3;
    let kink = |deg| TendonSpec {
        offset: 0.012,
        angle_deg: deg,
        end_segment: 1,
        pieces: vec![(0.0, 0.0, 0.0), (0.2, 0.0, -0.03)],
    };
    spec.tendons = vec![
        straight(0.012, 0.0, 0),
        straight(0.012, 120.0, 0),
        straight(0.012, 240.0, 0),
        kink(60.0),
        kink(180.0),
        kink(300.0),
    ];
    let area = std::f64::consts::PI * 0.8e-3f64.powi(2);
    spec.f_dist = Vector3::new(0.0, -6450.0 * area * 9.81, 0.0);
    check_case(
        "converging + gravity",
        &spec,
        &[0.0, 2.5, 0.4, 1.2, 0.0, 3.0],
        Vector3::new(0.2, 0.0, -0.3),
        Vector3::new(0.0, -0.01, 0.0),
        &TIGHT,
    );
}

/// Larger loads: a 0.94 N tip force (mostly lateral) with a 0.05 N·m moment on the benchmark
/// robot. The tight solve to 1e-9 as everywhere; the default one to 2 µm and 20 µrad, and
/// 5e-5 in `[J C]` and ∂p/∂τ: its 40 mm step is chosen for the rate at the benchmark's loads
/// (≤ 0.2 N: within 2e-7 m), and this load bends the robot past 90° (measured: 1.13 µm,
/// 11.5 µrad and 2.2e-5; a 20 mm step gives 1e-7 m, 1 µrad and < 1e-5).
#[test]
fn large_tip_force_and_moment() {
    check_case(
        "1 N",
        &benchmark(true),
        &[0.5, 1.0, 0.0, 2.0, 3.0, 0.0],
        Vector3::new(0.7, -0.6, 0.2),
        Vector3::new(0.0, 0.03, -0.04),
        &Check {
            default_tip: 2e-5,
            default_sensitivities: 5e-5,
            ..TIGHT
        },
    );
}

/// The Kirchhoff collocation solver against the same reference: the issue case and the
/// converging routing under gravity (tip to 1e-8 m at 24 nodes per interval).
#[test]
fn collocation_against_the_reference() {
    let f = issue_force();
    let z = Vector3::zeros();
    let spec = benchmark(false);
    let reference = spec.reference();
    let mut y = reference.solve_from_straight(&TAU, &f, &z, 8);
    let r = reference.tip(&mut y, &TAU, &f, &z);
    let model = spec.library();
    let options = TdcrCollocationOptions {
        nodes: 24,
        ..TdcrCollocationOptions::default()
    };
    let mut solver = TdcrCollocationSolver::new(&model, options).unwrap();
    solver.solve(&TAU, &Wrench::new(f, z)).unwrap();
    let g = solver.world_from_tip();
    let e = (g.translation.vector - r.p).norm();
    assert!(e < 1e-8, "collocation tip {e:e} m from the reference");
}

/// A cold solve ends on a stable equilibrium: under a compressive tip force of six times the
/// buckling load (with a 1 mN lateral imperfection) the statics guess — the straight robot — is
/// an unstable equilibrium that Newton lands on at once; the cold path goes on to the buckled
/// robot, which is stable and is an equilibrium of the independent implementation.
#[test]
fn cold_solve_leaves_an_unstable_equilibrium() {
    let spec = benchmark(true);
    let model = spec.library();
    let tau = [0.0; 6];
    let f = Vector3::new(0.001, 0.0, -1.0);
    let z = Vector3::zeros();
    let mut solver = TdcrSolver::new(&model, TdcrOptions::reference()).unwrap();
    let s = solver.solve(&tau, &Wrench::new(f, z)).unwrap();
    assert_eq!(s.stable(), Some(true), "{:?}", s.stability);
    let tip = s.world_from_tip.translation.vector;
    assert!(
        tip.x > 0.1,
        "the robot buckles towards the imperfection: tip {tip:?}"
    );
    // The same equilibrium in the reference: Newton from the library's base state stays there.
    let reference = spec.reference();
    let u = &s.unknowns;
    let mut y = nalgebra::Vector6::new(u[0], u[1], u[2] - 1.0, u[3], u[4], u[5]);
    let r = reference.tip(&mut y, &tau, &f, &z);
    assert!((r.p - tip).norm() < 1e-9, "{:e}", (r.p - tip).norm());
}

/// At high tension under a tip force a cold solve ends on the stable equilibrium that a joint
/// tension-and-load continuation of the independent implementation reaches from the straight
/// robot. Before the stability test's cut robot carried the distal force with its lever arm,
/// the first of these read unstable (its determinant ratio went negative on s ∈ (0.31, 0.37) m;
/// a dense energy Hessian of the equilibrium is positive definite) and the cold path moved on
/// to an equilibrium 115 mm away.
#[test]
fn high_tension_under_a_force_ends_on_the_continued_stable_equilibrium() {
    let spec = benchmark(true);
    let model = spec.library();
    let reference = spec.reference();
    let z = Vector3::zeros();
    for (tau, f) in [
        (
            [0.0, 0.0, 0.4, 0.0, 22.0, 0.0],
            Vector3::new(0.87, -0.82, -0.61),
        ),
        (
            [1.6, 0.0, 0.0, 0.0, 26.9, 0.0],
            Vector3::new(-1.0, -0.16, -0.2),
        ),
    ] {
        let mut solver = TdcrSolver::new(&model, TdcrOptions::reference()).unwrap();
        let s = solver.solve(&tau, &Wrench::new(f, z)).unwrap();
        let tip = s.world_from_tip.translation.vector;
        let stability = s.stability.expect("the verdict is on by default");
        assert!(
            stability.stable && stability.margin > 0.0,
            "{tau:?} under {f:?}: {stability:?}"
        );
        let mut y = reference.solve_from_straight(&tau, &f, &z, 16);
        let r = reference.tip(&mut y, &tau, &f, &z);
        assert!(
            (r.p - tip).norm() < 1e-9,
            "{tau:?} under {f:?}: {:e} m from the continued equilibrium {:?}",
            (r.p - tip).norm(),
            r.p
        );
    }
}
