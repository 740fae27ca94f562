//! The collocation paper's 2,187-solve benchmark (sec. VII, Tables III–IV): the 729 wrenches with
//! force components in {−1, 0, 1} N and moment components in {−0.5, 0, 0.5} N·m, each reached
//! from the straight rod in 3 equal ramp steps, warm-started from the previous step.
//!
//! Ignored by default (it is a measurement, not a check); run it in release:
//!
//! ```text
//! cargo test --release -p cosserat --test collocation_benchmark -- --ignored --nocapture
//! ```
//!
//! It prints, per (n, Magnus order): solves per second (best of 7 passes over the set, and the
//! mean over all passes), mean Newton iterations, how many
//! solves needed the continuation fallback, and the tip errors `e_p` (% of L) and `e_r` (degrees)
//! of eq. 34 against a fine RK4 shooting reference (2,000 steps), like Tables III–IV.

#[path = "collocation_support.rs"]
mod support;

use cosserat::solver::RodSolver;
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use nalgebra::{Matrix3, Vector3};
use std::time::Instant;
use support::{paper_load_set, paper_rod, rk4_shooting, rotation_error};

#[test]
#[ignore = "benchmark: run in release with --ignored --nocapture"]
fn paper_benchmark_2187_solves() {
    let rod = paper_rod();
    let loads = paper_load_set();
    let ramp: Vec<_> = loads
        .iter()
        .flat_map(|w| (1..=3).map(move |k| w.scaled(k as f64 / 3.0)))
        .collect();
    assert_eq!(ramp.len(), 2187);

    // Reference: fine RK4 shooting, started from an n = 16 collocation solution.
    let mut fine = CollocationSolver::new(
        &rod,
        CollocationOptions {
            nodes: 16,
            ..Default::default()
        },
    )
    .unwrap();
    let mut reference: Vec<Option<(Vector3<f64>, Matrix3<f64>)>> = Vec::with_capacity(ramp.len());
    for (i, w) in ramp.iter().enumerate() {
        if i % 3 == 0 {
            fine.reset();
        }
        let ok = fine.solve(w).is_ok();
        let guess = fine.sample(0.0).unwrap().curvature;
        reference.push(
            ok.then(|| rk4_shooting(&rod, w, guess, 2000))
                .flatten()
                .map(|(p, r, _)| (p, r)),
        );
    }
    let missing = reference.iter().filter(|r| r.is_none()).count();
    eprintln!(
        "reference: {} of 2187 RK4 shooting solutions ({missing} missing)",
        2187 - missing
    );

    eprintln!(
        "{:>3} {:>5} {:>9} {:>9} {:>9} {:>6} {:>10} {:>10} {:>10} {:>10}",
        "n",
        "order",
        "best/s",
        "mean/s",
        "mean it.",
        "cont.",
        "e_p avg %",
        "e_p max %",
        "e_r avg °",
        "e_r max °"
    );
    for n in [2, 4, 6, 8, 10] {
        for order in [MagnusOrder::Four, MagnusOrder::Six] {
            let mut solver = CollocationSolver::new(
                &rod,
                CollocationOptions {
                    nodes: n,
                    magnus_order: order,
                    ..Default::default()
                },
            )
            .unwrap();
            // Timed passes over the 2,187 solves; the best pass is reported beside the mean, since
            // a shared machine inflates some passes.
            let repeats = 7;
            let mut iterations = 0usize;
            let mut continued = 0usize;
            let mut best = f64::INFINITY;
            let mut total = 0.0;
            for _ in 0..repeats {
                let start = Instant::now();
                for (i, w) in ramp.iter().enumerate() {
                    if i % 3 == 0 {
                        solver.reset();
                    }
                    let stats = solver.solve(w).expect("benchmark solve");
                    iterations += stats.iterations;
                    continued += usize::from(stats.continuation_steps > 0);
                }
                let t = start.elapsed().as_secs_f64();
                best = best.min(t);
                total += t;
            }
            let solves = (repeats * ramp.len()) as f64;
            // Accuracy pass.
            let (mut ep_sum, mut ep_max, mut er_sum, mut er_max, mut count) =
                (0.0, 0.0f64, 0.0, 0.0f64, 0);
            for (i, w) in ramp.iter().enumerate() {
                if i % 3 == 0 {
                    solver.reset();
                }
                solver.solve(w).unwrap();
                if let Some((p, r)) = &reference[i] {
                    let tip = solver.world_from_tip();
                    let ep = (tip.translation.vector - p).norm() / rod.length() * 100.0;
                    let er = rotation_error(r, tip.rotation.matrix()).to_degrees();
                    ep_sum += ep;
                    er_sum += er;
                    ep_max = ep_max.max(ep);
                    er_max = er_max.max(er);
                    count += 1;
                }
            }
            eprintln!(
                "{n:>3} {:>5} {:>9.0} {:>9.0} {:>9.2} {:>6} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e}",
                order.as_number(),
                ramp.len() as f64 / best,
                solves / total,
                iterations as f64 / solves,
                continued / repeats,
                ep_sum / count as f64,
                ep_max,
                er_sum / count as f64,
                er_max
            );
        }
    }
}
