//! Legendre's elliptic integrals of the first and second kinds, in the parameter convention.
//!
//! All functions take the **parameter** `m = k²` (A&S §17.2, DLMF 19.2(i) with `k² = m`), not the
//! modulus `k` nor the modular angle `α` (`m = sin² α`):
//!
//! * `F(φ | m) = ∫₀^φ dθ / √(1 − m sin²θ)`, `K(m) = F(π/2 | m)`;
//! * `E(φ | m) = ∫₀^φ √(1 − m sin²θ) dθ`, `E(m) = E(π/2 | m)`.
//!
//! They wrap the [`ellip`] crate (Carlson's symmetric integrals underneath), whose `ellipk`,
//! `ellipe`, `ellipf`, `ellipeinc` use the same parameter `m`. The wrappers accept finite
//! `m < 1` (negative `m` included) and finite `φ`; `m ≥ 1`, NaN and infinities are a
//! [`ModelError::InvalidParameter`], never a panic. (At `m = 1` the complete integral of the
//! first kind diverges, and for `m > 1` the integrands are complex for some θ.)
//!
//! # Example
//! ```
//! use approx::assert_relative_eq;
//! use cosserat::reference::elliptic;
//! // The lemniscatic case m = 1/2: K = Γ(1/4)² / (4√π).
//! assert_relative_eq!(elliptic::complete_first_kind(0.5)?, 1.854_074_677_301_372, epsilon = 1e-15);
//! assert_relative_eq!(elliptic::incomplete_first_kind(std::f64::consts::FRAC_PI_2, 0.5)?,
//!     elliptic::complete_first_kind(0.5)?, epsilon = 1e-15);
//! # Ok::<(), cosserat::ModelError>(())
//! ```

use crate::ModelError;

const M_REQUIREMENT: &str = "finite and < 1 (the parameter m = k² of the elliptic integral)";

fn check_parameter(m: f64) -> Result<f64, ModelError> {
    if m.is_finite() && m < 1.0 {
        Ok(m)
    } else {
        Err(ModelError::InvalidParameter {
            name: "m",
            value: m,
            requirement: M_REQUIREMENT,
        })
    }
}

fn check_amplitude(phi: f64) -> Result<f64, ModelError> {
    if phi.is_finite() {
        Ok(phi)
    } else {
        Err(ModelError::InvalidParameter {
            name: "phi",
            value: phi,
            requirement: "finite (the amplitude of the elliptic integral, rad)",
        })
    }
}

/// Maps a failure inside `ellip` (which cannot happen for inputs that passed the checks above)
/// to the parameter error instead of panicking.
fn from_ellip(result: Result<f64, &'static str>, m: f64) -> Result<f64, ModelError> {
    match result {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ModelError::InvalidParameter {
            name: "m",
            value: m,
            requirement: M_REQUIREMENT,
        }),
    }
}

/// The complete elliptic integral of the first kind `K(m) = ∫₀^{π/2} dθ / √(1 − m sin²θ)`
/// (A&S 17.3.1, DLMF 19.2.8 with `k² = m`).
///
/// # Errors
/// [`ModelError::InvalidParameter`] unless `m` is finite and `m < 1`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::reference::elliptic::complete_first_kind;
/// assert_relative_eq!(complete_first_kind(0.0)?, std::f64::consts::FRAC_PI_2, epsilon = 1e-15);
/// assert!(complete_first_kind(1.0).is_err());
/// # Ok::<(), cosserat::ModelError>(())
/// ```
pub fn complete_first_kind(m: f64) -> Result<f64, ModelError> {
    let m = check_parameter(m)?;
    from_ellip(ellip::ellipk(m), m)
}

/// The complete elliptic integral of the second kind `E(m) = ∫₀^{π/2} √(1 − m sin²θ) dθ`
/// (A&S 17.3.3, DLMF 19.2.8 with `k² = m`).
///
/// # Errors
/// [`ModelError::InvalidParameter`] unless `m` is finite and `m < 1`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::reference::elliptic::complete_second_kind;
/// assert_relative_eq!(complete_second_kind(0.5)?, 1.350_643_881_047_675, epsilon = 1e-15);
/// # Ok::<(), cosserat::ModelError>(())
/// ```
pub fn complete_second_kind(m: f64) -> Result<f64, ModelError> {
    let m = check_parameter(m)?;
    from_ellip(ellip::ellipe(m), m)
}

/// The incomplete elliptic integral of the first kind `F(φ | m) = ∫₀^φ dθ / √(1 − m sin²θ)`
/// (A&S 17.2.7, DLMF 19.2.4 with `k² = m`). Odd in `φ`, and `F(φ + π | m) = F(φ | m) + 2K(m)`.
///
/// # Errors
/// [`ModelError::InvalidParameter`] unless `φ` is finite and `m` is finite with `m < 1`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::reference::elliptic::incomplete_first_kind;
/// // m = 0: the integrand is 1.
/// assert_relative_eq!(incomplete_first_kind(0.7, 0.0)?, 0.7, epsilon = 1e-15);
/// # Ok::<(), cosserat::ModelError>(())
/// ```
pub fn incomplete_first_kind(phi: f64, m: f64) -> Result<f64, ModelError> {
    let phi = check_amplitude(phi)?;
    let m = check_parameter(m)?;
    from_ellip(ellip::ellipf(phi, m), m)
}

/// The incomplete elliptic integral of the second kind `E(φ | m) = ∫₀^φ √(1 − m sin²θ) dθ`
/// (A&S 17.2.8, DLMF 19.2.5 with `k² = m`). Odd in `φ`, and `E(φ + π | m) = E(φ | m) + 2E(m)`.
///
/// # Errors
/// [`ModelError::InvalidParameter`] unless `φ` is finite and `m` is finite with `m < 1`.
///
/// # Example
/// ```
/// use approx::assert_relative_eq;
/// use cosserat::reference::elliptic::incomplete_second_kind;
/// assert_relative_eq!(incomplete_second_kind(0.7, 0.0)?, 0.7, epsilon = 1e-15);
/// # Ok::<(), cosserat::ModelError>(())
/// ```
pub fn incomplete_second_kind(phi: f64, m: f64) -> Result<f64, ModelError> {
    let phi = check_amplitude(phi)?;
    let m = check_parameter(m)?;
    from_ellip(ellip::ellipeinc(phi, m), m)
}

/// `(F(φ | m), E(φ | m))` for `φ ∈ [0, π/2]` given `sin φ`, `cos φ` (both ≥ 0) and the
/// **complementary** parameter `m_c = 1 − m ∈ (0, 1]`, in Carlson's form (DLMF 19.25.5, 19.25.9):
///
/// `F = s R_F(c², Δ², 1)`, `E = s R_F(c², Δ², 1) − (m/3) s³ R_D(c², Δ², 1)`,
/// `Δ² = 1 − m s² = c² + m_c s²`.
///
/// Nothing here subtracts from 1, so it stays accurate when `m` is within rounding of 1 (where
/// passing `m` itself would lose `1 − m`); the elastica needs this for large loads.
pub(crate) fn first_and_second_kind_complementary(
    sin_phi: f64,
    cos_phi: f64,
    mc: f64,
) -> Result<(f64, f64), ModelError> {
    let bad = |name, value, requirement| ModelError::InvalidParameter {
        name,
        value,
        requirement,
    };
    if !(mc.is_finite() && mc > 0.0 && mc <= 1.0) {
        return Err(bad(
            "m_c",
            mc,
            "finite and in (0, 1] (the complementary parameter 1 − m)",
        ));
    }
    for (name, v) in [("sin φ", sin_phi), ("cos φ", cos_phi)] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Err(bad(name, v, "in [0, 1] (an amplitude in [0, π/2])"));
        }
    }
    let (s, c2) = (sin_phi, cos_phi * cos_phi);
    let d2 = c2 + mc * s * s;
    let rf = ellip::elliprf(c2, d2, 1.0).map_err(|_| bad("m_c", mc, "accepted by R_F"))?;
    let rd = ellip::elliprd(c2, d2, 1.0).map_err(|_| bad("m_c", mc, "accepted by R_D"))?;
    let m = 1.0 - mc;
    Ok((s * rf, s * rf - m / 3.0 * s * s * s * rd))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complementary_form_matches_the_parameter_form() {
        for m in [0.0, 0.3, 0.9, 0.999_999] {
            for phi in [0.0, 0.2, 1.0, 1.5, std::f64::consts::FRAC_PI_2] {
                let (f, e) =
                    first_and_second_kind_complementary(phi.sin(), phi.cos().max(0.0), 1.0 - m)
                        .unwrap();
                let f_ref = incomplete_first_kind(phi, m).unwrap();
                let e_ref = incomplete_second_kind(phi, m).unwrap();
                assert!(
                    (f - f_ref).abs() <= 2e-14 * f_ref.abs().max(1.0),
                    "F({phi}|{m}): {f} vs {f_ref}"
                );
                assert!(
                    (e - e_ref).abs() <= 2e-14 * e_ref.abs().max(1.0),
                    "E({phi}|{m})"
                );
            }
        }
    }

    #[test]
    fn complementary_form_near_m_one() {
        // K(m) ≈ ln(4/k') + (k'²/4)(ln(4/k') − 1) for small k' (DLMF 19.12.1); here k' = 1e-12,
        // m = 1 − 1e-24 is not representable, but m_c is.
        let kp: f64 = 1e-12;
        let (k, e) = first_and_second_kind_complementary(1.0, 0.0, kp * kp).unwrap();
        assert!((k - (4.0 / kp).ln()).abs() < 1e-14 * k);
        assert!((e - 1.0).abs() < 1e-14);
        assert!(first_and_second_kind_complementary(1.0, 0.0, 0.0).is_err());
        assert!(first_and_second_kind_complementary(1.2, 0.0, 0.5).is_err());
    }
}
