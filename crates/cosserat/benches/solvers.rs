//! Criterion benchmarks of the hot paths, on the shared fixtures (`cosserat::fixtures`):
//! warm collocation and shooting solves (alternating between two nearby loads, so every
//! iteration is a real warm-started solve), one residual + gradient evaluation, one Magnus step.
//!
//! `cargo bench -p cosserat`; `cosserat bench rod` prints rates with accuracy beside them.

use cosserat::fixtures::{combined_wrench, paper_rod};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{RodSolver, Wrench};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;

fn loads() -> [Wrench; 2] {
    let w = combined_wrench();
    [w, w.scaled(1.02)]
}

fn warm(c: &mut Criterion, name: &str, solver: &mut dyn RodSolver) {
    let loads = loads();
    solver.solve(&loads[0]).expect("fixture solves");
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k ^= 1;
            black_box(solver.solve(&loads[k]).expect("warm solve"));
        })
    });
}

fn collocation(nodes: usize, magnus_order: MagnusOrder) -> CollocationSolver {
    let options = CollocationOptions {
        nodes,
        magnus_order,
        ..CollocationOptions::default()
    };
    CollocationSolver::new(&paper_rod(), options).expect("valid options")
}

fn warm_solves(c: &mut Criterion) {
    for nodes in [6, 10] {
        for (order, label) in [(MagnusOrder::Four, 4), (MagnusOrder::Six, 6)] {
            let mut s = collocation(nodes, order);
            warm(
                c,
                &format!("warm collocation n={nodes} order={label}"),
                &mut s,
            );
        }
    }
    for (label, integrator) in [
        (
            "dp45 tol=1e-8",
            IntegratorKind::DormandPrince45 { tolerance: 1e-8 },
        ),
        ("rk4 steps=50", IntegratorKind::Rk4 { steps: 50 }),
        (
            "ab4 steps=50",
            IntegratorKind::AdamsBashforth4 { steps: 50 },
        ),
    ] {
        let mut s = ShootingSolver::new(&paper_rod(), ShootingOptions::with_integrator(integrator))
            .expect("valid options");
        warm(c, &format!("warm shooting {label}"), &mut s);
    }
}

fn residual_and_gradient(c: &mut Criterion) {
    let w = combined_wrench();
    for nodes in [6, 10] {
        let mut s = collocation(nodes, MagnusOrder::Six);
        s.solve(&w).expect("fixture solves");
        let x = s.unknowns().to_vec();
        let mut r = vec![0.0; x.len()];
        let mut jac = vec![0.0; x.len() * x.len()];
        c.bench_function(
            &format!("collocation residual+gradient n={nodes} order=6"),
            |b| b.iter(|| s.residual(&w, black_box(&x), &mut r, Some(&mut jac))),
        );
    }
    let mut s = ShootingSolver::new(
        &paper_rod(),
        ShootingOptions::with_integrator(IntegratorKind::Rk4 { steps: 50 }),
    )
    .expect("valid options");
    s.solve(&w).expect("fixture solves");
    let u0 = Vector3::new(s.unknowns()[0], s.unknowns()[1], s.unknowns()[2]);
    c.bench_function("shooting residual+sensitivities rk4 steps=50", |b| {
        b.iter(|| {
            black_box(
                s.residual_and_jacobian(&w, black_box(&u0))
                    .expect("integrates"),
            )
        })
    });
}

fn magnus_step(c: &mut Criterion) {
    let u = |s: f64| Vector3::new(3.0 + 10.0 * s, -2.0 * s, 0.5);
    for (order, label) in [(MagnusOrder::Four, 4), (MagnusOrder::Six, 6)] {
        let scheme = order.scheme();
        c.bench_function(&format!("one Magnus step order={label}"), |b| {
            b.iter(|| black_box(scheme.rod_step(black_box(0.02), 0.03, u)))
        });
    }
}

criterion_group!(benches, warm_solves, residual_and_gradient, magnus_step);
criterion_main!(benches);
