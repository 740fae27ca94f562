//! The single rod in the Jacobian paper's general model form: model partials against finite
//! differences, agreement of the three methods with a central-difference BVP reference, the
//! symmetry of the compliance under conservative loads, Euler–Bernoulli small-deflection
//! values, and rigid-body invariance.

use cosserat::jacobian::{
    DifferenceScheme, FiniteDifference, Integrator, JacobianMethod, JacobianOptions,
    JacobianResult, JacobianSolver, Point, RobotModel, RodModel, ShootingJacobian,
    check_model_partials, rod_compliance,
};
use cosserat::{CrossSection, Material, ModelError, Rod, SolveError, Wrench};
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// The collocation paper's rod (Nitinol, 2 mm × 200 mm, E = 70 GPa, ν = 0.3).
fn rod() -> Rod {
    cosserat::fixtures::paper_rod()
}

/// A precurved rod under gravity on a tilted, offset base: nothing is aligned with anything.
fn general_rod() -> Rod {
    Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(Vector3::new(2.0, -1.0, 0.5))
    .gravity(6450.0, Vector3::new(0.0, 0.0, -9.81))
    .base_pose(IsometryMatrix3::from_parts(
        Translation3::new(0.01, -0.02, 0.03),
        Rotation3::new(Vector3::new(0.3, -0.2, 0.4)),
    ))
    .build()
    .unwrap()
}

fn wrench_3d() -> Wrench {
    Wrench::new(
        Vector3::new(0.4, -0.3, 0.2),
        Vector3::new(0.02, 0.03, -0.01),
    )
}

fn frob_rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn full(r: &JacobianResult, i: Option<usize>) -> DMatrix<f64> {
    match i {
        None => r.tip.stacked(),
        Some(i) => r.samples[i].stacked(),
    }
}

/// The tight central-difference BVP reference for [`general_rod`] under [`wrench_3d`], computed
/// once for the tests that share it.
fn reference() -> &'static JacobianResult {
    static REFERENCE: std::sync::OnceLock<JacobianResult> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        rod_compliance(
            &general_rod(),
            &wrench_3d(),
            JacobianMethod::BvpFiniteDifferences,
            &reference_options(),
        )
        .unwrap()
    })
}

/// A coarse fixed step for tests whose subject is not integration accuracy.
fn coarse() -> JacobianOptions {
    JacobianOptions {
        integrator: Integrator::Rk45 { step: 0.02 },
        ..JacobianOptions::default()
    }
}

fn reference_options() -> JacobianOptions {
    JacobianOptions {
        finite_difference: FiniteDifference {
            scheme: DifferenceScheme::Central,
            relative_step: 1e-4,
        },
        arc_lengths: vec![0.05, 0.1, 0.2],
        ..JacobianOptions::default()
    }
}

#[test]
fn rod_model_partials_match_finite_differences() {
    let model = RodModel::new(general_rod());
    let g = IsometryMatrix3::from_parts(
        Translation3::new(0.05, 0.02, 0.15),
        Rotation3::new(Vector3::new(-0.7, 0.4, 1.1)),
    );
    let y = [3.0, -2.0, 0.7];
    let q = [0.01, -0.02, 0.005, 0.2, -0.1, 0.3];
    let w = wrench_3d();
    let at = Point {
        segment: 0,
        s: 0.07,
        state: &y,
        world_from_body: &g,
        actuators: &q,
        wrench: &w,
    };
    let check = check_model_partials(&model, &at, &[1.0, 2.0, -0.5], 1e-6).unwrap();
    assert!(check_model_partials(&model, &at, &[1.0], 1e-6).is_err());
    assert!(check.max() < 1e-7, "{check:?}");
}

#[test]
fn derivative_propagation_matches_central_bvp_differences() {
    let rod = general_rod();
    let opts = reference_options();
    let dp = rod_compliance(
        &rod,
        &wrench_3d(),
        JacobianMethod::DerivativePropagation,
        &opts,
    )
    .unwrap();
    let bvp = rod_compliance(
        &rod,
        &wrench_3d(),
        JacobianMethod::BvpFiniteDifferences,
        &opts,
    )
    .unwrap();
    let ivp = rod_compliance(
        &rod,
        &wrench_3d(),
        JacobianMethod::IvpFiniteDifferences,
        &opts,
    )
    .unwrap();
    for i in [None, Some(0), Some(1), Some(2)] {
        let (d, b, v) = (full(&dp, i), full(&bvp, i), full(&ivp, i));
        assert!(
            frob_rel(&d, &b) < 1e-6,
            "{i:?}: DP vs BVP-FD {:e}",
            frob_rel(&d, &b)
        );
        assert!(
            frob_rel(&v, &b) < 1e-6,
            "{i:?}: IVP-FD vs BVP-FD {:e}",
            frob_rel(&v, &b)
        );
    }
    // The tip sample equals the tip.
    assert!(frob_rel(&full(&dp, Some(2)), &full(&dp, None)) < 1e-14);
    // The point Jacobians are v + ω × p of the spatial columns, and non-trivial here.
    let pj = &dp.tip.position_jacobian;
    let pb = &bvp.tip.position_jacobian;
    assert!((pj - pb).norm() < 1e-6 * pb.norm());
    assert!((&dp.tip.jacobian - DMatrix::identity(6, 6)).norm() > 1e-3);
    // Costs: one augmented pass against many IVPs and BVPs.
    assert_eq!(dp.stats.ivp_integrations, 0);
    assert_eq!(ivp.stats.ivp_integrations, 1 + 2 * 15);
    assert_eq!(bvp.stats.bvp_solves, 1 + 2 * 12);
    assert_eq!(bvp.stats.ivp_integrations, 1);
}

#[test]
fn forward_differences_and_every_integrator_agree() {
    let rod = general_rod();
    let b = full(reference(), None);
    for integrator in [
        Integrator::Rk45 { step: 0.01 },
        Integrator::Rk23 { step: 0.004 },
        Integrator::AdamsBashforth4 { step: 0.004 },
        Integrator::adaptive(1e-9, 1e-11),
    ] {
        // BVP finite differences once (they are the slowest in a debug build).
        let methods: &[JacobianMethod] = if matches!(integrator, Integrator::Rk45 { .. }) {
            &[
                JacobianMethod::DerivativePropagation,
                JacobianMethod::IvpFiniteDifferences,
                JacobianMethod::BvpFiniteDifferences,
            ]
        } else {
            &[
                JacobianMethod::DerivativePropagation,
                JacobianMethod::IvpFiniteDifferences,
            ]
        };
        for &method in methods {
            let opts = JacobianOptions {
                integrator,
                finite_difference: FiniteDifference::forward(),
                shooting_jacobian: ShootingJacobian::FiniteDifference,
                ..JacobianOptions::default()
            };
            let r = rod_compliance(&rod, &wrench_3d(), method, &opts).unwrap();
            let e = frob_rel(&full(&r, None), &b);
            assert!(e < 1e-4, "{} / {}: {e:e}", integrator.name(), method.name());
        }
    }
}

#[test]
fn force_compliance_is_symmetric_and_a_world_fixed_moment_breaks_it() {
    let rod = rod();
    let opts = JacobianOptions::default();
    let pure_force = Wrench::new(Vector3::new(1.0, -0.6, 0.4), Vector3::zeros());
    let r = rod_compliance(
        &rod,
        &pure_force,
        JacobianMethod::DerivativePropagation,
        &opts,
    )
    .unwrap();
    let cpf: Matrix3<f64> = r
        .tip
        .position_compliance
        .fixed_view::<3, 3>(0, 0)
        .into_owned();
    let asym = (cpf - cpf.transpose()).norm() / cpf.norm();
    assert!(asym < 1e-8, "asymmetry {asym:e}");
    // Large deflection: far from the linear compliance.
    assert!(r.tip.world_from_body.translation.vector.x > 0.03);

    // Gravity is conservative too.
    let heavy = general_rod();
    let r = rod_compliance(
        &heavy,
        &pure_force,
        JacobianMethod::DerivativePropagation,
        &opts,
    )
    .unwrap();
    let cpf: Matrix3<f64> = r
        .tip
        .position_compliance
        .fixed_view::<3, 3>(0, 0)
        .into_owned();
    assert!((cpf - cpf.transpose()).norm() / cpf.norm() < 1e-8);

    // With a world-fixed tip moment the load is not conservative.
    let with_moment = Wrench::new(pure_force.force, Vector3::new(0.05, 0.08, -0.03));
    let r = rod_compliance(
        &rod,
        &with_moment,
        JacobianMethod::DerivativePropagation,
        &opts,
    )
    .unwrap();
    let cpf: Matrix3<f64> = r
        .tip
        .position_compliance
        .fixed_view::<3, 3>(0, 0)
        .into_owned();
    let asym = (cpf - cpf.transpose()).norm() / cpf.norm();
    assert!(asym > 1e-3, "asymmetry {asym:e}");
}

#[test]
fn straight_cantilever_matches_euler_bernoulli() {
    let rod = rod();
    let (l, ei, gj) = (rod.length(), rod.stiffness().x, rod.stiffness().z);
    let tiny = Wrench::new(Vector3::new(1e-7, -1e-7, 0.0), Vector3::new(0.0, 1e-8, 0.0));
    for method in [
        JacobianMethod::DerivativePropagation,
        JacobianMethod::IvpFiniteDifferences,
        JacobianMethod::BvpFiniteDifferences,
    ] {
        let opts = JacobianOptions {
            arc_lengths: vec![0.05, 0.1],
            ..coarse()
        };
        let r = rod_compliance(&rod, &tiny, method, &opts).unwrap();
        let pc = &r.tip.position_compliance;
        let c = &r.tip.compliance;
        let close = |a: f64, b: f64, what: &str| {
            assert!(
                (a - b).abs() < 1e-5 * b.abs(),
                "{}: {what}: {a:e} vs {b:e}",
                method.name()
            )
        };
        close(pc[(0, 0)], l.powi(3) / (3.0 * ei), "∂p_x/∂f_x = L³/3EI");
        close(pc[(1, 1)], l.powi(3) / (3.0 * ei), "∂p_y/∂f_y = L³/3EI");
        close(pc[(0, 4)], l.powi(2) / (2.0 * ei), "∂p_x/∂l_y = L²/2EI");
        close(pc[(1, 3)], -l.powi(2) / (2.0 * ei), "∂p_y/∂l_x = −L²/2EI");
        close(c[(4, 0)], l.powi(2) / (2.0 * ei), "∂θ_y/∂f_x = L²/2EI");
        close(c[(4, 4)], l / ei, "∂θ_y/∂l_y = L/EI");
        close(c[(3, 3)], l / ei, "∂θ_x/∂l_x = L/EI");
        close(c[(5, 5)], l / gj, "∂θ_z/∂l_z = L/GJ");
        assert!(pc[(2, 2)].abs() < 1e-9 * l.powi(3) / ei, "inextensible");
        // At an interior point s, a tip force F deflects it by F s² (3L − s) / (6EI) and a tip
        // moment M by M s² / (2EI).
        for (i, s) in [0.05, 0.1].into_iter().enumerate() {
            let p = &r.samples[i].position_compliance;
            close(
                p[(0, 0)],
                s * s * (3.0 * l - s) / (6.0 * ei),
                "interior ∂p_x/∂f_x",
            );
            close(p[(0, 4)], s * s / (2.0 * ei), "interior ∂p_x/∂l_y");
        }
    }
}

#[test]
fn unloaded_rod_moves_rigidly_with_its_base() {
    let rod = Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(Vector3::new(4.0, 0.0, 1.0))
    .build()
    .unwrap();
    let opts = JacobianOptions {
        arc_lengths: vec![0.0, 0.13],
        ..coarse()
    };
    for method in [
        JacobianMethod::DerivativePropagation,
        JacobianMethod::IvpFiniteDifferences,
        JacobianMethod::BvpFiniteDifferences,
    ] {
        let r = rod_compliance(&rod, &Wrench::zero(), method, &opts).unwrap();
        for p in std::iter::once(&r.tip).chain(&r.samples) {
            let e = (&p.jacobian - DMatrix::identity(6, 6)).norm();
            assert!(
                e < 1e-7,
                "{} at s = {}: ‖J − I‖ = {e:e}",
                method.name(),
                p.s
            );
        }
        // The point Jacobian of a rigid motion: ∂p/∂[v; ω] = [I, −p̂].
        let p = r.tip.world_from_body.translation.vector;
        let expected_w = -cosserat_lie::so3::hat(&p);
        let got_w = r.tip.position_jacobian.columns(3, 3).into_owned();
        assert!((got_w - DMatrix::from_column_slice(3, 3, expected_w.as_slice())).norm() < 1e-7);
    }
}

#[test]
fn shooting_with_propagated_b_u_converges_quadratically() {
    let model = RodModel::new(general_rod());
    let mut solver = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
    let report = solver.solve(&[0.0; 6], &wrench_3d()).unwrap();
    assert!(report.termination.converged());
    assert!(report.iterations <= 8, "{report:?}");
    assert!(report.residual_norm < 1e-12);
    // A warm start from the solution converges at once.
    let again = solver.solve(&[0.0; 6], &wrench_3d()).unwrap();
    assert_eq!(again.iterations, 0);
    assert_eq!(model.unknown_dim(), solver.unknowns().len());
    // The trait is object safe: the same through `&dyn RobotModel`.
    let dyn_model: &dyn RobotModel = &model;
    let mut dyn_solver = JacobianSolver::new(dyn_model, JacobianOptions::default()).unwrap();
    dyn_solver.solve(&[0.0; 6], &wrench_3d()).unwrap();
    assert_eq!(dyn_solver.unknowns(), solver.unknowns());
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    let rod = rod();
    let w = Wrench::zero();
    let m = JacobianMethod::DerivativePropagation;
    let bad_step = JacobianOptions {
        integrator: Integrator::Rk45 { step: -1.0 },
        ..JacobianOptions::default()
    };
    assert!(matches!(
        rod_compliance(&rod, &w, m, &bad_step),
        Err(SolveError::Model(ModelError::InvalidOption { .. }))
    ));
    let bad_fd = JacobianOptions {
        finite_difference: FiniteDifference {
            scheme: DifferenceScheme::Forward,
            relative_step: 0.0,
        },
        ..JacobianOptions::default()
    };
    assert!(rod_compliance(&rod, &w, m, &bad_fd).is_err());
    let bad_s = JacobianOptions {
        arc_lengths: vec![0.5],
        ..JacobianOptions::default()
    };
    assert!(matches!(
        rod_compliance(&rod, &w, m, &bad_s),
        Err(SolveError::Model(ModelError::ArcLengthOutOfRange { .. }))
    ));
    let nan = Wrench::new(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    assert!(rod_compliance(&rod, &nan, m, &JacobianOptions::default()).is_err());
    let model = RodModel::new(rod.clone());
    let mut solver = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
    assert!(solver.solve(&[0.0; 5], &w).is_err());
    assert!(solver.set_unknowns(&[0.0; 2]).is_err());
}

#[test]
fn in_place_results_equal_fresh_ones() {
    let model = RodModel::new(general_rod());
    let opts = JacobianOptions {
        arc_lengths: vec![0.1, 0.03],
        ..coarse()
    };
    let mut solver = JacobianSolver::new(&model, opts).unwrap();
    let q = [0.0; 6];
    let fresh = solver
        .compute(JacobianMethod::DerivativePropagation, &q, &wrench_3d())
        .unwrap();
    let mut reused = solver
        .jacobian_at_solution(JacobianMethod::IvpFiniteDifferences, &q, &wrench_3d())
        .unwrap();
    solver
        .jacobian_at_solution_into(
            JacobianMethod::DerivativePropagation,
            &q,
            &wrench_3d(),
            &mut reused,
        )
        .unwrap();
    assert_eq!(reused.tip, fresh.tip);
    assert_eq!(reused.samples, fresh.samples);
    assert_eq!(reused.stats.augmented_integrations, 1);
    assert_eq!(reused.samples[1].s, 0.03);
}

#[test]
fn rotating_the_whole_problem_rotates_j_and_c() {
    // Rotating base pose, tip wrench and gravity by Q about the world origin maps every spatial
    // twist and world wrench by D = diag(Q, Q): J′ = D J Dᵀ and C′ = D C Dᵀ.
    let q_rot = Rotation3::new(Vector3::new(0.7, -0.4, 1.9));
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.01, -0.02, 0.03),
        Rotation3::new(Vector3::new(0.3, -0.2, 0.4)),
    );
    let make = |rot: &Rotation3<f64>| {
        Rod::builder(
            0.2,
            CrossSection::solid(1e-3).unwrap(),
            Material::from_poisson(70e9, 0.3).unwrap(),
        )
        .precurvature(Vector3::new(2.0, -1.0, 0.5))
        .gravity(6450.0, rot * Vector3::new(0.0, 0.0, -9.81))
        .base_pose(IsometryMatrix3::from_parts(
            Translation3::from(rot * base.translation.vector),
            rot * base.rotation,
        ))
        .build()
        .unwrap()
    };
    let w = wrench_3d();
    let w_rot = Wrench::new(q_rot * w.force, q_rot * w.moment);
    let opts = coarse();
    let m = JacobianMethod::DerivativePropagation;
    let a = rod_compliance(&make(&Rotation3::identity()), &w, m, &opts).unwrap();
    let b = rod_compliance(&make(&q_rot), &w_rot, m, &opts).unwrap();
    let mut d = DMatrix::zeros(6, 6);
    d.view_mut((0, 0), (3, 3)).copy_from(q_rot.matrix());
    d.view_mut((3, 3), (3, 3)).copy_from(q_rot.matrix());
    let c_a = DMatrix::from_column_slice(6, 6, a.tip.compliance.as_slice());
    let c_b = DMatrix::from_column_slice(6, 6, b.tip.compliance.as_slice());
    let c_expected = &d * &c_a * d.transpose();
    assert!((&c_b - &c_expected).norm() < 1e-9 * c_a.norm());
    let j_expected = &d * &a.tip.jacobian * d.transpose();
    assert!((&b.tip.jacobian - &j_expected).norm() < 1e-9 * a.tip.jacobian.norm());
    // And the frames are not trivially aligned: the compliance is far from diagonal.
    assert!((&c_a - DMatrix::from_diagonal(&c_a.diagonal())).norm() > 0.1 * c_a.norm());
}
