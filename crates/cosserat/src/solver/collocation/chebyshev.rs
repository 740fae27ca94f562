//! Chebyshev collocation nodes on `[0, L]`, barycentric interpolation and the differentiation
//! matrix (collocation paper, sec. III, eqs. 6–11, and sec. V, eqs. 25–28).
//!
//! The nodes are the n + 1 zeros of `T_{n+1}` mapped to `[0, L]` by `x(s) = (2s − L)/L` (eq. 7),
//! numbered in increasing s:
//!
//! `c_k = L (1 − cos θ_k) / 2`, `θ_k = (2k + 1) π / (2n + 2)`, `k = 0 … n`.
//!
//! The interpolant of degree ≤ n through the nodal values is evaluated in the barycentric form
//! `p(x) = Σ_j (w_j / (x − x_j)) f_j / Σ_j (w_j / (x − x_j))` with the closed-form weights of the
//! first-kind Chebyshev points `w_k = (−1)^k sin θ_k`. This is the same polynomial as the modal
//! form `½ a₀ T₀ + Σ a_i T_i` with the coefficients of eq. 9 (eqs. 26–28 write it as `U_q = A B U_c`),
//! only evaluated in a numerically stabler way; the tests check both agree.
//!
//! The differentiation matrix (eq. 10/11, `d/ds` at the nodes of the interpolant) is, in
//! barycentric form, `D_ij = (w_j / w_i) / (c_i − c_j)` for `i ≠ j` and `D_ii = −Σ_{j≠i} D_ij`
//! (the "negative sum trick", exact for constants by construction); the tests check it against
//! eq. 11, `d_ii = ½ T''_{n+1}(c_i)/T'_{n+1}(c_i)`, `d_ij = T'_{n+1}(c_i)/((c_i − c_j) T'_{n+1}(c_j))`.

use std::f64::consts::PI;

/// The Chebyshev-zero collocation grid of one rod: nodes, barycentric weights, `D_n`.
#[derive(Clone, Debug, PartialEq)]
pub struct ChebyshevGrid {
    length: f64,
    /// Nodes `c_k` in s (m), increasing.
    nodes: Vec<f64>,
    /// Barycentric weights `w_k = (−1)^k sin θ_k`.
    weights: Vec<f64>,
    /// `D_n`, row-major (n+1)×(n+1), in 1/m.
    diff: Vec<f64>,
}

impl ChebyshevGrid {
    /// The grid of the zeros of `T_{n+1}` on `[0, length]` (`n + 1` nodes, polynomial degree n).
    ///
    /// # Panics
    /// If `n == 0` or `length` is not positive (the solver validates both before).
    ///
    /// # Example
    /// ```
    /// use approx::assert_relative_eq;
    /// use cosserat::solver::collocation::ChebyshevGrid;
    /// // n = 2: the zeros of T₃ are 0 and ±√3/2, i.e. s = L (1 ∓ √3/2)/2 and L/2.
    /// let g = ChebyshevGrid::new(2, 0.2);
    /// assert_relative_eq!(g.nodes()[1], 0.1, epsilon = 1e-15);
    /// assert_relative_eq!(g.nodes()[0], 0.1 * (1.0 - 3f64.sqrt() / 2.0), epsilon = 1e-15);
    /// // The largest Magnus step (collocation paper, Table II): 86.60 mm.
    /// assert_relative_eq!(g.max_step(), 0.0866025, epsilon = 1e-7);
    /// ```
    pub fn new(n: usize, length: f64) -> Self {
        assert!(n >= 1 && length > 0.0, "invalid Chebyshev grid");
        let m = n + 1;
        let theta = |k: usize| (2 * k + 1) as f64 * PI / (2 * m) as f64;
        let nodes: Vec<f64> = (0..m)
            .map(|k| 0.5 * length * (1.0 - theta(k).cos()))
            .collect();
        let weights: Vec<f64> = (0..m)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 } * theta(k).sin())
            .collect();
        let mut diff = vec![0.0; m * m];
        for i in 0..m {
            let mut sum = 0.0;
            for j in 0..m {
                if i != j {
                    let d = (weights[j] / weights[i]) / (nodes[i] - nodes[j]);
                    diff[i * m + j] = d;
                    sum += d;
                }
            }
            diff[i * m + i] = -sum;
        }
        Self {
            length,
            nodes,
            weights,
            diff,
        }
    }

    /// Polynomial degree n (the grid has n + 1 nodes).
    pub fn degree(&self) -> usize {
        self.nodes.len() - 1
    }

    /// Rod length L (m).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The nodes `c_0 < … < c_n` (m).
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// The differentiation matrix `D_n` (1/m), row-major `(n+1) × (n+1)`: `(D f)_i ≈ f'(c_i)`,
    /// exact for polynomials of degree ≤ n.
    pub fn differentiation_matrix(&self) -> &[f64] {
        &self.diff
    }

    /// The Lagrange basis values `ℓ_j(s)`, `j = 0 … n`, written into `out` (length n + 1), so that
    /// the interpolant is `p(s) = Σ_j ℓ_j(s) f_j`. Allocation-free.
    pub fn lagrange_basis(&self, s: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.nodes.len());
        if let Some(k) = self.nodes.iter().position(|&c| c == s) {
            out.fill(0.0);
            out[k] = 1.0;
            return;
        }
        let mut denom = 0.0;
        for j in 0..self.nodes.len() {
            let t = self.weights[j] / (s - self.nodes[j]);
            out[j] = t;
            denom += t;
        }
        let inv = 1.0 / denom;
        out.iter_mut().for_each(|x| *x *= inv);
    }

    /// The interpolant through `values` (one per node) at `s`. Allocation-free.
    ///
    /// # Example
    /// ```
    /// use approx::assert_relative_eq;
    /// use cosserat::solver::collocation::ChebyshevGrid;
    /// let g = ChebyshevGrid::new(3, 2.0);
    /// let f = |s: f64| 1.0 - s + 0.5 * s.powi(3);
    /// let v: Vec<f64> = g.nodes().iter().map(|&s| f(s)).collect();
    /// assert_relative_eq!(g.interpolate(&v, 2.0), f(2.0), epsilon = 1e-13);
    /// ```
    pub fn interpolate(&self, values: &[f64], s: f64) -> f64 {
        debug_assert_eq!(values.len(), self.nodes.len());
        if let Some(k) = self.nodes.iter().position(|&c| c == s) {
            return values[k];
        }
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..self.nodes.len() {
            let t = self.weights[j] / (s - self.nodes[j]);
            num += t * values[j];
            den += t;
        }
        num / den
    }

    /// The interpolant of a vector-valued function given by its nodal values `values(j)` at `s`.
    /// Allocation-free.
    pub fn interpolate_vector(
        &self,
        s: f64,
        values: impl Fn(usize) -> nalgebra::Vector3<f64>,
    ) -> nalgebra::Vector3<f64> {
        if let Some(k) = self.nodes.iter().position(|&c| c == s) {
            return values(k);
        }
        let mut num = nalgebra::Vector3::zeros();
        let mut den = 0.0;
        for j in 0..self.nodes.len() {
            let t = self.weights[j] / (s - self.nodes[j]);
            num += values(j) * t;
            den += t;
        }
        num / den
    }

    /// The j-th Magnus step boundary of `0, c_0, …, c_n, L` (`j = 0 … n + 2`; step j runs from
    /// boundary j to boundary j + 1, so step j ends at `c_j` for `j ≤ n`).
    pub fn step_boundary(&self, j: usize) -> f64 {
        match j {
            0 => 0.0,
            j if j <= self.nodes.len() => self.nodes[j - 1],
            _ => self.length,
        }
    }

    /// Number of Magnus steps, n + 2 (`0 → c_0 → … → c_n → L`).
    pub fn step_count(&self) -> usize {
        self.nodes.len() + 1
    }

    /// The largest Magnus step `max_j (s_{j+1} − s_j)` over `0, c_0, …, c_n, L` (m); the
    /// collocation paper's Table II lists it for L = 200 mm.
    pub fn max_step(&self) -> f64 {
        (0..self.step_count())
            .map(|j| self.step_boundary(j + 1) - self.step_boundary(j))
            .fold(0.0, f64::max)
    }
}

/// `T_k(x)`, `T_k'(x)` and `T_k''(x)` by the three-term recurrence (eq. 6) and its derivatives
/// (`T_k' = 2T_{k−1} + 2x T_{k−1}' − T_{k−2}'`, likewise for `T''`). For tests and eq. 11.
pub fn chebyshev_t(k: usize, x: f64) -> (f64, f64, f64) {
    let (mut t0, mut d0, mut e0) = (1.0, 0.0, 0.0);
    if k == 0 {
        return (t0, d0, e0);
    }
    let (mut t1, mut d1, mut e1) = (x, 1.0, 0.0);
    for _ in 1..k {
        let t2 = 2.0 * x * t1 - t0;
        let d2 = 2.0 * t1 + 2.0 * x * d1 - d0;
        let e2 = 4.0 * d1 + 2.0 * x * e1 - e0;
        (t0, d0, e0) = (t1, d1, e1);
        (t1, d1, e1) = (t2, d2, e2);
    }
    (t1, d1, e1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(coef: &[f64], s: f64) -> (f64, f64) {
        let (mut v, mut d) = (0.0, 0.0);
        for c in coef.iter().rev() {
            d = d * s + v;
            v = v * s + c;
        }
        (v, d)
    }

    #[test]
    fn nodes_are_zeros_of_t_n_plus_1() {
        for n in [1, 2, 5, 10, 33] {
            let g = ChebyshevGrid::new(n, 0.7);
            for (k, &c) in g.nodes().iter().enumerate() {
                let x = 2.0 * c / 0.7 - 1.0;
                assert!(chebyshev_t(n + 1, x).0.abs() < 1e-12, "n={n} k={k}");
                if k > 0 {
                    assert!(c > g.nodes()[k - 1]);
                }
            }
        }
    }

    #[test]
    fn interpolation_and_differentiation_are_exact_up_to_degree_n() {
        for n in [2, 5, 10, 20] {
            let length = 0.3;
            let g = ChebyshevGrid::new(n, length);
            let m = n + 1;
            for deg in 0..=n {
                // A polynomial of exactly this degree with O(1) values on [0, L].
                let coef: Vec<f64> = (0..=deg)
                    .map(|i| (0.7 + 0.3 * i as f64).sin() / length.powi(i as i32))
                    .collect();
                let v: Vec<f64> = g.nodes().iter().map(|&s| poly(&coef, s).0).collect();
                for s in [0.0, 0.013, 0.5 * length, 0.291, length] {
                    let p = g.interpolate(&v, s);
                    assert!(
                        (p - poly(&coef, s).0).abs() < 1e-12,
                        "n={n} deg={deg} s={s}"
                    );
                }
                let d = g.differentiation_matrix();
                for i in 0..m {
                    let di: f64 = (0..m).map(|j| d[i * m + j] * v[j]).sum();
                    let exact = poly(&coef, g.nodes()[i]).1;
                    assert!(
                        (di - exact).abs() < 1e-10 * n as f64 / length,
                        "n={n} deg={deg}"
                    );
                }
            }
        }
    }

    #[test]
    fn differentiation_matrix_matches_eq_11() {
        for n in [2, 6, 10] {
            let length = 0.2;
            let g = ChebyshevGrid::new(n, length);
            let m = n + 1;
            let dxds = 2.0 / length;
            let d = g.differentiation_matrix();
            for i in 0..m {
                let xi = 2.0 * g.nodes()[i] / length - 1.0;
                let (_, ti1, ti2) = chebyshev_t(m, xi);
                for j in 0..m {
                    let xj = 2.0 * g.nodes()[j] / length - 1.0;
                    let (_, tj1, _) = chebyshev_t(m, xj);
                    let eq11 = if i == j {
                        0.5 * ti2 / ti1 * dxds
                    } else {
                        ti1 / ((g.nodes()[i] - g.nodes()[j]) * tj1)
                    };
                    let scale = 1.0 + eq11.abs();
                    assert!(
                        (d[i * m + j] - eq11).abs() < 1e-11 * scale,
                        "n={n} i={i} j={j}"
                    );
                }
            }
        }
    }

    #[test]
    fn barycentric_matches_modal_form_eqs_8_9() {
        let n = 7;
        let length = 0.2;
        let g = ChebyshevGrid::new(n, length);
        let v: Vec<f64> = g
            .nodes()
            .iter()
            .map(|&s| (8.0 * s / length).sin())
            .collect();
        let x_of = |s: f64| 2.0 * s / length - 1.0;
        // Modal coefficients a_i of eq. 9, then eq. 8.
        let a: Vec<f64> = (0..=n)
            .map(|i| {
                2.0 / (n + 1) as f64
                    * (0..=n)
                        .map(|k| v[k] * chebyshev_t(i, x_of(g.nodes()[k])).0)
                        .sum::<f64>()
            })
            .collect();
        for s in [0.0, 0.031, 0.1, 0.17, 0.2] {
            let modal = 0.5 * a[0]
                + (1..=n)
                    .map(|i| a[i] * chebyshev_t(i, x_of(s)).0)
                    .sum::<f64>();
            assert!((modal - g.interpolate(&v, s)).abs() < 1e-13, "s={s}");
        }
    }

    #[test]
    fn max_step_matches_table_ii() {
        // Collocation paper, Table II (L = 200 mm): h_max for n = 2, 4, 6, 8, 10, in mm.
        for (n, h_mm) in [(2, 86.60), (4, 58.78), (6, 43.38), (8, 34.20), (10, 28.17)] {
            let h = ChebyshevGrid::new(n, 0.2).max_step() * 1e3;
            assert!((h - h_mm).abs() < 0.01, "n={n}: {h}");
        }
    }
}
