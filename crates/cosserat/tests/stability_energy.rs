//! The stability verdict against the potential energy, independently of the conjugate-point
//! machinery: a precurved Kirchhoff rod (nearly a full loop) under a dead tip force, discretised
//! here into N elements of constant curvature (frames and positions in closed form, written in
//! the test), its discrete equilibrium found by Newton from the library's solution, and the
//! smallest eigenvalue of the energy's Hessian. A load-ramped equilibrium the library calls
//! stable must be a strict minimum, one it calls unstable must not be.
//!
//! The first three loads are where the stability test's old cut robot (the robot truncated at s
//! under the tip force, without the force's lever arm) counted two conjugate points in the
//! interior (its margins −0.045, −0.086, −0.051) while the Hessian is positive definite; the last
//! is past a fold (det B_u(ℓ) < 0). Measured: smallest scaled eigenvalues 0.114, 0.148, 0.186
//! and −0.133.

use cosserat::RodSolver;
use cosserat::jacobian::{JacobianOptions, JacobianSolver, RodModel, RodStability};
use cosserat::solver::shooting::{ShootingOptions, ShootingSolver};
use cosserat::{CrossSection, Material, Rod, Wrench};
use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};

const LENGTH: f64 = 0.2;
const ELEMENTS: usize = 160;

fn hat(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `exp(h û)` and `∫₀ʰ exp(σ û) e₃ dσ` (Rodrigues, with Taylor series near u = 0).
fn element(u: &Vector3<f64>, h: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let w = u.norm();
    let (a, b, c) = if w * h < 1e-4 {
        let x = w * h;
        (
            h * (1.0 - x * x / 6.0),
            h * h * (0.5 - x * x / 24.0),
            h * h * h * (1.0 / 6.0 - x * x / 120.0),
        )
    } else {
        (
            (w * h).sin() / w,
            (1.0 - (w * h).cos()) / (w * w),
            (w * h - (w * h).sin()) / (w * w * w),
        )
    };
    // exp(hû) = I + sin(hω)/ω û + (1 − cos hω)/ω² û²; the integral is h I + b û + c û².
    let k = hat(u);
    let k2 = k * k;
    let rotation = Matrix3::identity() + k * a + k2 * b;
    let integral = (Matrix3::identity() * h + k * b + k2 * c) * Vector3::z();
    (rotation, integral)
}

struct Discrete {
    stiffness: Vector3<f64>,
    precurvature: Vector3<f64>,
    force: Vector3<f64>,
    h: f64,
}

impl Discrete {
    fn curvature(x: &DVector<f64>, k: usize) -> Vector3<f64> {
        Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2])
    }

    /// The gradient of `E = Σ h/2 (u − u*)ᵀ K (u − u*) − F · p(L)`: the load term through the
    /// tip's body-frame position in each element (central differences of the element's closed
    /// form, the rest of the rod fixed in that element's end frame).
    fn gradient(&self, x: &DVector<f64>) -> DVector<f64> {
        let n = x.len() / 3;
        // Frames and positions at the element starts, and the tip.
        let mut frames = Vec::with_capacity(n + 1);
        let mut points = Vec::with_capacity(n + 1);
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for k in 0..n {
            frames.push(r);
            points.push(p);
            let (e, t) = element(&Self::curvature(x, k), self.h);
            p += r * t;
            r *= e;
        }
        frames.push(r);
        points.push(p);
        let tip = p;
        let mut g = DVector::zeros(3 * n);
        for k in 0..n {
            let u = Self::curvature(x, k);
            let rest = frames[k + 1].transpose() * (tip - points[k + 1]);
            let local = |v: &Vector3<f64>| {
                let (e, t) = element(v, self.h);
                t + e * rest
            };
            let elastic = self.stiffness.component_mul(&(u - self.precurvature)) * self.h;
            for j in 0..3 {
                let d = 1e-6 * (1.0 + u.norm());
                let mut up = u;
                up[j] += d;
                let mut dn = u;
                dn[j] -= d;
                let dp = frames[k] * (local(&up) - local(&dn)) / (2.0 * d);
                g[3 * k + j] = elastic[j] - self.force.dot(&dp);
            }
        }
        g
    }

    /// The Hessian by central differences of the gradient, symmetrised.
    fn hessian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let m = x.len();
        let mut h = DMatrix::zeros(m, m);
        for j in 0..m {
            let d = 1e-5 * (1.0 + x[j].abs());
            let mut xp = x.clone();
            xp[j] += d;
            let mut xm = x.clone();
            xm[j] -= d;
            let col = (self.gradient(&xp) - self.gradient(&xm)) / (2.0 * d);
            h.set_column(j, &col);
        }
        (&h + h.transpose()) * 0.5
    }
}

/// The smallest eigenvalue of the discrete energy's Hessian at the equilibrium next to the
/// library's, on the scale `h EI` of one element's bending stiffness, and the gradient norm
/// there.
fn smallest_scaled_eigenvalue(
    rod: &Rod,
    force: Vector3<f64>,
    solver: &ShootingSolver,
) -> (f64, f64) {
    let h = LENGTH / ELEMENTS as f64;
    let d = Discrete {
        stiffness: rod.stiffness(),
        precurvature: rod.precurvature(),
        force,
        h,
    };
    let mut x = DVector::zeros(3 * ELEMENTS);
    for k in 0..ELEMENTS {
        let u = solver.sample((k as f64 + 0.5) * h).unwrap().curvature;
        x.fixed_rows_mut::<3>(3 * k).copy_from(&u);
    }
    let scale = rod.stiffness().x * h / (LENGTH * LENGTH);
    for _ in 0..8 {
        let g = d.gradient(&x);
        if g.norm() < 1e-12 * scale * LENGTH {
            break;
        }
        let step = d
            .hessian(&x)
            .lu()
            .solve(&g)
            .expect("a non-singular Hessian");
        x -= step;
    }
    let g = d.gradient(&x).norm();
    let eig = SymmetricEigen::new(d.hessian(&x)).eigenvalues;
    (eig.min() / (rod.stiffness().x * h), g)
}

#[test]
fn verdicts_agree_with_the_energy_hessian() {
    let cases = [
        // (κL, tip force N, stable)
        (6.106, Vector3::new(0.01443, -0.01531, 0.65758), true),
        (6.661, Vector3::new(0.04107, 0.02674, 0.60937), true),
        (6.596, Vector3::new(-0.14203, 0.52295, 0.73924), true),
        (5.906, Vector3::new(-0.00038, 0.20617, 0.78076), false),
    ];
    for (kl, force, expect) in cases {
        let rod = Rod::builder(
            LENGTH,
            CrossSection::solid(0.5e-3).unwrap(),
            Material::from_poisson(60e9, 0.33).unwrap(),
        )
        .precurvature(Vector3::new(kl / LENGTH, 0.0, 0.0))
        .build()
        .unwrap();
        let mut solver = ShootingSolver::new(&rod, ShootingOptions::default()).unwrap();
        let w = Wrench::new(force, Vector3::zeros());
        for k in 1..=60 {
            solver.solve(&w.scaled(k as f64 / 60.0)).unwrap();
        }
        let model = RodModel::new(rod.clone());
        let verdict = RodStability::new(&model)
            .unwrap()
            .test(&solver, &w)
            .unwrap();
        // The general model form's pass (derivative propagation at its defaults) agrees.
        let mut general = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
        let u0 = solver.sample(0.0).unwrap().curvature;
        general.set_unknowns(u0.as_slice()).unwrap();
        let other = general.stability_at_solution(&[0.0; 6], &w).unwrap();
        assert_eq!(
            (other.stable, other.conjugate_points),
            (verdict.stable, verdict.conjugate_points),
            "κL {kl}: general pass {other:?}, rod pass {verdict:?}"
        );
        let (lowest, gradient) = smallest_scaled_eigenvalue(&rod, force, &solver);
        eprintln!(
            "κL {kl}: {verdict:?}; smallest scaled Hessian eigenvalue {lowest:.3e} (gradient {gradient:.1e})"
        );
        assert_eq!(verdict.stable, expect, "κL {kl}, {force:?}: {verdict:?}");
        assert_eq!(
            lowest > 0.0,
            expect,
            "κL {kl}, {force:?}: the energy Hessian's smallest scaled eigenvalue is {lowest:e}"
        );
    }
}
