//! The closed-form gradient of the collocation residual (eq. 13) against central finite
//! differences, for n = 2, 5, 10, both Magnus orders, random curvatures, with precurvature, a
//! distributed force, a rotated base and a general tip wrench.

#[path = "collocation_support.rs"]
mod support;

use cosserat::Wrench;
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use nalgebra::Vector3;
use support::{Lcg, general_rod};

#[test]
fn gradient_matches_central_differences() {
    let rod = general_rod();
    let length = rod.length();
    let wrench = Wrench::new(
        Vector3::new(0.3, -0.5, 0.8),
        Vector3::new(0.02, -0.01, 0.03),
    );
    let mut rng = Lcg(7);
    for n in [2, 5, 10] {
        for order in [MagnusOrder::Four, MagnusOrder::Six] {
            let options = CollocationOptions {
                nodes: n,
                magnus_order: order,
                ..Default::default()
            };
            let mut solver = CollocationSolver::new(&rod, options).unwrap();
            let nn = 3 * (n + 1);
            // Curvatures up to ~1.5 rad over the rod length, on top of the precurvature.
            let x: Vec<f64> = (0..nn)
                .map(|i| rod.precurvature()[i % 3] + 1.5 / length * rng.uniform())
                .collect();
            let mut r = vec![0.0; nn];
            let mut jac = vec![0.0; nn * nn];
            solver.residual(&wrench, &x, &mut r, Some(&mut jac));
            // The residual without the Jacobian is the same.
            let mut r2 = vec![0.0; nn];
            solver.residual(&wrench, &x, &mut r2, None);
            assert_eq!(r, r2);
            let (mut rp, mut rm) = (vec![0.0; nn], vec![0.0; nn]);
            let mut worst = 0.0f64;
            for j in 0..nn {
                let eps = 1e-5 / length;
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[j] += eps;
                xm[j] -= eps;
                solver.residual(&wrench, &xp, &mut rp, None);
                solver.residual(&wrench, &xm, &mut rm, None);
                let (mut num, mut den) = (0.0f64, 0.0f64);
                for i in 0..nn {
                    let fd = (rp[i] - rm[i]) / (2.0 * eps);
                    num += (fd - jac[i * nn + j]).powi(2);
                    den += jac[i * nn + j].powi(2);
                }
                worst = worst.max((num / den).sqrt());
            }
            assert!(
                worst < 1e-6,
                "n = {n}, {order:?}: column relative error {worst:e}"
            );
            eprintln!("n = {n:2}, {order:?}: worst column relative error {worst:.2e}");
        }
    }
}
