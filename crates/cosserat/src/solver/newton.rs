//! Newton's method with a backtracking line search and a Levenberg–Marquardt fallback, for the
//! small square systems of the rod solvers (3 to ~60 unknowns).
//!
//! Each iteration first tries the Newton step `J δ = −r` with step lengths 1, ½, ¼, … (at most
//! [`NewtonOptions::max_backtracks`] halvings) and accepts the first that satisfies the
//! sufficient-decrease test `‖r(x + αδ)‖ ≤ (1 − 10⁻⁴ α) ‖r(x)‖`. If none does, or `J` is singular,
//! it takes Levenberg–Marquardt steps `(JᵀJ + λ diag(JᵀJ)) δ = −Jᵀ r` with λ growing tenfold until
//! the residual decreases. The workspace is allocated once; [`solve`] allocates nothing.

use super::Termination;
use super::dense::{lu_factor, lu_solve};

/// A square nonlinear system `r(x) = 0` with its Jacobian.
pub trait NonlinearSystem {
    /// Number of unknowns (= number of residuals).
    fn dim(&self) -> usize;

    /// Writes `r(x)` into `residual` and, when `jacobian` is given, `∂r/∂x` into it row-major
    /// (`jacobian[i * n + j] = ∂r_i/∂x_j`).
    fn evaluate(&mut self, x: &[f64], residual: &mut [f64], jacobian: Option<&mut [f64]>);
}

/// Options of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Converged when the residual's 2-norm is at most this.
    pub residual_tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Step halvings of the line search before falling back to Levenberg–Marquardt.
    pub max_backtracks: usize,
    /// Levenberg–Marquardt damping increases tried per iteration.
    pub max_damping_steps: usize,
    /// Largest Newton step, in the ∞-norm of the unknowns (longer steps are shortened to it
    /// before the line search): a trust-region cap that keeps a cold start from jumping to a
    /// distant equilibrium branch. `f64::INFINITY` disables it.
    pub max_step: f64,
}

impl NewtonOptions {
    /// The default iteration limit per attempt.
    pub const DEFAULT_MAX_ITERATIONS: usize = 50;
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            residual_tolerance: 1e-10,
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            max_backtracks: 5,
            max_damping_steps: 12,
            max_step: f64::INFINITY,
        }
    }
}

/// What [`solve`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonReport {
    /// Why it stopped.
    pub termination: Termination,
    /// Iterations taken.
    pub iterations: usize,
    /// 2-norm of the residual at the returned iterate.
    pub residual_norm: f64,
    /// Residual evaluations (each trial point counts).
    pub residual_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
}

impl NewtonReport {
    /// The report of a solve that has not run (an empty solution's): not converged
    /// ([`Termination::MaxIterations`]), no iterations or evaluations, residual NaN.
    pub fn not_run() -> Self {
        Self {
            termination: Termination::MaxIterations,
            iterations: 0,
            residual_norm: f64::NAN,
            residual_evaluations: 0,
            jacobian_evaluations: 0,
        }
    }
}

/// Reusable buffers of [`solve`] for systems of one size.
#[derive(Clone, Debug)]
pub struct NewtonWorkspace {
    n: usize,
    r: Vec<f64>,
    jac: Vec<f64>,
    r_trial: Vec<f64>,
    jac_trial: Vec<f64>,
    x_trial: Vec<f64>,
    dx: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    jtr: Vec<f64>,
}

impl NewtonWorkspace {
    /// Buffers for systems of `n` unknowns.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            r: vec![0.0; n],
            jac: vec![0.0; n * n],
            r_trial: vec![0.0; n],
            jac_trial: vec![0.0; n * n],
            x_trial: vec![0.0; n],
            dx: vec![0.0; n],
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            jtr: vec![0.0; n],
        }
    }

    /// The system size these buffers serve.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The Jacobian at the last accepted iterate (row-major), e.g. for implicit differentiation.
    pub fn jacobian(&self) -> &[f64] {
        &self.jac
    }

    /// The residual at the last accepted iterate.
    pub fn residual(&self) -> &[f64] {
        &self.r
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `r(x) = 0` starting from `x`, leaving the last accepted iterate in `x`.
///
/// # Panics
/// If `x.len()` or the workspace size differs from `system.dim()` (a programming error inside
/// the crate, never a user input).
pub fn solve<S: NonlinearSystem + ?Sized>(
    system: &mut S,
    x: &mut [f64],
    options: &NewtonOptions,
    ws: &mut NewtonWorkspace,
) -> NewtonReport {
    let n = system.dim();
    assert!(x.len() == n && ws.n == n, "Newton workspace size mismatch");
    system.evaluate(x, &mut ws.r, Some(&mut ws.jac));
    let mut report = NewtonReport {
        termination: Termination::MaxIterations,
        iterations: 0,
        residual_norm: norm(&ws.r),
        residual_evaluations: 1,
        jacobian_evaluations: 1,
    };
    loop {
        let f = report.residual_norm;
        if !f.is_finite() {
            report.termination = Termination::NonFinite;
            return report;
        }
        if f <= options.residual_tolerance {
            report.termination = Termination::ResidualTolerance;
            return report;
        }
        if report.iterations >= options.max_iterations {
            report.termination = Termination::MaxIterations;
            return report;
        }
        report.iterations += 1;
        if !newton_step(system, x, f, options, ws, &mut report)
            && !levenberg_marquardt_step(system, x, f, options, ws, &mut report)
        {
            report.termination = Termination::Stalled;
            return report;
        }
    }
}

/// Evaluates the trial point `x + α dx`, accepting it into `x` and the workspace if `accept`
/// holds for its residual norm.
fn try_point<S: NonlinearSystem + ?Sized>(
    system: &mut S,
    x: &mut [f64],
    alpha: f64,
    ws: &mut NewtonWorkspace,
    report: &mut NewtonReport,
    accept: impl Fn(f64) -> bool,
) -> bool {
    for i in 0..ws.n {
        ws.x_trial[i] = x[i] + alpha * ws.dx[i];
    }
    system.evaluate(&ws.x_trial, &mut ws.r_trial, Some(&mut ws.jac_trial));
    report.residual_evaluations += 1;
    report.jacobian_evaluations += 1;
    let f_trial = norm(&ws.r_trial);
    if f_trial.is_finite() && accept(f_trial) {
        x.copy_from_slice(&ws.x_trial);
        std::mem::swap(&mut ws.r, &mut ws.r_trial);
        std::mem::swap(&mut ws.jac, &mut ws.jac_trial);
        report.residual_norm = f_trial;
        true
    } else {
        false
    }
}

fn newton_step<S: NonlinearSystem + ?Sized>(
    system: &mut S,
    x: &mut [f64],
    f: f64,
    options: &NewtonOptions,
    ws: &mut NewtonWorkspace,
    report: &mut NewtonReport,
) -> bool {
    let n = ws.n;
    ws.lu.copy_from_slice(&ws.jac);
    if lu_factor(&mut ws.lu, &mut ws.piv, n).is_err() {
        return false;
    }
    for i in 0..n {
        ws.dx[i] = -ws.r[i];
    }
    lu_solve(&ws.lu, &ws.piv, n, &mut ws.dx);
    let longest = ws.dx.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let mut alpha = if longest > options.max_step {
        options.max_step / longest
    } else {
        1.0
    };
    for _ in 0..=options.max_backtracks {
        if try_point(system, x, alpha, ws, report, |ft| {
            ft <= (1.0 - 1e-4 * alpha) * f
        }) {
            return true;
        }
        alpha *= 0.5;
    }
    false
}

fn levenberg_marquardt_step<S: NonlinearSystem + ?Sized>(
    system: &mut S,
    x: &mut [f64],
    f: f64,
    options: &NewtonOptions,
    ws: &mut NewtonWorkspace,
    report: &mut NewtonReport,
) -> bool {
    let n = ws.n;
    // Jᵀr and the diagonal scale of JᵀJ.
    let mut max_diag = 0.0f64;
    for j in 0..n {
        let mut s = 0.0;
        let mut d = 0.0;
        for i in 0..n {
            let jij = ws.jac[i * n + j];
            s += jij * ws.r[i];
            d += jij * jij;
        }
        ws.jtr[j] = s;
        max_diag = max_diag.max(d);
    }
    if !(max_diag.is_finite() && max_diag > 0.0) {
        return false;
    }
    let mut lambda = 1e-3;
    for _ in 0..options.max_damping_steps {
        // lu = JᵀJ + λ (diag(JᵀJ) + ε max diag)
        for a in 0..n {
            for b in 0..n {
                let mut s = 0.0;
                for i in 0..n {
                    s += ws.jac[i * n + a] * ws.jac[i * n + b];
                }
                ws.lu[a * n + b] = s;
            }
            let d = ws.lu[a * n + a];
            ws.lu[a * n + a] = d + lambda * (d + 1e-12 * max_diag);
        }
        if lu_factor(&mut ws.lu, &mut ws.piv, n).is_ok() {
            for i in 0..n {
                ws.dx[i] = -ws.jtr[i];
            }
            lu_solve(&ws.lu, &ws.piv, n, &mut ws.dx);
            if try_point(system, x, 1.0, ws, report, |ft| ft < f) {
                return true;
            }
        }
        lambda *= 10.0;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's function as a square system: r = (10 (x₂ − x₁²), 1 − x₁), root (1, 1).
    struct Rosenbrock;
    impl NonlinearSystem for Rosenbrock {
        fn dim(&self) -> usize {
            2
        }
        fn evaluate(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            if let Some(j) = jac {
                j.copy_from_slice(&[-20.0 * x[0], 10.0, -1.0, 0.0]);
            }
        }
    }

    /// A system with no real root: r = (x² + 1).
    struct NoRoot;
    impl NonlinearSystem for NoRoot {
        fn dim(&self) -> usize {
            1
        }
        fn evaluate(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
            r[0] = x[0] * x[0] + 1.0;
            if let Some(j) = jac {
                j[0] = 2.0 * x[0];
            }
        }
    }

    #[test]
    fn converges_on_rosenbrock() {
        let mut x = [-1.2, 1.0];
        let mut ws = NewtonWorkspace::new(2);
        let rep = solve(&mut Rosenbrock, &mut x, &NewtonOptions::default(), &mut ws);
        assert_eq!(rep.termination, Termination::ResidualTolerance);
        assert!(
            (x[0] - 1.0).abs() < 1e-10 && (x[1] - 1.0).abs() < 1e-10,
            "{x:?}"
        );
        assert!(rep.residual_norm <= 1e-10);
    }

    #[test]
    fn reports_failure_without_a_root() {
        let mut x = [0.3];
        let mut ws = NewtonWorkspace::new(1);
        let rep = solve(&mut NoRoot, &mut x, &NewtonOptions::default(), &mut ws);
        assert!(!rep.termination.converged(), "{rep:?}");
        assert!(rep.residual_norm >= 1.0 - 1e-12);
    }
}
