//! The rod's stability verdict (`RodStability`, the rod's own coarse/fine pass) against the
//! general model form's pass it replaced (`JacobianSolver::stability_at_solution`, fixed-step
//! Dormand–Prince at L / 64) on the collocation paper's 2,187 solves, for collocation n = 6,
//! n = 10 and shooting: mismatches of `stable` and of the conjugate-point count, the largest
//! margin difference, and the time of each test beside the solve's (one thread).
//!
//! `cargo run --release -p cosserat --example stability_equality`

use cosserat::fixtures::paper_rod;
use cosserat::jacobian::{Integrator, JacobianOptions, JacobianSolver, RodModel, RodStability};
use cosserat::metrics::{PAPER_RAMP_STEPS, paper_load_set};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};
use cosserat::{RodSolver, Wrench};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rod = paper_rod();
    let model = RodModel::new(rod.clone());
    let set = paper_load_set();
    let solvers: Vec<(&str, Box<dyn RodSolver>)> = vec![
        (
            "collocation n = 6",
            Box::new(CollocationSolver::new(
                &rod,
                CollocationOptions {
                    nodes: 6,
                    ..CollocationOptions::default()
                },
            )?),
        ),
        (
            "collocation n = 10",
            Box::new(CollocationSolver::new(&rod, CollocationOptions::default())?),
        ),
        (
            "shooting dp45",
            Box::new(ShootingSolver::new(&rod, ShootingOptions::default())?),
        ),
    ];
    println!(
        "{:<20} {:>6} {:>9} {:>9} {:>10} {:>9} {:>9} {:>9} {:>6} {:>9}",
        "solver",
        "solves",
        "unstable",
        "stable≠",
        "points≠",
        "max Δmarg",
        "solve µs",
        "old µs",
        "new µs",
        "fine"
    );
    for (name, mut solver) in solvers {
        let options = JacobianOptions {
            integrator: Integrator::Rk45 {
                step: rod.length() / 64.0,
            },
            ..JacobianOptions::default()
        };
        let mut old = JacobianSolver::new(&model, options)?;
        let mut new = RodStability::new(&model)?;
        let (mut solves, mut unstable, mut stable_diff, mut points_diff) = (0, 0, 0, 0);
        let (mut max_margin, mut max_fine) = (0.0f64, 0.0f64);
        let (mut t_solve, mut t_old, mut t_new, mut t_fine) = (0.0, 0.0, 0.0, 0.0);
        let mut margins = Vec::new();
        for w in &set {
            solver.reset();
            for k in 1..=PAPER_RAMP_STEPS {
                let load: Wrench = w.scaled(k as f64 / PAPER_RAMP_STEPS as f64);
                let t0 = Instant::now();
                if solver.solve(&load).is_err() {
                    solver.reset();
                    continue;
                }
                t_solve += t0.elapsed().as_secs_f64();
                solves += 1;
                let t0 = Instant::now();
                let u0 = solver.sample(0.0)?.curvature;
                old.set_unknowns(u0.as_slice())?;
                let a = old.stability_at_solution(&[0.0; 6], &load)?;
                t_old += t0.elapsed().as_secs_f64();
                let fine_before = new.fine_passes();
                let t0 = Instant::now();
                let b = new.test(solver.as_ref(), &load)?;
                let t = t0.elapsed().as_secs_f64();
                t_new += t;
                if new.fine_passes() > fine_before {
                    t_fine += t;
                    max_fine = max_fine.max((a.margin - b.margin).abs());
                }
                unstable += usize::from(!a.stable);
                stable_diff += usize::from(a.stable != b.stable);
                points_diff += usize::from(a.conjugate_points != b.conjugate_points);
                max_margin = max_margin.max((a.margin - b.margin).abs());
                margins.push(a.margin);
                if a.stable != b.stable || a.conjugate_points != b.conjugate_points {
                    eprintln!("{name}: {load:?}\n  old {a:?}\n  new {b:?}");
                }
            }
        }
        let us = |t: f64| 1e6 * t / solves as f64;
        println!(
            "{:<20} {:>6} {:>9} {:>9} {:>10} {:>9.1e} {:>9.1} {:>9.1} {:>6.1} {:>9}",
            name,
            solves,
            unstable,
            stable_diff,
            points_diff,
            max_margin,
            us(t_solve),
            us(t_old),
            us(t_new),
            new.fine_passes()
        );
        println!(
            "    of the new tests' time: {:.0} % in the {} that needed the fine pass (their \
             largest margin difference {:.1e})",
            100.0 * t_fine / t_new,
            new.fine_passes(),
            max_fine
        );
        margins.sort_by(f64::total_cmp);
        let below = |x: f64| margins.iter().filter(|&&m| m < x).count();
        println!(
            "    margins (old): min {:.3e}, <0: {}, <0.05: {}, <0.2: {}, <0.5: {}, <0.8: {}",
            margins[0],
            below(0.0),
            below(0.05),
            below(0.2),
            below(0.5),
            below(0.8)
        );
    }
    Ok(())
}
