//! The elastic-stability test of an equilibrium: the conjugate-point criterion on the shooting
//! Jacobian (J. Till, D. C. Rucker, "Elastic stability of Cosserat rods and parallel continuum
//! robots", IEEE T-RO 33(3), 2017; for concentric-tube robots H. B. Gilbert, R. J. Hendrick,
//! R. J. Webster III, IEEE T-RO 32(1), 2016).
//!
//! # The test
//! Cut the robot at an arc length s and make its distal part `[s, ℓ]` rigid: the cut robot is
//! the robot on `[s₀, s]` carrying at s the distal part as a rigid body with the distal loads
//! where they act — the tip wrench at `p(ℓ)`, the distributed force on `[s, ℓ]` — so that the
//! wrench they apply at s turns with the frame there. Its shooting Jacobian is
//!
//! ```text
//! B(s) = (∂b/∂y) V_u(s) + (∂b/∂g) E_u(s) + (∂b/∂w) Λ(s) E_ω(s)
//! Λ(s) = [Ĝ(s); P(s) − tr P(s) I],   G(s) = ∫ₛ^ℓ f dσ,
//! P(s) = F (p(ℓ) − p(s))ᵀ + ∫ₛ^ℓ f(σ) (p(σ) − p(s))ᵀ dσ
//! ```
//!
//! with the IVP sensitivities `V_u`, `E_u` that derivative propagation integrates anyway (`E_ω`:
//! their rotation rows, world frame), `F` the tip force and `f` the distributed force
//! ([`super::RobotModel::distributed_force`]). The first two terms are the cut robot's distal
//! conditions `b` at s ([`super::RobotModel::cut_partials`]: a rod's own, the moment balance),
//! which hold the tip wrench fixed in the world at s; the last
//! adds the distal force beyond the tip's and the turning of the lever arms `d = p(σ) − p(s)`
//! with the frame at s (`δ(d × φ) = (d φᵀ − (d·φ) I) δθ`, with the turning of the moment
//! `d × φ` itself in the body frame). Models take the wrench into `b` through `Rᵀ w`, so
//! `∂b/∂w` is the derivative with respect to a load applied at s. `Λ` needs `p(ℓ)`: the track
//! records every step and decides at the end of the pass.
//!
//! Why this family: the cut robot's second variation of the energy is the robot's own,
//! restricted to perturbations whose strains vanish on `[s, ℓ]`. Those subspaces grow with s, so
//! the restricted second variation loses positive definiteness first where `B(s)` becomes
//! singular: a *conjugate point*. A very short robot is stable (`B(s₀)` is the identity for
//! the rod and has a positive determinant for a CTR); growing it to its full
//! length, the second variation can only lose positive definiteness where an eigenvalue of
//! `B(s)` passes through zero. So the equilibrium is stable when no real eigenvalue of `B(s)`
//! reaches zero on `[s₀, ℓ]`, and unstable past the first one that does. (The robot *truncated*
//! at s under the same tip wrench is not such a restriction: under a tip force its family loses
//! definiteness in the interior of stable robots — the tendon robot of issue 16 at 22 N under
//! 1.4 N, whose energy Hessian is positive definite, read unstable.)
//!
//! A concentric-tube robot's distal part holds more than a rod's: its tubes' relative angles,
//! which a rigid distal part holds fixed. Its cut conditions at s are the bending-moment
//! balance, the balance of the total torsion of the tubes that go on beyond s, and those tubes'
//! relative angles (fixed, not balanced); once the cut has passed a tube's end, the tube's row is
//! its torsion-free tip ([`crate::ctr::CtrModel`]). At a tube's end the subspace gains one
//! degree of freedom (the end's angle), so `det B` may change sign there once: a conjugate point
//! at the tube's end, found like any other (the straight matrix path between the steps on
//! either side is a torsional spring between the tube and the distal part, from rigid to
//! free). `B(s₀)` is positive for every insertion (the angle rows are scaled by the tubes' base
//! offsets, `1/(s − β_i − β_{i−1})`, with their limit at the base of tubes without
//! transmission). The robot *truncated* at s with its tubes torsion-free there (Gilbert et al.'s
//! cut, this test's until issue 17) is exact without a tip force only: under 0.2 N in random
//! directions it read 8 of 1,000 random Table I equilibria unstable (two interior conjugate
//! points, `det B_u(ℓ)` of one sign all along the load path — a branch of a conservative load
//! cannot lose stability there) and sent the cold path round 8 false snap-throughs on 2.
//!
//! The pass evaluates `det B(s)` at every accepted integration step and counts the conjugate
//! points: a sign change of the determinant between two steps is one of odd multiplicity. An
//! even number at once — a symmetric cross-section under an axial load buckles in two planes at
//! the same load, so the determinant touches zero without changing sign — or two closer
//! together than the steps show at a local minimum of `|det B(s)|` below half its base value:
//! there the determinant is followed along the straight matrix path between the neighbouring
//! steps' `B` (sampled, minima refined), and sign changes beyond the steps' own or a touch of
//! zero count. (`B` is not symmetric and its eigenvalues carry no verdict away from zero: a complex
//! pair may meet on the negative real axis without any conjugate point, and the determinant
//! stays positive through it. Comparing the real eigenvalue nearest zero on both sides of a dip,
//! as this test once did, counted that as two conjugate points.)
//!
//! # The margin
//! [`Stability::margin`] is the smallest value over s of `det B_u(s) / det B_u(s₀)`: 1 for a
//! robot cut at its base, approaching 0 at a conjugate point, and made negative (its magnitude
//! kept) when a conjugate point was counted. `b` and `y_u` are the same physical quantities (the
//! rod's and the CTR's are curvatures), so it is dimensionless. For a uniform straight cantilever
//! under an axial compressive dead load P it is `cos²(L √(P/EI))` (both bending planes); for the
//! untwisted two-tube robot at a relative rotation of π it is proportional to `cos(L √c)`.
//! Positive ⟺ stable. [`Stability::arc_length`] is where it is attained.
//! The minimum is taken over the pass's accepted steps. The single rod's test
//! ([`super::RodStability`]) decides with a coarse pass (eight steps) where the ratio stays above
//! 0.55 and with a pass at `L / 64` otherwise, so its margin is within ~1e-2 above 0.55 and as
//! accurate as the general pass's below.
//!
//! # What it proves
//! For conservative loads — tip and distributed dead forces — the test is the Jacobi condition of
//! the potential energy: `stable` means a strict local minimum (with the caveat of a grid: a pair
//! of conjugate points closer together than one integration step can hide between two steps).
//! A world-fixed tip *moment* is not conservative (its work is not the differential of a
//! potential on SO(3)): the same test then detects divergence — a static bifurcation, where a
//! neighbouring equilibrium appears — but proves neither stability (flutter is a dynamic loss of
//! stability it cannot see) nor instability in the energy sense. [`Stability::conservative`]
//! says which case applies.

use crate::Wrench;
use cosserat_lie::so3::hat;
use nalgebra::{Matrix3, Vector3};

/// The outcome of the stability test (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// No conjugate point on `[s₀, ℓ]`.
    pub stable: bool,
    /// `min_s det B_u(s) / det B_u(s₀)`, negative (same magnitude) when a conjugate point was
    /// counted: positive ⟺ stable (dimensionless).
    pub margin: f64,
    /// Where that minimum is attained (m).
    pub arc_length: f64,
    /// Conjugate points counted on `[s₀, ℓ]` (with multiplicity).
    pub conjugate_points: usize,
    /// `det B_u(ℓ) / det B_u(s₀)` of the whole robot: its sign changes where an equilibrium
    /// branch folds (the only places where stability can change along a path of conservative
    /// loads).
    pub distal_ratio: f64,
    /// Whether the loads are conservative (no tip moment), so that `stable` is the energy
    /// criterion; false under a world-fixed tip moment (divergence test only).
    pub conservative: bool,
}

impl Stability {
    /// The sign of `det B_u(ℓ)` (true: positive), `None` where it is zero or not finite. It
    /// changes where an equilibrium branch folds.
    pub fn fold_sign(&self) -> Option<bool> {
        (self.distal_ratio.is_finite() && self.distal_ratio != 0.0)
            .then_some(self.distal_ratio > 0.0)
    }
}

/// A local minimum of `|det|` below this fraction of `|det B_u(s₀)|` is checked for an even
/// number of conjugate points.
pub(crate) const DIP: f64 = 0.5;

/// Accumulates the robot cut at every accepted step of one pass and decides at its end, when the
/// lever arms of the distal loads are known (allocation-free once sized: the record buffer keeps
/// its capacity).
///
/// At each point the caller fills [`Self::bu`] (`B_u(s)` of the model's distal conditions at s),
/// [`Self::load`] (`∂b/∂w` there), [`Self::turn`] (the world-frame rotation sensitivities
/// `E_ω(s)` of the unknowns), [`Self::position`], [`Self::tangent`] (`p′`) and
/// [`Self::distributed`] (the external distributed force per unit length, world frame), then
/// calls [`Self::observe`]. [`Self::finish`] adds the distal loads' lever term (module docs) and
/// counts.
#[derive(Clone, Debug, Default)]
pub(crate) struct StabilityTrack {
    m: usize,
    /// `B_u(s)` of the current point, row-major m × m.
    pub(crate) bu: Vec<f64>,
    /// `∂b/∂w` of the current point, row-major m × 6 (columns `f_x … l_z`).
    pub(crate) load: Vec<f64>,
    /// `E_ω(s)`: the world-frame rotation rows of the unknowns' pose sensitivities, row-major
    /// 3 × m.
    pub(crate) turn: Vec<f64>,
    /// `p(s)`, world frame.
    pub(crate) position: Vector3<f64>,
    /// `p′(s)`, world frame.
    pub(crate) tangent: Vector3<f64>,
    /// The external distributed force per unit length at s, world frame (N/m).
    pub(crate) distributed: Vector3<f64>,
    /// One record per observed point: `[s, B_u, ∂b/∂w, E_ω, p, p′, f]`.
    records: Vec<f64>,
    /// The distal loads' `[ĝ; P − tr P I]` (6 × 3, row-major) of every record.
    lever: Vec<f64>,
    /// Evaluation: the lever-corrected `B_u` of the current point.
    cut: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    det0: f64,
    min_ratio: f64,
    min_s: f64,
    /// The two points before the current one: `B_u` and the determinant ratio.
    back2: Vec<f64>,
    back1: Vec<f64>,
    ratio2: f64,
    ratio1: f64,
    seen: usize,
    crossings: usize,
}

impl StabilityTrack {
    /// Starts a pass for m unknowns.
    pub(crate) fn begin(&mut self, m: usize) {
        self.m = m;
        for v in [
            &mut self.bu,
            &mut self.cut,
            &mut self.lu,
            &mut self.back2,
            &mut self.back1,
        ] {
            v.resize(m * m, 0.0);
        }
        self.load.resize(6 * m, 0.0);
        self.turn.resize(3 * m, 0.0);
        self.piv.resize(m, 0);
        self.records.clear();
        self.position = Vector3::zeros();
        self.tangent = Vector3::zeros();
        self.distributed = Vector3::zeros();
    }

    /// Length of one record.
    fn stride(&self) -> usize {
        1 + self.m * self.m + 9 * self.m + 9
    }

    /// Records the current point (the public fields) as the value at arc length s.
    pub(crate) fn observe(&mut self, s: f64) {
        self.records.push(s);
        self.records.extend_from_slice(&self.bu);
        self.records.extend_from_slice(&self.load);
        self.records.extend_from_slice(&self.turn);
        for v in [self.position, self.tangent, self.distributed] {
            self.records.extend_from_slice(v.as_slice());
        }
    }

    /// Number of points observed since [`Self::begin`].
    pub(crate) fn points(&self) -> usize {
        self.records.len() / self.stride()
    }

    /// The verdict after the last point (the distal end) was observed, for the tip wrench
    /// `wrench` (world frame, applied at the last point).
    pub(crate) fn finish(&mut self, wrench: &Wrench) -> Stability {
        self.levers(&wrench.force);
        self.det0 = f64::NAN;
        self.min_ratio = f64::INFINITY;
        self.min_s = f64::NAN;
        self.seen = 0;
        self.crossings = 0;
        let (m, stride) = (self.m, self.stride());
        for k in 0..self.points() {
            let r = &self.records[k * stride..(k + 1) * stride];
            let (bu, rest) = r[1..].split_at(m * m);
            let (load, rest) = rest.split_at(6 * m);
            let turn = &rest[..3 * m];
            let lever = &self.lever[18 * k..18 * k + 18];
            // B_u + (∂b/∂w) Λ E_ω, Λ = lever (6 × 3).
            for i in 0..m {
                let mut row = [0.0; 3];
                for (a, ra) in row.iter_mut().enumerate() {
                    for c in 0..6 {
                        *ra += load[6 * i + c] * lever[3 * c + a];
                    }
                }
                for j in 0..m {
                    self.cut[m * i + j] = bu[m * i + j]
                        + row[0] * turn[j]
                        + row[1] * turn[m + j]
                        + row[2] * turn[2 * m + j];
                }
            }
            self.evaluate(r[0]);
        }
        let mut crossings = self.crossings;
        // A dip at the distal end: compare with the point before.
        if self.seen >= 2 && self.ratio1.abs() <= self.ratio2.abs() && self.ratio1.abs() < DIP {
            crossings += hidden_crossings(
                &self.back2,
                &self.back1,
                self.m,
                &mut self.lu,
                &mut self.piv,
            );
        }
        let finite = self.min_ratio.is_finite() && self.det0.is_finite() && self.det0 != 0.0;
        let margin = if !finite {
            f64::NAN
        } else if crossings > 0 {
            -self.min_ratio.abs()
        } else {
            self.min_ratio
        };
        Stability {
            stable: finite && crossings == 0 && margin > 0.0,
            margin,
            arc_length: self.min_s,
            conjugate_points: crossings,
            distal_ratio: self.ratio1,
            conservative: wrench.moment.iter().all(|&v| v == 0.0),
        }
    }

    /// The lever term `Λ(s) = [Ĝ; P − tr(P) I]` of every record (module docs):
    /// `G(s) = ∫ₛ^ℓ f`, `P(s) = F (p(ℓ) − p(s))ᵀ + ∫ₛ^ℓ f(σ) (p(σ) − p(s))ᵀ dσ`, the integrals by
    /// the cubic-Hermite rule on the records (exact for a piecewise-constant f and a cubic p).
    fn levers(&mut self, tip_force: &Vector3<f64>) {
        let (m, stride) = (self.m, self.stride());
        let count = self.points();
        self.lever.resize(18 * count, 0.0);
        if count == 0 {
            return;
        }
        let at = |k: usize, field: usize| {
            let o = k * stride + 1 + m * m + 9 * m + 3 * field;
            Vector3::new(self.records[o], self.records[o + 1], self.records[o + 2])
        };
        let tip = at(count - 1, 0);
        let mut g = Vector3::zeros();
        let mut fp = Matrix3::zeros();
        for k in (0..count).rev() {
            let (p, f) = (at(k, 0), at(k, 2));
            if k + 1 < count {
                let h = self.records[(k + 1) * stride] - self.records[k * stride];
                let (p1, t1, f1) = (at(k + 1, 0), at(k + 1, 1), at(k + 1, 2));
                let t = at(k, 1);
                g += (f + f1) * (0.5 * h);
                fp += (f * p.transpose() + f1 * p1.transpose()) * (0.5 * h)
                    + (f * t.transpose() - f1 * t1.transpose()) * (h * h / 12.0);
            }
            let big_p = tip_force * (tip - p).transpose() + fp - g * p.transpose();
            let moment = big_p - Matrix3::identity() * big_p.trace();
            let force = hat(&g);
            let lever = &mut self.lever[18 * k..18 * k + 18];
            for a in 0..3 {
                for b in 0..3 {
                    lever[3 * a + b] = force[(a, b)];
                    lever[9 + 3 * a + b] = moment[(a, b)];
                }
            }
        }
    }

    /// Counts with [`Self::cut`] as the lever-corrected `B_u` at arc length s.
    fn evaluate(&mut self, s: f64) {
        self.lu.copy_from_slice(&self.cut);
        let det = determinant(&mut self.lu, &mut self.piv, self.m);
        if self.seen == 0 {
            self.det0 = det;
        }
        let ratio = det / self.det0;
        // A non-finite value is kept as the minimum.
        if ratio.is_nan() || ratio < self.min_ratio {
            self.min_ratio = ratio;
            self.min_s = s;
        }
        if self.seen >= 1 && (ratio > 0.0) != (self.ratio1 > 0.0) {
            self.crossings += 1;
        }
        if self.seen >= 2 {
            let dip = self.ratio1.abs() <= self.ratio2.abs()
                && self.ratio1.abs() <= ratio.abs()
                && self.ratio1.abs() < DIP;
            if dip {
                for (a, b) in [(&self.back2, &self.back1), (&self.back1, &self.cut)] {
                    self.crossings += hidden_crossings(a, b, self.m, &mut self.lu, &mut self.piv);
                }
            }
        }
        std::mem::swap(&mut self.back2, &mut self.back1);
        self.back1.copy_from_slice(&self.cut);
        self.ratio2 = self.ratio1;
        self.ratio1 = ratio;
        self.seen += 1;
    }
}

/// Samples of `det` along each step of the linear matrix path between two points.
const PATH_SAMPLES: usize = 32;

/// `det` along the path touches zero (a double root) where its minimum, refined, is at or
/// below this fraction of the path's largest sampled `|det|`.
const TOUCH: f64 = 1e-9;

/// Conjugate points on the linear matrix path `a → b` (both row-major m × m) that the signs of
/// the determinants at its ends do not show: sign changes of `det((1 − t) a + t b)` on
/// [`PATH_SAMPLES`] steps beyond the one the ends show, and 2 for every local minimum of `|det|`
/// without a sign change that a golden-section refinement takes to zero (two conjugate points
/// at once, or closer together than the samples). `work` (m × m) and `piv` (m) are scratch.
///
/// The path is the track's model of `B_u` between two integration steps. Its determinant is a
/// polynomial in t and changes sign only where an eigenvalue passes through zero; a complex pair
/// of eigenvalues that lands on the negative real axis (no conjugate point) leaves it positive.
fn hidden_crossings(a: &[f64], b: &[f64], m: usize, work: &mut [f64], piv: &mut [usize]) -> usize {
    let mut det_at = |t: f64| {
        for ((w, &x), &y) in work.iter_mut().zip(a).zip(b) {
            *w = (1.0 - t) * x + t * y;
        }
        determinant(work, piv, m)
    };
    let mut samples = [0.0; PATH_SAMPLES + 1];
    for (k, d) in samples.iter_mut().enumerate() {
        *d = det_at(k as f64 / PATH_SAMPLES as f64);
    }
    if !samples.iter().all(|d| d.is_finite()) {
        return 0;
    }
    let scale = samples.iter().fold(0.0f64, |s, d| s.max(d.abs()));
    let (first, last) = (samples[0], samples[PATH_SAMPLES]);
    let ends_differ = usize::from((first > 0.0) != (last > 0.0));
    let mut changes = 0;
    let mut touches = 0;
    for k in 1..=PATH_SAMPLES {
        if (samples[k] > 0.0) != (samples[k - 1] > 0.0) {
            changes += 1;
        } else if k < PATH_SAMPLES
            && (samples[k + 1] > 0.0) == (samples[k] > 0.0)
            && samples[k].abs() <= samples[k - 1].abs()
            && samples[k].abs() <= samples[k + 1].abs()
        {
            // Refine the minimum of |det| on the bracket around sample k.
            let sign = samples[k].signum();
            let h = 1.0 / PATH_SAMPLES as f64;
            let (mut lo, mut hi) = ((k - 1) as f64 * h, (k + 1) as f64 * h);
            let ratio = 0.5 * (5f64.sqrt() - 1.0);
            let mut x1 = hi - ratio * (hi - lo);
            let mut x2 = lo + ratio * (hi - lo);
            let (mut f1, mut f2) = (sign * det_at(x1), sign * det_at(x2));
            let mut lowest = f1.min(f2);
            for _ in 0..48 {
                if f1 <= f2 {
                    hi = x2;
                    (x2, f2) = (x1, f1);
                    x1 = hi - ratio * (hi - lo);
                    f1 = sign * det_at(x1);
                } else {
                    lo = x1;
                    (x1, f1) = (x2, f2);
                    x2 = lo + ratio * (hi - lo);
                    f2 = sign * det_at(x2);
                }
                lowest = lowest.min(f1.min(f2));
                if lowest <= 0.0 {
                    break;
                }
            }
            if lowest <= TOUCH * scale {
                touches += 2;
            }
        }
    }
    changes - ends_differ.min(changes) + touches
}

/// `det A` of the row-major m × m matrix `a` (destroyed), by the solver's LU with partial
/// pivoting (`piv`: m entries); 0 for a matrix singular to working precision, NaN for a
/// non-finite one.
fn determinant(a: &mut [f64], piv: &mut [usize], m: usize) -> f64 {
    if !a.iter().all(|v| v.is_finite()) {
        return f64::NAN;
    }
    if crate::solver::dense::lu_factor(a, piv, m).is_err() {
        return 0.0;
    }
    crate::solver::dense::lu_determinant(a, piv, m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn determinant_of_known_matrices() {
        let mut piv = [0; 3];
        let mut a = [2.0, 1.0, 0.0, 0.0, 3.0, 1.0, 1.0, 0.0, 1.0];
        assert!((determinant(&mut a, &mut piv, 3) - 7.0).abs() < 1e-14);
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert_eq!(determinant(&mut s, &mut piv, 2), 0.0);
        let mut p = [0.0, 1.0, 1.0, 0.0];
        assert_eq!(determinant(&mut p, &mut piv, 2), -1.0);
        let mut n = [f64::NAN, 1.0, 1.0, 0.0];
        assert!(determinant(&mut n, &mut piv, 2).is_nan());
    }

    #[test]
    fn a_complex_pair_landing_on_the_negative_axis_is_no_conjugate_point() {
        let (mut work, mut piv) = ([0.0; 9], [0; 3]);
        // Eigenvalues −1 ± 2i and 0.3, then −0.1, −0.2 and 0.3: the real eigenvalue nearest zero
        // changes sign, but no eigenvalue passes through zero (det stays positive).
        let before = [-1.0, -2.0, 0.0, 2.0, -1.0, 0.0, 0.0, 0.0, 0.3];
        let after = [-0.1, 0.0, 0.0, 0.0, -0.2, 0.0, 0.0, 0.0, 0.3];
        assert_eq!(hidden_crossings(&before, &after, 3, &mut work, &mut piv), 0);
        // Two real eigenvalues through zero between the same ends' signs: diag(c, c, 1) from
        // c = 0.5 to −0.5 (a double root), and from diag(0.5, 0.5, 1) to diag(−0.47, −0.46, 1)
        // (two roots at t = 0.515 and 0.521, between two samples).
        let a = [0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0];
        let b = [-0.5, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(hidden_crossings(&a, &b, 3, &mut work, &mut piv), 2);
        let b = [-0.47, 0.0, 0.0, 0.0, -0.46, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(hidden_crossings(&a, &b, 3, &mut work, &mut piv), 2);
        // One crossing the ends show is not hidden.
        let b = [-0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(hidden_crossings(&a, &b, 3, &mut work, &mut piv), 0);
    }

    fn run(values: impl Iterator<Item = [f64; 9]>) -> Stability {
        let mut t = StabilityTrack::default();
        t.begin(3);
        for (k, b) in values.enumerate() {
            t.bu.copy_from_slice(&b);
            t.observe(k as f64);
        }
        t.finish(&Wrench::zero())
    }

    fn diag(a: f64, b: f64) -> [f64; 9] {
        [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, 1.0]
    }

    #[test]
    fn a_double_root_that_touches_zero_is_counted_twice() {
        // det = c² ≥ 0 for B = diag(c, c, 1): the determinant never changes sign, in the
        // interior and at the end.
        for last in [10, 12] {
            let s = run((0..=last).map(|k| {
                let c = (k as f64 * 0.17).cos();
                diag(c, c)
            }));
            assert!(
                !s.stable && s.margin < 0.0 && s.conjugate_points == 2,
                "{s:?}"
            );
        }
        // Approaching zero without crossing: stable, margin small.
        let s = run((0..=9).map(|k| {
            let c = (k as f64 * 0.17).cos();
            diag(c, c)
        }));
        assert!(s.stable && s.margin > 0.0 && s.margin < 0.01, "{s:?}");
    }

    #[test]
    fn a_single_crossing_changes_the_sign_and_a_pair_of_negative_eigenvalues_does_not_count() {
        let s = run((0..=12).map(|k| diag((k as f64 * 0.17).cos(), 1.0)));
        assert!(!s.stable && s.conjugate_points == 1, "{s:?}");
        // Eigenvalues −2 ± small, far from zero, reached through the complex plane: a rotation
        // of the 2 × 2 block by angle φ scaled to modulus 2 (det 4 all along).
        let s = run((0..=12).map(|k| {
            let phi = k as f64 * PI / 12.0;
            let (sn, cs) = phi.sin_cos();
            [
                2.0 * cs,
                -2.0 * sn,
                0.0,
                2.0 * sn,
                2.0 * cs,
                0.0,
                0.0,
                0.0,
                1.0,
            ]
        }));
        assert!(s.stable && (s.margin - 1.0).abs() < 1e-12, "{s:?}");
    }
}
