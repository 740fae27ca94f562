//! Warm TDCR solves along a loaded trajectory (the shared warm path, `robot::warm`): they
//! equal cold solves of the same points, meet the same residual tolerance, and take the
//! quasi-Newton path (no fallback to the full solve) on a smooth trajectory.

use cosserat::fixtures::tdcr_trajectory;
use cosserat::jacobian::JacobianMethod;
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot};

/// Along `fixtures::tdcr_trajectory` under a turning 0.2 N tip force (a phase the defaults were
/// not tuned on), every tenth warm solve and warm compute by derivative propagation has the
/// tip of a cold solve (from the straight robot) of the same point to 1e-9 m, and every warm
/// one meets the Newton tolerance without leaving the quasi-Newton path.
#[test]
fn warm_solves_along_a_loaded_trajectory_equal_cold_solves() {
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(TendonRobot::benchmark(), kind);
        let options = TdcrOptions {
            stability_check: false,
            ..TdcrOptions::default()
        };
        let tol = options.newton.residual_tolerance;
        let mut forward = TdcrSolver::new(&model, options.clone()).unwrap();
        let mut full = TdcrSolver::new(&model, options.clone()).unwrap();
        let mut cold = TdcrSolver::new(&model, options.clone()).unwrap();
        let mut sol = TdcrSolution::empty();
        let mut jac = TdcrJacobians::empty();
        let mut tau = [0.0; 6];
        let (mut quasi_steps, mut checked) = (0, 0);
        for k in 0..80 {
            let w = tdcr_trajectory(0.005, 3.1, 0.2, k, &mut tau);
            forward.solve_into(&tau, &w, &mut sol).unwrap();
            full.compute_into(JacobianMethod::DerivativePropagation, &tau, &w, &mut jac)
                .unwrap();
            if k < 2 {
                continue;
            }
            for s in [&sol, &jac.solution] {
                assert!(!s.cold && !s.warm_fallback, "{kind:?} k = {k}: {s:?}");
                assert!(s.report.residual_norm <= tol, "{kind:?} k = {k}");
            }
            quasi_steps += sol.report.iterations;
            if k % 10 == 0 {
                let c = cold.solve_from_straight(&tau, &w).unwrap();
                assert!(c.cold, "{kind:?}: {c:?}");
                let tip = c.world_from_tip.translation.vector;
                for (name, s) in [("solve", &sol), ("compute", &jac.solution)] {
                    let e = (s.world_from_tip.translation.vector - tip).norm();
                    assert!(
                        e <= 1e-9,
                        "{kind:?} {name} k = {k}: warm tip {e:e} m from cold"
                    );
                    let du = s
                        .unknowns
                        .iter()
                        .zip(&c.unknowns)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0f64, f64::max);
                    assert!(
                        du <= 1e-6,
                        "{kind:?} {name} k = {k}: unknowns differ by {du:e}"
                    );
                }
                // J and C of the warm compute are the cold solution's.
                let cj = cold
                    .compute(JacobianMethod::DerivativePropagation, &tau, &w)
                    .unwrap();
                let (a, b) = (
                    jac.sensitivities.tip.stacked(),
                    cj.sensitivities.tip.stacked(),
                );
                let e = (&a - &b).norm() / b.norm();
                assert!(
                    e <= 1e-6,
                    "{kind:?} k = {k}: [J C] relative difference {e:e}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 7);
        // Under the load the warm path takes quasi-Newton steps (the guess is not exact).
        assert!(quasi_steps > 0, "{kind:?}");
    }
}

/// With the warm path off (`fast_forward: false`) the same trajectory is solved by the full
/// Newton solve from the statics prediction, to the same tolerance and tip.
#[test]
fn the_warm_path_agrees_with_full_newton_solves() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let options = TdcrOptions {
        stability_check: false,
        ..TdcrOptions::default()
    };
    let mut warm = TdcrSolver::new(&model, options.clone()).unwrap();
    let mut newton = TdcrSolver::new(
        &model,
        TdcrOptions {
            fast_forward: false,
            ..options
        },
    )
    .unwrap();
    let mut tau = [0.0; 6];
    for k in 0..40 {
        let w = tdcr_trajectory(0.005, 5.3, 0.2, k, &mut tau);
        let a = warm.solve(&tau, &w).unwrap();
        let b = newton.solve(&tau, &w).unwrap();
        let e = (a.world_from_tip.translation.vector - b.world_from_tip.translation.vector).norm();
        assert!(e <= 1e-9, "k = {k}: {e:e} m");
        assert!(!b.warm_fallback);
    }
}
