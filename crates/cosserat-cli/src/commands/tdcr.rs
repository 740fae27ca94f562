//! `cosserat tdcr solve | batch | figure`: tendon-driven robots under tensions or tendon
//! displacements and a tip load — shape, disks, tendon paths and lengths, tip pose, the
//! actuation Jacobian (columns the tendons), compliance and the stability test, with the CTR's
//! vocabulary, output and error conventions.

use crate::args::{
    ActuationArgs, CtrIntegratorArg, Format, TdcrBatchArgs, TdcrFigureArgs, TdcrMethodArg,
    TdcrSolveArgs, TdcrSolverArgs,
};
use crate::commands::robot_args::{
    SensitivityJson, SolutionJson, integrator_of, jacobian_method, line_load, load_of, positive,
};
use crate::lines::{BatchSummary, ErrorJson, ErrorKind, Solved, run_batch};
use crate::output::{MagnusWarningJson, arr, rows, tip_parts};
use crate::robot::TdcrScenario;
use anyhow::{Context, Result, bail};
use cosserat::Wrench;
use cosserat::jacobian::JacobianMethod;
use cosserat::solver::NewtonOptions;
use cosserat::solver::collocation::MagnusOrder;
use cosserat::tdcr::{
    RodKind, TdcrCollocationOptions, TdcrCollocationSolver, TdcrModel, TdcrOptions, TdcrSample,
    TdcrSolver,
};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write;
use std::time::Instant;

/// The validated settings, as the flags spell them.
#[derive(Clone, Debug, Serialize)]
pub struct TdcrSettings {
    /// `shooting` or `collocation`.
    pub method: &'static str,
    /// Collocation: polynomial degree per interval.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nodes: Option<usize>,
    /// Collocation: Magnus order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnus_order: Option<u32>,
    /// Integrator name.
    pub integrator: &'static str,
    /// Fixed step (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Adaptive tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Newton iteration limit.
    pub max_iterations: usize,
    /// Newton residual tolerance.
    pub newton_tolerance: f64,
    /// `dp`, `ivp-fd`, `bvp-fd` or `none`.
    pub jacobian: &'static str,
    /// `on` or `off`.
    pub stability: &'static str,
}

/// The collocation solver's options (`None` for shooting), validated.
pub fn collocation_options(
    args: &TdcrSolverArgs,
    settings: &TdcrSettings,
) -> Result<Option<TdcrCollocationOptions>> {
    Ok(match args.method {
        TdcrMethodArg::Shooting => {
            if args.nodes.is_some() || args.magnus_order.is_some() {
                bail!("--nodes and --magnus-order apply to --method collocation only");
            }
            None
        }
        TdcrMethodArg::Collocation => {
            let defaults = TdcrCollocationOptions::default();
            Some(TdcrCollocationOptions {
                nodes: settings.nodes.unwrap_or(defaults.nodes),
                magnus_order: match settings.magnus_order {
                    Some(4) => MagnusOrder::Four,
                    Some(6) | None => MagnusOrder::Six,
                    Some(o) => bail!("--magnus-order must be 4 or 6, got {o}"),
                },
                newton: NewtonOptions {
                    max_iterations: settings.max_iterations,
                    residual_tolerance: settings.newton_tolerance,
                    ..defaults.newton
                },
                ..defaults
            })
        }
    })
}

/// Validates the arguments into library options (defaults: [`TdcrOptions::default`]).
pub fn options(
    args: &TdcrSolverArgs,
) -> Result<(TdcrOptions, TdcrSettings, Option<JacobianMethod>)> {
    let defaults = TdcrOptions::default();
    let (integrator, name, step, tolerance) = integrator_of(
        args.integrator.unwrap_or(CtrIntegratorArg::Rk45),
        args.step,
        args.tolerance,
        TdcrOptions::DEFAULT_STEP,
        1e-10,
    )?;
    integrator.validate()?;
    let max_iterations = args
        .max_iterations
        .unwrap_or(defaults.newton.max_iterations);
    if max_iterations == 0 {
        bail!("--max-iterations must be at least 1");
    }
    let newton_tolerance = positive(
        "--newton-tolerance",
        args.newton_tolerance
            .unwrap_or(defaults.newton.residual_tolerance),
    )?;
    let (method, jacobian) = jacobian_method(args.jacobian);
    let options = TdcrOptions {
        integrator,
        newton: NewtonOptions {
            max_iterations,
            residual_tolerance: newton_tolerance,
            ..defaults.newton
        },
        stability_check: args.stability.on(),
        ..defaults
    };
    Ok((
        options,
        TdcrSettings {
            method: match args.method {
                TdcrMethodArg::Shooting => "shooting",
                TdcrMethodArg::Collocation => "collocation",
            },
            nodes: match args.method {
                TdcrMethodArg::Collocation => Some(
                    args.nodes
                        .unwrap_or(TdcrCollocationOptions::default().nodes),
                ),
                TdcrMethodArg::Shooting => args.nodes,
            },
            magnus_order: match args.method {
                TdcrMethodArg::Collocation => Some(args.magnus_order.unwrap_or(6)),
                TdcrMethodArg::Shooting => args.magnus_order,
            },
            integrator: name,
            step,
            tolerance,
            max_iterations,
            newton_tolerance,
            jacobian,
            stability: if args.stability.on() { "on" } else { "off" },
        },
        method,
    ))
}

/// Tensions or displacements.
#[derive(Clone, Debug)]
enum Actuation {
    Tensions(Vec<f64>),
    Displacements(Vec<f64>),
}

impl Actuation {
    fn of(args: &ActuationArgs) -> Result<Self> {
        match (&args.tensions, &args.displacements) {
            (Some(t), None) => Ok(Self::Tensions(t.clone())),
            (None, Some(d)) => Ok(Self::Displacements(d.clone())),
            _ => bail!("give --tensions or --displacements"),
        }
    }
}

/// The robot at one arc length.
#[derive(Serialize)]
struct SampleJson {
    s: f64,
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    curvature: [f64; 3],
    strain: [f64; 3],
    /// Backbone internal force, world frame (N).
    internal_force: [f64; 3],
    /// Each tendon's world position (`null` past its end).
    tendon_points: Vec<Option<[f64; 3]>>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    sensitivity: Option<SensitivityJson>,
}

impl From<&TdcrSample> for SampleJson {
    fn from(x: &TdcrSample) -> Self {
        Self {
            s: x.s,
            position: arr(&x.world_from_body.translation.vector),
            rotation: rows(x.world_from_body.rotation.matrix()),
            curvature: arr(&x.curvature),
            strain: arr(&x.strain),
            internal_force: arr(&(x.world_from_body.rotation.matrix() * x.force_in_body)),
            tendon_points: x
                .tendon_points
                .iter()
                .map(|p| p.as_ref().map(arr))
                .collect(),
            sensitivity: None,
        }
    }
}

/// Displacement control's extra outputs.
#[derive(Serialize)]
struct DisplacementJson {
    displacements: Vec<f64>,
    /// Which tendons went slack (τ = 0).
    slack: Vec<bool>,
    /// The straight, unloaded robot's tendon lengths (m).
    reference_lengths: Vec<f64>,
    /// The largest length error of a taut tendon (m).
    length_residual: f64,
}

/// The result of one actuation.
#[derive(Serialize)]
struct TdcrSolveJson {
    /// The solution (the keys every robot gives), J, C and ∂p/∂τ at the tip where asked for.
    #[serde(flatten)]
    solution: SolutionJson,
    /// All the work of the line: displacement iteration, solve, J and C, stability test.
    solve_seconds: f64,
    tensions: Vec<f64>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    displacement: Option<DisplacementJson>,
    force: [f64; 3],
    moment: [f64; 3],
    /// Each tendon's length from the base to its end (m), with `tdcr solve`.
    #[serde(skip_serializing_if = "Option::is_none")]
    tendon_lengths: Option<Vec<f64>>,
    /// The disks' positions (m), with `tdcr solve`.
    #[serde(skip_serializing_if = "Option::is_none")]
    disks: Option<Vec<[f64; 3]>>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    samples: Vec<SampleJson>,
    /// `--method collocation`: the first Magnus step past the convergence bound, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    magnus_bound_warning: Option<MagnusWarningJson>,
}

/// Solves one actuation; with `shape`, also the disks, tendon lengths and samples at `at`.
/// With `collocation`, that solver solves; J, C, the stability test and the shape then come
/// from `solver` (the model form) seeded with its base state.
fn solve_one(
    solver: &mut TdcrSolver<'_>,
    collocation: Option<&mut TdcrCollocationSolver<'_>>,
    method: Option<JacobianMethod>,
    actuation: &Actuation,
    w: &Wrench,
    shape: Option<&[f64]>,
) -> Result<TdcrSolveJson> {
    let start = Instant::now();
    if let Some(coll) = collocation {
        let Actuation::Tensions(tensions) = actuation else {
            bail!("displacement control needs --method shooting");
        };
        let c = coll
            .solve(tensions, w)
            .map_err(|e| anyhow::anyhow!("collocation: {e}"))?;
        solver.set_unknowns(&c.base_state, tensions, w)?;
        let mut r = solve_tensions(solver, method, tensions, w, shape, start)?;
        let (tip_position, tip_rotation) = tip_parts(&c.world_from_tip);
        let sol = &mut r.solution;
        sol.converged = c.report.termination.converged();
        sol.termination = c.report.termination.to_string();
        sol.iterations = c.iterations;
        sol.residual_norm = c.report.residual_norm;
        sol.continuation_steps = c.continuation_steps;
        sol.tip_position = tip_position;
        sol.tip_rotation = tip_rotation;
        sol.unknowns = c.base_state.to_vec();
        r.magnus_bound_warning = c.magnus_bound.map(Into::into);
        r.solve_seconds = start.elapsed().as_secs_f64();
        return Ok(r);
    }
    let (tensions, displacement) = match actuation {
        Actuation::Tensions(t) => (t.clone(), None),
        Actuation::Displacements(d) => {
            let r = solver.solve_displacements(d, w)?;
            let extra = DisplacementJson {
                displacements: d.clone(),
                slack: r.slack.clone(),
                reference_lengths: r.reference_lengths.clone(),
                length_residual: r.length_residual,
            };
            (r.tensions, Some(extra))
        }
    };
    let mut r = solve_tensions(solver, method, &tensions, w, shape, start)?;
    r.displacement = displacement;
    Ok(r)
}

/// The shooting solve of `tensions` (J, C by `method`), with the shape when asked for.
fn solve_tensions(
    solver: &mut TdcrSolver<'_>,
    method: Option<JacobianMethod>,
    tensions: &[f64],
    w: &Wrench,
    shape: Option<&[f64]>,
    start: Instant,
) -> Result<TdcrSolveJson> {
    let tensions = tensions.to_vec();
    let (solution, sensitivities) = match method {
        Some(m) => {
            let r = solver.compute(m, &tensions, w)?;
            (r.solution, Some(r.sensitivities))
        }
        None => (solver.solve(&tensions, w)?, None),
    };
    let solve_seconds = start.elapsed().as_secs_f64();
    let (mut samples, mut tendon_lengths, mut disks) = (Vec::new(), None, None);
    if let Some(at) = shape {
        let sh = solver.shape(&tensions, w, at)?;
        samples = sh.samples.iter().map(SampleJson::from).collect();
        tendon_lengths = Some(sh.tendon_lengths.clone());
        disks = Some(
            sh.disks
                .iter()
                .map(|d| arr(&d.world_from_body.translation.vector))
                .collect(),
        );
        if let Some(sens) = &sensitivities {
            for (sample, point) in samples.iter_mut().zip(&sens.samples) {
                sample.sensitivity = Some(point.into());
            }
        }
    }
    Ok(TdcrSolveJson {
        solution: SolutionJson::new(&solution, sensitivities.as_ref()),
        solve_seconds,
        tensions,
        displacement: None,
        force: arr(&w.force),
        moment: arr(&w.moment),
        tendon_lengths,
        disks,
        samples,
        magnus_bound_warning: None,
    })
}

fn warn_if_unstable(r: &TdcrSolveJson) {
    if let Some(w) = r
        .solution
        .stability
        .warning(&format!("tensions {:?}", r.tensions))
    {
        eprintln!("{w}");
    }
    if let Some(w) = &r.magnus_bound_warning {
        eprintln!(
            "warning: Magnus step {} exceeds the convergence bound (∫‖X‖ds = {:.3} > π); \
             use more nodes",
            w.step, w.integral
        );
    }
}

/// The collocation solver of `--method collocation` (which needs a Kirchhoff backbone).
fn collocation_solver<'m>(
    args: &TdcrSolverArgs,
    settings: &TdcrSettings,
    model: &'m TdcrModel,
    file: &TdcrScenario,
) -> Result<Option<TdcrCollocationSolver<'m>>> {
    match collocation_options(args, settings)? {
        None => Ok(None),
        Some(o) => {
            if file.kind != RodKind::Kirchhoff {
                bail!(
                    "--method collocation needs a Kirchhoff backbone ([backbone] model = \"kirchhoff\" in {})",
                    file.name
                );
            }
            Ok(Some(
                TdcrCollocationSolver::new(model, o).map_err(|e| anyhow::anyhow!("{e}"))?,
            ))
        }
    }
}

/// `tdcr solve`; returns the text to print.
pub fn solve(args: &TdcrSolveArgs) -> Result<String> {
    let file = TdcrScenario::load(&args.robot)?;
    let (mut options, settings, method) = options(&args.solver)?;
    let at = args.at.clone().unwrap_or_default();
    options.arc_lengths = at.clone();
    let w = load_of(&args.load, None, Wrench::zero())?;
    let actuation = Actuation::of(&args.actuation)?;
    let model = TdcrModel::new(file.robot.clone(), file.kind);
    let mut solver = TdcrSolver::new(&model, options)?;
    let mut coll = collocation_solver(&args.solver, &settings, &model, &file)?;
    if let Some(u) = &args.unknowns {
        start_from(&mut solver, coll.is_some(), &actuation, u, &w)
            .context("--unknowns (v(0), u(0) or n(0), u(0): six numbers)")?;
    }
    let report = solve_one(
        &mut solver,
        coll.as_mut(),
        method,
        &actuation,
        &w,
        Some(&at),
    )?;
    warn_if_unstable(&report);
    Ok(match args.format {
        Format::Json => {
            let mut v = serde_json::to_value(&report)?;
            v["robot"] = file.name.clone().into();
            v["settings"] = serde_json::to_value(&settings)?;
            serde_json::to_string_pretty(&v)? + "\n"
        }
        Format::Table => table(&file.name, &settings, &report),
    })
}

/// Makes `unknowns` the start of the next solve (`--unknowns`, a batch line's `"unknowns"`).
fn start_from(
    solver: &mut TdcrSolver<'_>,
    collocation: bool,
    actuation: &Actuation,
    unknowns: &[f64],
    w: &Wrench,
) -> Result<()> {
    if collocation {
        bail!("unknowns apply to --method shooting");
    }
    let Actuation::Tensions(tensions) = actuation else {
        bail!("unknowns need tensions (not displacements)");
    };
    solver.set_unknowns(unknowns, tensions, w)?;
    Ok(())
}

fn table(name: &str, settings: &TdcrSettings, r: &TdcrSolveJson) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "robot        {name}");
    let method = match (settings.nodes, settings.magnus_order) {
        (Some(n), Some(o)) if settings.method == "collocation" => {
            format!("collocation n = {n}, Magnus order {o}; J/C pass")
        }
        _ => settings.method.to_string(),
    };
    let _ = writeln!(
        out,
        "settings     {} {}{}, jacobian {}",
        method,
        settings.integrator,
        settings
            .step
            .map(|h| format!(" step {h} m"))
            .or(settings.tolerance.map(|t| format!(" tolerance {t:e}")))
            .unwrap_or_default(),
        settings.jacobian
    );
    let _ = writeln!(out, "tensions     {:?} N", r.tensions);
    if let Some(d) = &r.displacement {
        let _ = writeln!(
            out,
            "displacement {:?} m, slack {:?}, length residual {:.2e} m",
            d.displacements, d.slack, d.length_residual
        );
    }
    r.solution.result_lines(&mut out, r.solve_seconds);
    if let Some(w) = &r.magnus_bound_warning {
        let _ = writeln!(
            out,
            "warning      Magnus step {} exceeds the convergence bound: ∫‖X‖ds = {:.3} > π",
            w.step, w.integral
        );
    }
    let [x, y, z] = r.solution.tip_position;
    let _ = writeln!(out, "tip          p = [{x:.9}, {y:.9}, {z:.9}] m");
    if let Some(l) = &r.tendon_lengths {
        let cells: Vec<String> = l.iter().map(|v| format!("{v:.6}")).collect();
        let _ = writeln!(out, "tendons      lengths [{}] m", cells.join(", "));
    }
    if let Some(s) = &r.solution.sensitivity {
        let _ = writeln!(out, "J^s (rows v, ω; columns τ₁…τ_m, per N)");
        for row in &s.tip_jacobian {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>11.4e}")).collect();
            let _ = writeln!(out, "  {}", cells.join(" "));
        }
    }
    out
}

/// One case line of `tdcr batch`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseLine {
    #[serde(default)]
    tensions: Option<Vec<f64>>,
    #[serde(default)]
    displacements: Option<Vec<f64>>,
    #[serde(default)]
    force: Option<Vec<f64>>,
    #[serde(default)]
    moment: Option<Vec<f64>>,
    #[serde(default)]
    reset: bool,
    #[serde(default)]
    unknowns: Option<Vec<f64>>,
}

/// `tdcr batch`: writes a line per case; returns the summary and the settings (JSON).
pub fn batch(args: &TdcrBatchArgs, out: &mut dyn Write) -> Result<(BatchSummary, String)> {
    let file = TdcrScenario::load(&args.robot)?;
    let (options, settings, method) = options(&args.solver)?;
    let settings_value = serde_json::to_value(&settings)?;
    let model = TdcrModel::new(file.robot.clone(), file.kind);
    let mut solver = TdcrSolver::new(&model, options)?;
    let mut coll = collocation_solver(&args.solver, &settings, &model, &file)?;
    let summary = run_batch(
        &args.cases,
        "cases",
        &settings_value,
        out,
        |line, case: CaseLine| {
            let w = line_load(&case.force, &case.moment, None, line)?;
            let actuation = match (&case.tensions, &case.displacements) {
                (Some(t), None) => {
                    file.robot
                        .check_tensions(t)
                        .map_err(|e| ErrorJson::input(ErrorKind::InvalidInput, line, e))?;
                    Actuation::Tensions(t.clone())
                }
                (None, Some(d)) => {
                    if d.len() != file.robot.tendon_count() || d.iter().any(|x| !x.is_finite()) {
                        return Err(ErrorJson::input(
                            ErrorKind::InvalidInput,
                            line,
                            format!(
                                "displacements must be {} finite values (m), got {d:?}",
                                file.robot.tendon_count()
                            ),
                        ));
                    }
                    Actuation::Displacements(d.clone())
                }
                _ => {
                    return Err(ErrorJson::input(
                        ErrorKind::Malformed,
                        line,
                        "a line has exactly one of \"tensions\" and \"displacements\"",
                    ));
                }
            };
            if case.reset {
                solver.reset();
                if let Some(c) = coll.as_mut() {
                    c.reset();
                }
            }
            if let Some(u) = &case.unknowns {
                start_from(&mut solver, coll.is_some(), &actuation, u, &w).map_err(|e| {
                    ErrorJson::input(ErrorKind::InvalidInput, line, format!("unknowns: {e:#}"))
                })?;
            }
            let start = Instant::now();
            let r = solve_one(&mut solver, coll.as_mut(), method, &actuation, &w, None).map_err(
                |e| {
                    solver.reset();
                    if let Some(c) = coll.as_mut() {
                        c.reset();
                    }
                    ErrorJson::solve(
                        ErrorKind::DidNotConverge,
                        line,
                        &e,
                        start.elapsed().as_secs_f64(),
                    )
                },
            )?;
            Ok(Solved {
                solve_seconds: r.solve_seconds,
                continued: r.solution.continuation_steps > 0,
                stable: r.solution.stability.stable,
                warning: r
                    .solution
                    .stability
                    .warning(&format!("tensions {:?}", r.tensions)),
                output: r,
            })
        },
    )?;
    Ok((summary, settings_value.to_string()))
}

/// `tdcr figure`: the backbone, disks and tendons in the x–z, y–z and x–y projections.
pub fn figure(args: &TdcrFigureArgs) -> Result<String> {
    use crate::plot::{self, Figure, Panel, Series, Style};
    let file = TdcrScenario::load(&args.robot)?;
    let w = load_of(&args.load, None, Wrench::zero())?;
    let actuation = Actuation::of(&args.actuation)?;
    let model = TdcrModel::new(file.robot.clone(), file.kind);
    let options = TdcrOptions {
        stability_check: false,
        ..TdcrOptions::default()
    };
    let mut solver = TdcrSolver::new(&model, options)?;
    let tensions = match &actuation {
        Actuation::Tensions(t) => {
            solver.solve(t, &w)?;
            t.clone()
        }
        Actuation::Displacements(d) => solver.solve_displacements(d, &w)?.tensions,
    };
    let length = file.robot.length();
    let at: Vec<f64> = (0..=200).map(|k| length * k as f64 / 200.0).collect();
    let shape = solver.shape(&tensions, &w, &at)?;
    let mut panels: Vec<Panel> = [
        ("x", "z", 0usize, 2usize),
        ("y", "z", 1, 2),
        ("x", "y", 0, 1),
    ]
    .iter()
    .map(|&(a, b, _, _)| Panel {
        title: format!("{}: {a}–{b}", file.name),
        x_label: format!("{a} (mm)"),
        y_label: format!("{b} (mm)"),
        equal_aspect: true,
        ..Panel::default()
    })
    .collect();
    for (panel, (a, b)) in panels.iter_mut().zip([(0usize, 2usize), (1, 2), (0, 1)]) {
        panel.series.push(Series {
            label: "backbone".into(),
            points: shape
                .samples
                .iter()
                .map(|x| {
                    let p = x.world_from_body.translation.vector;
                    (p[a] * 1e3, p[b] * 1e3)
                })
                .collect(),
            style: Style::Line,
            color: 8,
        });
        for i in 0..file.robot.tendon_count() {
            let points: Vec<(f64, f64)> = shape
                .samples
                .iter()
                .filter_map(|x| x.tendon_points[i].map(|p| (p[a] * 1e3, p[b] * 1e3)))
                .collect();
            panel.series.push(Series {
                label: format!("tendon {} ({:.2} N)", i + 1, tensions[i]),
                points,
                style: Style::Dashed,
                color: i % 8,
            });
        }
        panel.series.push(Series {
            label: "disks".into(),
            points: shape
                .disks
                .iter()
                .map(|x| {
                    let p = x.world_from_body.translation.vector;
                    (p[a] * 1e3, p[b] * 1e3)
                })
                .collect(),
            style: Style::Markers,
            color: 8,
        });
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let path = args.out.join(format!("tdcr-{}.svg", file.name));
    plot::write_svg(
        &Figure {
            panels,
            panel_size: (520, 520),
        },
        &path,
    )?;
    Ok(format!(
        "tensions {tensions:?} N; tip at {:?} m\nfigure: {}\n",
        shape
            .samples
            .last()
            .map(|x| arr(&x.world_from_body.translation.vector)),
        path.display()
    ))
}
