//! The TDCR solver: J and C by the three methods and against re-solves, cold solves on the
//! benchmark robot, warm starts, shapes, tendon lengths, the stability flag.

use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::tdcr::{
    RodKind, Segment, StepRejection, TdcrError, TdcrModel, TdcrOptions, TdcrSolver, Tendon,
    TendonEnd, TendonRobot,
};
use cosserat::{CrossSection, Material};
use nalgebra::{DMatrix, Vector3};

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// J and C by derivative propagation, IVP and BVP finite differences agree, for both rod
/// theories, with an interior tendon end (the benchmark robot) and a tip load.
#[test]
fn jacobians_by_the_three_methods_agree() {
    let tau = [4.0, 0.5, 0.0, 1.0, 0.0, 2.5];
    let w = Wrench::new(
        Vector3::new(0.1, -0.2, 0.05),
        Vector3::new(0.0, 0.003, -0.002),
    );
    for kind in [RodKind::Cosserat, RodKind::Kirchhoff] {
        let model = TdcrModel::new(TendonRobot::benchmark(), kind);
        let options = TdcrOptions {
            integrator: Integrator::Rk45 { step: 2e-3 },
            arc_lengths: vec![0.13, 0.3],
            ..TdcrOptions::reference()
        };
        let mut solver = TdcrSolver::new(&model, options).unwrap();
        let dp = solver
            .compute(JacobianMethod::DerivativePropagation, &tau, &w)
            .unwrap();
        let ivp = solver
            .compute(JacobianMethod::IvpFiniteDifferences, &tau, &w)
            .unwrap();
        let bvp = solver
            .compute(JacobianMethod::BvpFiniteDifferences, &tau, &w)
            .unwrap();
        let (d, i, b) = (&dp.sensitivities, &ivp.sensitivities, &bvp.sensitivities);
        assert_eq!(d.tip.jacobian.shape(), (6, 6));
        for (a, name) in [(i, "IVP-FD"), (b, "BVP-FD")] {
            let e = rel(&a.tip.stacked(), &d.tip.stacked());
            assert!(e < 1e-5, "{kind:?} {name}: tip [J C] relative error {e:e}");
            for k in 0..2 {
                let e = rel(&a.samples[k].stacked(), &d.samples[k].stacked());
                assert!(e < 1e-5, "{kind:?} {name}: sample {k} relative error {e:e}");
            }
        }
        // Tendon 3 (slack, segment 1) still has a column: pulling it bends the robot.
        assert!(d.tip.jacobian.column(2).norm() > 1e-3);
        assert_eq!(dp.solution.stable(), Some(true));
    }
}

/// The tip moves as J says: central differences of re-solved tip positions against `∂p/∂τ`,
/// and of the tip position under a perturbed tip force against `∂p/∂f`.
#[test]
fn jacobians_match_resolves() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let options = TdcrOptions {
        integrator: Integrator::Rk45 { step: 2e-3 },
        ..TdcrOptions::reference()
    };
    let mut solver = TdcrSolver::new(&model, options).unwrap();
    let tau = [2.0, 0.0, 1.0, 0.0, 3.0, 0.5];
    let w = Wrench::new(Vector3::new(0.0, 0.3, 0.0), Vector3::zeros());
    let r = solver
        .compute(JacobianMethod::DerivativePropagation, &tau, &w)
        .unwrap();
    let pj = r.sensitivities.tip.position_jacobian.clone();
    let pc = r.sensitivities.tip.position_compliance;
    let tip = |solver: &mut TdcrSolver, t: &[f64], w: &Wrench| {
        solver
            .solve(t, w)
            .unwrap()
            .world_from_tip
            .translation
            .vector
    };
    let h = 1e-4;
    for i in 0..6 {
        // Central differences, or the second-order one-sided formula at τ = 0 (a tendon
        // cannot push).
        let d = if tau[i] >= h {
            let (mut tp, mut tm) = (tau, tau);
            tp[i] += h;
            tm[i] -= h;
            (tip(&mut solver, &tp, &w) - tip(&mut solver, &tm, &w)) / (2.0 * h)
        } else {
            let (mut t1, mut t2) = (tau, tau);
            t1[i] += h;
            t2[i] += 2.0 * h;
            let p0 = tip(&mut solver, &tau, &w);
            (tip(&mut solver, &t1, &w) * 4.0 - p0 * 3.0 - tip(&mut solver, &t2, &w)) / (2.0 * h)
        };
        let e = (d - pj.column(i)).norm() / pj.column(i).norm();
        assert!(e < 1e-5, "tendon {}: {e:e}", i + 1);
    }
    for c in 0..3 {
        let mut wp = w;
        let mut wm = w;
        wp.force[c] += 1e-4;
        wm.force[c] -= 1e-4;
        let d = (tip(&mut solver, &tau, &wp) - tip(&mut solver, &tau, &wm)) / 2e-4;
        let e = (d - pc.column(c)).norm() / pc.column(c).norm();
        assert!(e < 1e-5, "force {c}: {e:e}");
    }
}

/// Cold solves on the benchmark robot from the straight robot: random tensions up to 30 N
/// (a third of them with one segment's three tendons all pulled), random tip forces up to
/// 1 N; every one converges (seeded sample).
#[test]
fn cold_solves_on_the_benchmark_robot_converge() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let mut rng = Lcg(2021);
    let mut max_steps = 0;
    for case in 0..24 {
        let mut tau = [0.0; 6];
        match case % 3 {
            0 => tau.iter_mut().for_each(|t| *t = 30.0 * rng.next()),
            1 => {
                let seg = if rng.next() < 0.5 { 0 } else { 3 };
                for t in &mut tau[seg..seg + 3] {
                    *t = 30.0 * rng.next();
                }
            }
            _ => {
                // At most two tendons per segment, as a controller would.
                for seg in [0, 3] {
                    let off = (3.0 * rng.next()) as usize % 3;
                    tau[seg + off] = 30.0 * rng.next();
                    tau[seg + (off + 1) % 3] = 30.0 * rng.next();
                }
            }
        }
        let dir = Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let f = dir.normalize() * rng.next();
        let w = Wrench::new(f, Vector3::zeros());
        let sol = solver
            .solve_from_straight(&tau, &w)
            .unwrap_or_else(|e| panic!("case {case} τ = {tau:?}, f = {f:?}: {e}"));
        let tol = TdcrOptions::default().newton.residual_tolerance;
        assert!(sol.cold && sol.report.residual_norm <= tol);
        max_steps = max_steps.max(sol.continuation_steps);
    }
    assert!(max_steps >= 1);
}

/// A failed cold solve says where and why: a ridiculous tension (10⁵ N) with a tiny
/// continuation budget stops the joint tension-and-load path short of its end, with the phase,
/// what failed, the last step's rejection and the last point's unknowns.
#[test]
fn non_convergence_reports_where_the_path_stopped() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let options = TdcrOptions {
        min_continuation_step: 0.25,
        ..TdcrOptions::default()
    };
    let mut solver = TdcrSolver::new(&model, options).unwrap();
    match solver.solve(&[1e5, 0.0, 0.0, 0.0, 0.0, 0.0], &Wrench::zero()) {
        Err(TdcrError::PathFailed(stop)) => {
            assert!(stop.t < 1.0, "{stop}");
            assert_eq!(stop.phase, "tensions and load", "{stop}");
            assert_ne!(stop.rejection, StepRejection::None, "{stop}");
            assert_eq!(stop.last_iterate.len(), 6);
            assert!(stop.to_string().contains("quasi-static path stopped"));
        }
        other => panic!("expected PathFailed, got {other:?}"),
    }
}

/// Warm solves along a path take few iterations and agree with cold solves.
#[test]
fn warm_solves_agree_with_cold_solves() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let mut warm = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let mut cold = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    for k in 0..20 {
        let t = k as f64 * 0.05;
        let tau = [5.0 * t, 0.0, 2.0 * t, 0.0, 4.0 * t * t, 1.0];
        let a = warm.solve(&tau, &Wrench::zero()).unwrap();
        let b = cold.solve_from_straight(&tau, &Wrench::zero()).unwrap();
        assert!(k == 0 || !a.cold);
        let e = (a.world_from_tip.translation.vector - b.world_from_tip.translation.vector).norm();
        assert!(e < 1e-10, "step {k}: {e:e}");
        if k > 0 {
            assert!(a.iterations <= 3, "step {k}: {} iterations", a.iterations);
        }
    }
}

/// One straight tendon: the tendon length is `L (1 − κ d)` (Kirchhoff; the tendon runs at
/// radius `1/κ − d`), the disks sit on the arc, the tendon points at offset d from them.
#[test]
fn shape_disks_and_tendon_length() {
    let (d, l, tau) = (0.01, 0.2, 2.0);
    let section = CrossSection::solid(0.7e-3).unwrap();
    let material = Material::from_poisson(54e9, 0.3).unwrap();
    let robot = TendonRobot::builder(section, material)
        .segment(Segment::new(l).with_disks(4))
        .tendon(Tendon::straight(d, 0.0, TendonEnd::SegmentEnd(0)))
        .tendon(Tendon::straight(d, 3.0, TendonEnd::ArcLength(0.1)))
        .build()
        .unwrap();
    let kappa = tau * d / (material.youngs_modulus() * section.second_moment_of_area());
    let model = TdcrModel::new(robot, RodKind::Kirchhoff);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::reference()).unwrap();
    solver.solve(&[tau, 0.0], &Wrench::zero()).unwrap();
    let shape = solver
        .shape(&[tau, 0.0], &Wrench::zero(), &[0.0, 0.07])
        .unwrap();
    assert_eq!(shape.disks.len(), 4);
    assert!((shape.tendon_lengths[0] - l * (1.0 - kappa * d)).abs() < 1e-10);
    // The unloaded second tendon runs along the arc on the other side (angle 3 rad ≈ 172°).
    let c = 3.0f64.cos();
    assert!((shape.tendon_lengths[1] - 0.1 * (1.0 - kappa * d * c)).abs() < 1e-10);
    for disk in &shape.disks {
        let p = disk.world_from_body.translation.vector;
        let theta = kappa * disk.s;
        let expected = Vector3::new((1.0 - theta.cos()) / kappa, 0.0, theta.sin() / kappa);
        assert!((p - expected).norm() < 1e-10, "disk at {}", disk.s);
        let tp = disk.tendon_points[0].unwrap();
        assert!(((tp - p).norm() - d).abs() < 1e-12);
        assert_eq!(disk.tendon_points[1].is_some(), disk.s <= 0.1);
    }
    assert_eq!(shape.samples[1].s, 0.07);
    assert!((shape.samples[1].curvature.y - kappa).abs() < 1e-9);
}

/// A warm solve and a warm compute by derivative propagation allocate nothing is checked in
/// `no_allocation`-style by counting: here the cheaper property that repeated `_into` calls keep
/// the shapes (and the stability margin is positive for a pulled robot).
#[test]
fn into_calls_reuse_results_and_report_stability() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let mut out = cosserat::tdcr::solver::TdcrJacobians::empty();
    for k in 0..5 {
        let tau = [1.0 + k as f64, 0.0, 0.0, 0.0, 2.0, 0.0];
        solver
            .compute_into(
                JacobianMethod::DerivativePropagation,
                &tau,
                &Wrench::zero(),
                &mut out,
            )
            .unwrap();
        let s = out.solution.stability.unwrap();
        assert!(s.stable && s.margin > 0.0);
        assert_eq!(out.sensitivities.tip.position_jacobian.shape(), (3, 6));
    }
}

/// One straight tendon at the tip, pulled in by q: the closed form `ℓ = L (1 − τ/EA − κ d)`
/// (Cosserat; `τ/EA` absent for Kirchhoff) with `κ = τ d / EI` gives `q = L τ (1/EA + d²/EI)`.
#[test]
fn displacement_control_matches_the_closed_form() {
    let (d, l, q) = (0.01, 0.2, 2e-3);
    let section = CrossSection::solid(0.7e-3).unwrap();
    let material = Material::from_poisson(54e9, 0.3).unwrap();
    let ei = material.youngs_modulus() * section.second_moment_of_area();
    let ea = material.youngs_modulus() * section.area();
    let robot = TendonRobot::builder(section, material)
        .segment(Segment::new(l))
        .tendon(Tendon::straight(d, 0.5, TendonEnd::SegmentEnd(0)))
        .build()
        .unwrap();
    for (kind, axial) in [(RodKind::Kirchhoff, 0.0), (RodKind::Cosserat, 1.0 / ea)] {
        let model = TdcrModel::new(robot.clone(), kind);
        let mut solver = TdcrSolver::new(&model, TdcrOptions::reference()).unwrap();
        let r = solver.solve_displacements(&[q], &Wrench::zero()).unwrap();
        let tau = q / (l * (axial + d * d / ei));
        assert!(
            (r.tensions[0] - tau).abs() < 1e-7 * tau,
            "{kind:?}: {} vs {tau}",
            r.tensions[0]
        );
        assert!(!r.slack[0] && r.length_residual < 1e-9);
        assert!((r.reference_lengths[0] - l).abs() < 1e-15);
        // Released instead: slack, the bare rod.
        let r = solver.solve_displacements(&[-q], &Wrench::zero()).unwrap();
        assert!(r.slack[0] && r.tensions[0] == 0.0);
        assert!(r.tendon_lengths[0] <= l + q);
    }
}

/// The benchmark robot under displacements: a tendon that would have to push goes slack, the
/// taut ones meet their lengths, slack ones are no longer than their tendons.
#[test]
fn displacement_control_with_slack_on_the_benchmark_robot() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).unwrap();
    let q = [1.5e-3, -1e-3, -1e-3, 0.0, 0.8e-3, -2e-3];
    let w = Wrench::new(Vector3::new(0.0, 0.0, -0.1), Vector3::zeros());
    let r = solver.solve_displacements(&q, &w).unwrap();
    for i in 0..6 {
        let target = r.reference_lengths[i] - q[i];
        if r.slack[i] {
            assert_eq!(r.tensions[i], 0.0);
            assert!(r.tendon_lengths[i] <= target + 1e-9, "tendon {}", i + 1);
        } else {
            assert!(r.tensions[i] > 0.0);
            assert!(
                (r.tendon_lengths[i] - target).abs() <= 1e-9,
                "tendon {}",
                i + 1
            );
        }
    }
    // Pulled: taut. Tendon 4 runs beside tendon 1 through segment 1 (its path shortens as
    // tendon 1's does) and is not pulled: slack; 2 and 6 are released: slack. (Tendon 3, released
    // by 1 mm, is stretched by both bends and takes tension: the complementarity above holds.)
    assert!(!r.slack[0] && !r.slack[4]);
    assert!(r.slack[1] && r.slack[3] && r.slack[5]);
    // The tensions reproduce the displacements: a tension solve gives the same lengths.
    let check = solver.solve(&r.tensions, &w).unwrap();
    assert!(
        (check.world_from_tip.translation.vector - r.solution.world_from_tip.translation.vector)
            .norm()
            < 1e-12
    );
}

/// Along a smooth trajectory under a turning 0.2 N tip force (every tendon moving; a phase the
/// defaults were not tuned on), the warm path's prediction meets the Newton tolerance after its
/// one plain pass for most solves, forward and with J + C (the compute's one derivative-
/// propagation pass). Before the statics guess took the last tip refined (and the fit carried
/// its own error forward), every loaded prediction missed by ~3× the tolerance: one more
/// quasi-Newton iteration each. Every solve still meets the tolerance.
#[test]
fn warm_predictions_under_a_turning_force_meet_the_tolerance_in_one_pass() {
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    let options = TdcrOptions::default();
    let tol = options.newton.residual_tolerance;
    let dp = JacobianMethod::DerivativePropagation;
    let (mut forward, mut full) = (
        TdcrSolver::new(&model, options.clone()).unwrap(),
        TdcrSolver::new(&model, options).unwrap(),
    );
    let mut tau = [0.0; 6];
    let n = 400;
    let (mut forward_direct, mut full_direct) = (0, 0);
    for k in 0..n {
        let w = cosserat::fixtures::tdcr_trajectory(0.005, 1.7, 0.2, k, &mut tau);
        let s = forward.solve(&tau, &w).unwrap();
        assert!(
            s.report.residual_norm <= tol,
            "forward {k}: {:e}",
            s.report.residual_norm
        );
        let r = full.compute(dp, &tau, &w).unwrap();
        let rn = r.solution.report.residual_norm;
        assert!(rn <= tol, "J + C {k}: {rn:e}");
        if k >= 10 {
            forward_direct += usize::from(s.iterations == 0 && !s.warm_fallback);
            full_direct += usize::from(r.solution.iterations == 0 && !r.solution.warm_fallback);
        }
    }
    let m = n - 10;
    assert!(
        forward_direct * 10 >= m * 7,
        "forward: {forward_direct} of {m} in one pass"
    );
    assert!(
        full_direct * 10 >= m * 9,
        "J + C: {full_direct} of {m} in one pass"
    );
}
