//! Finite-difference pose columns (eq. 4 and sec. IV) and the assembly of `J^s`, `C^s` from
//! the IVP matrices (eqs. 8–9).

use super::PointSensitivity;
use crate::ModelError;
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

/// `X = B_u⁻¹ [B_q B_w]` for `B = [B_q B_w B_u]` (m × (n_q + 6 + m)).
pub(crate) fn boundary_solve(
    b: &DMatrix<f64>,
    nq: usize,
    m: usize,
) -> Result<DMatrix<f64>, ModelError> {
    let bu = b.columns(nq + 6, m).into_owned();
    let rhs = b.columns(0, nq + 6).into_owned();
    let scale = bu.amax();
    let lu = bu.lu();
    let singular = || ModelError::InvalidParameter {
        name: "shooting Jacobian B_u (singular: the BVP solution is not locally unique)",
        value: scale,
        requirement: "non-singular",
    };
    let x = lu.solve(&rhs).ok_or_else(singular)?;
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(singular())
    }
}

/// `J^s = E_q − E_u X_q`, `C^s = E_w − E_u X_w` (eqs. 8–9) and the point Jacobians.
pub(crate) fn assemble(
    s: f64,
    pose: &IsometryMatrix3<f64>,
    e: &DMatrix<f64>,
    x: &DMatrix<f64>,
    nq: usize,
    m: usize,
) -> PointSensitivity {
    let eu = e.columns(nq + 6, m);
    let full = e.columns(0, nq + 6) - eu * x;
    let jacobian = full.columns(0, nq).into_owned();
    let mut compliance = Matrix6::zeros();
    compliance.copy_from(&full.columns(nq, 6));
    let p = pose.translation.vector;
    let point = |col: &[f64]| -> Vector3<f64> {
        let v = Vector3::new(col[0], col[1], col[2]);
        let w = Vector3::new(col[3], col[4], col[5]);
        v + w.cross(&p)
    };
    let mut position_jacobian = DMatrix::zeros(3, nq);
    for i in 0..nq {
        let c = point(jacobian.column(i).as_slice());
        position_jacobian.column_mut(i).copy_from(&c);
    }
    let mut position_compliance = Matrix3x6::zeros();
    for i in 0..6 {
        let col: Vector6<f64> = compliance.column(i).into_owned();
        position_compliance
            .column_mut(i)
            .copy_from(&point(col.as_slice()));
    }
    PointSensitivity {
        s,
        world_from_body: *pose,
        jacobian,
        compliance,
        position_jacobian,
        position_compliance,
    }
}
