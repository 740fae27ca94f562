//! The Jacobian paper (Rucker & Webster): Table II — the cost of the three Jacobian methods with
//! three integrators at a fixed 0.01 m step on the Table I concentric-tube robot — with each
//! method's accuracy against a tight reference beside it.

use super::{Context, Experiment, Outcome, Paper, Table};
use anyhow::{Result, bail};
use cosserat::Wrench;
use cosserat::ctr::{
    CtrJacobians, CtrModel, CtrOptions, CtrRobot, CtrSolver, table2_configurations,
};
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::solver::NewtonOptions;
use nalgebra::DMatrix;
use std::fmt::Write as _;
use std::time::Instant;

/// The paper and its experiments.
pub const PAPER: Paper = Paper {
    name: "jacobians",
    citation: "D. C. Rucker, R. J. Webster III, \"Computing Jacobians and compliance matrices for \
               externally loaded continuum robots\", ICRA 2011",
    experiments: &[Experiment {
        name: "table2",
        title: "Table II: cost of BVP-FD, IVP-FD and derivative propagation, three integrators",
        run: table2,
    }],
};

/// Configurations of the study (the paper: "100 evenly distributed configuration-space points").
const CONFIGURATIONS: usize = 100;
/// The paper's fixed step (m).
const STEP: f64 = 0.01;
/// The paper's Table II (seconds for the 100 points, MATLAB): BVP-FD, IVP-FD, DP.
const PAPER_TABLE2: [(&str, [f64; 3]); 3] = [
    ("RK 4/5", [2.594, 0.457, 0.137]),
    ("RK 2/3", [1.494, 0.251, 0.076]),
    ("AB 4", [0.940, 0.161, 0.040]),
];

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

struct Measured {
    seconds: f64,
    tip_error_max: f64,
    jacobian_error_max: f64,
    compliance_error_max: f64,
}

fn run_method(
    model: &CtrModel,
    integrator: Integrator,
    method: JacobianMethod,
    configurations: &[Vec<f64>],
    reference: &[CtrJacobians],
) -> Result<Measured> {
    let options = CtrOptions {
        stability_check: false,
        ..CtrOptions::paper(integrator)
    };
    let mut solver = CtrSolver::new(model, options)?;
    let w = Wrench::zero();
    let mut m = Measured {
        seconds: 0.0,
        tip_error_max: 0.0,
        jacobian_error_max: 0.0,
        compliance_error_max: 0.0,
    };
    for (q, r) in configurations.iter().zip(reference) {
        // Solve (untimed) from the reference solution — the fixed-step solution is within its
        // discretisation error of it — so the timed call's BVP solve is a converged check and
        // the time is the Jacobian's, as in the paper's Table II.
        solver.set_unknowns(&r.solution.unknowns)?;
        solver.solve(q, &w)?;
        let start = Instant::now();
        let out = solver.compute(method, q, &w)?;
        m.seconds += start.elapsed().as_secs_f64();
        let tip = &out.sensitivities.tip;
        let rt = &r.sensitivities.tip;
        m.tip_error_max = m.tip_error_max.max(
            (tip.world_from_body.translation.vector - rt.world_from_body.translation.vector).norm(),
        );
        m.jacobian_error_max = m
            .jacobian_error_max
            .max(relative(&tip.jacobian, &rt.jacobian));
        let (c, rc) = (
            DMatrix::from_column_slice(6, 6, tip.compliance.as_slice()),
            DMatrix::from_column_slice(6, 6, rt.compliance.as_slice()),
        );
        m.compliance_error_max = m.compliance_error_max.max(relative(&c, &rc));
    }
    Ok(m)
}

fn table2(ctx: &Context) -> Result<Outcome> {
    let robot = CtrRobot::table1();
    let model = CtrModel::new(robot.clone());
    // Candidates in the sampler's order; a candidate whose equilibrium the cold solve cannot
    // reach (relative rotations past the tubes' snapping threshold) is skipped and
    // counted, until CONFIGURATIONS are in hand.
    let candidates = table2_configurations(&robot, 3 * CONFIGURATIONS)?;
    // The reference: adaptive Dormand–Prince at 1e-12, derivative propagation, Newton to 1e-11
    // (tighter stalls on the integrator's own noise).
    let reference_options = CtrOptions {
        integrator: Integrator::adaptive(1e-12, 1e-12),
        newton: NewtonOptions {
            residual_tolerance: 1e-11,
            max_iterations: 20,
            ..NewtonOptions::default()
        },
        stability_check: false,
        ..CtrOptions::default()
    };
    let mut reference_solver = CtrSolver::new(&model, reference_options)?;
    let mut reference = Vec::with_capacity(CONFIGURATIONS);
    let mut configurations = Vec::with_capacity(CONFIGURATIONS);
    let mut skipped = Vec::new();
    for q in &candidates {
        if configurations.len() == CONFIGURATIONS {
            break;
        }
        let solved = reference_solver
            .solve_from_straight(q, &Wrench::zero())
            .map_err(anyhow::Error::from)
            .and_then(|_| {
                Ok(reference_solver.compute(
                    JacobianMethod::DerivativePropagation,
                    q,
                    &Wrench::zero(),
                )?)
            });
        match solved {
            Ok(r) => {
                reference.push(r);
                configurations.push(q.clone());
            }
            Err(_) => skipped.push(q.clone()),
        }
    }
    if configurations.len() < CONFIGURATIONS {
        bail!(
            "only {} of {} candidate configurations could be solved",
            configurations.len(),
            candidates.len()
        );
    }
    let mut cost = Table::new(&[
        "integrator (step 0.01 m)",
        "BVP-FD (s)",
        "paper",
        "IVP-FD (s)",
        "paper",
        "DP (s)",
        "paper",
        "IVP-FD / DP",
        "paper",
        "BVP-FD / DP",
        "paper",
    ]);
    let mut accuracy = Table::new(&[
        "integrator",
        "method",
        "max tip error (m)",
        "max ‖ΔJ‖/‖J‖",
        "max ‖ΔC‖/‖C‖",
        "µs per configuration",
    ]);
    for (k, integrator) in [
        Integrator::Rk45 { step: STEP },
        Integrator::Rk23 { step: STEP },
        Integrator::AdamsBashforth4 { step: STEP },
    ]
    .into_iter()
    .enumerate()
    {
        let (label, paper) = PAPER_TABLE2[k];
        let mut seconds = [0.0; 3];
        for (i, (method, name)) in [
            (JacobianMethod::BvpFiniteDifferences, "BVP-FD"),
            (JacobianMethod::IvpFiniteDifferences, "IVP-FD"),
            (JacobianMethod::DerivativePropagation, "DP"),
        ]
        .into_iter()
        .enumerate()
        {
            let m = run_method(&model, integrator, method, &configurations, &reference)?;
            seconds[i] = m.seconds;
            accuracy.row(vec![
                label.to_string(),
                name.to_string(),
                format!("{:.2e}", m.tip_error_max),
                format!("{:.2e}", m.jacobian_error_max),
                format!("{:.2e}", m.compliance_error_max),
                format!("{:.1}", m.seconds / CONFIGURATIONS as f64 * 1e6),
            ]);
        }
        cost.row(vec![
            label.to_string(),
            format!("{:.4}", seconds[0]),
            format!("{}", paper[0]),
            format!("{:.4}", seconds[1]),
            format!("{}", paper[1]),
            format!("{:.4}", seconds[2]),
            format!("{}", paper[2]),
            format!("{:.2}", seconds[1] / seconds[2]),
            format!("{:.2}", paper[1] / paper[2]),
            format!("{:.2}", seconds[0] / seconds[2]),
            format!("{:.2}", paper[0] / paper[2]),
        ]);
    }
    let mut o = Outcome::default();
    o.write(
        ctx,
        "table2.md",
        "Table II, ours beside the paper's",
        &cost.markdown(),
    )?;
    o.write(ctx, "table2.csv", "Table II (CSV)", &cost.csv())?;
    o.write(
        ctx,
        "table2-accuracy.md",
        "accuracy of each method and integrator",
        &accuracy.markdown(),
    )?;
    o.write(
        ctx,
        "table2-accuracy.csv",
        "accuracy (CSV)",
        &accuracy.csv(),
    )?;
    o.summary += &cost.text();
    o.summary += "\n";
    o.summary += &accuracy.text();
    writeln!(
        o.summary,
        "With the low-order fixed-step schemes the finite-difference J of the β columns also \
         carries the discretisation error of the moving step grid divided by the difference \
         step; derivative propagation integrates the sensitivity equations on the same grid, so \
         its error is the scheme's truncation error alone, with no difference step in it."
    )?;
    writeln!(
        o.summary,
        "Configurations: `table2_configurations` (a Halton sequence with a fixed Cranley–Patterson \
         shift over α ∈ [−π, π) and the valid β box, outermost tube first, with a 2 mm margin, \
         skipping near-coincident transition points). {} candidates were skipped: the cold solve \
         (continuation in the relative rotations) reaches no equilibrium there (relative \
         rotations past the tubes' snapping threshold).",
        skipped.len()
    )?;
    writeln!(
        o.summary,
        "Seconds for the {CONFIGURATIONS} configurations (one thread, zero wrench): J and C at the \
         converged solution, the BVP solve itself untimed. Errors against derivative propagation with adaptive Dormand–Prince at 1e-12. \
         The paper's times are MATLAB on a 2.8 GHz dual-core laptop: compare the ratios."
    )?;
    Ok(o)
}
