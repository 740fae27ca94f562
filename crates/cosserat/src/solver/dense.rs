//! The one dense LU of the crate: in place, partial pivoting, row-major slices, with a relative
//! singularity test.
//!
//! Every small dense system of the core goes through here: the Newton/LM steps
//! ([`super::newton`]), the collocation compliance, `X = B_u⁻¹ [B_q B_w]` of the Jacobian
//! paper's eqs. 8–9 (`jacobian/fd.rs`), the CTR solver's quasi-Newton steps, the stability
//! test's determinant and the servo loop's damped least-squares step. The systems are small (3
//! to ~60 unknowns) and solved once per Newton iteration; nalgebra's dynamic LU allocates its
//! result and permutation, which a control-loop solve must not do. Nothing here allocates.
//!
//! # The singularity test
//! Column k's pivot (the largest remaining entry of the column, in magnitude) is rejected when
//!
//! ```text
//! |pivot| ≤ n · ε · max_ij |A_ij|        (ε = f64::EPSILON = 2⁻⁵²)
//! ```
//!
//! with `max |A_ij|` taken over the matrix as given (before elimination). Why this threshold:
//! Gaussian elimination with partial pivoting is backward stable, `L U = P (A + δA)` with
//! `|δA| ≲ n ε ρ max |A|` (ρ the growth factor, ~1 in practice), so a pivot at or below
//! `n ε max |A|` is indistinguishable from a zero pivot of a matrix within rounding of A: the
//! matrix is singular to working precision. The test is *relative*: scaling A by any c ≠ 0 scales
//! both sides by |c|, so the verdict does not depend on units (a well-conditioned matrix of
//! entries ~1e-200 factors; one whose pivot is ~ε relative to its largest entry does not, at any
//! scale). A matrix with a NaN or infinite entry is rejected before elimination (pivot NaN).
//! The test does not bound the condition number: a matrix that passes can still be
//! ill-conditioned (κ up to ~1/(n ε)), and callers that need a finite solution check it.

/// A matrix that [`lu_factor`] rejected: singular to working precision (module docs) or not
/// finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SingularMatrix {
    /// The column (0-based) whose pivot failed the test (0 for a non-finite matrix).
    pub column: usize,
    /// The rejected pivot (signed; NaN for a non-finite matrix).
    pub pivot: f64,
    /// `max_ij |A_ij|` of the matrix as given (NaN or ∞ for a non-finite matrix).
    pub scale: f64,
}

impl SingularMatrix {
    /// The threshold `n ε max |A|` that the pivot failed.
    #[cfg(test)]
    pub fn threshold(&self, n: usize) -> f64 {
        n as f64 * f64::EPSILON * self.scale
    }
}

/// Factors the row-major `n × n` matrix `a` in place (`PA = LU`, unit-diagonal L below the
/// diagonal, U on and above it) and records the row swaps in `piv` (`piv[k]`: the row swapped
/// with row k at step k). Rejects a matrix singular to working precision by the relative test of
/// the module docs, or one with a non-finite entry; `a` is then partly eliminated.
#[allow(clippy::eq_op)] // `v − v` is the finiteness probe: 0 for finite v, NaN otherwise.
pub(crate) fn lu_factor(a: &mut [f64], piv: &mut [usize], n: usize) -> Result<(), SingularMatrix> {
    debug_assert_eq!(a.len(), n * n);
    debug_assert!(piv.len() >= n);
    // max |A_ij| and a finiteness probe (v − v is NaN exactly for a non-finite v) in one
    // branch-free pass of four lanes.
    let (mut lanes, mut probe) = ([0.0f64; 4], [0.0f64; 4]);
    let chunks = a.chunks_exact(4);
    let tail = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            lanes[k] = lanes[k].max(c[k].abs());
            probe[k] += c[k] - c[k];
        }
    }
    for (k, &v) in tail.iter().enumerate() {
        lanes[k] = lanes[k].max(v.abs());
        probe[k] += v - v;
    }
    let scale = lanes.iter().fold(0.0f64, |m, &v| m.max(v));
    if probe.iter().sum::<f64>() != 0.0 {
        let bad = a
            .iter()
            .find(|v| !v.is_finite())
            .map_or(f64::NAN, |v| v.abs());
        return Err(SingularMatrix {
            column: 0,
            pivot: f64::NAN,
            scale: bad,
        });
    }
    let tiny = n as f64 * f64::EPSILON * scale;
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if best <= tiny || !best.is_finite() {
            return Err(SingularMatrix {
                column: k,
                pivot: a[p * n + k],
                scale,
            });
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for i in k + 1..n {
            let l = a[i * n + k] * inv;
            a[i * n + k] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= l * a[k * n + j];
                }
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` in place in `b` (length n), given the factorisation of [`lu_factor`].
pub(crate) fn lu_solve(a: &[f64], piv: &[usize], n: usize, b: &mut [f64]) {
    debug_assert_eq!(b.len(), n);
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
}

/// `det A` from the factorisation of [`lu_factor`]: the product of U's diagonal, its sign
/// flipped once per row swap.
pub(crate) fn lu_determinant(a: &[f64], piv: &[usize], n: usize) -> f64 {
    (0..n).fold(1.0, |det, k| {
        let d = det * a[k * n + k];
        if piv[k] == k { d } else { -d }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A small deterministic generator (SplitMix64), so the random systems are reproducible.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn solve(a0: &[f64], b0: &[f64], n: usize) -> Result<Vec<f64>, SingularMatrix> {
        let mut a = a0.to_vec();
        let mut piv = vec![0; n];
        lu_factor(&mut a, &mut piv, n)?;
        let mut b = b0.to_vec();
        lu_solve(&a, &piv, n, &mut b);
        Ok(b)
    }

    #[test]
    fn solves_a_system_that_needs_pivoting_to_roundoff() {
        let n = 4;
        let a0 = [
            0.0, 2.0, 1.0, -1.0, //
            3.0, 1.0, 0.0, 2.0, //
            1.0, -1.0, 4.0, 0.5, //
            2.0, 0.0, -2.0, 1.0,
        ];
        let x_true = [1.0, -2.0, 0.5, 3.0];
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a0[i * n + j] * x_true[j]).sum())
            .collect();
        let x = solve(&a0, &b, n).unwrap();
        for i in 0..n {
            assert!(
                (x[i] - x_true[i]).abs() < 16.0 * f64::EPSILON * 4.0,
                "{x:?}"
            );
        }
    }

    /// Random well-conditioned systems (diagonally dominated, n = 1 … 40) agree with nalgebra's
    /// LU to a tolerance scaled by n ε ‖x‖; the determinants agree too.
    #[test]
    fn random_well_conditioned_systems_agree_with_nalgebra() {
        let mut rng = Rng(7);
        for n in 1..=40 {
            for _ in 0..5 {
                let mut a0: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
                for i in 0..n {
                    a0[i * n + i] += n as f64 * if rng.next() > 0.0 { 1.0 } else { -1.0 };
                }
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let x = solve(&a0, &b, n).unwrap();
                let reference = DMatrix::from_row_slice(n, n, &a0).lu();
                let xr = reference.solve(&DVector::from_column_slice(&b)).unwrap();
                let err = (DVector::from_column_slice(&x) - &xr).amax();
                assert!(
                    err <= 50.0 * n as f64 * f64::EPSILON * xr.amax().max(1.0),
                    "n = {n}: difference {err:e}"
                );
                let mut a = a0.clone();
                let mut piv = vec![0; n];
                lu_factor(&mut a, &mut piv, n).unwrap();
                let (d, dr) = (lu_determinant(&a, &piv, n), reference.determinant());
                assert!(
                    (d - dr).abs() <= 1e-12 * dr.abs(),
                    "n = {n}: det {d} vs {dr}"
                );
            }
        }
    }

    #[test]
    fn reports_a_singular_matrix_with_its_pivot_and_scale() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut piv = [0; 2];
        let e = lu_factor(&mut a, &mut piv, 2).unwrap_err();
        assert_eq!((e.column, e.pivot, e.scale), (1, 0.0, 4.0));
        let mut zero = [0.0; 9];
        let e = lu_factor(&mut zero, &mut [0; 3], 3).unwrap_err();
        assert_eq!((e.column, e.scale), (0, 0.0));
    }

    /// A pivot of ε relative to the largest entry is singular to working precision at every
    /// scale, while the same-shaped well-conditioned matrix factors at every scale: the test is
    /// relative. (An absolute test `|pivot| ≤ ε` would reject the well-conditioned matrix at
    /// 1e-200 and accept the nearly singular one at 1e200.)
    #[test]
    fn the_singularity_test_is_relative_and_scale_invariant() {
        let nearly = [1.0, 1.0, 1.0, 1.0 + f64::EPSILON];
        let well = [1.0, 1.0, 1.0, 1.5];
        for c in [1e-200, 1e-20, 1.0, 3.7, 1e20, 1e200] {
            let mut a = nearly.map(|v| v * c);
            let e = lu_factor(&mut a, &mut [0; 2], 2).unwrap_err();
            assert_eq!(e.column, 1);
            assert!(e.pivot.abs() <= e.threshold(2), "c = {c}: {e:?}");
            assert_eq!(e.scale, (1.0 + f64::EPSILON) * c);
            let x = solve(&well.map(|v| v * c), &[c, c], 2).unwrap();
            assert!(
                (x[0] - 1.0).abs() < 1e-15 && x[1].abs() < 1e-15,
                "c = {c}: {x:?}"
            );
        }
        // Just above the threshold factors: a relative pivot of 4 n ε.
        let mut a = [1.0, 1.0, 1.0, 1.0 + 8.0 * f64::EPSILON];
        assert!(lu_factor(&mut a, &mut [0; 2], 2).is_ok());
    }

    #[test]
    fn a_non_finite_matrix_is_rejected_before_elimination() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut a = [1.0, 0.0, 0.0, bad];
            let e = lu_factor(&mut a, &mut [0; 2], 2).unwrap_err();
            assert!(e.pivot.is_nan() && !e.scale.is_finite(), "{e:?}");
        }
    }
}
