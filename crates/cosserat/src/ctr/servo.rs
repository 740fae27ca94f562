//! Damped-least-squares resolved-rate servoing of the tip along the outline of a letter "V"
//! (the Jacobian paper's Figs. 2–3), unloaded or under a constant tip wrench.
//!
//! # What "J and C account for the tip load" means here
//! The tip moves as `ṗ = J_p(q, w) q̇ + C_p(q, w) ẇ` (`J_p = ∂p/∂q`, `C_p = ∂p/∂w`, both at the
//! loaded equilibrium). With a constant wrench `ẇ = 0`: the load enters only through `J_p`
//! evaluated at the loaded equilibrium (derivative propagation differentiates the loaded BVP),
//! so a constant 0.4 N force needs no extra term. `C_p` would add a feed-forward `−C_p Δw` to
//! the commanded displacement if the wrench changed between steps; the loop here keeps it
//! constant and uses `C` only for the stability test of every accepted step.
//!
//! # The loop
//! The path is sampled into waypoints no further apart than [`ServoOptions::step_length`]. For
//! each waypoint `x_d` the loop takes up to [`ServoOptions::max_iterations`] resolved-rate steps
//!
//! ```text
//! e = x_d − p(q),   Δq = D (J_p D)ᵀ ((J_p D)(J_p D)ᵀ + λ² I)⁻¹ e,   D = diag(1 … 1, s_β … s_β)
//! ```
//!
//! (`s_β` the insertion scale, so that radians and metres are weighted alike), until
//! `‖e‖ ≤ tolerance`. Joint limits: a β that would leave its validity interval (shrunk by
//! [`ServoOptions::joint_margin`]) is frozen and the step recomputed without it; if the step is
//! still invalid (or the new equilibrium fails the stability test ([`crate::jacobian::stability`]), or the solve fails)
//! it is halved. The loop never leaves the valid, stable set.

use super::{CtrError, CtrRobot, CtrSolver};
use crate::jacobian::JacobianMethod;
use crate::solver::dense;
use crate::{ModelError, Wrench};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A letter "V" in space: from `top_left` down to `bottom`, then up to `top_right`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VPath {
    /// First corner (start of the stroke).
    pub top_left: Vector3<f64>,
    /// The bottom corner.
    pub bottom: Vector3<f64>,
    /// The last corner.
    pub top_right: Vector3<f64>,
}

impl VPath {
    /// A "V" of `width` and `height` with its top-left corner at `top_left`, in the plane
    /// spanned by the unit vectors `across` (left → right) and `up`: corners `top_left`,
    /// `top_left + width/2 · across − height · up`, `top_left + width · across`.
    pub fn new(
        top_left: Vector3<f64>,
        width: f64,
        height: f64,
        across: Vector3<f64>,
        up: Vector3<f64>,
    ) -> Self {
        Self {
            top_left,
            bottom: top_left + across * (0.5 * width) - up * height,
            top_right: top_left + across * width,
        }
    }

    /// The corners in order.
    pub fn corners(&self) -> [Vector3<f64>; 3] {
        [self.top_left, self.bottom, self.top_right]
    }

    /// Waypoints from `start` to the first corner (approach), then along the two strokes, no
    /// further apart than `step`; each with a flag "on the V".
    pub fn waypoints(&self, start: &Vector3<f64>, step: f64) -> Vec<(Vector3<f64>, bool)> {
        fn add(
            out: &mut Vec<(Vector3<f64>, bool)>,
            a: &Vector3<f64>,
            b: &Vector3<f64>,
            on: bool,
            step: f64,
        ) {
            let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
            for k in 1..=n {
                out.push((a + (b - a) * (k as f64 / n as f64), on));
            }
        }
        let mut out = Vec::new();
        if (start - self.top_left).norm() > 1e-12 {
            add(&mut out, start, &self.top_left, false, step);
        }
        out.push((self.top_left, true));
        add(&mut out, &self.top_left, &self.bottom, true, step);
        add(&mut out, &self.bottom, &self.top_right, true, step);
        out
    }
}

/// Options of [`servo_v`].
#[derive(Clone, Debug, PartialEq)]
pub struct ServoOptions {
    /// Largest distance between waypoints (m); default 1 mm.
    pub step_length: f64,
    /// Damping λ of the least-squares step (m); default 1e-3.
    pub damping: f64,
    /// Tip error (m) at which a waypoint counts as reached; default 0.1 mm.
    pub tolerance: f64,
    /// Resolved-rate steps per waypoint at most; default 8.
    pub max_iterations: usize,
    /// Distance (m) kept from every insertion limit; default 1 mm.
    pub joint_margin: f64,
    /// Insertion scale `s_β` (m per unit weight); default 0.1 m.
    pub insertion_scale: f64,
    /// Backbone points recorded per step for the tube shapes; default 40.
    pub shape_points: usize,
}

impl Default for ServoOptions {
    fn default() -> Self {
        Self {
            step_length: 1e-3,
            damping: 1e-3,
            tolerance: 1e-4,
            max_iterations: 8,
            joint_margin: 1e-3,
            insertion_scale: 0.1,
            shape_points: 40,
        }
    }
}

/// Most waypoints [`servo_v`] accepts (path length / [`ServoOptions::step_length`], rounded
/// up per stroke): each costs up to [`ServoOptions::max_iterations`] solves with derivative
/// propagation, so a V of 1,000 m at 1 mm steps (10⁶ waypoints) is an error, not a run of
/// hours. The Table I study's V has ≈ 60.
pub const MAX_WAYPOINTS: usize = 100_000;

/// Most resolved-rate steps per waypoint [`ServoOptions::validate`] accepts.
pub const MAX_ITERATIONS_PER_WAYPOINT: usize = 1_000;

/// Most backbone points per step [`ServoOptions::validate`] accepts.
pub const MAX_SHAPE_POINTS: usize = 100_000;

impl ServoOptions {
    /// Checks every option: `step_length`, `tolerance` and `insertion_scale` finite and > 0;
    /// `damping` and `joint_margin` finite and ≥ 0; `1 ≤ max_iterations ≤`
    /// [`MAX_ITERATIONS_PER_WAYPOINT`]; `2 ≤ shape_points ≤` [`MAX_SHAPE_POINTS`].
    ///
    /// # Errors
    /// [`ModelError::InvalidOption`] naming the first invalid option and its value.
    ///
    /// # Example
    /// ```
    /// use cosserat::ctr::servo::ServoOptions;
    /// assert!(ServoOptions::default().validate().is_ok());
    /// let zero_step = ServoOptions { step_length: 0.0, ..ServoOptions::default() };
    /// assert!(zero_step.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &'static str, value: f64, requirement: &'static str| {
            Err(ModelError::InvalidOption {
                name,
                value,
                requirement,
            })
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !positive(self.step_length) {
            return bad("step_length", self.step_length, "finite and > 0 (m)");
        }
        if !non_negative(self.damping) {
            return bad("damping", self.damping, "finite and ≥ 0 (m)");
        }
        if !positive(self.tolerance) {
            return bad("tolerance", self.tolerance, "finite and > 0 (m)");
        }
        if !(1..=MAX_ITERATIONS_PER_WAYPOINT).contains(&self.max_iterations) {
            return bad(
                "max_iterations",
                self.max_iterations as f64,
                "between 1 and 1000 (MAX_ITERATIONS_PER_WAYPOINT)",
            );
        }
        if !non_negative(self.joint_margin) {
            return bad("joint_margin", self.joint_margin, "finite and ≥ 0 (m)");
        }
        if !positive(self.insertion_scale) {
            return bad(
                "insertion_scale",
                self.insertion_scale,
                "finite and > 0 (m)",
            );
        }
        if !(2..=MAX_SHAPE_POINTS).contains(&self.shape_points) {
            return bad(
                "shape_points",
                self.shape_points as f64,
                "between 2 and 100000 (MAX_SHAPE_POINTS)",
            );
        }
        Ok(())
    }
}

/// The number of waypoints of `path` from `start` at `step` (as [`VPath::waypoints`] lays
/// them), without building them; ∞ for a non-finite path.
fn waypoint_count(path: &VPath, start: &Vector3<f64>, step: f64) -> f64 {
    let stroke = |a: &Vector3<f64>, b: &Vector3<f64>| ((b - a).norm() / step).ceil().max(1.0);
    let corners = path.corners();
    if !corners
        .iter()
        .chain([start])
        .all(|c| c.iter().all(|v| v.is_finite()))
    {
        return f64::INFINITY;
    }
    let approach = if (start - path.top_left).norm() > 1e-12 {
        stroke(start, &path.top_left)
    } else {
        0.0
    };
    approach + 1.0 + stroke(&path.top_left, &path.bottom) + stroke(&path.bottom, &path.top_right)
}

/// One waypoint of the servo run.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoStep {
    /// The commanded tip position (m, world).
    pub commanded: Vector3<f64>,
    /// The achieved tip position (m, world).
    pub achieved: Vector3<f64>,
    /// `‖achieved − commanded‖` (m).
    pub error: f64,
    /// Whether the waypoint is on the V (false on the approach to its first corner).
    pub on_path: bool,
    /// The configuration reached.
    pub q: Vec<f64>,
    /// Resolved-rate steps taken.
    pub iterations: usize,
    /// The stability test at the configuration reached.
    pub stable: Option<bool>,
    /// Backbone positions at evenly spaced arc lengths `s_k = k ℓ / (N − 1)`.
    pub backbone: Vec<Vector3<f64>>,
    /// The arc lengths of the backbone points.
    pub arc_lengths: Vec<f64>,
    /// Each tube's tip arc length `β_i + L_i` (tube i occupies `[0, β_i + L_i]` of the backbone).
    pub tube_ends: Vec<f64>,
}

/// A servo run.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoResult {
    /// Every waypoint, in order.
    pub steps: Vec<ServoStep>,
    /// Largest tip error over the waypoints on the V (m).
    pub max_error: f64,
    /// RMS tip error over the waypoints on the V (m).
    pub rms_error: f64,
    /// Tip error at each corner of the V (m).
    pub corner_errors: [f64; 3],
    /// Whether every accepted configuration passed the stability test (`Some(false)` never
    /// accepted; `None` counts as passed).
    pub all_stable: bool,
}

/// `A⁻¹ e` for the 3 × 3 damped normal matrix by the crate's dense LU
/// ([`crate::solver::dense`]); `None` when A is singular to working precision.
fn solve3(a: &Matrix3<f64>, e: &Vector3<f64>) -> Option<Vector3<f64>> {
    let mut lu = [0.0; 9];
    for r in 0..3 {
        for c in 0..3 {
            lu[3 * r + c] = a[(r, c)];
        }
    }
    let mut piv = [0; 3];
    dense::lu_factor(&mut lu, &mut piv, 3).ok()?;
    let mut x = [e.x, e.y, e.z];
    dense::lu_solve(&lu, &piv, 3, &mut x);
    let x = Vector3::from(x);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn within_limits(robot: &CtrRobot, q: &[f64], margin: f64) -> bool {
    if robot.validate_configuration(q).is_err() {
        return false;
    }
    let n = robot.tube_count();
    (0..n).all(|i| {
        // q is valid (checked above), so the bounds exist.
        let Ok((lo, hi)) = robot.insertion_bounds(q, i) else {
            return false;
        };
        q[n + i] >= lo + margin - 1e-15 && q[n + i] <= hi - margin + 1e-15
            || (hi - lo) < 2.0 * margin
    })
}

/// Resolved-rate servoing of `solver`'s robot from configuration `q0` under the constant tip
/// wrench `wrench` along `path` (approaching its first corner first). `q0` must be valid.
///
/// # Errors
/// [`CtrError::Model`] for invalid `options` ([`ServoOptions::validate`]) or a path of more
/// than [`MAX_WAYPOINTS`] waypoints (or a non-finite one); the configuration's and the solver's
/// errors otherwise.
pub fn servo_v(
    solver: &mut CtrSolver<'_>,
    q0: &[f64],
    wrench: &Wrench,
    path: &VPath,
    options: &ServoOptions,
) -> Result<ServoResult, CtrError> {
    let model = solver.model();
    let robot = model.robot();
    let n = robot.tube_count();
    let nq = 2 * n;
    options.validate()?;
    robot.validate_configuration(q0)?;
    let mut q = q0.to_vec();
    let mut r = solver.compute(JacobianMethod::DerivativePropagation, &q, wrench)?;
    let start = r.solution.world_from_tip.translation.vector;
    let count = waypoint_count(path, &start, options.step_length);
    if !count.is_finite() || count > MAX_WAYPOINTS as f64 {
        return Err(CtrError::Model(ModelError::InvalidOption {
            name: "waypoints (path length / step_length)",
            value: count,
            requirement: "at most 100000 (MAX_WAYPOINTS): a shorter path or a longer step",
        }));
    }
    let mut steps = Vec::new();
    let mut all_stable = r.solution.stable() != Some(false);
    let lambda2 = options.damping * options.damping;
    let mut d = DVector::from_element(nq, 1.0);
    for i in n..nq {
        d[i] = options.insertion_scale;
    }
    for (target, on_path) in path.waypoints(&start, options.step_length) {
        let mut iterations = 0;
        let mut p = r.solution.world_from_tip.translation.vector;
        while (target - p).norm() > options.tolerance && iterations < options.max_iterations {
            iterations += 1;
            let e = target - p;
            let jp = &r.sensitivities.tip.position_jacobian;
            let mut frozen = vec![false; nq];
            let mut accepted = None;
            for _attempt in 0..=n {
                // Δq = D (J D)ᵀ ((J D)(J D)ᵀ + λ² I)⁻¹ e over the joints not frozen.
                let mut jd = DMatrix::zeros(3, nq);
                for c in 0..nq {
                    if !frozen[c] {
                        for row in 0..3 {
                            jd[(row, c)] = jp[(row, c)] * d[c];
                        }
                    }
                }
                let a: Matrix3<f64> = (&jd * jd.transpose()).fixed_view::<3, 3>(0, 0).into_owned()
                    + Matrix3::identity() * lambda2;
                let Some(x) = solve3(&a, &e) else { break };
                let dq: DVector<f64> =
                    (jd.transpose() * DVector::from_column_slice(x.as_slice())).component_mul(&d);
                let trial: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
                let mut newly = false;
                for i in 0..n {
                    let (lo, hi) = robot.insertion_bounds(&trial, i)?;
                    let b = trial[n + i];
                    if !frozen[n + i]
                        && (b < lo + options.joint_margin || b > hi - options.joint_margin)
                    {
                        frozen[n + i] = true;
                        newly = true;
                    }
                }
                if !newly {
                    accepted = Some(dq);
                    break;
                }
            }
            let Some(mut dq) = accepted else { break };
            let mut moved = false;
            for _halving in 0..12 {
                let trial: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
                if within_limits(robot, &trial, options.joint_margin) {
                    let saved = solver.unknowns().to_vec();
                    match solver.compute(JacobianMethod::DerivativePropagation, &trial, wrench) {
                        Ok(nr) if nr.solution.stable() != Some(false) => {
                            q = trial;
                            r = nr;
                            moved = true;
                            break;
                        }
                        _ => {
                            solver.set_unknowns(&saved)?;
                        }
                    }
                }
                dq *= 0.5;
            }
            if !moved {
                break;
            }
            p = r.solution.world_from_tip.translation.vector;
        }
        all_stable &= r.solution.stable() != Some(false);
        let ell = robot.tip_arc_length(&q)?;
        let m = options.shape_points;
        let arc_lengths: Vec<f64> = (0..m).map(|k| ell * k as f64 / (m - 1) as f64).collect();
        let shape = solver.shape(&q, wrench, &arc_lengths)?;
        steps.push(ServoStep {
            commanded: target,
            achieved: p,
            error: (target - p).norm(),
            on_path,
            q: q.clone(),
            iterations,
            stable: r.solution.stable(),
            backbone: shape
                .iter()
                .map(|s| s.world_from_body.translation.vector)
                .collect(),
            arc_lengths,
            tube_ends: (0..n)
                .map(|i| q[n + i] + robot.tubes()[i].length())
                .collect(),
        });
    }
    let on: Vec<&ServoStep> = steps.iter().filter(|s| s.on_path).collect();
    let max_error = on.iter().fold(0.0f64, |m, s| m.max(s.error));
    let rms_error =
        (on.iter().map(|s| s.error * s.error).sum::<f64>() / on.len().max(1) as f64).sqrt();
    let corner_errors = path.corners().map(|c| {
        on.iter()
            .filter(|s| (s.commanded - c).norm() < 1e-12)
            .map(|s| s.error)
            .fold(f64::INFINITY, f64::min)
    });
    Ok(ServoResult {
        steps,
        max_error,
        rms_error,
        corner_errors,
        all_stable,
    })
}

/// The Table I study's "V": 30 mm wide and 30 mm tall in the world x–z plane (across +x, up
/// +z), its top-left corner at the unloaded tip of [`home_configuration`]
/// (≈ (0, −0.151, 0.136) m), reachable loaded and unloaded.
pub fn table1_v(solver: &mut CtrSolver<'_>) -> Result<VPath, CtrError> {
    solver.reset();
    let s = solver.solve(&home_configuration(), &Wrench::zero())?;
    let tip = s.world_from_tip.translation.vector;
    Ok(VPath::new(
        tip - Vector3::x() * 0.015,
        0.03,
        0.03,
        Vector3::x(),
        Vector3::z(),
    ))
}

/// The servo study's starting configuration of the Table I robot:
/// `α = 0`, `β = (−0.25, −0.15, −0.05)` m.
pub fn home_configuration() -> [f64; 6] {
    [0.0, 0.0, 0.0, -0.25, -0.15, -0.05]
}
