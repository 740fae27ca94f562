//! The tendon-driven robot in the general model form ([`RobotModel`]): Rucker & Webster,
//! "Statics and dynamics of continuum robots with general tendon routing and external loading",
//! IEEE T-RO 27(6), 2011, sec. III, derived again here in the conventions of this crate.
//!
//! # The equations
//! Body frame quantities carry no mark; `n`, `m` are the backbone's internal force and moment in
//! the body frame (`n = K_se (v − e₃)`, `m = K_bt (u − u*)`, `K_se = diag(GA, GA, EA)`,
//! `K_bt = diag(EI, EI, GJ)`), `f_e` the world-frame distributed force. Tendon i (tension `τ_i`)
//! runs at `p_i = p + R r_i(s)` on `[0, σ_i]` (routing: [`super::robot`]). Its body-frame
//! tangent and unit tangent are
//!
//! ```text
//! ṗ_i = v + u × r_i + r_i′,    ρ_i = ‖ṗ_i‖,    t_i = ṗ_i / ρ_i
//! ```
//!
//! A frictionless tendon under tension presses on the backbone with `τ_i t_i′` per length
//! (world frame `τ_i (p_i′/‖p_i′‖)′`), about the centreline with moment `r_i × (·)`. With
//! `Rᵀ p_i″ = w_i = u × ṗ_i + u × r_i′ + r_i″ + v′ + u′ × r_i` the body-frame load is
//! `A_i w_i`, `A_i = τ_i (I − t_i t_iᵀ)/ρ_i = −τ_i ṗ̂_i² / ρ_i³` (R&W's A_i). The rod's balance
//! `n′ + û n + A w + Rᵀ f_e = 0`, `m′ + û m + v̂ n + r̂ A w = 0` (sums over the tendons present)
//! is linear in the state derivative `x′`:
//!
//! ```text
//! M x′ = −Φ₀,     M = [ N_y + A V_y    G      ]      A = Σ A_i,  G = −Σ A_i r̂_i
//!                     [ B V_y          K_bt+H ]      B = Σ r̂_i A_i,  H = −Σ r̂_i A_i r̂_i
//! Φ₀ = [ û n + Rᵀ f_e + Σ a_i ;  û m + v̂ n + Σ r̂_i a_i ],   a_i = A_i (u × ṗ_i + u × r_i′ + r_i″)
//! ```
//!
//! with the state `y = (n, u)` (body-frame force and curvature) for both rod models
//! ([`RodKind`]) and `x′ = (n′, u′)`, `N_y = ∂n/∂n = I`, `V_y = ∂v/∂n`:
//! * **Cosserat** (shear and extension, the default): `v = e₃ + K_se⁻¹ n`, `ξ = [v; u]`,
//!   `V_y = K_se⁻¹` — R&W's eqs. (17)–(18), `[v′; u′] = [[K_se + A, G], [B, K_bt + H]]⁻¹ [d; c]`,
//!   multiplied through by `diag(K_se⁻¹, I)` on the unknowns' side. The force is the state rather
//!   than the strain `v` because `v = e₃ + O(τ/EA)` would carry the strains (~1e-5 here) with
//!   five digits fewer than the force; with `v` as the state the shooting residual stalls at
//!   ~1e-9 instead of ~1e-14. The unknowns are reported as `(v(0), u(0))` at the solver's
//!   boundary (`CONVENTIONS.md`).
//! * **Kirchhoff** (`v ≡ e₃`): the force is not a function of the strains, so it must be a
//!   state: `ξ = [e₃; u]`, `V_y = 0`: `n′ = −û n − Rᵀ f_e − Σ A_i w_i` and
//!   `(K_bt + H) u′ = −(û m + ê₃ n + Σ r̂_i a_i)`.
//!
//! `M` is solved as a fixed-size 6 × 6 LU (no allocation).
//!
//! # Partials of f
//! Differentiating `Φ(x′, y, g, τ) = M x′ + Φ₀ = 0` at fixed `x′` gives `∂x′/∂z = −M⁻¹ ∂Φ/∂z`.
//! With `∂ṗ_i/∂y_F = V_y`, `∂ṗ_i/∂u = −r̂_i`, `∂w_i/∂y_F = û V_y`,
//! `∂w_i/∂u = −ṗ̂_i − û r̂_i − r̂_i′`, and the derivative of `A_i x` with respect to `ṗ_i`
//!
//! ```text
//! D_i(x) = (τ_i/ρ_i²) [3 (t·x) t tᵀ − (t·x) I − x tᵀ − t xᵀ]      (t = t_i)
//! ```
//!
//! the blocks are
//!
//! ```text
//! ∂Φ_F/∂y_F = û N_y + Σ (D_i(w_i) + A_i û) V_y
//! ∂Φ_F/∂u   = −n̂ + Σ (−D_i(w_i) r̂_i + A_i ∂w_i/∂u)
//! ∂Φ_M/∂y_F = v̂ N_y − n̂ V_y + Σ r̂_i (D_i(w_i) + A_i û) V_y
//! ∂Φ_M/∂u   = û K_bt − m̂ + Σ r̂_i (−D_i(w_i) r̂_i + A_i ∂w_i/∂u)
//! ∂Φ_F/∂ω   = Rᵀ f̂_e   (spatial pose perturbation, δ(Rᵀa) = Rᵀ â δω; ∂/∂v = 0)
//! ∂Φ/∂τ_i   = [A_i w_i; r̂_i A_i w_i] / τ_i
//! ```
//!
//! The tip wrench does not enter f ([`RobotModel::wrench_enters_ivp`] is all false).
//!
//! # Tendon ends and routing kinks: the transitions
//! Cut the robot at s: the distal part pulls on the proximal one with the backbone's `n`, `m`
//! and every tendon that passes the cut with `τ_i t_i` at `r_i`. This total
//!
//! ```text
//! W(y; S) = [ n + Σ_S τ_i t_i ;  m + Σ_S τ_i r̂_i t_i ]        (S: tendons present at s)
//! ```
//!
//! satisfies `W′ = −[Rᵀ f_e]` up to the `û W`-rotation terms (it is what the equations above
//! balance), so it is continuous wherever no external point load acts. At a breakpoint where a
//! tendon ends (it leaves S) or a routing's slope `r_i′` jumps (`t_i` jumps with it), the state
//! jumps so that `W` is continuous:
//!
//! ```text
//! W(y⁺; S⁺) = W(y⁻; S⁻)        (R, p and every r_i continuous)
//! ```
//!
//! — the ending tendon's point force `−τ_i t_i(σ_i⁻)` and moment `r_i × (·)` (R&W's
//! termination condition), together with the kinks of the other tendons' paths (their `t_j`
//! changes with `y`). It is solved for `y⁺` by Newton's method from `y⁻`, whose Jacobian
//! `∂W/∂y = M` is the matrix above (`∂(τ_i t_i)/∂ṗ_i = A_i`). Its partials are
//! `∂y⁺/∂y⁻ = M⁺⁻¹ M⁻` and `∂y⁺/∂τ_i = M⁺⁻¹ (∂W⁻/∂τ_i − ∂W⁺/∂τ_i)`,
//! `∂W/∂τ_i = [t_i; r̂_i t_i]` for `i ∈ S`; pose and wrench do not enter.
//!
//! # Base and distal conditions
//! `g(0)` is the base pose; all six states are unknown at the base, `y_u = y(0)`
//! (`CONVENTIONS.md`: `(v(0), u(0))` or `(n(0), u(0))`). At the tip `L` the total `W` equals the
//! world-frame tip wrench `(F, L)` in the body frame, scaled to strains:
//!
//! ```text
//! b = c ∘ ( W(y(L); S_L) − [Rᵀ F; Rᵀ L] )
//! ```
//!
//! with `c = (L²/EI, K_bt⁻¹)` (dimensionless force rows, curvature rows in 1/m, so the Newton
//! tolerance is one of curvature). Partials: `∂b/∂y = c ∘ M`, `∂b/∂ω = −c ∘ [Rᵀ F̂; Rᵀ L̂]`,
//! `∂b/∂(F, L) = −c ∘ Rᵀ`,
//! `∂b/∂τ_i = c ∘ [t_i; r̂_i t_i]`. The stability test evaluates the same `b` at a cut s with
//! the tendons present there.
//!
//! # The unloaded robot is an initial value problem
//! `W` is conserved along s up to the distributed load, so without a tip wrench and a distributed
//! load `W ≡ 0` and the base state follows from statics: `W(y(0); S₀) = 0`, solved by the same
//! Newton iteration as a transition ([`TdcrModel::base_guess`]; with loads it is the guess
//! `W(y(0)) = [Rᵀ(F + f_e L); Rᵀ(L + (p_tip − p₀) × F + ½L² e_z × f_e)]` for a guessed tip).
//!
//! The model accepts any finite tension (the equations extend smoothly to τ < 0, which central
//! differences at τ = 0 need); the solver ([`super::TdcrSolver`]) rejects negative tensions.

use super::TendonRobot;
use super::robot::TendonOffset;
use crate::jacobian::{BasePartials, Partials, Point, RobotModel};
use crate::{ModelError, Wrench};
use cosserat_lie::{Twist, so3};
use nalgebra::{DMatrix, IsometryMatrix3, LU, Matrix3, Matrix6, SMatrix, U6, Vector3, Vector6};
use std::cell::RefCell;

/// Merged breakpoints closer than this (m).
const MERGE_TOLERANCE: f64 = 1e-12;

/// Which rod theory the backbone follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RodKind {
    /// Shear and extension (state `(v, u)`; Rucker & Webster's model, the default).
    #[default]
    Cosserat,
    /// Inextensible and unshearable (`v ≡ e₃`; state `(n, u)`).
    Kirchhoff,
}

/// A tendon's quantities at one point (unit tension).
#[derive(Clone, Copy, Debug)]
struct TendonPoint {
    off: TendonOffset,
    /// `ṗ_i`.
    pd: Vector3<f64>,
    /// `t_i`.
    t: Vector3<f64>,
    /// `ρ_i`.
    rho: f64,
    /// `A_i / τ_i = (I − t tᵀ)/ρ`.
    a_unit: Matrix3<f64>,
}

/// The tendon-driven robot as a [`RobotModel`] (see the module docs).
///
/// It keeps the last point's `x′` and the factors of `M` (interior mutability: the integrators
/// call `derivative` and then `derivative_partials` at the same point), so it is `Send` but not
/// `Sync`: give each thread its own clone.
#[derive(Clone, Debug)]
pub struct TdcrModel {
    robot: TendonRobot,
    kind: RodKind,
    k_se: Vector3<f64>,
    k_bt: Vector3<f64>,
    u_star: Vector3<f64>,
    f_dist: Vector3<f64>,
    breaks: Vec<f64>,
    /// Per segment: (tendon, routing piece) of the tendons present.
    active: Vec<Vec<(usize, usize)>>,
    /// Residual scales of the force and moment rows.
    c_force: Vector3<f64>,
    c_moment: Vector3<f64>,
    /// The last [`Self::rate`]: its point and result.
    cache: RefCell<RateCache>,
}

/// The key and value of the last rate evaluation.
#[derive(Clone, Debug)]
struct RateCache {
    valid: bool,
    segment: usize,
    s: f64,
    state: [f64; 6],
    rotation: Matrix3<f64>,
    tau: Vec<f64>,
    x: Vector6<f64>,
    lu: LU<f64, U6, U6>,
    /// The active tendons' quantities there, in the order of [`TdcrModel::active`] (the
    /// partials at the same point reuse them).
    tendons: Vec<TendonPoint>,
}

impl RateCache {
    /// Whether the cache holds the rate at `at`.
    fn holds(&self, at: &Point<'_>) -> bool {
        self.valid
            && self.segment == at.segment
            && self.s == at.s
            && self.state[..] == at.state[..]
            && self.rotation == *at.world_from_body.rotation.matrix()
            && self.tau[..] == at.actuators[..]
    }
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

impl TdcrModel {
    /// The model of `robot` with the rod theory `kind`.
    pub fn new(robot: TendonRobot, kind: RodKind) -> Self {
        let rod = robot.backbone();
        let (a, i, j) = (
            rod.section().area(),
            rod.section().second_moment_of_area(),
            rod.section().polar_moment_of_area(),
        );
        let (e, g) = (
            rod.material().youngs_modulus(),
            rod.material().shear_modulus(),
        );
        let k_se = Vector3::new(g * a, g * a, e * a);
        let k_bt = Vector3::new(e * i, e * i, g * j);
        let l = robot.length();
        let mut cand: Vec<f64> = vec![0.0, l];
        for t in robot.tendon_paths() {
            if t.end < l - MERGE_TOLERANCE {
                cand.push(t.end);
            }
            cand.extend(t.pieces.iter().skip(1).map(|p| p.start));
        }
        cand.sort_by(f64::total_cmp);
        let mut breaks: Vec<f64> = Vec::with_capacity(cand.len());
        for s in cand {
            if breaks.last().is_none_or(|&b| s > b + MERGE_TOLERANCE) {
                breaks.push(s);
            }
        }
        if let Some(last) = breaks.last_mut() {
            *last = l;
        }
        let active = breaks[..breaks.len() - 1]
            .iter()
            .map(|&s0| {
                robot
                    .tendon_paths()
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.end > s0 + MERGE_TOLERANCE)
                    .map(|(i, t)| (i, t.piece_after(s0)))
                    .collect()
            })
            .collect();
        let c_force = Vector3::repeat(l * l / k_bt.x);
        Self {
            kind,
            k_se,
            k_bt,
            u_star: rod.precurvature(),
            f_dist: rod.distributed_force(),
            breaks,
            active,
            c_force,
            c_moment: k_bt.map(|k| 1.0 / k),
            cache: RefCell::new(RateCache {
                valid: false,
                segment: 0,
                s: 0.0,
                state: [0.0; 6],
                rotation: Matrix3::zeros(),
                tau: Vec::new(),
                x: Vector6::zeros(),
                lu: Matrix6::identity().lu(),
                tendons: Vec::new(),
            }),
            robot,
        }
    }

    /// The robot.
    pub fn robot(&self) -> &TendonRobot {
        &self.robot
    }

    /// The rod theory.
    pub fn kind(&self) -> RodKind {
        self.kind
    }

    /// The fixed breakpoints: 0, every interior tendon end and routing-piece start, L.
    pub fn breakpoint_list(&self) -> &[f64] {
        &self.breaks
    }

    /// `K_se = (GA, GA, EA)` (N) and `K_bt = (EI, EI, GJ)` (N m²), diagonals.
    pub fn stiffness(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.k_se, self.k_bt)
    }

    /// The segment whose interval contains s (the distal one at a breakpoint).
    pub fn segment_at(&self, s: f64) -> usize {
        let k = self.breaks.len() - 1;
        (0..k)
            .rev()
            .find(|&i| s >= self.breaks[i] - MERGE_TOLERANCE)
            .unwrap_or(0)
    }

    /// The tendons present on segment `segment` with their routing piece.
    pub(crate) fn active(&self, segment: usize) -> &[(usize, usize)] {
        &self.active[segment.min(self.active.len() - 1)]
    }

    /// `(v, n)` (body frame) of state `y = (n, u)`: `v = e₃ + K_se⁻¹ n` (Cosserat) or `e₃`.
    #[inline]
    pub(crate) fn strain_and_force(&self, y: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let n = v3(y);
        (Vector3::z() + self.v_y().component_mul(&n), n)
    }

    /// `V_y = ∂v/∂n` (diagonal): `K_se⁻¹` or 0.
    #[inline]
    fn v_y(&self) -> Vector3<f64> {
        match self.kind {
            RodKind::Cosserat => self.k_se.map(|k| 1.0 / k),
            RodKind::Kirchhoff => Vector3::zeros(),
        }
    }

    #[inline]
    pub(crate) fn tendon_point(
        &self,
        tendon: usize,
        piece: usize,
        s: f64,
        v: &Vector3<f64>,
        u: &Vector3<f64>,
    ) -> (TendonOffset, Vector3<f64>, f64) {
        let off = self.robot.tendon_paths()[tendon].pieces[piece].offset(s);
        let pd = v + u.cross(&off.r) + off.dr;
        let rho = pd.norm();
        (off, pd, rho)
    }

    #[inline]
    fn tendon(
        &self,
        tendon: usize,
        piece: usize,
        s: f64,
        v: &Vector3<f64>,
        u: &Vector3<f64>,
    ) -> TendonPoint {
        let (off, pd, rho) = self.tendon_point(tendon, piece, s, v, u);
        let t = pd / rho;
        let a_unit = (Matrix3::identity() - t * t.transpose()) / rho;
        TendonPoint {
            off,
            pd,
            t,
            rho,
            a_unit,
        }
    }

    /// `M(y)` of the tendon set `set` at s (module docs) and the total `W(y; set)`.
    fn matrix_and_total(
        &self,
        set: &[(usize, usize)],
        s: f64,
        y: &[f64],
        tau: &[f64],
    ) -> (Matrix6<f64>, Vector6<f64>) {
        let (v, n) = self.strain_and_force(y);
        let u = v3(&y[3..]);
        let m = self.k_bt.component_mul(&(u - self.u_star));
        let vy = Matrix3::from_diagonal(&self.v_y());
        let shear = self.kind == RodKind::Cosserat;
        let mut mm = Matrix6::zeros();
        let mut ff = n;
        let mut mo = m;
        for d in 0..3 {
            mm[(d, d)] = 1.0;
            mm[(3 + d, 3 + d)] = self.k_bt[d];
        }
        for &(i, p) in set {
            let tp = self.tendon(i, p, s, &v, &u);
            let a = tp.a_unit * tau[i];
            let rh = so3::hat(&tp.off.r);
            let ra = rh * a;
            add3(&mut mm, 0, 3, &(-a * rh));
            add3(&mut mm, 3, 3, &(-ra * rh));
            if shear {
                add3(&mut mm, 0, 0, &(a * vy));
                add3(&mut mm, 3, 0, &(ra * vy));
            }
            ff += tp.t * tau[i];
            mo += tp.off.r.cross(&tp.t) * tau[i];
        }
        (mm, six(&ff, &mo))
    }

    /// Newton's method on `W(y; set) = target` at s from the state in `y` (left there);
    /// whether it converged (to a step of 1e-13 relative to `1 + ‖n‖` and `1 + ‖u‖`; Newton's
    /// quadratic convergence leaves the iterate at rounding level then).
    fn solve_total(
        &self,
        set: &[(usize, usize)],
        s: f64,
        target: &Vector6<f64>,
        tau: &[f64],
        y: &mut [f64],
    ) -> bool {
        for _ in 0..50 {
            let (mm, w) = self.matrix_and_total(set, s, y, tau);
            let Some(d) = mm.lu().solve(&(w - target)) else {
                return false;
            };
            for (o, di) in y.iter_mut().zip(d.iter()) {
                *o -= di;
            }
            if !d.iter().all(|x| x.is_finite()) {
                return false;
            }
            let dn = v3(d.as_slice()).norm() / (1.0 + v3(y).norm());
            let du = v3(&d.as_slice()[3..]).norm() / (1.0 + v3(&y[3..]).norm());
            if dn.max(du) <= 1e-13 {
                return true;
            }
        }
        false
    }

    /// The base state predicted by statics: the total wrench at the base `W(y(0))` equals the
    /// loads distal to it, `F + f_e L` and `L + (p_tip − p(0)) × F + ∫ (p − p(0)) × f_e ds`
    /// (the last with the straight robot), in the base frame; `p_tip` is a guess of the tip
    /// position. Exact when there is no external load (the BVP is then an IVP). `None` if the
    /// Newton solve fails.
    pub fn base_guess(&self, tau: &[f64], w: &Wrench, p_tip: &Vector3<f64>) -> Option<[f64; 6]> {
        let g0 = self.robot.backbone().world_from_base();
        let l = self.robot.length();
        let rt = g0.rotation.matrix().transpose();
        let axis = g0.rotation * Vector3::z();
        let force = w.force + self.f_dist * l;
        let moment = w.moment
            + (p_tip - g0.translation.vector).cross(&w.force)
            + axis.cross(&self.f_dist) * (0.5 * l * l);
        let target: Vector6<f64> = six(&(rt * force), &(rt * moment));
        let mut y = [0.0; 6];
        self.solve_total(self.active(0), 0.0, &target, tau, &mut y)
            .then_some(y)
    }

    /// `x′` (the state derivative) and `M` at a point.
    /// [`Self::rate`], reusing the last result at the same point.
    fn cached_rate(&self, at: &Point<'_>) -> (Vector6<f64>, LU<f64, U6, U6>) {
        let rotation = at.world_from_body.rotation.matrix();
        if let Ok(c) = self.cache.try_borrow() {
            if c.holds(at) {
                return (c.x, c.lu);
            }
        }
        if let Ok(mut c) = self.cache.try_borrow_mut() {
            let (x, lu) = self.rate(at, &mut c.tendons);
            c.valid = true;
            c.segment = at.segment;
            c.s = at.s;
            c.state.copy_from_slice(at.state);
            c.rotation = *rotation;
            c.tau.clear();
            c.tau.extend_from_slice(at.actuators);
            c.x = x;
            c.lu = lu;
            return (x, lu);
        }
        self.rate(at, &mut Vec::new())
    }

    /// `x′` and `M` at a point, the active tendons' quantities into `tendons`.
    fn rate(
        &self,
        at: &Point<'_>,
        tendons: &mut Vec<TendonPoint>,
    ) -> (Vector6<f64>, LU<f64, U6, U6>) {
        tendons.clear();
        // One pass over the tendons assembles M and Φ₀ together.
        let y = at.state;
        let tau = at.actuators;
        let (v, n) = self.strain_and_force(y);
        let u = v3(&y[3..]);
        let m = self.k_bt.component_mul(&(u - self.u_star));
        let vy = Matrix3::from_diagonal(&self.v_y());
        let shear = self.kind == RodKind::Cosserat;
        let mut mm = Matrix6::zeros();
        for d in 0..3 {
            mm[(d, d)] = 1.0;
            mm[(3 + d, 3 + d)] = self.k_bt[d];
        }
        let rt = at.world_from_body.rotation.matrix().transpose();
        let mut phi_f = u.cross(&n) + rt * self.f_dist;
        let mut phi_m = u.cross(&m) + v.cross(&n);
        for &(i, p) in self.active(at.segment) {
            let tp = self.tendon(i, p, at.s, &v, &u);
            let a = tp.a_unit * tau[i];
            let rh = so3::hat(&tp.off.r);
            let ra = rh * a;
            add3(&mut mm, 0, 3, &(-a * rh));
            add3(&mut mm, 3, 3, &(-ra * rh));
            if shear {
                add3(&mut mm, 0, 0, &(a * vy));
                add3(&mut mm, 3, 0, &(ra * vy));
            }
            let w0 = u.cross(&tp.pd) + u.cross(&tp.off.dr) + tp.off.ddr;
            let aw = a * w0;
            phi_f += aw;
            phi_m += tp.off.r.cross(&aw);
            tendons.push(tp);
        }
        let rhs = -six(&phi_f, &phi_m);
        let lu = mm.lu();
        let x = lu.solve(&rhs).unwrap_or(Vector6::repeat(f64::NAN));
        (x, lu)
    }
}

/// `[a; b]`.
#[inline]
fn six(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

#[inline]
fn add3(m: &mut Matrix6<f64>, r: usize, c: usize, b: &Matrix3<f64>) {
    let mut v = m.fixed_view_mut::<3, 3>(r, c);
    v += b;
}

fn set3(m: &mut DMatrix<f64>, r0: usize, c0: usize, b: &Matrix3<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            m[(r0 + i, c0 + j)] = b[(i, j)];
        }
    }
}

/// `D(x)` for unit tension (module docs).
#[inline]
fn d_unit(t: &Vector3<f64>, rho: f64, x: &Vector3<f64>) -> Matrix3<f64> {
    let tx = t.dot(x);
    let ttt = t * t.transpose();
    (ttt * (3.0 * tx) - Matrix3::identity() * tx - x * t.transpose() - t * x.transpose())
        / (rho * rho)
}

impl RobotModel for TdcrModel {
    fn state_dim(&self) -> usize {
        6
    }

    fn unknown_dim(&self) -> usize {
        6
    }

    fn actuator_dim(&self) -> usize {
        self.robot.tendon_count()
    }

    fn breakpoints(&self, _actuators: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError> {
        out.clear();
        out.extend_from_slice(&self.breaks);
        Ok(())
    }

    fn body_twist(&self, _segment: usize, state: &[f64]) -> Twist {
        let (v, _) = self.strain_and_force(state);
        Twist::new(v3(&state[3..]), v)
    }

    fn body_twist_jacobian(&self, _segment: usize, _state: &[f64], out: &mut DMatrix<f64>) {
        let vy = self.v_y();
        for i in 0..3 {
            out[(3 + i, 3 + i)] = 1.0;
            out[(i, i)] = vy[i];
        }
    }

    fn base_pose(&self, _u: &[f64], _q: &[f64], _w: &Wrench) -> IsometryMatrix3<f64> {
        *self.robot.backbone().world_from_base()
    }

    fn base_state(&self, unknowns: &[f64], _q: &[f64], _w: &Wrench, out: &mut [f64]) {
        out.copy_from_slice(unknowns);
    }

    fn base_partials(&self, _u: &[f64], _q: &[f64], _w: &Wrench, out: &mut BasePartials) {
        out.state_wrt_unknowns.fill_with_identity();
    }

    fn distributed_force(&self, _at: &Point<'_>) -> Vector3<f64> {
        self.f_dist
    }

    fn wrench_enters_ivp(&self) -> [bool; 6] {
        [false; 6]
    }

    fn derivative(&self, at: &Point<'_>, out: &mut [f64]) {
        let (x, _) = self.cached_rate(at);
        out.copy_from_slice(x.as_slice());
    }

    fn derivative_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let y = at.state;
        let tau = at.actuators;
        let (x, lu) = self.cached_rate(at);
        let (v, n) = self.strain_and_force(y);
        let u = v3(&y[3..]);
        let m = self.k_bt.component_mul(&(u - self.u_star));
        let vyv = self.v_y();
        let vy = Matrix3::from_diagonal(&vyv);
        let shear = self.kind == RodKind::Cosserat;
        let uh = so3::hat(&u);
        let nh = so3::hat(&n);
        let vprime: Vector3<f64> = vyv.component_mul(&x.fixed_rows::<3>(0).into_owned());
        let uprime: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        // ∂Φ/∂y at fixed x′.
        let mut dphi = Matrix6::zeros();
        add3(&mut dphi, 0, 0, &uh);
        add3(&mut dphi, 0, 3, &(-nh));
        add3(&mut dphi, 3, 0, &so3::hat(&v));
        if shear {
            add3(&mut dphi, 3, 0, &(-nh * vy));
        }
        add3(
            &mut dphi,
            3,
            3,
            &(uh * Matrix3::from_diagonal(&self.k_bt) - so3::hat(&m)),
        );
        let cache = self.cache.try_borrow().ok().filter(|c| c.holds(at));
        for (k, &(i, p)) in self.active(at.segment).iter().enumerate() {
            // The rate's tendon quantities at this point (the cache holds this point: the
            // rate was just evaluated here), else computed again.
            let tp = match cache.as_ref().and_then(|c| c.tendons.get(k)) {
                Some(tp) => *tp,
                None => self.tendon(i, p, at.s, &v, &u),
            };
            let rh = so3::hat(&tp.off.r);
            let w = u.cross(&tp.pd)
                + u.cross(&tp.off.dr)
                + tp.off.ddr
                + vprime
                + uprime.cross(&tp.off.r);
            let a = tp.a_unit * tau[i];
            let d = d_unit(&tp.t, tp.rho, &w) * tau[i];
            let dw_du = -so3::hat(&tp.pd) - uh * rh - so3::hat(&tp.off.dr);
            let f_u = -d * rh + a * dw_du;
            add3(&mut dphi, 0, 3, &f_u);
            add3(&mut dphi, 3, 3, &(rh * f_u));
            if shear {
                let f_v = (d + a * uh) * vy;
                add3(&mut dphi, 0, 0, &f_v);
                add3(&mut dphi, 3, 0, &(rh * f_v));
            }
            let aw = tp.a_unit * w;
            let dtau: Vector6<f64> = six(&(aw), &(tp.off.r.cross(&aw)));
            let col = lu.solve(&dtau).unwrap_or(Vector6::repeat(f64::NAN));
            for r in 0..6 {
                out.wrt_actuators[(r, i)] = -col[r];
            }
        }
        let sol = lu.solve(&dphi).unwrap_or(Matrix6::repeat(f64::NAN));
        for r in 0..6 {
            for c in 0..6 {
                out.wrt_state[(r, c)] = -sol[(r, c)];
            }
        }
        // Pose: only Rᵀ f_e in the force rows.
        if self.f_dist != Vector3::zeros() {
            let rt = at.world_from_body.rotation.matrix().transpose();
            let b = rt * so3::hat(&self.f_dist);
            let mut dp = SMatrix::<f64, 6, 3>::zeros();
            dp.fixed_view_mut::<3, 3>(0, 0).copy_from(&b);
            let sol = lu
                .solve(&dp)
                .unwrap_or(SMatrix::<f64, 6, 3>::repeat(f64::NAN));
            for r in 0..6 {
                for c in 0..3 {
                    out.wrt_pose[(r, 3 + c)] = -sol[(r, c)];
                }
            }
        }
    }

    fn transition(&self, k: usize, at: &Point<'_>, out: &mut [f64]) {
        let (before, after) = (self.active(k - 1), self.active(k));
        let (_, target) = self.matrix_and_total(before, at.s, at.state, at.actuators);
        out.copy_from_slice(at.state);
        if !self.solve_total(after, at.s, &target, at.actuators, out) {
            out.fill(f64::NAN);
        }
    }

    fn transition_partials(&self, k: usize, at: &Point<'_>, out: &mut Partials) {
        let tau = at.actuators;
        let s = at.s;
        let (before, after) = (self.active(k - 1), self.active(k));
        let mut y_plus = [0.0; 6];
        self.transition(k, at, &mut y_plus);
        let (m_minus, _) = self.matrix_and_total(before, s, at.state, tau);
        let (m_plus, _) = self.matrix_and_total(after, s, &y_plus, tau);
        let lu = m_plus.lu();
        let sol = lu.solve(&m_minus).unwrap_or(Matrix6::repeat(f64::NAN));
        for r in 0..6 {
            for c in 0..6 {
                out.wrt_state[(r, c)] = sol[(r, c)];
            }
        }
        // ∂W⁻/∂τ_i − ∂W⁺/∂τ_i, then M⁺⁻¹ of it.
        for (set, y, sign) in [(before, at.state, 1.0), (after, &y_plus[..], -1.0)] {
            let (v, _) = self.strain_and_force(y);
            let u = v3(&y[3..]);
            for &(i, p) in set {
                let tp = self.tendon(i, p, s, &v, &u);
                let mo = tp.off.r.cross(&tp.t);
                for d in 0..3 {
                    out.wrt_actuators[(d, i)] += sign * tp.t[d];
                    out.wrt_actuators[(3 + d, i)] += sign * mo[d];
                }
            }
        }
        for i in 0..tau.len() {
            let col = Vector6::from_fn(|r, _| out.wrt_actuators[(r, i)]);
            if col == Vector6::zeros() {
                continue;
            }
            let c = lu.solve(&col).unwrap_or(Vector6::repeat(f64::NAN));
            for r in 0..6 {
                out.wrt_actuators[(r, i)] = c[r];
            }
        }
    }

    fn residual(&self, at: &Point<'_>, out: &mut [f64]) {
        let (_, w) = self.matrix_and_total(self.active(at.segment), at.s, at.state, at.actuators);
        let rt = at.world_from_body.rotation.matrix().transpose();
        let f = rt * at.wrench.force;
        let l = rt * at.wrench.moment;
        for d in 0..3 {
            out[d] = self.c_force[d] * (w[d] - f[d]);
            out[3 + d] = self.c_moment[d] * (w[3 + d] - l[d]);
        }
    }

    fn residual_partials(&self, at: &Point<'_>, out: &mut Partials) {
        let set = self.active(at.segment);
        let (mm, _) = self.matrix_and_total(set, at.s, at.state, at.actuators);
        let c = six(&self.c_force, &self.c_moment);
        for r in 0..6 {
            for col in 0..6 {
                out.wrt_state[(r, col)] = c[r] * mm[(r, col)];
            }
        }
        let rt = at.world_from_body.rotation.matrix().transpose();
        let cf = Matrix3::from_diagonal(&self.c_force);
        let cm = Matrix3::from_diagonal(&self.c_moment);
        set3(
            &mut out.wrt_pose,
            0,
            3,
            &(-cf * rt * so3::hat(&at.wrench.force)),
        );
        set3(
            &mut out.wrt_pose,
            3,
            3,
            &(-cm * rt * so3::hat(&at.wrench.moment)),
        );
        set3(&mut out.wrt_wrench, 0, 0, &(-cf * rt));
        set3(&mut out.wrt_wrench, 3, 3, &(-cm * rt));
        let (v, _) = self.strain_and_force(at.state);
        let u = v3(&at.state[3..]);
        for &(i, p) in set {
            let tp = self.tendon(i, p, at.s, &v, &u);
            let mo = tp.off.r.cross(&tp.t);
            for d in 0..3 {
                out.wrt_actuators[(d, i)] = self.c_force[d] * tp.t[d];
                out.wrt_actuators[(3 + d, i)] = self.c_moment[d] * mo[d];
            }
        }
    }

    fn state_scales(&self, out: &mut [f64]) {
        // The state is the unknowns' (n, u): a natural force EI/L² and 1/L.
        self.unknown_scales(out);
    }

    fn unknown_scales(&self, out: &mut [f64]) {
        let l = self.robot.length();
        let first = self.k_bt.x / (l * l);
        out.copy_from_slice(&[first, first, first, 1.0 / l, 1.0 / l, 1.0 / l]);
    }

    fn actuator_scales(&self, out: &mut [f64]) {
        let l = self.robot.length();
        for (i, o) in out.iter_mut().enumerate() {
            let d = self
                .robot
                .tendon_offset(i, 0.0)
                .map_or(0.0, |x| x.r.norm())
                .max(1e-3);
            *o = self.k_bt.x / (l * d);
        }
    }

    fn wrench_scales(&self) -> [f64; 6] {
        let l = self.robot.length();
        let ei = self.k_bt.x;
        let (f, m) = (ei / (l * l), ei / l);
        [f, f, f, m, m, m]
    }
}
