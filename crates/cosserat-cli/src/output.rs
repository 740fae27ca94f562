//! JSON, table and CSV renderings of solve results. Six-vectors and matrices follow
//! `CONVENTIONS.md`: world frame, SI units, rotation matrices as rows.

use crate::solvers::Settings;
use cosserat::solver::MagnusBoundWarning;
use cosserat::{RodSample, SolveStats};
use nalgebra::{IsometryMatrix3, Matrix3, Vector3};
use serde::Serialize;
use std::fmt::Write as _;

/// Rows of a rotation matrix.
pub fn rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
    ]
}

/// A vector as an array.
pub fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The Magnus convergence-bound warning of a collocation solve.
#[derive(Clone, Debug, Serialize)]
pub struct MagnusWarningJson {
    /// First offending step (0: from s = 0 to the first node).
    pub step: usize,
    /// `∫‖X‖ ds` over that step.
    pub integral: f64,
    /// Largest `∫‖X‖ ds` over all steps.
    pub worst_integral: f64,
    /// The bound (π).
    pub bound: f64,
}

impl From<MagnusBoundWarning> for MagnusWarningJson {
    fn from(w: MagnusBoundWarning) -> Self {
        Self {
            step: w.step,
            integral: w.integral,
            worst_integral: w.worst_integral,
            bound: std::f64::consts::PI,
        }
    }
}

/// One sample of the shape.
#[derive(Clone, Debug, Serialize)]
pub struct SampleJson {
    /// Arc length (m).
    pub s: f64,
    /// Position p(s), world frame (m).
    pub position: [f64; 3],
    /// Rotation R(s), rows.
    pub rotation: [[f64; 3]; 3],
    /// Body-frame curvature u(s) (1/m).
    pub curvature: [f64; 3],
    /// World-frame internal moment m(s) (N·m).
    pub internal_moment: [f64; 3],
    /// World-frame internal force n(s) (N).
    pub internal_force: [f64; 3],
    /// Compliance at s (6 × 6 rows), with `--compliance`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compliance: Option<[[f64; 6]; 6]>,
}

impl From<&RodSample> for SampleJson {
    fn from(x: &RodSample) -> Self {
        Self {
            s: x.s,
            position: arr(&x.world_from_body.translation.vector),
            rotation: rows(x.world_from_body.rotation.matrix()),
            curvature: arr(&x.curvature),
            internal_moment: arr(&x.internal_moment),
            internal_force: arr(&x.internal_force),
            compliance: None,
        }
    }
}

/// The statistics of a solve, flattened into the JSON object.
#[derive(Clone, Debug, Serialize)]
pub struct StatsJson {
    /// Whether the residual tolerance was met.
    pub converged: bool,
    /// Why the iteration stopped.
    pub termination: String,
    /// Newton/LM iterations (all attempts).
    pub iterations: usize,
    /// Scaled residual norm.
    pub residual_norm: f64,
    /// Residual evaluations.
    pub residual_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// Equal load steps taken from the previous state (1: direct).
    pub load_steps: usize,
    /// Load steps of the continuation fallback (0: not needed).
    pub continuation_steps: usize,
    /// Collocation: a Magnus step beyond the convergence bound, if any.
    pub magnus_bound_warning: Option<MagnusWarningJson>,
}

impl From<&SolveStats> for StatsJson {
    fn from(s: &SolveStats) -> Self {
        Self {
            converged: s.termination.converged(),
            termination: s.termination.to_string(),
            iterations: s.iterations,
            residual_norm: s.residual_norm,
            residual_evaluations: s.residual_evaluations,
            jacobian_evaluations: s.jacobian_evaluations,
            load_steps: s.load_steps,
            continuation_steps: s.continuation_steps,
            magnus_bound_warning: s.magnus_bound.map(Into::into),
        }
    }
}

/// The settings of a rod command as its flags spell them: passed back as flags, they reproduce
/// the run.
#[derive(Clone, Debug, Serialize)]
pub struct RodSettingsJson {
    /// Method and its settings (`method`, `nodes`, … or `integrator`, `step` / `tolerance`).
    #[serde(flatten)]
    pub solver: Settings,
    /// `--max-iterations`.
    pub max_iterations: usize,
    /// `--stability`: `on` or `off`.
    pub stability: &'static str,
    /// `--compliance`, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compliance: Option<&'static str>,
}

impl RodSettingsJson {
    /// The settings of a run with `args` (validated into `solver`).
    pub fn new(
        solver: &Settings,
        args: &crate::args::SolverArgs,
        compliance: Option<crate::args::ComplianceArg>,
    ) -> Self {
        Self {
            solver: solver.clone(),
            max_iterations: args.max_iterations,
            stability: if args.stability.on() { "on" } else { "off" },
            compliance: compliance.map(|c| c.name()),
        }
    }
}

/// The parts of a line's `solve_seconds` (`null`: not run, or not separable from the solve).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct SecondsJson {
    /// The equilibrium solve.
    pub solve: f64,
    /// Jacobian / compliance.
    pub sensitivities: Option<f64>,
    /// The stability test, when it ran in a pass of its own.
    pub stability: Option<f64>,
}

/// The result of `rod solve`.
#[derive(Clone, Debug, Serialize)]
pub struct SolveJson {
    /// Scenario name.
    pub scenario: String,
    /// The settings, as flags.
    pub settings: RodSettingsJson,
    /// Statistics.
    #[serde(flatten)]
    pub stats: StatsJson,
    /// All the work asked for (s): solve, stability test, compliance; not I/O or sampling.
    pub solve_seconds: f64,
    /// Its parts.
    pub seconds: SecondsJson,
    /// Tip position (m).
    pub tip_position: [f64; 3],
    /// Tip rotation, rows.
    pub tip_rotation: [[f64; 3]; 3],
    /// Tip force (N), world frame.
    pub force: [f64; 3],
    /// Tip moment (N·m), world frame.
    pub moment: [f64; 3],
    /// Tip compliance (6 × 6 rows `[v; ω]`, columns `[f; l]`), with `--compliance`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip_compliance: Option<[[f64; 6]; 6]>,
    /// The stability test.
    #[serde(flatten)]
    pub stability: StabilityJson,
    /// Samples, when asked for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<SampleJson>,
}

/// The elastic-stability test in every output (`null` fields with `--stability off`).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StabilityJson {
    /// No conjugate point along s.
    pub stable: Option<bool>,
    /// `min_s det B_u(s) / det B_u(0)` of the cut robot's shooting Jacobian, negative past a
    /// conjugate point (positive ⟺ stable).
    pub stability_margin: Option<f64>,
    /// Whether the loads are conservative (no tip moment): `stable` is then the energy
    /// criterion, else a divergence test only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability_conservative: Option<bool>,
}

impl From<Option<cosserat::jacobian::Stability>> for StabilityJson {
    fn from(s: Option<cosserat::jacobian::Stability>) -> Self {
        Self {
            stable: s.map(|s| s.stable),
            stability_margin: s.map(|s| s.margin),
            stability_conservative: s.map(|s| s.conservative),
        }
    }
}

impl StabilityJson {
    /// One line for stderr when the test found a conjugate point.
    pub fn warning(&self, what: &str) -> Option<String> {
        if self.stable != Some(false) {
            return None;
        }
        let margin = self.stability_margin.unwrap_or(f64::NAN);
        Some(if self.stability_conservative == Some(false) {
            format!(
                "warning: {what}: a conjugate point (margin {margin:.3e}) under a tip moment: \
                 the equilibrium is at or past a divergence (static bifurcation)"
            )
        } else {
            format!(
                "warning: {what}: the equilibrium is unstable (conjugate point, margin \
                 {margin:.3e}); it would snap to another equilibrium"
            )
        })
    }
}

/// Tip position and rotation rows of a pose.
pub fn tip_parts(t: &IsometryMatrix3<f64>) -> ([f64; 3], [[f64; 3]; 3]) {
    (arr(&t.translation.vector), rows(t.rotation.matrix()))
}

/// A human-readable rendering of a solve.
pub fn table(report: &SolveJson) -> String {
    let mut out = String::new();
    let st = &report.stats;
    let _ = writeln!(out, "scenario     {}", report.scenario);
    let _ = writeln!(out, "solver       {}", report.settings.solver);
    let _ = writeln!(
        out,
        "result       {} after {} iterations ({}), residual {:.2e}, {:.1} µs",
        if st.converged {
            "converged"
        } else {
            "NOT converged"
        },
        st.iterations,
        st.termination,
        st.residual_norm,
        report.solve_seconds * 1e6
    );
    if st.continuation_steps > 0 {
        let _ = writeln!(
            out,
            "             (rescued by load continuation in {} steps)",
            st.continuation_steps
        );
    }
    if let Some(w) = &st.magnus_bound_warning {
        let _ = writeln!(
            out,
            "warning      Magnus step {} exceeds the convergence bound: ∫‖X‖ds = {:.3} > π",
            w.step, w.integral
        );
    }
    match (report.stability.stable, report.stability.stability_margin) {
        (Some(stable), Some(m)) => {
            let _ = writeln!(
                out,
                "stability    {} (margin {m:.4}: min det B_u(s)/det B_u(0); positive ⟺ \
                 stable{})",
                if stable { "stable" } else { "UNSTABLE" },
                if report.stability.stability_conservative == Some(false) {
                    "; tip moment: a divergence test only"
                } else {
                    ""
                }
            );
        }
        _ => {
            let _ = writeln!(out, "stability    not tested (--stability off)");
        }
    }
    let [fx, fy, fz] = report.force;
    let [mx, my, mz] = report.moment;
    let _ = writeln!(
        out,
        "tip load     f = [{fx:.6}, {fy:.6}, {fz:.6}] N, l = [{mx:.6}, {my:.6}, {mz:.6}] N·m"
    );
    let [x, y, z] = report.tip_position;
    let _ = writeln!(out, "tip position [{x:.9}, {y:.9}, {z:.9}] m");
    for (i, r) in report.tip_rotation.iter().enumerate() {
        let label = if i == 0 {
            "tip rotation"
        } else {
            "            "
        };
        let _ = writeln!(
            out,
            "{label} [{:>12.9}, {:>12.9}, {:>12.9}]",
            r[0], r[1], r[2]
        );
    }
    if let (Some(c), Some(method)) = (&report.tip_compliance, report.settings.compliance) {
        let _ = writeln!(
            out,
            "compliance   ({method}; rows [v; ω], columns [f; l], SI units)"
        );
        for row in c {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>11.4e}")).collect();
            let _ = writeln!(out, "             {}", cells.join(" "));
        }
    }
    if !report.samples.is_empty() {
        let _ = writeln!(
            out,
            "\n{:>9} {:>12} {:>12} {:>12} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11}",
            "s (m)",
            "x (m)",
            "y (m)",
            "z (m)",
            "ux (1/m)",
            "uy (1/m)",
            "uz (1/m)",
            "mx (N·m)",
            "my (N·m)",
            "mz (N·m)"
        );
        for s in &report.samples {
            let _ = writeln!(
                out,
                "{:>9.5} {:>12.8} {:>12.8} {:>12.8} {:>11.5} {:>11.5} {:>11.5} {:>11.3e} {:>11.3e} {:>11.3e}",
                s.s,
                s.position[0],
                s.position[1],
                s.position[2],
                s.curvature[0],
                s.curvature[1],
                s.curvature[2],
                s.internal_moment[0],
                s.internal_moment[1],
                s.internal_moment[2]
            );
        }
    }
    out
}

/// CSV of samples: one row per arc length, SI units, rotation row by row.
pub fn csv(samples: &[SampleJson]) -> String {
    let mut out =
        String::from("s,px,py,pz,r11,r12,r13,r21,r22,r23,r31,r32,r33,ux,uy,uz,mx,my,mz,nx,ny,nz\n");
    for s in samples {
        let mut fields = vec![s.s];
        fields.extend(s.position);
        for r in &s.rotation {
            fields.extend(r);
        }
        fields.extend(s.curvature);
        fields.extend(s.internal_moment);
        fields.extend(s.internal_force);
        let line: Vec<String> = fields.iter().map(|x| format!("{x:e}")).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}
