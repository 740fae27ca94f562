//! Explicit Runge–Kutta methods and the Adams–Bashforth weights, as data.

/// An explicit Runge–Kutta method with `S` stages as data: nodes `c`, strictly lower-triangular
/// `A`, weights `b`, and optionally embedded weights `b̂` for an error estimate
/// `h Σ (bᵢ − b̂ᵢ) kᵢ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ButcherTableau<const S: usize> {
    /// Name and source.
    pub name: &'static str,
    /// Classical order of `b`.
    pub order: usize,
    /// Nodes `cᵢ`.
    pub c: [f64; S],
    /// Coefficients `aᵢⱼ` (zero for `j ≥ i`).
    pub a: [[f64; S]; S],
    /// Weights `bᵢ` of the propagated solution.
    pub b: [f64; S],
    /// Embedded weights `b̂ᵢ` (error estimator), if any.
    pub b_embedded: Option<[f64; S]>,
}

impl<const S: usize> ButcherTableau<S> {
    /// Stages a step without error estimate needs: up to the last non-zero weight (the FSAL
    /// stage of Dormand–Prince and Bogacki–Shampine only serves the error estimate).
    pub fn fixed_step_stages(&self) -> usize {
        self.b.iter().rposition(|&b| b != 0.0).map_or(0, |i| i + 1)
    }

    /// Whether the last stage is evaluated at the step's new point (`c = 1` and the last row of
    /// `A` equal to `b`: "first same as last"), so that it can serve as the next step's first.
    pub fn first_same_as_last(&self) -> bool {
        S > 0 && self.c[S - 1] == 1.0 && self.a[S - 1] == self.b
    }
}

/// The classical 4th-order Runge–Kutta method (Kutta 1901; Hairer, Nørsett & Wanner, *Solving
/// ODEs I*, Table II.1.2).
pub const RK4: ButcherTableau<4> = ButcherTableau {
    name: "classical Runge–Kutta 4 (Kutta 1901)",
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

/// Dormand–Prince 5(4) (Dormand & Prince, J. Comput. Appl. Math. 6, 1980; Hairer, Nørsett &
/// Wanner, *Solving ODEs I*, Table II.5.2): 7 stages, first same as last, 5th-order `b`,
/// 4th-order `b̂`.
pub const DORMAND_PRINCE_45: ButcherTableau<7> = ButcherTableau {
    name: "Dormand–Prince 5(4) (Dormand & Prince 1980)",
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
        DORMAND_PRINCE_45_WEIGHTS,
    ],
    b: DORMAND_PRINCE_45_WEIGHTS,
    b_embedded: Some(DORMAND_PRINCE_45_EMBEDDED),
};

/// The 5th-order weights `b` of [`DORMAND_PRINCE_45`] (also its last row of `A`).
const DORMAND_PRINCE_45_WEIGHTS: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];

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

/// The continuous extension of [`DORMAND_PRINCE_45`] (Dormand & Prince 1986; Hairer, Nørsett &
/// Wanner, *Solving ODEs I*, §II.6, the dense output of their code `DOPRI5`): for σ ∈ [0, 1],
///
/// `y(s₀ + σh) ≈ y₀ + h Σᵢ wᵢ(σ) kᵢ`, with
/// `wᵢ(σ) = σ bᵢ + σ(1−σ) (δᵢ₁ − bᵢ) + σ²(1−σ) (2bᵢ − δᵢ₁ − δᵢ₇) + σ²(1−σ)² dᵢ`,
///
/// quartic polynomials in σ built from the step's seven stages, the last being the rate at the
/// new point (first same as last: no extra evaluation). It is of **order 4**: its local error
/// is O(h⁵) at every σ (O(h⁶) at σ = 1, where `w(1) = b`, the 5th-order step), so over a pass
/// its values are as accurate as the 5th-order steps' ends, O(h⁵) globally
/// (Hairer, Nørsett & Wanner I, Thm. II.6.2). The `dᵢ` are these constants.
pub const DORMAND_PRINCE_45_DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// The weights `wᵢ(σ)` of [`DORMAND_PRINCE_45_DENSE`] at σ ∈ [0, 1] (`w(0) = 0`, `w(1) = b`).
pub fn dormand_prince_45_dense_weights(sigma: f64) -> [f64; 7] {
    let b = DORMAND_PRINCE_45.b;
    let d = DORMAND_PRINCE_45_DENSE;
    let s1 = 1.0 - sigma;
    let (a, bb, c, dd) = (sigma, sigma * s1, sigma * sigma * s1, (sigma * s1).powi(2));
    std::array::from_fn(|i| {
        let first = if i == 0 { 1.0 } else { 0.0 };
        let last = if i == 6 { 1.0 } else { 0.0 };
        a * b[i] + bb * (first - b[i]) + c * (2.0 * b[i] - first - last) + dd * d[i]
    })
}

/// Bogacki & Shampine, "A 3(2) pair of Runge–Kutta formulas", Appl. Math. Lett. 2 (1989):
/// 3rd-order propagated weights, 2nd-order embedded, first same as last.
pub const BOGACKI_SHAMPINE_32: ButcherTableau<4> = ButcherTableau {
    name: "Bogacki–Shampine 3(2) (Bogacki & Shampine 1989)",
    order: 3,
    c: [0.0, 0.5, 0.75, 1.0],
    a: [
        [0.0, 0.0, 0.0, 0.0],
        [0.5, 0.0, 0.0, 0.0],
        [0.0, 0.75, 0.0, 0.0],
        [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    ],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    b_embedded: Some([7.0 / 24.0, 0.25, 1.0 / 3.0, 0.125]),
};

/// The 4th-order Adams–Bashforth weights, newest first (`f₀, f₋₁, f₋₂, f₋₃`):
/// `(55, −59, 37, −9) / 24` (Hairer, Nørsett & Wanner I, §III.1).
pub const ADAMS_BASHFORTH_4: [f64; 4] = [55.0 / 24.0, -59.0 / 24.0, 37.0 / 24.0, -9.0 / 24.0];

/// Lagrange weights of the cubic through the nodes 0, −1, −2, −3 evaluated at `c`.
pub(crate) fn extrapolation_weights(c: f64) -> [f64; 4] {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Row sums equal c, explicit, and the order conditions up to order `max_order` (≤ 4) of
    /// every weight vector.
    fn check_tableau<const S: usize>(tab: &ButcherTableau<S>, orders: &[usize]) {
        for i in 0..S {
            let row: f64 = tab.a[i].iter().sum();
            assert!((row - tab.c[i]).abs() < 1e-14, "{}: row {i}", tab.name);
            for j in i..S {
                assert_eq!(tab.a[i][j], 0.0, "{}: explicit", tab.name);
            }
        }
        let mut weights = vec![tab.b];
        weights.extend(tab.b_embedded);
        for (b, &order) in weights.into_iter().zip(orders) {
            let sum = |f: &dyn Fn(usize) -> f64| (0..S).map(|i| b[i] * f(i)).sum::<f64>();
            let ac = |i: usize| (0..S).map(|j| tab.a[i][j] * tab.c[j]).sum::<f64>();
            let aac = |i: usize| (0..S).map(|j| tab.a[i][j] * ac(j)).sum::<f64>();
            let acc = |i: usize| {
                (0..S)
                    .map(|j| tab.a[i][j] * tab.c[j] * tab.c[j])
                    .sum::<f64>()
            };
            let mut conditions: Vec<(f64, f64)> = vec![(sum(&|_| 1.0), 1.0)];
            if order >= 2 {
                conditions.push((sum(&|i| tab.c[i]), 0.5));
            }
            if order >= 3 {
                conditions.push((sum(&|i| tab.c[i].powi(2)), 1.0 / 3.0));
                conditions.push((sum(&ac), 1.0 / 6.0));
            }
            if order >= 4 {
                conditions.push((sum(&|i| tab.c[i].powi(3)), 0.25));
                conditions.push((sum(&|i| tab.c[i] * ac(i)), 0.125));
                conditions.push((sum(&acc), 1.0 / 12.0));
                conditions.push((sum(&aac), 1.0 / 24.0));
            }
            for (k, (got, want)) in conditions.into_iter().enumerate() {
                assert!((got - want).abs() < 1e-14, "{}: condition {k}", tab.name);
            }
        }
    }

    #[test]
    fn tableaus_satisfy_order_conditions() {
        check_tableau(&RK4, &[4]);
        check_tableau(&DORMAND_PRINCE_45, &[4, 4]);
        check_tableau(&BOGACKI_SHAMPINE_32, &[3, 2]);
        // The 5th-order weights also satisfy Σ bᵢ cᵢ⁴ = 1/5.
        let b = DORMAND_PRINCE_45.b;
        let s: f64 = (0..7).map(|i| b[i] * DORMAND_PRINCE_45.c[i].powi(4)).sum();
        assert!((s - 0.2).abs() < 1e-14);
        assert!(DORMAND_PRINCE_45.first_same_as_last());
        assert!(BOGACKI_SHAMPINE_32.first_same_as_last());
        assert!(!RK4.first_same_as_last());
        assert_eq!(DORMAND_PRINCE_45.fixed_step_stages(), 6);
        assert_eq!(RK4.fixed_step_stages(), 4);
    }

    /// The continuous extension's order conditions up to order 4 at several σ
    /// (`Σ wᵢ(σ) Φᵢ = σ^ρ(t) / γ(t)` for each tree t of order ≤ 4), its ends `w(0) = 0`,
    /// `w(1) = b`, and that order 5 fails (it is of order 4, not 5).
    #[test]
    fn the_dense_output_has_order_four() {
        let tab = DORMAND_PRINCE_45;
        let (a, c) = (tab.a, tab.c);
        let ac = |i: usize| (0..7).map(|j| a[i][j] * c[j]).sum::<f64>();
        let acc = |i: usize| (0..7).map(|j| a[i][j] * c[j] * c[j]).sum::<f64>();
        let aac = |i: usize| (0..7).map(|j| a[i][j] * ac(j)).sum::<f64>();
        for sigma in [0.1, 0.37, 0.5, 0.8, 1.0] {
            let w = dormand_prince_45_dense_weights(sigma);
            let sum = |f: &dyn Fn(usize) -> f64| (0..7).map(|i| w[i] * f(i)).sum::<f64>();
            let conditions = [
                (sum(&|_| 1.0), sigma),
                (sum(&|i| c[i]), sigma.powi(2) / 2.0),
                (sum(&|i| c[i] * c[i]), sigma.powi(3) / 3.0),
                (sum(&ac), sigma.powi(3) / 6.0),
                (sum(&|i| c[i].powi(3)), sigma.powi(4) / 4.0),
                (sum(&|i| c[i] * ac(i)), sigma.powi(4) / 8.0),
                (sum(&acc), sigma.powi(4) / 12.0),
                (sum(&aac), sigma.powi(4) / 24.0),
            ];
            for (k, (got, want)) in conditions.into_iter().enumerate() {
                assert!((got - want).abs() < 1e-14, "σ = {sigma}: condition {k}");
            }
            if sigma < 1.0 {
                let fifth = sum(&|i| c[i].powi(4)) - sigma.powi(5) / 5.0;
                assert!(fifth.abs() > 1e-6, "σ = {sigma}: order 5 holds ({fifth:e})");
            }
        }
        assert!(
            dormand_prince_45_dense_weights(0.0)
                .iter()
                .all(|&v| v == 0.0)
        );
        let w1 = dormand_prince_45_dense_weights(1.0);
        for i in 0..7 {
            assert!((w1[i] - DORMAND_PRINCE_45.b[i]).abs() < 1e-15);
        }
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
