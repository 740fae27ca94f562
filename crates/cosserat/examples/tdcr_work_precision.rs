//! Work–precision of the two TDCR solvers on the benchmark robot (Rao, Peyron, Lilge &
//! Burgner-Kahrs 2021) with the Kirchhoff rod: shooting ([`TdcrSolver`], several integrators)
//! and Chebyshev collocation + Magnus ([`TdcrCollocationSolver`], several node counts, Magnus
//! orders 4 and 6), on the same tension trajectory, in one run, one thread.
//!
//! Trajectory: 2,000 points, tendon i's tension `10 + 10 sin(2π k/2000 + 1.1 i)` N (between 0
//! and 20 N, each tendon with its own phase), warm-started point to point; once with no tip
//! load and once under a constant tip force. Each row: warm solves per second (median of the
//! repeats), mean and max tip error against a tight shooting reference (adaptive Dormand–Prince
//! at 1e-12), Newton iterations per solve, and the median of 20 cold solves (from the straight
//! robot, at every 100th point).
//!
//! Run with `cargo run --release -p cosserat --example tdcr_work_precision [repeats]`.

use cosserat::Wrench;
use cosserat::jacobian::Integrator;
use cosserat::solver::collocation::MagnusOrder;
use cosserat::tdcr::collocation::{
    TdcrCollocationOptions, TdcrCollocationSolution, TdcrCollocationSolver,
};
use cosserat::tdcr::{RodKind, TdcrModel, TdcrOptions, TdcrSolution, TdcrSolver, TendonRobot};
use nalgebra::{IsometryMatrix3, Vector3};
use std::time::Instant;

const POINTS: usize = 2000;
const COLD_EVERY: usize = 100;

fn trajectory(k: usize, tau: &mut [f64; 6]) {
    let t = k as f64 / POINTS as f64 * std::f64::consts::TAU;
    for (i, x) in tau.iter_mut().enumerate() {
        *x = (10.0 + 10.0 * (t + 1.1 * i as f64).sin()).max(0.0);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One measured setting.
struct Row {
    name: String,
    rate: f64,
    mean_err: f64,
    max_err: f64,
    iterations: f64,
    cold_ms: f64,
}

/// What a solver must offer to be measured: a warm solve returning the tip and the Newton
/// iterations, a cold solve.
trait Measured {
    fn warm(&mut self, tau: &[f64; 6], w: &Wrench) -> (IsometryMatrix3<f64>, usize);
    fn cold(&mut self, tau: &[f64; 6], w: &Wrench);
    fn reset(&mut self);
}

struct Shooting<'m>(TdcrSolver<'m>, TdcrSolution);

impl Measured for Shooting<'_> {
    fn warm(&mut self, tau: &[f64; 6], w: &Wrench) -> (IsometryMatrix3<f64>, usize) {
        self.0
            .solve_into(tau, w, &mut self.1)
            .expect("shooting solve");
        (self.1.world_from_tip, self.1.iterations)
    }
    fn cold(&mut self, tau: &[f64; 6], w: &Wrench) {
        self.0.solve_from_straight(tau, w).expect("cold shooting");
    }
    fn reset(&mut self) {
        self.0.reset();
    }
}

struct Collocation<'m>(TdcrCollocationSolver<'m>, TdcrCollocationSolution);

impl Measured for Collocation<'_> {
    fn warm(&mut self, tau: &[f64; 6], w: &Wrench) -> (IsometryMatrix3<f64>, usize) {
        self.0
            .solve_into(tau, w, &mut self.1)
            .expect("collocation solve");
        (self.1.world_from_tip, self.1.iterations)
    }
    fn cold(&mut self, tau: &[f64; 6], w: &Wrench) {
        self.0
            .solve_from_straight(tau, w)
            .expect("cold collocation");
    }
    fn reset(&mut self) {
        self.0.reset();
    }
}

fn measure(
    name: String,
    solver: &mut dyn Measured,
    w: &Wrench,
    tips: &[Vector3<f64>],
    repeats: usize,
) -> Row {
    let mut tau = [0.0; 6];
    let (mut rates, mut sum, mut max, mut its) = (Vec::new(), 0.0, 0.0f64, 0usize);
    for _ in 0..repeats {
        solver.reset();
        trajectory(0, &mut tau);
        solver.warm(&tau, w);
        let t0 = Instant::now();
        (sum, max, its) = (0.0, 0.0, 0);
        for (k, tip) in tips.iter().enumerate() {
            trajectory(k, &mut tau);
            let (g, it) = solver.warm(&tau, w);
            let e = (g.translation.vector - tip).norm();
            sum += e;
            max = max.max(e);
            its += it;
        }
        rates.push(POINTS as f64 / t0.elapsed().as_secs_f64());
    }
    let mut cold = Vec::new();
    for k in (0..POINTS).step_by(COLD_EVERY) {
        trajectory(k, &mut tau);
        let t0 = Instant::now();
        solver.cold(&tau, w);
        cold.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    Row {
        name,
        rate: median(&mut rates),
        mean_err: sum / POINTS as f64,
        max_err: max,
        iterations: its as f64 / POINTS as f64,
        cold_ms: median(&mut cold),
    }
}

fn shooting_settings() -> Vec<(&'static str, Integrator)> {
    let mut v = Vec::new();
    for (name, step) in [
        ("RK45 h = 40 mm", 0.04),
        ("RK45 h = 20 mm", 0.02),
        ("RK45 h = 10 mm", 0.01),
        ("RK45 h = 5 mm", 0.005),
        ("RK45 h = 2 mm", 0.002),
        ("RK45 h = 1 mm", 0.001),
    ] {
        v.push((name, Integrator::Rk45 { step }));
    }
    for (name, step) in [
        ("RK4 h = 10 mm", 0.01),
        ("RK4 h = 5 mm", 0.005),
        ("RK4 h = 2 mm", 0.002),
    ] {
        v.push((name, Integrator::Rk4 { step }));
    }
    for (name, step) in [
        ("AB4 h = 10 mm", 0.01),
        ("AB4 h = 5 mm", 0.005),
        ("AB4 h = 2 mm", 0.002),
    ] {
        v.push((name, Integrator::AdamsBashforth4 { step }));
    }
    for (name, tol) in [("adaptive DP 1e-6", 1e-6), ("adaptive DP 1e-9", 1e-9)] {
        v.push((
            name,
            Integrator::AdaptiveDormandPrince {
                relative_tolerance: tol,
                absolute_tolerance: tol,
                max_steps: 20_000,
            },
        ));
    }
    v
}

fn print(rows: &[Row]) {
    println!(
        "| solver | setting | warm solves/s | mean tip error (m) | max tip error (m) | Newton it./solve | cold median (ms) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for r in rows {
        println!(
            "| {} | {:.0} | {:.2e} | {:.2e} | {:.2} | {:.3} |",
            r.name, r.rate, r.mean_err, r.max_err, r.iterations, r.cold_ms
        );
    }
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5);
    let model = TdcrModel::new(TendonRobot::benchmark(), RodKind::Kirchhoff);
    for (label, force) in [
        ("no tip load", Vector3::zeros()),
        ("tip force (0.2, 0, 0) N", Vector3::new(0.2, 0.0, 0.0)),
    ] {
        let w = Wrench::new(force, Vector3::zeros());
        let mut reference = TdcrSolver::new(
            &model,
            TdcrOptions {
                stability_check: false,
                ..TdcrOptions::reference()
            },
        )
        .expect("options");
        let mut tau = [0.0; 6];
        let tips: Vec<Vector3<f64>> = (0..POINTS)
            .map(|k| {
                trajectory(k, &mut tau);
                let s = reference.solve(&tau, &w).expect("reference solve");
                s.world_from_tip.translation.vector
            })
            .collect();
        println!(
            "\nBenchmark robot (Kirchhoff), {label}, {POINTS}-point tension trajectory (0–20 N), \
             warm-started, median of {repeats} repeats, one thread; cold: median of {} solves.\n",
            POINTS / COLD_EVERY
        );
        let mut shooting_rows = Vec::new();
        for (name, integrator) in shooting_settings() {
            let options = TdcrOptions {
                integrator,
                stability_check: false,
                ..TdcrOptions::default()
            };
            let solver = TdcrSolver::new(&model, options).expect("options");
            let mut m = Shooting(solver, TdcrSolution::empty());
            shooting_rows.push(measure(
                format!("shooting | {name}"),
                &mut m,
                &w,
                &tips,
                repeats,
            ));
        }
        let mut coll_rows = Vec::new();
        for order in [MagnusOrder::Four, MagnusOrder::Six] {
            for nodes in [2, 3, 4, 6, 8, 10, 12, 16] {
                let options = TdcrCollocationOptions {
                    nodes,
                    magnus_order: order,
                    ..Default::default()
                };
                let solver = TdcrCollocationSolver::new(&model, options).expect("options");
                let mut m = Collocation(solver, TdcrCollocationSolution::empty());
                coll_rows.push(measure(
                    format!(
                        "collocation | n = {nodes} ({} nodes/interval), Magnus {}",
                        nodes + 1,
                        order.as_number()
                    ),
                    &mut m,
                    &w,
                    &tips,
                    repeats,
                ));
            }
        }
        print(&shooting_rows);
        print(&coll_rows);
        // At equal accuracy: each collocation row against the fastest shooting row at least as
        // accurate (mean tip error), and the reverse.
        println!("\nAt equal accuracy (mean tip error), {label}:\n");
        println!(
            "| collocation setting | its mean error (m) | fastest shooting with mean error ≤ it | speed-up |"
        );
        println!("|---|---|---|---|");
        for c in &coll_rows {
            let best = shooting_rows
                .iter()
                .filter(|s| s.mean_err <= c.mean_err.max(1e-13))
                .max_by(|a, b| a.rate.total_cmp(&b.rate));
            match best {
                Some(s) => println!(
                    "| {} | {:.2e} | {} ({:.2e}, {:.0}/s) | {:.2}× |",
                    c.name,
                    c.mean_err,
                    s.name,
                    s.mean_err,
                    s.rate,
                    c.rate / s.rate
                ),
                None => println!("| {} | {:.2e} | none as accurate | — |", c.name, c.mean_err),
            }
        }
    }
}
