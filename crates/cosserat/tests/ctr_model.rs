//! The concentric-tube robot model: partials against finite differences, the zero-rotation
//! piecewise-constant-curvature closed form, the single tube against the single rod, an
//! independent moment-based shooting reference, agreement of the three Jacobian methods with
//! central BVP differences, symmetry of `∂p/∂f`, and typed errors for invalid input.

use cosserat::ctr::{
    CtrError, CtrModel, CtrOptions, CtrRobot, CtrSolver, Tube, compliance_test,
    table2_configurations,
};
use cosserat::fixtures::{CTR_TRAJECTORY_CENTRE, ctr_trajectory};
use cosserat::jacobian::{
    Integrator, JacobianMethod, JacobianOptions, JacobianSolver, Point, RobotModel, RodModel,
    check_model_partials,
};
use cosserat::{CrossSection, Material, Rod, Wrench};
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Rotation3, Vector3};

fn table1() -> CtrModel {
    CtrModel::new(CtrRobot::table1())
}

/// A configuration with every kind of segment: curved parts starting at different s, three
/// tube ends, rotations far from zero.
const Q: [f64; 6] = [0.3, 1.9, -2.2, -0.23, -0.13, -0.04];

fn load() -> Wrench {
    Wrench::new(
        Vector3::new(0.05, -0.08, -0.1),
        Vector3::new(0.002, -0.001, 0.0015),
    )
}

fn options(step: f64) -> CtrOptions {
    CtrOptions {
        integrator: Integrator::Rk45 { step },
        ..CtrOptions::default()
    }
}

#[test]
fn every_model_partial_matches_finite_differences() {
    let model = table1();
    let pose = IsometryMatrix3::from_parts(
        nalgebra::Translation3::new(0.01, -0.03, 0.2),
        Rotation3::new(Vector3::new(0.4, -0.7, 0.2)),
    );
    let w = load();
    let mut breaks = Vec::new();
    model.breakpoints(&Q, &mut breaks).unwrap();
    assert!(breaks.len() >= 6, "{breaks:?}");
    let y = [0.7, -1.1, 3.0, -2.0, 0.5, 1.5, -0.8];
    let u = [3.0, -2.0, 0.5, 1.5, -0.8];
    for seg in 0..breaks.len() - 1 {
        let at = Point {
            segment: seg,
            s: 0.5 * (breaks[seg] + breaks[seg + 1]),
            state: &y,
            world_from_body: &pose,
            actuators: &Q,
            wrench: &w,
        };
        let c = check_model_partials(&model, &at, &u, 1e-6).unwrap();
        assert!(c.max() < 1e-7, "segment {seg}: {c:?}");
    }
}

/// Zero rotations, no load: θ = 0, no torsion, and on each segment the backbone curvature is
/// `(Σ_curved E_iI_i κ_i / Σ_present E_iI_i, 0, 0)`; the frames are products of exponentials.
#[test]
fn zero_rotations_give_piecewise_constant_curvature() {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let q = [0.0, 0.0, 0.0, -0.21, -0.12, -0.035];
    let mut solver = CtrSolver::new(&model, options(2e-3)).unwrap();
    let sol = solver.solve(&q, &Wrench::zero()).unwrap();
    let ell = sol.tip_arc_length;
    let arcs: Vec<f64> = (0..=12).map(|k| ell * k as f64 / 12.0).collect();
    let shape = solver.shape(&q, &Wrench::zero(), &arcs).unwrap();
    // Closed form.
    let mut breaks = Vec::new();
    model.breakpoints(&q, &mut breaks).unwrap();
    let n = 3;
    let curvature_on = |s0: f64| {
        let (mut num, mut den) = (0.0, 0.0);
        for (j, t) in robot.tubes().iter().enumerate() {
            let beta = q[n + j];
            if beta + t.length() > s0 + 1e-12 {
                den += t.bending_stiffness();
                if beta + t.straight_length <= s0 + 1e-12 {
                    num += t.bending_stiffness() * t.curvature;
                }
            }
        }
        num / den
    };
    let frame_at = |s: f64| {
        let mut g = IsometryMatrix3::identity();
        for k in 0..breaks.len() - 1 {
            let (a, b) = (breaks[k], breaks[k + 1].min(s));
            if b <= a {
                break;
            }
            let kappa = curvature_on(a);
            let h = b - a;
            g *= se3::exp(&Twist::new(
                Vector3::new(kappa * h, 0.0, 0.0),
                Vector3::z() * h,
            ));
        }
        g
    };
    for sample in &shape {
        let g = frame_at(sample.s);
        let dp = (sample.world_from_body.translation.vector - g.translation.vector).norm();
        let dr = so3::log(&(sample.world_from_body.rotation * g.rotation.inverse())).norm();
        assert!(
            dp < 1e-9 && dr < 1e-9,
            "s = {}: dp {dp:e}, dr {dr:e}",
            sample.s
        );
        assert!(sample.torsions.iter().all(|t| t.abs() < 1e-10));
        assert!(sample.curvature.y.abs() < 1e-10);
    }
    let tip = frame_at(ell);
    assert!((sol.world_from_tip.translation.vector - tip.translation.vector).norm() < 1e-9);
}

/// One fully curved tube at β = 0 is the single precurved rod: tip pose, J (α is a base
/// rotation about z) and C against the rod model.
#[test]
fn a_single_tube_is_the_single_rod() {
    let tube = Tube {
        inner_diameter: 0.8e-3,
        outer_diameter: 1.2e-3,
        straight_length: 0.0,
        curved_length: 0.15,
        curvature: 8.0,
        youngs_modulus: 60e9,
        shear_modulus: 23.1e9,
    };
    let robot = CtrRobot::new(vec![tube]).unwrap();
    let model = CtrModel::new(robot);
    let w = Wrench::new(
        Vector3::new(0.03, -0.05, 0.02),
        Vector3::new(0.001, 0.0005, -0.0008),
    );
    let mut solver = CtrSolver::new(&model, options(1e-3)).unwrap();
    let q = [0.4, 0.0];
    let ctr = solver
        .compute(JacobianMethod::DerivativePropagation, &q, &w)
        .unwrap();

    let rod = Rod::builder(
        0.15,
        CrossSection::tube(0.4e-3, 0.6e-3).unwrap(),
        Material::new(60e9, 23.1e9).unwrap(),
    )
    .precurvature(Vector3::new(8.0, 0.0, 0.0))
    .base_pose(IsometryMatrix3::from_parts(
        nalgebra::Translation3::identity(),
        Rotation3::from_axis_angle(&Vector3::z_axis(), 0.4),
    ))
    .build()
    .unwrap();
    let rm = RodModel::new(rod);
    let mut rs = JacobianSolver::new(
        &rm,
        JacobianOptions {
            integrator: Integrator::Rk45 { step: 1e-3 },
            ..JacobianOptions::default()
        },
    )
    .unwrap();
    rs.set_unknowns(&[8.0, 0.0, 0.0]).unwrap();
    let r = rs
        .compute(JacobianMethod::DerivativePropagation, &[0.0; 6], &w)
        .unwrap();
    let dp = (ctr.solution.world_from_tip.translation.vector
        - r.tip.world_from_body.translation.vector)
        .norm();
    assert!(dp < 1e-12, "tip position differs by {dp:e}");
    let jc = ctr.sensitivities.tip.jacobian.column(0).into_owned();
    let jr = r.tip.jacobian.column(5).into_owned();
    assert!((&jc - &jr).norm() < 1e-9 * jr.norm(), "{jc} vs {jr}");
    let c = (ctr.sensitivities.tip.compliance - r.tip.compliance).norm() / r.tip.compliance.norm();
    assert!(c < 1e-9, "compliance differs by {c:e}");
}

/// An independent moment-based CTR shooting (world-frame moment as state, classical RK4 on
/// the rotation matrix, FD Newton), sharing no code with the library model.
mod reference {
    use super::*;

    pub struct Reference {
        pub tubes: Vec<Tube>,
    }

    type Rate = (Vector3<f64>, Matrix3<f64>, Vector3<f64>, Vec<f64>, Vec<f64>);

    struct St {
        p: Vector3<f64>,
        r: Matrix3<f64>,
        m: Vector3<f64>,
        theta: Vec<f64>,
        uz: Vec<f64>,
    }

    impl Reference {
        /// Integrates from unknowns, returns (tip pose, residual).
        pub fn shoot(
            &self,
            yu: &[f64],
            q: &[f64],
            w: &Wrench,
            h: f64,
        ) -> (IsometryMatrix3<f64>, Vec<f64>) {
            let n = self.tubes.len();
            let beta = &q[n..];
            let end = |j: usize| beta[j] + self.tubes[j].length();
            let cstart = |j: usize| beta[j] + self.tubes[j].straight_length;
            let ell = end(0);
            let mut bps: Vec<f64> = vec![0.0, ell];
            for j in 0..n {
                bps.push(end(j));
                if cstart(j) > 0.0 {
                    bps.push(cstart(j));
                }
            }
            bps.sort_by(f64::total_cmp);
            bps.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
            let uz0: Vec<f64> = (0..n).map(|j| yu[2 + j]).collect();
            let psis: Vec<f64> = (0..n).map(|j| q[j] - beta[j] * uz0[j]).collect();
            let r0 = *Rotation3::from_axis_angle(&Vector3::z_axis(), psis[0]).matrix();
            let theta: Vec<f64> = (0..n).map(|j| psis[j] - psis[0]).collect();
            // Moment at 0 from u₁ₓ, u₁ᵧ (body), seg props at s = 0.
            let props = |s0: f64, theta: &[f64]| {
                let (mut kb, mut sx, mut sy) = (0.0, 0.0, 0.0);
                for j in 0..n {
                    if end(j) > s0 + 1e-12 {
                        let ei = self.tubes[j].bending_stiffness();
                        kb += ei;
                        if cstart(j) <= s0 + 1e-12 {
                            sx += ei * self.tubes[j].curvature * theta[j].cos();
                            sy += ei * self.tubes[j].curvature * theta[j].sin();
                        }
                    }
                }
                (kb, sx, sy)
            };
            let (kb, sx, sy) = props(0.0, &theta);
            let gj: Vec<f64> = self.tubes.iter().map(|t| t.torsional_stiffness()).collect();
            let mz: f64 = (0..n).map(|j| gj[j] * uz0[j]).sum();
            let mb = Vector3::new(kb * yu[0] - sx, kb * yu[1] - sy, mz);
            let mut st = St {
                p: Vector3::zeros(),
                r: r0,
                m: r0 * mb,
                theta,
                uz: uz0,
            };
            let mut tip_torsion = vec![0.0; n];
            for k in 0..bps.len() - 1 {
                let (a, b) = (bps[k], bps[k + 1]);
                let steps = ((b - a) / h).ceil().max(1.0) as usize;
                let dh = (b - a) / steps as f64;
                let deriv = |st: &St| {
                    let (kb, sx, sy) = props(a, &st.theta);
                    let mb = st.r.transpose() * st.m;
                    let ux = (mb.x + sx) / kb;
                    let uy = (mb.y + sy) / kb;
                    let u = Vector3::new(ux, uy, st.uz[0]);
                    let dp = st.r * Vector3::z();
                    let dr = st.r * so3::hat(&u);
                    let dm = -dp.cross(&w.force);
                    let mut dth = vec![0.0; n];
                    let mut duz = vec![0.0; n];
                    for j in 0..n {
                        if end(j) > a + 1e-12 {
                            dth[j] = st.uz[j] - st.uz[0];
                            if cstart(j) <= a + 1e-12 {
                                let t = &self.tubes[j];
                                // Tube j's own-frame curvature: R_z(θ)ᵀ u₁.
                                let (s, c) = st.theta[j].sin_cos();
                                let ujy = -s * ux + c * uy;
                                duz[j] = -t.bending_stiffness() / gj[j] * t.curvature * ujy;
                            }
                        }
                    }
                    (dp, dr, dm, dth, duz)
                };
                let add = |st: &St, d: &Rate, f: f64| St {
                    p: st.p + d.0 * f,
                    r: st.r + d.1 * f,
                    m: st.m + d.2 * f,
                    theta: st.theta.iter().zip(&d.3).map(|(a, b)| a + b * f).collect(),
                    uz: st.uz.iter().zip(&d.4).map(|(a, b)| a + b * f).collect(),
                };
                for _ in 0..steps {
                    let k1 = deriv(&st);
                    let k2 = deriv(&add(&st, &k1, dh / 2.0));
                    let k3 = deriv(&add(&st, &k2, dh / 2.0));
                    let k4 = deriv(&add(&st, &k3, dh));
                    let s1 = add(&st, &k1, dh / 6.0);
                    let s2 = add(&s1, &k2, dh / 3.0);
                    let s3 = add(&s2, &k3, dh / 3.0);
                    st = add(&s3, &k4, dh / 6.0);
                    // Re-orthonormalise.
                    let svd = st.r.svd(true, true);
                    st.r = svd.u.unwrap() * svd.v_t.unwrap();
                }
                for j in 0..n {
                    if (end(j) - b).abs() < 1e-12 {
                        tip_torsion[j] = st.uz[j];
                    }
                }
            }
            let a = st.r.transpose() * w.moment;
            let mb = st.r.transpose() * st.m;
            let (kb, _, _) = props(bps[bps.len() - 2], &st.theta);
            let mut res = vec![(mb.x - a.x) / kb, (mb.y - a.y) / kb, st.uz[0] - a.z / gj[0]];
            res.extend_from_slice(&tip_torsion[1..]);
            let tip = IsometryMatrix3::from_parts(
                nalgebra::Translation3::from(st.p),
                Rotation3::from_matrix_unchecked(st.r),
            );
            (tip, res)
        }

        pub fn solve(&self, guess: &[f64], q: &[f64], w: &Wrench, h: f64) -> IsometryMatrix3<f64> {
            let m = guess.len();
            let mut x = guess.to_vec();
            for _ in 0..30 {
                let (tip, r) = self.shoot(&x, q, w, h);
                let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm < 1e-11 {
                    return tip;
                }
                let mut jac = DMatrix::zeros(m, m);
                for c in 0..m {
                    let mut xp = x.clone();
                    let d = 1e-7;
                    xp[c] += d;
                    let (_, rp) = self.shoot(&xp, q, w, h);
                    for i in 0..m {
                        jac[(i, c)] = (rp[i] - r[i]) / d;
                    }
                }
                let dx = jac.lu().solve(&nalgebra::DVector::from_vec(r)).unwrap();
                for i in 0..m {
                    x[i] -= dx[i];
                }
            }
            panic!("reference did not converge");
        }
    }
}

#[test]
fn tight_solve_matches_an_independent_reference() {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let w = load();
    let mut solver = CtrSolver::new(&model, CtrOptions::reference()).unwrap();
    let sol = solver.solve(&Q, &w).unwrap();
    let reference = reference::Reference {
        tubes: robot.tubes().to_vec(),
    };
    let tip = reference.solve(&sol.unknowns, &Q, &w, 1e-3);
    let dp = (tip.translation.vector - sol.world_from_tip.translation.vector).norm();
    assert!(
        dp < 1e-6,
        "tip differs from the independent reference by {dp:e} m"
    );
}

#[test]
fn three_methods_agree_with_central_bvp_differences() {
    let model = table1();
    let w = load();
    let opts = CtrOptions {
        arc_lengths: vec![0.2],
        ..options(4e-3)
    };
    let mut solver = CtrSolver::new(&model, opts).unwrap();
    let dp = solver
        .compute(JacobianMethod::DerivativePropagation, &Q, &w)
        .unwrap();
    let ivp = solver
        .compute(JacobianMethod::IvpFiniteDifferences, &Q, &w)
        .unwrap();
    let bvp = solver
        .compute(JacobianMethod::BvpFiniteDifferences, &Q, &w)
        .unwrap();
    let reference = bvp.sensitivities.tip.stacked();
    for (name, r) in [("propagation", &dp), ("IVP FD", &ivp)] {
        let e = (r.sensitivities.tip.stacked() - &reference).norm() / reference.norm();
        assert!(e < 1e-5, "{name}: {e:e}");
        let js = &r.sensitivities.samples[0].jacobian;
        let jb = &bvp.sensitivities.samples[0].jacobian;
        let e = (js - jb).norm() / jb.norm();
        assert!(e < 1e-5, "{name} at s = 0.2: {e:e}");
    }
}

#[test]
fn position_compliance_is_symmetric_under_a_pure_force() {
    let model = table1();
    let w = Wrench::new(Vector3::new(0.1, -0.2, -0.15), Vector3::zeros());
    let mut solver = CtrSolver::new(&model, options(4e-3)).unwrap();
    // Newton straight from the torsion-free guess (not the cold path).
    solver.set_unknowns(&[0.0; 5]).unwrap();
    let r = solver
        .compute(JacobianMethod::DerivativePropagation, &Q, &w)
        .unwrap();
    let a: Matrix3<f64> = r
        .sensitivities
        .tip
        .position_compliance
        .fixed_columns::<3>(0)
        .into_owned();
    let asym = (a - a.transpose()).norm() / a.norm();
    assert!(asym < 1e-6, "asymmetry {asym:e}");
    // This equilibrium (large relative rotations under a lateral, partly compressive force) is
    // on an unstable branch: ∂p/∂f has a negative eigenvalue (about −0.065 m/N), and the full
    // conjugate-point test agrees.
    assert_eq!(compliance_test(&r.sensitivities.tip, &w), Some(false));
    assert_eq!(r.solution.stable(), Some(false));
    assert!(r.solution.stability.unwrap().margin < 0.0);
    // The cold solve's quasi-static path reaches a stable equilibrium there.
    solver.reset();
    let cold = solver
        .compute(JacobianMethod::DerivativePropagation, &Q, &w)
        .unwrap();
    assert_eq!(cold.solution.stable(), Some(true), "{:?}", cold.solution);
    let a: Matrix3<f64> = cold
        .sensitivities
        .tip
        .position_compliance
        .fixed_columns::<3>(0)
        .into_owned();
    assert!((a - a.transpose()).norm() / a.norm() < 1e-6);
    assert_eq!(compliance_test(&cold.sensitivities.tip, &w), Some(true));
    // A moderate configuration under the same force is stable.
    let q = [0.0, 0.5, -0.5, -0.23, -0.13, -0.04];
    solver.reset();
    let r = solver
        .compute(JacobianMethod::DerivativePropagation, &q, &w)
        .unwrap();
    assert_eq!(r.solution.stable(), Some(true));
    assert_eq!(compliance_test(&r.sensitivities.tip, &w), Some(true));
    // A tip moment: the compliance test does not apply; the conjugate-point test runs and says
    // that the loads are not conservative.
    let r = solver
        .compute(JacobianMethod::DerivativePropagation, &q, &load())
        .unwrap();
    assert_eq!(compliance_test(&r.sensitivities.tip, &load()), None);
    let s = r.solution.stability.unwrap();
    assert!(!s.conservative && s.stable, "{s:?}");
}

#[test]
fn invalid_input_gives_typed_errors() {
    let model = table1();
    let robot = model.robot();
    assert!(matches!(
        robot.validate_configuration(&[0.0; 5]),
        Err(CtrError::ConfigurationLength {
            expected: 6,
            got: 5
        })
    ));
    assert!(matches!(
        robot.validate_configuration(&[0.0, 0.0, 0.0, -0.1, -0.2, -0.05]),
        Err(CtrError::InsertionOrder { tube: 1, .. })
    ));
    assert!(matches!(
        robot.validate_configuration(&[0.0, 0.0, 0.0, -0.3, -0.28, -0.09]),
        Err(CtrError::CurvedBehindBase { tube: 2, .. })
    ));
    assert!(matches!(
        robot.validate_configuration(&[0.0, 0.0, 0.0, -0.45, -0.05, -0.04]),
        Err(CtrError::TipOrder { tube: 1, .. })
    ));
    assert!(matches!(
        robot.validate_configuration(&[0.0, f64::NAN, 0.0, -0.25, -0.15, -0.05]),
        Err(CtrError::NonFiniteConfiguration { index: 1, .. })
    ));
    let mut solver = CtrSolver::new(&model, options(1e-2)).unwrap();
    assert!(matches!(
        solver.solve(&[0.0, 0.0, 0.0, -0.25, -0.15, 0.01], &Wrench::zero()),
        Err(CtrError::InsertionOrder { tube: 3, .. })
    ));
    let mut bad = CtrRobot::table1().tubes().to_vec();
    bad[1].outer_diameter = 1.0e-3;
    assert!(matches!(
        CtrRobot::new(bad),
        Err(CtrError::InvalidTube {
            tube: 2,
            field: "outer_diameter",
            ..
        })
    ));
    assert!(matches!(CtrRobot::new(vec![]), Err(CtrError::NoTubes)));
}

#[test]
fn table2_configurations_are_valid_and_spread() {
    let robot = CtrRobot::table1();
    let qs = table2_configurations(&robot, 100).unwrap();
    assert_eq!(qs.len(), 100);
    let mean_alpha: f64 = qs.iter().map(|q| q[1]).sum::<f64>() / 100.0;
    assert!(mean_alpha.abs() < 0.2);
    for q in &qs {
        robot.validate_configuration(q).unwrap();
    }
}

/// The quasi-Newton warm path converges to the same solution as the full Newton solve, and a
/// warm re-solve at the same configuration costs one pass.
#[test]
fn quasi_newton_forward_path_matches_full_newton() {
    let model = table1();
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    let mut fast = CtrSolver::new(&model, options(1e-2)).unwrap();
    let mut full = CtrSolver::new(
        &model,
        CtrOptions {
            fast_forward: false,
            ..options(1e-2)
        },
    )
    .unwrap();
    for k in 0..5 {
        let q = [
            0.01 * k as f64,
            0.5,
            -0.5,
            -0.25 + 0.002 * k as f64,
            -0.15,
            -0.05,
        ];
        let a = fast.solve(&q, &w).unwrap();
        let b = full.solve(&q, &w).unwrap();
        let dp = (a.world_from_tip.translation.vector - b.world_from_tip.translation.vector).norm();
        assert!(dp < 1e-10, "step {k}: {dp:e}");
        assert_eq!(a.stable(), b.stable());
    }
    let q = [0.04, 0.5, -0.5, -0.242, -0.15, -0.05];
    let again = fast.solve(&q, &w).unwrap();
    assert_eq!(again.report.iterations, 0);
    assert_eq!(again.report.residual_evaluations, 1);
}

/// The warm compute along a slowly moving trajectory (the control-loop use): after two steps it
/// predicts each solution to within the tolerance and evaluates it with the derivative-
/// propagation pass alone, and every result matches the full Newton solve + J + C at the same
/// configuration; a jump off the trajectory falls back and still matches.
#[test]
fn warm_compute_follows_a_trajectory_in_one_pass() {
    let model = table1();
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    let (mut warm, mut full) = warm_and_full(
        &model,
        CtrOptions::paper(Integrator::AdamsBashforth4 { step: 0.01 }),
    );
    let q_at = |k: usize| {
        let mut q = [0.0; 6];
        ctr_trajectory(&CTR_TRAJECTORY_CENTRE, 1e-3, k, &mut q);
        q
    };
    let mut single_pass = 0;
    let steps = 40;
    let check = |a: &cosserat::ctr::CtrJacobians, b: &cosserat::ctr::CtrJacobians, at: &str| {
        let dp = (a.solution.world_from_tip.translation.vector
            - b.solution.world_from_tip.translation.vector)
            .norm();
        let (sa, sb) = (a.sensitivities.tip.stacked(), b.sensitivities.tip.stacked());
        let e = (&sa - &sb).norm() / sb.norm();
        assert!(dp < 1e-9 && e < 1e-7, "{at}: tip {dp:e} m, [J C] {e:e}");
        assert!(a.solution.report.residual_norm <= 1e-9, "{at}");
    };
    for k in 0..steps {
        let q = q_at(k);
        let a = warm
            .compute(JacobianMethod::DerivativePropagation, &q, &w)
            .unwrap();
        let b = full
            .compute(JacobianMethod::DerivativePropagation, &q, &w)
            .unwrap();
        check(&a, &b, &format!("step {k}"));
        assert_eq!(a.sensitivities.stats.augmented_integrations, 1);
        if a.solution.report.residual_evaluations == 1 {
            single_pass += 1;
        } else {
            eprintln!("step {k}: {:?}", a.solution.report);
        }
    }
    assert!(
        single_pass >= steps - 5,
        "{single_pass} of {steps} in one pass"
    );
    let jump = [1.2, -0.4, 2.0, -0.2, -0.12, -0.03];
    let a = warm
        .compute(JacobianMethod::DerivativePropagation, &jump, &w)
        .unwrap();
    let b = full
        .compute(JacobianMethod::DerivativePropagation, &jump, &w)
        .unwrap();
    check(&a, &b, "jump");
}

/// A solver with the warm paths and one without them (`fast_forward: false`), same options.
fn warm_and_full(model: &CtrModel, options: CtrOptions) -> (CtrSolver<'_>, CtrSolver<'_>) {
    let full = CtrOptions {
        fast_forward: false,
        ..options.clone()
    };
    (
        CtrSolver::new(model, options).unwrap(),
        CtrSolver::new(model, full).unwrap(),
    )
}

/// A model that claims a different set of wrench components entering the IVP than the CTR's own
/// (the tip force only), delegating everything else.
struct Claims(CtrModel, [bool; 6]);

impl RobotModel for Claims {
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn unknown_dim(&self) -> usize {
        self.0.unknown_dim()
    }
    fn actuator_dim(&self) -> usize {
        self.0.actuator_dim()
    }
    fn breakpoints(&self, q: &[f64], out: &mut Vec<f64>) -> Result<(), cosserat::ModelError> {
        self.0.breakpoints(q, out)
    }
    fn breakpoint_gradient(&self, k: usize, q: &[f64], g: &mut [f64]) {
        self.0.breakpoint_gradient(k, q, g)
    }
    fn body_twist(&self, seg: usize, y: &[f64]) -> Twist {
        self.0.body_twist(seg, y)
    }
    fn body_twist_jacobian(&self, seg: usize, y: &[f64], out: &mut DMatrix<f64>) {
        self.0.body_twist_jacobian(seg, y, out)
    }
    fn base_pose(&self, u: &[f64], q: &[f64], w: &Wrench) -> IsometryMatrix3<f64> {
        self.0.base_pose(u, q, w)
    }
    fn base_state(&self, u: &[f64], q: &[f64], w: &Wrench, out: &mut [f64]) {
        self.0.base_state(u, q, w, out)
    }
    fn base_partials(
        &self,
        u: &[f64],
        q: &[f64],
        w: &Wrench,
        out: &mut cosserat::jacobian::BasePartials,
    ) {
        self.0.base_partials(u, q, w, out)
    }
    fn derivative(&self, at: &Point<'_>, out: &mut [f64]) {
        self.0.derivative(at, out)
    }
    fn derivative_partials(&self, at: &Point<'_>, out: &mut cosserat::jacobian::Partials) {
        self.0.derivative_partials(at, out)
    }
    fn transition(&self, k: usize, at: &Point<'_>, out: &mut [f64]) {
        self.0.transition(k, at, out)
    }
    fn transition_partials(
        &self,
        k: usize,
        at: &Point<'_>,
        out: &mut cosserat::jacobian::Partials,
    ) {
        self.0.transition_partials(k, at, out)
    }
    fn residual(&self, at: &Point<'_>, out: &mut [f64]) {
        self.0.residual(at, out)
    }
    fn residual_partials(&self, at: &Point<'_>, out: &mut cosserat::jacobian::Partials) {
        self.0.residual_partials(at, out)
    }
    fn unknown_scales(&self, out: &mut [f64]) {
        self.0.unknown_scales(out)
    }
    fn actuator_scales(&self, out: &mut [f64]) {
        self.0.actuator_scales(out)
    }
    fn wrench_scales(&self) -> [f64; 6] {
        self.0.wrench_scales()
    }
    fn wrench_enters_ivp(&self) -> [bool; 6] {
        self.1
    }
}

/// Leaving the tip moment's columns out of derivative propagation changes nothing (they stay
/// zero along s), and the partials check catches a model that wrongly leaves out the force.
#[test]
fn wrench_components_outside_the_ivp_are_skipped_exactly() {
    let w = load();
    let opts = JacobianOptions {
        integrator: Integrator::Rk45 { step: 1e-2 },
        ..JacobianOptions::default()
    };
    let ctr = table1();
    let all = Claims(table1(), [true; 6]);
    assert_eq!(
        ctr.wrench_enters_ivp(),
        [true, true, true, false, false, false]
    );
    let mut a = JacobianSolver::new(&ctr, opts.clone()).unwrap();
    let mut b = JacobianSolver::new(&all, opts).unwrap();
    let ra = a
        .compute(JacobianMethod::DerivativePropagation, &Q, &w)
        .unwrap();
    let rb = b
        .compute(JacobianMethod::DerivativePropagation, &Q, &w)
        .unwrap();
    let ej = (&ra.tip.jacobian - &rb.tip.jacobian).norm() / rb.tip.jacobian.norm();
    let ec = (ra.tip.compliance - rb.tip.compliance).norm() / rb.tip.compliance.norm();
    assert!(ej < 1e-13 && ec < 1e-13, "J {ej:e}, C {ec:e}");

    let pose = IsometryMatrix3::from_parts(
        nalgebra::Translation3::new(0.01, -0.03, 0.2),
        Rotation3::new(Vector3::new(0.4, -0.7, 0.2)),
    );
    let y = [0.7, -1.1, 3.0, -2.0, 0.5, 1.5, -0.8];
    let u = [3.0, -2.0, 0.5, 1.5, -0.8];
    let at = Point {
        segment: 2,
        s: 0.12,
        state: &y,
        world_from_body: &pose,
        actuators: &Q,
        wrench: &w,
    };
    let right = check_model_partials(&ctr, &at, &u, 1e-6).unwrap();
    assert!(right.max() < 1e-7, "{right:?}");
    let wrong = check_model_partials(&Claims(table1(), [false; 6]), &at, &u, 1e-6).unwrap();
    assert!(wrong.derivative > 1e-3, "{wrong:?}");
}

/// Warm forward solves along a slowly moving trajectory: the polynomial predictor through the
/// last solutions lands within the tolerance, so after a few steps a solve is one plain pass,
/// and every solution matches the full Newton solve.
#[test]
fn warm_solves_follow_a_trajectory_in_one_pass() {
    let model = table1();
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    let (mut warm, mut full) = warm_and_full(
        &model,
        CtrOptions {
            stability_check: false,
            ..CtrOptions::paper(Integrator::AdamsBashforth4 { step: 0.01 })
        },
    );
    let (steps, mut single_pass) = (40, 0);
    let mut q = [0.0; 6];
    for k in 0..steps {
        ctr_trajectory(&CTR_TRAJECTORY_CENTRE, 1e-3, k, &mut q);
        let a = warm.solve(&q, &w).unwrap();
        let b = full.solve(&q, &w).unwrap();
        let dp = (a.world_from_tip.translation.vector - b.world_from_tip.translation.vector).norm();
        assert!(dp < 1e-9, "step {k}: {dp:e} m");
        assert!(a.report.residual_norm <= 1e-9, "step {k}");
        if a.report.residual_evaluations == 1 {
            single_pass += 1;
        }
    }
    assert!(
        single_pass >= steps - 6,
        "{single_pass} of {steps} in one pass"
    );
}
