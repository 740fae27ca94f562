//! In-place dense LU with partial pivoting on row-major slices.
//!
//! The systems here are small (3 to ~60 unknowns) and solved once per Newton iteration; nalgebra's
//! dynamic LU allocates its result and permutation, which a control-loop solve must not do.

/// Factors the row-major `n × n` matrix `a` in place (`PA = LU`, unit-diagonal L below the
/// diagonal, U on and above it) and records the row swaps in `piv`. Returns the index of the first
/// zero pivot if `a` is singular to working precision.
pub(crate) fn lu_factor(a: &mut [f64], piv: &mut [usize], n: usize) -> Result<(), usize> {
    debug_assert_eq!(a.len(), n * n);
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tiny = scale * f64::EPSILON * n as f64;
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
            return Err(k);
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

/// Solves `A x = b` in place in `b`, given the factorisation of [`lu_factor`].
pub(crate) fn lu_solve(a: &[f64], piv: &[usize], n: usize, b: &mut [f64]) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut b = [0.0; 4];
        for i in 0..n {
            b[i] = (0..n).map(|j| a0[i * n + j] * x_true[j]).sum();
        }
        let mut a = a0;
        let mut piv = [0; 4];
        lu_factor(&mut a, &mut piv, n).unwrap();
        lu_solve(&a, &piv, n, &mut b);
        for i in 0..n {
            assert!(
                (b[i] - x_true[i]).abs() < 16.0 * f64::EPSILON * 4.0,
                "{b:?}"
            );
        }
    }

    #[test]
    fn reports_a_singular_matrix() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut piv = [0; 2];
        assert_eq!(lu_factor(&mut a, &mut piv, 2), Err(1));
    }
}
