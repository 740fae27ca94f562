//! The rod's stability verdict (`RodStability`: the rod's own coarse pass, or its fine pass near
//! a threshold) equals the general model form's conjugate-point pass that it replaced
//! (`JacobianSolver::stability_at_solution`, fixed-step Dormand–Prince at L / 64) on the
//! collocation paper's 2,187 solves, for collocation n = 6, n = 10 and shooting: the same
//! `stable` flag and conjugate-point count everywhere, margins within 1e-2 (the coarse pass's
//! error, above 0.55) and 1e-6 where the fine pass decided. A debug build checks every 7th
//! wrench. `examples/stability_equality.rs` prints the counts and the times.

use cosserat::RodSolver;
use cosserat::fixtures::paper_rod;
use cosserat::jacobian::{Integrator, JacobianOptions, JacobianSolver, RodModel, RodStability};
use cosserat::metrics::{PAPER_RAMP_STEPS, paper_load_set};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};

#[test]
fn rod_verdicts_equal_the_general_pass_on_the_paper_set() {
    let rod = paper_rod();
    let model = RodModel::new(rod.clone());
    let every = if cfg!(debug_assertions) { 7 } else { 1 };
    let set: Vec<_> = paper_load_set().into_iter().step_by(every).collect();
    let solvers: Vec<(&str, Box<dyn RodSolver>)> = vec![
        (
            "collocation n = 6",
            Box::new(
                CollocationSolver::new(
                    &rod,
                    CollocationOptions {
                        nodes: 6,
                        ..CollocationOptions::default()
                    },
                )
                .unwrap(),
            ),
        ),
        (
            "collocation n = 10",
            Box::new(CollocationSolver::new(&rod, CollocationOptions::default()).unwrap()),
        ),
        (
            "shooting",
            Box::new(ShootingSolver::new(&rod, ShootingOptions::default()).unwrap()),
        ),
    ];
    for (name, mut solver) in solvers {
        let options = JacobianOptions {
            integrator: Integrator::Rk45 {
                step: rod.length() / 64.0,
            },
            ..JacobianOptions::default()
        };
        let mut general = JacobianSolver::new(&model, options).unwrap();
        let mut test = RodStability::new(&model).unwrap();
        let (mut solves, mut unstable, mut mismatches) = (0, 0, 0);
        for w in &set {
            solver.reset();
            for k in 1..=PAPER_RAMP_STEPS {
                let load = w.scaled(k as f64 / PAPER_RAMP_STEPS as f64);
                solver.solve(&load).unwrap();
                let u0 = solver.sample(0.0).unwrap().curvature;
                general.set_unknowns(u0.as_slice()).unwrap();
                let before = test.fine_passes();
                let a = general.stability_at_solution(&[0.0; 6], &load).unwrap();
                let b = test.test(solver.as_ref(), &load).unwrap();
                let fine = test.fine_passes() > before;
                solves += 1;
                unstable += usize::from(!a.stable);
                if a.stable != b.stable || a.conjugate_points != b.conjugate_points {
                    mismatches += 1;
                    eprintln!("{name} at {load:?}:\n  general {a:?}\n  rod     {b:?}");
                }
                let tolerance = if fine { 1e-6 } else { 1e-2 };
                assert!(
                    (a.margin - b.margin).abs() <= tolerance && a.conservative == b.conservative,
                    "{name} at {load:?} (fine pass: {fine}):\n  general {a:?}\n  rod     {b:?}"
                );
                assert!(fine || b.margin >= 0.55, "{b:?}");
            }
        }
        assert_eq!(
            mismatches, 0,
            "{name}: {mismatches} of {solves} verdicts differ"
        );
        if every == 1 {
            assert_eq!((solves, unstable), (2187, 0), "{name}");
        }
    }
}
