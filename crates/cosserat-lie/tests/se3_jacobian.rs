//! The SE(3) left and right Jacobians against central finite differences of the exponential,
//! near 0 (the Taylor branch of Q and its switch), mid-range and near π.

use cosserat_lie::{Twist, se3, so3};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use std::f64::consts::PI;

fn samples() -> Vec<Twist> {
    let axes = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.3, -0.5, 0.8).normalize(),
        Vector3::new(-0.9, 0.1, 0.4).normalize(),
    ];
    let linear = [
        Vector3::new(0.2, -0.7, 0.4),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(-1.3, 0.5, 0.9),
    ];
    let angles = [
        0.0,
        1e-9,
        1e-4,
        3e-2,
        se3::Q_TAYLOR_ANGLE * 0.999,
        se3::Q_TAYLOR_ANGLE * 1.001,
        1.2,
        2.4,
        PI - 1e-3,
        PI - 1e-5,
    ];
    let mut out = Vec::new();
    for (a, v) in axes.iter().zip(linear.iter()) {
        for t in angles {
            out.push(Twist::new(a * t, *v));
        }
    }
    out
}

/// `log(exp(ξ)⁻¹ exp(ξ + h e_i))/h` by central differences (the right Jacobian's column i) and
/// `log(exp(ξ + h e_i) exp(ξ)⁻¹)/h` (the left Jacobian's).
fn fd_jacobians(xi: &Twist) -> (Matrix6<f64>, Matrix6<f64>) {
    let h = 1e-6;
    let t0 = se3::exp(xi);
    let t0_inv = t0.inverse();
    let (mut jr, mut jl) = (Matrix6::zeros(), Matrix6::zeros());
    for i in 0..6 {
        let mut d = Vector6::zeros();
        d[i] = h;
        let tp = se3::exp(&(*xi + Twist::from_linear_first(&d)));
        let tm = se3::exp(&(*xi - Twist::from_linear_first(&d)));
        let r = (se3::log(&(t0_inv * tp)).to_linear_first()
            - se3::log(&(t0_inv * tm)).to_linear_first())
            / (2.0 * h);
        let l = (se3::log(&(tp * t0_inv)).to_linear_first()
            - se3::log(&(tm * t0_inv)).to_linear_first())
            / (2.0 * h);
        jr.set_column(i, &r);
        jl.set_column(i, &l);
    }
    (jr, jl)
}

#[test]
fn right_and_left_jacobians_match_finite_differences() {
    for xi in samples() {
        let (fr, fl) = fd_jacobians(&xi);
        let (jr, jl) = (se3::right_jacobian(&xi), se3::left_jacobian(&xi));
        let scale = 1.0 + jr.norm();
        assert!(
            (fr - jr).norm() < 1e-8 * scale,
            "J_r at {xi:?}: error {:.2e}",
            (fr - jr).norm()
        );
        assert!(
            (fl - jl).norm() < 1e-8 * scale,
            "J_l at {xi:?}: error {:.2e}",
            (fl - jl).norm()
        );
    }
}

#[test]
fn right_jacobian_is_adjoint_of_left() {
    for xi in samples() {
        let ad = se3::adjoint_matrix(&se3::exp(&xi.scale(-1.0)));
        let diff = se3::right_jacobian(&xi) - ad * se3::left_jacobian(&xi);
        assert!(diff.norm() < 1e-13 * (1.0 + xi.linear.norm()), "{xi:?}");
    }
}

/// Q is the double series `Σ ω̂ⁿ v̂ ω̂ᵐ / (n + m + 2)!`; summed directly it checks the closed form
/// and the Taylor branch on both sides of the switch to near round-off.
#[test]
fn q_matches_its_defining_series() {
    for xi in samples() {
        if xi.angular.norm() > 1.5 {
            continue;
        }
        let w = so3::hat(&xi.angular);
        let v = so3::hat(&xi.linear);
        let mut q = Matrix3::<f64>::zeros();
        let mut fact = [1.0f64; 40];
        for k in 1..40 {
            fact[k] = fact[k - 1] * k as f64;
        }
        let mut wn = Matrix3::<f64>::identity();
        for n in 0..30 {
            let mut wm = Matrix3::<f64>::identity();
            for m in 0..30 - n {
                q += wn * v * wm / fact[n + m + 2];
                wm *= w;
            }
            wn *= w;
        }
        let got = se3::left_jacobian_q(&xi);
        assert!(
            (got - q).norm() < 1e-14 * (1.0 + q.norm()),
            "{xi:?}: {:.2e}",
            (got - q).norm()
        );
    }
}

#[test]
fn jacobians_at_zero_rotation_are_exact() {
    let xi = Twist::new(Vector3::zeros(), Vector3::new(0.3, -0.2, 0.1));
    let jl = se3::left_jacobian(&xi);
    let mut expected = Matrix6::identity();
    expected
        .fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(so3::hat(&xi.linear) * 0.5));
    assert!((jl - expected).norm() < 1e-16);
}
