//! The shooting solver's integrators: which of the shared Lie-group methods
//! ([`crate::integrate`]) it runs, on which grid, and with which error norm.
//!
//! The state is `(R, y) ∈ SO(3) × ℝ⁶` (`y = (u, p)`), `SO(3) × ℝ²⁴` with the sensitivities
//! of the rotation and the curvature when the Newton Jacobian is wanted, or `SO(3) × ℝ³³` with
//! those of the position too ([`super::variational`]). Every pass is one
//! [`IntegratorWorkspace::advance_sampled`] over `[0, L]`:
//!
//! * RKMK4 and the Lie-group Adams–Bashforth 4 march the uniform grid `s_k = k L / N` over the
//!   whole rod; an arc length between grid points (a sample) is reached by one RKMK4 partial
//!   step from the grid point before it, without disturbing the march (so the tip does not
//!   depend on which samples were asked for).
//! * Adaptive Dormand–Prince 5(4) integrates the whole rod, `[0, L]`, and a requested arc
//!   length inside it is read from the continuous extension of the step that contains it
//!   ([`crate::integrate`], order 4), so the steps, and the tip, do not depend on which samples
//!   were asked for either. Its error norm is the max-norm over the rotation increment θ (rad), `p / L` and `u L`
//!   (dimensionless), each component weighted by `tol (1 + |value|)`; the sensitivity blocks
//!   are integrated on the same accepted steps but are *not* part of the norm (so the Newton
//!   Jacobian's step sequence is the residual's).

use super::variational::{JACOBI_DIM, RodEquations, STATE_DIM, U, VECTOR_DIM, Vector};
use crate::integrate::{IntegrationFailure, Integrator, IntegratorWorkspace, LieSystem, StepError};
use crate::jacobian::rod_pass::PassRecord;
use nalgebra::{Matrix3, Vector3};

/// Which integrator the shooting solver uses, with its resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegratorKind {
    /// Runge–Kutta–Munthe-Kaas with the classical RK4 tableau, `steps` uniform steps over [0, L].
    Rk4 {
        /// Number of uniform steps over the rod (≥ 1).
        steps: usize,
    },
    /// Adaptive RKMK Dormand–Prince 5(4); `tolerance` is both the relative and the absolute
    /// tolerance on the dimensionless state (θ, p/L, uL).
    DormandPrince45 {
        /// Error tolerance per step (in `[1e-15, 1)`).
        tolerance: f64,
    },
    /// Lie-group Adams–Bashforth 4 (Magnus rotation update), `steps` uniform steps over [0, L]
    /// (≥ 1; the first three are RKMK4 start-up steps, so `steps ≤ 3` is plain RKMK4).
    AdamsBashforth4 {
        /// Number of uniform steps over the rod (≥ 1).
        steps: usize,
    },
}

/// A point of the integration: arc length, rotation (base frame) and vector part (its first
/// [`STATE_DIM`], [`JACOBI_DIM`] or [`VECTOR_DIM`] components, by the pass's
/// [`Sensitivities`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct State {
    pub s: f64,
    pub r: Matrix3<f64>,
    pub y: Vector,
}

/// Adaptive integrations give up after this many steps.
const MAX_ADAPTIVE_STEPS: usize = 200_000;

/// The rod's equations as a [`LieSystem`]; the dimension of `x` says whether the sensitivities
/// are integrated. With a record, the accepted steps of a pass with the sensitivities are
/// offered to it.
struct Rhs<'a>(&'a RodEquations, Option<&'a mut PassRecord>);

impl LieSystem for Rhs<'_> {
    #[inline]
    fn rhs(
        &mut self,
        s: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    ) {
        *omega = Vector3::new(x[U], x[U + 1], x[U + 2]);
        self.0.rhs(s, rotation, x, dx);
    }

    fn accepted(&mut self, s: f64, rotation: &Matrix3<f64>, x: &[f64]) {
        if let Some(record) = self.1.as_deref_mut() {
            record.offer(s, rotation, x);
        }
    }

    fn error_norm(&self, e: &StepError<'_>) -> f64 {
        // Curvatures on the rod's inverse length, positions on its length: tol (1/L + |u|),
        // tol (L + |p|).
        let (l, il) = (self.0.length, 1.0 / self.0.length);
        e.scaled_max(&[il, il, il, l, l, l])
    }
}

/// Which sensitivities a pass integrates with the state: a prefix of the vector part
/// ([`super::variational`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sensitivities {
    /// None: `(u, p)`.
    None,
    /// `Θ`, `U`: the Newton Jacobian's and the conjugate-point test's (recorded with a record).
    Jacobi,
    /// `Θ`, `U` and `P` ([`super::ShootingSolver::tip_sensitivities`]).
    All,
}

impl Sensitivities {
    /// The length of the vector part.
    fn dim(self) -> usize {
        match self {
            Self::None => STATE_DIM,
            Self::Jacobi => JACOBI_DIM,
            Self::All => VECTOR_DIM,
        }
    }
}

impl IntegratorKind {
    /// The shared integrator ([`crate::integrate`]) this kind runs over a rod of `length`: the
    /// fixed-step methods at the step `L / N` (exactly N equal steps), Dormand–Prince with this
    /// tolerance as both the relative and the absolute one and at most 200,000 steps.
    pub fn integrator(&self, length: f64) -> Integrator {
        match *self {
            IntegratorKind::Rk4 { steps } => Integrator::Rk4 {
                step: length / steps.max(1) as f64,
            },
            IntegratorKind::AdamsBashforth4 { steps } => Integrator::AdamsBashforth4 {
                step: length / steps.max(1) as f64,
            },
            IntegratorKind::DormandPrince45 { tolerance } => Integrator::AdaptiveDormandPrince {
                relative_tolerance: tolerance,
                absolute_tolerance: tolerance,
                max_steps: MAX_ADAPTIVE_STEPS,
            },
        }
    }
}

/// Integrates from `init` (the base) through the ascending arc lengths `targets` (each in
/// `[init.s, L]`), calling `visit(i, state)` at each: one [`IntegratorWorkspace::advance_sampled`]
/// over `[0, L]` (see the module docs for where the steps and the samples fall). With `record`
/// and the sensitivities `Θ`, `U`, the pass is recorded for the stability test ([`PassRecord`]:
/// its start and its steps' ends, thinned; the caller marks it complete).
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate(
    ws: &mut IntegratorWorkspace,
    kind: &IntegratorKind,
    eq: &RodEquations,
    init: &State,
    targets: &[f64],
    sensitivities: Sensitivities,
    record: Option<&mut PassRecord>,
    mut visit: impl FnMut(usize, &State),
) -> Result<(), IntegrationFailure> {
    let dim = sensitivities.dim();
    ws.resize(dim);
    let record = if sensitivities == Sensitivities::None {
        None
    } else {
        record
    };
    let mut sys = Rhs(eq, record);
    if let Some(record) = sys.1.as_deref_mut() {
        record.begin(
            eq.length,
            &Vector3::new(init.y[U], init.y[U + 1], init.y[U + 2]),
        );
        record.offer(init.s, &init.r, &init.y);
    }
    if matches!(kind, IntegratorKind::DormandPrince45 { .. }) {
        ws.reset_adaptive_step();
    }
    let slack = 1e-12 * eq.length;
    let mut cur = *init;
    let at = |st: &State, t: f64| State { s: t, ..*st };
    // Targets at the start, inside (partial steps or the dense output), at the tip.
    let mut i = 0;
    while i < targets.len() && targets[i] - cur.s <= slack {
        visit(i, &at(&cur, targets[i]));
        i += 1;
    }
    if i == targets.len() {
        return Ok(());
    }
    let inside = targets[i..]
        .iter()
        .take_while(|&&t| t < eq.length - slack)
        .count();
    let start = cur;
    ws.advance_sampled(
        &kind.integrator(eq.length),
        &mut sys,
        cur.s,
        eq.length,
        &mut cur.r,
        &mut cur.y[..dim],
        &targets[i..i + inside],
    )?;
    cur.s = eq.length;
    for k in 0..inside {
        let (r, x) = ws.sampled(k);
        let mut st = State {
            s: targets[i + k],
            r: *r,
            y: start.y,
        };
        st.y[..dim].copy_from_slice(x);
        visit(i + k, &st);
    }
    for (j, &t) in targets.iter().enumerate().skip(i + inside) {
        visit(j, &at(&cur, t));
    }
    Ok(())
}
