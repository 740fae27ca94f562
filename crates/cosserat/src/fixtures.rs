//! The papers' test problems, shared by the tests, the benchmarks and the CLI's reproductions.

use crate::{CrossSection, Material, Rod, Wrench};
use nalgebra::Vector3;

/// The collocation paper's rod (`CONVENTIONS.md`): solid Nitinol, 2 mm diameter, 200 mm long,
/// E = 70 GPa, ν = 0.3, identity base pose, no precurvature or distributed load.
///
/// ```
/// let rod = cosserat::fixtures::paper_rod();
/// assert_eq!(rod.length(), 0.2);
/// ```
pub fn paper_rod() -> Rod {
    // Constant, valid parameters: these constructors cannot fail.
    let section = CrossSection::solid(1e-3).expect("valid radius");
    let material = Material::from_poisson(70e9, 0.3).expect("valid material");
    Rod::builder(0.2, section, material)
        .build()
        .expect("valid rod")
}

/// A general load of the benchmark's size: force and moment in all three directions.
pub fn combined_wrench() -> Wrench {
    Wrench::new(Vector3::new(0.5, -1.0, 0.3), Vector3::new(0.2, 0.1, -0.25))
}

/// The centre of the concentric-tube benchmark trajectories for the Jacobian paper's Table I
/// robot ([`crate::ctr::CtrRobot::table1`]): `q = (α₁, α₂, α₃, β₁, β₂, β₃)`.
pub const CTR_TRAJECTORY_CENTRE: [f64; 6] = [0.0, 0.5, -0.5, -0.25, -0.15, -0.05];

/// Configuration k of a smooth concentric-tube trajectory about `centre` (2n values) with time
/// step `dt`, written into `q`: `α₁ = α₁⁰ + 0.3 sin t`, `α₂ = α₂⁰ + 0.2 t` (n ≥ 2),
/// `β₁ = β₁⁰ + 0.02 sin t` (m), `t = k·dt`, the rest at the centre — the warm-started
/// control-loop use of `cosserat bench ctr` and the tests.
///
/// ```
/// let mut q = [0.0; 6];
/// cosserat::fixtures::ctr_trajectory(&cosserat::fixtures::CTR_TRAJECTORY_CENTRE, 1e-3, 0, &mut q);
/// assert_eq!(q, cosserat::fixtures::CTR_TRAJECTORY_CENTRE);
/// ```
pub fn ctr_trajectory(centre: &[f64], dt: f64, k: usize, q: &mut [f64]) {
    let n = centre.len() / 2;
    let t = k as f64 * dt;
    q.copy_from_slice(centre);
    q[0] += 0.3 * t.sin();
    if n > 1 {
        q[1] += 0.2 * t;
    }
    q[n] += 0.02 * t.sin();
}

/// Configuration k of a trajectory on which every joint moves (the control-loop case nobody
/// tuned for): `α_i = α_i⁰ + 0.5 sin(ω_i t + φ_i)`, `β_i = β_i⁰ + 0.015 sin(ν_i t + φ_i + 1)` (m),
/// `t = k·dt`, with `ω = (1.0, 1.3, 0.7, …)`, `ν = (1.2, 0.9, 1.1, …)` (cycled for more tubes)
/// and `φ_i = phase · (i + 1)`. Per step, rotations move by up to `0.65 dt` rad and insertions
/// by up to `0.018 dt` m: `dt = 0.0075` is ~5 mrad and ~0.14 mm per step.
///
/// ```
/// let c = cosserat::fixtures::CTR_TRAJECTORY_CENTRE;
/// let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
/// cosserat::fixtures::ctr_joint_trajectory(&c, 0.0075, 0.4, 10, &mut a);
/// cosserat::fixtures::ctr_joint_trajectory(&c, 0.0075, 0.4, 11, &mut b);
/// assert!((0..6).all(|i| a[i] != b[i]));
/// assert!((0..3).all(|i| (a[i] - b[i]).abs() < 5e-3 && (a[3 + i] - b[3 + i]).abs() < 1.4e-4));
/// ```
pub fn ctr_joint_trajectory(centre: &[f64], dt: f64, phase: f64, k: usize, q: &mut [f64]) {
    const OMEGA: [f64; 3] = [1.0, 1.3, 0.7];
    const NU: [f64; 3] = [1.2, 0.9, 1.1];
    let n = centre.len() / 2;
    let t = k as f64 * dt;
    q.copy_from_slice(centre);
    for i in 0..n {
        let phi = phase * (i + 1) as f64;
        q[i] += 0.5 * (OMEGA[i % 3] * t + phi).sin();
        q[n + i] += 0.015 * (NU[i % 3] * t + phi + 1.0).sin();
    }
}

/// Step k of a smooth tendon-robot trajectory on which every tendon moves and the tip force
/// turns (the warm-started control-loop case of `cosserat bench tdcr-warm` and the tests):
/// tension `τ_i = 2.5 + 2 sin(ω_i t + φ_i)` N (between 0.5 and 4.5 N, never slack), `t = k·dt`,
/// `ω = (1.0, 1.3, 0.7, 1.1, 0.9, 1.2, …)` (cycled for more tendons), `φ_i = phase · (i + 1)`,
/// and a tip force of magnitude `force` (N) in the world x–y plane turning at 0.4 rad per unit
/// t, `f = force (cos θ, sin θ, 0)`, `θ = phase + 0.4 t`. Per step a tension moves by up to
/// `2.6 dt` N: `dt = 0.005` is ≤ 13 mN and 2 mrad of the force's direction per step.
///
/// ```
/// let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
/// let wa = cosserat::fixtures::tdcr_trajectory(0.005, 0.7, 0.2, 10, &mut a);
/// let wb = cosserat::fixtures::tdcr_trajectory(0.005, 0.7, 0.2, 11, &mut b);
/// assert!((0..6).all(|i| a[i] != b[i] && (a[i] - b[i]).abs() < 0.013 && a[i] > 0.0));
/// assert!((wa.force.norm() - 0.2).abs() < 1e-15 && (wa.force - wb.force).norm() < 1e-3);
/// ```
pub fn tdcr_trajectory(dt: f64, phase: f64, force: f64, k: usize, tensions: &mut [f64]) -> Wrench {
    const OMEGA: [f64; 6] = [1.0, 1.3, 0.7, 1.1, 0.9, 1.2];
    let t = k as f64 * dt;
    for (i, tau) in tensions.iter_mut().enumerate() {
        let phi = phase * (i + 1) as f64;
        *tau = 2.5 + 2.0 * (OMEGA[i % 6] * t + phi).sin();
    }
    let theta = phase + 0.4 * t;
    Wrench::new(
        Vector3::new(force * theta.cos(), force * theta.sin(), 0.0),
        Vector3::zeros(),
    )
}
