//! The externally loaded, torsionally compliant concentric-tube robot (Rucker, Jones & Webster
//! 2010; the Jacobian paper's eq. 17) in the general model form ([`RobotModel`]).
//!
//! # State, unknowns, actuators
//! With n tubes (tube 1 innermost, index 0 in code):
//!
//! ```text
//! y   = (θ₂ … θ_n, u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)        (2n + 1 states, the paper's order)
//! y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0)               (n + 2 unknowns)
//! q   = (α₁ … α_n, β₁ … β_n)                          (CONVENTIONS.md; the paper's D_i = −β_i)
//! ξ   = [v; ω] = [e₃; u₁]                             (R′ = R û₁, p′ = R e₃)
//! ```
//!
//! `θ_i = ψ_i − ψ₁` is tube i's angle relative to tube 1, whose material frame is the backbone
//! frame R; `u_iz` is tube i's torsion in its own frame, and tube i's curvature is
//! `u_i = R_z(θ_i)ᵀ u₁ + θ_i′ e₃`.
//!
//! # Equations (derived again from first principles; they agree with eq. 17)
//! On a segment, with the present tubes P and `k_i = E_iI_i κ_i` for a tube whose curved part
//! covers the segment (0 on its straight part), `K_b = Σ_P E_iI_i`, `(c_i, s_i) = (cos θ_i, sin θ_i)`:
//!
//! ```text
//! θ_i′  = u_iz − u₁z
//! u_iz′ = (E_iI_i / G_iJ_i) (u_ix u*_iy − u_iy u*_ix) = (k_i / G_iJ_i) (s_i u₁ₓ − c_i u₁ᵧ)
//! ```
//!
//! (frictionless tubes carry no axial moment between each other; eq. 17's leading `u*_iz` is a
//! misprint of its derivative, zero here). The total body-frame moment is
//! `m_b = Σ_P R_z(θ_i) K_i (u_i − u*_i)`:
//!
//! ```text
//! m_bx = K_b u₁ₓ − Σ k_i c_i,   m_by = K_b u₁ᵧ − Σ k_i s_i,   m_bz = Σ G_iJ_i u_iz
//! ```
//!
//! and the rod balance `m′ + p′ × n = 0`, `n′ = 0`, `n = F` (world-frame tip force) gives
//! `m_b′ = −u₁ × m_b − e₃ × Rᵀ F`, whose x, y components, with
//! `d/ds m_b,xy = K_b u₁,xy′ − Σ k_i θ_i′ (−s_i, c_i)`, are eq. 17's bending equations:
//!
//! ```text
//! K_b u₁ₓ′ = −Σ k_i θ_i′ s_i − u₁ᵧ m_bz + u₁z m_by + (Rᵀ F)ᵧ
//! K_b u₁ᵧ′ =  Σ k_i θ_i′ c_i − u₁z m_bx + u₁ₓ m_bz − (Rᵀ F)ₓ
//! ```
//!
//! A tube that has ended keeps its `θ_i` and `u_iz` constant (zero rows of f), so its tip value
//! `u_iz(ℓ_i)` reaches the distal residual.
//!
//! # Segments and transitions
//! Breakpoints: 0, every `β_i + Ls_i > 0` (straight → curved) and every tube end `β_i + L_i`,
//! sorted, coincident ones merged. Each moves with one β (`∂s_k/∂β_i = 1`, [`RobotModel::breakpoint_gradient`];
//! a merged breakpoint takes the first source). At a breakpoint the total moment is continuous:
//! `m_b,xy` (the paper's transition condition) gives
//!
//! ```text
//! u₁,xy⁺ = (K_b⁻ u₁,xy⁻ − Σ k_i⁻ (c_i, s_i) + Σ k_i⁺ (c_i, s_i)) / K_b⁺
//! ```
//!
//! and `u_iz⁺ = u_iz⁻` (`u*_iz = 0` on both sides), `θ` continuous.
//!
//! # Base and distal conditions
//! `p(0) = 0`, `R(0) = R_z(ψ₁(0))`, `ψ_i(0) = α_i − β_i u_iz(0)` (the tubes twist freely with
//! constant torsion behind s = 0), `θ_i(0) = ψ_i(0) − ψ₁(0)`. At `ℓ = β₁ + L₁` the total moment
//! equals the world-frame tip moment l: with `a = Rᵀ l`,
//!
//! ```text
//! b = ( u₁ₓ − (Σ k_i c_i + aₓ)/K_b,  u₁ᵧ − (Σ k_i s_i + aᵧ)/K_b,  u₁z − a_z/G₁J₁,  u₂z … u_nz )
//! ```
//!
//! — the torsion-free tips `u_iz(ℓ_i) = 0` of tubes 2…n (tube 1 takes the axial tip moment).
//!
//! Partials use spatial pose perturbations (`δ(Rᵀ a) = Rᵀ â δω`), as [`RobotModel`] requires.
//!
//! # The stability test's cut robot
//! The conjugate-point test ([`crate::jacobian::Stability`]) cuts the robot at s and keeps its
//! distal part `[s, ℓ]` rigid, tubes included: the perturbations that leave the distal strains
//! unchanged hold the relative angles of the tubes that go on beyond s (`ℓ_i > s`) and let the
//! distal body turn and move as a whole. Their natural conditions at s, with `a = Rᵀ l` and the
//! tip force's lever arm added by the test, are ([`RobotModel::cut_partials`])
//!
//! ```text
//! u₁ₓ − (Σ k_i c_i + aₓ)/K_b,   u₁ᵧ − (Σ k_i s_i + aᵧ)/K_b,   (G₁J₁ u₁z + Σ_{ℓ_i > s} G_iJ_i u_iz − a_z)/G₁J₁,
//! (θ_i − θ_{i−1}) / (s − β_i − β_{i−1})   (ℓ_i > s; θ₁ ≡ 0),       u_iz   (ℓ_i ≤ s)
//! ```
//!
//! — at `s = ℓ` the distal conditions `b`. A tube's end is a jump in the family (its end angle
//! becomes free). The scaling of the angle rows keeps `det B(0)` positive for every insertion;
//! where `β_i = β_{i−1} = 0` the row takes its limit `u_iz − u_{i−1,z}` at `s = 0`.

use super::CtrRobot;
use crate::jacobian::{BasePartials, Partials, Point, RobotModel};
use crate::{ModelError, Wrench};
use cosserat_lie::Twist;
use nalgebra::{DMatrix, IsometryMatrix3, Rotation3, Translation3, Vector3};
use std::cell::{Cell, RefCell};

/// Merged breakpoints closer than this (m).
const MERGE_TOLERANCE: f64 = 1e-12;

/// Below this `λ_i` (m) the stability test's cut condition on a relative angle takes its limit
/// at the base of tubes without transmission ([`CtrModel`]'s `cut_partials`).
const CUT_ANGLE_LENGTH: f64 = 1e-12;

/// No actuator moves this breakpoint.
const FIXED: usize = usize::MAX;

/// The segment structure for one configuration.
#[derive(Clone, Debug, Default)]
struct Layout {
    q: Vec<f64>,
    breaks: Vec<f64>,
    /// Per breakpoint: the β index (0-based tube) that moves it, or [`FIXED`].
    source: Vec<usize>,
    /// Per segment: `K_b`.
    kb: Vec<f64>,
    /// Per segment × tube: present.
    present: Vec<bool>,
    /// Per segment × tube: `E_iI_i κ_i` where curved (0 on the straight part or absent).
    ek: Vec<f64>,
    /// Candidates (value, source), scratch.
    cand: Vec<(f64, usize)>,
}

/// The CTR model: a [`CtrRobot`] in the general model form (see the module docs).
///
/// It caches the segment structure of the last configuration (interior mutability), so it is
/// `Send` but not `Sync`: give each thread its own clone.
#[derive(Clone, Debug)]
pub struct CtrModel {
    robot: CtrRobot,
    ei: Vec<f64>,
    gj: Vec<f64>,
    layout: RefCell<Layout>,
    /// `(θ, sin θ, cos θ)` of each relative angle at the last evaluation: `derivative` and
    /// `derivative_partials` are called at the same point, and the sines are 10 % of a pass.
    trig: Vec<Cell<(f64, f64, f64)>>,
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

impl CtrModel {
    /// The model of `robot`.
    pub fn new(robot: CtrRobot) -> Self {
        let robot_tubes = robot.tube_count();
        let ei = robot
            .tubes()
            .iter()
            .map(|t| t.bending_stiffness())
            .collect();
        let gj = robot
            .tubes()
            .iter()
            .map(|t| t.torsional_stiffness())
            .collect();
        Self {
            robot,
            ei,
            trig: (0..robot_tubes)
                .map(|_| Cell::new((f64::NAN, 0.0, 0.0)))
                .collect(),
            gj,
            layout: RefCell::new(Layout::default()),
        }
    }

    /// `(sin θ, cos θ)` of relative angle `j`, reusing the last value when θ is unchanged.
    #[inline]
    fn sin_cos(&self, j: usize, theta: f64) -> (f64, f64) {
        let cell = &self.trig[j];
        let (t, s, c) = cell.get();
        if t == theta {
            (s, c)
        } else {
            let (s, c) = theta.sin_cos();
            cell.set((theta, s, c));
            (s, c)
        }
    }

    /// The robot.
    pub fn robot(&self) -> &CtrRobot {
        &self.robot
    }

    /// Number of tubes n.
    pub fn tubes(&self) -> usize {
        self.ei.len()
    }

    /// Index of `θ_j = ψ_j − ψ₁` in y (tube index j, 0-based); `None` for tube 0 (θ₁ ≡ 0 is
    /// not a state) and for `j ≥` [`Self::tubes`].
    pub fn theta_index(&self, j: usize) -> Option<usize> {
        (1..self.tubes()).contains(&j).then(|| j - 1)
    }

    /// Index of `u₁ₓ` in y (`u₁ᵧ` follows).
    pub fn bending_index(&self) -> usize {
        self.tubes() - 1
    }

    /// Index of `u_jz` in y (tube index j, 0-based, `j <` [`Self::tubes`]; a larger j gives an
    /// index past the state, which indexing y with would panic).
    pub fn torsion_index(&self, j: usize) -> usize {
        self.tubes() + 1 + j
    }

    /// Runs `f` on the layout of `q`, recomputing it when `q` changed.
    fn with_layout<R>(&self, q: &[f64], f: impl FnOnce(&Layout) -> R) -> R {
        let mut l = self.layout.borrow_mut();
        if l.q.as_slice() != q {
            self.compute_layout(q, &mut l);
        }
        f(&l)
    }

    fn compute_layout(&self, q: &[f64], l: &mut Layout) {
        let t = self.tubes();
        l.q.clear();
        l.q.extend_from_slice(q);
        let tubes = self.robot.tubes();
        let beta = |j: usize| q.get(t + j).copied().unwrap_or(0.0);
        l.cand.clear();
        for j in 0..t {
            let c = beta(j) + tubes[j].straight_length;
            if c > 0.0 {
                l.cand.push((c, j));
            }
            l.cand.push((beta(j) + tubes[j].length(), j));
        }
        l.cand.sort_by(|a, b| a.0.total_cmp(&b.0));
        l.breaks.clear();
        l.source.clear();
        l.breaks.push(0.0);
        l.source.push(FIXED);
        for &(s, j) in &l.cand {
            let last = *l.breaks.last().unwrap_or(&0.0);
            if s > last + MERGE_TOLERANCE {
                l.breaks.push(s);
                l.source.push(j);
            }
        }
        let segs = l.breaks.len().saturating_sub(1);
        l.kb.clear();
        l.present.clear();
        l.ek.clear();
        for k in 0..segs {
            let s0 = l.breaks[k];
            let mut kb = 0.0;
            for j in 0..t {
                let present = beta(j) + tubes[j].length() > s0 + MERGE_TOLERANCE;
                let curved = present && beta(j) + tubes[j].straight_length <= s0 + MERGE_TOLERANCE;
                if present {
                    kb += self.ei[j];
                }
                l.present.push(present);
                l.ek.push(if curved {
                    self.ei[j] * tubes[j].curvature
                } else {
                    0.0
                });
            }
            l.kb.push(kb);
        }
    }

    /// `(K_b, Σ k_i c_i, Σ k_i s_i)` of segment `seg` at angles θ from `state`.
    fn bending_sums(&self, l: &Layout, seg: usize, state: &[f64]) -> (f64, f64, f64) {
        let t = self.tubes();
        let (mut sx, mut sy) = (0.0, 0.0);
        for j in 0..t {
            let ek = l.ek[seg * t + j];
            if ek != 0.0 {
                if j == 0 {
                    sx += ek;
                } else {
                    let (s, c) = state[j - 1].sin_cos();
                    sx += ek * c;
                    sy += ek * s;
                }
            }
        }
        (l.kb[seg], sx, sy)
    }
}

impl RobotModel for CtrModel {
    fn state_dim(&self) -> usize {
        2 * self.tubes() + 1
    }

    fn unknown_dim(&self) -> usize {
        self.tubes() + 2
    }

    fn actuator_dim(&self) -> usize {
        2 * self.tubes()
    }

    fn breakpoints(&self, actuators: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError> {
        self.robot
            .validate_configuration(actuators)
            .map_err(|e| e.to_model_error())?;
        self.with_layout(actuators, |l| {
            out.clear();
            out.extend_from_slice(&l.breaks);
        });
        Ok(())
    }

    fn breakpoint_gradient(&self, k: usize, actuators: &[f64], gradient: &mut [f64]) {
        let t = self.tubes();
        self.with_layout(actuators, |l| {
            if let Some(&j) = l.source.get(k)
                && j != FIXED
            {
                gradient[t + j] = 1.0;
            }
        });
    }

    fn body_twist(&self, _segment: usize, state: &[f64]) -> Twist {
        let b = self.bending_index();
        Twist::new(v3(&state[b..b + 3]), Vector3::z())
    }

    fn body_twist_jacobian(&self, _segment: usize, _state: &[f64], out: &mut DMatrix<f64>) {
        let b = self.bending_index();
        for i in 0..3 {
            out[(3 + i, b + i)] = 1.0;
        }
    }

    fn base_pose(&self, unknowns: &[f64], q: &[f64], _w: &Wrench) -> IsometryMatrix3<f64> {
        let t = self.tubes();
        let psi1 = q[0] - q[t] * unknowns[2];
        IsometryMatrix3::from_parts(
            Translation3::identity(),
            Rotation3::from_axis_angle(&Vector3::z_axis(), psi1),
        )
    }

    fn base_state(&self, unknowns: &[f64], q: &[f64], _w: &Wrench, out: &mut [f64]) {
        let t = self.tubes();
        let psi1 = q[0] - q[t] * unknowns[2];
        for j in 1..t {
            out[j - 1] = q[j] - q[t + j] * unknowns[2 + j] - psi1;
        }
        out[t - 1..].copy_from_slice(unknowns);
    }

    fn base_partials(&self, unknowns: &[f64], q: &[f64], _w: &Wrench, out: &mut BasePartials) {
        let t = self.tubes();
        // ψ₁ = α₁ − β₁ u₁z: ω_z of the base pose.
        out.pose_wrt_unknowns[(5, 2)] = -q[t];
        out.pose_wrt_actuators[(5, 0)] = 1.0;
        out.pose_wrt_actuators[(5, t)] = -unknowns[2];
        for j in 1..t {
            let r = j - 1;
            out.state_wrt_unknowns[(r, 2 + j)] = -q[t + j];
            out.state_wrt_unknowns[(r, 2)] = q[t];
            out.state_wrt_actuators[(r, j)] = 1.0;
            out.state_wrt_actuators[(r, 0)] = -1.0;
            out.state_wrt_actuators[(r, t + j)] = -unknowns[2 + j];
            out.state_wrt_actuators[(r, t)] = unknowns[2];
        }
        for i in 0..t + 2 {
            out.state_wrt_unknowns[(t - 1 + i, i)] = 1.0;
        }
    }

    /// The tip force enters f; the tip moment enters the distal condition b only.
    fn wrench_enters_ivp(&self) -> [bool; 6] {
        [true, true, true, false, false, false]
    }

    fn derivative(&self, at: &Point<'_>, out: &mut [f64]) {
        let t = self.tubes();
        let y = at.state;
        let (bx, by, bz) = (t - 1, t, t + 1);
        let (ux, uy, uz0) = (y[bx], y[by], y[bz]);
        let r = at.world_from_body.rotation.matrix();
        let f = &at.wrench.force;
        self.with_layout(at.actuators, |l| {
            let seg = at.segment;
            let kb = l.kb[seg];
            let (mut sx, mut sy, mut mz, mut ax, mut ay) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for j in 0..t {
                if !l.present[seg * t + j] {
                    if j > 0 {
                        out[j - 1] = 0.0;
                    }
                    out[bz + j] = 0.0;
                    continue;
                }
                let ek = l.ek[seg * t + j];
                let uzj = y[bz + j];
                mz += self.gj[j] * uzj;
                if j == 0 {
                    sx += ek;
                    out[bz] = -ek / self.gj[0] * uy;
                } else {
                    let (s, c) = self.sin_cos(j, y[j - 1]);
                    let dth = uzj - uz0;
                    out[j - 1] = dth;
                    sx += ek * c;
                    sy += ek * s;
                    ax -= ek * dth * s;
                    ay += ek * dth * c;
                    out[bz + j] = ek / self.gj[j] * (s * ux - c * uy);
                }
            }
            // (Rᵀ F)ₓ = R e₁ · F, (Rᵀ F)ᵧ = R e₂ · F.
            let vx = r.column(0).dot(f);
            let vy = r.column(1).dot(f);
            let fx = ax - uy * mz + uz0 * (kb * uy - sy) + vy;
            let fy = ay - uz0 * (kb * ux - sx) + ux * mz - vx;
            out[bx] = fx / kb;
            out[by] = fy / kb;
        });
    }

    fn derivative_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let t = self.tubes();
        let y = at.state;
        let (bx, by, bz) = (t - 1, t, t + 1);
        let (ux, uy, uz0) = (y[bx], y[by], y[bz]);
        let r = at.world_from_body.rotation.matrix();
        let f = &at.wrench.force;
        let fs = &mut out.wrt_state;
        self.with_layout(at.actuators, |l| {
            let seg = at.segment;
            let kb = l.kb[seg];
            let (mut sx, mut sy, mut mz) = (0.0, 0.0, 0.0);
            // ∂F_x/∂u₁z, ∂F_y/∂u₁z from the a-terms (θ_i′ = u_iz − u₁z).
            let (mut a_x_z0, mut a_y_z0) = (0.0, 0.0);
            for j in 0..t {
                if !l.present[seg * t + j] {
                    continue;
                }
                let ek = l.ek[seg * t + j];
                let uzj = y[bz + j];
                mz += self.gj[j] * uzj;
                let g = self.gj[j];
                if j == 0 {
                    sx += ek;
                    // u₁z′ = −(k₁/G₁J₁) u₁ᵧ
                    fs[(bz, by)] = -ek / g;
                } else {
                    let (s, c) = self.sin_cos(j, y[j - 1]);
                    sx += ek * c;
                    sy += ek * s;
                    a_x_z0 += ek * s;
                    a_y_z0 -= ek * c;
                    let th = j - 1;
                    // θ_j′ = u_jz − u₁z
                    fs[(th, bz + j)] = 1.0;
                    fs[(th, bz)] = -1.0;
                    // u_jz′ = (k_j/G_jJ_j)(s u₁ₓ − c u₁ᵧ)
                    let tau = ek / g;
                    fs[(bz + j, th)] = tau * (c * ux + s * uy);
                    fs[(bz + j, bx)] = tau * s;
                    fs[(bz + j, by)] = -tau * c;
                    // K_b ∂u₁′/∂θ_j = −k_j u_jz (c, s)
                    fs[(bx, th)] = -ek * c * uzj / kb;
                    fs[(by, th)] = -ek * s * uzj / kb;
                    // K_b ∂u₁′/∂u_jz = (−k_j s − u₁ᵧ G_jJ_j, k_j c + u₁ₓ G_jJ_j)
                    fs[(bx, bz + j)] = (-ek * s - uy * g) / kb;
                    fs[(by, bz + j)] = (ek * c + ux * g) / kb;
                }
            }
            let (mbx, mby) = (kb * ux - sx, kb * uy - sy);
            let g0 = self.gj[0];
            fs[(bx, by)] = (-mz + uz0 * kb) / kb;
            fs[(by, bx)] = (-uz0 * kb + mz) / kb;
            fs[(bx, bz)] = (a_x_z0 - uy * g0 + mby) / kb;
            fs[(by, bz)] = (a_y_z0 - mbx + ux * g0) / kb;
            // Force terms: K_b u₁ₓ′ ∋ (R e₂)·F, K_b u₁ᵧ′ ∋ −(R e₁)·F; spatial rotation
            // δ((R eᵢ)·F) = ((R eᵢ) × F)·δω.
            let r0 = r.column(0).into_owned();
            let r1 = r.column(1).into_owned();
            let g_x = r1.cross(f) / kb;
            let g_y = -r0.cross(f) / kb;
            for i in 0..3 {
                out.wrt_wrench[(bx, i)] = r1[i] / kb;
                out.wrt_wrench[(by, i)] = -r0[i] / kb;
                out.wrt_pose[(bx, 3 + i)] = g_x[i];
                out.wrt_pose[(by, 3 + i)] = g_y[i];
            }
        });
    }

    fn transition(&self, k: usize, at: &Point<'_>, out: &mut [f64]) {
        out.copy_from_slice(at.state);
        let b = self.bending_index();
        self.with_layout(at.actuators, |l| {
            let (kb_m, sx_m, sy_m) = self.bending_sums(l, k - 1, at.state);
            let (kb_p, sx_p, sy_p) = self.bending_sums(l, k, at.state);
            out[b] = (kb_m * at.state[b] - sx_m + sx_p) / kb_p;
            out[b + 1] = (kb_m * at.state[b + 1] - sy_m + sy_p) / kb_p;
        });
    }

    fn transition_partials(&self, k: usize, at: &Point<'_>, out: &mut Partials) {
        out.wrt_state.fill_with_identity();
        let t = self.tubes();
        let b = self.bending_index();
        self.with_layout(at.actuators, |l| {
            let (kb_m, kb_p) = (l.kb[k - 1], l.kb[k]);
            out.wrt_state[(b, b)] = kb_m / kb_p;
            out.wrt_state[(b + 1, b + 1)] = kb_m / kb_p;
            for j in 1..t {
                let d = l.ek[(k - 1) * t + j] - l.ek[k * t + j];
                if d != 0.0 {
                    let (s, c) = at.state[j - 1].sin_cos();
                    out.wrt_state[(b, j - 1)] = d * s / kb_p;
                    out.wrt_state[(b + 1, j - 1)] = -d * c / kb_p;
                }
            }
        });
    }

    fn residual(&self, at: &Point<'_>, out: &mut [f64]) {
        let t = self.tubes();
        let b = self.bending_index();
        let a = at
            .world_from_body
            .rotation
            .matrix()
            .tr_mul(&at.wrench.moment);
        self.with_layout(at.actuators, |l| {
            let (kb, sx, sy) = self.bending_sums(l, at.segment, at.state);
            out[0] = at.state[b] - (sx + a.x) / kb;
            out[1] = at.state[b + 1] - (sy + a.y) / kb;
        });
        out[2] = at.state[b + 2] - a.z / self.gj[0];
        for j in 1..t {
            out[2 + j] = at.state[b + 2 + j];
        }
    }

    /// The cut robot at s keeps its distal part rigid, tubes included (module docs, *The
    /// stability test's cut robot*): rows 1–2 the bending-moment balance (the residual's),
    /// row 3 the total torsion `(G₁J₁ u₁z + Σ G_iJ_i u_iz − a_z) / G₁J₁` over the tubes that go on
    /// beyond s, and per tube i ≥ 2 the relative angle to the next inner tube held fixed,
    /// `(θ_i − θ_{i−1}) / λ_i` with `λ_i = s − β_i − β_{i−1} > 0`, while it goes on beyond s,
    /// its torsion-free tip `u_iz` once it has ended.
    fn cut_partials(&self, at: &Point<'_>, out: &mut Partials) {
        self.residual_partials(at, out);
        let t = self.tubes();
        let b = self.bending_index();
        let q = at.actuators;
        let tubes = self.robot.tubes();
        let beta = |j: usize| q.get(t + j).copied().unwrap_or(0.0);
        let beyond = |j: usize| beta(j) + tubes[j].length() > at.s + MERGE_TOLERANCE;
        for j in 1..t {
            if !beyond(j) {
                continue;
            }
            out.wrt_state[(2, b + 2 + j)] = self.gj[j] / self.gj[0];
            out.wrt_state[(2 + j, b + 2 + j)] = 0.0;
            let lambda = at.s - beta(j) - beta(j - 1);
            if lambda > CUT_ANGLE_LENGTH {
                // θ_i − θ_{i−1} (θ₁ ≡ 0), per unit λ.
                out.wrt_state[(2 + j, j - 1)] = 1.0 / lambda;
                if j >= 2 {
                    out.wrt_state[(2 + j, j - 2)] = -1.0 / lambda;
                }
            } else {
                // At the base of tubes without transmission: the limit of (θ_i − θ_{i−1}) / s,
                // u_iz − u_{i−1,z} (θ_i′ = u_iz − u₁z).
                out.wrt_state[(2 + j, b + 2 + j)] = 1.0;
                out.wrt_state[(2 + j, b + 1 + j)] = -1.0;
            }
        }
    }

    fn residual_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let t = self.tubes();
        let b = self.bending_index();
        let r = at.world_from_body.rotation.matrix();
        let lm = &at.wrench.moment;
        self.with_layout(at.actuators, |l| {
            let seg = at.segment;
            let kb = l.kb[seg];
            for j in 1..t {
                let ek = l.ek[seg * t + j];
                if ek != 0.0 {
                    let (s, c) = at.state[j - 1].sin_cos();
                    out.wrt_state[(0, j - 1)] = ek * s / kb;
                    out.wrt_state[(1, j - 1)] = -ek * c / kb;
                }
            }
            let scale = [kb, kb, self.gj[0]];
            for row in 0..3 {
                let ri = r.column(row).into_owned();
                let gp = ri.cross(lm);
                for i in 0..3 {
                    out.wrt_pose[(row, 3 + i)] = -gp[i] / scale[row];
                    out.wrt_wrench[(row, 3 + i)] = -ri[i] / scale[row];
                }
            }
        });
        for i in 0..t + 2 {
            out.wrt_state[(i, b + i)] = 1.0;
        }
    }

    fn state_scales(&self, out: &mut [f64]) {
        // y = (θ₂ … θ_n, u₁ₓ, u₁ᵧ, u₁z … u_nz): angles on 1 rad, curvatures and torsions on the
        // inverse length of tube 1.
        let t = self.tubes();
        out[..t - 1].fill(1.0);
        out[t - 1..].fill(1.0 / self.robot.tubes()[0].length());
    }

    fn unknown_scales(&self, out: &mut [f64]) {
        let kmax = self
            .robot
            .tubes()
            .iter()
            .fold(1.0 / self.robot.tubes()[0].length(), |m, t| {
                m.max(t.curvature.abs())
            });
        out.fill(kmax);
    }

    fn actuator_scales(&self, out: &mut [f64]) {
        let t = self.tubes();
        let l1 = self.robot.tubes()[0].length();
        out[..t].fill(1.0);
        out[t..].fill(0.1 * l1);
    }

    fn wrench_scales(&self) -> [f64; 6] {
        let l1 = self.robot.tubes()[0].length();
        let kb: f64 = self.ei.iter().sum();
        let f = kb / (l1 * l1);
        let m = kb / l1;
        [f, f, f, m, m, m]
    }
}
