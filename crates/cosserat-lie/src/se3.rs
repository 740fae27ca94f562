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
