//! Table II of the Jacobian paper for the Table I concentric-tube robot: the cost of solve + J +
//! C by BVP finite differences, IVP finite differences and derivative propagation with RK 4/5,
//! RK 2/3 and AB 4 at a fixed 0.01 m step over 100 evenly distributed configurations, with the
//! accuracy of each against an adaptive Dormand–Prince reference (tolerance 1e-12). The
//! warm-started rates along trajectories are `cosserat bench ctr`.
//!
//! Run: `cargo run --release -p cosserat --example ctr_table2` (one core).

use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver, table2_configurations};
use cosserat::jacobian::{FiniteDifference, Integrator, JacobianMethod};
use nalgebra::{DMatrix, Vector3};
use std::time::Instant;

const REPEATS: usize = 5;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct Reference {
    tip: Vector3<f64>,
    jc: DMatrix<f64>,
    unknowns: Vec<f64>,
    stable: bool,
}

fn main() {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    let qs = table2_configurations(&robot, 100).expect("configurations");
    let w = Wrench::zero();

    // Reference solutions (adaptive DP45, tight), each from the straight guess.
    let mut reference = CtrSolver::new(&model, CtrOptions::reference()).expect("options");
    let mut refs: Vec<Option<Reference>> = Vec::new();
    let mut unstable = 0;
    for q in &qs {
        let solved = reference
            .solve_from_straight(q, &w)
            .and_then(|_| reference.compute(JacobianMethod::DerivativePropagation, q, &w));
        match solved {
            Ok(r) => {
                if r.solution.stable() == Some(false) {
                    unstable += 1;
                }
                refs.push(Some(Reference {
                    tip: r.solution.world_from_tip.translation.vector,
                    jc: r.sensitivities.tip.stacked(),
                    unknowns: r.solution.unknowns.clone(),
                    stable: r.solution.stable() != Some(false),
                }))
            }
            Err(_) => refs.push(None),
        }
    }
    let ok: Vec<usize> = (0..qs.len()).filter(|&i| refs[i].is_some()).collect();
    println!(
        "Table I robot, {} configurations (Halton sample), {} solved by the reference, {} of them unstable (∂p/∂f test); unloaded",
        qs.len(),
        ok.len(),
        unstable
    );
    println!(
        "times: median of {REPEATS} repeats, total over the solved configurations, each warm-started from its reference solution"
    );
    println!(
        "{:<40} {:>14} {:>14} {:>14} {:>10} {:>10}",
        "integrator (step 0.01 m)",
        "BVP FD (s)",
        "IVP FD (s)",
        "deriv. prop (s)",
        "BVP/DP",
        "IVP/DP"
    );
    let integrators = [
        Integrator::Rk45 { step: 0.01 },
        Integrator::Rk23 { step: 0.01 },
        Integrator::AdamsBashforth4 { step: 0.01 },
    ];
    let methods = [
        JacobianMethod::BvpFiniteDifferences,
        JacobianMethod::IvpFiniteDifferences,
        JacobianMethod::DerivativePropagation,
    ];
    let mut accuracy_lines = Vec::new();
    for integ in integrators {
        let mut times = [0.0; 3];
        for (mi, method) in methods.iter().enumerate() {
            let opts = CtrOptions {
                finite_difference: FiniteDifference::forward(),
                ..CtrOptions::paper(integ)
            };
            let mut solver = CtrSolver::new(&model, opts).expect("options");
            // Accuracy (and warm solutions at this setting).
            let mut warm: Vec<Vec<f64>> = Vec::new();
            let (mut ep, mut ejc) = (0.0f64, 0.0f64);
            let (mut eps, mut ejcs, mut ejc_stable) = (Vec::new(), Vec::new(), 0.0f64);
            for &i in &ok {
                let rf = refs[i].as_ref().expect("solved");
                solver.set_unknowns(&rf.unknowns).expect("length");
                let r = solver
                    .compute(*method, &qs[i], &w)
                    .expect("solve at 0.01 m from the reference solution");
                let e_p = (r.solution.world_from_tip.translation.vector - rf.tip).norm();
                let e_jc = (r.sensitivities.tip.stacked() - &rf.jc).norm() / rf.jc.norm();
                ep = ep.max(e_p);
                ejc = ejc.max(e_jc);
                if rf.stable {
                    ejc_stable = ejc_stable.max(e_jc);
                }
                eps.push(e_p);
                ejcs.push(e_jc);
                warm.push(r.solution.unknowns.clone());
            }
            accuracy_lines.push(format!(
                "  {:<38} {:<24} tip error median {:.2e} / max {:.2e} m; rel. error of [J C] median {:.2e} / max {:.2e} (max over stable configurations {:.2e})",
                integ.name(),
                method.name(),
                median(eps),
                ep,
                median(ejcs),
                ejc,
                ejc_stable
            ));
            let mut reps = Vec::new();
            for _ in 0..REPEATS {
                let t0 = Instant::now();
                for (k, &i) in ok.iter().enumerate() {
                    solver.set_unknowns(&warm[k]).expect("length");
                    let r = solver.compute(*method, &qs[i], &w).expect("solve");
                    std::hint::black_box(&r);
                }
                reps.push(t0.elapsed().as_secs_f64());
            }
            times[mi] = median(reps);
        }
        println!(
            "{:<40} {:>14.4} {:>14.4} {:>14.4} {:>10.1} {:>10.1}",
            integ.name(),
            times[0],
            times[1],
            times[2],
            times[0] / times[2],
            times[1] / times[2]
        );
    }
    println!("accuracy against the adaptive reference (same configurations):");
    for l in accuracy_lines {
        println!("{l}");
    }
}
