//! The shooting solver's contract as a [`RodSolver`]: warm starts, typed failures with the last
//! iterate, option validation, state handling and sampling.

use approx::assert_relative_eq;
use cosserat::solver::NewtonOptions;
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{
    CrossSection, Material, ModelError, Rod, RodSolver, SolveError, Termination, Wrench,
};
use nalgebra::Vector3;

const L: f64 = 0.2;

fn rod() -> Rod {
    Rod::builder(
        L,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .build()
    .unwrap()
}

fn all_integrators() -> [IntegratorKind; 3] {
    [
        IntegratorKind::DormandPrince45 { tolerance: 1e-12 },
        IntegratorKind::Rk4 { steps: 100 },
        IntegratorKind::AdamsBashforth4 { steps: 100 },
    ]
}

#[test]
fn warm_start_converges_in_at_most_three_iterations() {
    for integrator in all_integrators() {
        let mut s =
            ShootingSolver::new(&rod(), ShootingOptions::with_integrator(integrator)).unwrap();
        let w = Wrench::new(Vector3::new(0.6, -0.8, 0.2), Vector3::new(0.1, 0.3, -0.2));
        s.solve_from_straight(&w).unwrap();
        // A 2 % load change, as between two control-loop ticks.
        let w2 = Wrench::new(w.force * 1.02, w.moment * 0.98);
        let stats = s.solve(&w2).unwrap();
        assert!(stats.iterations <= 3, "{integrator:?}: {stats:?}");
        assert_eq!(stats.continuation_steps, 0);
        assert!(stats.residual_norm <= 1e-10);
        assert_eq!(s.tip_wrench(), w2);
        // Solving again for the same load takes no iteration.
        assert_eq!(s.solve(&w2).unwrap().iterations, 0);
    }
}

#[test]
fn non_convergence_is_a_typed_error_with_the_last_iterate() {
    // (A cheap fixed-step integrator: the continuation below runs many short attempts.)
    let options = ShootingOptions {
        integrator: IntegratorKind::Rk4 { steps: 40 },
        newton: NewtonOptions {
            max_iterations: 1,
            ..NewtonOptions::default()
        },
    };
    let mut s = ShootingSolver::new(&rod(), options).unwrap();
    let hard = Wrench::new(Vector3::new(0.0, 10.0, 1.0), Vector3::new(0.5, -0.5, 0.5));
    match s.solve_from_current(&hard) {
        Err(SolveError::DidNotConverge {
            reason,
            iterations,
            residual_norm,
            last_iterate,
            continuation_tried,
        }) => {
            assert_eq!(reason, Termination::MaxIterations);
            assert_eq!(iterations, 1);
            assert!(residual_norm > 1e-10 && residual_norm.is_finite());
            assert!(!continuation_tried);
            assert_eq!(last_iterate.len(), 3);
            // The current state is the last iterate.
            assert_eq!(s.unknowns(), last_iterate.as_slice());
            assert_ne!(last_iterate, vec![0.0; 3]);
        }
        other => panic!("expected DidNotConverge, got {other:?}"),
    }
    // With the continuation fallback of `solve` it still fails (one iteration per load step is not
    // enough from the straight rod), now saying so.
    match s.solve(&hard) {
        Err(SolveError::DidNotConverge {
            continuation_tried, ..
        }) => assert!(continuation_tried),
        other => panic!("expected DidNotConverge, got {other:?}"),
    }
    // With the default Newton options the same load is solved (by continuation).
    let options = ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 40 });
    let mut s = ShootingSolver::new(&rod(), options).unwrap();
    assert!(s.solve_from_straight(&hard).is_ok());
}

#[test]
fn invalid_options_are_rejected() {
    let bad = [
        IntegratorKind::Rk4 { steps: 0 },
        IntegratorKind::AdamsBashforth4 { steps: 0 },
        IntegratorKind::DormandPrince45 { tolerance: 0.0 },
        IntegratorKind::DormandPrince45 { tolerance: -1e-8 },
        IntegratorKind::DormandPrince45 {
            tolerance: f64::NAN,
        },
        IntegratorKind::DormandPrince45 { tolerance: 1e-17 },
        IntegratorKind::DormandPrince45 { tolerance: 1.0 },
    ];
    for integrator in bad {
        let r = ShootingSolver::new(&rod(), ShootingOptions::with_integrator(integrator));
        assert!(
            matches!(r, Err(ModelError::InvalidOption { .. })),
            "{integrator:?}"
        );
    }
    for tol in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        let options = ShootingOptions {
            newton: NewtonOptions {
                residual_tolerance: tol,
                ..NewtonOptions::default()
            },
            ..ShootingOptions::default()
        };
        assert!(matches!(
            ShootingSolver::new(&rod(), options),
            Err(ModelError::InvalidOption { .. })
        ));
    }
    assert!(
        ShootingSolver::new(
            &rod(),
            ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 1 })
        )
        .is_ok()
    );
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    let mut s = ShootingSolver::new(&rod(), ShootingOptions::default()).unwrap();
    assert!(matches!(
        s.solve(&Wrench::new(
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::zeros()
        )),
        Err(SolveError::Model(ModelError::InvalidParameter { .. }))
    ));
    assert!(s.set_unknowns(&[1.0, 2.0]).is_err());
    assert!(s.set_unknowns(&[1.0, f64::NAN, 0.0]).is_err());
    assert!(matches!(
        s.sample(L * 1.01),
        Err(ModelError::ArcLengthOutOfRange { .. })
    ));
    assert!(s.sample(-1e-3).is_err());
    assert!(s.samples(&[0.0, f64::NAN]).is_err());
}

#[test]
fn reset_set_unknowns_and_sampling_are_consistent() {
    let u_star = Vector3::new(2.0, -3.0, 0.5);
    let rod = Rod::builder(
        L,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(u_star)
    .build()
    .unwrap();
    for integrator in all_integrators() {
        let mut s =
            ShootingSolver::new(&rod, ShootingOptions::with_integrator(integrator)).unwrap();
        assert_eq!(s.name(), "shooting");
        assert_eq!(s.unknowns(), u_star.as_slice());
        let w = Wrench::new(Vector3::new(0.2, 0.1, -0.4), Vector3::new(0.0, 0.05, 0.02));
        s.solve(&w).unwrap();
        let saved = s.unknowns().to_vec();
        let tip = s.world_from_tip();
        // The tip frame is the sample at L, the base frame the sample at 0.
        let at_tip = s.sample(L).unwrap();
        assert_relative_eq!(
            at_tip.world_from_body.translation.vector,
            tip.translation.vector,
            epsilon = 1e-15
        );
        assert_eq!(
            s.sample(0.0).unwrap().world_from_body,
            *rod.world_from_base()
        );
        // Batch sampling in any order equals single samples.
        let xs = [0.15, 0.0, 0.031, L, 0.1];
        let batch = s.samples(&xs).unwrap();
        for (x, b) in xs.iter().zip(&batch) {
            let single = s.sample(*x).unwrap();
            assert_eq!(b.s, *x);
            assert_relative_eq!(
                b.world_from_body.translation.vector,
                single.world_from_body.translation.vector,
                epsilon = 1e-12
            );
        }
        // Reset goes back to the unloaded state; restoring the unknowns restores the shape.
        s.reset();
        assert_eq!(s.unknowns(), u_star.as_slice());
        assert_eq!(s.tip_wrench(), Wrench::zero());
        s.solve(&w).unwrap();
        s.reset();
        s.set_unknowns(&saved).unwrap();
        assert_eq!(s.unknowns(), saved.as_slice());
        // set_unknowns keeps the current wrench (zero after reset), so re-solving for `w` from the
        // restored solution takes no iteration.
        assert_eq!(s.solve(&w).unwrap().iterations, 0);
        assert_relative_eq!(
            s.world_from_tip().translation.vector,
            tip.translation.vector,
            epsilon = 1e-15
        );
    }
}

/// A start that cannot be integrated is `SolveError::IntegrationFailed` with where and why: at
/// u(0) = 1e200 1/m the moment's rate overflows in the first step, so the fixed-step pass stops
/// at the first grid point s = L/100 with a non-finite state; the adaptive pass stops at its
/// start (its first trial step's error estimate is not finite, or its step underflows).
#[test]
fn a_start_that_cannot_be_integrated_says_where_and_why() {
    use cosserat::integrate::IntegrationFailureReason;
    for kind in all_integrators() {
        let mut s = ShootingSolver::new(&rod(), ShootingOptions::with_integrator(kind)).unwrap();
        let u0 = Vector3::new(1e200, 0.0, 0.0);
        match s.residual_and_jacobian(&Wrench::zero(), &u0) {
            Err(SolveError::IntegrationFailed {
                s: at,
                reason,
                unknowns,
            }) => {
                assert_eq!(unknowns, vec![1e200, 0.0, 0.0]);
                match kind {
                    IntegratorKind::DormandPrince45 { .. } => {
                        assert!(at == 0.0, "{kind:?}: s = {at}");
                        assert!(
                            matches!(
                                reason,
                                IntegrationFailureReason::NonFinite
                                    | IntegrationFailureReason::StepUnderflow { .. }
                            ),
                            "{reason:?}"
                        );
                    }
                    _ => {
                        assert_eq!(reason, IntegrationFailureReason::NonFinite, "{kind:?}");
                        assert_relative_eq!(at, L / 100.0, max_relative = 1e-12);
                    }
                }
                let e = SolveError::IntegrationFailed {
                    s: at,
                    reason,
                    unknowns: vec![1e200, 0.0, 0.0],
                };
                assert!(
                    e.to_string().contains("could not be integrated: at s = "),
                    "{e}"
                );
            }
            other => panic!("{kind:?}: expected an integration failure, got {other:?}"),
        }
    }
}
