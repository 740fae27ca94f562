//! Finite-difference pose columns (eq. 4 and sec. IV) and the assembly of `J^s`, `C^s` from
//! the IVP matrices (eqs. 8–9).

use super::PointSensitivity;
use crate::SolveError;
use crate::solver::dense;
use cosserat_lie::so3;
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3x6, Matrix6, Vector3, Vector6};

/// The spatial twist `(∂g/∂z · g⁻¹)^∨ ≈ [v; ω]` from the poses at `z + Δ₊` and `z − Δ₋`
/// (`denominator = Δ₊ + Δ₋`; `minus` is the nominal pose for forward differences):
/// `ω = log(R₊ R₋ᵀ) / d`, `v = (p₊ − p₋) / d − ω × p₀`. Central: O(Δ²); forward: O(Δ).
pub(crate) fn twist_difference(
    plus: &IsometryMatrix3<f64>,
    minus: &IsometryMatrix3<f64>,
    nominal: &IsometryMatrix3<f64>,
    denominator: f64,
) -> Vector6<f64> {
    let w = so3::log(&(plus.rotation * minus.rotation.inverse())) / denominator;
    let dp = (plus.translation.vector - minus.translation.vector) / denominator;
    let v = dp - w.cross(&nominal.translation.vector);
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// `X = B_u⁻¹ [B_q B_w]` for `B = [B_q B_w B_u]` (m × (n_q + 6 + m)), by the crate's dense LU
/// ([`crate::solver::dense`], relative pivot test) in the caller's buffers (`lu`: m × m
/// row-major, `piv`: m, `x`: m × (n_q + 6); resized only if their sizes differ).
///
/// # Errors
/// [`SolveError::SingularShootingJacobian`] with the rejected pivot and `max |B_u|` when `B_u`
/// is singular to working precision, or when the solution is not finite (then the pivot is the
/// smallest of U's diagonal).
pub(crate) fn boundary_solve_into(
    b: &DMatrix<f64>,
    nq: usize,
    m: usize,
    lu: &mut Vec<f64>,
    piv: &mut Vec<usize>,
    x: &mut DMatrix<f64>,
) -> Result<(), SolveError> {
    lu.resize(m * m, 0.0);
    piv.resize(m, 0);
    if x.shape() != (m, nq + 6) {
        *x = DMatrix::zeros(m, nq + 6);
    }
    for r in 0..m {
        for c in 0..m {
            lu[r * m + c] = b[(r, nq + 6 + c)];
        }
    }
    dense::lu_factor(lu, piv, m).map_err(|e| SolveError::SingularShootingJacobian {
        pivot: e.pivot,
        largest_entry: e.scale,
    })?;
    for c in 0..nq + 6 {
        // Column c of the column-major x.
        let col = &mut x.as_mut_slice()[c * m..(c + 1) * m];
        for r in 0..m {
            col[r] = b[(r, c)];
        }
        dense::lu_solve(lu, piv, m, col);
    }
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        let smallest = (0..m)
            .map(|i| lu[i * m + i].abs())
            .fold(f64::INFINITY, f64::min);
        Err(SolveError::SingularShootingJacobian {
            pivot: smallest,
            largest_entry: (0..m * m)
                .fold(0.0, |a: f64, k| a.max(b[(k / m, nq + 6 + k % m)].abs())),
        })
    }
}

/// `J^s = E_q − E_u X_q`, `C^s = E_w − E_u X_w` (eqs. 8–9) and the point Jacobians, written
/// into `out` (its matrices reshaped only if their shapes differ).
pub(crate) fn assemble_into(
    s: f64,
    pose: &IsometryMatrix3<f64>,
    e: &DMatrix<f64>,
    x: &DMatrix<f64>,
    nq: usize,
    m: usize,
    out: &mut PointSensitivity,
) {
    if out.jacobian.shape() != (6, nq) {
        out.jacobian = DMatrix::zeros(6, nq);
    }
    if out.position_jacobian.shape() != (3, nq) {
        out.position_jacobian = DMatrix::zeros(3, nq);
    }
    out.s = s;
    out.world_from_body = *pose;
    let p = pose.translation.vector;
    for c in 0..nq + 6 {
        let mut col = Vector6::zeros();
        for r in 0..6 {
            let mut v = e[(r, c)];
            for k in 0..m {
                v -= e[(r, nq + 6 + k)] * x[(k, c)];
            }
            col[r] = v;
        }
        let w = Vector3::new(col[3], col[4], col[5]);
        let dp = Vector3::new(col[0], col[1], col[2]) + w.cross(&p);
        if c < nq {
            out.jacobian.column_mut(c).copy_from(&col);
            out.position_jacobian.column_mut(c).copy_from(&dp);
        } else {
            out.compliance.column_mut(c - nq).copy_from(&col);
            out.position_compliance.column_mut(c - nq).copy_from(&dp);
        }
    }
}

impl PointSensitivity {
    /// An empty value for [`assemble_into`] to fill.
    pub(crate) fn empty() -> Self {
        Self {
            s: 0.0,
            world_from_body: IsometryMatrix3::identity(),
            jacobian: DMatrix::zeros(6, 0),
            compliance: Matrix6::zeros(),
            position_jacobian: DMatrix::zeros(3, 0),
            position_compliance: Matrix3x6::zeros(),
        }
    }
}

/// `X = B_u⁻¹ [B_q B_w]`, allocating.
pub(crate) fn boundary_solve(
    b: &DMatrix<f64>,
    nq: usize,
    m: usize,
) -> Result<DMatrix<f64>, SolveError> {
    let (mut lu, mut piv, mut x) = (Vec::new(), Vec::new(), DMatrix::zeros(m, nq + 6));
    boundary_solve_into(b, nq, m, &mut lu, &mut piv, &mut x)?;
    Ok(x)
}

/// [`assemble_into`], allocating.
pub(crate) fn assemble(
    s: f64,
    pose: &IsometryMatrix3<f64>,
    e: &DMatrix<f64>,
    x: &DMatrix<f64>,
    nq: usize,
    m: usize,
) -> PointSensitivity {
    let mut out = PointSensitivity::empty();
    assemble_into(s, pose, e, x, nq, m, &mut out);
    out
}

#[cfg(test)]
mod singular_tests {
    use super::*;

    #[test]
    fn a_singular_shooting_jacobian_is_a_typed_error() {
        // m = 2, n_q = 1: B = [B_q (2×1) | B_w (2×6) | B_u (2×2)], B_u of rank 1.
        let (nq, m) = (1, 2);
        let mut b = DMatrix::zeros(m, nq + 6 + m);
        b[(0, 0)] = 1.0;
        b[(0, nq + 6)] = 1.0;
        b[(0, nq + 7)] = 2.0;
        b[(1, nq + 6)] = 2.0;
        b[(1, nq + 7)] = 4.0;
        match boundary_solve(&b, nq, m) {
            Err(SolveError::SingularShootingJacobian { largest_entry, .. }) => {
                assert_eq!(largest_entry, 4.0)
            }
            other => panic!("expected a singular-Jacobian error, got {other:?}"),
        }
        // Full rank solves: B_u = I gives X = [B_q B_w].
        b[(0, nq + 7)] = 0.0;
        b[(1, nq + 6)] = 0.0;
        b[(1, nq + 7)] = 1.0;
        b[(0, nq + 6)] = 1.0;
        let x = boundary_solve(&b, nq, m).unwrap();
        assert_eq!(x[(0, 0)], 1.0);
    }
}
