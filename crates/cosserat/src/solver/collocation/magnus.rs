//! Fourth- and sixth-order Magnus steps by Gauss–Legendre quadrature (collocation paper, sec. IV,
//! eqs. 14–24), for the **body-twist** equation `T' = T X(s)`.
//!
//! On a step `[a, a + h]` the ν Gauss–Legendre points `t_k ∈ (0, 1)` give the quadrature values
//! `X_k = h X(a + t_k h)` (eq. 19); the change of basis of eqs. 20–21,
//! `Σ_i (t_k − ½)^{i−1} Y_i = X_k`, turns them into `Y_i = h^i X^{(i−1)}(a + h/2)/(i−1)! + …`, and
//! the step is `T(a + h) = T(a) exp(Ψ)` with (eqs. 22, 23)
//!
//! * order 4, ν = 2: `Ψ = Y₁ + 1/12 [Y₁, Y₂]`,
//! * order 6, ν = 3: `Ψ = Y₁ + 1/12 Y₃ + 1/12 [Y₁, Y₂] − 1/240 [Y₂, Y₃] + 1/360 [Y₁, [Y₁, Y₃]]
//!   − 1/240 [Y₂, [Y₁, Y₂]] − 1/720 [Y₁, [Y₁, [Y₁, Y₂]]]`.
//!
//! **Sign note.** Iserles et al. (the paper's \[33\]) state the expansion for `Y' = A Y`. Writing
//! `Z = T⁻¹` gives `Z' = (−X) Z`, so `Ψ[X] = −Ω[−X]`: every term with an *even* number of
//! factors changes sign (e.g. `Ω^{[4]} = Y₁ − 1/12 [Y₁, Y₂]` for `Y' = AY`). The formulas above,
//! as printed in eqs. 22–23 of the collocation paper, are already the body-twist forms; the order
//! test in this module integrates `T' = T X` against a fine Runge–Kutta solution and checks the
//! error ratios 16 and 64 under step halving (and that the `Y' = AY` signs lose the order).
//!
//! Each scheme is data ([`MagnusScheme`]): its quadrature nodes and weights, the inverse of the
//! Vandermonde matrix of eq. 21 and its terms as right-nested brackets of the `Y_i`. The bracket
//! on se(3) is the matrix commutator, `[(ω₁, v₁), (ω₂, v₂)] = (ω₁ × ω₂, ω₁ × v₂ − ω₂ × v₁)`; the
//! angular part of Ψ depends only on the angular parts of the `Y_i`, which is what makes the
//! rotations, and hence the collocation residual, a pure so(3) computation.

use cosserat_lie::{Twist, so3};
use nalgebra::{Matrix3, Vector3};

/// The order of the Magnus expansion used for each step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum MagnusOrder {
    /// Fourth order, ν = 2 Gauss–Legendre points per step (eq. 22).
    Four,
    /// Sixth order, ν = 3 Gauss–Legendre points per step (eq. 23).
    #[default]
    Six,
}

impl MagnusOrder {
    /// The scheme (nodes, weights, terms) of this order.
    pub fn scheme(self) -> &'static MagnusScheme {
        match self {
            Self::Four => &ORDER_4,
            Self::Six => &ORDER_6,
        }
    }

    /// The order as a number (4 or 6).
    pub fn as_number(self) -> usize {
        match self {
            Self::Four => 4,
            Self::Six => 6,
        }
    }
}

/// One term `coefficient · [Y_{w₀}, [Y_{w₁}, [… , Y_{w_k}]]]` of a Magnus quadrature rule
/// (indices 0-based: `word = [0, 1]` is `[Y₁, Y₂]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagnusTerm {
    /// Its coefficient.
    pub coefficient: f64,
    /// The right-nested bracket word (at most 4 letters).
    pub word: &'static [usize],
}

/// A Magnus quadrature rule (collocation paper eqs. 19–23), as data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagnusScheme {
    /// Order of accuracy (local error `O(h^{order+1})`).
    pub order: usize,
    /// Gauss–Legendre nodes `t_k` on `[0, 1]` (ν of them).
    pub nodes: &'static [f64],
    /// Gauss–Legendre weights on `[0, 1]` (they sum to 1).
    pub weights: &'static [f64],
    /// `V⁻¹` of eq. 21, row-major ν × ν: `Y_i = Σ_k V⁻¹_{ik} X_k`.
    pub vandermonde_inverse: &'static [f64],
    /// The terms of Ψ (eq. 22 or 23).
    pub terms: &'static [MagnusTerm],
}

const S3: f64 = 1.732_050_807_568_877_2; // √3
const S15: f64 = 3.872_983_346_207_417; // √15

/// Eq. 22: ν = 2, `t = ½ ∓ √3/6`; `Y₁ = (X₁ + X₂)/2`, `Y₂ = √3 (X₂ − X₁)`.
static ORDER_4: MagnusScheme = MagnusScheme {
    order: 4,
    nodes: &[0.5 - S3 / 6.0, 0.5 + S3 / 6.0],
    weights: &[0.5, 0.5],
    vandermonde_inverse: &[0.5, 0.5, -S3, S3],
    terms: &[
        MagnusTerm {
            coefficient: 1.0,
            word: &[0],
        },
        MagnusTerm {
            coefficient: 1.0 / 12.0,
            word: &[0, 1],
        },
    ],
};

/// Eq. 23: ν = 3, `t = ½ − √15/10, ½, ½ + √15/10`; `Y₁ = X₂`, `Y₂ = √15/3 (X₃ − X₁)`,
/// `Y₃ = 10/3 (X₁ − 2X₂ + X₃)`.
static ORDER_6: MagnusScheme = MagnusScheme {
    order: 6,
    nodes: &[0.5 - S15 / 10.0, 0.5, 0.5 + S15 / 10.0],
    weights: &[5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0],
    vandermonde_inverse: &[
        0.0,
        1.0,
        0.0,
        -S15 / 3.0,
        0.0,
        S15 / 3.0,
        10.0 / 3.0,
        -20.0 / 3.0,
        10.0 / 3.0,
    ],
    terms: &[
        MagnusTerm {
            coefficient: 1.0,
            word: &[0],
        },
        MagnusTerm {
            coefficient: 1.0 / 12.0,
            word: &[2],
        },
        MagnusTerm {
            coefficient: 1.0 / 12.0,
            word: &[0, 1],
        },
        MagnusTerm {
            coefficient: -1.0 / 240.0,
            word: &[1, 2],
        },
        MagnusTerm {
            coefficient: 1.0 / 360.0,
            word: &[0, 0, 2],
        },
        MagnusTerm {
            coefficient: -1.0 / 240.0,
            word: &[1, 0, 1],
        },
        MagnusTerm {
            coefficient: -1.0 / 720.0,
            word: &[0, 0, 0, 1],
        },
    ],
};

/// Most quadrature points of any scheme here.
pub const MAX_POINTS: usize = 3;
const MAX_WORD: usize = 4;

impl MagnusScheme {
    /// Number of quadrature points ν.
    pub fn points(&self) -> usize {
        self.nodes.len()
    }

    /// The documented panic of the slice-taking methods, with the numbers.
    #[inline]
    fn check_points(&self, method: &str, len: usize) {
        assert!(
            len >= self.points(),
            "MagnusScheme::{method}: {len} entries for {} quadrature points",
            self.points()
        );
    }

    /// `Y_i = Σ_k V⁻¹_{ik} X_k` (eq. 21) for twists.
    ///
    /// # Panics
    /// If `x` or `y` holds fewer than [`Self::points`] entries (a caller's programming error: the
    /// collocation solver passes exactly ν; no file, CLI or solver input reaches this with
    /// fewer).
    pub fn change_of_basis(&self, x: &[Twist], y: &mut [Twist]) {
        assert!(
            x.len() >= self.points() && y.len() >= self.points(),
            "MagnusScheme::change_of_basis: {} / {} twists for {} points",
            x.len(),
            y.len(),
            self.points()
        );
        let nu = self.points();
        for i in 0..nu {
            let mut acc = Twist::default();
            for k in 0..nu {
                acc = acc + x[k].scale(self.vandermonde_inverse[i * nu + k]);
            }
            y[i] = acc;
        }
    }

    /// `Ψ(Y₁, …, Y_ν)` on se(3) (eq. 22 or 23).
    ///
    /// # Panics
    /// If `y` holds fewer than [`Self::points`] entries (a caller's programming error: the
    /// collocation solver passes exactly ν; no file, CLI or solver input reaches this with
    /// fewer).
    pub fn psi(&self, y: &[Twist]) -> Twist {
        self.check_points("psi", y.len());
        let mut psi = Twist::default();
        for term in self.terms {
            let (last, rest) = term.word.split_last().expect("non-empty word");
            let mut v = y[*last];
            for &w in rest.iter().rev() {
                v = y[w].bracket(&v);
            }
            psi = psi + v.scale(term.coefficient);
        }
        psi
    }

    /// The angular part of Ψ from the angular parts `a_i` of the `Y_i`, and its derivatives
    /// `∂ψ_ω/∂a_i` (3 × 3 each) written into `d[i]`.
    ///
    /// For a word `f = a_{w₀} × (a_{w₁} × (… × a_{w_k}))` with inner products
    /// `r_p = a_{w_p} × r_{p+1}`, `r_k = a_{w_k}`, and prefixes `P_p = â_{w₀} ⋯ â_{w_{p−1}}`:
    /// `∂f/∂a_{w_p} = −P_p r̂_{p+1}` for `p < k`, and `P_k` for the last letter.
    ///
    /// # Panics
    /// If `a` or `d` holds fewer than [`Self::points`] entries (a caller's programming error: the
    /// collocation solver passes exactly ν; no file, CLI or solver input reaches this with
    /// fewer).
    pub fn rotation_with_derivative(
        &self,
        a: &[Vector3<f64>],
        d: &mut [Matrix3<f64>],
    ) -> Vector3<f64> {
        self.check_points("rotation_with_derivative", a.len().min(d.len()));
        let nu = self.points();
        for di in d.iter_mut().take(nu) {
            *di = Matrix3::zeros();
        }
        let mut psi = Vector3::zeros();
        let mut r = [Vector3::zeros(); MAX_WORD];
        for term in self.terms {
            let word = term.word;
            let k = word.len() - 1;
            r[k] = a[word[k]];
            for p in (0..k).rev() {
                r[p] = a[word[p]].cross(&r[p + 1]);
            }
            psi += r[0] * term.coefficient;
            let mut prefix = Matrix3::identity() * term.coefficient;
            for p in 0..k {
                d[word[p]] -= prefix * so3::hat(&r[p + 1]);
                prefix *= so3::hat(&a[word[p]]);
            }
            d[word[k]] += prefix;
        }
        psi
    }

    /// The directional derivative `δΨ = Σ_i ∂Ψ/∂Y_i · δY_i` of [`MagnusScheme::psi`] on se(3)
    /// (angular and linear parts), by the product rule on each right-nested word: with
    /// `r_k = Y_{w_k}`, `r_p = [Y_{w_p}, r_{p+1}]`, `δr_k = δY_{w_k}` and
    /// `δr_p = [δY_{w_p}, r_{p+1}] + [Y_{w_p}, δr_{p+1}]`, `δΨ = Σ coefficient · δr_0`.
    ///
    /// # Panics
    /// If `y` or `dy` holds fewer than [`Self::points`] entries (a caller's programming error: the
    /// collocation solver passes exactly ν; no file, CLI or solver input reaches this with
    /// fewer).
    pub fn psi_derivative(&self, y: &[Twist], dy: &[Twist]) -> Twist {
        self.check_points("psi_derivative", y.len().min(dy.len()));
        let mut out = Twist::default();
        let mut r = [Twist::default(); MAX_WORD];
        for term in self.terms {
            let word = term.word;
            let k = word.len() - 1;
            r[k] = y[word[k]];
            for p in (0..k).rev() {
                r[p] = y[word[p]].bracket(&r[p + 1]);
            }
            let mut d = dy[word[k]];
            for p in (0..k).rev() {
                d = dy[word[p]].bracket(&r[p + 1]) + y[word[p]].bracket(&d);
            }
            out = out + d.scale(term.coefficient);
        }
        out
    }

    /// `Ψ(Y)` and its directional derivatives along each of the directions `dy[c]` (written
    /// into `out[c]`), sharing the brackets of Ψ between the directions: the same values as
    /// [`MagnusScheme::psi`] and [`MagnusScheme::psi_derivative`].
    ///
    /// # Panics
    /// If `y` holds fewer than [`Self::points`] entries (a caller's programming error: the
    /// collocation solver passes exactly ν; no file, CLI or solver input reaches this with
    /// fewer). Directions beyond `out.len()` are ignored.
    pub fn psi_with_derivatives(
        &self,
        y: &[Twist],
        dy: &[[Twist; MAX_POINTS]],
        out: &mut [Twist],
    ) -> Twist {
        self.check_points("psi_with_derivatives", y.len());
        let mut psi = Twist::default();
        for o in out.iter_mut() {
            *o = Twist::default();
        }
        let mut r = [Twist::default(); MAX_WORD];
        for term in self.terms {
            let word = term.word;
            let k = word.len() - 1;
            r[k] = y[word[k]];
            for p in (0..k).rev() {
                r[p] = y[word[p]].bracket(&r[p + 1]);
            }
            psi = psi + r[0].scale(term.coefficient);
            for (o, d) in out.iter_mut().zip(dy) {
                let mut v = d[word[k]];
                for p in (0..k).rev() {
                    v = d[word[p]].bracket(&r[p + 1]) + y[word[p]].bracket(&v);
                }
                *o = *o + v.scale(term.coefficient);
            }
        }
        psi
    }

    /// One step `T(a + h) = T(a) exp(Ψ)` of `T' = T X(s)` for the rod twist `X(s) = (u(s), e₃)`
    /// with the curvature `u` given as a function of s: returns Ψ (body frame at `a`).
    pub fn rod_step(&self, a: f64, h: f64, u: impl Fn(f64) -> Vector3<f64>) -> Twist {
        let mut x = [Twist::default(); MAX_POINTS];
        let mut y = [Twist::default(); MAX_POINTS];
        for (k, t) in self.nodes.iter().enumerate() {
            x[k] = Twist::new(u(a + t * h) * h, Vector3::z() * h);
        }
        self.change_of_basis(&x[..self.points()], &mut y[..self.points()]);
        self.psi(&y[..self.points()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cosserat_lie::se3;
    use nalgebra::IsometryMatrix3;

    fn u_smooth(s: f64) -> Vector3<f64> {
        Vector3::new(
            2.0 * (3.0 * s).sin() + 1.0,
            -1.5 * (2.0 * s).cos(),
            0.8 * s * s - 0.5,
        )
    }

    /// Fine classical RK4 on `R' = R û`, `p' = R e₃`.
    fn rk4(
        u: impl Fn(f64) -> Vector3<f64>,
        length: f64,
        steps: usize,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let f = |s: f64, r: &Matrix3<f64>| (r * so3::hat(&u(s)), r * Vector3::z());
        let h = length / steps as f64;
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..steps {
            let s = i as f64 * h;
            let (k1r, k1p) = f(s, &r);
            let (k2r, k2p) = f(s + h / 2.0, &(r + k1r * (h / 2.0)));
            let (k3r, k3p) = f(s + h / 2.0, &(r + k2r * (h / 2.0)));
            let (k4r, k4p) = f(s + h, &(r + k3r * h));
            r += (k1r + k2r * 2.0 + k3r * 2.0 + k4r) * (h / 6.0);
            p += (k1p + k2p * 2.0 + k3p * 2.0 + k4p) * (h / 6.0);
        }
        (r, p)
    }

    fn magnus(scheme: &MagnusScheme, length: f64, steps: usize) -> IsometryMatrix3<f64> {
        let h = length / steps as f64;
        let mut t = IsometryMatrix3::identity();
        for i in 0..steps {
            t *= se3::exp(&scheme.rod_step(i as f64 * h, h, u_smooth));
        }
        t
    }

    fn errors(scheme: &MagnusScheme) -> Vec<f64> {
        let (r_ref, p_ref) = rk4(u_smooth, 1.0, 20_000);
        [4, 8, 16, 32]
            .iter()
            .map(|&n| {
                let t = magnus(scheme, 1.0, n);
                (t.rotation.matrix() - r_ref).norm() + (t.translation.vector - p_ref).norm()
            })
            .collect()
    }

    #[test]
    fn vandermonde_inverse_inverts_eq_21() {
        for scheme in [&ORDER_4, &ORDER_6] {
            let nu = scheme.points();
            for i in 0..nu {
                for j in 0..nu {
                    let s: f64 = (0..nu)
                        .map(|k| {
                            scheme.vandermonde_inverse[i * nu + k]
                                * (scheme.nodes[k] - 0.5).powi(j as i32)
                        })
                        .sum();
                    assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
                }
            }
            // Gauss–Legendre: exact for degree 2ν − 1.
            for deg in 0..2 * nu {
                let q: f64 = (0..nu)
                    .map(|k| scheme.weights[k] * scheme.nodes[k].powi(deg as i32))
                    .sum();
                assert!((q - 1.0 / (deg + 1) as f64).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn order_four_and_six_against_fine_rk4() {
        for (scheme, ratio) in [(&ORDER_4, 16.0), (&ORDER_6, 64.0)] {
            let e = errors(scheme);
            let ratios: Vec<f64> = e.windows(2).map(|w| w[0] / w[1]).collect();
            eprintln!(
                "order {}: errors {:?}, ratios {ratios:.1?}",
                scheme.order,
                e.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
            );
            for w in e.windows(2) {
                let q = w[0] / w[1];
                assert!(
                    q > 0.8 * ratio && q < 1.3 * ratio,
                    "order {}: errors {e:?}",
                    scheme.order
                );
            }
        }
    }

    /// The `Y' = AY` signs (even-degree terms flipped) are wrong for body twists: the order drops
    /// to 2. Guards the sign note of the module docs.
    #[test]
    fn spatial_twist_signs_lose_the_order() {
        static WRONG_4: MagnusScheme = MagnusScheme {
            terms: &[
                MagnusTerm {
                    coefficient: 1.0,
                    word: &[0],
                },
                MagnusTerm {
                    coefficient: -1.0 / 12.0,
                    word: &[0, 1],
                },
            ],
            ..ORDER_4
        };
        let e = errors(&WRONG_4);
        let q = e[2] / e[3];
        eprintln!("order 4 with Y' = AY signs: error ratio {q:.2}");
        assert!(q > 3.0 && q < 5.0, "{e:?}");
    }

    #[test]
    fn constant_twist_is_integrated_exactly() {
        let u = Vector3::new(3.0, -1.0, 0.5);
        for scheme in [&ORDER_4, &ORDER_6] {
            let psi = scheme.rod_step(0.1, 0.3, |_| u);
            assert!((psi.angular - u * 0.3).norm() < 1e-15);
            assert!((psi.linear - Vector3::z() * 0.3).norm() < 1e-15);
        }
    }

    #[test]
    fn rotation_derivative_matches_finite_differences() {
        for scheme in [&ORDER_4, &ORDER_6] {
            let nu = scheme.points();
            let a0 = [
                Vector3::new(0.3, -0.2, 0.5),
                Vector3::new(-0.1, 0.4, 0.2),
                Vector3::new(0.25, 0.1, -0.3),
            ];
            let mut d = [Matrix3::zeros(); 3];
            let mut dd = [Matrix3::zeros(); 3];
            let psi = scheme.rotation_with_derivative(&a0[..nu], &mut d);
            // Angular part agrees with the full se(3) evaluation.
            let y: Vec<Twist> = a0[..nu]
                .iter()
                .map(|a| Twist::new(*a, Vector3::x()))
                .collect();
            assert!((scheme.psi(&y).angular - psi).norm() < 1e-15);
            let eps = 1e-6;
            for i in 0..nu {
                for c in 0..3 {
                    let (mut ap, mut am) = (a0, a0);
                    ap[i][c] += eps;
                    am[i][c] -= eps;
                    let fd = (scheme.rotation_with_derivative(&ap[..nu], &mut dd)
                        - scheme.rotation_with_derivative(&am[..nu], &mut dd))
                        / (2.0 * eps);
                    assert!((fd - d[i].column(c)).norm() < 1e-9, "i={i} c={c}");
                }
            }
        }
    }
}
