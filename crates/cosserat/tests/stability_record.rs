//! The shooting solver's record of its Newton's last variational pass
//! (`RodSolver::stability_record`), from which `RodStability::test` decides without a pass of
//! its own: the verdict equals the rod's own passes' (`RodStability::test_unknowns` from the
//! same base curvature) for every integrator, and the record stands only for the state and the
//! load it was taken under.

use cosserat::fixtures::{combined_wrench, paper_rod};
use cosserat::jacobian::{RodModel, RodStability, Stability};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{RodSolver, Wrench};
use nalgebra::Vector3;

fn own_pass(test: &mut RodStability<'_>, solver: &ShootingSolver, w: &Wrench) -> Stability {
    let u = solver.unknowns();
    test.test_unknowns(&Vector3::new(u[0], u[1], u[2]), w)
        .unwrap()
}

#[test]
fn the_record_gives_the_verdict_of_the_rods_own_passes() {
    let rod = paper_rod();
    let model = RodModel::new(rod.clone());
    let mut test = RodStability::new(&model).unwrap();
    let mut reference = RodStability::new(&model).unwrap();
    // Light (clear), near a fold of the sideways-pushed rod (the fine pass decides), axial
    // compression (an adaptive pass's long steps on the straight rod: not resolved).
    let ei = rod.stiffness().x;
    let p_c = std::f64::consts::PI.powi(2) * ei / (4.0 * rod.length().powi(2));
    let loads = [
        combined_wrench(),
        Wrench::new(Vector3::new(1.0, -1.0, -1.0), Vector3::new(0.0, -0.5, -0.5)),
        Wrench::new(Vector3::new(0.0, 0.0, -0.3 * p_c), Vector3::zeros()),
        Wrench::new(Vector3::new(0.0, 0.0, -0.97 * p_c), Vector3::zeros()),
    ];
    for integrator in [
        IntegratorKind::DormandPrince45 { tolerance: 1e-8 },
        IntegratorKind::Rk4 { steps: 200 },
        IntegratorKind::AdamsBashforth4 { steps: 200 },
    ] {
        let mut solver =
            ShootingSolver::new(&rod, ShootingOptions::with_integrator(integrator)).unwrap();
        for w in &loads {
            solver.solve_from_straight(w).unwrap();
            assert!(solver.stability_record().is_some(), "{integrator:?}");
            let a = test.test(&solver, w).unwrap();
            let b = own_pass(&mut reference, &solver, w);
            assert_eq!(
                (a.stable, a.conjugate_points, a.conservative),
                (b.stable, b.conjugate_points, b.conservative),
                "{integrator:?} at {w:?}:\n  record {a:?}\n  own    {b:?}"
            );
            // Where the record decided, to the rod passes' error above 0.55; else the same pass.
            assert!(
                (a.margin - b.margin).abs() <= 1e-2,
                "{integrator:?} at {w:?}:\n  record {a:?}\n  own    {b:?}"
            );
            assert!(a.margin >= 0.55 || a.margin == b.margin, "{a:?} {b:?}");
        }
    }
}

#[test]
fn the_record_stands_only_for_its_state_and_load() {
    let rod = paper_rod();
    let mut solver = ShootingSolver::new(&rod, ShootingOptions::default()).unwrap();
    let w = combined_wrench();
    solver.solve(&w).unwrap();
    assert!(solver.stability_record().is_some());
    let u = solver.unknowns().to_vec();
    // Other unknowns: no record; the same ones back: the record is theirs again.
    solver.set_unknowns(&[u[0] + 1.0, u[1], u[2]]).unwrap();
    assert!(solver.stability_record().is_none());
    solver.set_unknowns(&u).unwrap();
    assert!(solver.stability_record().is_some());
    solver.reset();
    assert!(solver.stability_record().is_none());
    // A test under another load than the solve's runs the rod's own pass, as before the
    // record: the same verdict as `test_unknowns`.
    solver.solve(&w).unwrap();
    let model = RodModel::new(rod.clone());
    let mut test = RodStability::new(&model).unwrap();
    let other = w.scaled(0.5);
    let fine = test.fine_passes();
    let a = test.test(&solver, &other).unwrap();
    let b = own_pass(&mut RodStability::new(&model).unwrap(), &solver, &other);
    assert_eq!(a, b);
    assert_eq!(test.fine_passes(), fine + usize::from(b.margin < 0.55));
}
