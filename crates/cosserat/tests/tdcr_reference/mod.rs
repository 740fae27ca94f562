//! Rucker & Webster, "Statics and dynamics of continuum robots with general tendon routing and
//! external loading" (IEEE T-RO 2011), written again here with nothing of the library: a plain
//! fixed-step classical Runge–Kutta 4 on `(p, R, y)` (the rotation integrated entry by entry, as
//! the paper's own code does), the paper's block system for the strains' derivatives, and a
//! shooting method of its own (Newton with a central-difference Jacobian, a continuation in the
//! actuation and the load from the straight robot).
//!
//! Backbones: Cosserat (state `(v − e₃, u)`, the paper's eqs. 17–18) and Kirchhoff (`v ≡ e₃`, state
//! `(n, u)`, the force balance solved for `n′` after the moment balance gives `u′`).
//!
//! # Where a tendon ends or a routing kinks
//! Cut the robot at s: what the distal part exerts on the proximal one is the backbone's `n`,
//! `m` plus every tendon crossing the cut, `τ_j t_j` at `r_j` — the total `W`. A slice
//! `[s⁻, s⁺]` carries no external load, so `W(s⁻) = W(s⁺)`: the ending tendons' termination
//! force and moment, **and** the point force `τ_j (t_j⁻ − t_j⁺)` that a tendon which passes
//! exerts where its tangent turns (the backbone's `u` and `v` jump under the termination moment,
//! so the tangent `ṗ_j = v + u × r_j + r_j′` of a passing tendon jumps with them, and a
//! tensioned tendon that turns presses on its disk). That is the stationarity condition of the
//! potential energy (elastic energy + `Σ τ_j · length_j` − work of the loads) at the cut; a rule
//! that adds only the ending tendons' force leaves that point force out, which costs ~0.3 mm on
//! the benchmark robot under a 0.2 N tip force (see `tdcr_independent.rs`).

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

/// One routing piece: `ρ(s) = ρ₀ + ρ′ (s − s₀)`, `φ(s) = φ₀ + ω (s − s₀)` on `[s₀, s₁)`.
#[derive(Clone, Copy, Debug)]
pub struct RefPiece {
    pub start: f64,
    pub rho0: f64,
    pub phi0: f64,
    pub rho_rate: f64,
    pub twist: f64,
}

#[derive(Clone, Debug)]
pub struct RefTendon {
    /// Where it is attached (m).
    pub end: f64,
    pub pieces: Vec<RefPiece>,
}

impl RefTendon {
    /// `(r, r′, r″)` at s on the piece that holds `(s_mid)` (a point inside the interval).
    fn offset(&self, s: f64, s_mid: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let p = self
            .pieces
            .iter()
            .rev()
            .find(|p| p.start <= s_mid)
            .unwrap_or(&self.pieces[0]);
        let ds = s - p.start;
        let rho = p.rho0 + p.rho_rate * ds;
        let phi = p.phi0 + p.twist * ds;
        let e = Vector3::new(phi.cos(), phi.sin(), 0.0);
        let t = Vector3::new(-phi.sin(), phi.cos(), 0.0);
        let r = e * rho;
        let dr = e * p.rho_rate + t * (rho * p.twist);
        let ddr = t * (2.0 * p.rho_rate * p.twist) - e * (rho * p.twist * p.twist);
        (r, dr, ddr)
    }
}

#[derive(Clone, Debug)]
pub struct RefRobot {
    pub cosserat: bool,
    /// `(GA, GA, EA)`.
    pub k_se: Vector3<f64>,
    /// `(EI, EI, GJ)`.
    pub k_bt: Vector3<f64>,
    pub u_star: Vector3<f64>,
    /// World-frame force per length (gravity).
    pub f_dist: Vector3<f64>,
    pub length: f64,
    pub tendons: Vec<RefTendon>,
    /// Classical RK4 steps per metre.
    pub steps_per_metre: f64,
}

fn hat(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The integrated state: position, rotation (world from body), the six strains / forces.
#[derive(Clone, Copy, Debug)]
pub struct State {
    pub p: Vector3<f64>,
    pub r: Matrix3<f64>,
    pub y: Vector6<f64>,
}

impl State {
    fn axpy(&self, h: f64, d: &State) -> State {
        State {
            p: self.p + d.p * h,
            r: self.r + d.r * h,
            y: self.y + d.y * h,
        }
    }
}

pub struct Tip {
    pub p: Vector3<f64>,
    pub r: Matrix3<f64>,
    pub residual: Vector6<f64>,
}

impl RefRobot {
    fn breakpoints(&self) -> Vec<f64> {
        let mut b = vec![0.0, self.length];
        for t in &self.tendons {
            if t.end < self.length - 1e-12 {
                b.push(t.end);
            }
            b.extend(t.pieces.iter().skip(1).map(|p| p.start));
        }
        b.sort_by(f64::total_cmp);
        b.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        b
    }

    /// `(v, n)` of a state (Cosserat: the state holds `v − e₃`, so that `n = K_se (v − e₃)`
    /// keeps its digits).
    fn strain_force(&self, y: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let a = Vector3::new(y[0], y[1], y[2]);
        if self.cosserat {
            (Vector3::z() + a, self.k_se.component_mul(&a))
        } else {
            (Vector3::z(), a)
        }
    }

    /// The tendons present on the interval around `s_mid`.
    fn present(&self, s_mid: f64) -> Vec<usize> {
        (0..self.tendons.len())
            .filter(|&i| self.tendons[i].end > s_mid)
            .collect()
    }

    /// The paper's equations: `(p′, R′, y′)` at s on the interval around `s_mid`.
    fn rate(&self, s: f64, s_mid: f64, x: &State, tau: &[f64], set: &[usize]) -> State {
        let u = Vector3::new(x.y[3], x.y[4], x.y[5]);
        let (v, n) = self.strain_force(&x.y);
        let m = self.k_bt.component_mul(&(u - self.u_star));
        let uh = hat(&u);
        let mut a_sum = Matrix3::zeros();
        let mut g_sum = Matrix3::zeros();
        let mut b_sum = Matrix3::zeros();
        let mut h_sum = Matrix3::zeros();
        let mut a_vec = Vector3::zeros();
        let mut b_vec = Vector3::zeros();
        for &i in set {
            let (r, dr, ddr) = self.tendons[i].offset(s, s_mid);
            let pd = uh * r + dr + v;
            let norm = pd.norm();
            let pdh = hat(&pd);
            let ai = -(pdh * pdh) * (tau[i] / (norm * norm * norm));
            let rh = hat(&r);
            a_sum += ai;
            g_sum -= ai * rh;
            b_sum += rh * ai;
            h_sum -= rh * ai * rh;
            let a = ai * (uh * pd + uh * dr + ddr);
            a_vec += a;
            b_vec += rh * a;
        }
        let rt_f = x.r.transpose() * self.f_dist;
        let kbt = Matrix3::from_diagonal(&self.k_bt);
        let (dv, du) = if self.cosserat {
            let kse = Matrix3::from_diagonal(&self.k_se);
            let d = -uh * n - rt_f - a_vec;
            let c = -uh * m - hat(&v) * n - b_vec;
            let mut mm = Matrix6::zeros();
            mm.fixed_view_mut::<3, 3>(0, 0).copy_from(&(kse + a_sum));
            mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&g_sum);
            mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&b_sum);
            mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&(kbt + h_sum));
            let rhs = Vector6::new(d.x, d.y, d.z, c.x, c.y, c.z);
            let sol = mm.lu().solve(&rhs).expect("regular block system");
            (
                Vector3::new(sol[0], sol[1], sol[2]),
                Vector3::new(sol[3], sol[4], sol[5]),
            )
        } else {
            let c = -uh * m - hat(&Vector3::z()) * n - b_vec;
            let du = (kbt + h_sum).lu().solve(&c).expect("regular moment system");
            let dn = -uh * n - rt_f - a_vec - g_sum * du;
            (dn, du)
        };
        State {
            p: x.r * v,
            r: x.r * uh,
            y: Vector6::new(dv.x, dv.y, dv.z, du.x, du.y, du.z),
        }
    }

    /// The total force and moment `W` across a cut at s (body frame) with the tendons `set` on
    /// their pieces around `s_mid`.
    fn total(
        &self,
        s: f64,
        s_mid: f64,
        y: &Vector6<f64>,
        tau: &[f64],
        set: &[usize],
    ) -> Vector6<f64> {
        let u = Vector3::new(y[3], y[4], y[5]);
        let (v, mut f) = self.strain_force(y);
        let mut l = self.k_bt.component_mul(&(u - self.u_star));
        for &i in set {
            let (r, dr, _) = self.tendons[i].offset(s, s_mid);
            let pd = u.cross(&r) + dr + v;
            let t = pd / pd.norm();
            f += t * tau[i];
            l += r.cross(&t) * tau[i];
        }
        Vector6::new(f.x, f.y, f.z, l.x, l.y, l.z)
    }

    /// `W(y⁺; after) = target` by Newton with a central-difference Jacobian, from `y`.
    fn solve_total(
        &self,
        s: f64,
        s_mid: f64,
        target: &Vector6<f64>,
        tau: &[f64],
        set: &[usize],
        y: &mut Vector6<f64>,
    ) {
        for _ in 0..30 {
            let f0 = self.total(s, s_mid, y, tau, set) - target;
            let mut jac = Matrix6::zeros();
            for c in 0..6 {
                let h = 1e-6 * (1.0 + y[c].abs());
                let mut yp = *y;
                let mut ym = *y;
                yp[c] += h;
                ym[c] -= h;
                let d = (self.total(s, s_mid, &yp, tau, set) - self.total(s, s_mid, &ym, tau, set))
                    / (2.0 * h);
                jac.set_column(c, &d);
            }
            let d = jac.lu().solve(&f0).expect("regular transition");
            *y -= d;
            if d.norm() <= 1e-15 * (1.0 + y.norm()) {
                break;
            }
        }
    }

    /// Integrates from the base state `y0` (base at the origin, body z along world z) and
    /// returns the tip and the distal residual `W(L) − [Rᵀ F; Rᵀ L]`, scaled (force rows by
    /// `L²/EI`, moment rows by `1/EI`).
    pub fn shoot(
        &self,
        y0: &Vector6<f64>,
        tau: &[f64],
        force: &Vector3<f64>,
        moment: &Vector3<f64>,
    ) -> Tip {
        let b = self.breakpoints();
        let mut x = State {
            p: Vector3::zeros(),
            r: Matrix3::identity(),
            y: *y0,
        };
        for k in 0..b.len() - 1 {
            let (s0, s1) = (b[k], b[k + 1]);
            let mid = 0.5 * (s0 + s1);
            let set = self.present(mid);
            let steps = ((s1 - s0) * self.steps_per_metre).ceil().max(1.0) as usize;
            let h = (s1 - s0) / steps as f64;
            for j in 0..steps {
                let s = s0 + j as f64 * h;
                let k1 = self.rate(s, mid, &x, tau, &set);
                let k2 = self.rate(s + 0.5 * h, mid, &x.axpy(0.5 * h, &k1), tau, &set);
                let k3 = self.rate(s + 0.5 * h, mid, &x.axpy(0.5 * h, &k2), tau, &set);
                let k4 = self.rate(s + h, mid, &x.axpy(h, &k3), tau, &set);
                x = State {
                    p: x.p + (k1.p + k2.p * 2.0 + k3.p * 2.0 + k4.p) * (h / 6.0),
                    r: x.r + (k1.r + k2.r * 2.0 + k3.r * 2.0 + k4.r) * (h / 6.0),
                    y: x.y + (k1.y + k2.y * 2.0 + k3.y * 2.0 + k4.y) * (h / 6.0),
                };
            }
            if k + 2 < b.len() {
                let next_mid = 0.5 * (b[k + 1] + b[k + 2]);
                let after = self.present(next_mid);
                let target = self.total(s1, mid, &x.y, tau, &set);
                let mut y = x.y;
                self.solve_total(s1, next_mid, &target, tau, &after, &mut y);
                x.y = y;
            }
        }
        let l = self.length;
        let last = self.present(l - 1e-9);
        let w = self.total(l, l - 1e-9, &x.y, tau, &last);
        let rt = x.r.transpose();
        let (f, m) = (rt * force, rt * moment);
        let ei = self.k_bt.x;
        let c = l * l / ei;
        let residual = Vector6::new(
            c * (w[0] - f.x),
            c * (w[1] - f.y),
            c * (w[2] - f.z),
            (w[3] - m.x) / ei,
            (w[4] - m.y) / ei,
            (w[5] - m.z) / ei,
        );
        Tip {
            p: x.p,
            r: x.r,
            residual,
        }
    }

    fn jacobian(
        &self,
        y: &Vector6<f64>,
        tau: &[f64],
        f: &Vector3<f64>,
        l: &Vector3<f64>,
    ) -> Matrix6<f64> {
        let mut jac = Matrix6::zeros();
        for c in 0..6 {
            let h = self.unknown_scale(c) * 1e-6;
            let mut yp = *y;
            let mut ym = *y;
            yp[c] += h;
            ym[c] -= h;
            let d = (self.shoot(&yp, tau, f, l).residual - self.shoot(&ym, tau, f, l).residual)
                / (2.0 * h);
            jac.set_column(c, &d);
        }
        jac
    }

    fn unknown_scale(&self, c: usize) -> f64 {
        if c >= 3 {
            1.0 / self.length
        } else if self.cosserat {
            self.k_bt.x / (self.length * self.length) / self.k_se[c]
        } else {
            self.k_bt.x / (self.length * self.length)
        }
    }

    /// Newton from `y` with a backtracking line search on the residual norm (a chord iteration
    /// when `chord` is given); `None` if it does not reach the residual's rounding floor.
    pub fn newton(
        &self,
        y: &mut Vector6<f64>,
        tau: &[f64],
        f: &Vector3<f64>,
        l: &Vector3<f64>,
        chord: Option<&Matrix6<f64>>,
    ) -> Option<Tip> {
        let mut tip = self.shoot(y, tau, f, l);
        for _ in 0..60 {
            let norm = tip.residual.norm();
            if std::env::var("REF_DEBUG").is_ok() {
                eprintln!("ref newton {norm:e} y {:?}", y.as_slice());
            }
            if !norm.is_finite() {
                return None;
            }
            if norm < 1e-13 {
                return Some(tip);
            }
            let jac = match chord {
                Some(j) => *j,
                None => self.jacobian(y, tau, f, l),
            };
            let d = jac.lu().solve(&tip.residual)?;
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let trial = *y - d * alpha;
                let t = self.shoot(&trial, tau, f, l);
                let n = t.residual.norm();
                if n.is_finite() && n < norm {
                    *y = trial;
                    tip = t;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // No step reduces the residual: at its rounding floor, or lost.
                return (norm < 1e-10).then_some(tip);
            }
        }
        (tip.residual.norm() < 1e-10).then_some(tip)
    }

    /// The base state that balances the loads by statics with the robot straight: the total
    /// wrench at the base equals the tip force and its moment about the base (exact without
    /// loads, where the shooting problem is an initial value problem).
    fn statics_guess(&self, tau: &[f64], f: &Vector3<f64>, l: &Vector3<f64>) -> Vector6<f64> {
        let len = self.length;
        let tip = Vector3::new(0.0, 0.0, len);
        let force = f + self.f_dist * len;
        let moment = l + tip.cross(f) + (tip * 0.5).cross(&(self.f_dist * len));
        let target = Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z);
        let first = self.breakpoints()[1];
        let mid = 0.5 * first;
        let mut y = Vector6::zeros();
        self.solve_total(0.0, mid, &target, tau, &self.present(mid), &mut y);
        y
    }

    /// The base state of the equilibrium reached by ramping the tensions and the loads together
    /// from the straight, unloaded robot, `λ: 0 → 1` in steps of at most `1/steps` (halved where
    /// Newton fails), each started from the last solution moved by the change of the statics
    /// guess.
    pub fn solve_from_straight(
        &self,
        tau: &[f64],
        f: &Vector3<f64>,
        l: &Vector3<f64>,
        steps: usize,
    ) -> Vector6<f64> {
        let gravity = self.f_dist;
        let mut robot = self.clone();
        let at = |robot: &mut RefRobot, lam: f64| {
            robot.f_dist = gravity * lam;
            let tk: Vec<f64> = tau.iter().map(|t| t * lam).collect();
            (tk, f * lam, l * lam)
        };
        let (mut lam, mut step) = (0.0, 1.0 / steps as f64);
        let mut y = Vector6::zeros();
        let mut guess_last = Vector6::zeros();
        while lam < 1.0 {
            let target = (lam + step).min(1.0);
            let (tk, fk, lk) = at(&mut robot, target);
            let guess = robot.statics_guess(&tk, &fk, &lk);
            let mut yk = y + (guess - guess_last);
            if robot.newton(&mut yk, &tk, &fk, &lk, None).is_some() {
                lam = target;
                y = yk;
                guess_last = guess;
                step = (2.0 * step).min(1.0 / steps as f64);
            } else {
                step *= 0.5;
                assert!(step > 1e-4, "reference continuation failed at λ = {lam}");
            }
        }
        y
    }

    /// Tip position and rotation of the equilibrium near `y` for `(tau, f, l)`.
    pub fn tip(
        &self,
        y: &mut Vector6<f64>,
        tau: &[f64],
        f: &Vector3<f64>,
        l: &Vector3<f64>,
    ) -> Tip {
        self.newton(y, tau, f, l, None)
            .expect("reference Newton converged")
    }

    /// Central differences of the solved tip pose: the spatial Jacobian (6 × m, rows `[v; ω]`)
    /// and compliance (6 × 6, columns `[f; l]`), and `∂p/∂τ` (3 × m), from re-solves started at
    /// `y` (chord Newton with the Jacobian at `y`).
    pub fn sensitivities(
        &self,
        y: &Vector6<f64>,
        tau: &[f64],
        f: &Vector3<f64>,
        l: &Vector3<f64>,
    ) -> (nalgebra::DMatrix<f64>, Matrix6<f64>, nalgebra::DMatrix<f64>) {
        let jac = self.jacobian(y, tau, f, l);
        let m = tau.len();
        let base = self.shoot(y, tau, f, l);
        let ei = self.k_bt.x;
        let len = self.length;
        let solve_at = |tk: &[f64], fk: &Vector3<f64>, lk: &Vector3<f64>| {
            let mut yk = *y;
            self.newton(&mut yk, tk, fk, lk, Some(&jac))
                .expect("perturbed reference solve")
        };
        let column = |plus: Tip, minus: Tip, h: f64| {
            let dp = (plus.p - minus.p) / (2.0 * h);
            let dr = (plus.r - minus.r) / (2.0 * h);
            let w = dr * base.r.transpose();
            let omega = Vector3::new(
                w[(2, 1)] - w[(1, 2)],
                w[(0, 2)] - w[(2, 0)],
                w[(1, 0)] - w[(0, 1)],
            ) * 0.5;
            let v = dp - omega.cross(&base.p);
            (
                SMatrix::<f64, 6, 1>::new(v.x, v.y, v.z, omega.x, omega.y, omega.z),
                dp,
            )
        };
        let mut j_s = nalgebra::DMatrix::zeros(6, m);
        let mut dp_dtau = nalgebra::DMatrix::zeros(3, m);
        for i in 0..m {
            let h = 1e-4 * ei / (len * 0.01);
            let mut tp = tau.to_vec();
            let mut tm = tau.to_vec();
            tp[i] += h;
            tm[i] -= h;
            let (c, dp) = column(solve_at(&tp, f, l), solve_at(&tm, f, l), h);
            j_s.set_column(i, &c);
            dp_dtau.set_column(i, &dp);
        }
        let mut c_s = Matrix6::zeros();
        for k in 0..6 {
            let h = if k < 3 {
                1e-4 * ei / (len * len)
            } else {
                1e-4 * ei / len
            };
            let mut e = Vector3::zeros();
            e[k % 3] = h;
            let (plus, minus) = if k < 3 {
                (solve_at(tau, &(f + e), l), solve_at(tau, &(f - e), l))
            } else {
                (solve_at(tau, f, &(l + e)), solve_at(tau, f, &(l - e)))
            };
            let (c, _) = column(plus, minus, h);
            c_s.set_column(k, &c);
        }
        (j_s, c_s, dp_dtau)
    }
}
