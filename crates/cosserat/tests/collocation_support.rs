//! Shared helpers of the collocation integration tests (included with `#[path]`): rods, a tiny
//! deterministic random generator, and an independent reference solver — classical RK4 shooting
//! on `p' = R e₃`, `R' = R û`, `u' = g(u, R, n(s))` in the world frame, with Newton on the three
//! base curvatures and a finite-difference Jacobian. It shares nothing with the collocation code
//! except the rod's equations (`Rod::curvature_rate`, `Rod::tip_curvature`).
#![allow(dead_code)]

use cosserat::{CrossSection, Material, Rod, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// The collocation paper's rod: solid Nitinol, r = 1 mm, L = 200 mm, E = 70 GPa, ν = 0.3.
pub fn paper_rod() -> Rod {
    Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .build()
    .unwrap()
}

/// A tube (GJ ≠ EI) with precurvature, a distributed force and a rotated, shifted base.
pub fn general_rod() -> Rod {
    Rod::builder(
        0.25,
        CrossSection::tube(0.4e-3, 0.9e-3).unwrap(),
        Material::new(60e9, 23.1e9).unwrap(),
    )
    .precurvature(Vector3::new(3.0, -2.0, 1.0))
    .distributed_force(Vector3::new(0.5, -1.0, 2.0))
    .base_pose(IsometryMatrix3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        Rotation3::from_scaled_axis(Vector3::new(0.4, -0.7, 1.1)),
    ))
    .build()
    .unwrap()
}

/// A small linear congruential generator: uniform numbers in [−1, 1), reproducible.
pub struct Lcg(pub u64);

impl Lcg {
    /// The next number, uniform in [−1, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The RK4 state: position, rotation (world frame), body curvature.
#[derive(Clone, Copy)]
struct State {
    p: Vector3<f64>,
    r: Matrix3<f64>,
    u: Vector3<f64>,
}

fn rhs(rod: &Rod, w: &Wrench, s: f64, y: &State) -> State {
    let n = rod.internal_force(s, &w.force);
    State {
        p: y.r * Vector3::z(),
        r: y.r * cosserat_lie::so3::hat(&y.u),
        u: rod.curvature_rate(&y.u, &y.r, &n),
    }
}

fn axpy(y: &State, h: f64, k: &State) -> State {
    State {
        p: y.p + k.p * h,
        r: y.r + k.r * h,
        u: y.u + k.u * h,
    }
}

/// Integrates from the base with `u(0) = u0` in `steps` RK4 steps; returns the tip state.
fn integrate(
    rod: &Rod,
    w: &Wrench,
    u0: &Vector3<f64>,
    steps: usize,
) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
    integrate_to(rod, w, u0, rod.length(), steps)
}

/// Integrates from the base with `u(0) = u0` to arc length `end` in `steps` RK4 steps; returns
/// `(p, R, u)` there.
pub fn integrate_to(
    rod: &Rod,
    w: &Wrench,
    u0: &Vector3<f64>,
    end: f64,
    steps: usize,
) -> (Vector3<f64>, Matrix3<f64>, Vector3<f64>) {
    let base = rod.world_from_base();
    let mut y = State {
        p: base.translation.vector,
        r: *base.rotation.matrix(),
        u: *u0,
    };
    let h = end / steps as f64;
    for i in 0..steps {
        let s = i as f64 * h;
        let k1 = rhs(rod, w, s, &y);
        let k2 = rhs(rod, w, s + h / 2.0, &axpy(&y, h / 2.0, &k1));
        let k3 = rhs(rod, w, s + h / 2.0, &axpy(&y, h / 2.0, &k2));
        let k4 = rhs(rod, w, s + h, &axpy(&y, h, &k3));
        y.p += (k1.p + k2.p * 2.0 + k3.p * 2.0 + k4.p) * (h / 6.0);
        y.r += (k1.r + k2.r * 2.0 + k3.r * 2.0 + k4.r) * (h / 6.0);
        y.u += (k1.u + k2.u * 2.0 + k3.u * 2.0 + k4.u) * (h / 6.0);
    }
    (y.p, y.r, y.u)
}

fn shooting_residual(rod: &Rod, w: &Wrench, u0: &Vector3<f64>, steps: usize) -> Vector3<f64> {
    let (_, r, u) = integrate(rod, w, u0, steps);
    (u - rod.tip_curvature(&r, &w.moment)) * rod.length()
}

/// Fine RK4 shooting from the base-curvature guess `u0`: returns the tip pose `(p(L), R(L))`
/// and the converged `u(0)`, or `None` if Newton does not reach a residual of 1e-12.
pub fn rk4_shooting(
    rod: &Rod,
    w: &Wrench,
    u0: Vector3<f64>,
    steps: usize,
) -> Option<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)> {
    let mut u = u0;
    for _ in 0..30 {
        let r = shooting_residual(rod, w, &u, steps);
        if r.norm() < 1e-12 {
            let (p, rot, _) = integrate(rod, w, &u, steps);
            return Some((p, rot, u));
        }
        let mut jac = Matrix3::zeros();
        for c in 0..3 {
            let eps = 1e-6 * (1.0 + u[c].abs());
            let (mut up, mut um) = (u, u);
            up[c] += eps;
            um[c] -= eps;
            let col = (shooting_residual(rod, w, &up, steps)
                - shooting_residual(rod, w, &um, steps))
                / (2.0 * eps);
            jac.set_column(c, &col);
        }
        u -= jac.lu().solve(&r)?;
    }
    None
}

/// The load set of the collocation paper's benchmark: 3⁶ = 729 wrenches with force components in
/// {−1, 0, 1} N and moment components in {−0.5, 0, 0.5} N·m.
pub fn paper_load_set() -> Vec<Wrench> {
    let mut out = Vec::with_capacity(729);
    for code in 0..729usize {
        let mut c = code;
        let mut digit = || {
            let d = (c % 3) as f64 - 1.0;
            c /= 3;
            d
        };
        let f = Vector3::new(digit(), digit(), digit());
        let l = Vector3::new(digit(), digit(), digit()) * 0.5;
        out.push(Wrench::new(f, l));
    }
    out
}

/// Rotation error `acos((tr(R_a R_bᵀ) − 1)/2)` (rad).
pub fn rotation_error(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (((a * b.transpose()).trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
}
