//! The planar large-deflection cantilever under a world-fixed tip force: the elastica, solved in
//! closed form by elliptic integrals (Bisshopp & Drucker 1945; Howell & Midha 1995, ref. \[40\] of
//! the collocation paper, which uses it for the validation of its Fig. 4(a)).
//!
//! # Set-up and signs (`CONVENTIONS.md`)
//! The rod is straight along +z at the clamped base (s = 0, identity base pose), of length `L` and
//! bending stiffness `EI`, inextensible and unshearable. A tip force of fixed world direction
//! `f = P (0, sin φ, cos φ)` acts in the y–z plane; `φ` is the **force angle**, measured from +z
//! toward +y (so `φ = atan2(f_y, f_z)`, and the paper's `f_z / f_y = 0.1` is
//! `φ = atan2(1, 0.1) ≈ 84.29°`). The centreline stays in the y–z plane with tangent
//! `p' = R e₃ = (0, sin θ, cos θ)`, `θ(s)` measured the same way, so the material frame is the
//! rotation about the world x axis by **−θ**: `R(s) = Rx(−θ(s))`, body curvature
//! `u = (−θ', 0, 0)` (from `R' = R û`). A force toward +y (0 < φ < π) bends the tip toward +y
//! (θ > 0), i.e. the tip frame is turned by a *negative* angle about +x.
//!
//! # Equations
//! With `n = f` constant and `m = R K u = −EI θ' e_x`, the moment balance `m' + p' × n = 0` gives
//!
//! `EI θ'' = P sin(θ − φ)`, `θ(0) = 0`, `θ'(L) = 0` (free tip, no tip moment).
//!
//! Its first integral is `EI θ'² / 2 = P [cos(θ₀ − φ) − cos(θ − φ)]` with the tip angle
//! `θ₀ = θ(L)`. On the inflection-free branch (`0 < θ₀ < φ < π`: θ rises monotonically toward the
//! force direction) the substitution `η = π − φ + θ`, `sin(η/2) = k sin γ` gives, with
//! `λ = P/EI` and the parameter
//!
//! `m = k² = cos²((φ − θ₀)/2)`, `sin γ₁ = cos(φ/2) / k` (base), `γ = π/2` (tip):
//!
//! * `√λ L = K(m) − F(γ₁ | m)`;
//! * tip position along the force direction `d = (sin φ, cos φ)`:
//!   `a = −[2 (E(m) − E(γ₁|m)) − (K(m) − F(γ₁|m))] / √λ`;
//! * and along `e = (cos φ, −sin φ)` (d turned by −90°): `b = −2 k cos γ₁ / √λ`.
//!
//! The differences `K − F(γ₁)` and `E − E(γ₁)` cancel badly for small loads (`γ₁ → π/2`), so they
//! are evaluated by the addition theorems (DLMF 19.11.1–19.11.2 with ψ = π/2): with
//! `tan γ₂ = cot γ₁ / k'`, `k' = √(1 − m) = sin((φ − θ₀)/2)`,
//! `K − F(γ₁) = F(γ₂)` and `E − E(γ₁) = E(γ₂) − m sin γ₁ sin γ₂`. Using
//! `k cos γ₁ = √(sin(φ − θ₀/2) sin(θ₀/2))` and `m sin γ₁ = k cos(φ/2)`, everything is free of
//! cancellation:
//!
//! `P = EI F(γ₂|m)² / L²`, `a = L [1 − 2 (E(γ₂|m) − k cos(φ/2) sin γ₂) / F(γ₂|m)]`,
//! `b = −2 L k cos γ₁ / F(γ₂|m)`, `θ'(0) = 2 k cos γ₁ F(γ₂|m) / L`.
//!
//! For large loads θ₀ → φ and `m → 1`; the integrals are then evaluated in Carlson's form from
//! `sin γ₂`, `cos γ₂` and `1 − m = k'²` directly (never from `m`), and the inverse map bisects on
//! `δ = φ − θ₀` rather than θ₀, so that loads up to `P L² / EI ≈ 7·10⁴` keep full accuracy.
//!
//! Negative force angles are the mirror image `y → −y` (θ₀ and φ change sign together).
//!
//! # The shape
//! Between base and tip the same substitution gives, for `γ ∈ [γ₁, π/2]`,
//! `s = (F(γ|m) − F(γ₁|m)) / √λ`, `θ = φ − 2 atan2(Δ(γ), k sin γ)` with
//! `Δ(γ) = √(cos²γ + k'² sin²γ)` (that is, `sin(η/2) = k sin γ`), and the position
//! `a(γ) = −[2 (E(γ|m) − E(γ₁|m)) − (F(γ|m) − F(γ₁|m))] / √λ` along d,
//! `b(γ) = −2 k (cos γ₁ − cos γ) / √λ` along e. [`ElasticaSolution::world_from_body`] finds the γ of
//! an arc length `s` by bisection (`s(γ)` is increasing with a bounded slope) and evaluates these.
//! Its absolute position error grows like `ε L / √(P L² / EI)` for vanishing loads (the
//! differences cancel); the tip formulas above do not have this limitation.
//!
//! # Example: the collocation paper's Fig. 4(a)
//! ```
//! use cosserat::reference::cantilever::{force_angle, ElasticaCantilever};
//! let ei = 70e9 * std::f64::consts::PI * (1e-3f64).powi(4) / 4.0; // E = 70 GPa, Ø 2 mm
//! let beam = ElasticaCantilever::new(0.2, ei)?;
//! let phi = force_angle(1.0, 0.1)?; // f_z / f_y = 0.1
//! let sol = beam.with_tip_angle(20f64.to_radians(), phi)?;
//! let f = sol.force();
//! // the paper prints f = [0, 1.04, 0.104] N
//! assert!((f.y - 1.04).abs() < 0.005 && (f.z - 0.104).abs() < 0.0005 && f.x == 0.0);
//! // and back: the force gives the tip angle again
//! let back = beam.with_tip_force(&f)?;
//! assert!((back.tip_angle() - 20f64.to_radians()).abs() < 1e-12);
//! # Ok::<(), cosserat::ModelError>(())
//! ```

use super::elliptic::first_and_second_kind_complementary as legendre_fe;
use crate::rod::positive;
use crate::{ModelError, Rod, Wrench};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};
use std::f64::consts::PI;

/// The force angle `φ = atan2(f_y, f_z)` of a tip force in the y–z plane: the angle from +z toward
/// +y of the force direction (rad, in `(−π, π]`).
///
/// # Errors
/// [`ModelError::InvalidParameter`] if a component is not finite or both are zero.
///
/// # Example
/// ```
/// use cosserat::reference::cantilever::force_angle;
/// assert!((force_angle(1.0, 0.0)? - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// # Ok::<(), cosserat::ModelError>(())
/// ```
pub fn force_angle(f_y: f64, f_z: f64) -> Result<f64, ModelError> {
    for (name, v) in [("f_y", f_y), ("f_z", f_z)] {
        if !v.is_finite() {
            return Err(ModelError::InvalidParameter {
                name,
                value: v,
                requirement: "finite",
            });
        }
    }
    if f_y == 0.0 && f_z == 0.0 {
        return Err(ModelError::InvalidParameter {
            name: "‖(f_y, f_z)‖",
            value: 0.0,
            requirement: "> 0 (a zero force has no direction)",
        });
    }
    Ok(f_y.atan2(f_z))
}

/// A clamped–free planar cantilever of length `L` and bending stiffness `EI`, straight along +z at
/// the base, loaded by a world-fixed tip force in the y–z plane (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticaCantilever {
    length: f64,
    bending_stiffness: f64,
}

/// The closed-form elastica for one load: tip angle, force and tip pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticaSolution {
    length: f64,
    bending_stiffness: f64,
    tip_angle: f64,
    force_angle: f64,
    force_magnitude: f64,
    parameter: f64,
    /// `k' = sin((φ − θ₀)/2)`, kept apart from `m` for accuracy near `m = 1`.
    k_prime: f64,
    tip_position: Vector3<f64>,
    base_curvature_rate: f64,
    /// `√λ = √(P/EI)` (1/m).
    sqrt_lambda: f64,
    /// `k cos γ₁` at the base (see the module docs).
    k_cos_g1: f64,
}

/// The cancellation-free pieces of the closed form for `0 < θ₀ < φ < π` (see the module docs),
/// from `θ₀` and `δ = φ − θ₀` both, so that the smaller of the two keeps all its digits:
/// `k' = sin(δ/2)` for large loads, `sin(θ₀/2)` for small ones.
struct Pieces {
    /// `m = k² = cos²(δ/2)`.
    m: f64,
    /// `k' = sin(δ/2)`.
    k_prime: f64,
    /// `F(γ₂ | m) = √λ L`.
    f2: f64,
    /// `E(γ₂ | m)`.
    e2: f64,
    /// `sin γ₂`.
    sin_g2: f64,
    /// `k cos γ₁ = √(sin(φ − θ₀/2) sin(θ₀/2))`.
    k_cos_g1: f64,
    /// `k`.
    k: f64,
}

fn pieces(theta0: f64, delta: f64, phi: f64) -> Result<Pieces, ModelError> {
    let (k_prime, k) = (0.5 * delta).sin_cos();
    // φ − θ₀/2 = (φ + δ)/2.
    let k_cos_g1 = ((0.5 * (phi + delta)).sin() * (0.5 * theta0).sin())
        .max(0.0)
        .sqrt();
    // tan γ₂ = cot γ₁ / k' with cot γ₁ = k cos γ₁ / cos(φ/2).
    let (a, b) = (k_cos_g1, (0.5 * phi).cos() * k_prime);
    let h = a.hypot(b);
    let (sin_g2, cos_g2) = (a / h, b / h);
    let (f2, e2) = legendre_fe(sin_g2, cos_g2, k_prime * k_prime)?;
    Ok(Pieces {
        m: k * k,
        k_prime,
        f2,
        e2,
        sin_g2,
        k_cos_g1,
        k,
    })
}

impl ElasticaCantilever {
    /// A cantilever of length `L` (m) and bending stiffness `EI` (N·m²).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] unless both are finite and positive.
    pub fn new(length: f64, bending_stiffness: f64) -> Result<Self, ModelError> {
        positive("length", length)?;
        positive("bending_stiffness", bending_stiffness)?;
        Ok(Self {
            length,
            bending_stiffness,
        })
    }

    /// The cantilever of a [`Rod`]: its length and `EI = K_xx` (bending about the world x axis).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] if the rod has a precurvature or a distributed load, or a
    /// base pose other than the identity (the closed form assumes none of these).
    pub fn from_rod(rod: &Rod) -> Result<Self, ModelError> {
        require_plain_rod(rod)?;
        let base = rod.world_from_base();
        let offset = (base.rotation.matrix() - nalgebra::Matrix3::identity()).norm()
            + base.translation.vector.norm();
        if offset != 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "‖world_from_base − identity‖",
                value: offset,
                requirement: "zero: the elastica reference is stated in the world frame with the base at the origin",
            });
        }
        Self::new(rod.length(), rod.stiffness().x)
    }

    /// Length `L` (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Bending stiffness `EI` (N·m²).
    pub fn bending_stiffness(&self) -> f64 {
        self.bending_stiffness
    }

    /// The elastica whose tip tangent is turned by `tip_angle` θ₀ (rad, from +z toward +y) under a
    /// force of angle `force_angle` φ (rad, see [`force_angle`]); the force magnitude follows.
    ///
    /// `θ₀ = 0` is the unloaded rod (zero force). Otherwise θ₀ must have the sign of φ and
    /// `|θ₀| < |φ| < π` (the inflection-free branch: the tip turns toward, but never past, the
    /// force direction).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for non-finite angles, `|φ| ≥ π`, a tip angle outside
    /// the range above, or a tip angle within rounding of φ.
    pub fn with_tip_angle(
        &self,
        tip_angle: f64,
        force_angle: f64,
    ) -> Result<ElasticaSolution, ModelError> {
        check_force_angle(force_angle)?;
        if !tip_angle.is_finite() {
            return Err(ModelError::InvalidParameter {
                name: "tip_angle",
                value: tip_angle,
                requirement: "finite",
            });
        }
        if tip_angle == 0.0 {
            return Ok(self.straight(force_angle, 0.0));
        }
        let sign = force_angle.signum();
        let (theta0, phi) = (tip_angle * sign, force_angle * sign);
        if !(theta0 > 0.0 && theta0 < phi) {
            return Err(ModelError::InvalidParameter {
                name: "tip_angle",
                value: tip_angle,
                requirement: "of the sign of force_angle and smaller in magnitude (the inflection-free elastica)",
            });
        }
        let p = pieces(theta0, phi - theta0, phi).map_err(|_| ModelError::InvalidParameter {
            name: "tip_angle",
            value: tip_angle,
            requirement: "not within rounding of force_angle",
        })?;
        let force = self.bending_stiffness * (p.f2 / self.length).powi(2);
        Ok(self.assemble(theta0, phi, sign, force, &p))
    }

    /// The elastica under the world-frame tip force `force` = `(0, f_y, f_z)` (N): the tip angle is
    /// found by bisection on the monotone map `δ = φ − θ₀ ↦ F(γ₂ | m) = L √(P/EI)` over `(0, φ)`
    /// (bisecting δ rather than θ₀ resolves tip angles arbitrarily close to φ, i.e. large loads).
    ///
    /// A force along +z (tension) leaves the rod straight; so does a zero force.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for non-finite components, `f_x ≠ 0` (beyond 1e-12 ‖f‖),
    /// a purely compressive force along −z (buckling: no unique planar solution), or a load so
    /// large (`L² P / EI ≳ 7·10⁴`, where `1 − m < 1e-240` is beyond the elliptic-integral
    /// routines) or so small (`≲ 1e-300`) that the tip angle cannot be resolved.
    pub fn with_tip_force(&self, force: &Vector3<f64>) -> Result<ElasticaSolution, ModelError> {
        if let Some(v) = force.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::InvalidParameter {
                name: "tip force",
                value: *v,
                requirement: "finite",
            });
        }
        let magnitude = force.y.hypot(force.z);
        if force.x.abs() > 1e-12 * force.norm() {
            return Err(ModelError::InvalidParameter {
                name: "tip force f_x",
                value: force.x,
                requirement: "zero (the elastica lies in the y–z plane)",
            });
        }
        if magnitude == 0.0 {
            return Ok(self.straight(0.0, 0.0));
        }
        let phi_signed = force_angle(force.y, force.z)?;
        check_force_angle(phi_signed)?;
        if force.y == 0.0 {
            // φ = 0: pure tension, the straight rod.
            return Ok(self.straight(0.0, magnitude));
        }
        let sign = phi_signed.signum();
        let phi = phi_signed * sign;
        let target = self.length * (magnitude / self.bending_stiffness).sqrt();
        // F(γ₂ | m) rises from 0 (θ₀ → 0) to ∞ (δ = φ − θ₀ → 0, m → 1). Bisect on whichever of
        // θ₀ and δ is the smaller at the root, so that it is resolved to its own last bit (a
        // failed evaluation means that it underflowed).
        let half = phi * 0.5;
        let f2_at_half = pieces(half, phi - half, phi)?.f2;
        let small_load = f2_at_half >= target;
        let eval = |x: f64| {
            if small_load {
                pieces(x, phi - x, phi)
            } else {
                pieces(phi - x, x, phi)
            }
        };
        // With x = θ₀ (small loads) F grows with x; with x = δ it falls.
        let x_too_small = |x: f64| match eval(x) {
            Ok(p) => (p.f2 < target) == small_load,
            Err(_) => true,
        };
        let (mut lo, mut hi) = (0.0_f64, half);
        // Enough halvings to reach the smallest normal x and then all 53 bits of it.
        for _ in 0..1200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if x_too_small(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x = 0.5 * (lo + hi);
        let unresolved = ModelError::InvalidParameter {
            name: "‖tip force‖",
            value: magnitude,
            requirement: "within the resolvable range (about 1e-300 < L² P / EI < 7e4: beyond, 1 − m < 1e-240 and the elliptic integrals fail)",
        };
        let p = eval(x).map_err(|_| unresolved.clone())?;
        if (p.f2 - target).abs() > 1e-12 * target {
            return Err(unresolved);
        }
        let theta0 = if small_load { x } else { phi - x };
        Ok(self.assemble(theta0, phi, sign, magnitude, &p))
    }

    fn straight(&self, force_angle: f64, force_magnitude: f64) -> ElasticaSolution {
        ElasticaSolution {
            length: self.length,
            bending_stiffness: self.bending_stiffness,
            tip_angle: 0.0,
            force_angle,
            force_magnitude,
            parameter: (0.5 * force_angle).cos().powi(2),
            k_prime: (0.5 * force_angle).sin().abs(),
            tip_position: Vector3::new(0.0, 0.0, self.length),
            base_curvature_rate: 0.0,
            sqrt_lambda: 0.0,
            k_cos_g1: 0.0,
        }
    }

    /// Builds the solution for `0 < θ₀ < φ` and mirrors it for `sign < 0`.
    fn assemble(
        &self,
        theta0: f64,
        phi: f64,
        sign: f64,
        force: f64,
        p: &Pieces,
    ) -> ElasticaSolution {
        let l = self.length;
        let along = l * (1.0 - 2.0 * (p.e2 - p.k * (0.5 * phi).cos() * p.sin_g2) / p.f2);
        let across = -2.0 * l * p.k_cos_g1 / p.f2;
        let (s, c) = phi.sin_cos();
        let y = along * s + across * c;
        let z = along * c - across * s;
        ElasticaSolution {
            length: l,
            bending_stiffness: self.bending_stiffness,
            tip_angle: sign * theta0,
            force_angle: sign * phi,
            force_magnitude: force,
            parameter: p.m,
            k_prime: p.k_prime,
            tip_position: Vector3::new(0.0, sign * y, z),
            base_curvature_rate: sign * 2.0 * p.k_cos_g1 * p.f2 / l,
            sqrt_lambda: p.f2 / l,
            k_cos_g1: p.k_cos_g1,
        }
    }
}

fn check_force_angle(phi: f64) -> Result<(), ModelError> {
    if phi.is_finite() && phi.abs() < PI {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            name: "force_angle",
            value: phi,
            requirement: "finite and in (−π, π) (a force along −z buckles the rod: no unique planar solution)",
        })
    }
}

/// Checks that a rod has no precurvature, no distributed load and the identity base pose.
pub(crate) fn require_plain_rod(rod: &Rod) -> Result<(), ModelError> {
    let u = rod.precurvature().norm();
    if u != 0.0 {
        return Err(ModelError::InvalidParameter {
            name: "‖precurvature‖",
            value: u,
            requirement: "zero for this analytic reference",
        });
    }
    let f = rod.distributed_force().norm();
    if f != 0.0 {
        return Err(ModelError::InvalidParameter {
            name: "‖distributed_force‖",
            value: f,
            requirement: "zero for this analytic reference",
        });
    }
    Ok(())
}

impl ElasticaSolution {
    /// Tip angle θ₀ (rad): the rotation of the tip tangent from +z toward +y. The tip frame is
    /// turned by −θ₀ about the world x axis.
    pub fn tip_angle(&self) -> f64 {
        self.tip_angle
    }

    /// Force angle φ = atan2(f_y, f_z) (rad).
    pub fn force_angle(&self) -> f64 {
        self.force_angle
    }

    /// Force magnitude P (N).
    pub fn force_magnitude(&self) -> f64 {
        self.force_magnitude
    }

    /// The world-frame tip force `P (0, sin φ, cos φ)` (N).
    pub fn force(&self) -> Vector3<f64> {
        let (s, c) = self.force_angle.sin_cos();
        Vector3::new(0.0, s, c) * self.force_magnitude
    }

    /// The world-frame tip wrench `(f, 0)`: the load to hand a numerical solver.
    pub fn tip_wrench(&self) -> Wrench {
        Wrench::new(self.force(), Vector3::zeros())
    }

    /// The elliptic parameter `m = k² = cos²((φ − θ₀)/2)` of the solution.
    pub fn parameter(&self) -> f64 {
        self.parameter
    }

    /// The complementary parameter `1 − m = sin²((φ − θ₀)/2)`, accurate also where `m` rounds
    /// to 1.
    pub fn complementary_parameter(&self) -> f64 {
        self.k_prime * self.k_prime
    }

    /// The dimensionless load `P L² / EI`.
    pub fn load_index(&self) -> f64 {
        self.force_magnitude * self.length * self.length / self.bending_stiffness
    }

    /// World-frame tip position `(0, y, z)` (m).
    pub fn tip_position(&self) -> Vector3<f64> {
        self.tip_position
    }

    /// World-frame tip rotation `Rx(−θ₀)`.
    pub fn tip_rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), -self.tip_angle)
    }

    /// The tip pose `world_from_tip`.
    pub fn world_from_tip(&self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::from_parts(Translation3::from(self.tip_position), self.tip_rotation())
    }

    /// Body-frame curvature at the base, `u(0) = (−θ'(0), 0, 0)` (1/m), with
    /// `θ'(0) = √(2 (P/EI) (cos(θ₀ − φ) − cos φ))` signed like θ₀: the initial value that a
    /// shooting method has to find.
    pub fn base_curvature(&self) -> Vector3<f64> {
        Vector3::new(-self.base_curvature_rate, 0.0, 0.0)
    }

    /// World-frame internal moment at the base, `m(0) = R(0) K u(0) = −EI θ'(0) e_x` (N·m).
    pub fn base_moment(&self) -> Vector3<f64> {
        self.base_curvature() * self.bending_stiffness
    }

    /// The material frame `world_from_body(s)` along the elastica: position `(0, y(s), z(s))`
    /// and rotation `Rx(−θ(s))` (see the module docs for the closed form and its accuracy).
    ///
    /// # Errors
    /// [`ModelError::ArcLengthOutOfRange`] unless `s ∈ [0, L]` (1e-12 L slack).
    pub fn world_from_body(&self, s: f64) -> Result<IsometryMatrix3<f64>, ModelError> {
        let slack = 1e-12 * self.length;
        if !(s.is_finite() && s >= -slack && s <= self.length + slack) {
            return Err(ModelError::ArcLengthOutOfRange {
                s,
                length: self.length,
            });
        }
        let s = s.clamp(0.0, self.length);
        if s == self.length {
            return Ok(self.world_from_tip());
        }
        if self.tip_angle == 0.0 {
            return Ok(IsometryMatrix3::from_parts(
                Translation3::new(0.0, 0.0, s),
                Rotation3::identity(),
            ));
        }
        let sign = self.tip_angle.signum();
        let (theta0, phi) = (self.tip_angle * sign, self.force_angle * sign);
        let (k, kp) = (self.parameter.sqrt(), self.k_prime);
        let mc = kp * kp;
        // sin γ₁ = cos(φ/2) / k, cos γ₁ = (k cos γ₁) / k.
        let (s1, c1) = ((0.5 * phi).cos() / k, self.k_cos_g1 / k);
        let g1 = s1.atan2(c1);
        let (f1, e1) = legendre_fe(s1.min(1.0), c1.min(1.0), mc)?;
        let fe = |g: f64| {
            let (sg, cg) = g.sin_cos();
            legendre_fe(sg.clamp(0.0, 1.0), cg.clamp(0.0, 1.0), mc)
        };
        let target = self.sqrt_lambda * s;
        // Bisection for F(γ) − F(γ₁) = √λ s on [γ₁, π/2].
        let (mut lo, mut hi) = (g1, std::f64::consts::FRAC_PI_2);
        if s > 0.0 {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if fe(mid)?.0 - f1 >= target {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
        } else {
            hi = lo;
        }
        let g = 0.5 * (lo + hi);
        let (f, e) = fe(g)?;
        let inv = 1.0 / self.sqrt_lambda;
        let along = -(2.0 * (e - e1) - (f - f1)) * inv;
        let across = -2.0 * k * 2.0 * (0.5 * (g + g1)).sin() * (0.5 * (g - g1)).sin() * inv;
        let (sp, cp) = phi.sin_cos();
        let y = along * sp + across * cp;
        let z = along * cp - across * sp;
        // cos((φ − θ)/2) = k sin γ and sin((φ − θ)/2) = Δ(γ) = √(cos²γ + k'² sin²γ).
        let (sg, cg) = g.sin_cos();
        let chi = 2.0 * (cg * cg + mc * sg * sg).sqrt().atan2(k * sg);
        let theta = (phi - chi).clamp(0.0, theta0);
        Ok(IsometryMatrix3::from_parts(
            Translation3::new(0.0, sign * y, z),
            Rotation3::from_axis_angle(&Vector3::x_axis(), -sign * theta),
        ))
    }
}
