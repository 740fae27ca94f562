//! Cost of the three Jacobian methods of Rucker & Webster (Table II of the Jacobian paper), for
//! the single rod: median time per Jacobian + compliance at a solved configuration, and the
//! ratios, all measured in this one run with the same integrator and step.
//!
//! Run with `cargo run --release -p cosserat --example jacobian_ratios`.
//!
//! Settings (printed too): the collocation paper's Nitinol rod (0.2 m, 2 mm, E = 70 GPa), a set
//! of tip wrenches from its benchmark load set, actuators = base twist (n_q = 6), unknowns
//! u(0) (m = 3). Each configuration is solved first (not timed); then each method computes
//! J^s and C^s at the tip from that solution, as in the paper's Table II. The finite-difference
//! methods use forward differences; BVP finite differences re-solve each perturbed BVP by
//! shooting warm-started from the solution, with a finite-difference Newton Jacobian (m extra
//! IVPs, the paper's sec. IV cost model) and, on a second line, with B_u from propagation.

use cosserat::jacobian::{
    FiniteDifference, Integrator, JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver,
    RodModel, ShootingJacobian,
};
use cosserat::{CrossSection, Material, Rod, Wrench};
use nalgebra::{DMatrix, Vector3};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rod = Rod::builder(
        0.2,
        CrossSection::solid(1e-3).expect("radius"),
        Material::from_poisson(70e9, 0.3).expect("material"),
    )
    .build()
    .expect("rod");
    let model = RodModel::new(rod);
    let q = [0.0; 6];
    // Wrenches from the collocation paper's load set {−1, 0, 1} N × {−0.5, 0, 0.5} N·m, scaled
    // by 0.5 so every configuration converges from the straight rod directly.
    let mut wrenches = Vec::new();
    for (i, f) in [
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 0.0, 1.0],
    ]
    .iter()
    .enumerate()
    {
        for l in [[0.0, 0.0, 0.0], [0.5, -0.5, 0.0], [0.0, 0.5, 0.5]] {
            let w = Wrench::new(
                Vector3::from(*f) * 0.5,
                Vector3::from(l) * (0.5 * (i % 2) as f64),
            );
            wrenches.push(w);
        }
    }
    let repeats = 30;
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("# machine: {cpu}, {threads} hardware threads (single-threaded timings)");

    // Accuracy at the default tight setting: derivative propagation against central BVP
    // differences (relative Frobenius norm of [J | C] at the tip), worst over the configurations.
    let tight = JacobianOptions::default();
    let mut worst = 0.0f64;
    for w in &wrenches {
        let mut s = JacobianSolver::new(&model, tight.clone()).expect("options");
        let dp = s
            .compute(JacobianMethod::DerivativePropagation, &q, w)
            .expect("solves");
        let bvp = s
            .jacobian_at_solution(JacobianMethod::BvpFiniteDifferences, &q, w)
            .expect("solves");
        let (a, b) = (dp.tip.stacked(), bvp.tip.stacked());
        worst = worst.max((&a - &b).norm() / b.norm());
    }
    println!(
        "# accuracy: DP vs central BVP-FD (rel. step 1e-4), {}, step 1 mm: worst ‖Δ[J C]‖_F/‖[J C]‖_F = {worst:.2e}",
        tight.integrator.name()
    );
    let rod = model.rod();
    let (l, ei) = (rod.length(), rod.stiffness().x);
    let tiny = Wrench::new(Vector3::new(1e-7, 0.0, 0.0), Vector3::zeros());
    let eb = cosserat::jacobian::rod_compliance(
        rod,
        &tiny,
        JacobianMethod::DerivativePropagation,
        &tight,
    )
    .expect("solves");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    println!(
        "# Euler–Bernoulli (tiny load), DP: ∂p_x/∂f_x rel. err {:.1e}, ∂θ_y/∂f_x {:.1e}, ∂θ_y/∂l_y {:.1e}",
        rel(eb.tip.position_compliance[(0, 0)], l.powi(3) / (3.0 * ei)),
        rel(eb.tip.compliance[(4, 0)], l * l / (2.0 * ei)),
        rel(eb.tip.compliance[(4, 4)], l / ei),
    );

    println!(
        "# Jacobian cost ratios (single rod, {} configurations × {repeats} rounds)",
        wrenches.len()
    );
    println!(
        "# rod: L = 0.2 m, r = 1 mm, E = 70 GPa, ν = 0.3; n_q = 6 (base twist), m = 3, 6 wrench components"
    );
    println!("# FD: forward differences, relative step 1e-7 of each parameter's natural scale");
    println!(
        "{:<42} {:>9} {:>12} {:>12} {:>12} {:>9} {:>9} {:>12} {:>9}",
        "integrator",
        "step (m)",
        "DP (µs)",
        "IVP-FD (µs)",
        "BVP-FD (µs)",
        "IVP/DP",
        "BVP/DP",
        "BVP-FD* (µs)",
        "BVP*/DP"
    );
    for step in [0.01, 0.001] {
        for integrator in [
            Integrator::Rk45 { step },
            Integrator::Rk23 { step },
            Integrator::AdamsBashforth4 { step },
        ] {
            let options = |sj| JacobianOptions {
                integrator,
                finite_difference: FiniteDifference::forward(),
                shooting_jacobian: sj,
                ..JacobianOptions::default()
            };
            let mut fd_newton =
                JacobianSolver::new(&model, options(ShootingJacobian::FiniteDifference))
                    .expect("options");
            let mut dp_newton = JacobianSolver::new(&model, options(ShootingJacobian::Propagation))
                .expect("options");
            // Solve every configuration once (not timed), keeping each solver's unknowns.
            let mut solved = Vec::new();
            for w in &wrenches {
                let mut pair = [Vec::new(), Vec::new()];
                for (k, s) in [&mut dp_newton, &mut fd_newton].into_iter().enumerate() {
                    s.set_unknowns(&[0.0; 3]).expect("size");
                    s.solve(&q, w).expect("configuration solves");
                    pair[k] = s.unknowns().to_vec();
                }
                solved.push(pair);
            }
            // As in the paper's Table II, each method computes the Jacobian at every
            // configuration in turn; the mean time per Jacobian of such a round is one sample,
            // and rounds of the four computations alternate so that machine noise hits them
            // alike. Reported: the median over rounds.
            let plan = [
                (0usize, JacobianMethod::DerivativePropagation),
                (1, JacobianMethod::IvpFiniteDifferences),
                (1, JacobianMethod::BvpFiniteDifferences),
                (0, JacobianMethod::BvpFiniteDifferences),
            ];
            let mut times = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
            let mut worst_dp_vs_ivp = 0.0f64;
            let mut tips: Vec<Vec<DMatrix<f64>>> = vec![Vec::new(); 4];
            // One result per computation, reused (derivative propagation then allocates nothing).
            let mut results: Vec<JacobianResult> = (0..4)
                .map(|_| {
                    dp_newton
                        .jacobian_at_solution(
                            JacobianMethod::DerivativePropagation,
                            &q,
                            &wrenches[0],
                        )
                        .expect("jacobian")
                })
                .collect();
            for round in 0..repeats {
                for (k, &(which, method)) in plan.iter().enumerate() {
                    let solver = if which == 0 {
                        &mut dp_newton
                    } else {
                        &mut fd_newton
                    };
                    let mut total = 0.0;
                    for (c, w) in wrenches.iter().enumerate() {
                        solver.set_unknowns(&solved[c][which]).expect("size");
                        let r = &mut results[k];
                        let t = Instant::now();
                        solver
                            .jacobian_at_solution_into(method, &q, w, r)
                            .expect("jacobian");
                        total += t.elapsed().as_secs_f64();
                        if round == 0 {
                            tips[k].push(r.tip.stacked());
                        }
                    }
                    times[k].push(total / wrenches.len() as f64 * 1e6);
                }
            }
            for c in 0..wrenches.len() {
                worst_dp_vs_ivp =
                    worst_dp_vs_ivp.max((&tips[0][c] - &tips[1][c]).norm() / tips[1][c].norm());
            }
            let minima = times
                .clone()
                .map(|v| v.into_iter().fold(f64::INFINITY, f64::min));
            let [dp, ivp, bvp, bvp_star] = times.map(median);
            println!(
                "{:<42} {:>9} {:>12.1} {:>12.1} {:>12.1} {:>9.2} {:>9.2} {:>12.1} {:>9.2}   (minima: {:.2}, {:.2}, {:.2}; DP vs IVP-FD: {:.1e})",
                integrator.name(),
                step,
                dp,
                ivp,
                bvp,
                ivp / dp,
                bvp / dp,
                bvp_star,
                bvp_star / dp,
                minima[1] / minima[0],
                minima[2] / minima[0],
                minima[3] / minima[0],
                worst_dp_vs_ivp
            );
        }
    }
    println!(
        "# BVP-FD: Newton Jacobian by forward differences (m extra IVPs); BVP-FD*: B_u by propagation.\n\
         # ratios are of the medians over rounds; 'minima' gives IVP/DP, BVP/DP, BVP*/DP from the\n\
         # fastest round of each (the estimate least affected by other load on the machine)."
    );
    println!("# paper (Table II, CTR, MATLAB): IVP/DP ≈ 3.3–4, BVP/DP ≈ 19–23");
}
