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
