//! The concentric-tube robot's stability verdict against the potential energy, independently of
//! the conjugate-point machinery (the CTR counterpart of `stability_energy.rs`).
//!
//! # Discretisation (written here, nothing from the library but the tubes and its equilibrium)
//! `[0, ℓ]`, `ℓ = β₁ + L₁`, is split at the model's breakpoints (every tube end `β_i + L_i` and
//! every straight → curved transition `β_i + Ls_i > 0`), each interval into equal elements of
//! length `h_k ≤ ELEMENT`, so that on every element the set of tubes present and their
//! precurvatures are constant. The variables, all curvatures (1/m):
//!
//! * per element k: tube 1's curvature `u_k` (constant on the element, in tube 1's frame, the
//!   backbone frame; `u_kz` is tube 1's torsion);
//! * per element k and tube i ≥ 2 present on it: tube i's torsion `τ_ik` (so that the relative
//!   angle `θ_i = ψ_i − ψ₁` is piecewise linear: `θ_i′ = τ_ik − u_kz`);
//! * per tube with `β_i < 0`: the constant torsion `b_i` of its transmission (the part behind
//!   s = 0, length `−β_i`), so `ψ_i(0) = α_i − β_i b_i`; where `β_i = 0`, `ψ_i(0) = α_i` is fixed.
//!
//! Then `θ_i(0) = ψ_i(0) − ψ₁(0)`, the base frame is `R_z(ψ₁(0))`, each element's frame and
//! position follow in closed form (Rodrigues), and
//!
//! ```text
//! E = Σ_i ½ G_iJ_i (−β_i) b_i²
//!   + Σ_k h_k Σ_{i present} [ ½ E_iI_i |R_z(θ̄_ik)ᵀ u_k,xy − κ_ik e₁|² + ½ G_iJ_i τ_ik² ]
//!   − F · p(ℓ)
//! ```
//!
//! with `τ_1k = u_kz`, `θ₁ ≡ 0`, `θ̄_ik` the element's midpoint angle and `κ_ik` tube i's
//! precurvature on element k (0 on its straight part). The gradient is analytic (the load term's
//! element derivatives by complex steps of the element's closed form), the Hessian central
//! differences of it. The discrete equilibrium is found by Newton (backtracking on the gradient
//! norm, so it also converges to a saddle) from the library's solution sampled at the element
//! midpoints; the Hessian's smallest eigenvalue is taken after the congruence
//! `D^{-1/2} H D^{-1/2}`, `D` the elastic diagonal (element length × the stiffness that variable
//! acts on), so that it is dimensionless, 1 for the unloaded straight robot and independent of N
//! in the limit. The library's `stable` must equal (smallest eigenvalue > 0).
//!
//! # Measured (release, ELEMENT = 2.5 mm: 52–201 elements, 208–834 variables)
//! Every discrete equilibrium: `‖D⁻¹∇E‖∞ ≤ 6e-12` 1/m after ≤ 2 Newton steps, tip within
//! 1.3e-5 m of the library's (about 4 × closer at ELEMENT / 2: O(h²)); the smallest eigenvalue
//! moves by ≤ 1.1e-4 of itself when N doubles (2.8e-3 for the two-tube cases; the ignored
//! convergence test). Smallest scaled eigenvalues: unloaded A–D +0.082, +0.060, +0.039, +0.105;
//! two tubes at 0.98 and 1.02 × the threshold +0.0125 and −0.0122, and under a small tip force
//! (20 mN lateral, 10 mN axial) +0.0094 and −0.0150; loaded 1–8 +0.0139, +0.0228, +0.0628,
//! +0.1066, +0.0805, +0.0146, +0.0171, +0.0323. Loaded 1 and 2 are equilibria on which the
//! stability test's former cut robot (the robot truncated at s, its tubes torsion-free there;
//! commit 97cdb6f) counted two interior conjugate points (margins −736 and −452) though the
//! Hessian is positive definite: this test fails there; on loaded 7 and 8 the cold path failed
//! after 8 snap-throughs on such false verdicts. On loaded 6 that cold path returned a
//! saddle instead (one conjugate point, `det B_u(ℓ) < 0`, λ_min −0.117: that verdict agreed); the
//! cut robot that keeps its distal part rigid lets it reach a stable equilibrium (λ_min +0.0146).

use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSample, CtrSolver, Tube};
use nalgebra::{Complex, ComplexField, DMatrix, DVector, Matrix3, Rotation3, Vector3};
use std::f64::consts::PI;

/// The longest element (m).
const ELEMENT: f64 = 2.5e-3;

/// Breakpoints closer than this are one (m).
const MERGE: f64 = 1e-9;

/// The complex step of the element derivatives.
const COMPLEX_STEP: f64 = 1e-30;

/// The step of the Hessian's central differences (1/m; every variable is a curvature).
const HESSIAN_STEP: f64 = 1e-5;

fn hat<T: ComplexField<RealField = f64> + Copy>(a: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -a.z, a.y, a.z, z, -a.x, -a.y, a.x, z)
}

/// `exp(h û)` and `∫₀ʰ exp(σ û) e₃ dσ` (Rodrigues, Taylor series near u = 0), analytic in u
/// (through `w² = uᵀu`, no conjugate), so that complex steps differentiate it.
fn element<T: ComplexField<RealField = f64> + Copy>(
    u: &Vector3<T>,
    h: f64,
) -> (Matrix3<T>, Vector3<T>) {
    let w2 = u.dot(u);
    let x2 = w2 * T::from_real(h * h);
    let one = T::one();
    let (a, b, c) = if x2.modulus() < 1e-4 {
        let x4 = x2 * x2;
        (
            (one - x2 / T::from_real(6.0) + x4 / T::from_real(120.0)) * T::from_real(h),
            (T::from_real(0.5) - x2 / T::from_real(24.0) + x4 / T::from_real(720.0))
                * T::from_real(h * h),
            (T::from_real(1.0 / 6.0) - x2 / T::from_real(120.0) + x4 / T::from_real(5040.0))
                * T::from_real(h * h * h),
        )
    } else {
        let w = w2.sqrt();
        let wh = w * T::from_real(h);
        let (s, co) = (wh.sin(), wh.cos());
        (s / w, (one - co) / w2, (wh - s) / (w2 * w))
    };
    let k = hat(u);
    let k2 = k * k;
    let rotation = Matrix3::identity() + k * a + k2 * b;
    let integral = (Matrix3::identity() * T::from_real(h) + k * b + k2 * c) * Vector3::z();
    (rotation, integral)
}

/// `(∂ exp(hû)/∂u_a, ∂/∂u_a ∫₀ʰ exp(σû) e₃ dσ)` for a = x, y, z, by complex steps.
type ElementDerivative = [(Matrix3<f64>, Vector3<f64>); 3];

fn element_derivative(u: &Vector3<f64>, h: f64) -> ElementDerivative {
    let u = u.map(Complex::from);
    std::array::from_fn(|a| {
        let mut v = u;
        v[a] += Complex::new(0.0, COMPLEX_STEP);
        let (rot, t) = element(&v, h);
        (
            rot.map(|z| z.im / COMPLEX_STEP),
            t.map(|z| z.im / COMPLEX_STEP),
        )
    })
}

/// One tube as the discrete energy sees it.
struct TubeData {
    ei: f64,
    gj: f64,
    kappa: f64,
    alpha: f64,
    beta: f64,
}

/// One element: its length and, per tube, whether present and its precurvature there.
struct Element {
    start: f64,
    h: f64,
    /// Per tube: `κ_i` on its curved part, 0 on its straight part or where absent.
    kappa: Vec<f64>,
    /// `Σ E_iI_i` of the tubes present.
    kb: f64,
}

struct Discrete {
    tubes: Vec<TubeData>,
    elements: Vec<Element>,
    force: Vector3<f64>,
    /// `[tube][element]`: the index of `τ_ik` (tubes ≥ 2 where present; tube 1 uses `u_kz`).
    tau: Vec<Vec<Option<usize>>>,
    /// `[tube]`: the index of the transmission torsion `b_i` (where `β_i < 0`).
    base: Vec<Option<usize>>,
    /// The elastic diagonal `D` (variable count).
    weights: DVector<f64>,
}

/// Energy, gradient and tip position at one point.
struct Evaluation {
    energy: f64,
    gradient: DVector<f64>,
    tip: Vector3<f64>,
}

impl Discrete {
    fn new(robot: &CtrRobot, q: &[f64], force: Vector3<f64>, longest: f64) -> Self {
        let n = robot.tube_count();
        let tubes: Vec<TubeData> = robot
            .tubes()
            .iter()
            .enumerate()
            .map(|(i, t)| TubeData {
                ei: t.bending_stiffness(),
                gj: t.torsional_stiffness(),
                kappa: t.curvature,
                alpha: q[i],
                beta: q[n + i],
            })
            .collect();
        let ends: Vec<f64> = robot
            .tubes()
            .iter()
            .zip(&tubes)
            .map(|(t, d)| d.beta + t.length())
            .collect();
        let curved: Vec<f64> = robot
            .tubes()
            .iter()
            .zip(&tubes)
            .map(|(t, d)| d.beta + t.straight_length)
            .collect();
        let ell = ends[0];
        let mut cuts: Vec<f64> = vec![0.0, ell];
        cuts.extend(ends.iter().chain(&curved).filter(|&&s| s > 0.0 && s < ell));
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|a, b| (*a - *b).abs() < MERGE);
        let mut elements = Vec::new();
        for w in cuts.windows(2) {
            let len = w[1] - w[0];
            let m = (len / longest).ceil().max(1.0) as usize;
            let h = len / m as f64;
            for j in 0..m {
                let start = w[0] + j as f64 * h;
                let end = start + h;
                let present: Vec<bool> = ends.iter().map(|&e| end <= e + MERGE).collect();
                let kappa = (0..n)
                    .map(|i| {
                        if present[i] && start >= curved[i] - MERGE {
                            tubes[i].kappa
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let kb = (0..n).filter(|&i| present[i]).map(|i| tubes[i].ei).sum();
                elements.push(Element {
                    start,
                    h,
                    kappa,
                    kb,
                });
            }
        }
        let ne = elements.len();
        let mut weights = Vec::new();
        for e in &elements {
            weights.extend([e.h * e.kb, e.h * e.kb, e.h * tubes[0].gj]);
        }
        let mut tau = vec![vec![None; ne]; n];
        for i in 1..n {
            for (k, e) in elements.iter().enumerate() {
                if e.start + e.h <= ends[i] + MERGE {
                    tau[i][k] = Some(weights.len());
                    weights.push(e.h * tubes[i].gj);
                }
            }
        }
        let mut base = vec![None; n];
        for (i, t) in tubes.iter().enumerate() {
            if t.beta < 0.0 {
                base[i] = Some(weights.len());
                weights.push(-t.beta * t.gj);
            }
        }
        Self {
            tubes,
            elements,
            force,
            tau,
            base,
            weights: DVector::from_vec(weights),
        }
    }

    fn dim(&self) -> usize {
        self.weights.len()
    }

    fn curvature(x: &DVector<f64>, k: usize) -> Vector3<f64> {
        Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2])
    }

    /// The variables from the library's solution: curvature and torsions at the element
    /// midpoints (`samples`, in element order), transmission torsions from its unknowns.
    fn seed(&self, samples: &[CtrSample], unknowns: &[f64]) -> DVector<f64> {
        let mut x = DVector::zeros(self.dim());
        for (k, sample) in samples.iter().enumerate().take(self.elements.len()) {
            x.fixed_rows_mut::<3>(3 * k).copy_from(&sample.curvature);
            for i in 1..self.tubes.len() {
                if let Some(j) = self.tau[i][k] {
                    x[j] = sample.torsions[i];
                }
            }
        }
        for (i, b) in self.base.iter().enumerate() {
            if let Some(j) = b {
                // y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z …): tube i's torsion at s = 0 is entry 2 + i.
                x[*j] = unknowns[2 + i];
            }
        }
        x
    }

    /// Every element's [`ElementDerivative`] at `x`.
    fn derivatives(&self, x: &DVector<f64>) -> Vec<ElementDerivative> {
        self.elements
            .iter()
            .enumerate()
            .map(|(k, e)| element_derivative(&Self::curvature(x, k), e.h))
            .collect()
    }

    /// The energy, its gradient and the tip position.
    fn evaluate(&self, x: &DVector<f64>) -> Evaluation {
        self.evaluate_with(x, &self.derivatives(x))
    }

    /// [`Self::evaluate`] given the element derivatives at `x`.
    fn evaluate_with(&self, x: &DVector<f64>, derivatives: &[ElementDerivative]) -> Evaluation {
        let n = self.tubes.len();
        let ne = self.elements.len();
        let mut g = DVector::zeros(self.dim());
        let mut energy = 0.0;
        let b = |i: usize| self.base[i].map_or(0.0, |j| x[j]);
        let psi0: Vec<f64> = self
            .tubes
            .iter()
            .enumerate()
            .map(|(i, t)| t.alpha - t.beta * b(i))
            .collect();
        for (i, t) in self.tubes.iter().enumerate() {
            if let Some(j) = self.base[i] {
                let w = -t.beta * t.gj;
                energy += 0.5 * w * x[j] * x[j];
                g[j] += w * x[j];
            }
        }
        // Elastic energy; B_ik = ∂E/∂θ̄_ik.
        let mut theta: Vec<f64> = psi0.iter().map(|p| p - psi0[0]).collect();
        let mut dtheta = vec![vec![0.0; ne]; n];
        let t1 = &self.tubes[0];
        for (k, e) in self.elements.iter().enumerate() {
            let h = e.h;
            let u = Self::curvature(x, k);
            let k1 = e.kappa[0];
            energy +=
                h * (0.5 * t1.gj * u.z * u.z + 0.5 * t1.ei * ((u.x - k1).powi(2) + u.y * u.y));
            g[3 * k] += h * t1.ei * (u.x - k1);
            g[3 * k + 1] += h * t1.ei * u.y;
            g[3 * k + 2] += h * t1.gj * u.z;
            for i in 1..n {
                let Some(j) = self.tau[i][k] else { continue };
                let t = &self.tubes[i];
                let tau = x[j];
                let rate = tau - u.z;
                let mid = theta[i] + 0.5 * h * rate;
                theta[i] += h * rate;
                let (s, c) = mid.sin_cos();
                let ki = e.kappa[i];
                energy += h
                    * (0.5 * t.gj * tau * tau
                        + 0.5
                            * t.ei
                            * (u.x * u.x + u.y * u.y - 2.0 * ki * (c * u.x + s * u.y) + ki * ki));
                g[3 * k] += h * t.ei * (u.x - ki * c);
                g[3 * k + 1] += h * t.ei * (u.y - ki * s);
                g[j] += h * t.gj * tau;
                dtheta[i][k] = h * t.ei * ki * (s * u.x - c * u.y);
            }
        }
        // θ̄_ik = θ_i(0) + Σ_{m<k} h_m (τ_im − u_mz) + ½ h_k (τ_ik − u_kz).
        for i in 1..n {
            let mut after = 0.0;
            for k in (0..ne).rev() {
                let Some(j) = self.tau[i][k] else { continue };
                let d = self.elements[k].h * (after + 0.5 * dtheta[i][k]);
                g[j] += d;
                g[3 * k + 2] -= d;
                after += dtheta[i][k];
            }
            // θ_i(0) = ψ_i(0) − ψ₁(0), ψ_i(0) = α_i − β_i b_i.
            if let Some(j) = self.base[i] {
                g[j] -= self.tubes[i].beta * after;
            }
            if let Some(j) = self.base[0] {
                g[j] += self.tubes[0].beta * after;
            }
        }
        // Frames and positions at the element starts, then the tip.
        let mut frames = Vec::with_capacity(ne + 1);
        let mut points = Vec::with_capacity(ne + 1);
        let mut r = *Rotation3::from_axis_angle(&Vector3::z_axis(), psi0[0]).matrix();
        let mut p = Vector3::zeros();
        for (k, e) in self.elements.iter().enumerate() {
            frames.push(r);
            points.push(p);
            let (rot, t) = element(&Self::curvature(x, k), e.h);
            p += r * t;
            r *= rot;
        }
        frames.push(r);
        points.push(p);
        let tip = p;
        energy -= self.force.dot(&tip);
        let f = &self.force;
        for (k, derivative) in derivatives.iter().enumerate() {
            let rest = frames[k + 1].transpose() * (tip - points[k + 1]);
            for (a, (rot, t)) in derivative.iter().enumerate() {
                g[3 * k + a] -= f.dot(&(frames[k] * (t + rot * rest)));
            }
        }
        // The base rotation ψ₁(0) = α₁ − β₁ b₁ turns the robot about the world z axis.
        if let Some(j) = self.base[0] {
            g[j] -= f.dot(&Vector3::z().cross(&tip)) * -self.tubes[0].beta;
        }
        Evaluation {
            energy,
            gradient: g,
            tip,
        }
    }

    /// The Hessian by central differences of the gradient, and its relative asymmetry before
    /// symmetrising.
    fn hessian(&self, x: &DVector<f64>) -> (DMatrix<f64>, f64) {
        let m = x.len();
        let ne = self.elements.len();
        let mut h = DMatrix::zeros(m, m);
        let mut derivatives = self.derivatives(x);
        for j in 0..m {
            // Only a curvature variable changes its own element's derivatives.
            let own = (j < 3 * ne).then_some(j / 3);
            let saved = own.map(|k| derivatives[k]);
            let mut gradient = |sign: f64| {
                let mut y = x.clone();
                y[j] += sign * HESSIAN_STEP;
                if let Some(k) = own {
                    derivatives[k] =
                        element_derivative(&Self::curvature(&y, k), self.elements[k].h);
                }
                self.evaluate_with(&y, &derivatives).gradient
            };
            let col = (gradient(1.0) - gradient(-1.0)) / (2.0 * HESSIAN_STEP);
            h.set_column(j, &col);
            if let (Some(k), Some(d)) = (own, saved) {
                derivatives[k] = d;
            }
        }
        let asymmetry = (&h - h.transpose()).norm() / h.norm();
        ((&h + h.transpose()) * 0.5, asymmetry)
    }

    /// `max_j |g_j| / D_j` (1/m): the largest curvature correction a Jacobi step would make.
    fn scaled_gradient(&self, g: &DVector<f64>) -> f64 {
        g.component_div(&self.weights).amax()
    }

    /// The largest relative error of the analytic gradient against central differences of the
    /// energy, over every `stride`-th variable, at `x` moved off the equilibrium (each variable
    /// by up to 0.5 1/m) so that the gradient is not small.
    fn gradient_check(&self, x: &DVector<f64>, stride: usize) -> f64 {
        let x = &DVector::from_fn(x.len(), |j, _| x[j] + 0.5 * (j as f64).sin());
        let g = self.evaluate(x).gradient;
        let mut worst = 0.0f64;
        for j in (0..x.len()).step_by(stride) {
            let d = 1e-4;
            let mut xp = x.clone();
            xp[j] += d;
            let mut xm = x.clone();
            xm[j] -= d;
            let fd = (self.evaluate(&xp).energy - self.evaluate(&xm).energy) / (2.0 * d);
            worst = worst.max((fd - g[j]).abs() / (g[j].abs() + 1e-2 * self.weights[j]));
        }
        worst
    }
}

/// Which robot a case uses.
#[derive(Clone, Copy, Debug)]
enum Robot {
    /// The Table I robot, cold solve.
    Table1,
    /// The two-tube snapping robot of `stability.rs` at `L √c = factor π/2`, solved from zero
    /// unknowns (the untwisted equilibrium).
    TwoTube { factor: f64 },
}

struct Case {
    label: &'static str,
    robot: Robot,
    q: &'static [f64],
    force: [f64; 3],
}

/// One measured case.
struct Row {
    stable: bool,
    margin: f64,
    conjugate_points: usize,
    distal_ratio: f64,
    lowest: f64,
    gradient: f64,
    tip_distance: f64,
    seed_distance: f64,
    asymmetry: f64,
    gradient_error: f64,
    elements: usize,
    variables: usize,
    iterations: usize,
}

fn two_tube_robot(factor: f64) -> Result<CtrRobot, String> {
    let e = 60e9;
    let tube = |length: f64, od: f64, id: f64, curvature: f64| Tube {
        inner_diameter: id,
        outer_diameter: od,
        straight_length: 0.0,
        curved_length: length,
        curvature,
        youngs_modulus: e,
        shear_modulus: e / (2.0 * 1.33),
    };
    let (od1, id1, od2, id2) = (1.0e-3, 0.8e-3, 1.4e-3, 1.2e-3);
    let (k1, k2) = (12.0, 9.0);
    let probe = [tube(1.0, od1, id1, k1), tube(1.0, od2, id2, k2)];
    let (ei1, ei2) = (probe[0].bending_stiffness(), probe[1].bending_stiffness());
    let (j1, j2) = (
        probe[0].torsional_stiffness(),
        probe[1].torsional_stiffness(),
    );
    let c = k1 * k2 * (ei1 * ei2 / (ei1 + ei2)) * (1.0 / j1 + 1.0 / j2);
    let length = factor * 0.5 * PI / c.sqrt();
    CtrRobot::new(vec![tube(length, od1, id1, k1), tube(length, od2, id2, k2)])
        .map_err(|e| e.to_string())
}

fn measure(case: &Case, longest: f64) -> Result<Row, String> {
    let err = |e: cosserat::ctr::CtrError| e.to_string();
    let robot = match case.robot {
        Robot::Table1 => CtrRobot::table1(),
        Robot::TwoTube { factor } => two_tube_robot(factor)?,
    };
    robot.validate_configuration(case.q).map_err(err)?;
    let n = robot.tube_count();
    let model = CtrModel::new(robot.clone());
    let mut solver = CtrSolver::new(&model, CtrOptions::default()).map_err(err)?;
    let force = Vector3::from(case.force);
    let w = Wrench::new(force, Vector3::zeros());
    if let Robot::TwoTube { .. } = case.robot {
        solver.set_unknowns(&vec![0.0; n + 2]).map_err(err)?;
    }
    let solution = solver.solve(case.q, &w).map_err(err)?;
    let verdict = solution.stability.ok_or("no stability verdict")?;
    let d = Discrete::new(&robot, case.q, force, longest);
    let midpoints: Vec<f64> = d.elements.iter().map(|e| e.start + 0.5 * e.h).collect();
    let samples = solver.shape(case.q, &w, &midpoints).map_err(err)?;
    let mut x = d.seed(&samples, &solution.unknowns);
    let library_tip = solution.world_from_tip.translation.vector;
    let seed_distance = (d.evaluate(&x).tip - library_tip).norm();
    let gradient_error = d.gradient_check(&x, 17);
    let merit = |g: &DVector<f64>| g.component_div(&d.weights.map(f64::sqrt)).norm();
    let mut iterations = 0;
    let mut current = d.evaluate(&x);
    while iterations < 20 && d.scaled_gradient(&current.gradient) > 1e-11 {
        iterations += 1;
        let (h, _) = d.hessian(&x);
        let step = h
            .lu()
            .solve(&current.gradient)
            .ok_or("singular Hessian in Newton")?;
        let base = merit(&current.gradient);
        let mut t = 1.0;
        loop {
            let trial = &x - &step * t;
            let e = d.evaluate(&trial);
            if merit(&e.gradient) < (1.0 - 1e-4 * t) * base || t < 1e-3 {
                x = trial;
                current = e;
                break;
            }
            t *= 0.5;
        }
    }
    let (h, asymmetry) = d.hessian(&x);
    let s = d.weights.map(|v| 1.0 / v.sqrt());
    let scaled = DMatrix::from_fn(h.nrows(), h.ncols(), |i, j| s[i] * h[(i, j)] * s[j]);
    let lowest = scaled.symmetric_eigenvalues().min();
    Ok(Row {
        stable: verdict.stable,
        margin: verdict.margin,
        conjugate_points: verdict.conjugate_points,
        distal_ratio: verdict.distal_ratio,
        lowest,
        gradient: d.scaled_gradient(&current.gradient),
        tip_distance: (current.tip - library_tip).norm(),
        seed_distance,
        asymmetry,
        gradient_error,
        elements: d.elements.len(),
        variables: d.dim(),
        iterations,
    })
}

/// The cases: extend the table freely (q valid for the robot, force in N).
fn cases() -> Vec<Case> {
    let t1 = Robot::Table1;
    vec![
        // 1. Unloaded Table I configurations.
        Case {
            label: "unloaded A",
            robot: t1,
            q: &[0.3, 2.0, -1.0, -0.25, -0.15, -0.05],
            force: [0.0; 3],
        },
        Case {
            label: "unloaded B",
            robot: t1,
            q: &[-1.2, 0.7, 2.5, -0.30, -0.20, -0.08],
            force: [0.0; 3],
        },
        Case {
            label: "unloaded C",
            robot: t1,
            q: &[2.8, -2.9, 0.4, -0.12, -0.05, -0.01],
            force: [0.0; 3],
        },
        Case {
            label: "unloaded D",
            robot: t1,
            q: &[0.0, 3.0, -3.0, -0.40, -0.22, -0.09],
            force: [0.0; 3],
        },
        // 2. The two-tube snapping threshold, ±2 %.
        Case {
            label: "two tubes 0.98",
            robot: Robot::TwoTube { factor: 0.98 },
            q: &[0.0, PI, 0.0, 0.0],
            force: [0.0; 3],
        },
        Case {
            label: "two tubes 1.02",
            robot: Robot::TwoTube { factor: 1.02 },
            q: &[0.0, PI, 0.0, 0.0],
            force: [0.0; 3],
        },
        // Either side of the threshold under a small tip force, lateral and axial: the untwisted
        // equilibria move a little, and the force's lever arm enters the cut robot.
        Case {
            label: "two tubes 0.98 + F",
            robot: Robot::TwoTube { factor: 0.98 },
            q: &[0.0, PI, 0.0, 0.0],
            force: [0.0, 0.02, -0.01],
        },
        Case {
            label: "two tubes 1.02 + F",
            robot: Robot::TwoTube { factor: 1.02 },
            q: &[0.0, PI, 0.0, 0.0],
            force: [0.0, 0.02, -0.01],
        },
        // 3. Loaded Table I configurations (0.2 N). The first two: the cold solve's verdict
        // was unstable with two interior conjugate points (the cut robot's bug).
        Case {
            label: "loaded 1",
            robot: t1,
            q: &[
                -2.614651077921059,
                1.5557691359934736,
                -1.3658747978232428,
                -0.1386113478120221,
                -0.07233024155210876,
                -0.010009945199023915,
            ],
            force: [
                0.060751850638891006,
                -0.07799150720092604,
                0.17385780813204157,
            ],
        },
        Case {
            label: "loaded 2",
            robot: t1,
            q: &[
                -2.4730095914443915,
                -0.53202434212941,
                -0.6799849112182175,
                -0.2625371615871874,
                -0.20193453321843174,
                -0.09771420622778954,
            ],
            force: [0.11312403736462154, 0.1190908015636376, 0.11410667444658094],
        },
        Case {
            label: "loaded 3",
            robot: t1,
            q: &[1.0, -0.5, 2.2, -0.20, -0.10, -0.04],
            force: [0.2, 0.0, 0.0],
        },
        Case {
            label: "loaded 4",
            robot: t1,
            q: &[-0.8, 2.6, -1.7, -0.35, -0.18, -0.06],
            force: [0.0, -0.2, 0.0],
        },
        Case {
            label: "loaded 5",
            robot: t1,
            q: &[0.3, 2.0, -1.0, -0.25, -0.15, -0.05],
            force: [0.0, 0.0, -0.2],
        },
        Case {
            label: "loaded 7",
            robot: t1,
            q: &[
                0.7222091152868662,
                -2.277904952472893,
                3.1399386416440582,
                -0.18264791071055583,
                -0.10092127154437254,
                -0.015584611897173278,
            ],
            force: [
                0.014104956121925258,
                0.008598349125234094,
                0.1993166290230676,
            ],
        },
        Case {
            label: "loaded 8",
            robot: t1,
            q: &[
                2.1398039621358267,
                -1.3200437908409848,
                -1.5212765918963607,
                -0.21191568443612332,
                -0.14351211949107195,
                -0.03144353413156448,
            ],
            force: [
                0.11669061318630801,
                -0.0997772642811115,
                0.12817097302736166,
            ],
        },
        Case {
            label: "loaded 6 (β₃ = 0)",
            robot: t1,
            q: &[2.0, 0.5, -2.5, -0.10, -0.03, 0.0],
            force: [
                -0.133_333_333_333_333_33,
                0.133_333_333_333_333_33,
                0.066_666_666_666_666_67,
            ],
        },
    ]
}

fn print(label: &str, row: &Row) {
    eprintln!(
        "{label:<18} library stable {:<5} margin {:+.3e} conjugate points {} distal {:+.3e} | \
         λ_min {:+.4e} | ‖D⁻¹∇E‖∞ {:.1e} 1/m after {} Newton steps | tip distance {:.2e} m \
         (seed {:.2e}) | N = {} elements, {} variables | asymmetry {:.1e}, gradient check {:.1e}",
        row.stable,
        row.margin,
        row.conjugate_points,
        row.distal_ratio,
        row.lowest,
        row.gradient,
        row.iterations,
        row.tip_distance,
        row.seed_distance,
        row.elements,
        row.variables,
        row.asymmetry,
        row.gradient_error,
    );
}

#[test]
fn ctr_verdicts_agree_with_the_energy_hessian() {
    let mut problems = Vec::new();
    let mut mismatches = Vec::new();
    for case in cases() {
        let row = match measure(&case, ELEMENT) {
            Ok(row) => row,
            Err(e) => {
                problems.push(format!("{}: {e}", case.label));
                continue;
            }
        };
        print(case.label, &row);
        if !(row.gradient < 1e-8
            && row.tip_distance < 1e-4
            && row.asymmetry < 1e-5
            && row.gradient_error < 1e-4)
        {
            problems.push(format!(
                "{}: discrete equilibrium not trustworthy (gradient {:e}, tip distance {:e}, \
                 asymmetry {:e}, gradient check {:e})",
                case.label, row.gradient, row.tip_distance, row.asymmetry, row.gradient_error
            ));
        }
        if row.stable != (row.lowest > 0.0) {
            mismatches.push(format!(
                "{}: library stable = {} (margin {:e}, {} conjugate points), Hessian λ_min = {:e}",
                case.label, row.stable, row.margin, row.conjugate_points, row.lowest
            ));
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
    assert!(
        mismatches.is_empty(),
        "the library's verdict disagrees with the energy Hessian: {mismatches:#?}"
    );
}

/// The discretisation's convergence: every case at ELEMENT and ELEMENT / 2 (about a minute in
/// release; run with `--ignored --nocapture`). The smallest eigenvalue must keep its sign and
/// change by less than 5 % of its size, and the tip distance to the library must shrink (unless
/// at round-off: the untwisted two-tube equilibrium is exact on any grid).
#[test]
#[ignore = "slow: the convergence study behind ELEMENT"]
fn discretisation_converges_when_n_doubles() {
    let mut problems = Vec::new();
    for case in cases() {
        let rows: Vec<Result<Row, String>> = [ELEMENT, 0.5 * ELEMENT]
            .iter()
            .map(|&h| measure(&case, h))
            .collect();
        match (&rows[0], &rows[1]) {
            (Ok(coarse), Ok(fine)) => {
                print(case.label, coarse);
                print(case.label, fine);
                let change = (fine.lowest - coarse.lowest).abs() / fine.lowest.abs();
                eprintln!(
                    "{:<18} λ_min change {change:.2e}, tip distance ratio {:.2}",
                    case.label,
                    coarse.tip_distance / fine.tip_distance
                );
                if change > 0.05 || fine.tip_distance > coarse.tip_distance.max(1e-10) {
                    problems.push(format!("{}: change {change:e}", case.label));
                }
            }
            (a, b) => problems.push(format!(
                "{}: {:?} {:?}",
                case.label,
                a.as_ref().err(),
                b.as_ref().err()
            )),
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}
