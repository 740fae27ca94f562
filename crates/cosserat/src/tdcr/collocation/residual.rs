//! The tables of the discretisation and the residual with its closed-form Jacobian (the
//! equations are in the parent module's docs).

use super::super::TdcrModel;
use super::super::robot::TendonOffset;
use crate::solver::collocation::{ChebyshevGrid, MAX_POINTS, MagnusOrder, MagnusScheme};
use crate::solver::newton::NonlinearSystem;
use cosserat_lie::so3;
use nalgebra::{Matrix3, Vector3};

/// One tendon at one collocation point: its index and `r, r′, r″` there.
#[derive(Clone, Copy, Debug)]
pub(super) struct TendonAt {
    pub(super) tendon: usize,
    pub(super) off: TendonOffset,
}

/// Everything about one interval between breakpoints that does not change between solves.
#[derive(Clone, Debug)]
pub(super) struct Interval {
    /// Arc length of the interval's start (m).
    pub(super) start: f64,
    /// The grid on `[0, h]` (local arc length `s − start`).
    pub(super) grid: ChebyshevGrid,
    /// `h_j` of the n + 2 Magnus steps.
    pub(super) step_len: Vec<f64>,
    /// `y_weights[(j ν + i) m + l]`: angular part of `Y_i` of step j is `Σ_l · u_l`.
    pub(super) y_weights: Vec<f64>,
    /// `linear_y[j ν + i]`: linear part of `Y_i` of step j is `· e₃`.
    pub(super) linear_y: Vec<f64>,
    /// `ℓ_l(0)` and `ℓ_l(h)`: the interpolant at the interval's ends.
    pub(super) start_basis: Vec<f64>,
    pub(super) end_basis: Vec<f64>,
    /// Tendons present on the interval, at each node (node-major, `tendons_per_node` each).
    pub(super) node_tendons: Vec<TendonAt>,
    /// The same at the interval's start and end (on this interval's routing piece).
    pub(super) start_tendons: Vec<TendonAt>,
    pub(super) end_tendons: Vec<TendonAt>,
}

impl Interval {
    pub(super) fn tendon_count(&self) -> usize {
        self.start_tendons.len()
    }

    pub(super) fn at_node(&self, k: usize) -> &[TendonAt] {
        let c = self.tendon_count();
        &self.node_tendons[k * c..(k + 1) * c]
    }
}

/// The fixed tables of the whole robot.
#[derive(Clone, Debug)]
pub(super) struct Tables {
    pub(super) intervals: Vec<Interval>,
    pub(super) scheme: &'static MagnusScheme,
    /// Nodes per interval, n + 1.
    pub(super) m: usize,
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
        let scheme = order.scheme();
        let (m, nu) = (n + 1, scheme.points());
        let breaks = model.breakpoint_list();
        let at = |set: &[(usize, usize)], s: f64| -> Vec<TendonAt> {
            set.iter()
                .map(|&(i, p)| TendonAt {
                    tendon: i,
                    off: paths[i].pieces[p].offset(s),
                })
                .collect()
        };
        let intervals = (0..breaks.len() - 1)
            .map(|k| {
                let (a0, a1) = (breaks[k], breaks[k + 1]);
                let h = a1 - a0;
                let grid = ChebyshevGrid::new(n, h);
                let steps = grid.step_count();
                let mut step_len = vec![0.0; steps];
                let mut y_weights = vec![0.0; steps * nu * m];
                let mut linear_y = vec![0.0; steps * nu];
                let mut basis = vec![0.0; nu * m];
                for j in 0..steps {
                    let a = grid.step_boundary(j);
                    let hj = grid.step_boundary(j + 1) - a;
                    step_len[j] = hj;
                    for q in 0..nu {
                        grid.lagrange_basis(a + scheme.nodes[q] * hj, &mut basis[q * m..][..m]);
                    }
                    for i in 0..nu {
                        let vinv = &scheme.vandermonde_inverse[i * nu..(i + 1) * nu];
                        linear_y[j * nu + i] = hj * vinv.iter().sum::<f64>();
                        for l in 0..m {
                            y_weights[(j * nu + i) * m + l] =
                                hj * (0..nu).map(|q| vinv[q] * basis[q * m + l]).sum::<f64>();
                        }
                    }
                }
                let mut start_basis = vec![0.0; m];
                let mut end_basis = vec![0.0; m];
                grid.lagrange_basis(0.0, &mut start_basis);
                grid.lagrange_basis(h, &mut end_basis);
                let set = model.active(k);
                let node_tendons = grid.nodes().iter().flat_map(|&c| at(set, a0 + c)).collect();
                Interval {
                    start: a0,
                    step_len,
                    y_weights,
                    linear_y,
                    start_basis,
                    end_basis,
                    node_tendons,
                    start_tendons: at(set, a0),
                    end_tendons: at(set, a1),
                    grid,
                }
            })
            .collect();
        let (_, k_bt) = model.stiffness();
        let l = robot.length();
        Self {
            intervals,
            scheme,
            m,
            k_bt,
            u_star: robot.backbone().precurvature(),
            c_eq: l * l / k_bt.x,
            c_bc: l / k_bt.x,
        }
    }

    /// Number of unknowns, 3 (n + 1) per interval.
    pub(super) fn dim(&self) -> usize {
        3 * self.m * self.intervals.len()
    }
}

#[inline]
pub(super) fn node_u(x: &[f64], g: usize) -> Vector3<f64> {
    Vector3::new(x[3 * g], x[3 * g + 1], x[3 * g + 2])
}

#[inline]
fn add_block(jac: &mut [f64], nn: usize, row: usize, col: usize, b: &Matrix3<f64>) {
    for a in 0..3 {
        let r = &mut jac[(row + a) * nn + 3 * col..][..3];
        for c in 0..3 {
            r[c] += b[(a, c)];
        }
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
    let m = t.m;
    let n = m - 1;
    let nn = t.dim();
    let nu = t.scheme.points();
    let k_count = t.intervals.len();
    if let Some(j) = jac.as_deref_mut() {
        j.fill(0.0);
        theta.fill(Matrix3::zeros());
    }
    let mut rot = Matrix3::identity();
    for (ki, iv) in t.intervals.iter().enumerate() {
        let g0 = ki * m;
        let d = iv.grid.differentiation_matrix();
        // Nodes up to the end of this interval carry a rotation sensitivity.
        let live = g0 + m;
        for j in 0..iv.step_len.len() {
            let mut a = [Vector3::zeros(); MAX_POINTS];
            for (i, ai) in a.iter_mut().enumerate().take(nu) {
                let w = &iv.y_weights[(j * nu + i) * m..][..m];
                for l in 0..m {
                    *ai += node_u(x, g0 + l) * w[l];
                }
            }
            let mut dpsi = [Matrix3::zeros(); MAX_POINTS];
            let psi = t.scheme.rotation_with_derivative(&a[..nu], &mut dpsi);
            let q = so3::exp_matrix(&psi);
            rot *= q;
            if jac.is_some() {
                let jr = so3::right_jacobian(&psi);
                let mut b = [Matrix3::zeros(); MAX_POINTS];
                for i in 0..nu {
                    b[i] = jr * dpsi[i];
                }
                let qt = q.transpose();
                for th in theta[..g0].iter_mut() {
                    *th = qt * *th;
                }
                for l in 0..m {
                    let mut th = qt * theta[g0 + l];
                    for i in 0..nu {
                        th += b[i] * iv.y_weights[(j * nu + i) * m + l];
                    }
                    theta[g0 + l] = th;
                }
            }
            // Step j ends at node j: collocate there, except at node 0 (left out).
            if (1..=n).contains(&j) {
                let row = 3 * (g0 + j - 1);
                let u = node_u(x, g0 + j);
                let mut du = Vector3::zeros();
                for l in 0..m {
                    du += node_u(x, g0 + l) * d[j * m + l];
                }
                let fb = rot.tr_mul(force);
                let (e, p) = moment_equation(t, iv.at_node(j), tau, &u, &du, &fb, jac.is_some());
                let e = e * t.c_eq;
                r[row..row + 3].copy_from_slice(e.as_slice());
                if let (Some(jm), Some((e_u, e_du, e_th))) = (jac.as_deref_mut(), p) {
                    let e_th = e_th * t.c_eq;
                    let e_du = e_du * t.c_eq;
                    for (l, th) in theta[..live].iter().enumerate() {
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
        }
        // The condition at the interval's distal end: `rot` is R there.
        let row = 3 * (g0 + n);
        let mut u_end = Vector3::zeros();
        for l in 0..m {
            u_end += node_u(x, g0 + l) * iv.end_basis[l];
        }
        let (w_minus, dw_minus) = total_moment(t, &iv.end_tendons, tau, &u_end);
        let last = ki + 1 == k_count;
        let (e, next) = if last {
            (w_minus - rot.tr_mul(moment), None)
        } else {
            let nx = &t.intervals[ki + 1];
            let g1 = g0 + m;
            let mut u_start = Vector3::zeros();
            for l in 0..m {
                u_start += node_u(x, g1 + l) * nx.start_basis[l];
            }
            let (w_plus, dw_plus) = total_moment(t, &nx.start_tendons, tau, &u_start);
            (w_minus - w_plus, Some((g1, dw_plus)))
        };
        let e = e * t.c_bc;
        r[row..row + 3].copy_from_slice(e.as_slice());
        if let Some(jm) = jac.as_deref_mut() {
            let dw_minus = dw_minus * t.c_bc;
            for l in 0..m {
                add_block(jm, nn, row, g0 + l, &(dw_minus * iv.end_basis[l]));
            }
            if let Some((g1, dw_plus)) = next {
                let dw_plus = dw_plus * t.c_bc;
                for l in 0..m {
                    add_block(
                        jm,
                        nn,
                        row,
                        g1 + l,
                        &(-dw_plus * t.intervals[ki + 1].start_basis[l]),
                    );
                }
            } else {
                let e_th = -so3::hat(&rot.tr_mul(moment)) * t.c_bc;
                for (l, th) in theta[..live].iter().enumerate() {
                    add_block(jm, nn, row, l, &(e_th * th));
                }
            }
        }
    }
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
