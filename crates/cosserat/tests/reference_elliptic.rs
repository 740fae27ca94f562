//! The elliptic-integral wrappers against closed forms, identities and independent quadrature.

use approx::assert_relative_eq;
use cosserat::ModelError;
use cosserat::reference::elliptic::{
    complete_first_kind, complete_second_kind, incomplete_first_kind, incomplete_second_kind,
};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Γ(1/4), to more digits than f64 holds.
const GAMMA_QUARTER: f64 = 3.625_609_908_221_908;

/// Composite Simpson rule of `f` over `[0, b]` with `n` (even) panels: an evaluation of the
/// integrals that shares nothing with the Carlson-form algorithms of `ellip`.
fn simpson(f: impl Fn(f64) -> f64, b: f64, n: usize) -> f64 {
    let h = b / n as f64;
    let mut sum = f(0.0) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(i as f64 * h);
    }
    sum * h / 3.0
}

#[test]
fn lemniscatic_case_matches_tabulated_and_closed_form() -> Result<(), ModelError> {
    // m = 0.5 (modular angle 45°). Abramowitz & Stegun, Table 17.1 ("Complete elliptic integrals
    // of the first and second kinds ... with argument the parameter m", 15D) lists this row; the
    // values below are those of the lemniscatic closed forms (DLMF §19.20(i) with
    // K(m) = R_F(0, 1 − m, 1); Legendre's relation DLMF §19.7(i)):
    //   K(1/2) = Γ(1/4)² / (4√π) = 1.854074677301372,  E(1/2) = K/2 + π/(4K) = 1.350643881047675(5).
    let k_closed = GAMMA_QUARTER * GAMMA_QUARTER / (4.0 * PI.sqrt());
    let e_closed = 0.5 * k_closed + PI / (4.0 * k_closed);
    let k = complete_first_kind(0.5)?;
    let e = complete_second_kind(0.5)?;
    assert_relative_eq!(k, 1.854_074_677_301_372, epsilon = 1e-15);
    assert_relative_eq!(e, 1.350_643_881_047_675, epsilon = 1e-15);
    assert_relative_eq!(k, k_closed, epsilon = 2e-15);
    assert_relative_eq!(e, e_closed, epsilon = 2e-15);
    Ok(())
}

#[test]
fn zero_parameter_gives_circular_values() -> Result<(), ModelError> {
    assert_relative_eq!(complete_first_kind(0.0)?, FRAC_PI_2, epsilon = 1e-15);
    assert_relative_eq!(complete_second_kind(0.0)?, FRAC_PI_2, epsilon = 1e-15);
    for phi in [-2.0, -0.3, 0.0, 0.4, 1.2, 3.0, 7.5] {
        assert_relative_eq!(incomplete_first_kind(phi, 0.0)?, phi, epsilon = 1e-14);
        assert_relative_eq!(incomplete_second_kind(phi, 0.0)?, phi, epsilon = 1e-14);
    }
    Ok(())
}

#[test]
fn legendre_relation_holds() -> Result<(), ModelError> {
    // DLMF §19.7(i): E(m) K(1−m) + E(1−m) K(m) − K(m) K(1−m) = π/2.
    for m in [0.01, 0.1, 0.25, 0.5, 0.7, 0.9, 0.99] {
        let (k, e) = (complete_first_kind(m)?, complete_second_kind(m)?);
        let (kp, ep) = (
            complete_first_kind(1.0 - m)?,
            complete_second_kind(1.0 - m)?,
        );
        assert_relative_eq!(e * kp + ep * k - k * kp, FRAC_PI_2, epsilon = 1e-14);
    }
    Ok(())
}

#[test]
fn small_parameter_series() -> Result<(), ModelError> {
    // DLMF §19.5 (Maclaurin series in m = k²): K = π/2 (1 + m/4 + 9m²/64 + …), E = π/2 (1 − m/4 − 3m²/64 − …).
    let m: f64 = 1e-4;
    let k = FRAC_PI_2 * (1.0 + m / 4.0 + 9.0 * m * m / 64.0 + 25.0 * m.powi(3) / 256.0);
    let e = FRAC_PI_2 * (1.0 - m / 4.0 - 3.0 * m * m / 64.0 - 5.0 * m.powi(3) / 256.0);
    assert_relative_eq!(complete_first_kind(m)?, k, epsilon = 1e-15);
    assert_relative_eq!(complete_second_kind(m)?, e, epsilon = 1e-15);
    Ok(())
}

#[test]
fn incomplete_integrals_match_quadrature() -> Result<(), ModelError> {
    for &m in &[-2.0, -0.5, 0.1, 0.5, 0.8, 0.9] {
        for &phi in &[0.1, FRAC_PI_4, 1.0, FRAC_PI_2, 2.5] {
            let f_q = simpson(|t| 1.0 / (1.0 - m * t.sin().powi(2)).sqrt(), phi, 4000);
            let e_q = simpson(|t| (1.0 - m * t.sin().powi(2)).sqrt(), phi, 4000);
            assert_relative_eq!(incomplete_first_kind(phi, m)?, f_q, max_relative = 1e-12);
            assert_relative_eq!(incomplete_second_kind(phi, m)?, e_q, max_relative = 1e-12);
        }
        let k_q = simpson(
            |t| 1.0 / (1.0 - m * t.sin().powi(2)).sqrt(),
            FRAC_PI_2,
            4000,
        );
        let e_q = simpson(|t| (1.0 - m * t.sin().powi(2)).sqrt(), FRAC_PI_2, 4000);
        assert_relative_eq!(complete_first_kind(m)?, k_q, max_relative = 1e-12);
        assert_relative_eq!(complete_second_kind(m)?, e_q, max_relative = 1e-12);
    }
    // ellip's documented example values, F(π/4 | 1/2) and E(π/4 | 1/2), agree too.
    assert_relative_eq!(
        incomplete_first_kind(FRAC_PI_4, 0.5)?,
        0.826_017_876_249_245,
        epsilon = 1e-15
    );
    assert_relative_eq!(
        incomplete_second_kind(FRAC_PI_4, 0.5)?,
        0.748_186_504_177_661_2,
        epsilon = 1e-15
    );
    Ok(())
}

#[test]
fn parity_and_quasi_periodicity() -> Result<(), ModelError> {
    // DLMF 19.2.10 with k² = m: F(φ + jπ) = F(φ) + 2jK, E(φ + jπ) = E(φ) + 2jE.
    for m in [0.3, 0.75] {
        let (k, e) = (complete_first_kind(m)?, complete_second_kind(m)?);
        for phi in [0.2, 1.1, 2.9] {
            let f = incomplete_first_kind(phi, m)?;
            let ei = incomplete_second_kind(phi, m)?;
            assert_relative_eq!(incomplete_first_kind(-phi, m)?, -f, epsilon = 1e-15);
            assert_relative_eq!(incomplete_second_kind(-phi, m)?, -ei, epsilon = 1e-15);
            assert_relative_eq!(
                incomplete_first_kind(phi + PI, m)?,
                f + 2.0 * k,
                epsilon = 1e-13
            );
            assert_relative_eq!(
                incomplete_second_kind(phi + 2.0 * PI, m)?,
                ei + 4.0 * e,
                epsilon = 1e-13
            );
        }
        assert_relative_eq!(incomplete_first_kind(FRAC_PI_2, m)?, k, epsilon = 1e-15);
        assert_relative_eq!(incomplete_second_kind(FRAC_PI_2, m)?, e, epsilon = 1e-15);
    }
    Ok(())
}

#[test]
fn invalid_inputs_are_errors() {
    for m in [1.0, 1.5, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            complete_first_kind(m),
            Err(ModelError::InvalidParameter { name: "m", .. })
        ));
        assert!(complete_second_kind(m).is_err());
        assert!(incomplete_first_kind(0.3, m).is_err());
        assert!(incomplete_second_kind(0.3, m).is_err());
    }
    for phi in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            incomplete_first_kind(phi, 0.5),
            Err(ModelError::InvalidParameter { name: "phi", .. })
        ));
        assert!(incomplete_second_kind(phi, 0.5).is_err());
    }
    // Just below 1 is still fine (K grows like ln(4/√(1−m))).
    let k = complete_first_kind(1.0 - 1e-12).unwrap();
    assert_relative_eq!(k, (4.0 / 1e-6f64).ln(), max_relative = 1e-6);
}
