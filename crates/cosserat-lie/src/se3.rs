//! The rigid-motion group SE(3) and its Lie algebra se(3).
//!
//! Poses are [`nalgebra::IsometryMatrix3`] (rotation matrix + translation). A twist
//! `ξ = (ω, v)` has the matrix form `ξ̂ = [[ω̂, v], [0, 0]]`.
//!
//! With `Q`-free closed forms (Park & Chung; Selig, *Geometric Fundamentals of Robotics*):
//! `exp(ξ̂) = (exp(ω̂), J_l(ω) v)` and `log(R, p) = (ω, J_l⁻¹(ω) p)` with `ω = log R`,
//! where `J_l` is the SO(3) left Jacobian of [`crate::so3`].
//!
//! Six-vector and 6×6 forms are **linear first**, `[v; ω]`:
//! `Ad_T = [[R, p̂R], [0, R]]`, `ad_ξ = [[ω̂, v̂], [0, ω̂]]`.

use crate::so3;
use nalgebra::{IsometryMatrix3, Matrix3, Matrix4, Matrix6, Translation3, Vector3, Vector6};

/// A twist (element of se(3)), angular part ω and linear part v, in whatever frame its owner names.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Twist {
    /// Angular part ω (rad per unit parameter).
    pub angular: Vector3<f64>,
    /// Linear part v (m per unit parameter).
    pub linear: Vector3<f64>,
}

impl Twist {
    /// A twist from its angular and linear parts.
    pub fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        Self { angular, linear }
    }

    /// The 6-vector `[v; ω]` (linear first, as in `CONVENTIONS.md`).
    pub fn to_linear_first(&self) -> Vector6<f64> {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// The twist of a linear-first 6-vector `[v; ω]`.
    pub fn from_linear_first(x: &Vector6<f64>) -> Self {
        Self {
            linear: Vector3::new(x[0], x[1], x[2]),
            angular: Vector3::new(x[3], x[4], x[5]),
        }
    }

    /// `ξ̂ = [[ω̂, v], [0, 0]]`.
    pub fn hat(&self) -> Matrix4<f64> {
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&so3::hat(&self.angular));
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.linear);
        m
    }

    /// `(ξ̂)^∨` for a 4×4 matrix of the form `[[ω̂, v], [0, 0]]` (skew part taken for ω).
    pub fn vee(m: &Matrix4<f64>) -> Self {
        let w: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        Self {
            angular: so3::vee(&w),
            linear: m.fixed_view::<3, 1>(0, 3).into_owned(),
        }
    }

    /// The Lie bracket `[self, other] = ad_self(other) = (ω₁ × ω₂, ω₁ × v₂ − ω₂ × v₁)`,
    /// equal to the matrix commutator `ξ̂₁ ξ̂₂ − ξ̂₂ ξ̂₁`.
    pub fn bracket(&self, other: &Twist) -> Twist {
        Twist {
            angular: self.angular.cross(&other.angular),
            linear: self.angular.cross(&other.linear) - other.angular.cross(&self.linear),
        }
    }

    /// `ad_ξ` as a 6×6 matrix on linear-first vectors: `[[ω̂, v̂], [0, ω̂]]`.
    pub fn ad_matrix(&self) -> Matrix6<f64> {
        let w = so3::hat(&self.angular);
        let v = so3::hat(&self.linear);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&v);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
        m
    }

    /// Scales both parts.
    pub fn scale(&self, k: f64) -> Twist {
        Twist {
            angular: self.angular * k,
            linear: self.linear * k,
        }
    }
}

impl std::ops::Add for Twist {
    type Output = Twist;
    fn add(self, o: Twist) -> Twist {
        Twist {
            angular: self.angular + o.angular,
            linear: self.linear + o.linear,
        }
    }
}

impl std::ops::Sub for Twist {
    type Output = Twist;
    fn sub(self, o: Twist) -> Twist {
        Twist {
            angular: self.angular - o.angular,
            linear: self.linear - o.linear,
        }
    }
}

/// The exponential se(3) → SE(3): `exp(ξ̂) = (exp(ω̂), J_l(ω) v)`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat_lie::{se3, Twist};
/// use nalgebra::Vector3;
/// // A unit-speed arc of curvature 2 about x, travelled for 0.5: the rod's constant-curvature step.
/// let t = se3::exp(&Twist::new(Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.5)));
/// assert_relative_eq!(t.translation.vector, Vector3::new(0.0, -(1.0 - 1f64.cos()) / 2.0, 1f64.sin() / 2.0), epsilon = 1e-15);
/// ```
pub fn exp(xi: &Twist) -> IsometryMatrix3<f64> {
    let r = so3::exp(&xi.angular);
    let p = so3::left_jacobian(&xi.angular) * xi.linear;
    IsometryMatrix3::from_parts(Translation3::from(p), r)
}

/// The logarithm SE(3) → se(3), inverse of [`exp`] for rotation angles below π.
pub fn log(t: &IsometryMatrix3<f64>) -> Twist {
    let w = so3::log(&t.rotation);
    Twist {
        angular: w,
        linear: so3::left_jacobian_inverse(&w) * t.translation.vector,
    }
}

/// `Ad_T` as a 6×6 matrix on linear-first twists: `[[R, p̂R], [0, R]]`, so that
/// `(T ξ̂ T⁻¹)^∨ = Ad_T ξ`.
pub fn adjoint_matrix(t: &IsometryMatrix3<f64>) -> Matrix6<f64> {
    let r = t.rotation.matrix();
    let pr = so3::hat(&t.translation.vector) * r;
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&pr);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    m
}

/// `Ad_T ξ` without forming the matrix: `(R ω, R v + p × R ω)`.
pub fn adjoint_act(t: &IsometryMatrix3<f64>, xi: &Twist) -> Twist {
    let w = t.rotation * xi.angular;
    Twist {
        angular: w,
        linear: t.rotation * xi.linear + t.translation.vector.cross(&w),
    }
}

/// The 4×4 homogeneous matrix of a pose.
pub fn to_homogeneous(t: &IsometryMatrix3<f64>) -> Matrix4<f64> {
    t.to_homogeneous()
}

/// Below this angle (rad) the coefficients of [`left_jacobian_q`] use their Taylor series; the
/// closed forms lose up to `ε/θ⁴` to cancellation, which is still below 1e-12 here.
pub const Q_TAYLOR_ANGLE: f64 = 0.5;

/// The three coefficients of the Q matrix (Barfoot & Furgale 2014, eq. 102), as functions of
/// `x = θ²`:
///
/// * `c₁ = (θ − sin θ)/θ³ = Σ_k (−1)^k x^k / (2k + 3)!`,
/// * `c₂ = (θ² + 2 cos θ − 2)/(2θ⁴) = Σ_k (−1)^k x^k / (2k + 4)!`,
/// * `c₃ = (2θ − 3 sin θ + θ cos θ)/(2θ⁵) = Σ_k (−1)^k (k + 1) x^k / (2k + 5)!`.
///
/// Below [`Q_TAYLOR_ANGLE`] the series are summed until the next term is below 1e-18 of the
/// first (at most 9 terms at the switch).
fn q_coefficients(theta_sq: f64) -> (f64, f64, f64) {
    if theta_sq < Q_TAYLOR_ANGLE * Q_TAYLOR_ANGLE {
        let x = theta_sq;
        // t1 = x^k/(2k+3)!, t2 = x^k/(2k+4)!, t3 = x^k/(2k+5)!
        let (mut t1, mut t2, mut t3) = (1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0);
        let (mut c1, mut c2, mut c3) = (0.0, 0.0, 0.0);
        let mut sign = 1.0;
        for k in 0..12 {
            let kf = k as f64;
            c1 += sign * t1;
            c2 += sign * t2;
            c3 += sign * (kf + 1.0) * t3;
            if t1 < 1e-18 * (1.0 / 6.0) {
                break;
            }
            t1 *= x / ((2.0 * kf + 4.0) * (2.0 * kf + 5.0));
            t2 *= x / ((2.0 * kf + 5.0) * (2.0 * kf + 6.0));
            t3 *= x / ((2.0 * kf + 6.0) * (2.0 * kf + 7.0));
            sign = -sign;
        }
        (c1, c2, c3)
    } else {
        let t = theta_sq.sqrt();
        let (s, c) = t.sin_cos();
        let t4 = theta_sq * theta_sq;
        (
            (t - s) / (theta_sq * t),
            (theta_sq + 2.0 * c - 2.0) / (2.0 * t4),
            (2.0 * t - 3.0 * s + t * c) / (2.0 * t4 * t),
        )
    }
}

/// The upper-right block `Q(v, ω)` of the SE(3) left Jacobian (Barfoot & Furgale, "Associating
/// Uncertainty With Three-Dimensional Poses for Use in Estimation Problems", 2014, eq. 102):
///
/// `Q = ½ v̂ + c₁ (ω̂v̂ + v̂ω̂ + ω̂v̂ω̂) + c₂ (ω̂²v̂ + v̂ω̂² − 3 ω̂v̂ω̂) + c₃ (ω̂v̂ω̂² + ω̂²v̂ω̂)`
///
/// with `c₁ = (θ − sin θ)/θ³`, `c₂ = (θ² + 2 cos θ − 2)/(2θ⁴)`,
/// `c₃ = (2θ − 3 sin θ + θ cos θ)/(2θ⁵)`, `θ = ‖ω‖` (Taylor series below [`Q_TAYLOR_ANGLE`]).
/// It is the series `Σ_{n,m ≥ 0} ω̂ⁿ v̂ ω̂ᵐ / (n + m + 2)!`, hence linear in v.
pub fn left_jacobian_q(xi: &Twist) -> Matrix3<f64> {
    let (c1, c2, c3) = q_coefficients(xi.angular.norm_squared());
    let w = so3::hat(&xi.angular);
    let v = so3::hat(&xi.linear);
    let wv = w * v;
    let vw = v * w;
    let wvw = wv * w;
    let ww = w * w;
    v * 0.5 + (wv + vw + wvw) * c1 + (ww * v + vw * w - wvw * 3.0) * c2 + (wvw * w + w * wvw) * c3
}

/// The SE(3) left Jacobian on linear-first twists, `J_l(ξ) = [[J_l(ω), Q(v, ω)], [0, J_l(ω)]]`
/// (`J_l(ω)` the SO(3) left Jacobian, `Q` of [`left_jacobian_q`]):
/// `exp((ξ + δ)^) ≈ exp((J_l(ξ) δ)^) exp(ξ̂)` to first order in δ.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat_lie::{se3, Twist};
/// use nalgebra::{Matrix6, Vector3};
/// // At ξ = 0 it is the identity; for a pure translation it is the identity too.
/// assert_relative_eq!(se3::left_jacobian(&Twist::default()), Matrix6::identity());
/// let t = Twist::new(Vector3::zeros(), Vector3::new(0.3, -0.2, 0.1));
/// let j = se3::left_jacobian(&t);
/// assert_relative_eq!(j.fixed_view::<3, 3>(0, 3).into_owned(), cosserat_lie::so3::hat(&t.linear) * 0.5);
/// ```
pub fn left_jacobian(xi: &Twist) -> Matrix6<f64> {
    let j = so3::left_jacobian(&xi.angular);
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&j);
    m.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&left_jacobian_q(xi));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
    m
}

/// The SE(3) right Jacobian on linear-first twists, `J_r(ξ) = J_l(−ξ)`:
/// `exp((ξ + δ)^) ≈ exp(ξ̂) exp((J_r(ξ) δ)^)` to first order in δ, i.e.
/// `d/dt exp(ξ̂(t)) = exp(ξ̂) (J_r(ξ) ξ')^`. Also `J_r(ξ) = Ad_{exp(−ξ)} J_l(ξ)`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat_lie::{se3, Twist};
/// use nalgebra::{Vector3, Vector6};
/// let xi = Twist::new(Vector3::new(0.4, -1.1, 0.7), Vector3::new(0.2, 0.05, -0.3));
/// let d = Vector6::new(1.0, -2.0, 0.5, 0.3, 0.1, -0.4) * 1e-7;
/// let lhs = se3::exp(&(xi + Twist::from_linear_first(&d)));
/// let rhs = se3::exp(&xi) * se3::exp(&Twist::from_linear_first(&(se3::right_jacobian(&xi) * d)));
/// assert_relative_eq!(lhs.to_homogeneous(), rhs.to_homogeneous(), epsilon = 1e-13);
/// ```
pub fn right_jacobian(xi: &Twist) -> Matrix6<f64> {
    left_jacobian(&xi.scale(-1.0))
}
