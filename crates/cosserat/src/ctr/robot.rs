//! The robot description: tubes (geometry, precurvature, material), validated at construction,
//! and the validity rules of a configuration `q = (α₁ … α_n, β₁ … β_n)` (`CONVENTIONS.md`).

use super::CtrError;
use std::f64::consts::PI;

/// One precurved tube: a straight length `Ls` followed by a curved length `Lc` of constant
/// precurvature `u* = (κ, 0, 0)` in its own material frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tube {
    /// Inner diameter (m), ≥ 0.
    pub inner_diameter: f64,
    /// Outer diameter (m), > inner diameter.
    pub outer_diameter: f64,
    /// Straight length `Ls` (m), ≥ 0.
    pub straight_length: f64,
    /// Curved length `Lc` (m), ≥ 0; `Ls + Lc > 0`.
    pub curved_length: f64,
    /// Precurvature κ of the curved part (1/m), finite (any sign).
    pub curvature: f64,
    /// Young's modulus E (Pa), > 0.
    pub youngs_modulus: f64,
    /// Shear modulus G (Pa), > 0.
    pub shear_modulus: f64,
}

impl Tube {
    /// Total length `L = Ls + Lc`.
    pub fn length(&self) -> f64 {
        self.straight_length + self.curved_length
    }

    /// Second moment of area `I = π (d_o⁴ − d_i⁴) / 64`.
    pub fn second_moment_of_area(&self) -> f64 {
        PI * (self.outer_diameter.powi(4) - self.inner_diameter.powi(4)) / 64.0
    }

    /// Bending stiffness `E I`.
    pub fn bending_stiffness(&self) -> f64 {
        self.youngs_modulus * self.second_moment_of_area()
    }

    /// Torsional stiffness `G J` with `J = 2 I`.
    pub fn torsional_stiffness(&self) -> f64 {
        2.0 * self.shear_modulus * self.second_moment_of_area()
    }

    fn validate(&self, tube: usize) -> Result<(), CtrError> {
        let bad = |field: &'static str, value: f64, requirement: &'static str| {
            Err(CtrError::InvalidTube {
                tube,
                field,
                value,
                requirement,
            })
        };
        let t = self;
        if !(t.inner_diameter.is_finite() && t.inner_diameter >= 0.0) {
            return bad("inner_diameter", t.inner_diameter, "finite and ≥ 0");
        }
        if !(t.outer_diameter.is_finite() && t.outer_diameter > t.inner_diameter) {
            return bad(
                "outer_diameter",
                t.outer_diameter,
                "finite and > inner_diameter",
            );
        }
        if !(t.straight_length.is_finite() && t.straight_length >= 0.0) {
            return bad("straight_length", t.straight_length, "finite and ≥ 0");
        }
        if !(t.curved_length.is_finite() && t.curved_length >= 0.0) {
            return bad("curved_length", t.curved_length, "finite and ≥ 0");
        }
        if t.length() <= 0.0 {
            return bad(
                "curved_length",
                t.curved_length,
                "such that straight_length + curved_length > 0",
            );
        }
        if !t.curvature.is_finite() {
            return bad("curvature", t.curvature, "finite");
        }
        if !(t.youngs_modulus.is_finite() && t.youngs_modulus > 0.0) {
            return bad("youngs_modulus", t.youngs_modulus, "finite and > 0");
        }
        if !(t.shear_modulus.is_finite() && t.shear_modulus > 0.0) {
            return bad("shear_modulus", t.shear_modulus, "finite and > 0");
        }
        // Valid diameters and moduli can still multiply to 0 or ∞ (d⁴ underflows for
        // d ~ 1e-80 m), which no solver can use.
        for (field, k) in [
            ("bending stiffness E I (N m²)", t.bending_stiffness()),
            ("torsional stiffness G J (N m²)", t.torsional_stiffness()),
        ] {
            if !(k.is_finite() && k > 0.0) {
                return bad(field, k, "finite and > 0");
            }
        }
        Ok(())
    }
}

/// A concentric-tube robot: tubes ordered innermost (tube 1, index 0) to outermost, each
/// validated; tube i must fit inside tube i + 1 (`d_o,i ≤ d_i,i+1`) and be at least as long
/// (`L_i ≥ L_{i+1}`, so that a valid configuration exists).
///
/// # Example
/// ```
/// use cosserat::ctr::CtrRobot;
/// let robot = CtrRobot::table1();
/// assert_eq!(robot.tube_count(), 3);
/// // α = 0, β = (−0.25, −0.15, −0.05) m: every tube's curved part starts beyond s = 0.
/// let q = [0.0, 0.0, 0.0, -0.25, -0.15, -0.05];
/// robot.validate_configuration(&q)?;
/// assert!(robot.validate_configuration(&[0.0, 0.0, 0.0, -0.25, -0.15, 0.01]).is_err());
/// # Ok::<(), cosserat::ctr::CtrError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CtrRobot {
    tubes: Vec<Tube>,
}

impl CtrRobot {
    /// A robot of `tubes` (innermost first), validated.
    pub fn new(tubes: Vec<Tube>) -> Result<Self, CtrError> {
        if tubes.is_empty() {
            return Err(CtrError::NoTubes);
        }
        for (i, t) in tubes.iter().enumerate() {
            t.validate(i + 1)?;
        }
        for i in 1..tubes.len() {
            let (inner, outer) = (&tubes[i - 1], &tubes[i]);
            if inner.outer_diameter > outer.inner_diameter {
                return Err(CtrError::InvalidTube {
                    tube: i + 1,
                    field: "inner_diameter",
                    value: outer.inner_diameter,
                    requirement: "≥ the outer_diameter of the next inner tube (tubes nest)",
                });
            }
            if inner.length() < outer.length() {
                return Err(CtrError::InvalidTube {
                    tube: i + 1,
                    field: "straight_length + curved_length",
                    value: outer.length(),
                    requirement: "≤ the length of the next inner tube",
                });
            }
        }
        Ok(Self { tubes })
    }

    /// The three-tube robot of Table I of the Jacobian paper (`CONVENTIONS.md`).
    pub fn table1() -> Self {
        let tube = |di: f64, d_o: f64, ls: f64, lc: f64, k: f64| Tube {
            inner_diameter: di * 1e-3,
            outer_diameter: d_o * 1e-3,
            straight_length: ls * 1e-3,
            curved_length: lc * 1e-3,
            curvature: k,
            youngs_modulus: 60e9,
            shear_modulus: 23.1e9,
        };
        Self {
            tubes: vec![
                tube(0.50, 1.00, 450.0, 150.0, 20.0),
                tube(1.25, 1.75, 250.0, 150.0, 10.0),
                tube(2.00, 2.50, 100.0, 100.0, 5.0),
            ],
        }
    }

    /// The tubes, innermost first.
    pub fn tubes(&self) -> &[Tube] {
        &self.tubes
    }

    /// Number of tubes n.
    pub fn tube_count(&self) -> usize {
        self.tubes.len()
    }

    /// Number of actuators `2n`.
    pub fn actuator_count(&self) -> usize {
        2 * self.tubes.len()
    }

    /// Checks a configuration `q = (α₁ … α_n, β₁ … β_n)`: length 2n, finite, and the validity
    /// rules `β₁ ≤ … ≤ β_n ≤ 0`, `β₁ + L₁ ≥ … ≥ β_n + L_n`, `β_i + Ls_i ≥ 0`.
    pub fn validate_configuration(&self, q: &[f64]) -> Result<(), CtrError> {
        let n = self.tubes.len();
        if q.len() != 2 * n {
            return Err(CtrError::ConfigurationLength {
                expected: 2 * n,
                got: q.len(),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(CtrError::NonFiniteConfiguration {
                index: i,
                value: q[i],
            });
        }
        let beta = &q[n..];
        for i in 0..n {
            let t = &self.tubes[i];
            let upper = if i + 1 < n { beta[i + 1] } else { 0.0 };
            if beta[i] > upper {
                return Err(CtrError::InsertionOrder {
                    tube: i + 1,
                    beta: beta[i],
                    bound: upper,
                });
            }
            if i + 1 < n {
                let (end, next_end) = (
                    beta[i] + t.length(),
                    beta[i + 1] + self.tubes[i + 1].length(),
                );
                if end < next_end {
                    return Err(CtrError::TipOrder {
                        tube: i + 1,
                        end,
                        next_end,
                    });
                }
            }
            let start = beta[i] + t.straight_length;
            if start < 0.0 {
                return Err(CtrError::CurvedBehindBase {
                    tube: i + 1,
                    curved_start: start,
                });
            }
        }
        Ok(())
    }

    /// The arc length of tube 1's tip, `ℓ = β₁ + L₁` (where the tip wrench acts).
    ///
    /// # Errors
    /// [`CtrError::ConfigurationLength`] unless `q` has 2n entries (the other validity rules
    /// are [`Self::validate_configuration`]'s; a non-finite β₁ gives a non-finite ℓ).
    pub fn tip_arc_length(&self, q: &[f64]) -> Result<f64, CtrError> {
        self.check_length(q)?;
        Ok(q[self.tubes.len()] + self.tubes[0].length())
    }

    fn check_length(&self, q: &[f64]) -> Result<(), CtrError> {
        let n = self.tubes.len();
        if q.len() == 2 * n {
            Ok(())
        } else {
            Err(CtrError::ConfigurationLength {
                expected: 2 * n,
                got: q.len(),
            })
        }
    }

    /// The range of β_i (tube index i, 0-based) with all others fixed that keeps `q` valid:
    /// `(lower, upper)`. Used by the servo loop to stay inside the joint limits.
    ///
    /// # Errors
    /// [`CtrError::ConfigurationLength`] unless `q` has 2n entries;
    /// [`CtrError::Model`] for `i ≥ n`.
    pub fn insertion_bounds(&self, q: &[f64], i: usize) -> Result<(f64, f64), CtrError> {
        self.check_length(q)?;
        let n = self.tubes.len();
        if i >= n {
            return Err(CtrError::Model(crate::ModelError::InvalidParameter {
                name: "tube index",
                value: i as f64,
                requirement: "smaller than the number of tubes",
            }));
        }
        let beta = &q[n..];
        let t = &self.tubes;
        let mut lo = -t[i].straight_length;
        let mut hi = 0.0f64;
        if i + 1 < n {
            hi = hi.min(beta[i + 1]);
            // β_i + L_i ≥ β_{i+1} + L_{i+1}
            lo = lo.max(beta[i + 1] + t[i + 1].length() - t[i].length());
        }
        if i > 0 {
            lo = lo.max(beta[i - 1]);
            // β_{i−1} + L_{i−1} ≥ β_i + L_i
            hi = hi.min(beta[i - 1] + t[i - 1].length() - t[i].length());
        }
        Ok((lo, hi))
    }
}
