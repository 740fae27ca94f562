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
