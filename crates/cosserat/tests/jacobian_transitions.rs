//! The general model form with what the concentric-tube robot needs: two segments, a transition
//! map with a jump in the state, a transition point and a distal end that move with the
//! actuators, and an `f` that depends on the actuators. A user-side model implementing the
//! public trait, checked the same way as the rod: partials against finite differences, and
//! derivative propagation (with the moving-transition rules) against BVP finite differences.

use cosserat::jacobian::{
    BasePartials, FiniteDifference, Integrator, JacobianMethod, JacobianOptions, JacobianResult,
    JacobianSolver, Partials, Point, RobotModel, check_model_partials,
};
use cosserat::{ModelError, Wrench};
use cosserat_lie::{Twist, so3};
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// A rod whose stiffness and precurvature step at `s_t = q₀`, with its tip at `ℓ = q₁`, its
/// base (the identity pose) at `s₀ = q₂` (a base that moves along s), and a
/// distributed force `f_d`: `u′ = −K_k⁻¹(û K_k (u − u*_k) + ê₃ Rᵀ n)`, `n = F + f_d (ℓ − s)`;
/// moment continuity at `s_t`: `u⁺ = u*₂ + K₂⁻¹ K₁ (u⁻ − u*₁)`; tip: `u = u*₂ + K₂⁻¹ Rᵀ l`.
struct SteppedRod {
    k: [Vector3<f64>; 2],
    u_star: [Vector3<f64>; 2],
    f_d: Vector3<f64>,
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

fn put(m: &mut DMatrix<f64>, c0: usize, b: &Matrix3<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            m[(i, c0 + j)] = b[(i, j)];
        }
    }
}

impl SteppedRod {
    fn new() -> Self {
        let ei = 0.055;
        Self {
            k: [
                Vector3::new(2.0 * ei, 2.0 * ei, 1.5 * ei),
                Vector3::new(ei, ei, 0.77 * ei),
            ],
            u_star: [Vector3::new(0.0, 0.0, 0.0), Vector3::new(6.0, -2.0, 0.0)],
            f_d: Vector3::new(0.3, 0.0, -0.5),
        }
    }
    fn k_inv(&self, seg: usize) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.k[seg].map(|k| 1.0 / k))
    }
    fn n(&self, at: &Point<'_>) -> Vector3<f64> {
        at.wrench.force + self.f_d * (at.actuators[1] - at.s)
    }
}

impl RobotModel for SteppedRod {
    fn state_dim(&self) -> usize {
        3
    }
    fn unknown_dim(&self) -> usize {
        3
    }
    fn actuator_dim(&self) -> usize {
        3
    }
    fn breakpoints(&self, q: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError> {
        if !(q[0] > q[2] && q[1] > q[0]) {
            return Err(ModelError::InvalidParameter {
                name: "transition arc length",
                value: q[0],
                requirement: "in (0, ℓ)",
            });
        }
        out.clear();
        out.extend_from_slice(&[q[2], q[0], q[1]]);
        Ok(())
    }
    fn breakpoint_gradient(&self, k: usize, _q: &[f64], gradient: &mut [f64]) {
        match k {
            0 => gradient[2] = 1.0,
            1 => gradient[0] = 1.0,
            _ => gradient[1] = 1.0,
        }
    }
    fn body_twist(&self, _segment: usize, y: &[f64]) -> Twist {
        Twist::new(v3(y), Vector3::z())
    }
    fn body_twist_jacobian(&self, _segment: usize, _y: &[f64], out: &mut DMatrix<f64>) {
        for i in 0..3 {
            out[(3 + i, i)] = 1.0;
        }
    }
    fn base_pose(&self, _u: &[f64], _q: &[f64], _w: &Wrench) -> IsometryMatrix3<f64> {
        IsometryMatrix3::identity()
    }
    fn base_state(&self, u: &[f64], _q: &[f64], _w: &Wrench, out: &mut [f64]) {
        out.copy_from_slice(u);
    }
    fn base_partials(&self, _u: &[f64], _q: &[f64], _w: &Wrench, out: &mut BasePartials) {
        out.state_wrt_unknowns.fill_with_identity();
    }
    fn derivative(&self, at: &Point<'_>, out: &mut [f64]) {
        let seg = at.segment;
        let u = v3(at.state);
        let r = at.world_from_body.rotation.matrix();
        let m = self.k[seg].component_mul(&(u - self.u_star[seg]));
        let rhs = u.cross(&m) + Vector3::z().cross(&r.tr_mul(&self.n(at)));
        out.copy_from_slice((-self.k_inv(seg) * rhs).as_slice());
    }
    fn derivative_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let seg = at.segment;
        let u = v3(at.state);
        let r = at.world_from_body.rotation.matrix();
        let ki = self.k_inv(seg);
        let m = self.k[seg].component_mul(&(u - self.u_star[seg]));
        let e3 = so3::hat(&Vector3::z());
        let fy = -ki * (so3::hat(&u) * Matrix3::from_diagonal(&self.k[seg]) - so3::hat(&m));
        put(&mut out.wrt_state, 0, &fy);
        put(
            &mut out.wrt_pose,
            3,
            &(-ki * e3 * r.transpose() * so3::hat(&self.n(at))),
        );
        put(&mut out.wrt_wrench, 0, &(-ki * e3 * r.transpose()));
        // ∂n/∂ℓ = f_d
        let dl = -ki * e3 * r.tr_mul(&self.f_d);
        for i in 0..3 {
            out.wrt_actuators[(i, 1)] = dl[i];
        }
    }
    fn transition(&self, _k: usize, at: &Point<'_>, out: &mut [f64]) {
        let u = v3(at.state);
        let up = self.u_star[1] + self.k_inv(1) * self.k[0].component_mul(&(u - self.u_star[0]));
        out.copy_from_slice(up.as_slice());
    }
    fn transition_partials(&self, _k: usize, _at: &Point<'_>, out: &mut Partials) {
        put(
            &mut out.wrt_state,
            0,
            &(self.k_inv(1) * Matrix3::from_diagonal(&self.k[0])),
        );
    }
    fn residual(&self, at: &Point<'_>, out: &mut [f64]) {
        let r = at.world_from_body.rotation.matrix();
        let b = v3(at.state) - self.u_star[1] - self.k_inv(1) * r.tr_mul(&at.wrench.moment);
        out.copy_from_slice(b.as_slice());
    }
    fn residual_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let rt = at.world_from_body.rotation.matrix().transpose();
        let ki = self.k_inv(1);
        out.wrt_state.fill_with_identity();
        put(
            &mut out.wrt_pose,
            3,
            &(-ki * rt * so3::hat(&at.wrench.moment)),
        );
        put(&mut out.wrt_wrench, 3, &(-ki * rt));
    }
    fn unknown_scales(&self, out: &mut [f64]) {
        out.fill(5.0);
    }
    fn actuator_scales(&self, out: &mut [f64]) {
        out.fill(0.2);
    }
    fn wrench_scales(&self) -> [f64; 6] {
        [1.0, 1.0, 1.0, 0.2, 0.2, 0.2]
    }
}

const Q: [f64; 3] = [0.08, 0.2, -0.01];

fn wrench() -> Wrench {
    Wrench::new(
        Vector3::new(0.3, -0.2, 0.1),
        Vector3::new(0.01, 0.02, -0.015),
    )
}

fn stack(r: &JacobianResult, i: Option<usize>) -> DMatrix<f64> {
    let p = i.map_or(&r.tip, |i| &r.samples[i]);
    let mut m = DMatrix::zeros(6, 9);
    m.columns_mut(0, 3).copy_from(&p.jacobian);
    m.columns_mut(3, 6).copy_from(&p.compliance);
    m
}

#[test]
fn stepped_rod_partials_match_finite_differences() {
    let model = SteppedRod::new();
    let g = IsometryMatrix3::from_parts(
        Translation3::new(0.02, -0.01, 0.07),
        Rotation3::new(Vector3::new(0.4, -0.3, 0.2)),
    );
    let y = [2.0, -1.0, 0.5];
    let w = wrench();
    for segment in [0, 1] {
        let at = Point {
            segment,
            s: 0.05,
            state: &y,
            world_from_body: &g,
            actuators: &Q,
            wrench: &w,
        };
        let c = check_model_partials(&model, &at, &[1.0, 0.5, -0.2], 1e-6).unwrap();
        assert!(c.max() < 1e-7, "segment {segment}: {c:?}");
        assert!(c.transition < 1e-7);
    }
}

#[test]
fn moving_transition_and_tip_match_bvp_differences() {
    let model = SteppedRod::new();
    let opts = JacobianOptions {
        integrator: Integrator::Rk45 { step: 2e-3 },
        finite_difference: FiniteDifference::central(),
        arc_lengths: vec![0.03, 0.1, 0.15],
        ..JacobianOptions::default()
    };
    let mut solver = JacobianSolver::new(&model, opts).unwrap();
    let dp = solver
        .compute(JacobianMethod::DerivativePropagation, &Q, &wrench())
        .unwrap();
    let bvp = solver
        .jacobian_at_solution(JacobianMethod::BvpFiniteDifferences, &Q, &wrench())
        .unwrap();
    let ivp = solver
        .jacobian_at_solution(JacobianMethod::IvpFiniteDifferences, &Q, &wrench())
        .unwrap();
    for i in [None, Some(0), Some(1), Some(2)] {
        let (d, b, v) = (stack(&dp, i), stack(&bvp, i), stack(&ivp, i));
        let e = (&d - &b).norm() / b.norm();
        assert!(e < 1e-6, "{i:?}: DP vs BVP-FD {e:e}\n{d}\n{b}");
        let e = (&v - &b).norm() / b.norm();
        assert!(e < 1e-6, "{i:?}: IVP-FD vs BVP-FD {e:e}");
    }
    // Moving the transition or the tip matters (the columns are not zero), and the tip
    // column of ℓ contains the tip's own motion: at s fixed below ℓ it is different.
    let jt = &dp.tip.jacobian;
    assert!(
        jt.column(0).norm() > 1e-2 && jt.column(1).norm() > 0.5,
        "{jt}"
    );
    // Before the transition nothing depends on where the stiffer part ends except through
    // the BVP (the unknowns): a non-zero but smaller column.
    assert!(dp.samples[0].jacobian.column(0).norm() > 1e-4);
}

#[test]
fn invalid_actuators_are_reported() {
    let model = SteppedRod::new();
    let mut solver = JacobianSolver::new(&model, JacobianOptions::default()).unwrap();
    let err = solver.solve(&[0.3, 0.2, 0.0], &wrench()).unwrap_err();
    assert!(
        matches!(
            err,
            cosserat::SolveError::Model(ModelError::InvalidParameter { .. })
        ),
        "{err:?}"
    );
}

#[test]
fn every_integrator_handles_the_transitions() {
    let model = SteppedRod::new();
    for integrator in [
        Integrator::Rk23 { step: 0.004 },
        Integrator::AdamsBashforth4 { step: 0.004 },
        Integrator::adaptive(1e-9, 1e-11),
    ] {
        let opts = JacobianOptions {
            integrator,
            arc_lengths: vec![0.05, 0.15],
            ..JacobianOptions::default()
        };
        let mut solver = JacobianSolver::new(&model, opts).unwrap();
        let dp = solver
            .compute(JacobianMethod::DerivativePropagation, &Q, &wrench())
            .unwrap();
        let ivp = solver
            .jacobian_at_solution(JacobianMethod::IvpFiniteDifferences, &Q, &wrench())
            .unwrap();
        for i in [None, Some(0), Some(1)] {
            let (d, v) = (stack(&dp, i), stack(&ivp, i));
            let e = (&d - &v).norm() / v.norm();
            assert!(e < 1e-4, "{}: {i:?}: DP vs IVP-FD {e:e}", integrator.name());
        }
    }
}
