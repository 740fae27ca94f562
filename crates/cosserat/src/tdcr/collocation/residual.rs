//! The tables of the discretisation and the residual with its closed-form Jacobian (the
//! equations are in the parent module's docs). The grid, the Magnus tables and the Magnus sweep
//! with its rotation sensitivities are the shared collocation kernel
//! ([`crate::solver::collocation::piecewise`]); what is here is the TDCR's: the tendons at the
//! nodes and interval ends, and the rows of the residual.

use super::super::TdcrModel;
use super::super::robot::TendonOffset;
use crate::solver::collocation::MagnusOrder;
use crate::solver::collocation::piecewise::{
    NodeAt, Piecewise, SweepVisitor, add_block, combine, node_u,
};
use crate::solver::newton::NonlinearSystem;
use cosserat_lie::so3;
use nalgebra::{Matrix3, Vector3};

/// One tendon at one collocation point: its index and `r, r′, r″` there.
#[derive(Clone, Copy, Debug)]
pub(super) struct TendonAt {
    pub(super) tendon: usize,
    pub(super) off: TendonOffset,
}

/// The tendons of one interval between breakpoints, at its nodes and ends (fixed between
/// solves); the interval's grid and Magnus tables are in [`Tables::pw`].
#[derive(Clone, Debug)]
pub(super) struct IntervalTendons {
    /// Tendons present on the interval, at each node (node-major, `tendon_count` each).
    node_tendons: Vec<TendonAt>,
    /// The same at the interval's start and end (on this interval's routing piece).
    pub(super) start_tendons: Vec<TendonAt>,
    end_tendons: Vec<TendonAt>,
}

impl IntervalTendons {
    fn at_node(&self, k: usize) -> &[TendonAt] {
        let c = self.start_tendons.len();
        &self.node_tendons[k * c..(k + 1) * c]
    }
}

/// The fixed tables of the whole robot.
#[derive(Clone, Debug)]
pub(super) struct Tables {
    /// The intervals between breakpoints and their Magnus tables (the shared kernel).
    pub(super) pw: Piecewise,
    /// The tendons of each interval.
    pub(super) tendons: Vec<IntervalTendons>,
    /// `K_bt` (diagonal), `u*`.
    pub(super) k_bt: Vector3<f64>,
    pub(super) u_star: Vector3<f64>,
    /// Row scales: collocated rows `L²/EI`, condition rows `L/EI`.
    pub(super) c_eq: f64,
    pub(super) c_bc: f64,
}

impl Tables {
    pub(super) fn new(model: &TdcrModel, n: usize, order: MagnusOrder) -> Self {
        let robot = model.robot();
        let paths = robot.tendon_paths();
        let breaks = model.breakpoint_list();
        // Node c_0 of each interval is left out (the rod's `OmittedEquation::NearestBase`).
        let pw = Piecewise::new(breaks, n, order, 1);
        let at = |set: &[(usize, usize)], s: f64| -> Vec<TendonAt> {
            set.iter()
                .map(|&(i, p)| TendonAt {
                    tendon: i,
                    off: paths[i].pieces[p].offset(s),
                })
                .collect()
        };
        let tendons = pw
            .intervals
            .iter()
            .enumerate()
            .map(|(k, iv)| {
                let (a0, a1) = (breaks[k], breaks[k + 1]);
                let set = model.active(k);
                IntervalTendons {
                    node_tendons: iv
                        .grid
                        .nodes()
                        .iter()
                        .flat_map(|&c| at(set, a0 + c))
                        .collect(),
                    start_tendons: at(set, a0),
                    end_tendons: at(set, a1),
                }
            })
            .collect();
        let (_, k_bt) = model.stiffness();
        let l = robot.length();
        Self {
            pw,
            tendons,
            k_bt,
            u_star: robot.backbone().precurvature(),
            c_eq: l * l / k_bt.x,
            c_bc: l / k_bt.x,
        }
    }

    /// Number of unknowns, 3 (n + 1) per interval.
    pub(super) fn dim(&self) -> usize {
        self.pw.dim()
    }
}

/// `D(x)` of the model docs for unit tension: the derivative of `(I − t tᵀ) x / ρ` with respect
/// to `ṗ` (`t = ṗ/ρ`).
#[inline]
fn d_unit(t: &Vector3<f64>, rho: f64, x: &Vector3<f64>) -> Matrix3<f64> {
    let tx = t.dot(x);
    let ttt = t * t.transpose();
    (ttt * (3.0 * tx) - Matrix3::identity() * tx - x * t.transpose() - t * x.transpose())
        / (rho * rho)
}

/// `ṗ, ρ, t, (I − t tᵀ)/ρ` of a tendon at curvature u (Kirchhoff: `v = e₃`).
#[inline]
fn tendon_geometry(
    off: &TendonOffset,
    u: &Vector3<f64>,
) -> (Vector3<f64>, f64, Vector3<f64>, Matrix3<f64>) {
    let pd = Vector3::z() + u.cross(&off.r) + off.dr;
    let rho = pd.norm();
    let t = pd / rho;
    let a_unit = (Matrix3::identity() - t * t.transpose()) / rho;
    (pd, rho, t, a_unit)
}

/// The tendon-augmented moment `W_M(u) = K (u − u*) + Σ τ_i r_i × t_i(u)` and its derivative
/// `∂W_M/∂u = K − Σ r̂_i A_i r̂_i`.
pub(super) fn total_moment(
    t: &Tables,
    set: &[TendonAt],
    tau: &[f64],
    u: &Vector3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let mut w = t.k_bt.component_mul(&(u - t.u_star));
    let mut d = Matrix3::from_diagonal(&t.k_bt);
    for ta in set {
        let (_, _, tv, a_unit) = tendon_geometry(&ta.off, u);
        let tau_i = tau[ta.tendon];
        let rh = so3::hat(&ta.off.r);
        w += ta.off.r.cross(&tv) * tau_i;
        d -= rh * a_unit * rh * tau_i;
    }
    (w, d)
}

/// The backbone's body-frame internal force `n = Rᵀ F − Σ τ_i t_i` at a point.
pub(super) fn backbone_force(
    set: &[TendonAt],
    tau: &[f64],
    u: &Vector3<f64>,
    force_in_body: &Vector3<f64>,
) -> Vector3<f64> {
    let mut n = *force_in_body;
    for ta in set {
        let (_, _, tv, _) = tendon_geometry(&ta.off, u);
        n -= tv * tau[ta.tendon];
    }
    n
}

/// The collocated moment equation `E(u, u′, R)` at a node and, optionally, its partials
/// `(∂E/∂u, ∂E/∂u′, ∂E/∂θ)` (module docs).
#[allow(clippy::type_complexity)]
fn moment_equation(
    t: &Tables,
    set: &[TendonAt],
    tau: &[f64],
    u: &Vector3<f64>,
    du: &Vector3<f64>,
    force_in_body: &Vector3<f64>,
    partials: bool,
) -> (
    Vector3<f64>,
    Option<(Matrix3<f64>, Matrix3<f64>, Matrix3<f64>)>,
) {
    let kmat = Matrix3::from_diagonal(&t.k_bt);
    let mb = t.k_bt.component_mul(&(u - t.u_star));
    let mut n = *force_in_body;
    let mut e = kmat * du + u.cross(&mb);
    let uh = so3::hat(u);
    let mut e_u = uh * kmat - so3::hat(&mb);
    let mut e_du = kmat;
    let mut n_u = Matrix3::zeros();
    for ta in set {
        let (pd, rho, tv, a_unit) = tendon_geometry(&ta.off, u);
        let tau_i = tau[ta.tendon];
        let off = &ta.off;
        n -= tv * tau_i;
        let w = u.cross(&pd) + u.cross(&off.dr) + off.ddr + du.cross(&off.r);
        let a = a_unit * tau_i;
        let aw = a * w;
        e += off.r.cross(&aw);
        if partials {
            let rh = so3::hat(&off.r);
            let d = d_unit(&tv, rho, &w) * tau_i;
            let dw_du = -so3::hat(&pd) - uh * rh - so3::hat(&off.dr);
            e_u += rh * (-d * rh + a * dw_du);
            e_du -= rh * a * rh;
            n_u += a * rh;
        }
    }
    let e3h = so3::hat(&Vector3::z());
    e += Vector3::z().cross(&n);
    let p = partials.then(|| (e_u + e3h * n_u, e_du, e3h * so3::hat(force_in_body)));
    (e, p)
}

/// The TDCR's rows (parent module docs), written during the Magnus sweep: the moment equation
/// at the collocated nodes, the jump conditions at the interior breakpoints, the tip condition.
struct TdcrRows<'a> {
    t: &'a Tables,
    tau: &'a [f64],
    force: &'a Vector3<f64>,
    moment: &'a Vector3<f64>,
    x: &'a [f64],
    r: &'a mut [f64],
    jac: Option<&'a mut [f64]>,
}

impl SweepVisitor for TdcrRows<'_> {
    fn node(&mut self, at: NodeAt, rot: &Matrix3<f64>, theta: Option<&[Matrix3<f64>]>) {
        let (t, x) = (self.t, self.x);
        let m = t.pw.m;
        let nn = t.dim();
        let (ki, j, row) = (at.interval, at.node, at.row);
        let g0 = ki * m;
        let d = t.pw.intervals[ki].grid.differentiation_matrix();
        let u = node_u(x, g0 + j);
        let du = combine(x, g0, &d[j * m..(j + 1) * m]);
        let fb = rot.tr_mul(self.force);
        let set = t.tendons[ki].at_node(j);
        let (e, p) = moment_equation(t, set, self.tau, &u, &du, &fb, theta.is_some());
        let e = e * t.c_eq;
        self.r[3 * row..3 * row + 3].copy_from_slice(e.as_slice());
        if let (Some(jm), Some(theta), Some((e_u, e_du, e_th))) =
            (self.jac.as_deref_mut(), theta, p)
        {
            let e_th = e_th * t.c_eq;
            let e_du = e_du * t.c_eq;
            for (l, th) in theta.iter().enumerate() {
                let mut blk = e_th * th;
                if l >= g0 {
                    blk += e_du * d[j * m + (l - g0)];
                    if l == g0 + j {
                        blk += e_u * t.c_eq;
                    }
                }
                add_block(jm, nn, row, l, &blk);
            }
        }
    }

    fn interval_end(
        &mut self,
        ki: usize,
        row: usize,
        rot: &Matrix3<f64>,
        theta: Option<&[Matrix3<f64>]>,
    ) {
        // The condition at the interval's distal end: `rot` is R there.
        let (t, x, tau) = (self.t, self.x, self.tau);
        let m = t.pw.m;
        let nn = t.dim();
        let g0 = ki * m;
        let u_end = t.pw.end_value(x, ki);
        let (w_minus, dw_minus) = total_moment(t, &t.tendons[ki].end_tendons, tau, &u_end);
        let last = ki + 1 == t.pw.intervals.len();
        let (e, next) = if last {
            (w_minus - rot.tr_mul(self.moment), None)
        } else {
            let u_start = t.pw.start_value(x, ki + 1);
            let next_set = &t.tendons[ki + 1].start_tendons;
            let (w_plus, dw_plus) = total_moment(t, next_set, tau, &u_start);
            (w_minus - w_plus, Some((g0 + m, dw_plus)))
        };
        let e = e * t.c_bc;
        self.r[3 * row..3 * row + 3].copy_from_slice(e.as_slice());
        if let (Some(jm), Some(theta)) = (self.jac.as_deref_mut(), theta) {
            let end_basis = &t.pw.intervals[ki].end_basis;
            let dw_minus = dw_minus * t.c_bc;
            for l in 0..m {
                add_block(jm, nn, row, g0 + l, &(dw_minus * end_basis[l]));
            }
            if let Some((g1, dw_plus)) = next {
                let start_basis = &t.pw.intervals[ki + 1].start_basis;
                let dw_plus = dw_plus * t.c_bc;
                for l in 0..m {
                    add_block(jm, nn, row, g1 + l, &(-dw_plus * start_basis[l]));
                }
            } else {
                let e_th = -so3::hat(&rot.tr_mul(self.moment)) * t.c_bc;
                for (l, th) in theta.iter().enumerate() {
                    add_block(jm, nn, row, l, &(e_th * th));
                }
            }
        }
    }
}

/// The dimensionless residual and, optionally, its Jacobian (row-major). `theta` is scratch of
/// one 3 × 3 block per node of the robot. `force`, `moment`: the tip wrench in the base frame.
#[allow(clippy::too_many_arguments)]
pub(super) fn evaluate(
    t: &Tables,
    tau: &[f64],
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
    theta: &mut [Matrix3<f64>],
    x: &[f64],
    r: &mut [f64],
    mut jac: Option<&mut [f64]>,
) {
    let with_jacobian = jac.is_some();
    if let Some(j) = jac.as_deref_mut() {
        j.fill(0.0);
    }
    let mut rows = TdcrRows {
        t,
        tau,
        force,
        moment,
        x,
        r,
        jac,
    };
    t.pw.sweep(x, with_jacobian.then_some(theta), &mut rows);
}

/// The residual system handed to the Newton kernel.
pub(super) struct System<'a> {
    pub(super) tables: &'a Tables,
    pub(super) tau: &'a [f64],
    pub(super) force: Vector3<f64>,
    pub(super) moment: Vector3<f64>,
    pub(super) theta: &'a mut [Matrix3<f64>],
}

impl NonlinearSystem for System<'_> {
    fn dim(&self) -> usize {
        self.tables.dim()
    }

    fn evaluate(&mut self, x: &[f64], residual: &mut [f64], jacobian: Option<&mut [f64]>) {
        evaluate(
            self.tables,
            self.tau,
            &self.force,
            &self.moment,
            self.theta,
            x,
            residual,
            jacobian,
        );
    }
}
