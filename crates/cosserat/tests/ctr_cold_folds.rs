//! Issue 17: three random valid Table I configurations (unloaded) on which the cold path met a
//! fold it could not land past (every Newton start failed there), so the cold solve failed
//! although each has a stable equilibrium. The path now lands by releasing the holding load
//! from the branch's end. Each must converge on a stable equilibrium, and that equilibrium is
//! checked against the model integrated independently here: the CTR equations written out in
//! a different form (world-frame moment as a state, bending curvature from it algebraically;
//! Rucker, Jones & Webster 2010) and integrated by a plain fixed-step RK4 from the library's
//! base unknowns must meet the distal conditions and reach the library's tip.
//!
//! A path that cannot go on says where and why ([`CtrError::PathFailed`]).

use cosserat::Wrench;
use cosserat::ctr::{CtrError, CtrModel, CtrOptions, CtrRobot, CtrSolver, PathFailure, PathStop};
use nalgebra::{Matrix3, Vector3};

/// The three configurations of issue 17, q = (α₁, α₂, α₃, β₁, β₂, β₃).
const CASES: [[f64; 6]; 3] = [
    [
        -0.49294384091924526,
        -1.9996721768882029,
        2.059117021182879,
        -0.2992840217546242,
        -0.15244185238119196,
        -0.004310821797490469,
    ],
    [
        -1.2717733591600284,
        -0.07844805879575123,
        2.5897792736309206,
        -0.3084987656722382,
        -0.24380278139704145,
        -0.06215631373389319,
    ],
    [
        2.1388789792195917,
        -0.8877703946818358,
        -1.4104545947277303,
        -0.24107965361611156,
        -0.1792841595691922,
        -0.009670084239535234,
    ],
];

fn hat(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -u.z, u.y, u.z, 0.0, -u.x, -u.y, u.x, 0.0)
}

/// The state of the independent integration: position, rotation (backbone = tube 1's material
/// frame), world-frame internal moment, each tube's angle ψ_i and torsion u_iz.
#[derive(Clone)]
struct State {
    p: Vector3<f64>,
    r: Matrix3<f64>,
    m: Vector3<f64>,
    psi: Vec<f64>,
    uz: Vec<f64>,
}

impl State {
    fn axpy(&self, h: f64, d: &State) -> State {
        State {
            p: self.p + d.p * h,
            r: self.r + d.r * h,
            m: self.m + d.m * h,
            psi: self
                .psi
                .iter()
                .zip(&d.psi)
                .map(|(a, b)| a + h * b)
                .collect(),
            uz: self.uz.iter().zip(&d.uz).map(|(a, b)| a + h * b).collect(),
        }
    }
}

/// The robot's section data and configuration, written out from the tube fields.
struct Ctr {
    ei: Vec<f64>,
    gj: Vec<f64>,
    kappa: Vec<f64>,
    /// Tube i occupies [start_i, end_i], curved from curved_i.
    curved: Vec<f64>,
    end: Vec<f64>,
    force: Vector3<f64>,
}

impl Ctr {
    fn new(robot: &CtrRobot, q: &[f64], force: Vector3<f64>) -> Self {
        let n = robot.tube_count();
        let mut c = Ctr {
            ei: vec![],
            gj: vec![],
            kappa: vec![],
            curved: vec![],
            end: vec![],
            force,
        };
        for (i, t) in robot.tubes().iter().enumerate() {
            let second_moment =
                std::f64::consts::PI / 64.0 * (t.outer_diameter.powi(4) - t.inner_diameter.powi(4));
            c.ei.push(t.youngs_modulus * second_moment);
            c.gj.push(t.shear_modulus * 2.0 * second_moment);
            c.kappa.push(t.curvature);
            let beta = q[n + i];
            c.curved.push(beta + t.straight_length);
            c.end.push(beta + t.straight_length + t.curved_length);
        }
        c
    }

    /// Tube 1's curvature from the world moment: the body-frame moment is
    /// `Σ_present R_z(θ_i) K_i (u_i − u*_i)`, so its bending part gives
    /// `u₁,xy = (R^T m + Σ E_iI_i κ_i (cos θ_i, sin θ_i)) / Σ E_iI_i` (curved tubes only).
    /// `s` is taken inside the current interval (`mid` picks the side of a breakpoint).
    fn curvature(&self, s: f64, x: &State) -> Vector3<f64> {
        let mb = x.r.transpose() * x.m;
        let (mut kb, mut kx, mut ky) = (0.0, 0.0, 0.0);
        for i in 0..self.ei.len() {
            if s <= self.end[i] {
                kb += self.ei[i];
                if s >= self.curved[i] {
                    let theta = x.psi[i] - x.psi[0];
                    kx += self.ei[i] * self.kappa[i] * theta.cos();
                    ky += self.ei[i] * self.kappa[i] * theta.sin();
                }
            }
        }
        Vector3::new((mb.x + kx) / kb, (mb.y + ky) / kb, x.uz[0])
    }

    /// `d/ds` of the state at `s` (strictly inside an interval).
    fn derivative(&self, s: f64, x: &State) -> State {
        let u1 = self.curvature(s, x);
        let n = self.ei.len();
        let mut dpsi = vec![0.0; n];
        let mut duz = vec![0.0; n];
        for i in 0..n {
            if s > self.end[i] {
                continue; // a tube that has ended keeps its angle and torsion
            }
            dpsi[i] = x.uz[i];
            if s >= self.curved[i] {
                // Tube i's own bending (its frame is tube 1's turned by θ_i about z):
                // u_iy = −sin θ u₁ₓ + cos θ u₁ᵧ; GJ u_iz' = E I (u_ix u*_iy − u_iy u*_ix).
                let theta = x.psi[i] - x.psi[0];
                let uiy = -theta.sin() * u1.x + theta.cos() * u1.y;
                duz[i] = -self.ei[i] * uiy * self.kappa[i] / self.gj[i];
            }
        }
        let e3 = x.r.column(2).into_owned();
        State {
            p: e3,
            r: x.r * hat(&u1),
            m: -e3.cross(&self.force),
            psi: dpsi,
            uz: duz,
        }
    }

    /// RK4 from the base state built from the library's unknowns `y = (u₁ₓ, u₁ᵧ, u₁z, u₂z…)`
    /// to tube 1's tip, at most `h` per step, every breakpoint a step end. Returns the tip
    /// state and each tube's torsion at its own tip.
    fn integrate(&self, q: &[f64], y: &[f64], h: f64) -> (State, Vec<f64>) {
        let n = self.ei.len();
        let uz: Vec<f64> = (0..n).map(|i| y[2 + i]).collect();
        // Behind s = 0 each tube twists freely: ψ_i(0) = α_i − β_i u_iz(0).
        let psi: Vec<f64> = (0..n).map(|i| q[i] - q[n + i] * uz[i]).collect();
        let r0 = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), psi[0]).into_inner();
        // The base moment from the base curvature: m_b = K_b u₁ − Σ curved E I κ (cos θ, sin θ),
        // m_bz = Σ GJ_i u_iz (all tubes are present at s = 0).
        let mut x = State {
            p: Vector3::zeros(),
            r: r0,
            m: Vector3::zeros(),
            psi,
            uz,
        };
        let (mut kb, mut kx, mut ky) = (0.0, 0.0, 0.0);
        for i in 0..n {
            kb += self.ei[i];
            if self.curved[i] <= 0.0 {
                let theta = x.psi[i] - x.psi[0];
                kx += self.ei[i] * self.kappa[i] * theta.cos();
                ky += self.ei[i] * self.kappa[i] * theta.sin();
            }
        }
        let mz: f64 = (0..n).map(|i| self.gj[i] * x.uz[i]).sum();
        x.m = r0 * Vector3::new(kb * y[0] - kx, kb * y[1] - ky, mz);
        let tip = self.end[0];
        let mut breaks: Vec<f64> = self
            .curved
            .iter()
            .chain(&self.end)
            .copied()
            .filter(|&b| b > 0.0 && b < tip)
            .chain([tip])
            .collect();
        breaks.sort_by(f64::total_cmp);
        let mut s = 0.0;
        let mut tip_torsion = vec![f64::NAN; n];
        for b in breaks {
            if b - s < 1e-12 {
                continue;
            }
            let steps = ((b - s) / h).ceil() as usize;
            let dh = (b - s) / steps as f64;
            for _ in 0..steps {
                // Evaluate strictly inside the interval (the side of a breakpoint matters).
                let eps = 1e-9 * dh;
                let k1 = self.derivative(s + eps, &x);
                let k2 = self.derivative(s + 0.5 * dh, &x.axpy(0.5 * dh, &k1));
                let k3 = self.derivative(s + 0.5 * dh, &x.axpy(0.5 * dh, &k2));
                let k4 = self.derivative(s + dh - eps, &x.axpy(dh, &k3));
                x = x
                    .axpy(dh / 6.0, &k1)
                    .axpy(dh / 3.0, &k2)
                    .axpy(dh / 3.0, &k3)
                    .axpy(dh / 6.0, &k4);
                s += dh;
            }
            for i in 0..n {
                if (self.end[i] - s).abs() < 1e-12 {
                    tip_torsion[i] = x.uz[i];
                }
            }
        }
        (x, tip_torsion)
    }
}

/// Solves `q` cold under `force` at the `ctr solve` defaults and checks convergence, stability
/// and the independent integration; returns the tip and where the path snapped.
fn check(q: &[f64; 6], force: Vector3<f64>) -> (Vector3<f64>, Option<f64>) {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    let w = Wrench::new(force, Vector3::zeros());
    let r = solver
        .solve(q, &w)
        .unwrap_or_else(|e| panic!("q = {q:?}, f = {force:?}: {e}"));
    assert!(r.report.termination.converged(), "{:?}", r.report);
    assert!(r.report.residual_norm <= 1e-12, "{:?}", r.report);
    let st = r.stability.expect("the stability test runs by default");
    assert!(st.stable && st.margin > 0.0, "q = {q:?}: {st:?}");
    let ctr = Ctr::new(&robot, q, force);
    let (tip, tip_torsion) = ctr.integrate(q, &r.unknowns, 2e-4);
    // Distal conditions of the independent model: no moment at tube 1's tip (the internal
    // moment, N·m, against the tubes' bending-moment scale E₁I₁κ₁), and every tube's torsion
    // zero at its own tip (1/m, against the curvature scale).
    let moment_scale = ctr.ei[0] * ctr.kappa[0];
    assert!(
        tip.m.norm() <= 1e-7 * moment_scale,
        "q = {q:?}: tip moment {:e} N·m",
        tip.m.norm()
    );
    for (i, u) in tip_torsion.iter().enumerate() {
        assert!(
            u.abs() <= 1e-6,
            "q = {q:?}: tube {} tip torsion {u:e}",
            i + 1
        );
    }
    let d = (tip.p - r.world_from_tip.translation.vector).norm();
    assert!(d <= 1e-6, "q = {q:?}: tips {d:e} m apart");
    let rd = (tip.r - r.world_from_tip.rotation.matrix()).norm();
    assert!(rd <= 1e-6, "q = {q:?}: tip frames {rd:e} apart");
    (tip.p, r.snapped)
}

#[test]
fn the_three_issue_17_configurations_converge_on_stable_equilibria_unloaded() {
    for q in &CASES {
        let (_, snapped) = check(q, Vector3::zeros());
        // Each crosses a fold in the rotations: that is where the former rule lost it.
        let t = snapped.unwrap_or_else(|| panic!("q = {q:?}: the path crosses a fold"));
        assert!(t > 0.0 && t <= 1.0, "q = {q:?}: snapped at {t}");
    }
}

#[test]
fn the_three_issue_17_configurations_converge_on_stable_equilibria_under_a_tip_force() {
    for q in &CASES {
        check(q, Vector3::new(0.0, 0.0, -0.2));
        check(q, Vector3::new(0.12, -0.16, 0.0));
    }
}

/// The independent integration is a real check: the library's unknowns with one torsion moved
/// by 1e-4 1/m miss the distal conditions.
#[test]
fn the_independent_check_sees_a_wrong_base_torsion() {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    let q = CASES[0];
    let r = solver.solve(&q, &Wrench::zero()).unwrap();
    let ctr = Ctr::new(&robot, &q, Vector3::zeros());
    let mut y = r.unknowns.clone();
    y[3] += 1e-4;
    let (_, tip_torsion) = ctr.integrate(&q, &y, 2e-4);
    assert!(
        tip_torsion.iter().any(|u| u.abs() > 1e-5),
        "{tip_torsion:?}"
    );
}

/// A path that cannot go on says where and why: with one Newton iteration per solve no path
/// step converges, the step halves to the minimum at every point, and the path stops.
#[test]
fn a_path_that_cannot_go_on_says_where_and_why() {
    let model = CtrModel::new(CtrRobot::table1());
    let mut options = CtrOptions::default();
    options.newton.max_iterations = 1;
    let mut solver = CtrSolver::new(&model, options).unwrap();
    let e = solver.solve(&CASES[0], &Wrench::zero()).unwrap_err();
    match &e {
        CtrError::PathFailed(stop) => {
            let PathStop {
                t,
                phase,
                failure,
                last_iterate,
                ..
            } = stop.as_ref();
            assert!((0.0..1.0).contains(t), "{e}");
            assert_eq!(*phase, "rotations");
            // Every step fails, so each fold the path meets is one where the step rule gave
            // up: it runs out of landings or of snap-throughs.
            assert!(
                matches!(
                    failure,
                    PathFailure::NoLanding { .. } | PathFailure::TooManySnaps { limit: 8 }
                ),
                "{failure:?}"
            );
            assert_eq!(last_iterate.len(), 5);
        }
        other => panic!("expected PathFailed, got {other:?}"),
    }
    let text = e.to_string();
    assert!(text.contains("t = ") && text.contains("rejected"), "{text}");
}

/// Random Table I configurations under 0.2 N in random directions on which the stability test's
/// former cut robot (the robot truncated at s, its tubes torsion-free there) counted two interior
/// conjugate points on equilibria of a branch whose `det B_u(ℓ)` never changed sign: the cold
/// path halved its steps to the fold limit, "landed" again and again, and failed after 8
/// snap-throughs (the first two, `bench ctr-cold --seed 202`) or returned after 3.2–3.5 s on an
/// equilibrium it called unstable (the last two, `--seed 101`). With the cut robot that keeps its
/// distal part rigid, each converges on a stable equilibrium (the second across one fold, in the
/// wrench), and that it is a minimum of the energy is checked in `ctr_stability_energy.rs`.
#[test]
fn loads_that_read_falsely_unstable_converge_on_stable_equilibria() {
    let cases: [([f64; 6], [f64; 3]); 4] = [
        (
            [
                0.7222091152868662,
                -2.277904952472893,
                3.1399386416440582,
                -0.18264791071055583,
                -0.10092127154437254,
                -0.015584611897173278,
            ],
            [
                0.014104956121925258,
                0.008598349125234094,
                0.1993166290230676,
            ],
        ),
        (
            [
                2.1398039621358267,
                -1.3200437908409848,
                -1.5212765918963607,
                -0.21191568443612332,
                -0.14351211949107195,
                -0.03144353413156448,
            ],
            [
                0.11669061318630801,
                -0.0997772642811115,
                0.12817097302736166,
            ],
        ),
        (
            [
                -2.4730095914443915,
                -0.53202434212941,
                -0.6799849112182175,
                -0.2625371615871874,
                -0.20193453321843174,
                -0.09771420622778954,
            ],
            [0.11312403736462154, 0.1190908015636376, 0.11410667444658094],
        ),
        (
            [
                -2.614651077921059,
                1.5557691359934736,
                -1.3658747978232428,
                -0.1386113478120221,
                -0.07233024155210876,
                -0.010009945199023915,
            ],
            [
                0.060751850638891006,
                -0.07799150720092604,
                0.17385780813204157,
            ],
        ),
    ];
    for (k, (q, f)) in cases.iter().enumerate() {
        let (_, snapped) = check(q, Vector3::from_column_slice(f));
        match snapped {
            Some(t) => assert!(k == 1 && t > 1.0, "q = {q:?}: snapped at {t}"),
            None => assert!(k != 1, "q = {q:?}: the path crosses a fold in the wrench"),
        }
    }
}

/// A random Table I configuration under 0.2 N (`bench ctr-cold --seed 404`, dp45) whose path in
/// the usual order (rotations, then the wrench) meets a fold at t = 1.78 that no landing gets
/// past; the wrench on the aligned robot first, then the rotations, reaches a stable
/// equilibrium (after a snap near the end of the rotations).
#[test]
fn a_fold_no_landing_passes_is_avoided_by_the_other_order() {
    let q = [
        2.3896549579276964,
        3.0209764787123192,
        -0.20462190144864278,
        -0.1415507068559,
        -0.138828117052426,
        -0.007689599344301398,
    ];
    let f = Vector3::new(
        -0.04021057729447633,
        0.10472405922317447,
        0.16557771858999024,
    );
    let (_, snapped) = check(&q, f);
    let t = snapped.expect("the other order snaps in its rotations");
    assert!(t > 1.0 && t <= 2.0, "snapped at {t}");
}

/// Where both orders stop, the error says where and why for each: under a 1 N·m tip moment
/// (far beyond the Table I robot's bending capacity) each path meets a fold no landing gets past.
#[test]
fn a_loaded_path_that_cannot_go_on_says_where_and_why_in_both_orders() {
    let model = CtrModel::new(CtrRobot::table1());
    let options = CtrOptions {
        integrator: cosserat::jacobian::Integrator::Rk4 { step: 0.02 },
        ..CtrOptions::default()
    };
    let mut solver = CtrSolver::new(&model, options).unwrap();
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::new(-1.0, 0.0, 0.0));
    let q = [0.3, -0.2, 0.1, -0.25, -0.15, -0.05];
    let e = solver.solve(&q, &w).unwrap_err();
    match &e {
        CtrError::PathFailed(stop) => {
            assert_eq!(stop.phase, "wrench", "{e}");
            assert!(matches!(stop.failure, PathFailure::NoLanding { .. }), "{e}");
            let other = stop
                .other_order
                .as_ref()
                .expect("the other order was tried");
            assert!(other.other_order.is_none());
            assert!((0.0..=2.0).contains(&other.t), "{e}");
        }
        other => panic!("expected PathFailed, got {other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("in the other order (the wrench first)"),
        "{text}"
    );
}
