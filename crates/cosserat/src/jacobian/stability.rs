//! The elastic-stability test of an equilibrium: the conjugate-point criterion on the shooting
//! Jacobian (J. Till, D. C. Rucker, "Elastic stability of Cosserat rods and parallel continuum
//! robots", IEEE T-RO 33(3), 2017; for concentric-tube robots H. B. Gilbert, R. J. Hendrick,
//! R. J. Webster III, IEEE T-RO 32(1), 2016).
//!
//! # The test
//! Cut the robot at an arc length s and keep the distal conditions `b` there: the cut robot's
//! shooting Jacobian is
//!
//! ```text
//! B_u(s) = ∂b(y(s), g(s)) / ∂y_u = (∂b/∂y) V_u(s) + (∂b/∂g) E_u(s)
//! ```
//!
//! with the IVP sensitivities `V_u`, `E_u` that derivative propagation integrates anyway. A
//! nontrivial solution of the linearised equilibrium equations that meets the base conditions and
//! the cut robot's distal conditions exists exactly where `B_u(s)` is singular: a *conjugate
//! point*. A very short robot is stable (`B_u(s₀)` has only positive eigenvalues: the identity for
//! the rod, unit-triangular for a CTR); growing it to its full length, the second variation of
//! the energy can only lose positive definiteness where an eigenvalue of `B_u(s)` passes
//! through zero. So the equilibrium is stable when no real eigenvalue of `B_u(s)` reaches zero
//! on `[s₀, ℓ]`, and unstable past the first one that does.
//!
//! The pass evaluates `det B_u(s)` after every accepted integration step. A sign change of the
//! determinant is a conjugate point of odd multiplicity; an even number at once (a symmetric
//! cross-section under an axial load buckles in two planes at the same load, so `det` touches
//! zero without changing sign) shows as negative real eigenvalues at the distal end or where
//! the determinant is smallest, so the eigenvalues of `B_u` are taken at those two points.
//!
//! # The margin
//! [`Stability::margin`] is the smallest real eigenvalue of `B_u(s)` at the distal end and at the
//! arc length where `det B_u(s) / det B_u(s₀)` is smallest ([`Stability::arc_length`]). `b` and
//! `y_u` are the same physical quantities (the rod's and the CTR's are curvatures), so it is
//! dimensionless and independent of units: 1 at `s₀`, `cos(L √(P/EI))` for a uniform straight
//! cantilever under an axial compressive dead load P (zero at Euler's load), `cos(L √c)` for the
//! untwisted two-tube robot at a relative rotation of π. Positive ⟺ stable.
//!
//! # What it proves
//! For conservative loads — tip and distributed dead forces — the test is the Jacobi condition of
//! the potential energy: `stable` means a strict local minimum (with the caveat of a grid: a pair
//! of conjugate points closer together than one integration step can hide between two steps).
//! A world-fixed tip *moment* is not conservative (its work is not the differential of a
//! potential on SO(3)): the same test then detects divergence — a static bifurcation, where a
//! neighbouring equilibrium appears — but proves neither stability (flutter is a dynamic loss of
//! stability it cannot see) nor instability in the energy sense. [`Stability::conservative`]
//! says which case applies.

use crate::Wrench;
use nalgebra::{DMatrix, SMatrix};

/// The outcome of the stability test (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// No conjugate point on `[s₀, ℓ]`: `margin > 0`.
    pub stable: bool,
    /// The smallest real eigenvalue of `B_u(s)` at the distal end and at [`Self::arc_length`]
    /// (dimensionless; positive ⟺ stable).
    pub margin: f64,
    /// Where `det B_u(s) / det B_u(s₀)` is smallest (m).
    pub arc_length: f64,
    /// That smallest determinant ratio (1 at s₀; ≤ 0 past a conjugate point of odd
    /// multiplicity).
    pub determinant_ratio: f64,
    /// Whether the loads are conservative (no tip moment), so that `stable` is the energy
    /// criterion; false under a world-fixed tip moment (divergence test only).
    pub conservative: bool,
}

/// Accumulates `B_u(s)` along one derivative-propagation pass (allocation-free once sized).
#[derive(Clone, Debug, Default)]
pub(crate) struct StabilityTrack {
    m: usize,
    /// `B_u(s)` of the current point, row-major m × m.
    pub(crate) bu: Vec<f64>,
    lu: Vec<f64>,
    det0: f64,
    min_ratio: f64,
    min_s: f64,
    at_min: Vec<f64>,
    started: bool,
}

impl StabilityTrack {
    /// Starts a pass for m unknowns.
    pub(crate) fn begin(&mut self, m: usize) {
        self.m = m;
        self.bu.resize(m * m, 0.0);
        self.lu.resize(m * m, 0.0);
        self.at_min.resize(m * m, 0.0);
        self.det0 = f64::NAN;
        self.min_ratio = f64::INFINITY;
        self.min_s = f64::NAN;
        self.started = false;
    }

    /// Records [`Self::bu`] as the value at arc length s.
    pub(crate) fn observe(&mut self, s: f64) {
        self.lu.copy_from_slice(&self.bu);
        let det = determinant(&mut self.lu, self.m);
        if !self.started {
            self.started = true;
            self.det0 = det;
        }
        let ratio = det / self.det0;
        // A non-finite value is kept as the minimum.
        if ratio.is_nan() || ratio < self.min_ratio {
            self.min_ratio = ratio;
            self.min_s = s;
            self.at_min.copy_from_slice(&self.bu);
        }
    }

    /// The verdict, given `B_u` at the distal end (row-major m × m) and the wrench.
    pub(crate) fn finish(&self, tip_bu: &[f64], wrench: &Wrench) -> Stability {
        let m = self.m;
        let tip = smallest_real_eigenvalue(tip_bu, m);
        let inner = smallest_real_eigenvalue(&self.at_min, m);
        let margin = match (tip, inner) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => self.min_ratio,
        };
        let margin = if self.min_ratio.is_nan() || !self.det0.is_finite() || self.det0 == 0.0 {
            f64::NAN
        } else if self.min_ratio <= 0.0 {
            // An odd conjugate point: B_u there has a non-positive real eigenvalue; keep the
            // margin's sign consistent even if the eigenvalue solver misses it.
            margin.min(self.min_ratio)
        } else {
            margin
        };
        Stability {
            stable: margin > 0.0,
            margin,
            arc_length: self.min_s,
            determinant_ratio: self.min_ratio,
            conservative: wrench.moment.iter().all(|&v| v == 0.0),
        }
    }
}

/// `det A` of the row-major m × m matrix `a` (destroyed), by LU with partial pivoting; exactly
/// 0 for a singular matrix, NaN for a non-finite one.
fn determinant(a: &mut [f64], m: usize) -> f64 {
    let mut det = 1.0;
    for k in 0..m {
        let mut p = k;
        let mut best = a[k * m + k].abs();
        for i in k + 1..m {
            let v = a[i * m + k].abs();
            if v > best || v.is_nan() {
                best = v;
                p = i;
            }
        }
        if best.is_nan() {
            return f64::NAN;
        }
        if best == 0.0 {
            return 0.0;
        }
        if p != k {
            for j in 0..m {
                a.swap(k * m + j, p * m + j);
            }
            det = -det;
        }
        let pivot = a[k * m + k];
        det *= pivot;
        for i in k + 1..m {
            let l = a[i * m + k] / pivot;
            if l != 0.0 {
                for j in k + 1..m {
                    a[i * m + j] -= l * a[k * m + j];
                }
            }
        }
    }
    det
}

/// The smallest real eigenvalue of the row-major m × m matrix `a` (an eigenvalue counts as real
/// when its imaginary part is below 1e-7 of the spectral scale); `None` if there is none or the
/// matrix is not finite. Fixed-size (allocation-free) for m ≤ 8.
pub(crate) fn smallest_real_eigenvalue(a: &[f64], m: usize) -> Option<f64> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    macro_rules! fixed {
        ($n:literal) => {{
            let mat = SMatrix::<f64, $n, $n>::from_row_slice(a);
            smallest_real(mat.complex_eigenvalues().iter().map(|z| (z.re, z.im)))
        }};
    }
    match m {
        0 => None,
        1 => Some(a[0]),
        2 => fixed!(2),
        3 => fixed!(3),
        4 => fixed!(4),
        5 => fixed!(5),
        6 => fixed!(6),
        7 => fixed!(7),
        8 => fixed!(8),
        _ => {
            let mat = DMatrix::from_row_slice(m, m, a);
            smallest_real(mat.complex_eigenvalues().iter().map(|z| (z.re, z.im)))
        }
    }
}

fn smallest_real(eigenvalues: impl Iterator<Item = (f64, f64)> + Clone) -> Option<f64> {
    let scale = eigenvalues
        .clone()
        .fold(0.0f64, |s, (re, im)| s.max(re.hypot(im)));
    if !scale.is_finite() {
        return None;
    }
    eigenvalues
        .filter(|&(_, im)| im.abs() <= 1e-7 * scale.max(f64::MIN_POSITIVE))
        .map(|(re, _)| re)
        .reduce(f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn determinant_of_known_matrices() {
        let mut a = [2.0, 1.0, 0.0, 0.0, 3.0, 1.0, 1.0, 0.0, 1.0];
        assert!((determinant(&mut a, 3) - 7.0).abs() < 1e-14);
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert_eq!(determinant(&mut s, 2), 0.0);
        let mut p = [0.0, 1.0, 1.0, 0.0];
        assert_eq!(determinant(&mut p, 2), -1.0);
    }

    #[test]
    fn smallest_real_eigenvalue_ignores_complex_pairs() {
        // A rotation by 90° scaled (eigenvalues ±2i) next to a real −0.5.
        let a = [0.0, -2.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, -0.5];
        assert_eq!(smallest_real_eigenvalue(&a, 3), Some(-0.5));
        let r = [0.0, -2.0, 2.0, 0.0];
        assert_eq!(smallest_real_eigenvalue(&r, 2), None);
        let d: Vec<f64> = (0..81)
            .map(|k| {
                if k % 10 == 0 {
                    1.0 + (k / 10) as f64
                } else {
                    0.0
                }
            })
            .collect();
        assert_eq!(smallest_real_eigenvalue(&d, 9), Some(1.0));
    }

    #[test]
    fn a_double_root_that_touches_zero_is_found_by_the_eigenvalues() {
        // det = c² ≥ 0 for B = diag(c, c, 1): the determinant never changes sign.
        let mut t = StabilityTrack::default();
        t.begin(3);
        for k in 0..=10 {
            let c = (k as f64 * 0.17).cos();
            t.bu.copy_from_slice(&[c, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, 1.0]);
            t.observe(k as f64);
        }
        let c = 1.7f64.cos();
        let s = t.finish(&[c, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, 1.0], &Wrench::zero());
        assert!(!s.stable && s.margin < 0.0, "{s:?}");
        assert!(s.determinant_ratio > 0.0);
        assert!(s.conservative);
    }
}
