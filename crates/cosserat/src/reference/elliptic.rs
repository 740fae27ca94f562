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
