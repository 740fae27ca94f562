//! Lie-group integrators for the shooting ODE: Runge–Kutta–Munthe-Kaas with Butcher tableaus as
//! data, and a Lie-group Adams–Bashforth method.
//!
//! The state is `(R, y) ∈ SO(3) × ℝ³³` ([`super::variational`]); the rotation is advanced only by
//! exponentials, so `R` stays on SO(3) to rounding, whatever the step.
//!
//! # Runge–Kutta–Munthe-Kaas (RKMK)
//! On a step from `(R₀, y₀)` the rotation is written in exponential coordinates about the step's
//! start, `R = R₀ exp(θ̂)`. A body-frame rate `R' = R û` then reads `θ' = J_r⁻¹(θ) u`
//! (`cosserat_lie::so3`: `J_r⁻¹ = dexp⁻¹_{−θ}`), an ODE on the vector space ℝ³ × ℝ³³, which an
//! explicit Runge–Kutta tableau `(c, A, b)` integrates from `θ = 0`:
//!
//! `Θᵢ = h Σⱼ aᵢⱼ kθⱼ`, `Yᵢ = y₀ + h Σⱼ aᵢⱼ kyⱼ`, `kθᵢ = J_r⁻¹(Θᵢ) u(Yᵢ)`,
//! `kyᵢ = f(s₀ + cᵢ h, R₀ exp(Θ̂ᵢ), Yᵢ)`, and `R₁ = R₀ exp(h Σ bᵢ kθᵢ)`, `y₁ = y₀ + h Σ bᵢ kyᵢ`.
//!
//! Munthe-Kaas (BIT 38, 1998) shows the method keeps the tableau's classical order; here the
//! full `dexp⁻¹` (closed form, not a truncated commutator series) is used, so no truncation order
//! needs to be matched to the tableau.
//!
//! # Lie-group Adams–Bashforth 4
//! On a uniform grid with spacing h, after three RKMK4 start-up steps:
//!
//! * vector part, the classical AB4: `y₁ = y₀ + h/24 (55 f₀ − 59 f₋₁ + 37 f₋₂ − 9 f₋₃)`;
//! * rotation, a 4th-order Magnus step in exponential coordinates about the step's start,
//!   restarted each step: the curvature on the step is extrapolated by the cubic through the four
//!   past grid curvatures `u₀, u₋₁, u₋₂, u₋₃`, evaluated at the two Gauss–Legendre points
//!   `c = ½ ∓ √3/6` (`u_a`, `u_b`), and
//!   `R₁ = R₀ exp(Ω̂)`, `Ω = h/2 (u_a + u_b) + (√3/12) h² u_a × u_b`.
//!
//! Both parts have local error O(h⁵), so the method is 4th-order (verified by the convergence
//! tests). One right-hand-side evaluation per step after start-up.
//!
//! # Adaptive Dormand–Prince 5(4)
//! RKMK with the Dormand–Prince tableau, propagating the 5th-order solution (local
//! extrapolation) and using the embedded 4th-order one for the error estimate. The error norm is
//! the max-norm over the rotation increment θ (rad), `p / L` and `u L` (dimensionless), each
//! component weighted by `tol (1 + |value|)`; the sensitivity blocks are integrated on the same
//! accepted steps but are *not* part of the error norm (so the Jacobian's step sequence is the
//! residual's). Steps follow the standard controller `h ← h · clamp(0.9 err^{−1/5}, 0.2, 5)`
//! (no growth right after a rejection); the last stage is reused as the next step's first (FSAL).

use super::variational::{RodEquations, U, Vector, vec3};
use cosserat_lie::so3;
use nalgebra::{Matrix3, Vector3};

/// An explicit Runge–Kutta method as data: `c`, strictly lower-triangular `A`, weights `b`, and
/// optionally embedded weights `b̂` for an error estimate `h Σ (bᵢ − b̂ᵢ) kᵢ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ButcherTableau<const S: usize> {
    /// Name and source.
    pub name: &'static str,
    /// Classical order of `b`.
    pub order: usize,
    /// Nodes `cᵢ`.
    pub c: [f64; S],
    /// Coefficients `aᵢⱼ` (`j < i`).
    pub a: [[f64; S]; S],
    /// Weights `bᵢ` of the propagated solution.
    pub b: [f64; S],
    /// Embedded weights `b̂ᵢ` (error estimator), if any.
    pub b_embedded: Option<[f64; S]>,
}

/// The classical 4th-order Runge–Kutta method (Kutta 1901; Hairer, Nørsett, Wanner, *Solving
/// ODEs I*, Table II.1.2).
pub const RK4: ButcherTableau<4> = ButcherTableau {
    name: "classical Runge–Kutta 4",
    order: 4,
    c: [0.0, 0.5, 0.5, 1.0],
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [0.5, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    b_embedded: None,
};

/// Dormand–Prince 5(4) (Dormand & Prince, J. Comput. Appl. Math. 6, 1980; Hairer, Nørsett,
/// Wanner, *Solving ODEs I*, Table II.5.2): 7 stages, FSAL, 5th-order `b`, 4th-order `b̂`.
pub const DORMAND_PRINCE_45: ButcherTableau<7> = ButcherTableau {
    name: "Dormand–Prince 5(4)",
    order: 5,
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
    ],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    b_embedded: Some(DORMAND_PRINCE_45_EMBEDDED),
};

/// The embedded 4th-order weights `b̂` of [`DORMAND_PRINCE_45`].
pub const DORMAND_PRINCE_45_EMBEDDED: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// The 4th-order Adams–Bashforth weights, newest first (`f₀, f₋₁, f₋₂, f₋₃`), over 24.
pub const ADAMS_BASHFORTH_4: [f64; 4] = [55.0 / 24.0, -59.0 / 24.0, 37.0 / 24.0, -9.0 / 24.0];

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

/// A point of the integration: arc length, rotation (base frame) and vector part.
#[derive(Clone, Copy, Debug)]
pub(crate) struct State {
    pub s: f64,
    pub r: Matrix3<f64>,
    pub y: Vector,
}

/// Why an integration failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum IntegrationFailure {
    /// The state or the error estimate became NaN or infinite.
    NonFinite,
    /// The adaptive step size fell below `1e-14 L` or the step limit was reached.
    StepSizeUnderflow,
}

/// Adaptive integrations give up after this many steps.
const MAX_ADAPTIVE_STEPS: usize = 200_000;

/// One RKMK step of `tab` from `cur` over `h`; returns the new state, the raw right-hand side at
/// the last stage (the new point when the tableau is FSAL) and the error estimate (if embedded).
/// `f0`, when given, is `f(cur)`, reused as the first stage.
#[inline]
fn rkmk_step<const S: usize>(
    tab: &ButcherTableau<S>,
    eq: &RodEquations,
    cur: &State,
    h: f64,
    variations: bool,
    f0: Option<&Vector>,
) -> (State, Vector, Option<(Vector3<f64>, Vector)>) {
    let mut k_theta = [Vector3::zeros(); S];
    let mut k_y = [Vector::zeros(); S];
    for i in 0..S {
        let mut theta = Vector3::zeros();
        let mut y = cur.y;
        for j in 0..i {
            let a = tab.a[i][j];
            if a != 0.0 {
                theta += k_theta[j] * (h * a);
                y += k_y[j] * (h * a);
            }
        }
        let u = vec3(&y, U);
        if i == 0 {
            k_theta[0] = u;
            k_y[0] = match f0 {
                Some(f) => *f,
                None => eq.rhs(cur.s, &cur.r, &y, variations),
            };
        } else {
            let r = cur.r * so3::exp_matrix(&theta);
            k_theta[i] = so3::right_jacobian_inverse(&theta) * u;
            k_y[i] = eq.rhs(cur.s + tab.c[i] * h, &r, &y, variations);
        }
    }
    let mut theta = Vector3::zeros();
    let mut y = cur.y;
    for i in 0..S {
        if tab.b[i] != 0.0 {
            theta += k_theta[i] * (h * tab.b[i]);
            y += k_y[i] * (h * tab.b[i]);
        }
    }
    let err = tab.b_embedded.map(|bh| {
        let mut et = Vector3::zeros();
        let mut ey = Vector::zeros();
        for i in 0..S {
            let d = tab.b[i] - bh[i];
            if d != 0.0 {
                et += k_theta[i] * (h * d);
                ey += k_y[i] * (h * d);
            }
        }
        (et, ey)
    });
    let next = State {
        s: cur.s + h,
        r: cur.r * so3::exp_matrix(&theta),
        y,
    };
    (next, k_y[S - 1], err)
}

/// Integrates from `init` through the ascending arc lengths `targets` (each in `[init.s, L]`),
/// calling `visit(i, state)` at each. Fixed-step methods march on the grid `s_k = k L / N` and
/// reach a target between grid points by one RKMK4 partial step from the grid point before it
/// (the grid march itself is not disturbed); the adaptive method clips its step to land on each
/// target exactly and continues from there.
pub(crate) fn integrate(
    kind: &IntegratorKind,
    eq: &RodEquations,
    init: &State,
    targets: &[f64],
    variations: bool,
    mut visit: impl FnMut(usize, &State),
) -> Result<(), IntegrationFailure> {
    match *kind {
        IntegratorKind::Rk4 { steps } => {
            fixed_grid(eq, steps, false, init, targets, variations, &mut visit)
        }
        IntegratorKind::AdamsBashforth4 { steps } => {
            fixed_grid(eq, steps, true, init, targets, variations, &mut visit)
        }
        IntegratorKind::DormandPrince45 { tolerance } => {
            adaptive(eq, tolerance, init, targets, variations, &mut visit)
        }
    }
}

fn finite(st: &State) -> bool {
    st.r.iter().all(|x| x.is_finite()) && st.y.iter().all(|x| x.is_finite())
}

/// Lagrange weights of the cubic through the nodes 0, −1, −2, −3 evaluated at `c`.
fn extrapolation_weights(c: f64) -> [f64; 4] {
    let mut w = [1.0; 4];
    for (j, wj) in w.iter_mut().enumerate() {
        let xj = -(j as f64);
        for m in 0..4 {
            if m != j {
                let xm = -(m as f64);
                *wj *= (c - xm) / (xj - xm);
            }
        }
    }
    w
}

/// The past right-hand sides and curvatures of the Adams–Bashforth method, newest first.
struct History {
    f: [Vector; 4],
    u: [Vector3<f64>; 4],
    len: usize,
}

impl History {
    fn push(&mut self, f: Vector, u: Vector3<f64>) {
        self.f.rotate_right(1);
        self.u.rotate_right(1);
        self.f[0] = f;
        self.u[0] = u;
        self.len = (self.len + 1).min(4);
    }
}

fn fixed_grid(
    eq: &RodEquations,
    steps: usize,
    adams_bashforth: bool,
    init: &State,
    targets: &[f64],
    variations: bool,
    visit: &mut dyn FnMut(usize, &State),
) -> Result<(), IntegrationFailure> {
    let length = eq.length;
    let n = steps.max(1);
    let grid = |k: usize| {
        if k == n {
            length
        } else {
            length * k as f64 / n as f64
        }
    };
    let h = length / n as f64;
    let slack = 1e-12 * length;
    let mut cur = *init;
    let mut k = 0;
    // Adams–Bashforth state.
    let gauss = [0.5 - 3f64.sqrt() / 6.0, 0.5 + 3f64.sqrt() / 6.0];
    let wa = extrapolation_weights(gauss[0]);
    let wb = extrapolation_weights(gauss[1]);
    let mut hist = History {
        f: [Vector::zeros(); 4],
        u: [Vector3::zeros(); 4],
        len: 0,
    };
    if adams_bashforth {
        hist.push(eq.rhs(cur.s, &cur.r, &cur.y, variations), vec3(&cur.y, U));
    }
    for (i, &t) in targets.iter().enumerate() {
        while k < n && grid(k + 1) <= t + slack {
            let s_next = grid(k + 1);
            let mut next = if adams_bashforth && hist.len == 4 {
                let mut y = cur.y;
                for (w, f) in ADAMS_BASHFORTH_4.iter().zip(&hist.f) {
                    y += f * (h * w);
                }
                let mut ua = Vector3::zeros();
                let mut ub = Vector3::zeros();
                for j in 0..4 {
                    ua += hist.u[j] * wa[j];
                    ub += hist.u[j] * wb[j];
                }
                let omega = (ua + ub) * (0.5 * h) + ua.cross(&ub) * (3f64.sqrt() / 12.0 * h * h);
                State {
                    s: s_next,
                    r: cur.r * so3::exp_matrix(&omega),
                    y,
                }
            } else {
                let f0 = if adams_bashforth {
                    Some(&hist.f[0])
                } else {
                    None
                };
                rkmk_step(&RK4, eq, &cur, s_next - cur.s, variations, f0).0
            };
            next.s = s_next;
            if !finite(&next) {
                return Err(IntegrationFailure::NonFinite);
            }
            cur = next;
            k += 1;
            if adams_bashforth {
                hist.push(eq.rhs(cur.s, &cur.r, &cur.y, variations), vec3(&cur.y, U));
            }
        }
        if t - cur.s > slack {
            let (mut part, _, _) = rkmk_step(&RK4, eq, &cur, t - cur.s, variations, None);
            part.s = t;
            if !finite(&part) {
                return Err(IntegrationFailure::NonFinite);
            }
            visit(i, &part);
        } else {
            visit(i, &cur);
        }
    }
    Ok(())
}

/// The scaled max-norm of the Dormand–Prince error estimate (see the module docs).
fn error_norm(
    eq: &RodEquations,
    tol: f64,
    cur: &State,
    next: &State,
    theta_inc: &Vector3<f64>,
    err: &(Vector3<f64>, Vector),
) -> f64 {
    let l = eq.length;
    let mut e = 0.0f64;
    for i in 0..3 {
        e = e.max(err.0[i].abs() / (tol * (1.0 + theta_inc[i].abs())));
        let p = cur.y[i].abs().max(next.y[i].abs()) / l;
        e = e.max(err.1[i].abs() / l / (tol * (1.0 + p)));
        let u = cur.y[U + i].abs().max(next.y[U + i].abs()) * l;
        e = e.max(err.1[U + i].abs() * l / (tol * (1.0 + u)));
    }
    if e.is_nan() { f64::INFINITY } else { e }
}

fn adaptive(
    eq: &RodEquations,
    tol: f64,
    init: &State,
    targets: &[f64],
    variations: bool,
    visit: &mut dyn FnMut(usize, &State),
) -> Result<(), IntegrationFailure> {
    let length = eq.length;
    let slack = 1e-12 * length;
    let h_min = 1e-14 * length;
    let mut cur = *init;
    let mut f_cur = eq.rhs(cur.s, &cur.r, &cur.y, variations);
    let mut h = (length * tol.powf(0.2)).min(length);
    let mut taken = 0;
    for (i, &t) in targets.iter().enumerate() {
        let mut rejected_last = false;
        while t - cur.s > slack {
            if taken >= MAX_ADAPTIVE_STEPS || h < h_min {
                return Err(IntegrationFailure::StepSizeUnderflow);
            }
            let remaining = t - cur.s;
            // Stretch a step that would leave a sliver (< 1 % of h) before the target.
            let (h_try, lands) = if h >= remaining * 0.99 {
                (remaining, true)
            } else {
                (h, false)
            };
            let (mut next, f_last, err) = rkmk_step(
                &DORMAND_PRINCE_45,
                eq,
                &cur,
                h_try,
                variations,
                Some(&f_cur),
            );
            let err = err.expect("Dormand–Prince has an embedded estimate");
            // θ increment of the step, for the error weights: log(R₀ᵀ R₁) ≈ h Σ bᵢ kθᵢ, small.
            let theta_inc = so3::vee(&(cur.r.tr_mul(&next.r)));
            let e = error_norm(eq, tol, &cur, &next, &theta_inc, &err);
            taken += 1;
            if e <= 1.0 {
                if lands {
                    next.s = t;
                }
                if !finite(&next) {
                    return Err(IntegrationFailure::NonFinite);
                }
                cur = next;
                f_cur = f_last;
                let grow = if e == 0.0 {
                    5.0
                } else {
                    (0.9 * e.powf(-0.2)).clamp(0.2, 5.0)
                };
                let grow = if rejected_last { grow.min(1.0) } else { grow };
                // Keep the controller's proposal when the step was clipped to a target.
                h = if lands {
                    h.max(h_try * grow)
                } else {
                    h_try * grow
                };
                rejected_last = false;
            } else {
                h = h_try * (0.9 * e.powf(-0.2)).clamp(0.2, 1.0);
                rejected_last = true;
            }
        }
        visit(i, &cur);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_tableau<const S: usize>(tab: &ButcherTableau<S>) {
        // Row sums equal c, weights sum to one, and the order conditions up to order 4.
        for i in 0..S {
            let row: f64 = tab.a[i].iter().sum();
            assert!((row - tab.c[i]).abs() < 1e-14, "{}: row {i}", tab.name);
            for j in i..S {
                assert_eq!(tab.a[i][j], 0.0, "{}: explicit", tab.name);
            }
        }
        let mut weights = vec![tab.b];
        weights.extend(tab.b_embedded);
        for b in weights {
            let sum = |f: &dyn Fn(usize) -> f64| (0..S).map(|i| b[i] * f(i)).sum::<f64>();
            let ac = |i: usize| (0..S).map(|j| tab.a[i][j] * tab.c[j]).sum::<f64>();
            let aac = |i: usize| (0..S).map(|j| tab.a[i][j] * ac(j)).sum::<f64>();
            let acc = |i: usize| {
                (0..S)
                    .map(|j| tab.a[i][j] * tab.c[j] * tab.c[j])
                    .sum::<f64>()
            };
            assert!((sum(&|_| 1.0) - 1.0).abs() < 1e-14);
            assert!((sum(&|i| tab.c[i]) - 0.5).abs() < 1e-14);
            assert!((sum(&|i| tab.c[i].powi(2)) - 1.0 / 3.0).abs() < 1e-14);
            assert!((sum(&ac) - 1.0 / 6.0).abs() < 1e-14);
            assert!((sum(&|i| tab.c[i].powi(3)) - 0.25).abs() < 1e-14);
            assert!((sum(&|i| tab.c[i] * ac(i)) - 0.125).abs() < 1e-14);
            assert!((sum(&acc) - 1.0 / 12.0).abs() < 1e-14);
            assert!((sum(&aac) - 1.0 / 24.0).abs() < 1e-14);
        }
    }

    #[test]
    fn tableaus_satisfy_order_conditions() {
        check_tableau(&RK4);
        check_tableau(&DORMAND_PRINCE_45);
        // The 5th-order weights also satisfy Σ bᵢ cᵢ⁴ = 1/5.
        let b = DORMAND_PRINCE_45.b;
        let s: f64 = (0..7).map(|i| b[i] * DORMAND_PRINCE_45.c[i].powi(4)).sum();
        assert!((s - 0.2).abs() < 1e-14);
    }

    #[test]
    fn adams_bashforth_weights_are_exact_for_cubics() {
        // ∫₀¹ q(σ) dσ = Σ wⱼ q(−j) for every cubic q.
        for p in 0..4 {
            let exact = 1.0 / (p as f64 + 1.0);
            let quad: f64 = (0..4)
                .map(|j| ADAMS_BASHFORTH_4[j] * (-(j as f64)).powi(p))
                .sum();
            assert!((quad - exact).abs() < 1e-14, "degree {p}");
        }
        // And the extrapolation weights reproduce cubics.
        let w = extrapolation_weights(0.3);
        let q = |x: f64| 1.0 - 2.0 * x + 0.5 * x * x * x;
        let v: f64 = (0..4).map(|j| w[j] * q(-(j as f64))).sum();
        assert!((v - q(0.3)).abs() < 1e-14);
    }
}
