//! Shape = solution (issue 18, item 4): a robot's samples, disks and tendon paths come from
//! a pass with the steps of the one that gave its reported tip, so at adaptive Dormand–Prince
//! 1e-4 — loose enough that a cut step would move the tip by micrometres (measured before the
//! fix: 16 µm rod shooting, 1.3 µm CTR, 2.6 µm TDCR) — the tip sample and the last disk are
//! `tip_position` exactly, and asking for samples never changes the tip. Dense-output samples
//! converge to a tight solve's as the tolerance does.

use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver};
use cosserat::fixtures::paper_rod;
use cosserat::jacobian::{Integrator, JacobianMethod, JacobianOptions, JacobianSolver, RodModel};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolver, TendonRobot};
use cosserat::{RodSolver, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};

const LOOSE: f64 = 1e-4;

/// `‖p_a − p_b‖` (m).
fn gap(a: &IsometryMatrix3<f64>, b: &IsometryMatrix3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// Rod shooting: the samples' pass is the solve's (the whole rod at its steps); the tip
/// sample is the tip bit for bit, whatever else is sampled.
#[test]
fn rod_shooting_samples_leave_the_tip_alone() {
    let rod = paper_rod();
    let l = rod.length();
    let w = Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::new(0.0, 0.0, 0.05));
    let options =
        ShootingOptions::with_integrator(IntegratorKind::DormandPrince45 { tolerance: LOOSE });
    let mut solver = ShootingSolver::new(&rod, options).unwrap();
    solver.solve(&w).unwrap();
    let tip = solver.world_from_tip();
    for samples in [
        vec![l],
        (0..=10).map(|k| 0.1 * l * k as f64).collect::<Vec<_>>(),
        vec![0.0, 0.0137, 0.5 * l, 0.7 * l, l, 0.999 * l],
    ] {
        let out = solver.samples(&samples).unwrap();
        let at_tip = out.iter().find(|s| s.s == l).unwrap();
        assert_eq!(at_tip.world_from_body, tip, "{samples:?}");
    }
}

/// The rod in the general model form: a compute with samples (the tip among them) has the
/// tip of the compute without, bit for bit, and its tip sample is its tip.
#[test]
fn jacobian_solver_rod_samples_leave_the_tip_alone() {
    let rod = paper_rod();
    let l = rod.length();
    let model = RodModel::new(rod);
    let w = Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::new(0.0, 0.0, 0.05));
    let q = [0.0; 6];
    let solve = |arc_lengths: Vec<f64>, method| {
        let options = JacobianOptions {
            integrator: Integrator::adaptive(LOOSE, LOOSE),
            arc_lengths,
            ..JacobianOptions::default()
        };
        let mut solver = JacobianSolver::new(&model, options).unwrap();
        solver.compute(method, &q, &w).unwrap()
    };
    for method in [
        JacobianMethod::DerivativePropagation,
        JacobianMethod::IvpFiniteDifferences,
    ] {
        let plain = solve(Vec::new(), method);
        let sampled = solve(vec![0.05, 0.1237, l, 0.15], method);
        assert_eq!(sampled.tip.world_from_body, plain.tip.world_from_body);
        assert_eq!(sampled.unknowns, plain.unknowns, "{method:?}");
        assert_eq!(
            sampled.samples[2].world_from_body,
            plain.tip.world_from_body
        );
    }
}

/// The CTR: after a solve or a compute by any method, a shape's sample at the tip is the
/// reported tip; a compute with sample arc lengths has the tip of one without.
#[test]
fn ctr_shape_tip_is_the_solution_tip() {
    let model = CtrModel::new(CtrRobot::table1());
    let q = [0.3, 1.0, -0.5, -0.25, -0.15, -0.05];
    let w = Wrench::new(Vector3::new(0.05, 0.0, -0.1), Vector3::zeros());
    let ell = q[3] + model.robot().tubes()[0].length();
    let at = [0.01, 0.1, 0.2, 0.3, 0.34, ell];
    let options = |arc_lengths: Vec<f64>| CtrOptions {
        integrator: Integrator::adaptive(LOOSE, LOOSE),
        arc_lengths,
        ..CtrOptions::default()
    };
    let mut solver = CtrSolver::new(&model, options(Vec::new())).unwrap();
    let sol = solver.solve(&q, &w).unwrap();
    let shape = solver.shape(&q, &w, &at).unwrap();
    assert_eq!(shape[5].world_from_body, sol.world_from_tip);
    for method in [
        JacobianMethod::DerivativePropagation,
        JacobianMethod::IvpFiniteDifferences,
        JacobianMethod::BvpFiniteDifferences,
    ] {
        let r = solver.compute(method, &q, &w).unwrap();
        let shape = solver.shape(&q, &w, &at).unwrap();
        let g = gap(&shape[5].world_from_body, &r.solution.world_from_tip);
        assert!(g <= 1e-12, "{method:?}: {g:e} m");
        assert_eq!(
            shape[5].world_from_body, r.solution.world_from_tip,
            "{method:?}"
        );
        // Asking for the samples' sensitivities does not move the tip either (arc lengths
        // off the moving tip for the finite-difference methods).
        let mut with = CtrSolver::new(&model, options(at[..5].to_vec())).unwrap();
        let mut without = CtrSolver::new(&model, options(Vec::new())).unwrap();
        let a = with.compute(method, &q, &w).unwrap();
        let b = without.compute(method, &q, &w).unwrap();
        assert_eq!(
            a.solution.world_from_tip, b.solution.world_from_tip,
            "{method:?}"
        );
    }
}

/// The TDCR, both rod theories: after a solve or a compute, the last disk and a sample at L
/// are the reported tip; sample arc lengths do not move the tip.
#[test]
fn tdcr_last_disk_is_the_solution_tip() {
    let tau = [0.0, 0.0, 0.0, 3.0, 1.0, 0.0];
    let w = Wrench::new(Vector3::new(0.1, 0.0, -0.2), Vector3::zeros());
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(TendonRobot::benchmark(), kind);
        let l = model.robot().length();
        let at = [0.05, 0.1, 0.25, 0.33, l];
        let options = |arc_lengths: Vec<f64>| TdcrOptions {
            integrator: Integrator::adaptive(LOOSE, LOOSE),
            arc_lengths,
            ..TdcrOptions::default()
        };
        let mut solver = TdcrSolver::new(&model, options(Vec::new())).unwrap();
        let sol = solver.solve(&tau, &w).unwrap();
        let shape = solver.shape(&tau, &w, &at).unwrap();
        let disk = &shape.disks.last().unwrap().world_from_body;
        assert_eq!(*disk, sol.world_from_tip, "{kind:?}");
        assert_eq!(
            shape.samples[4].world_from_body, sol.world_from_tip,
            "{kind:?}"
        );
        for method in [
            JacobianMethod::DerivativePropagation,
            JacobianMethod::IvpFiniteDifferences,
            JacobianMethod::BvpFiniteDifferences,
        ] {
            let r = solver.compute(method, &tau, &w).unwrap();
            let shape = solver.shape(&tau, &w, &at).unwrap();
            let disk = &shape.disks.last().unwrap().world_from_body;
            let g = gap(disk, &r.solution.world_from_tip);
            assert!(g <= 1e-12, "{kind:?} {method:?}: {g:e} m");
            assert_eq!(shape.samples[4].world_from_body, r.solution.world_from_tip);
            let mut with = TdcrSolver::new(&model, options(at.to_vec())).unwrap();
            let mut without = TdcrSolver::new(&model, options(Vec::new())).unwrap();
            let a = with.compute(method, &tau, &w).unwrap();
            let b = without.compute(method, &tau, &w).unwrap();
            let tip = a.solution.world_from_tip;
            assert_eq!(tip, b.solution.world_from_tip, "{kind:?} {method:?}");
            assert_eq!(a.sensitivities.samples[4].world_from_body, tip);
        }
    }
}

/// Dense-output samples converge to those of a tight solve (1e-12) as the tolerance
/// tightens: the adaptive steps shrink as tol^{1/5}, so the continuous extension's local error
/// O(h⁵) (order 4) — like the steps' own global error — falls in proportion to the tolerance:
/// observed slopes of the interior samples' error against the tolerance near 1, for the
/// rod's shooting solver and the TDCR's shape.
#[test]
fn dense_output_samples_converge_with_the_tolerance() {
    let slope = |e: &[f64], tols: &[f64]| {
        let k = e.len() - 1;
        (e[0] / e[k]).log10() / (tols[0] / tols[k]).log10()
    };
    let tols = [1e-5, 1e-7, 1e-9];
    // Rod shooting, interior samples (not on the tip).
    let rod = paper_rod();
    let l = rod.length();
    let w = Wrench::new(Vector3::new(0.0, 3.63, 0.362), Vector3::zeros());
    let at: Vec<f64> = (1..20).map(|k| l * (0.05 * k as f64 - 0.013)).collect();
    let rod_samples = |tol: f64| {
        let options =
            ShootingOptions::with_integrator(IntegratorKind::DormandPrince45 { tolerance: tol });
        let mut solver = ShootingSolver::new(&rod, options).unwrap();
        solver.solve(&w).unwrap();
        solver.samples(&at).unwrap()
    };
    let reference = rod_samples(1e-12);
    let errors: Vec<f64> = tols
        .iter()
        .map(|&tol| {
            rod_samples(tol)
                .iter()
                .zip(&reference)
                .map(|(a, b)| gap(&a.world_from_body, &b.world_from_body))
                .fold(0.0, f64::max)
        })
        .collect();
    let s = slope(&errors, &tols);
    assert!(
        (0.7..=1.3).contains(&s),
        "rod: errors {errors:?}, slope {s}"
    );
    assert!(errors[0] < 100.0 * tols[0] * l, "rod: {errors:?}");
    // The TDCR's shape between disks.
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let tau = [0.0, 0.0, 0.0, 3.0, 1.0, 0.0];
    let w = Wrench::new(Vector3::new(0.1, 0.0, -0.2), Vector3::zeros());
    let at: Vec<f64> = (1..20).map(|k| 0.02 * k as f64 + 0.0071).collect();
    let tdcr_samples = |tol: f64| {
        let options = TdcrOptions {
            integrator: Integrator::adaptive(tol, tol),
            ..TdcrOptions::reference()
        };
        let mut solver = TdcrSolver::new(&model, options).unwrap();
        solver.solve(&tau, &w).unwrap();
        solver.shape(&tau, &w, &at).unwrap().samples
    };
    let reference = tdcr_samples(1e-12);
    let errors: Vec<f64> = tols
        .iter()
        .map(|&tol| {
            tdcr_samples(tol)
                .iter()
                .zip(&reference)
                .map(|(a, b)| gap(&a.world_from_body, &b.world_from_body))
                .fold(0.0, f64::max)
        })
        .collect();
    let s = slope(&errors, &tols);
    assert!(
        (0.7..=1.3).contains(&s),
        "TDCR: errors {errors:?}, slope {s}"
    );
}
