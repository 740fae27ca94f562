//! One pass of the model's initial value problem (eq. 5), optionally with derivative
//! propagation (sec. V, eqs. 13–16): the IVP sensitivities
//!
//! ```text
//! E = [E_q E_w E_u],  E_j = (∂g/∂z_j · g⁻¹)^∨   (spatial, rows [v; ω])
//! V = [V_q V_w V_u],  V_j = ∂y/∂z_j
//! ```
//!
//! with respect to `z = (q, w, y_u)` are integrated alongside `(g, y)`:
//!
//! ```text
//! E_j′ = Ad_g (∂ξ/∂y) V_j                                        (eq. 13)
//! V_j′ = (∂f/∂y) V_j + (∂f/∂g) E_j + ∂f/∂z_j                     (eq. 15)
//! E_j(s₀) = (∂H/∂z_j H⁻¹)^∨,  V_j(s₀) = ∂h/∂z_j                 (eq. 16)
//! B_j = (∂b/∂y) V_j(ℓ) + (∂b/∂g) E_j(ℓ) + ∂b/∂z_j                (eq. 14)
//! ```
//!
//! (eq. 14 of the paper writes `B′`, a typo: B is evaluated once, at ℓ). Across an interior
//! breakpoint `s_t` with transition `y⁺ = f_t(y⁻, g, q, w)` and `σ_j = ∂s_t/∂z_j`:
//!
//! ```text
//! Ê_j = E_j⁻ + Ad_g ξ⁻ σ_j,   V̂_j = V_j⁻ + f⁻ σ_j
//! V_j⁺ = (∂f_t/∂y) V̂_j + (∂f_t/∂g) Ê_j + ∂f_t/∂z_j − f⁺ σ_j
//! E_j⁺ = Ê_j − Ad_g ξ⁺ σ_j
//! ```
//!
//! which for `σ = 0` is the paper's `V⁺ = (∂f_t/∂y) V⁻` and for a transition that moves
//! backwards with `D_i` (`σ = −1`) its moving-transition rule `J⁺ = J⁻ − Ad_g ξ⁻ + Ad_g ξ⁺`
//! (derived from `y⁺(s) = f_t(y⁻(s_t))` evaluated at the perturbed `s_t`). A base that moves
//! (`σ₀ = ∂s₀/∂q`) gives `E(s₀) = (∂H H⁻¹)^∨ − Ad_g ξ σ₀`, `V(s₀) = ∂h − f σ₀`; a distal end that
//! moves adds `(∂b/∂y f + ∂b/∂g Ad_g ξ) σ_ℓ` to B and `Ad_g ξ σ_ℓ` to the *tip* sensitivity
//! (the frame at `ℓ(q)`), while sensitivities at requested arc lengths are at fixed s.

use super::model::{BasePartials, Partials, Point, RobotModel};
use super::stability::{Stability, StabilityTrack};
use crate::integrate::{IntegrationFailure, Integrator, IntegratorWorkspace, LieSystem, StepError};
use crate::{ModelError, Wrench};
use cosserat_lie::Twist;
use nalgebra::{DMatrix, IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3, Vector6};

/// Which sensitivity columns a pass propagates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Columns {
    /// None: the plain IVP.
    None,
    /// Only those of the unknowns y_u (what the shooting Newton step needs: B_u).
    Unknowns,
    /// All of `z = (q, w, y_u)`.
    All,
}

/// The parameter a sensitivity column belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Param {
    Actuator(usize),
    Wrench(usize),
    Unknown(usize),
}

/// The propagated columns: those of `z = (q, w, y_u)` (or of y_u alone), less the wrench
/// components that do not enter the IVP ([`RobotModel::wrench_enters_ivp`]): their E and V stay
/// zero along s, so they are not integrated and enter the outputs through `∂b/∂w` alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Layout {
    n: usize,
    nq: usize,
    m: usize,
    columns: Columns,
    /// Number of propagated wrench components and their indices (the first `nw`).
    nw: usize,
    wrench: [usize; 6],
}

impl Layout {
    fn new(n: usize, nq: usize, m: usize, columns: Columns, enters: [bool; 6]) -> Self {
        let mut wrench = [0; 6];
        let mut nw = 0;
        for (i, &e) in enters.iter().enumerate() {
            if e {
                wrench[nw] = i;
                nw += 1;
            }
        }
        Self {
            n,
            nq,
            m,
            columns,
            nw,
            wrench,
        }
    }
    /// Propagated columns.
    fn count(&self) -> usize {
        match self.columns {
            Columns::None => 0,
            Columns::Unknowns => self.m,
            Columns::All => self.nq + self.nw + self.m,
        }
    }
    /// Columns of the outputs (`B`, the tip and sample E): every parameter.
    fn output_count(&self) -> usize {
        match self.columns {
            Columns::None => 0,
            Columns::Unknowns => self.m,
            Columns::All => self.nq + 6 + self.m,
        }
    }
    /// The parameter of propagated column j.
    fn param(&self, j: usize) -> Param {
        match self.columns {
            Columns::All if j < self.nq => Param::Actuator(j),
            Columns::All if j < self.nq + self.nw => Param::Wrench(self.wrench[j - self.nq]),
            Columns::All => Param::Unknown(j - self.nq - self.nw),
            _ => Param::Unknown(j),
        }
    }
    /// The parameter of output column k and its propagated column (None: identically zero).
    fn output(&self, k: usize) -> (Param, Option<usize>) {
        match self.columns {
            Columns::All if k < self.nq => (Param::Actuator(k), Some(k)),
            Columns::All if k < self.nq + 6 => {
                let i = k - self.nq;
                let j = self.wrench[..self.nw].iter().position(|&c| c == i);
                (Param::Wrench(i), j.map(|j| self.nq + j))
            }
            Columns::All => {
                let u = k - self.nq - 6;
                (Param::Unknown(u), Some(self.nq + self.nw + u))
            }
            _ => (Param::Unknown(k), Some(k)),
        }
    }
    fn e_offset(&self) -> usize {
        3 + self.n
    }
    /// Row stride of E and V (the column count; padding to SIMD width measured no faster).
    fn stride(&self) -> usize {
        self.count()
    }
    fn v_offset(&self) -> usize {
        3 + self.n + 6 * self.stride()
    }
    fn dim(&self) -> usize {
        3 + self.n + (6 + self.n) * self.stride()
    }
    /// Index of `E[r, j]`: E and V are stored row by row (a row holds one component for every
    /// column), so the column updates of the right-hand side are long, vectorisable axpys.
    #[inline]
    fn e(&self, r: usize, j: usize) -> usize {
        self.e_offset() + r * self.stride() + j
    }
    /// Index of `V[r, j]`.
    #[inline]
    fn v(&self, r: usize, j: usize) -> usize {
        self.v_offset() + r * self.stride() + j
    }
    /// The propagated column of unknown u.
    fn unknown_column(&self, u: usize) -> usize {
        match self.columns {
            Columns::All => self.nq + self.nw + u,
            _ => u,
        }
    }
}

/// `B_u(s) = (∂b/∂y) V_u + (∂b/∂g) E_u` of the robot cut at the current point into
/// `track.bu`, with what the distal loads' lever term needs (`∂b/∂w`, `E_ω`, `p`, `p′`, the
/// distributed force), recorded at s (the stability test, [`super::stability`]).
fn observe_cut<M: RobotModel + ?Sized>(
    model: &M,
    layout: Layout,
    at: &Point<'_>,
    x: &[f64],
    bp: &mut Partials,
    track: &mut StabilityTrack,
) {
    let (n, m) = (layout.n, layout.m);
    bp.clear();
    model.cut_partials(at, bp);
    for r in 0..m {
        for u in 0..m {
            let j = layout.unknown_column(u);
            let mut acc = 0.0;
            for c in 0..n {
                acc += bp.wrt_state[(r, c)] * x[layout.v(c, j)];
            }
            for c in 0..6 {
                acc += bp.wrt_pose[(r, c)] * x[layout.e(c, j)];
            }
            track.bu[r * m + u] = acc;
        }
        for c in 0..6 {
            track.load[6 * r + c] = bp.wrt_wrench[(r, c)];
        }
    }
    for a in 0..3 {
        for u in 0..m {
            track.turn[a * m + u] = x[layout.e(3 + a, layout.unknown_column(u))];
        }
    }
    let rotation = at.world_from_body.rotation.matrix();
    track.position = at.world_from_body.translation.vector;
    track.tangent = rotation * model.body_twist(at.segment, at.state).linear;
    track.distributed = model.distributed_force(at);
    track.observe(at.s);
}

/// The result of one pass.
#[derive(Clone, Debug)]
pub(crate) struct Shot {
    /// `g(ℓ)`.
    pub tip: IsometryMatrix3<f64>,
    /// `y(ℓ)`.
    pub tip_state: Vec<f64>,
    /// `b` (m).
    pub residual: Vec<f64>,
    /// `B` (m × columns).
    pub b: DMatrix<f64>,
    /// E at the tip frame `g(ℓ(q))` (6 × columns).
    pub tip_e: DMatrix<f64>,
    /// Poses at the requested arc lengths, in the requested order.
    pub sample_poses: Vec<IsometryMatrix3<f64>>,
    /// E at the requested arc lengths (6 × columns each).
    pub sample_e: Vec<DMatrix<f64>>,
    /// The stability test, if the pass tracked it.
    pub stability: Option<Stability>,
}

impl Shot {
    pub(crate) fn new() -> Self {
        Self {
            tip: IsometryMatrix3::identity(),
            tip_state: Vec::new(),
            residual: Vec::new(),
            b: DMatrix::zeros(0, 0),
            tip_e: DMatrix::zeros(6, 0),
            sample_poses: Vec::new(),
            sample_e: Vec::new(),
            stability: None,
        }
    }

    fn shape(&mut self, n: usize, m: usize, cols: usize, samples: usize) {
        self.tip_state.resize(n, 0.0);
        self.residual.resize(m, 0.0);
        if self.b.shape() != (m, cols) {
            self.b = DMatrix::zeros(m, cols);
        }
        if self.tip_e.ncols() != cols {
            self.tip_e = DMatrix::zeros(6, cols);
        }
        self.sample_poses
            .resize(samples, IsometryMatrix3::identity());
        self.sample_e.truncate(samples);
        while self.sample_e.len() < samples {
            self.sample_e.push(DMatrix::zeros(6, cols));
        }
        for e in &mut self.sample_e {
            if e.ncols() != cols {
                *e = DMatrix::zeros(6, cols);
            }
        }
    }
}

/// Why a pass failed.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ShotFailure {
    Model(ModelError),
    Integration(IntegrationFailure),
}

impl From<ModelError> for ShotFailure {
    fn from(e: ModelError) -> Self {
        ShotFailure::Model(e)
    }
}

/// Extra Euclidean states a caller integrates along a pass, and a record of every sample: one
/// segment loop (samples, transitions, the adaptive-step reset, the guards of
/// [`Propagator::breakpoints`]) serves every pass, also the CTR's shape output, which adds tube
/// 1's angle ψ₁ and records curvature, angles and torsions ([`Propagator::shoot_visiting`]).
///
/// The extra states ride at the end of the pass's state vector. They are excluded from the
/// adaptive error norm, so a visited pass takes exactly the steps of the pass with the same
/// columns from the same inputs: its tip pose and residual are that pass's, bit for bit.
/// Samples do not move the steps either (dense output inside a step,
/// [`IntegratorWorkspace::advance_sampled`]). Transitions leave the extra states unchanged
/// (continuous across breakpoints).
pub(crate) trait PassVisitor<M: RobotModel + ?Sized> {
    /// Number of extra states.
    fn extra_dim(&self) -> usize;
    /// Their values at the base `s₀`, written into `extra`.
    fn base(&mut self, unknowns: &[f64], q: &[f64], w: &Wrench, extra: &mut [f64]);
    /// Their derivatives at the point `at` (the model's state and pose there), into `dx`.
    fn rhs(&mut self, at: &Point<'_>, extra: &[f64], dx: &mut [f64]);
    /// Sample `index` of the pass's request, at its arc length `s`, in `segment` (which starts
    /// at `breaks[segment]`), with the model's state and pose in `at`.
    fn sample(&mut self, index: usize, s: f64, breaks: &[f64], at: &Point<'_>, extra: &[f64]);
    /// The distal end `ℓ` of the pass, with the extra states there (default: nothing).
    fn end(&mut self, at: &Point<'_>, extra: &[f64]) {
        let _ = (at, extra);
    }
}

/// The right-hand side of the (augmented) IVP in one segment.
struct Rhs<'a, 'v, M: RobotModel + ?Sized> {
    model: &'a M,
    segment: usize,
    actuators: &'a [f64],
    wrench: &'a Wrench,
    layout: Layout,
    fp: &'a mut Partials,
    xi_y: &'a mut DMatrix<f64>,
    /// `Ad_g ∂ξ/∂y`, 6 × n column-major.
    a: &'a mut Vec<f64>,
    /// The stability test's partials of b and its track, when the pass runs it.
    track: Option<(&'a mut Partials, &'a mut StabilityTrack)>,
    /// The extra states' visitor (after `layout.dim()` in the state), when the pass has one.
    visitor: Option<&'a mut (dyn PassVisitor<M> + 'v)>,
    /// The error norm's absolute scales of the position (the robot's length) and the states
    /// ([`RobotModel::state_scales`]).
    norm_scales: &'a [f64],
}

fn pose_of(r: &Matrix3<f64>, p: Vector3<f64>) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(Translation3::from(p), Rotation3::from_matrix_unchecked(*r))
}

/// `Ad_g ξ` as a linear-first 6-vector.
fn adjoint_twist(g: &IsometryMatrix3<f64>, xi: &Twist) -> Vector6<f64> {
    cosserat_lie::se3::adjoint_act(g, xi).to_linear_first()
}

impl<M: RobotModel + ?Sized> LieSystem for Rhs<'_, '_, M> {
    fn accepted(&mut self, s: f64, r: &Matrix3<f64>, x: &[f64]) {
        if let Some((bp, track)) = self.track.as_mut() {
            let n = self.layout.n;
            let pose = pose_of(r, Vector3::new(x[0], x[1], x[2]));
            let at = Point {
                segment: self.segment,
                s,
                state: &x[3..3 + n],
                world_from_body: &pose,
                actuators: self.actuators,
                wrench: self.wrench,
            };
            observe_cut(self.model, self.layout, &at, x, bp, track);
        }
    }

    /// The one norm of `--tolerance` ([`StepError::scaled_max`]) over the rotation, the
    /// position and the model's states; in a pass with sensitivities, also their RMS (scale
    /// `atol + rtol |value|`), so that J, C and the stability test are as accurate as the
    /// shape (a straight column's state needs few steps, its buckling sensitivities many). A
    /// visitor's extra states do not choose the steps.
    fn error_norm(&self, e: &StepError<'_>) -> f64 {
        let state = e.scaled_max(self.norm_scales);
        let (k, d) = (self.norm_scales.len(), self.layout.dim().min(e.x_err.len()));
        if d <= k {
            return state;
        }
        let sensitivities = StepError {
            theta_err: &nalgebra::Vector3::zeros(),
            x0: &e.x0[k..d],
            x1: &e.x1[k..d],
            x_err: &e.x_err[k..d],
            ..*e
        }
        .rms();
        if state.is_nan() || sensitivities.is_nan() {
            f64::NAN
        } else {
            state.max(sensitivities)
        }
    }

    fn rhs(
        &mut self,
        s: f64,
        r: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    ) {
        let n = self.layout.n;
        let p = Vector3::new(x[0], x[1], x[2]);
        let y = &x[3..3 + n];
        let pose = pose_of(r, p);
        let at = Point {
            segment: self.segment,
            s,
            state: y,
            world_from_body: &pose,
            actuators: self.actuators,
            wrench: self.wrench,
        };
        let xi = self.model.body_twist(self.segment, y);
        *omega = xi.angular;
        let dp = r * xi.linear;
        dx[..3].copy_from_slice(dp.as_slice());
        self.model.derivative(&at, &mut dx[3..3 + n]);
        if let Some(v) = self.visitor.as_deref_mut() {
            let d = self.layout.dim();
            v.rhs(&at, &x[d..], &mut dx[d..]);
        }
        let cols = self.layout.count();
        if cols == 0 {
            return;
        }
        self.fp.clear();
        self.model.derivative_partials(&at, self.fp);
        self.xi_y.as_mut_slice().fill(0.0);
        self.model.body_twist_jacobian(self.segment, y, self.xi_y);
        // A = Ad_g ∂ξ/∂y: column c is (R a + p × R b, R b) for ∂ξ/∂y_c = (a, b), zero where ξ
        // does not depend on y_c.
        for (c, col) in self.xi_y.as_slice().chunks_exact(6).enumerate() {
            let out = &mut self.a[6 * c..6 * c + 6];
            if col.iter().all(|&v| v == 0.0) {
                out.fill(0.0);
                continue;
            }
            let rb = r * Vector3::new(col[3], col[4], col[5]);
            let top = r * Vector3::new(col[0], col[1], col[2]) + p.cross(&rb);
            out[..3].copy_from_slice(top.as_slice());
            out[3..].copy_from_slice(rb.as_slice());
        }
        // Row-wise updates over all columns j at once:
        //   dE[r, :] = Σ_c A[r, c] V[c, :]
        //   dV[r, :] = ∂f/∂z[r, :] + Σ_c f_y[r, c] V[c, :] + Σ_c f_g[r, c] E[c, :]
        // walking the (column-major) partials column by column, so that a zero column costs one
        // contiguous test; each row still receives its terms in ascending c.
        let eo = self.layout.e_offset();
        let cols = self.layout.stride();
        let (e_rows, v_rows) = x[eo..].split_at(6 * cols);
        let (de_rows, dv_rows) = dx[eo..].split_at_mut(6 * cols);
        let de_rows = &mut de_rows[..6 * cols];
        de_rows.fill(0.0);
        for (c, a_col) in self.a.chunks_exact(6).enumerate() {
            if a_col.iter().all(|&a| a == 0.0) {
                continue;
            }
            let v = &v_rows[c * cols..(c + 1) * cols];
            for (de, &a) in de_rows.chunks_exact_mut(cols).zip(a_col) {
                if a != 0.0 {
                    axpy(de, a, v);
                }
            }
        }
        let nq = self.layout.nq;
        let dv_rows = &mut dv_rows[..n * cols];
        if self.layout.columns == Columns::All {
            let fq = self.fp.wrt_actuators.as_slice();
            let fw = self.fp.wrt_wrench.as_slice();
            let nw = self.layout.nw;
            for (r, dv) in dv_rows.chunks_exact_mut(cols).enumerate() {
                for (d, col) in dv[..nq].iter_mut().zip(fq.chunks_exact(n)) {
                    *d = col[r];
                }
                for (d, &i) in dv[nq..nq + nw].iter_mut().zip(&self.layout.wrench[..nw]) {
                    *d = fw[i * n + r];
                }
                dv[nq + nw..].fill(0.0);
            }
        } else {
            dv_rows.fill(0.0);
        }
        let sources = v_rows[..n * cols]
            .chunks_exact(cols)
            .zip(self.fp.wrt_state.as_slice().chunks_exact(n))
            .chain(
                e_rows
                    .chunks_exact(cols)
                    .zip(self.fp.wrt_pose.as_slice().chunks_exact(n)),
            );
        for (src, f_col) in sources {
            if f_col.iter().all(|&f| f == 0.0) {
                continue;
            }
            for (dv, &f) in dv_rows.chunks_exact_mut(cols).zip(f_col) {
                if f != 0.0 {
                    axpy(dv, f, src);
                }
            }
        }
    }
}

/// `y += a x`.
#[inline]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// Integrates a model's IVP (with or without sensitivities); owns every buffer it needs.
#[derive(Clone, Debug)]
pub(crate) struct Propagator<'m, M: RobotModel + ?Sized> {
    pub(crate) model: &'m M,
    pub(crate) integrator: Integrator,
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) nq: usize,
    ws: IntegratorWorkspace,
    breaks: Vec<f64>,
    sigma: Vec<f64>,
    x: Vec<f64>,
    order: Vec<usize>,
    /// The samples inside the current interval, ascending (handed to the integrator).
    points: Vec<f64>,
    fp: Partials,
    tp: Partials,
    bp: Partials,
    base: BasePartials,
    xi_y: DMatrix<f64>,
    a: Vec<f64>,
    f_minus: Vec<f64>,
    f_plus: Vec<f64>,
    y_plus: Vec<f64>,
    /// V̂ at a transition (all rows, n × stride).
    vhat: Vec<f64>,
    /// `∂s_t/∂z_j` per sensitivity column at a transition.
    sig_col: Vec<f64>,
    y_minus: Vec<f64>,
    /// Plain IVP passes since creation.
    pub(crate) plain_passes: usize,
    /// Passes with sensitivities since creation.
    pub(crate) augmented_passes: usize,
    /// Whether passes with the unknowns' sensitivities also run the stability test.
    pub(crate) track_stability: bool,
    /// With [`Self::track_stability`]: record the cut robot along each pass but decide only on
    /// request ([`Self::last_stability`]), for the last pass of a Newton solve.
    pub(crate) defer_stability: bool,
    track: StabilityTrack,
    /// The error norm's scales: the robot's length for p (set per pass), the model's state
    /// scales for y.
    norm_scales: Vec<f64>,
}

impl<'m, M: RobotModel + ?Sized> Propagator<'m, M> {
    /// The stability test's verdict on the last pass that recorded the cut robot with
    /// [`Self::defer_stability`] (`None` if none did since the last [`Self::forget_stability`]),
    /// for the tip wrench `w` of that pass.
    pub(crate) fn last_stability(&mut self, w: &Wrench) -> Option<Stability> {
        (self.track.points() > 0).then(|| self.track.finish(w))
    }

    /// Forgets the recorded cut robot (before a solve whose last pass [`Self::last_stability`]
    /// is to judge).
    pub(crate) fn forget_stability(&mut self) {
        self.track.begin(0);
    }

    pub(crate) fn new(model: &'m M, integrator: Integrator) -> Result<Self, ModelError> {
        integrator.validate()?;
        let (n, m, nq) = (model.state_dim(), model.unknown_dim(), model.actuator_dim());
        Ok(Self {
            model,
            integrator,
            n,
            m,
            nq,
            ws: IntegratorWorkspace::new(3 + n),
            breaks: Vec::new(),
            sigma: vec![0.0; nq],
            x: Vec::new(),
            order: Vec::new(),
            points: Vec::new(),
            fp: Partials::zeros(n, n, nq),
            tp: Partials::zeros(n, n, nq),
            bp: Partials::zeros(m, n, nq),
            base: BasePartials::zeros(n, m, nq),
            xi_y: DMatrix::zeros(6, n),
            a: vec![0.0; 6 * n],
            f_minus: vec![0.0; n],
            f_plus: vec![0.0; n],
            y_plus: vec![0.0; n],
            vhat: Vec::new(),
            sig_col: Vec::new(),
            y_minus: vec![0.0; n],
            plain_passes: 0,
            augmented_passes: 0,
            track_stability: false,
            defer_stability: false,
            track: StabilityTrack::default(),
            norm_scales: {
                let mut v = vec![1.0; 3 + n];
                model.state_scales(&mut v[3..]);
                v
            },
        })
    }

    /// Right-hand-side evaluations since creation.
    pub(crate) fn rhs_evaluations(&self) -> usize {
        self.ws.rhs_evaluations
    }

    /// The breakpoints for `q`, checked finite and strictly increasing.
    pub(crate) fn breakpoints(&mut self, q: &[f64]) -> Result<&[f64], ModelError> {
        self.model.breakpoints(q, &mut self.breaks)?;
        let ok = self.breaks.len() >= 2
            && self.breaks.iter().all(|s| s.is_finite())
            && self.breaks.windows(2).all(|w| w[1] > w[0]);
        if !ok {
            return Err(ModelError::InvalidParameter {
                name: "model breakpoints",
                value: self.breaks.first().copied().unwrap_or(f64::NAN),
                requirement: "at least two, finite and strictly increasing",
            });
        }
        Ok(&self.breaks)
    }

    /// One pass from the unknowns `y_u` with actuators `q` and wrench `w`, recording the poses
    /// (and sensitivities) at `samples` and at the tip.
    pub(crate) fn shoot(
        &mut self,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        columns: Columns,
        samples: &[f64],
        out: &mut Shot,
    ) -> Result<(), ShotFailure> {
        self.shoot_visiting(unknowns, q, w, columns, samples, out, None)
    }

    /// [`Self::shoot`] that also integrates `visitor`'s extra states and hands it every sample.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn shoot_visiting(
        &mut self,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        columns: Columns,
        samples: &[f64],
        out: &mut Shot,
        mut visitor: Option<&mut dyn PassVisitor<M>>,
    ) -> Result<(), ShotFailure> {
        let (n, m, nq) = (self.n, self.m, self.nq);
        let layout = Layout::new(n, nq, m, columns, self.model.wrench_enters_ivp());
        let cols = layout.count();
        match columns {
            Columns::None => self.plain_passes += 1,
            _ => self.augmented_passes += 1,
        }
        self.breakpoints(q)?;
        let (s_first, s_last) = (self.breaks[0], *self.breaks.last().unwrap_or(&0.0));
        self.norm_scales[..3].fill(s_last - s_first);
        let slack = 1e-12 * (s_last - s_first).abs().max(1.0);
        for &s in samples {
            if !(s.is_finite() && s >= s_first - slack && s <= s_last + slack) {
                return Err(ModelError::ArcLengthOutOfRange { s, length: s_last }.into());
            }
        }
        self.order.clear();
        self.order.extend(0..samples.len());
        self.order
            .sort_by(|&a, &b| samples[a].total_cmp(&samples[b]));
        out.shape(n, m, layout.output_count(), samples.len());
        let base_dim = layout.dim();
        let dim = base_dim + visitor.as_ref().map_or(0, |v| v.extra_dim());
        self.x.clear();
        self.x.resize(dim, 0.0);
        self.ws.resize(dim);
        self.ws.reset_adaptive_step();
        if self.a.len() != 6 * n {
            self.a.resize(6 * n, 0.0);
        }

        // Base conditions (eqs. 2 and 16).
        let g0 = self.model.base_pose(unknowns, q, w);
        let mut rotation = *g0.rotation.matrix();
        self.x[..3].copy_from_slice(g0.translation.vector.as_slice());
        self.model.base_state(unknowns, q, w, &mut self.x[3..3 + n]);
        if let Some(v) = visitor.as_deref_mut() {
            v.base(unknowns, q, w, &mut self.x[base_dim..]);
        }
        if cols > 0 {
            self.base.clear();
            self.model.base_partials(unknowns, q, w, &mut self.base);
            self.sigma.fill(0.0);
            if columns == Columns::All {
                self.model.breakpoint_gradient(0, q, &mut self.sigma);
            }
            let moving = self.sigma.iter().any(|&v| v != 0.0);
            let mut adxi = Vector6::zeros();
            if moving {
                let y0 = &self.x[3..3 + n];
                adxi = adjoint_twist(&g0, &self.model.body_twist(0, y0));
                let at = Point {
                    segment: 0,
                    s: s_first,
                    state: y0,
                    world_from_body: &g0,
                    actuators: q,
                    wrench: w,
                };
                self.model.derivative(&at, &mut self.f_minus);
            }
            for j in 0..cols {
                let (pose_col, state_col, sig) = match layout.param(j) {
                    Param::Actuator(i) => (
                        self.base.pose_wrt_actuators.column(i),
                        self.base.state_wrt_actuators.column(i),
                        self.sigma[i],
                    ),
                    Param::Wrench(i) => (
                        self.base.pose_wrt_wrench.column(i),
                        self.base.state_wrt_wrench.column(i),
                        0.0,
                    ),
                    Param::Unknown(i) => (
                        self.base.pose_wrt_unknowns.column(i),
                        self.base.state_wrt_unknowns.column(i),
                        0.0,
                    ),
                };
                for r6 in 0..6 {
                    self.x[layout.e(r6, j)] = pose_col[r6] - adxi[r6] * sig;
                }
                for k in 0..n {
                    self.x[layout.v(k, j)] = state_col[k] - self.f_minus[k] * sig;
                }
            }
        }

        let tracking = self.track_stability && cols > 0;
        out.stability = None;
        if tracking {
            self.track.begin(m);
            let at = Point {
                segment: 0,
                s: s_first,
                state: &self.x[3..3 + n],
                world_from_body: &g0,
                actuators: q,
                wrench: w,
            };
            observe_cut(
                self.model,
                layout,
                &at,
                &self.x,
                &mut self.bp,
                &mut self.track,
            );
        }
        let segments = self.breaks.len() - 1;
        let mut next_sample = 0;
        for seg in 0..segments {
            let (s0, s1) = (self.breaks[seg], self.breaks[seg + 1]);
            if seg > 0 {
                self.transition(seg, s0, &rotation, q, w, layout);
            }
            // The samples at the interval's start (within the slack; after the transition).
            while next_sample < samples.len() && samples[self.order[next_sample]] <= s0 + slack {
                let idx = self.order[next_sample];
                Self::record(idx, &rotation, &self.x, layout, out);
                self.visit(
                    idx,
                    samples[idx],
                    seg,
                    (&rotation, &self.x),
                    q,
                    w,
                    base_dim,
                    &mut visitor,
                );
                next_sample += 1;
            }
            // Those inside it come from the integrator without changing its steps; those at
            // its end belong to the next interval (or the tip).
            let first = next_sample;
            self.points.clear();
            while next_sample < samples.len() && samples[self.order[next_sample]] < s1 - slack {
                self.points.push(samples[self.order[next_sample]]);
                next_sample += 1;
            }
            let mut rhs = Rhs {
                model: self.model,
                segment: seg,
                actuators: q,
                wrench: w,
                layout,
                fp: &mut self.fp,
                xi_y: &mut self.xi_y,
                a: &mut self.a,
                track: if tracking {
                    Some((&mut self.bp, &mut self.track))
                } else {
                    None
                },
                visitor: visitor.as_deref_mut(),
                norm_scales: &self.norm_scales,
            };
            self.ws
                .advance_sampled(
                    &self.integrator,
                    &mut rhs,
                    s0,
                    s1,
                    &mut rotation,
                    &mut self.x,
                    &self.points,
                )
                .map_err(ShotFailure::Integration)?;
            for (k, j) in (first..next_sample).enumerate() {
                let idx = self.order[j];
                let (r, x) = self.ws.sampled(k);
                Self::record(idx, r, x, layout, out);
                self.visit(idx, samples[idx], seg, (r, x), q, w, base_dim, &mut visitor);
            }
        }
        let last = segments - 1;
        while next_sample < samples.len() {
            let idx = self.order[next_sample];
            Self::record(idx, &rotation, &self.x, layout, out);
            self.visit(
                idx,
                samples[idx],
                last,
                (&rotation, &self.x),
                q,
                w,
                base_dim,
                &mut visitor,
            );
            next_sample += 1;
        }

        // Distal end: b, B (eq. 14) and the tip sensitivity.
        let tip = pose_of(&rotation, Vector3::new(self.x[0], self.x[1], self.x[2]));
        out.tip = tip;
        out.tip_state.copy_from_slice(&self.x[3..3 + n]);
        let y = &self.x[3..3 + n];
        let at = Point {
            segment: last,
            s: s_last,
            state: y,
            world_from_body: &tip,
            actuators: q,
            wrench: w,
        };
        if let Some(v) = visitor {
            v.end(&at, &self.x[base_dim..]);
        }
        self.model.residual(&at, &mut out.residual);
        if cols > 0 {
            self.bp.clear();
            self.model.residual_partials(&at, &mut self.bp);
            self.sigma.fill(0.0);
            if columns == Columns::All {
                self.model.breakpoint_gradient(segments, q, &mut self.sigma);
            }
            let moving = self.sigma.iter().any(|&v| v != 0.0);
            let mut adxi = Vector6::zeros();
            if moving {
                adxi = adjoint_twist(&tip, &self.model.body_twist(last, y));
                self.model.derivative(&at, &mut self.f_minus);
            }
            for k in 0..layout.output_count() {
                let (param, col) = layout.output(k);
                let e = |r: usize| col.map_or(0.0, |j| self.x[layout.e(r, j)]);
                let v = |r: usize| col.map_or(0.0, |j| self.x[layout.v(r, j)]);
                let sig = match param {
                    Param::Actuator(i) => self.sigma[i],
                    _ => 0.0,
                };
                for r6 in 0..6 {
                    out.tip_e[(r6, k)] = e(r6) + adxi[r6] * sig;
                }
                for r in 0..m {
                    let mut acc = match param {
                        Param::Actuator(i) => self.bp.wrt_actuators[(r, i)],
                        Param::Wrench(i) => self.bp.wrt_wrench[(r, i)],
                        Param::Unknown(_) => 0.0,
                    };
                    for c in 0..n {
                        acc += self.bp.wrt_state[(r, c)] * (v(c) + self.f_minus[c] * sig);
                    }
                    for c in 0..6 {
                        acc += self.bp.wrt_pose[(r, c)] * (e(c) + adxi[c] * sig);
                    }
                    out.b[(r, k)] = acc;
                }
            }
            if tracking && !self.defer_stability {
                out.stability = Some(self.track.finish(w));
            }
        }
        if out.residual.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(ShotFailure::Integration(IntegrationFailure::non_finite(
                s_last,
            )))
        }
    }

    /// Hands sample `idx` (arc length `s`, in `segment`, state `(R, x)` there) to the
    /// visitor, if any.
    #[allow(clippy::too_many_arguments)]
    fn visit(
        &self,
        idx: usize,
        s: f64,
        segment: usize,
        (rotation, x): (&Matrix3<f64>, &[f64]),
        q: &[f64],
        w: &Wrench,
        base_dim: usize,
        visitor: &mut Option<&mut dyn PassVisitor<M>>,
    ) {
        if let Some(v) = visitor.as_deref_mut() {
            let n = self.n;
            let pose = pose_of(rotation, Vector3::new(x[0], x[1], x[2]));
            let at = Point {
                segment,
                s,
                state: &x[3..3 + n],
                world_from_body: &pose,
                actuators: q,
                wrench: w,
            };
            v.sample(idx, s, &self.breaks, &at, &x[base_dim..]);
        }
    }

    /// Sample `idx`'s pose and E from the state `(R, x)` at its arc length.
    fn record(idx: usize, rotation: &Matrix3<f64>, x: &[f64], layout: Layout, out: &mut Shot) {
        out.sample_poses[idx] = pose_of(rotation, Vector3::new(x[0], x[1], x[2]));
        for k in 0..layout.output_count() {
            let col = layout.output(k).1;
            for r6 in 0..6 {
                out.sample_e[idx][(r6, k)] = col.map_or(0.0, |j| x[layout.e(r6, j)]);
            }
        }
    }

    /// Applies the transition at interior breakpoint `k` (entering segment k).
    fn transition(
        &mut self,
        k: usize,
        s: f64,
        rotation: &Matrix3<f64>,
        q: &[f64],
        w: &Wrench,
        layout: Layout,
    ) {
        let n = self.n;
        let pose = pose_of(rotation, Vector3::new(self.x[0], self.x[1], self.x[2]));
        self.y_minus.copy_from_slice(&self.x[3..3 + n]);
        let y_minus = &self.y_minus;
        let at = Point {
            segment: k - 1,
            s,
            state: y_minus,
            world_from_body: &pose,
            actuators: q,
            wrench: w,
        };
        self.model.transition(k, &at, &mut self.y_plus);
        let cols = layout.count();
        if cols > 0 {
            self.tp.clear();
            self.model.transition_partials(k, &at, &mut self.tp);
            self.sigma.fill(0.0);
            if layout.columns == Columns::All {
                self.model.breakpoint_gradient(k, q, &mut self.sigma);
            }
            let moving = self.sigma.iter().any(|&v| v != 0.0);
            let (mut ad_minus, mut ad_plus) = (Vector6::zeros(), Vector6::zeros());
            if moving {
                self.model.derivative(&at, &mut self.f_minus);
                ad_minus = adjoint_twist(&pose, &self.model.body_twist(k - 1, y_minus));
                let at_plus = Point {
                    segment: k,
                    state: &self.y_plus,
                    ..at
                };
                self.model.derivative(&at_plus, &mut self.f_plus);
                ad_plus = adjoint_twist(&pose, &self.model.body_twist(k, &self.y_plus));
            } else {
                self.f_minus.fill(0.0);
                self.f_plus.fill(0.0);
            }
            // Row-wise over all columns (E and V are stored row by row): σ per column, then
            // Ê = E + Ad_g ξ⁻ σ and V̂ = V + f⁻ σ in place, V⁺ = T_y V̂ + T_g Ê + T_z − f⁺ σ
            // (T_y V̂ from a copy of V̂) and E⁺ = Ê − Ad_g ξ⁺ σ.
            self.sig_col.clear();
            self.sig_col
                .extend((0..cols).map(|j| match layout.param(j) {
                    Param::Actuator(i) => self.sigma[i],
                    _ => 0.0,
                }));
            let stride = layout.stride();
            let eo = layout.e_offset();
            let (e_rows, v_rows) = self.x[eo..eo + (6 + n) * stride].split_at_mut(6 * stride);
            if moving {
                for r6 in 0..6 {
                    axpy(
                        &mut e_rows[r6 * stride..(r6 + 1) * stride],
                        ad_minus[r6],
                        &self.sig_col,
                    );
                }
                for c in 0..n {
                    axpy(
                        &mut v_rows[c * stride..(c + 1) * stride],
                        self.f_minus[c],
                        &self.sig_col,
                    );
                }
            }
            self.vhat.clear();
            self.vhat.extend_from_slice(v_rows);
            let (ty, tg) = (self.tp.wrt_state.as_slice(), self.tp.wrt_pose.as_slice());
            let (tq, tw) = (
                self.tp.wrt_actuators.as_slice(),
                self.tp.wrt_wrench.as_slice(),
            );
            let nq = layout.nq;
            for r in 0..n {
                let row = &mut v_rows[r * stride..(r + 1) * stride];
                if layout.columns == Columns::All {
                    for i in 0..nq {
                        row[i] = tq[i * n + r];
                    }
                    let nw = layout.nw;
                    for (d, &i) in row[nq..nq + nw].iter_mut().zip(&layout.wrench[..nw]) {
                        *d = tw[i * n + r];
                    }
                    row[nq + nw..].fill(0.0);
                } else {
                    row.fill(0.0);
                }
                for c in 0..n {
                    let t = ty[c * n + r];
                    if t != 0.0 {
                        axpy(row, t, &self.vhat[c * stride..(c + 1) * stride]);
                    }
                }
                for c in 0..6 {
                    let t = tg[c * n + r];
                    if t != 0.0 {
                        axpy(row, t, &e_rows[c * stride..(c + 1) * stride]);
                    }
                }
                if moving {
                    axpy(row, -self.f_plus[r], &self.sig_col);
                }
            }
            if moving {
                for r6 in 0..6 {
                    axpy(
                        &mut e_rows[r6 * stride..(r6 + 1) * stride],
                        -ad_plus[r6],
                        &self.sig_col,
                    );
                }
            }
        }
        self.x[3..3 + n].copy_from_slice(&self.y_plus);
    }
}
