//! The single rod's own conjugate-point pass: [`super::RodStability`]'s verdict without the
//! general model form.
//!
//! The rod's `B(s)` needs only the curvature, the rotation and the position (for the lever arms
//! of the distal loads), so the pass integrates `(R, u, p)` with the sensitivities
//! `Θ = ∂δθ/∂u(0)` (body-frame rotation perturbation, `R → R exp(δθ^)`) and `U = ∂u/∂u(0)`
//! on SO(3) × ℝ²⁴, in fixed-size arithmetic — the shooting solver's own pass
//! ([`crate::solver::shooting`]: the same equations, [`RodEquations::rhs`], on the same vector
//! part without the position's sensitivities, which its Newton passes do not integrate either)
//! — and after every step records
//!
//! ```text
//! B_u(s) = U(s) − K⁻¹ l̂_b(s) Θ(s),   l_b = R(s)ᵀ l
//! ```
//!
//! (`∂b/∂u(0)` of the tip condition `b = u − u* − K⁻¹ Rᵀ l` at s), `∂b/∂l = −K⁻¹ Rᵀ`,
//! `E_ω = R Θ` and `p` into the same [`StabilityTrack`] as the general pass, which adds the
//! distal loads' lever term and counts by the same rules.
//!
//! # Two resolutions
//! A *coarse* pass (RKMK4, [`COARSE_STEPS`] steps) decides when its verdict is clear: no
//! conjugate point, `det B_u(s) / det B_u(0) ≥` [`CLEAR_RATIO`] at every step (above the
//! track's dip level, where it would look for an even number of conjugate points), and steps
//! that resolve the Jacobi fields ([`RESOLUTION`]). Otherwise — a ratio near or below zero, a
//! dip, a non-finite value, a load too large for the coarse grid — a *fine* pass decides, on the
//! grid of the general model form's pass it replaces (`L / 64`; RKMK4, whose ratio is within
//! 2.3e-8 of that pass's Dormand–Prince 5 on the paper's set), with the track's full counting
//! rules. The coarse pass stops at its first unresolved step. On the collocation paper's 2,187
//! solves the coarse ratio is within 2.8e-3 of the fine one (its grid's sampling of the minimum
//! included), under a tenth of the gap [`CLEAR_RATIO`] leaves, and 2.8 % of the solves (61)
//! need the fine pass; the verdicts equal the general pass's on all of them
//! (`tests/stability_paper_set.rs`, `examples/stability_equality.rs`).
//!
//! So the margin ([`Stability::margin`]) is the minimum of the ratio over the deciding pass's
//! steps: resolved as before (~1e-7) below 0.55, to ~1e-2 above.
//!
//! # The shooting solver's own pass
//! The shooting solver's Newton integrates these sensitivities in every pass with its Jacobian
//! (the same `Θ`, `U`, on its own steps), and its last pass is the solution's. So it records
//! every such pass ([`PassRecord`]: its start, its tip, and the ends of its steps thinned to at
//! least `L /` [`RECORD_INTERVALS`] apart — a copy of 34 numbers per kept step, at most 18 of
//! them), and [`RodConjugatePass::test_recorded`] decides from the record by the coarse pass's
//! rule — clear at every point, every interval between points resolved — without a pass of its
//! own. A record with an unresolved interval (Dormand–Prince's long steps on a nearly straight
//! rod, where the state barely changes but the Jacobi fields do) goes to the coarse pass, one
//! that is resolved but not clear to the fine pass. On the collocation paper's 2,187 solves
//! (dp45 1e-8, ~11 points a record) the record's margin is within 3e-3 of the coarse pass's,
//! 12 solves take the coarse pass and the same 61 as before the fine pass.

use super::stability::{Stability, StabilityTrack};
use crate::integrate::{IntegrationFailure, Integrator, IntegratorWorkspace, LieSystem, RK4};
use crate::solver::shooting::variational::{
    JACOBI_DIM, P, RodEquations, THETA_SENS, U, U_SENS, block,
};
use crate::{Rod, Wrench};
use cosserat_lie::so3::hat;
use nalgebra::{Matrix3, Vector3};

/// Steps of the coarse pass (RKMK4).
pub(crate) const COARSE_STEPS: usize = 8;

/// Steps of the fine pass (RKMK4): the general pass's grid, `L / 64`.
pub(crate) const FINE_STEPS: usize = 64;

/// A coarse verdict stands when `det B_u(s) / det B_u(0)` stays at or above this at every step:
/// the stability track's dip level (below which it looks for conjugate points hidden between
/// steps) plus a gap of over ten times the coarse pass's error on the collocation paper's load
/// set (2.8e-3, its grid's sampling of the minimum included; 8.1e-3 before the cut robot
/// carried its distal loads' lever arms).
pub(crate) const CLEAR_RATIO: f64 = super::stability::DIP + 0.05;

/// A coarse verdict stands only where its steps resolve the Jacobi fields: `h ω(s) ≤` this at
/// every grid point, with `ω = |u| + |K (u − u*)| / k_min + √(|n| / k_min)` (1/m), a bound on
/// the rates of the variational equations.
pub(crate) const RESOLUTION: f64 = 1.5;

/// The pass's vector part is the shooting solver's with the sensitivities of the rotation and
/// the curvature, `(u, p, Θ, U)` ([`crate::solver::shooting::variational`]), 3 × 3 blocks
/// column-major: one set of equations, [`RodEquations::rhs`], for both.
const DIM: usize = JACOBI_DIM;
const THETA: usize = THETA_SENS;
const USENS: usize = U_SENS;
const POSITION: usize = P;

/// The pass's equations and the track it feeds.
struct Pass<'a> {
    eq: &'a RodEquations,
    k_inv: Vector3<f64>,
    track: &'a mut StabilityTrack,
}

impl Pass<'_> {
    /// `B_u` of the point `(R, x)`.
    #[inline]
    fn cut_matrix(&self, rotation: &Matrix3<f64>, x: &[f64]) -> Matrix3<f64> {
        let l_b = rotation.tr_mul(&self.eq.tip_moment);
        let mut lt = hat(&l_b) * block(x, THETA);
        for i in 0..3 {
            for j in 0..3 {
                lt[(i, j)] *= self.k_inv[i];
            }
        }
        block(x, USENS) - lt
    }

    /// Writes `B_u` of the point `(R, x)` and what the distal loads' lever term needs
    /// (`∂b/∂l = −K⁻¹ Rᵀ`, `E_ω = R Θ`, `p`, `p′ = R e₃`, the distributed force) into the track,
    /// and records it at s.
    fn cut(&mut self, s: f64, rotation: &Matrix3<f64>, x: &[f64]) {
        let b = self.cut_matrix(rotation, x);
        let turn = rotation * block(x, THETA);
        for i in 0..3 {
            for j in 0..3 {
                self.track.bu[3 * i + j] = b[(i, j)];
                self.track.turn[3 * i + j] = turn[(i, j)];
                self.track.load[6 * i + j] = 0.0;
                self.track.load[6 * i + 3 + j] = -self.k_inv[i] * rotation[(j, i)];
            }
        }
        self.track.position = Vector3::new(x[POSITION], x[POSITION + 1], x[POSITION + 2]);
        self.track.tangent = rotation.column(2).into_owned();
        self.track.distributed = self.eq.distributed_force;
        self.track.observe(s);
    }
}

impl LieSystem for Pass<'_> {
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
        self.eq.rhs(s, rotation, x, dx);
    }

    fn accepted(&mut self, s: f64, rotation: &Matrix3<f64>, x: &[f64]) {
        self.cut(s, rotation, x);
    }
}

/// The rod's conjugate-point test (module docs); allocation-free after creation.
#[derive(Clone, Debug)]
pub(crate) struct RodConjugatePass {
    ws: IntegratorWorkspace,
    track: StabilityTrack,
    /// Fine passes run (the coarse verdict was not clear).
    pub(crate) fine_passes: usize,
}

impl Default for RodConjugatePass {
    fn default() -> Self {
        let mut track = StabilityTrack::default();
        track.begin(3);
        Self {
            ws: IntegratorWorkspace::new(DIM),
            track,
            fine_passes: 0,
        }
    }
}

impl RodConjugatePass {
    /// The verdict for the equilibrium of `rod` under `wrench` with base curvature `u0`.
    pub(crate) fn test(
        &mut self,
        rod: &Rod,
        wrench: &Wrench,
        u0: &Vector3<f64>,
    ) -> Result<Stability, IntegrationFailure> {
        let eq = RodEquations::new(rod, wrench);
        if let Some(clear) = self.coarse(&eq, u0) {
            return Ok(clear);
        }
        self.fine_passes += 1;
        self.fine(&eq, u0)
    }

    /// The start of a pass: `u(0) = u0`, `Θ = 0`, `U = I`, `R = I` (base frame).
    fn start(u0: &Vector3<f64>) -> (Matrix3<f64>, [f64; DIM]) {
        let mut x = [0.0; DIM];
        x[U..U + 3].copy_from_slice(u0.as_slice());
        for i in 0..3 {
            x[USENS + 4 * i] = 1.0;
        }
        (Matrix3::identity(), x)
    }

    /// The coarse pass (RKMK4, [`COARSE_STEPS`] steps) through the stability track: its verdict
    /// if it is clear — no conjugate point, every step's ratio at or above [`CLEAR_RATIO`], every
    /// step resolved — else `None` (also as soon as a step is not resolved).
    fn coarse(&mut self, eq: &RodEquations, u0: &Vector3<f64>) -> Option<Stability> {
        let l = eq.length;
        let h = l / COARSE_STEPS as f64;
        let (mut rotation, mut x) = Self::start(u0);
        self.ws.resize(DIM);
        self.track.begin(3);
        let mut pass = Pass {
            eq,
            k_inv: eq.stiffness.map(|v| 1.0 / v),
            track: &mut self.track,
        };
        pass.cut(0.0, &rotation, &x);
        for k in 0..COARSE_STEPS {
            let s = k as f64 * h;
            if !resolved(eq, h, s, &rotation, &x) {
                return None;
            }
            let (r_new, _) = self
                .ws
                .rk_step(&mut pass, &RK4, 4, false, s, h, &rotation, &x);
            rotation = r_new;
            x.copy_from_slice(self.ws.new_state());
            let end = if k + 1 == COARSE_STEPS { l } else { s + h };
            pass.cut(end, &rotation, &x);
        }
        if !resolved(eq, h, l, &rotation, &x) {
            return None;
        }
        self.clear_verdict(eq)
    }

    /// The track's verdict if it is clear: no conjugate point, every ratio at or above
    /// [`CLEAR_RATIO`].
    fn clear_verdict(&mut self, eq: &RodEquations) -> Option<Stability> {
        let verdict = self.track.finish(&base_frame(eq));
        (verdict.stable && verdict.margin >= CLEAR_RATIO).then_some(verdict)
    }

    /// The verdict for the equilibrium whose variational pass `record` holds (the shooting
    /// solver's Newton pass at its solution, under `wrench`): from the record where it is clear
    /// — no conjugate point, every point's ratio at or above [`CLEAR_RATIO`], every interval
    /// between points resolved —; where an interval is not resolved (an adaptive pass's long
    /// step on a nearly straight rod), as [`Self::test`] decides; else from the fine pass.
    pub(crate) fn test_recorded(
        &mut self,
        rod: &Rod,
        wrench: &Wrench,
        record: &PassRecord,
    ) -> Result<Stability, IntegrationFailure> {
        let eq = RodEquations::new(rod, wrench);
        match self.recorded(&eq, record) {
            Recorded::Clear(verdict) => Ok(verdict),
            Recorded::Unresolved => {
                if let Some(clear) = self.coarse(&eq, &record.unknowns) {
                    return Ok(clear);
                }
                self.fine_passes += 1;
                self.fine(&eq, &record.unknowns)
            }
            Recorded::Unclear => {
                self.fine_passes += 1;
                self.fine(&eq, &record.unknowns)
            }
        }
    }

    /// The recorded pass through the stability track: its verdict if it is clear.
    fn recorded(&mut self, eq: &RodEquations, record: &PassRecord) -> Recorded {
        let points = record.points();
        if points < 2 {
            return Recorded::Unresolved;
        }
        self.track.begin(3);
        let mut pass = Pass {
            eq,
            k_inv: eq.stiffness.map(|v| 1.0 / v),
            track: &mut self.track,
        };
        for k in 0..points {
            let (s, rotation, x) = record.point(k);
            // The interval after the point (before it, at the last one).
            let h = if k + 1 < points {
                record.point(k + 1).0 - s
            } else {
                s - record.point(k - 1).0
            };
            if !resolved(eq, h, s, &rotation, x) {
                return Recorded::Unresolved;
            }
            pass.cut(s, &rotation, x);
        }
        match self.clear_verdict(eq) {
            Some(verdict) => Recorded::Clear(verdict),
            None => Recorded::Unclear,
        }
    }

    /// The fine pass (RKMK4 at `L /` [`FINE_STEPS`]) through the stability track.
    fn fine(
        &mut self,
        eq: &RodEquations,
        u0: &Vector3<f64>,
    ) -> Result<Stability, IntegrationFailure> {
        let l = eq.length;
        let method = Integrator::Rk4 {
            step: l / FINE_STEPS as f64,
        };
        let (mut rotation, mut x) = Self::start(u0);
        self.track.begin(3);
        let mut pass = Pass {
            eq,
            k_inv: eq.stiffness.map(|v| 1.0 / v),
            track: &mut self.track,
        };
        pass.cut(0.0, &rotation, &x);
        self.ws.resize(DIM);
        self.ws
            .advance(&method, &mut pass, 0.0, l, &mut rotation, &mut x)?;
        Ok(self.track.finish(&base_frame(eq)))
    }
}

/// What a recorded pass says ([`RodConjugatePass::test_recorded`]).
enum Recorded {
    /// A clear verdict.
    Clear(Stability),
    /// An interval between its points does not resolve the Jacobi fields.
    Unresolved,
    /// Resolved but not clear (a ratio below [`CLEAR_RATIO`], a conjugate point, a non-finite
    /// value).
    Unclear,
}

/// Whether a step of length h from the point `(s, R, x)` resolves the Jacobi fields:
/// `h ω ≤` [`RESOLUTION`], `ω = |u| + |K (u − u*)| / k_min + √(|n| / k_min)`.
fn resolved(eq: &RodEquations, h: f64, s: f64, rotation: &Matrix3<f64>, x: &[f64]) -> bool {
    let k_min = eq.stiffness.min();
    let u = Vector3::new(x[U], x[U + 1], x[U + 2]);
    let m = eq.stiffness.component_mul(&(u - eq.precurvature));
    let n = rotation.tr_mul(&eq.internal_force(s));
    let omega = u.norm() + m.norm() / k_min + (n.norm() / k_min).sqrt();
    h * omega <= RESOLUTION
}

/// Recorded points are at least `L /` this apart (the last, at the tip, excepted).
pub(crate) const RECORD_INTERVALS: usize = 16;

/// Floats per recorded point: `[s, R (9, column-major), x (the pass's layout, 24)]`.
const RECORD_STRIDE: usize = 1 + 9 + DIM;

/// A variational pass recorded by the shooting solver along its Newton's passes
/// (`solver/shooting`): the rotation, curvature, position and the sensitivities `Θ`, `U` at the
/// pass's start, at the tip, and after every step that ends at least `L /`
/// [`RECORD_INTERVALS`] past the last recorded point — what [`RodConjugatePass::test_recorded`]
/// needs for the conjugate-point test without a pass of its own. Allocation-free once it has
/// held as many points.
#[derive(Clone, Debug, Default)]
pub(crate) struct PassRecord {
    data: Vec<f64>,
    length: f64,
    last_s: f64,
    /// `u(0)` of the pass.
    unknowns: Vector3<f64>,
    /// The wrench of a pass that reached the tip (`None` while one is being recorded, or after
    /// one failed).
    complete: Option<Wrench>,
}

impl PassRecord {
    /// A record with room for `points` points.
    pub(crate) fn with_capacity(points: usize) -> Self {
        Self {
            data: Vec::with_capacity(points * RECORD_STRIDE),
            ..Self::default()
        }
    }

    /// Starts recording the pass from `u(0) = unknowns` over a rod of `length`.
    pub(crate) fn begin(&mut self, length: f64, unknowns: &Vector3<f64>) {
        self.data.clear();
        self.length = length;
        self.last_s = f64::NEG_INFINITY;
        self.unknowns = *unknowns;
        self.complete = None;
    }

    /// Offers the pass's point `(s, R, y)` (the shooting state, `y` with at least the
    /// sensitivities `Θ`, `U`, [`crate::solver::shooting::variational`]): kept at the start, at the tip, and
    /// where it lies at least `L /` [`RECORD_INTERVALS`] past the last point kept.
    #[inline]
    pub(crate) fn offer(&mut self, s: f64, rotation: &Matrix3<f64>, y: &[f64]) {
        let tip = s >= self.length * (1.0 - 1e-12);
        if !tip && s - self.last_s < self.length / RECORD_INTERVALS as f64 {
            return;
        }
        self.last_s = s;
        self.data.push(s);
        self.data.extend_from_slice(rotation.as_slice());
        // The pass's layout is the prefix of the shooting state's.
        self.data.extend_from_slice(&y[..DIM]);
    }

    /// Marks the pass complete (it reached the tip) under `wrench`.
    pub(crate) fn finish(&mut self, wrench: &Wrench) {
        self.complete = Some(*wrench);
    }

    /// `u(0)` of a complete pass under `wrench`, the pass of the equilibrium with those
    /// unknowns; `None` if the record holds no such pass.
    pub(crate) fn unknowns_for(&self, wrench: &Wrench) -> Option<Vector3<f64>> {
        (self.complete.as_ref() == Some(wrench)).then_some(self.unknowns)
    }

    fn points(&self) -> usize {
        self.data.len() / RECORD_STRIDE
    }

    /// Point k: `(s, R, x)` with x in the pass's layout.
    fn point(&self, k: usize) -> (f64, Matrix3<f64>, &[f64]) {
        let p = &self.data[k * RECORD_STRIDE..(k + 1) * RECORD_STRIDE];
        (p[0], Matrix3::from_column_slice(&p[1..10]), &p[10..])
    }
}

/// The tip wrench in the pass's (base) frame (a zero moment stays exactly zero, so the
/// verdict's conservativeness is the world wrench's).
fn base_frame(eq: &RodEquations) -> Wrench {
    Wrench::new(eq.tip_force, eq.tip_moment)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CrossSection, Material};
    use std::f64::consts::PI;

    fn column() -> Rod {
        Rod::builder(
            0.25,
            CrossSection::solid(0.5e-3).unwrap(),
            Material::from_poisson(60e9, 0.33).unwrap(),
        )
        .build()
        .unwrap()
    }

    /// The straight column under an axial tip force `factor × P_c` (negative: tension).
    fn axial(rod: &Rod, factor: f64) -> Wrench {
        let p_c = PI * PI * rod.stiffness().x / (4.0 * rod.length().powi(2));
        Wrench::new(Vector3::new(0.0, 0.0, -factor * p_c), Vector3::zeros())
    }

    #[test]
    fn coarse_verdicts_stand_only_when_clear_and_resolved() {
        let rod = column();
        let mut pass = RodConjugatePass::default();
        let u0 = Vector3::zeros();
        // Light compression: det = cos²(s √(P/EI)) ≥ cos²(π/2 √0.1) ≈ 0.77, decided coarsely
        // and within 1e-2 of the closed form.
        let s = pass.test(&rod, &axial(&rod, 0.1), &u0).unwrap();
        let expected = (0.5 * PI * 0.1f64.sqrt()).cos().powi(2);
        assert_eq!(pass.fine_passes, 0);
        assert!(s.stable && (s.margin - expected).abs() < 1e-2, "{s:?}");
        // Near Euler's load the fine pass decides, to the closed form's 1e-6.
        let s = pass.test(&rod, &axial(&rod, 0.9), &u0).unwrap();
        let expected = (0.5 * PI * 0.9f64.sqrt()).cos().powi(2);
        assert_eq!(pass.fine_passes, 1);
        assert!(s.stable && (s.margin - expected).abs() < 1e-6, "{s:?}");
        // A large tension keeps det ≥ 1 but is too fast for eight steps: fine pass.
        let s = pass.test(&rod, &axial(&rod, -400.0), &u0).unwrap();
        assert_eq!(pass.fine_passes, 2);
        assert!(s.stable && s.margin == 1.0, "{s:?}");
    }
}
