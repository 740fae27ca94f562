//! Work–precision of the TDCR solver on the benchmark robot (Rao, Peyron, Lilge &
//! Burgner-Kahrs 2021): warm-started solves along a smooth tension trajectory, forward only and
//! with J + C by derivative propagation, and cold solves, for several integrators, each beside
//! its tip error against a tight solve (adaptive Dormand–Prince at 1e-12).
//!
//! Run with `cargo run --release -p cosserat --example tdcr_bench [repeats]`. One thread.

use cosserat::Wrench;
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::tdcr::solver::TdcrJacobians;
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot};
use nalgebra::Vector3;
use std::time::Instant;

const POINTS: usize = 400;

/// A smooth trajectory: each tension `10 + 8 sin(…)` N with its own frequency and phase, so
/// both segments bend in all directions (one period over the trajectory).
fn trajectory(k: usize, tau: &mut [f64; 6]) {
    let t = k as f64 / POINTS as f64 * std::f64::consts::TAU;
    for (i, x) in tau.iter_mut().enumerate() {
        let fi = i as f64;
        *x = (10.0 + 8.0 * (t * (1.0 + 0.25 * fi) + 1.1 * fi).sin()).max(0.0);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn settings() -> Vec<(&'static str, Integrator)> {
    vec![
        ("RK45 h = 10 mm", Integrator::Rk45 { step: 0.01 }),
        ("RK45 h = 5 mm", Integrator::Rk45 { step: 0.005 }),
        ("RK45 h = 2 mm", Integrator::Rk45 { step: 0.002 }),
        ("AB4 h = 10 mm", Integrator::AdamsBashforth4 { step: 0.01 }),
        ("AB4 h = 5 mm", Integrator::AdamsBashforth4 { step: 0.005 }),
        ("AB4 h = 2 mm", Integrator::AdamsBashforth4 { step: 0.002 }),
        (
            "adaptive DP 1e-6",
            Integrator::AdaptiveDormandPrince {
                relative_tolerance: 1e-6,
                absolute_tolerance: 1e-6,
                max_steps: 5_000,
            },
        ),
        (
            "adaptive DP 1e-9",
            Integrator::AdaptiveDormandPrince {
                relative_tolerance: 1e-9,
                absolute_tolerance: 1e-9,
                max_steps: 5_000,
            },
        ),
    ]
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5);
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Cosserat);
    for (label, force) in [
        ("no tip load", Vector3::zeros()),
        ("tip force (0.2, 0, 0) N", Vector3::new(0.2, 0.0, 0.0)),
    ] {
        let w = Wrench::new(force, Vector3::zeros());
        // The reference tips along the trajectory.
        let mut reference = TdcrSolver::new(&model, TdcrOptions::reference()).expect("options");
        let mut tau = [0.0; 6];
        let tips: Vec<Vector3<f64>> = (0..POINTS)
            .map(|k| {
                trajectory(k, &mut tau);
                reference
                    .solve(&tau, &w)
                    .expect("reference solve")
                    .world_from_tip
                    .translation
                    .vector
            })
            .collect();
        println!("\nBenchmark robot (Cosserat), {label}, {POINTS}-point tension trajectory");
        println!("(tensions 2–18 N), warm-started, median of {repeats} repeats, one thread.\n");
        println!(
            "| integrator | max tip error (µm) | forward solves/s | Newton it./solve | solve + J + C (DP)/s | + stability test/s |"
        );
        println!("|---|---|---|---|---|---|");
        for (name, integrator) in settings() {
            let options = TdcrOptions {
                integrator,
                stability_check: false,
                ..TdcrOptions::default()
            };
            let mut solver = TdcrSolver::new(&model, options.clone()).expect("options");
            let mut sol = TdcrSolution::empty();
            let (mut rates, mut err, mut its) = (Vec::new(), 0.0f64, 0usize);
            for _ in 0..repeats {
                solver.reset();
                trajectory(0, &mut tau);
                solver.solve_into(&tau, &w, &mut sol).expect("first solve");
                let t0 = Instant::now();
                its = 0;
                for (k, tip) in tips.iter().enumerate() {
                    trajectory(k, &mut tau);
                    solver.solve_into(&tau, &w, &mut sol).expect("warm solve");
                    its += sol.iterations;
                    err = err.max((sol.world_from_tip.translation.vector - tip).norm());
                }
                rates.push(POINTS as f64 / t0.elapsed().as_secs_f64());
            }
            let forward = median(&mut rates);
            // With J + C, with and without the stability test (which runs in the same pass).
            let mut dp_rates = [0.0; 2];
            for (slot, stability_check) in [(0, false), (1, true)] {
                let mut dp_solver = TdcrSolver::new(
                    &model,
                    TdcrOptions {
                        stability_check,
                        ..options.clone()
                    },
                )
                .expect("options");
                let mut out = TdcrJacobians::empty();
                let mut rates_dp = Vec::new();
                for _ in 0..repeats {
                    dp_solver.reset();
                    trajectory(0, &mut tau);
                    dp_solver
                        .compute_into(JacobianMethod::DerivativePropagation, &tau, &w, &mut out)
                        .expect("first compute");
                    let t0 = Instant::now();
                    for k in 0..POINTS {
                        trajectory(k, &mut tau);
                        dp_solver
                            .compute_into(JacobianMethod::DerivativePropagation, &tau, &w, &mut out)
                            .expect("warm compute");
                    }
                    rates_dp.push(POINTS as f64 / t0.elapsed().as_secs_f64());
                }
                dp_rates[slot] = median(&mut rates_dp);
            }
            println!(
                "| {name} | {:.3} | {:.0} | {:.2} | {:.0} | {:.0} |",
                err * 1e6,
                forward,
                its as f64 / POINTS as f64,
                dp_rates[0],
                dp_rates[1]
            );
        }
    }
    // Cold solves: from the straight robot, the default options.
    println!(
        "\nCold solves (default options: {:?}), from the straight robot:\n",
        TdcrOptions::default().integrator
    );
    println!(
        "| case | solves | median (ms) | max (ms) | median Newton it. | median continuation steps |"
    );
    println!("|---|---|---|---|---|---|");
    let mut solver = TdcrSolver::new(&model, TdcrOptions::default()).expect("options");
    let mut state = 12345u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / ((1u64 << 53) as f64)
    };
    for (case, with_force) in [
        ("tensions ≤ 30 N", false),
        ("tensions ≤ 30 N, tip force ≤ 1 N", true),
    ] {
        let (mut times, mut its, mut steps) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..40 {
            let tau: [f64; 6] = std::array::from_fn(|_| 30.0 * rnd());
            let f = if with_force {
                Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * rnd()
            } else {
                Vector3::zeros()
            };
            let w = Wrench::new(f, Vector3::zeros());
            let t0 = Instant::now();
            match solver.solve_from_straight(&tau, &w) {
                Ok(s) => {
                    times.push(t0.elapsed().as_secs_f64() * 1e3);
                    its.push(s.iterations as f64);
                    steps.push(s.continuation_steps as f64);
                }
                Err(e) => println!("| {case} | failed: {e} |"),
            }
        }
        let n = times.len();
        let max = times.iter().copied().fold(0.0, f64::max);
        println!(
            "| {case} | {n} | {:.2} | {:.2} | {:.0} | {:.0} |",
            median(&mut times),
            max,
            median(&mut its),
            median(&mut steps)
        );
    }
}
