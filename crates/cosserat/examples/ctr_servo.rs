//! Resolved-rate servoing of the Table I robot along the Table I "V" (30 mm × 30 mm in the
//! world x–z plane), unloaded and under a constant 0.4 N tip force along −z (the Jacobian
//! paper's Figs. 2–3): prints the tracking errors and the joint ranges used.
//!
//! Run: `cargo run --release -p cosserat --example ctr_servo`.

use cosserat::Wrench;
use cosserat::ctr::servo::{ServoOptions, home_configuration, servo_v, table1_v};
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver};
use cosserat::jacobian::Integrator;
use nalgebra::Vector3;
use std::time::Instant;

fn main() {
    let model = CtrModel::new(CtrRobot::table1());
    let opts = CtrOptions::paper(Integrator::AdamsBashforth4 { step: 0.01 });
    let mut solver = CtrSolver::new(&model, opts).expect("options");
    let path = table1_v(&mut solver).expect("home solve");
    println!(
        "V corners (m): {:?}",
        path.corners().map(|c| [c.x, c.y, c.z])
    );
    let options = ServoOptions::default();
    for (label, w) in [
        ("unloaded", Wrench::zero()),
        (
            "0.4 N along −z",
            Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros()),
        ),
    ] {
        solver.reset();
        let t0 = Instant::now();
        let r = servo_v(&mut solver, &home_configuration(), &w, &path, &options).expect("servo");
        let on: Vec<_> = r.steps.iter().filter(|s| s.on_path).collect();
        let iters: usize = r.steps.iter().map(|s| s.iterations).sum();
        let range = |i: usize| {
            let (lo, hi) = on
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                    (a.min(s.q[i]), b.max(s.q[i]))
                });
            format!("[{lo:.4}, {hi:.4}]")
        };
        println!(
            "{label}: {} waypoints on the V ({} approach), {iters} resolved-rate steps, {:.2} s; max tip error {:.3} mm, RMS {:.3} mm, corners {:?} mm; all stable: {}",
            on.len(),
            r.steps.len() - on.len(),
            t0.elapsed().as_secs_f64(),
            r.max_error * 1e3,
            r.rms_error * 1e3,
            r.corner_errors.map(|e| (e * 1e6).round() / 1e3),
            r.all_stable
        );
        println!(
            "  α ranges (rad): {} {} {}; β ranges (m): {} {} {}",
            range(0),
            range(1),
            range(2),
            range(3),
            range(4),
            range(5)
        );
    }
}
