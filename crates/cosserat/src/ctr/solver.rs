//! The CTR solver: warm-started shooting solves, shapes along s, Jacobians and compliance by
//! any of the three methods, and the stability test.

use super::{CtrError, CtrModel};
use crate::jacobian::integrate::{IntegratorWorkspace, LieSystem};
use crate::jacobian::{
    FiniteDifference, Integrator, JacobianMethod, JacobianOptions, JacobianResult, JacobianSolver,
    Point, PointSensitivity, RobotModel, ShootingJacobian,
};
use crate::solver::NewtonOptions;
use crate::solver::newton::NewtonReport;
use crate::{ModelError, SolveError, Wrench};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// Options of [`CtrSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct CtrOptions {
    /// The integrator (default: Dormand–Prince 5 at a fixed 1 mm step).
    pub integrator: Integrator,
    /// Newton options of the shooting solve (default: residual tolerance 1e-12 in 1/m).
    pub newton: NewtonOptions,
    /// Source of `B_u` in the Newton step (default: derivative propagation).
    pub shooting_jacobian: ShootingJacobian,
    /// Finite-difference settings of the IVP/BVP finite-difference methods (default central).
    pub finite_difference: FiniteDifference,
    /// Arc lengths (besides the tip) at which [`CtrSolver::compute`] also returns `J^s`, `C^s`
    /// and `∂p/∂q`; they must lie in `[0, β₁ + L₁]` for every configuration solved.
    pub arc_lengths: Vec<f64>,
    /// Whether [`CtrSolver::solve`] also runs the stability test (one extra derivative-
    /// propagation pass for the compliance; default true).
    pub stability_check: bool,
}

impl Default for CtrOptions {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk45 { step: 1e-3 },
            newton: NewtonOptions {
                residual_tolerance: 1e-12,
                ..NewtonOptions::default()
            },
            shooting_jacobian: ShootingJacobian::Propagation,
            finite_difference: FiniteDifference::central(),
            arc_lengths: Vec::new(),
            stability_check: true,
        }
    }
}

impl CtrOptions {
    /// The paper's setting (Table II): a fixed 0.01 m step of `integrator`'s kind.
    pub fn paper(integrator: Integrator) -> Self {
        Self {
            integrator,
            ..Self::default()
        }
    }

    /// The accurate reference: adaptive Dormand–Prince 5(4), tolerances 1e-12, at most 5,000
    /// steps per interval (a wild Newton trial fails fast instead of crawling), Newton
    /// tolerance 1e-11.
    pub fn reference() -> Self {
        Self {
            integrator: Integrator::AdaptiveDormandPrince {
                relative_tolerance: 1e-12,
                absolute_tolerance: 1e-12,
                max_steps: 5_000,
            },
            newton: NewtonOptions {
                residual_tolerance: 1e-11,
                ..NewtonOptions::default()
            },
            ..Self::default()
        }
    }

    fn jacobian_options(&self) -> JacobianOptions {
        JacobianOptions {
            integrator: self.integrator,
            newton: self.newton,
            shooting_jacobian: self.shooting_jacobian,
            finite_difference: self.finite_difference,
            arc_lengths: self.arc_lengths.clone(),
        }
    }
}

/// A solved configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrSolution {
    /// The solved unknowns `y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0)`.
    pub unknowns: Vec<f64>,
    /// Tube 1's tip arc length `ℓ = β₁ + L₁`.
    pub tip_arc_length: f64,
    /// The tip frame `g(ℓ)`, world frame.
    pub world_from_tip: IsometryMatrix3<f64>,
    /// How the Newton solve ended and what it cost.
    pub report: NewtonReport,
    /// The stability test (see [`stability`]): `Some(false)` proves the equilibrium unstable;
    /// `None` where it does not apply (a tip moment) or was not run.
    pub stable: Option<bool>,
}

/// A solved configuration with its Jacobians and compliance.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrJacobians {
    /// The solution (its `stable` is always evaluated where the test applies).
    pub solution: CtrSolution,
    /// `J^s` (6 × 2n, columns α₁…α_n then β₁…β_n), `C^s` (6 × 6), `∂p/∂q`, `∂p/∂w` at the tip
    /// and at [`CtrOptions::arc_lengths`], with the cost.
    pub sensitivities: JacobianResult,
}

/// The robot at one arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct CtrSample {
    /// Arc length s (m).
    pub s: f64,
    /// Backbone frame `g(s)` (tube 1's material frame), world frame.
    pub world_from_body: IsometryMatrix3<f64>,
    /// Backbone curvature `u₁(s)` in the body frame (1/m).
    pub curvature: Vector3<f64>,
    /// Each tube's angle `ψ_i(s) = ψ₁(s) + θ_i(s)` (rad), `ψ₁(s) = ψ₁(0) + ∫₀ˢ u₁z`; frozen
    /// beyond a tube's tip.
    pub angles: Vec<f64>,
    /// Each tube's torsion `u_iz(s)` (1/m); frozen beyond a tube's tip (where it is 0).
    pub torsions: Vec<f64>,
    /// Whether tube i is present at s.
    pub present: Vec<bool>,
}

/// The stability test under a pure tip force: `A = ∂p/∂f` (the translational block of `C^s` at
/// the tip, `position_compliance` columns `f_x, f_y, f_z`) is symmetric at an equilibrium of a
/// conservative load (it is the inverse of a reduced Hessian of the potential energy); a negative
/// eigenvalue of its symmetric part proves the equilibrium unstable. Returns `None` when the tip
/// moment is not zero (the test does not apply), `Some(false)` when the smallest eigenvalue is
/// below `−1e-9 × ‖A‖`, else `Some(true)` (no instability detected).
pub fn stability(tip: &PointSensitivity, wrench: &Wrench) -> Option<bool> {
    if wrench.moment != Vector3::zeros() {
        return None;
    }
    let a: Matrix3<f64> = tip.position_compliance.fixed_columns::<3>(0).into_owned();
    let sym = (a + a.transpose()) * 0.5;
    let eig = sym.symmetric_eigenvalues();
    let scale = eig.amax();
    Some(eig.min() >= -1e-9 * scale)
}

/// Solves a [`CtrModel`] for configurations `q` and world-frame tip wrenches `w`, warm-started
/// from the last solution, with shapes along s and Jacobians by any of the three methods.
///
/// # Example
/// ```
/// use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver};
/// use cosserat::jacobian::JacobianMethod;
/// use cosserat::Wrench;
/// use nalgebra::Vector3;
///
/// let model = CtrModel::new(CtrRobot::table1());
/// let mut solver = CtrSolver::new(&model, CtrOptions::default())?;
/// let q = [0.0, 1.0, -0.5, -0.25, -0.15, -0.05];
/// let w = Wrench::new(Vector3::new(0.0, 0.0, -0.1), Vector3::zeros());
/// let r = solver.compute(JacobianMethod::DerivativePropagation, &q, &w)?;
/// assert_eq!(r.sensitivities.tip.jacobian.shape(), (6, 6));
/// assert_eq!(r.solution.stable, Some(true));
/// # Ok::<(), cosserat::ctr::CtrError>(())
/// ```
#[derive(Debug)]
pub struct CtrSolver<'m> {
    model: &'m CtrModel,
    options: CtrOptions,
    js: JacobianSolver<'m, CtrModel>,
    pass: ShapePass,
    scratch: Vec<CtrSample>,
}

impl<'m> CtrSolver<'m> {
    /// A solver for `model` with validated `options`, starting from the straight,
    /// torsion-free guess.
    pub fn new(model: &'m CtrModel, options: CtrOptions) -> Result<Self, CtrError> {
        let js = JacobianSolver::new(model, options.jacobian_options())?;
        Ok(Self {
            model,
            pass: ShapePass::new(model),
            options,
            js,
            scratch: Vec::new(),
        })
    }

    /// The model.
    pub fn model(&self) -> &'m CtrModel {
        self.model
    }

    /// The options.
    pub fn options(&self) -> &CtrOptions {
        &self.options
    }

    /// The current unknowns (the last solution, the next initial guess).
    pub fn unknowns(&self) -> &[f64] {
        self.js.unknowns()
    }

    /// Overwrites the current unknowns (a saved solution or a guess).
    pub fn set_unknowns(&mut self, unknowns: &[f64]) -> Result<(), CtrError> {
        Ok(self.js.set_unknowns(unknowns)?)
    }

    /// Resets the initial guess to the straight, torsion-free robot (`y_u = 0`).
    pub fn reset(&mut self) {
        let zeros = vec![0.0; self.model.unknown_dim()];
        // Length is right by construction.
        let _ = self.js.set_unknowns(&zeros);
    }

    /// Solves the BVP for `q` and `w` from the current unknowns (with wrench continuation on
    /// failure), leaving the solution as the next guess; runs the stability test when
    /// [`CtrOptions::stability_check`] is set.
    pub fn solve(&mut self, q: &[f64], w: &Wrench) -> Result<CtrSolution, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let report = self.js.solve(q, w)?;
        let stable = if self.options.stability_check && w.moment == Vector3::zeros() {
            let r = self
                .js
                .jacobian_at_solution(JacobianMethod::DerivativePropagation, q, w)?;
            stability(&r.tip, w)
        } else {
            None
        };
        let world_from_tip = self.tip_pose(q, w)?;
        Ok(CtrSolution {
            unknowns: self.js.unknowns().to_vec(),
            tip_arc_length: self.model.robot().tip_arc_length(q),
            world_from_tip,
            report,
            stable,
        })
    }

    /// A cold solve: from the straight, torsion-free guess; if Newton fails there, by
    /// continuation in the relative rotations and the wrench: `α_i(t) = α₁ + t (α_i − α₁)`,
    /// `w(t) = t w` for `t = k/16`, each step warm-started from the last solution (or last
    /// iterate, when a step fails: past a snapping point the branch may end), then the target.
    /// At `t = 0` all tubes are aligned and the solution is torsion-free.
    pub fn solve_from_straight(&mut self, q: &[f64], w: &Wrench) -> Result<CtrSolution, CtrError> {
        self.model.robot().validate_configuration(q)?;
        self.reset();
        if let Ok(s) = self.solve(q, w) {
            return Ok(s);
        }
        let n = self.model.tubes();
        let mut qt = q.to_vec();
        let steps = 16;
        self.reset();
        for k in 0..steps {
            let t = k as f64 / steps as f64;
            for i in 1..n {
                qt[i] = q[0] + t * (q[i] - q[0]);
            }
            // A failed step leaves its last iterate as the next guess.
            let _ = self.js.solve(&qt, &w.scaled(t));
        }
        self.solve(q, w)
    }

    /// Solves, then computes `J^s`, `C^s` and the point Jacobians by `method` at the tip and at
    /// [`CtrOptions::arc_lengths`], with the stability test.
    pub fn compute(
        &mut self,
        method: JacobianMethod,
        q: &[f64],
        w: &Wrench,
    ) -> Result<CtrJacobians, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let report = self.js.solve(q, w)?;
        let sensitivities = self.js.jacobian_at_solution(method, q, w)?;
        let stable = stability(&sensitivities.tip, w);
        Ok(CtrJacobians {
            solution: CtrSolution {
                unknowns: self.js.unknowns().to_vec(),
                tip_arc_length: self.model.robot().tip_arc_length(q),
                world_from_tip: sensitivities.tip.world_from_body,
                report,
                stable,
            },
            sensitivities,
        })
    }

    /// The tip pose for the current unknowns (one plain IVP pass).
    pub fn tip_pose(&mut self, q: &[f64], w: &Wrench) -> Result<IsometryMatrix3<f64>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = std::mem::take(&mut self.scratch);
        let u = self.js.unknowns().to_vec();
        let r = self.pass.run(
            self.model,
            &self.options.integrator,
            &u,
            q,
            w,
            &[],
            &mut out,
        );
        self.scratch = out;
        r
    }

    /// The robot at the arc lengths `arc_lengths` (each in `[0, β₁ + L₁]`, any order) for the
    /// current unknowns (call after [`Self::solve`]): frames, curvature, every tube's angle and
    /// torsion.
    pub fn shape(
        &mut self,
        q: &[f64],
        w: &Wrench,
        arc_lengths: &[f64],
    ) -> Result<Vec<CtrSample>, CtrError> {
        self.model.robot().validate_configuration(q)?;
        let mut out = Vec::with_capacity(arc_lengths.len());
        let u = self.js.unknowns().to_vec();
        self.pass.run(
            self.model,
            &self.options.integrator,
            &u,
            q,
            w,
            arc_lengths,
            &mut out,
        )?;
        Ok(out)
    }
}

/// The plain IVP pass of the shape output: `x = (p, y, ψ₁)`, `ψ₁′ = u₁z`.
#[derive(Clone, Debug)]
struct ShapePass {
    ws: IntegratorWorkspace,
    x: Vec<f64>,
    breaks: Vec<f64>,
    order: Vec<usize>,
    y_minus: Vec<f64>,
}

struct ShapeRhs<'a> {
    model: &'a CtrModel,
    segment: usize,
    q: &'a [f64],
    w: &'a Wrench,
    n: usize,
}

impl LieSystem for ShapeRhs<'_> {
    fn rhs(
        &mut self,
        s: f64,
        rotation: &Matrix3<f64>,
        x: &[f64],
        omega: &mut Vector3<f64>,
        dx: &mut [f64],
    ) {
        let n = self.n;
        let pose = pose_of(rotation, &x[..3]);
        let y = &x[3..3 + n];
        let b = self.model.bending_index();
        *omega = Vector3::new(y[b], y[b + 1], y[b + 2]);
        let dp = rotation.column(2);
        dx[..3].copy_from_slice(dp.as_slice());
        let at = Point {
            segment: self.segment,
            s,
            state: y,
            world_from_body: &pose,
            actuators: self.q,
            wrench: self.w,
        };
        self.model.derivative(&at, &mut dx[3..3 + n]);
        dx[3 + n] = y[b + 2];
    }
}

fn pose_of(r: &Matrix3<f64>, p: &[f64]) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        Rotation3::from_matrix_unchecked(*r),
    )
}

impl ShapePass {
    fn new(model: &CtrModel) -> Self {
        let n = model.state_dim();
        Self {
            ws: IntegratorWorkspace::new(4 + n),
            x: vec![0.0; 4 + n],
            breaks: Vec::new(),
            order: Vec::new(),
            y_minus: vec![0.0; n],
        }
    }

    fn sample(
        &self,
        model: &CtrModel,
        s: f64,
        r: &Matrix3<f64>,
        q: &[f64],
        seg: usize,
    ) -> CtrSample {
        let t = model.tubes();
        let n = model.state_dim();
        let y = &self.x[3..3 + n];
        let b = model.bending_index();
        let psi1 = self.x[3 + n];
        let robot = model.robot();
        CtrSample {
            s,
            world_from_body: pose_of(r, &self.x[..3]),
            curvature: Vector3::new(y[b], y[b + 1], y[b + 2]),
            angles: (0..t)
                .map(|j| if j == 0 { psi1 } else { psi1 + y[j - 1] })
                .collect(),
            torsions: (0..t).map(|j| y[model.torsion_index(j)]).collect(),
            present: (0..t)
                .map(|j| {
                    let end = q[t + j] + robot.tubes()[j].length();
                    end > self.breaks[seg] + 1e-12
                })
                .collect(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        model: &CtrModel,
        integrator: &Integrator,
        unknowns: &[f64],
        q: &[f64],
        w: &Wrench,
        samples: &[f64],
        out: &mut Vec<CtrSample>,
    ) -> Result<IsometryMatrix3<f64>, CtrError> {
        let n = model.state_dim();
        model.breakpoints(q, &mut self.breaks)?;
        let ell = *self.breaks.last().unwrap_or(&0.0);
        let slack = 1e-12 * ell.max(1.0);
        for &s in samples {
            if !(s.is_finite() && s >= -slack && s <= ell + slack) {
                return Err(ModelError::ArcLengthOutOfRange { s, length: ell }.into());
            }
        }
        self.order.clear();
        self.order.extend(0..samples.len());
        self.order
            .sort_by(|&a, &b| samples[a].total_cmp(&samples[b]));
        out.clear();
        let mut recorded: Vec<Option<CtrSample>> = vec![None; samples.len()];
        let g0 = model.base_pose(unknowns, q, w);
        let mut rotation = *g0.rotation.matrix();
        self.x.fill(0.0);
        model.base_state(unknowns, q, w, &mut self.x[3..3 + n]);
        let t = model.tubes();
        self.x[3 + n] = q[0] - q[t] * unknowns[2];
        let segments = self.breaks.len() - 1;
        let mut next = 0;
        for seg in 0..segments {
            let (s0, s1) = (self.breaks[seg], self.breaks[seg + 1]);
            if seg > 0 {
                let pose = pose_of(&rotation, &self.x[..3]);
                self.y_minus.copy_from_slice(&self.x[3..3 + n]);
                let at = Point {
                    segment: seg - 1,
                    s: s0,
                    state: &self.y_minus,
                    world_from_body: &pose,
                    actuators: q,
                    wrench: w,
                };
                model.transition(seg, &at, &mut self.x[3..3 + n]);
            }
            let mut s = s0;
            loop {
                while next < samples.len() && samples[self.order[next]] <= s + slack {
                    let idx = self.order[next];
                    recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, seg));
                    next += 1;
                }
                let target = if next < samples.len() && samples[self.order[next]] < s1 - slack {
                    samples[self.order[next]]
                } else {
                    s1
                };
                if target <= s {
                    break;
                }
                let mut rhs = ShapeRhs {
                    model,
                    segment: seg,
                    q,
                    w,
                    n,
                };
                self.ws
                    .advance(integrator, &mut rhs, s, target, &mut rotation, &mut self.x)
                    .map_err(|_| {
                        CtrError::Solve(SolveError::DidNotConverge {
                            reason: crate::solver::Termination::NonFinite,
                            iterations: 0,
                            residual_norm: f64::NAN,
                            last_iterate: unknowns.to_vec(),
                            continuation_tried: false,
                        })
                    })?;
                s = target;
                if s >= s1 {
                    break;
                }
            }
        }
        while next < samples.len() {
            let idx = self.order[next];
            recorded[idx] = Some(self.sample(model, samples[idx], &rotation, q, segments - 1));
            next += 1;
        }
        out.extend(recorded.into_iter().flatten());
        Ok(pose_of(&rotation, &self.x[..3]))
    }
}
