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
//! The pass evaluates `det B_u(s)` after every accepted integration step and counts the
//! conjugate points: a sign change of the determinant between two steps is one of odd
//! multiplicity. An even number at once — a symmetric cross-section under an axial load buckles
//! in two planes at the same load, so the determinant touches zero without changing sign —
//! shows at a local minimum of `|det B_u(s)|`: there the real eigenvalue of `B_u` nearest zero
//! is compared on both sides, and a sign change without one of the determinant is counted as
//! two. (`B_u` is not symmetric and its eigenvalues far from zero carry no verdict: a complex
//! pair may meet on the negative real axis without any conjugate point.)
//!
//! # The margin
//! [`Stability::margin`] is the smallest value over s of `det B_u(s) / det B_u(s₀)`: 1 for a
//! robot cut at its base, approaching 0 at a conjugate point, and made negative (its magnitude
//! kept) when a conjugate point was counted. `b` and `y_u` are the same physical quantities (the
//! rod's and the CTR's are curvatures), so it is dimensionless. For a uniform straight cantilever
//! under an axial compressive dead load P it is `cos²(L √(P/EI))` (both bending planes); for the
//! untwisted two-tube robot at a relative rotation of π it is proportional to `cos(L √c)`.
//! Positive ⟺ stable. [`Stability::arc_length`] is where it is attained.
//! The minimum is taken over the pass's accepted steps. The single rod's test
//! ([`super::RodStability`]) decides with a coarse pass (eight steps) where the ratio stays above
//! 0.55 and with a pass at `L / 64` otherwise, so its margin is within ~1e-2 above 0.55 and as
//! accurate as the general pass's below.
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
use nalgebra::linalg::Schur;
use nalgebra::{DMatrix, SMatrix};

/// Iteration bound of the Schur decomposition behind [`nearest_zero_real_eigenvalue`].
const SCHUR_ITERATIONS: usize = 1000;

/// The outcome of the stability test (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// No conjugate point on `[s₀, ℓ]`.
    pub stable: bool,
    /// `min_s det B_u(s) / det B_u(s₀)`, negative (same magnitude) when a conjugate point was
    /// counted: positive ⟺ stable (dimensionless).
    pub margin: f64,
    /// Where that minimum is attained (m).
    pub arc_length: f64,
    /// Conjugate points counted on `[s₀, ℓ]` (with multiplicity).
    pub conjugate_points: usize,
    /// `det B_u(ℓ) / det B_u(s₀)` of the whole robot: its sign changes where an equilibrium
    /// branch folds (the only places where stability can change along a path of conservative
    /// loads).
    pub distal_ratio: f64,
    /// Whether the loads are conservative (no tip moment), so that `stable` is the energy
    /// criterion; false under a world-fixed tip moment (divergence test only).
    pub conservative: bool,
}

impl Stability {
    /// The sign of `det B_u(ℓ)` (true: positive), `None` where it is zero or not finite. It
    /// changes where an equilibrium branch folds.
    pub fn fold_sign(&self) -> Option<bool> {
        (self.distal_ratio.is_finite() && self.distal_ratio != 0.0)
            .then_some(self.distal_ratio > 0.0)
    }
}

/// A local minimum of `|det|` below this fraction of `|det B_u(s₀)|` is checked for an even
/// number of conjugate points.
pub(crate) const DIP: f64 = 0.5;

/// Accumulates `B_u(s)` along one derivative-propagation pass (allocation-free once sized).
#[derive(Clone, Debug, Default)]
pub(crate) struct StabilityTrack {
    m: usize,
    /// `B_u(s)` of the current point, row-major m × m.
    pub(crate) bu: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    det0: f64,
    min_ratio: f64,
    min_s: f64,
    /// The two points before the current one: `B_u` and the determinant ratio.
    back2: Vec<f64>,
    back1: Vec<f64>,
    ratio2: f64,
    ratio1: f64,
    seen: usize,
    crossings: usize,
}

impl StabilityTrack {
    /// Starts a pass for m unknowns.
    pub(crate) fn begin(&mut self, m: usize) {
        self.m = m;
        for v in [&mut self.bu, &mut self.lu, &mut self.back2, &mut self.back1] {
            v.resize(m * m, 0.0);
        }
        self.piv.resize(m, 0);
        self.det0 = f64::NAN;
        self.min_ratio = f64::INFINITY;
        self.min_s = f64::NAN;
        self.seen = 0;
        self.crossings = 0;
    }

    /// Records [`Self::bu`] as the value at arc length s.
    pub(crate) fn observe(&mut self, s: f64) {
        self.lu.copy_from_slice(&self.bu);
        let det = determinant(&mut self.lu, &mut self.piv, self.m);
        if self.seen == 0 {
            self.det0 = det;
        }
        let ratio = det / self.det0;
        // A non-finite value is kept as the minimum.
        if ratio.is_nan() || ratio < self.min_ratio {
            self.min_ratio = ratio;
            self.min_s = s;
        }
        if self.seen >= 1 && (ratio > 0.0) != (self.ratio1 > 0.0) {
            self.crossings += 1;
        }
        if self.seen >= 2 {
            let dip = self.ratio1.abs() <= self.ratio2.abs()
                && self.ratio1.abs() <= ratio.abs()
                && self.ratio1.abs() < DIP;
            if dip && (ratio > 0.0) == (self.ratio2 > 0.0) {
                self.crossings += even_crossings(&self.back2, &self.bu, self.m);
            }
        }
        std::mem::swap(&mut self.back2, &mut self.back1);
        self.back1.copy_from_slice(&self.bu);
        self.ratio2 = self.ratio1;
        self.ratio1 = ratio;
        self.seen += 1;
    }

    /// The verdict after the last point (the distal end) was observed.
    pub(crate) fn finish(&self, wrench: &Wrench) -> Stability {
        let mut crossings = self.crossings;
        // A dip at the distal end: compare with the point before.
        if self.seen >= 2
            && self.ratio1.abs() <= self.ratio2.abs()
            && self.ratio1.abs() < DIP
            && (self.ratio1 > 0.0) == (self.ratio2 > 0.0)
        {
            crossings += even_crossings(&self.back2, &self.back1, self.m);
        }
        let finite = self.min_ratio.is_finite() && self.det0.is_finite() && self.det0 != 0.0;
        let margin = if !finite {
            f64::NAN
        } else if crossings > 0 {
            -self.min_ratio.abs()
        } else {
            self.min_ratio
        };
        Stability {
            stable: finite && crossings == 0 && margin > 0.0,
            margin,
            arc_length: self.min_s,
            conjugate_points: crossings,
            distal_ratio: self.ratio1,
            conservative: wrench.moment.iter().all(|&v| v == 0.0),
        }
    }
}

/// 2 if the real eigenvalue nearest zero has opposite signs in `before` and `after` (both
/// row-major m × m), else 0: an even number of conjugate points between them when their
/// determinants have the same sign.
fn even_crossings(before: &[f64], after: &[f64], m: usize) -> usize {
    match (
        nearest_zero_real_eigenvalue(before, m),
        nearest_zero_real_eigenvalue(after, m),
    ) {
        (Some(a), Some(b)) if (a > 0.0) != (b > 0.0) => 2,
        _ => 0,
    }
}

/// `det A` of the row-major m × m matrix `a` (destroyed), by the solver's LU with partial
/// pivoting (`piv`: m entries); 0 for a matrix singular to working precision, NaN for a
/// non-finite one.
fn determinant(a: &mut [f64], piv: &mut [usize], m: usize) -> f64 {
    if !a.iter().all(|v| v.is_finite()) {
        return f64::NAN;
    }
    if crate::solver::dense::lu_factor(a, piv, m).is_err() {
        return 0.0;
    }
    crate::solver::dense::lu_determinant(a, piv, m)
}

/// The real eigenvalue nearest zero of the row-major m × m matrix `a` (an eigenvalue counts as
/// real when its imaginary part is below 1e-7 of the spectral scale); `None` if there is none or
/// the matrix is not finite. The Schur form is bounded to [`SCHUR_ITERATIONS`] (nalgebra's
/// `complex_eigenvalues` iterates without a bound, and does not return on some exactly
/// degenerate matrices: a straight tendon robot under a supercritical axial load); where it does
/// not converge, it is taken of the matrix with a cyclic perturbation of 1e-12 of its largest
/// entry, which moves the eigenvalues by far less than the test resolves.
/// Fixed-size (allocation-free) for m ≤ 8.
pub(crate) fn nearest_zero_real_eigenvalue(a: &[f64], m: usize) -> Option<f64> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    macro_rules! fixed {
        ($n:literal) => {{
            let mat = SMatrix::<f64, $n, $n>::from_row_slice(a);
            let schur = Schur::try_new(mat, f64::EPSILON, SCHUR_ITERATIONS)
                .or_else(|| Schur::try_new(perturbed(mat), f64::EPSILON, SCHUR_ITERATIONS))?;
            nearest_zero_real(schur.complex_eigenvalues().iter().map(|z| (z.re, z.im)))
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
            let schur = Schur::try_new(mat.clone(), f64::EPSILON, SCHUR_ITERATIONS)
                .or_else(|| Schur::try_new(perturbed(mat), f64::EPSILON, SCHUR_ITERATIONS))?;
            nearest_zero_real(schur.complex_eigenvalues().iter().map(|z| (z.re, z.im)))
        }
    }
}

/// `a` plus 1e-12 of its largest entry on the cyclic superdiagonal (a deterministic nudge off
/// exact degeneracy).
fn perturbed<D: nalgebra::Dim>(mut a: nalgebra::OMatrix<f64, D, D>) -> nalgebra::OMatrix<f64, D, D>
where
    nalgebra::DefaultAllocator: nalgebra::allocator::Allocator<D, D>,
{
    let n = a.nrows();
    let nudge = 1e-12 * a.amax();
    for i in 0..n {
        a[(i, (i + 1) % n)] += nudge;
    }
    a
}

fn nearest_zero_real(eigenvalues: impl Iterator<Item = (f64, f64)> + Clone) -> Option<f64> {
    let scale = eigenvalues
        .clone()
        .fold(0.0f64, |s, (re, im)| s.max(re.hypot(im)));
    if !scale.is_finite() {
        return None;
    }
    eigenvalues
        .filter(|&(_, im)| im.abs() <= 1e-7 * scale.max(f64::MIN_POSITIVE))
        .map(|(re, _)| re)
        .reduce(|a, b| if b.abs() < a.abs() { b } else { a })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn determinant_of_known_matrices() {
        let mut piv = [0; 3];
        let mut a = [2.0, 1.0, 0.0, 0.0, 3.0, 1.0, 1.0, 0.0, 1.0];
        assert!((determinant(&mut a, &mut piv, 3) - 7.0).abs() < 1e-14);
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert_eq!(determinant(&mut s, &mut piv, 2), 0.0);
        let mut p = [0.0, 1.0, 1.0, 0.0];
        assert_eq!(determinant(&mut p, &mut piv, 2), -1.0);
        let mut n = [f64::NAN, 1.0, 1.0, 0.0];
        assert!(determinant(&mut n, &mut piv, 2).is_nan());
    }

    #[test]
    fn nearest_zero_real_eigenvalue_ignores_complex_pairs() {
        // A rotation by 90° scaled (eigenvalues ±2i) next to a real −0.5.
        let a = [0.0, -2.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, -0.5];
        assert_eq!(nearest_zero_real_eigenvalue(&a, 3), Some(-0.5));
        let r = [0.0, -2.0, 2.0, 0.0];
        assert_eq!(nearest_zero_real_eigenvalue(&r, 2), None);
        let d: Vec<f64> = (0..81)
            .map(|k| {
                if k % 10 == 0 {
                    1.0 + (k / 10) as f64
                } else {
                    0.0
                }
            })
            .collect();
        assert_eq!(nearest_zero_real_eigenvalue(&d, 9), Some(1.0));
    }

    fn run(values: impl Iterator<Item = [f64; 9]>) -> Stability {
        let mut t = StabilityTrack::default();
        t.begin(3);
        for (k, b) in values.enumerate() {
            t.bu.copy_from_slice(&b);
            t.observe(k as f64);
        }
        t.finish(&Wrench::zero())
    }

    fn diag(a: f64, b: f64) -> [f64; 9] {
        [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, 1.0]
    }

    #[test]
    fn a_double_root_that_touches_zero_is_counted_twice() {
        // det = c² ≥ 0 for B = diag(c, c, 1): the determinant never changes sign, in the
        // interior and at the end.
        for last in [10, 12] {
            let s = run((0..=last).map(|k| {
                let c = (k as f64 * 0.17).cos();
                diag(c, c)
            }));
            assert!(
                !s.stable && s.margin < 0.0 && s.conjugate_points == 2,
                "{s:?}"
            );
        }
        // Approaching zero without crossing: stable, margin small.
        let s = run((0..=9).map(|k| {
            let c = (k as f64 * 0.17).cos();
            diag(c, c)
        }));
        assert!(s.stable && s.margin > 0.0 && s.margin < 0.01, "{s:?}");
    }

    #[test]
    fn a_single_crossing_changes_the_sign_and_a_pair_of_negative_eigenvalues_does_not_count() {
        let s = run((0..=12).map(|k| diag((k as f64 * 0.17).cos(), 1.0)));
        assert!(!s.stable && s.conjugate_points == 1, "{s:?}");
        // Eigenvalues −2 ± small, far from zero, reached through the complex plane: a rotation
        // of the 2 × 2 block by angle φ scaled to modulus 2 (det 4 all along).
        let s = run((0..=12).map(|k| {
            let phi = k as f64 * PI / 12.0;
            let (sn, cs) = phi.sin_cos();
            [
                2.0 * cs,
                -2.0 * sn,
                0.0,
                2.0 * sn,
                2.0 * cs,
                0.0,
                0.0,
                0.0,
                1.0,
            ]
        }));
        assert!(s.stable && (s.margin - 1.0).abs() < 1e-12, "{s:?}");
    }
}
