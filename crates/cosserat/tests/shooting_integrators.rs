//! Observed convergence orders of the shooting integrators on a 3-D loaded rod (precurvature,
//! distributed load, tip force and moment): halving the step of a 4th-order method divides the
//! error by about 16; the adaptive method's error follows its tolerance.

use cosserat::solver::NewtonOptions;
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
use nalgebra::Vector3;

const L: f64 = 0.2;

fn rod() -> Rod {
    Rod::builder(
        L,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(Vector3::new(5.0, 0.0, 2.0))
    .distributed_force(Vector3::new(0.0, 1.0, -2.0))
    .build()
    .unwrap()
}

fn wrench() -> Wrench {
    Wrench::new(Vector3::new(0.5, -1.0, 0.3), Vector3::new(0.2, 0.3, -0.1))
}

/// Arc lengths compared: on every grid used below (0.1 = L/2) and off it (0.0731).
const STATIONS: [f64; 3] = [0.0731, 0.1, L];

/// Positions (world) at [`STATIONS`] of the BVP solution with `integrator`, Newton to 1e-13.
fn solve(integrator: IntegratorKind) -> Vec<Vector3<f64>> {
    let options = ShootingOptions {
        integrator,
        newton: NewtonOptions {
            residual_tolerance: 1e-13,
            ..NewtonOptions::default()
        },
    };
    let mut s = ShootingSolver::new(&rod(), options).unwrap();
    s.solve(&wrench()).unwrap();
    STATIONS
        .iter()
        .map(|&x| s.sample(x).unwrap().world_from_body.translation.vector)
        .collect()
}

fn max_error(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / L)
        .fold(0.0, f64::max)
}

fn reference() -> Vec<Vector3<f64>> {
    solve(IntegratorKind::DormandPrince45 { tolerance: 1e-14 })
}

/// Errors at N, 2N, 4N, … steps and the ratios of successive errors.
fn ratios(make: impl Fn(usize) -> IntegratorKind, steps: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let reference = reference();
    let errors: Vec<f64> = steps
        .iter()
        .map(|&n| max_error(&solve(make(n)), &reference))
        .collect();
    let ratios = errors.windows(2).map(|w| w[0] / w[1]).collect();
    (errors, ratios)
}

#[test]
fn rkmk4_is_fourth_order() {
    let (errors, ratios) = ratios(|steps| IntegratorKind::Rk4 { steps }, &[10, 20, 40, 80]);
    assert!(
        errors[3] > 1e-12,
        "errors must stay above the reference's: {errors:?}"
    );
    for r in &ratios {
        assert!(
            (13.0..19.5).contains(r),
            "errors {errors:?}, ratios {ratios:?}"
        );
    }
}

#[test]
fn lie_group_adams_bashforth4_is_fourth_order() {
    let (errors, ratios) = ratios(
        |steps| IntegratorKind::AdamsBashforth4 { steps },
        &[20, 40, 80, 160],
    );
    assert!(
        errors[3] > 1e-12,
        "errors must stay above the reference's: {errors:?}"
    );
    // The start-up and the asymptotic regime settle from below; the last ratio is the order.
    let last = *ratios.last().unwrap();
    assert!(
        (14.0..18.5).contains(&last),
        "errors {errors:?}, ratios {ratios:?}"
    );
    for r in &ratios {
        assert!(
            (10.0..22.0).contains(r),
            "errors {errors:?}, ratios {ratios:?}"
        );
    }
}

#[test]
fn dormand_prince_error_follows_its_tolerance() {
    let reference = reference();
    let errors: Vec<f64> = [1e-6, 1e-8, 1e-10]
        .iter()
        .map(|&tolerance| {
            max_error(
                &solve(IntegratorKind::DormandPrince45 { tolerance }),
                &reference,
            )
        })
        .collect();
    for (e, tol) in errors.iter().zip([1e-6, 1e-8, 1e-10]) {
        assert!(*e < 10.0 * tol, "errors {errors:?}");
    }
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 20.0, "errors {errors:?}");
    }
}

/// The default setting (DP45 at 1e-8) against the tight reference on this general 3-D load: to
/// 1e-8 L (measured 5.0e-9 L; on the elliptic cantilever it is 9.3e-10 L).
#[test]
fn default_integrator_is_accurate() {
    let reference = reference();
    let e = max_error(&solve(ShootingOptions::default().integrator), &reference);
    assert!(e < 1e-8, "{e:e}");
}

/// With at most three steps the Adams–Bashforth method never leaves its RKMK4 start-up, so it
/// equals RKMK4 exactly.
#[test]
fn adams_bashforth_with_three_steps_is_rkmk4() {
    for steps in 1..=3 {
        let ab = solve(IntegratorKind::AdamsBashforth4 { steps });
        let rk = solve(IntegratorKind::Rk4 { steps });
        assert_eq!(ab, rk, "{steps} steps");
    }
}
