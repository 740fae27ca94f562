//! Group axioms and derivative identities for SO(3) and SE(3), on samples near 0, mid-range and
//! near ±π (where the closed forms need their special branches).

use approx::assert_relative_eq;
use cosserat_lie::{Twist, se3, so3};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Rotation vectors at the angles that stress each branch: tiny, at the Taylor switch, mid-range,
/// and within 1e-6 of π.
fn sample_rotations() -> Vec<Vector3<f64>> {
    let axes = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.3, -0.5, 0.8).normalize(),
        Vector3::new(-0.9, 0.1, 0.4).normalize(),
    ];
    let angles = [
        0.0,
        1e-12,
        1e-7,
        3e-3,
        so3::TAYLOR_ANGLE * 0.999,
        so3::TAYLOR_ANGLE * 1.001,
        0.5,
        1.7,
        2.9,
        PI - 1e-3,
        PI - 1e-6,
    ];
    axes.iter()
        .flat_map(|a| angles.iter().map(move |t| a * *t))
        .collect()
}

#[test]
fn hat_vee_roundtrip_and_cross_product() {
    for w in sample_rotations() {
        assert_eq!(so3::vee(&so3::hat(&w)), w);
        let x = Vector3::new(0.2, 0.7, -1.1);
        assert_relative_eq!(so3::hat(&w) * x, w.cross(&x), epsilon = 1e-15);
    }
}

#[test]
fn exp_is_a_rotation_and_log_inverts_it() {
    for w in sample_rotations() {
        let r = so3::exp_matrix(&w);
        assert_relative_eq!(r.transpose() * r, Matrix3::identity(), epsilon = 1e-14);
        assert_relative_eq!(r.determinant(), 1.0, epsilon = 1e-14);
        let back = so3::log(&so3::exp(&w));
        assert_relative_eq!(back, w, epsilon = 1e-9 * (1.0 + w.norm()));
        // exp(log(R)) = R as well.
        assert_relative_eq!(so3::exp_matrix(&back), r, epsilon = 1e-14);
    }
}

#[test]
fn log_is_accurate_near_pi_where_the_trace_formula_is_not() {
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let w = axis * (PI - 1e-8);
    let back = so3::log(&so3::exp(&w));
    assert_relative_eq!(back, w, epsilon = 1e-7);
    // Exactly π: either sign of the axis is a valid logarithm.
    let w = axis * PI;
    let back = so3::log(&so3::exp(&w));
    assert_relative_eq!(back.norm(), PI, epsilon = 1e-12);
    assert_relative_eq!(back.cross(&axis).norm(), 0.0, epsilon = 1e-7);
}

#[test]
fn exp_is_a_one_parameter_group_homomorphism() {
    for w in sample_rotations() {
        let a = so3::exp_matrix(&(w * 0.3));
        let b = so3::exp_matrix(&(w * 0.7));
        assert_relative_eq!(a * b, so3::exp_matrix(&w), epsilon = 1e-14);
        assert_relative_eq!(
            so3::exp_matrix(&-w),
            so3::exp_matrix(&w).transpose(),
            epsilon = 1e-15
        );
    }
}

#[test]
fn jacobians_match_finite_differences_of_exp() {
    let h = 1e-6;
    for w in sample_rotations() {
        let r = so3::exp_matrix(&w);
        let jr = so3::right_jacobian(&w);
        let jl = so3::left_jacobian(&w);
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let rp = so3::exp_matrix(&(w + e));
            let rm = so3::exp_matrix(&(w - e));
            let dr = (rp - rm) / (2.0 * h);
            // dR = R (J_r e_k)^ = (J_l e_k)^ R
            assert_relative_eq!(
                so3::vee(&(r.transpose() * dr)),
                jr.column(k).into_owned(),
                epsilon = 1e-8
            );
            assert_relative_eq!(
                so3::vee(&(dr * r.transpose())),
                jl.column(k).into_owned(),
                epsilon = 1e-8
            );
        }
    }
}

#[test]
fn inverse_jacobians_invert() {
    for w in sample_rotations() {
        let eps = if w.norm() > 3.0 { 1e-8 } else { 1e-12 };
        assert_relative_eq!(
            so3::right_jacobian(&w) * so3::right_jacobian_inverse(&w),
            Matrix3::identity(),
            epsilon = eps
        );
        assert_relative_eq!(
            so3::left_jacobian(&w) * so3::left_jacobian_inverse(&w),
            Matrix3::identity(),
            epsilon = eps
        );
    }
}

fn sample_twists() -> Vec<Twist> {
    sample_rotations()
        .into_iter()
        .enumerate()
        .map(|(i, w)| Twist::new(w, Vector3::new(0.1 * i as f64, -0.3, 0.05 * i as f64 - 0.4)))
        .collect()
}

#[test]
fn se3_exp_log_roundtrip_and_matrix_exponential() {
    for xi in sample_twists() {
        let t = se3::exp(&xi);
        let back = se3::log(&t);
        assert_relative_eq!(back.angular, xi.angular, epsilon = 1e-9);
        assert_relative_eq!(back.linear, xi.linear, epsilon = 1e-7);
        // Against the series of the 4×4 matrix exponential.
        let m = xi.hat();
        let mut term = nalgebra::Matrix4::identity();
        let mut sum = term;
        for k in 1..60 {
            term = term * m / k as f64;
            sum += term;
        }
        assert_relative_eq!(t.to_homogeneous(), sum, epsilon = 1e-12);
    }
}

#[test]
fn se3_composition_inverse_and_adjoint() {
    let twists = sample_twists();
    for pair in twists.windows(2) {
        let a = se3::exp(&pair[0]);
        let b = se3::exp(&pair[1]);
        // Associativity with a third element and the inverse axiom.
        let c = se3::exp(&pair[0].scale(0.5));
        assert_relative_eq!(
            ((a * b) * c).to_homogeneous(),
            (a * (b * c)).to_homogeneous(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            (a * a.inverse()).to_homogeneous(),
            nalgebra::Matrix4::identity(),
            epsilon = 1e-14
        );
        // Ad_T ξ = (T ξ̂ T⁻¹)^∨, in matrix and in direct form.
        let xi = pair[1];
        let conj = a.to_homogeneous() * xi.hat() * a.inverse().to_homogeneous();
        let want = Twist::vee(&conj);
        let got = se3::adjoint_act(&a, &xi);
        assert_relative_eq!(got.angular, want.angular, epsilon = 1e-12);
        assert_relative_eq!(got.linear, want.linear, epsilon = 1e-12);
        assert_relative_eq!(
            se3::adjoint_matrix(&a) * xi.to_linear_first(),
            want.to_linear_first(),
            epsilon = 1e-12
        );
        // Ad is a homomorphism: Ad_{ab} = Ad_a Ad_b.
        assert_relative_eq!(
            se3::adjoint_matrix(&(a * b)),
            se3::adjoint_matrix(&a) * se3::adjoint_matrix(&b),
            epsilon = 1e-12
        );
        // ad_ξ ζ = [ξ̂, ζ̂]^∨, in matrix and bracket form.
        let (x, y) = (pair[0], pair[1]);
        let comm = x.hat() * y.hat() - y.hat() * x.hat();
        let want = Twist::vee(&comm);
        assert_relative_eq!(
            x.bracket(&y).to_linear_first(),
            want.to_linear_first(),
            epsilon = 1e-14
        );
        assert_relative_eq!(
            x.ad_matrix() * y.to_linear_first(),
            want.to_linear_first(),
            epsilon = 1e-14
        );
    }
}
