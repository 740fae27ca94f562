//! The rotation group SO(3) and its Lie algebra so(3) ≅ ℝ³.
//!
//! For θ ∈ ℝ³ with angle θ = ‖θ‖ the closed forms used here are
//!
//! * exp:  `R = I + a(θ) θ̂ + b(θ) θ̂²` (Rodrigues) with `a = sin θ / θ`, `b = (1 − cos θ)/θ²`;
//! * left Jacobian (`dexp_θ`): `J_l(θ) = I + b(θ) θ̂ + c(θ) θ̂²` with `c = (θ − sin θ)/θ³`;
//! * right Jacobian (`dexp_{−θ}`): `J_r(θ) = J_l(−θ) = I − b θ̂ + c θ̂²`;
//! * their inverses: `J_l⁻¹(θ) = I − ½ θ̂ + d(θ) θ̂²`, `J_r⁻¹(θ) = I + ½ θ̂ + d(θ) θ̂²`
//!   with `d = 1/θ² − cot(θ/2)/(2θ)`.
//!
//! The Jacobians say how the exponential responds to a change of its argument:
//! `d/dt exp(θ̂(t)) = (J_l(θ) θ')^ exp(θ̂) = exp(θ̂) (J_r(θ) θ')^`.
//! So a body-frame angular rate ω (`R' = R ω̂`) of `R = R₀ exp(θ̂)` satisfies `θ' = J_r⁻¹(θ) ω`.
//!
//! Each coefficient switches to its Taylor series below [`TAYLOR_ANGLE`], where the closed form
//! loses digits to cancellation; the series are truncated where the next term is below 1e-17.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Below this angle (rad) the coefficient functions use their Taylor series.
pub const TAYLOR_ANGLE: f64 = 1e-2;

/// `θ̂`: the skew-symmetric matrix with `θ̂ x = θ × x`.
///
/// # Example
/// ```
/// use cosserat_lie::so3;
/// use nalgebra::Vector3;
/// let (a, b) = (Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 4.0));
/// assert_eq!(so3::hat(&a) * b, a.cross(&b));
/// ```
#[inline]
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `M^∨`: the vector of the skew-symmetric part of `M` (exact inverse of [`hat`] on so(3)).
///
/// # Example
/// ```
/// use cosserat_lie::so3;
/// use nalgebra::Vector3;
/// let w = Vector3::new(0.1, -0.2, 0.3);
/// assert_eq!(so3::vee(&so3::hat(&w)), w);
/// ```
#[inline]
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// The Rodrigues coefficients `(a, b) = (sin θ / θ, (1 − cos θ)/θ²)` for `θ² = theta_sq`.
#[inline]
fn coeff_ab(theta_sq: f64) -> (f64, f64) {
    if theta_sq < TAYLOR_ANGLE * TAYLOR_ANGLE {
        let t2 = theta_sq;
        (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)),
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)),
        )
    } else {
        let theta = theta_sq.sqrt();
        (theta.sin() / theta, (1.0 - theta.cos()) / theta_sq)
    }
}

/// `c(θ) = (θ − sin θ)/θ³`.
#[inline]
fn coeff_c(theta_sq: f64) -> f64 {
    if theta_sq < TAYLOR_ANGLE * TAYLOR_ANGLE {
        let t2 = theta_sq;
        1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))
    } else {
        let theta = theta_sq.sqrt();
        (theta - theta.sin()) / (theta_sq * theta)
    }
}

/// `d(θ) = 1/θ² − cot(θ/2)/(2θ)` (coefficient of θ̂² in the inverse Jacobians).
#[inline]
fn coeff_d(theta_sq: f64) -> f64 {
    if theta_sq < TAYLOR_ANGLE * TAYLOR_ANGLE {
        let t2 = theta_sq;
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        let theta = theta_sq.sqrt();
        let half = 0.5 * theta;
        1.0 / theta_sq - half.cos() / (half.sin() * 2.0 * theta)
    }
}

/// The exponential map so(3) → SO(3), `exp(θ̂)` (Rodrigues' formula).
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat_lie::so3;
/// use nalgebra::Vector3;
/// let r = so3::exp(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
/// assert_relative_eq!(r * Vector3::x(), Vector3::y(), epsilon = 1e-15);
/// ```
#[inline]
pub fn exp(w: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(exp_matrix(w))
}

/// [`exp`] as a plain matrix (the form the solvers' inner loops use).
#[inline]
pub fn exp_matrix(w: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b) = coeff_ab(w.norm_squared());
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// The logarithm SO(3) → so(3): the θ with `exp(θ̂) = R` and `‖θ‖ ≤ π`.
///
/// Computed through the unit quaternion `(w, v)` of `R` (Shepperd's method inside nalgebra), as
/// `θ = 2 atan2(‖v‖, w) v/‖v‖` with `w ≥ 0`; this is accurate near 0 (Taylor branch of
/// `atan(x)/x`) and near π, where the trace formula `acos((tr R − 1)/2)` loses half its digits.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat_lie::so3;
/// use nalgebra::Vector3;
/// let w = Vector3::new(3.0, 0.5, -0.7).normalize() * (std::f64::consts::PI - 1e-9);
/// assert_relative_eq!(so3::log(&so3::exp(&w)), w, epsilon = 1e-12);
/// ```
pub fn log(r: &Rotation3<f64>) -> Vector3<f64> {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(r);
    let (mut w, mut v) = (q.w, q.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let x = v.norm();
    // factor = 2 atan2(x, w) / x
    let factor = if x < 1e-4 * w {
        let y2 = (x / w) * (x / w);
        2.0 / w * (1.0 - y2 / 3.0 + y2 * y2 / 5.0)
    } else {
        2.0 * x.atan2(w) / x
    };
    v * factor
}

/// Left Jacobian `J_l(θ) = dexp_θ`.
pub fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let (_, b) = coeff_ab(t2);
    let c = coeff_c(t2);
    let k = hat(w);
    Matrix3::identity() + k * b + k * k * c
}

/// Right Jacobian `J_r(θ) = J_l(−θ) = dexp_{−θ}`: `exp(θ̂ + δ̂) ≈ exp(θ̂) exp((J_r δ)^)`.
pub fn right_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    left_jacobian(&-w)
}

/// Inverse left Jacobian `J_l⁻¹(θ) = dexp_θ⁻¹`, valid for `‖θ‖ < 2π`.
pub fn left_jacobian_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
    let d = coeff_d(w.norm_squared());
    let k = hat(w);
    Matrix3::identity() - k * 0.5 + k * k * d
}

/// Inverse right Jacobian `J_r⁻¹(θ) = dexp_{−θ}⁻¹`, valid for `‖θ‖ < 2π`.
pub fn right_jacobian_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
    left_jacobian_inverse(&-w)
}
