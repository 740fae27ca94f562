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
    FiniteDifference, Integrator, JacobianMethod, JacobianOptions, JacobianSolver, RodModel,
    ShootingJacobian,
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
    println!(
        "# Jacobian cost ratios (single rod, {} configurations × {repeats} repeats)",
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
            let mut times = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
            let mut worst_dp_vs_ivp = 0.0f64;
            for w in &wrenches {
                for s in [&mut fd_newton, &mut dp_newton] {
                    s.set_unknowns(&[0.0; 3]).expect("size");
                    s.solve(&q, w).expect("configuration solves");
                }
                let mut results: Vec<DMatrix<f64>> = Vec::new();
                for (k, (which, method)) in [
                    (0usize, JacobianMethod::DerivativePropagation),
                    (1, JacobianMethod::IvpFiniteDifferences),
                    (1, JacobianMethod::BvpFiniteDifferences),
                    (0, JacobianMethod::BvpFiniteDifferences),
                ]
                .into_iter()
                .enumerate()
                {
                    let solver = if which == 0 {
                        &mut dp_newton
                    } else {
                        &mut fd_newton
                    };
                    let mut last = None;
                    for _ in 0..repeats {
                        let t = Instant::now();
                        let r = solver
                            .jacobian_at_solution(method, &q, w)
                            .expect("jacobian");
                        times[k].push(t.elapsed().as_secs_f64() * 1e6);
                        last = Some(r);
                    }
                    let r = last.expect("repeats > 0");
                    let mut m = DMatrix::zeros(6, 12);
                    m.columns_mut(0, 6).copy_from(&r.tip.jacobian);
                    m.columns_mut(6, 6).copy_from(&r.tip.compliance);
                    results.push(m);
                }
                worst_dp_vs_ivp =
                    worst_dp_vs_ivp.max((&results[0] - &results[1]).norm() / results[1].norm());
            }
            let [dp, ivp, bvp, bvp_star] = times.map(median);
            println!(
                "{:<42} {:>9} {:>12.1} {:>12.1} {:>12.1} {:>9.2} {:>9.2} {:>12.1} {:>9.2}   (DP vs IVP-FD: {:.1e})",
                integrator.name(),
                step,
                dp,
                ivp,
                bvp,
                ivp / dp,
                bvp / dp,
                bvp_star,
                bvp_star / dp,
                worst_dp_vs_ivp
            );
        }
    }
    println!(
        "# BVP-FD: Newton Jacobian by forward differences (m extra IVPs); BVP-FD*: B_u by propagation."
    );
    println!("# paper (Table II, CTR, MATLAB): IVP/DP ≈ 3.3–4, BVP/DP ≈ 19–23");
}
