//! The elastic-stability test (`cosserat::jacobian::stability`) against analytic thresholds:
//! Euler buckling of a cantilever (rod model, both rod solvers, a one-tube CTR) and the
//! two-tube snapping threshold of an untwisted CTR, each checked on both sides (±2 %).

use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver, Tube};
use cosserat::jacobian::{JacobianOptions, JacobianSolver, RodModel, RodStability, Stability};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver};
use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};
use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
use nalgebra::Vector3;
use std::f64::consts::PI;

const L: f64 = 0.25;
const RADIUS: f64 = 0.5e-3;
const E: f64 = 60e9;

fn rod() -> Rod {
    Rod::builder(
        L,
        CrossSection::solid(RADIUS).unwrap(),
        Material::from_poisson(E, 0.33).unwrap(),
    )
    .build()
    .unwrap()
}

/// Euler's load of the clamped–free column: `π² EI / (4 L²)`.
fn euler_load(ei: f64, length: f64) -> f64 {
    PI * PI * ei / (4.0 * length * length)
}

/// The axial compressive dead load `factor × P_c` at the tip (the rod points along +z).
fn axial(factor: f64, ei: f64, length: f64) -> Wrench {
    Wrench::new(
        Vector3::new(0.0, 0.0, -factor * euler_load(ei, length)),
        Vector3::zeros(),
    )
}

/// `det B_u(s)` of a straight column is `cos²(s √(P/EI))` (both bending planes; torsion
/// contributes 1), so below Euler's load the margin is its value at the tip; above it, the two
/// conjugate points come at once (the determinant touches zero without changing sign).
fn check_side(label: &str, factor: f64, s: Stability) {
    assert_eq!(s.stable, factor < 1.0, "{label} at {factor} P_c: {s:?}");
    assert!(s.conservative);
    if factor < 1.0 {
        let expected = (0.5 * PI * factor.sqrt()).cos().powi(2);
        assert!(
            (s.margin - expected).abs() < 1e-6,
            "{label} at {factor} P_c: margin {} vs cos²(L√(P/EI)) = {expected}",
            s.margin
        );
        assert_eq!(s.conjugate_points, 0);
    } else {
        assert!(s.margin < 0.0, "{label}: {s:?}");
        assert_eq!(s.conjugate_points, 2, "{label}: {s:?}");
    }
}

#[test]
fn euler_buckling_rod_model() {
    let rod = rod();
    let ei = rod.stiffness().x;
    let model = RodModel::new(rod);
    let mut solver = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
    for factor in [0.98, 1.02] {
        let w = axial(factor, ei, L);
        solver.set_unknowns(&[0.0; 3]).unwrap();
        solver.solve(&[0.0; 6], &w).unwrap();
        check_side(
            "rod model",
            factor,
            solver.stability_at_solution(&[0.0; 6], &w).unwrap(),
        );
    }
}

#[test]
fn euler_buckling_both_rod_solvers() {
    let rod = rod();
    let ei = rod.stiffness().x;
    let model = RodModel::new(rod.clone());
    let mut test = RodStability::new(&model).unwrap();
    let mut collocation = CollocationSolver::new(&rod, CollocationOptions::default()).unwrap();
    let mut shooting = ShootingSolver::new(&rod, ShootingOptions::default()).unwrap();
    for factor in [0.98, 1.02] {
        let w = axial(factor, ei, L);
        collocation.reset();
        collocation.solve(&w).unwrap();
        check_side("collocation", factor, test.test(&collocation, &w).unwrap());
        shooting.reset();
        shooting.solve(&w).unwrap();
        check_side("shooting", factor, test.test(&shooting, &w).unwrap());
    }
}

fn tube(length: f64, od: f64, id: f64, curvature: f64) -> Tube {
    Tube {
        inner_diameter: id,
        outer_diameter: od,
        straight_length: 0.0,
        curved_length: length,
        curvature,
        youngs_modulus: E,
        shear_modulus: E / (2.0 * 1.33),
    }
}

#[test]
fn euler_buckling_one_tube_ctr() {
    let t = tube(L, 2.0 * RADIUS, 0.0, 0.0);
    let ei = t.bending_stiffness();
    let model = CtrModel::new(CtrRobot::new(vec![t]).unwrap());
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
    for factor in [0.98, 1.02] {
        solver.reset();
        let r = solver.solve(&[0.3, 0.0], &axial(factor, ei, L)).unwrap();
        check_side("one-tube CTR", factor, r.stability.unwrap());
    }
}

/// Two tubes curved over their whole overlapped length L (no straight part, β = 0: no
/// transmission length), no load, relative rotation π. With `θ = ψ₂ − ψ₁`, the model's
/// equations (`ctr::model`) give, for zero load (`K_b u₁,xy = Σ k_i (cos θ_i, sin θ_i)`):
///
/// ```text
/// u₁z′ = −(k₁/j₁) u₁ᵧ = −k₁k₂ sin θ / (K_b j₁),   u₂z′ = (k₂/j₂)(sin θ u₁ₓ − cos θ u₁ᵧ) = k₁k₂ sin θ / (K_b j₂)
/// θ″ = u₂z′ − u₁z′ = c sin θ,   c = κ₁κ₂ (EI₁ EI₂ / (EI₁ + EI₂)) (1/j₁ + 1/j₂)
/// ```
///
/// (`k_i = E_iI_i κ_i`, `j = GJ`). About the untwisted `θ ≡ π`, `θ = π + φ`: `φ″ = −c φ` with
/// `φ(0) = 0` (the base angle is fixed) and `φ′(L) = 0` (torsion-free tips): the Jacobi field
/// `sin(√c s)` first meets the tip condition at `L √c = π/2`, so the equilibrium is stable iff
/// `L √c < π/2`.
#[test]
fn two_tube_snapping_threshold() {
    let (od1, id1, od2, id2) = (1.0e-3, 0.8e-3, 1.4e-3, 1.2e-3);
    let (k1, k2) = (12.0, 9.0);
    let probe = [tube(1.0, od1, id1, k1), tube(1.0, od2, id2, k2)];
    let (ei1, ei2) = (probe[0].bending_stiffness(), probe[1].bending_stiffness());
    let (j1, j2) = (
        probe[0].torsional_stiffness(),
        probe[1].torsional_stiffness(),
    );
    let c = k1 * k2 * (ei1 * ei2 / (ei1 + ei2)) * (1.0 / j1 + 1.0 / j2);
    let critical = 0.5 * PI / c.sqrt();
    for factor in [0.98, 1.02] {
        let length = factor * critical;
        let robot =
            CtrRobot::new(vec![tube(length, od1, id1, k1), tube(length, od2, id2, k2)]).unwrap();
        let model = CtrModel::new(robot);
        let mut solver = CtrSolver::new(&model, CtrOptions::default()).unwrap();
        let q = [0.0, PI, 0.0, 0.0];
        // The untwisted equilibrium (no torsion anywhere): Newton from the torsion-free guess
        // stays on it by symmetry.
        solver.set_unknowns(&[0.0; 4]).unwrap();
        let r = solver.solve(&q, &Wrench::zero()).unwrap();
        assert!(
            r.unknowns[2].abs() < 1e-9 && r.unknowns[3].abs() < 1e-9,
            "{factor}: {:?}",
            r.unknowns
        );
        if factor < 1.0 {
            // Below the threshold the equilibrium is unique for every rotation: the cold
            // solve's path reaches the same one.
            solver.reset();
            let cold = solver.solve(&q, &Wrench::zero()).unwrap();
            let d = cold
                .unknowns
                .iter()
                .zip(&r.unknowns)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            assert!(d < 1e-6, "cold {:?} vs {:?}", cold.unknowns, r.unknowns);
        }
        let s = r.stability.unwrap();
        assert_eq!(s.stable, factor < 1.0, "L√c = {factor} π/2: {s:?}");
        // One conjugate point past the threshold; close to it, the margin is small either way.
        assert_eq!(s.conjugate_points, usize::from(factor > 1.0), "{s:?}");
        assert!(s.margin.abs() < 0.1, "L√c = {factor} π/2: {s:?}");
    }
}
