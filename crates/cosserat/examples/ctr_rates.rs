//! Warm-started rates of the Table I concentric-tube robot at the Jacobian paper's setting (AB 4,
//! fixed 0.01 m step): a forward solve, and a forward solve + J + C by derivative propagation,
//! along a slowly moving trajectory of 2000 configurations, unloaded and under 0.4 N along −z,
//! with the accuracy of both against the adaptive Dormand–Prince reference (tolerance 1e-12)
//! beside the rates. Rates are medians of the repeats (default 7); one core.
//!
//! Run: `cargo run --release -p cosserat --example ctr_rates [-- REPEATS]`.

use cosserat::Wrench;
use cosserat::ctr::{CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolver};
use cosserat::jacobian::{Integrator, JacobianMethod};
use nalgebra::{DMatrix, Vector3};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn stacked(r: &CtrJacobians) -> DMatrix<f64> {
    let t = &r.sensitivities.tip;
    let mut m = DMatrix::zeros(6, 12);
    m.columns_mut(0, 6).copy_from(&t.jacobian);
    m.columns_mut(6, 6).copy_from(&t.compliance);
    m
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(7);
    let model = CtrModel::new(CtrRobot::table1());
    let ab4 = Integrator::AdamsBashforth4 { step: 0.01 };
    // α₁ and β₁ move slowly; the other tubes sit still.
    let traj: Vec<[f64; 6]> = (0..2000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            [
                0.3 * t.sin(),
                0.5 + 0.2 * t,
                -0.5,
                -0.25 + 0.02 * t.sin(),
                -0.15,
                -0.05,
            ]
        })
        .collect();
    println!(
        "Table I robot, {} (Newton tolerance 1e-9 1/m), warm-started trajectory of {} configurations, medians of {repeats} repeats, one core",
        ab4.name(),
        traj.len()
    );
    for (label, loaded) in [("unloaded", false), ("0.4 N along −z", true)] {
        let w = if loaded {
            Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros())
        } else {
            Wrench::zero()
        };
        let opts = CtrOptions {
            stability_check: false,
            ..CtrOptions::paper(ab4)
        };
        let mut solver = CtrSolver::new(&model, opts).expect("options");
        let mut refsolver = CtrSolver::new(&model, CtrOptions::reference()).expect("options");
        let (mut ep, mut ejc) = (0.0f64, 0.0f64);
        for q in traj.iter().step_by(100) {
            let r = solver
                .compute(JacobianMethod::DerivativePropagation, q, &w)
                .expect("solve");
            let rf = refsolver
                .compute(JacobianMethod::DerivativePropagation, q, &w)
                .expect("reference");
            ep = ep.max(
                (r.solution.world_from_tip.translation.vector
                    - rf.solution.world_from_tip.translation.vector)
                    .norm(),
            );
            let s = stacked(&rf);
            ejc = ejc.max((stacked(&r) - &s).norm() / s.norm());
        }
        let (mut fwd, mut full) = (Vec::new(), Vec::new());
        let (mut iters, mut full_iters, mut full_evals, mut full_aug) = (0, 0, 0, 0);
        for _ in 0..repeats {
            solver.reset();
            solver.solve(&traj[0], &w).expect("solve");
            let t0 = Instant::now();
            for q in &traj {
                let r = solver.solve(q, &w).expect("solve");
                iters += r.report.iterations;
                std::hint::black_box(&r);
            }
            fwd.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
            solver.reset();
            solver.solve(&traj[0], &w).expect("solve");
            let t0 = Instant::now();
            for q in &traj {
                let r = solver
                    .compute(JacobianMethod::DerivativePropagation, q, &w)
                    .expect("solve");
                full_iters += r.solution.report.iterations;
                full_evals += r.solution.report.residual_evaluations;
                full_aug += r.sensitivities.stats.augmented_integrations;
                std::hint::black_box(&r);
            }
            full.push(traj.len() as f64 / t0.elapsed().as_secs_f64());
        }
        let per = (repeats * traj.len()) as f64;
        println!(
            "  {label:<16} forward solve {:>6.0} /s ({:.2} iterations/solve) | forward + J + C {:>6.0} /s ({:.2} iterations, {:.2} residual evaluations, {:.2} augmented passes per solve) | vs reference (every 100th): max tip error {:.2e} m, max rel. error of [J C] {:.2e}",
            median(fwd),
            iters as f64 / per,
            median(full),
            full_iters as f64 / per,
            full_evals as f64 / per,
            full_aug as f64 / per,
            ep,
            ejc
        );
    }
}
