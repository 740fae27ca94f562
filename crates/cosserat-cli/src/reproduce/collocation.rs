//! The collocation paper (Orekhov & Simaan): Tables I–IV, Figs. 2, 4, 5 and a work–precision
//! diagram, each beside the paper's printed values where it has some.

use super::{Context, Experiment, Outcome, Paper, Table};
use crate::commands::bench::{NITINOL_ROD, REFERENCE_TOLERANCE, reference_settings};
use crate::plot::{self, Figure, Panel, Scale, Series, Style};
use crate::scenario::Scenario;
use crate::solvers::{self, Settings};
use crate::sweep::{self, SetRun};
use anyhow::{Result, bail};
use cosserat::Rod;
use cosserat::metrics::{PAPER_RAMP_STEPS, paper_load_set};
use cosserat::solver::collocation::{ChebyshevGrid, max_magnus_step_for_strain};
use std::fmt::Write as _;

/// The paper and its experiments.
pub const PAPER: Paper = Paper {
    name: "collocation",
    citation: "A. L. Orekhov, N. Simaan, \"Solving Cosserat rod models via collocation and the \
               Magnus expansion\", IROS 2020",
    experiments: &[
        Experiment {
            name: "table1",
            title: "Table I: largest Magnus step with guaranteed convergence vs rod radius (eq. 33)",
            run: table1,
        },
        Experiment {
            name: "table2",
            title: "Table II: largest step between collocation points, L = 200 mm",
            run: table2,
        },
        Experiment {
            name: "fig2",
            title: "Fig. 2: Chebyshev interpolation of sin(8s), n = 2 and n = 5",
            run: fig2,
        },
        Experiment {
            name: "fig4",
            title: "Fig. 4: elliptic, pure-moment and combined cases by both solvers",
            run: fig4,
        },
        Experiment {
            name: "tables3-4",
            title: "Tables III and IV: tip errors and solve rates on the 2,187-solve set",
            run: tables3_4,
        },
        Experiment {
            name: "fig5",
            title: "Fig. 5: a sample of the benchmark shapes",
            run: fig5,
        },
        Experiment {
            name: "work-precision",
            title: "Work–precision diagram: tip error vs time per solve, every method",
            run: work_precision,
        },
    ],
};

fn nitinol() -> Result<Rod> {
    Ok(Scenario::parse(NITINOL_ROD, "nitinol-rod")?.rod)
}

fn write_table(
    ctx: &Context,
    outcome: &mut Outcome,
    stem: &str,
    what: &str,
    table: &Table,
) -> Result<()> {
    outcome.write(ctx, &format!("{stem}.md"), what, &table.markdown())?;
    outcome.write(
        ctx,
        &format!("{stem}.csv"),
        &format!("{what} (CSV)"),
        &table.csv(),
    )?;
    outcome.summary += &table.text();
    Ok(())
}

/// Bending strain behind the paper's Table I: its text quotes 5 % for Nitinol (its numbers match
/// 5 %; its caption says 6 %).
const TABLE1_STRAIN: f64 = 0.05;

fn table1(ctx: &Context) -> Result<Outcome> {
    let paper = [
        (1.0, 50.0, 25.65),
        (2.0, 25.0, 51.29),
        (3.0, 16.67, 76.92),
        (4.0, 12.5, 102.54),
    ];
    let mut t = Table::new(&["r (mm)", "β (1/m)", "h_max (mm)", "paper h_max (mm)"]);
    for (r_mm, _, paper_h) in paper {
        let r = r_mm * 1e-3;
        let beta = TABLE1_STRAIN / r;
        let h = max_magnus_step_for_strain(TABLE1_STRAIN, r);
        t.row(vec![
            format!("{r_mm}"),
            format!("{beta:.2}"),
            format!("{:.2}", h * 1e3),
            format!("{paper_h:.2}"),
        ]);
    }
    let mut o = Outcome::default();
    write_table(
        ctx,
        &mut o,
        "table1",
        "Table I, ours beside the paper's",
        &t,
    )?;
    o.summary += "h_max = π / √(6β² + 1), β = ε / r with ε = 5 % (the paper's caption says 6 %, \
                  but its numbers and text use 5 %); the paper truncates where we round.\n";
    Ok(o)
}

fn table2(ctx: &Context) -> Result<Outcome> {
    let paper = [86.60, 58.78, 43.38, 34.20, 28.17];
    let mut t = Table::new(&["n", "largest step (mm)", "paper (mm)"]);
    for (i, n) in [2usize, 4, 6, 8, 10].into_iter().enumerate() {
        let grid = ChebyshevGrid::new(n, 0.2);
        t.row(vec![
            n.to_string(),
            format!("{:.2}", grid.max_step() * 1e3),
            format!("{:.2}", paper[i]),
        ]);
    }
    let mut o = Outcome::default();
    write_table(
        ctx,
        &mut o,
        "table2",
        "Table II, ours beside the paper's",
        &t,
    )?;
    o.summary += "Steps run 0 → c₀ → … → cₙ → L over the zeros of T_{n+1} mapped to [0, L].\n";
    Ok(o)
}

fn fig2(ctx: &Context) -> Result<Outcome> {
    // The paper does not give the interval; we use s ∈ [0, 1] m (a curvature in 1/m).
    let f = |s: f64| (8.0 * s).sin();
    let fine: Vec<f64> = (0..=400).map(|i| i as f64 / 400.0).collect();
    let mut panel = Panel {
        title: "Chebyshev interpolation of u(s) = sin(8s)".into(),
        x_label: "s (m)".into(),
        y_label: "u(s) (1/m)".into(),
        ..Panel::default()
    };
    panel.series.push(Series {
        label: "sin(8s)".into(),
        points: fine.iter().map(|&s| (s, f(s))).collect(),
        style: Style::Line,
        color: 0,
    });
    let mut o = Outcome::default();
    for (k, n) in [2usize, 5].into_iter().enumerate() {
        let grid = ChebyshevGrid::new(n, 1.0);
        let values: Vec<f64> = grid.nodes().iter().map(|&s| f(s)).collect();
        let max_err = fine
            .iter()
            .map(|&s| (grid.interpolate(&values, s) - f(s)).abs())
            .fold(0.0, f64::max);
        writeln!(
            o.summary,
            "n = {n}: max interpolation error {max_err:.3} on [0, 1]"
        )?;
        panel.series.push(Series {
            label: format!("n = {n} interpolant"),
            points: fine
                .iter()
                .map(|&s| (s, grid.interpolate(&values, s)))
                .collect(),
            style: Style::Dashed,
            color: 1 + k,
        });
        panel.series.push(Series {
            label: format!("n = {n} nodes"),
            points: grid
                .nodes()
                .iter()
                .zip(&values)
                .map(|(&s, &v)| (s, v))
                .collect(),
            style: Style::Markers,
            color: 1 + k,
        });
    }
    plot::write_svg(
        &Figure {
            panels: vec![panel],
            panel_size: (640, 440),
        },
        &ctx.out.join("fig2-chebyshev.svg"),
    )?;
    o.record(
        "fig2-chebyshev.svg",
        "Fig. 2: sin(8s) and its Chebyshev interpolants",
    );
    o.summary +=
        "Interval s ∈ [0, 1] (the paper does not state it); nodes are the zeros of T_{n+1}.\n";
    Ok(o)
}

fn fig4(ctx: &Context) -> Result<Outcome> {
    let mut o = Outcome {
        summary: crate::commands::demo::fig4(&ctx.out.join("fig4-shapes.svg"))?,
        ..Outcome::default()
    };
    o.record(
        "fig4-shapes.svg",
        "Fig. 4: shapes by both solvers and the references",
    );
    o.write(
        ctx,
        "fig4-table.txt",
        "Fig. 4 comparison table",
        &o.summary.clone(),
    )?;
    Ok(o)
}

/// The paper's Tables III (order 4) and IV (order 6): per n, mean/max e_p (%), mean/max e_r (°),
/// speed (Hz).
const PAPER_TABLE3: [(usize, [f64; 5]); 5] = [
    (2, [2.97, 28.0, 4.28, 36.3, 179.6]),
    (4, [0.141, 2.15, 0.235, 3.78, 112.1]),
    (6, [0.00573, 0.147, 0.00889, 0.183, 71.6]),
    (8, [0.00122, 0.0173, 0.00453, 0.0571, 46.3]),
    (10, [5.46e-4, 0.00707, 0.00448, 0.0543, 33.1]),
];
const PAPER_TABLE4: [(usize, [f64; 5]); 5] = [
    (2, [3.00, 28.1, 4.29, 36.5, 176.8]),
    (4, [0.140, 2.26, 0.234, 3.79, 106.2]),
    (6, [0.00467, 0.115, 0.00889, 0.193, 68.8]),
    (8, [1.95e-4, 0.00493, 0.00450, 0.0553, 42.5]),
    (10, [2.66e-5, 0.00140, 0.00448, 0.0542, 32.4]),
];
/// The paper's shooting rate (MATLAB, finite-difference gradients).
const PAPER_SHOOTING_HZ: f64 = 17.6;

fn reference_run(ctx: &Context, rod: &Rod) -> Result<SetRun> {
    let set = paper_load_set();
    let settings = reference_settings();
    let bar = sweep::progress(set.len() as u64, &format!("reference: {settings}"));
    let run = sweep::run_set(&settings, rod, &set, PAPER_RAMP_STEPS, &ctx.pool, &bar)?;
    bar.finish_and_clear();
    if run.failures > 0 {
        bail!(
            "the reference ({settings}) failed on {} of the solves",
            run.failures
        );
    }
    Ok(run)
}

fn measure(ctx: &Context, rod: &Rod, settings: &Settings) -> Result<SetRun> {
    let set = paper_load_set();
    let bar = sweep::progress(set.len() as u64, &settings.to_string());
    let run = sweep::run_set(settings, rod, &set, PAPER_RAMP_STEPS, &ctx.pool, &bar)?;
    bar.finish_and_clear();
    Ok(run)
}

fn tables3_4(ctx: &Context) -> Result<Outcome> {
    let rod = nitinol()?;
    let reference = reference_run(ctx, &rod)?;
    let mut o = Outcome::default();
    let mut csv = Table::new(&[
        "magnus_order",
        "n",
        "omitted_equation",
        "mean_ep_percent",
        "max_ep_percent",
        "mean_er_deg",
        "max_er_deg",
        "solves_per_second",
        "mean_iterations",
        "failures",
        "paper_mean_ep_percent",
        "paper_max_ep_percent",
        "paper_mean_er_deg",
        "paper_max_er_deg",
        "paper_hz",
    ]);
    for (order, paper, name) in [(4, PAPER_TABLE3, "table3"), (6, PAPER_TABLE4, "table4")] {
        let mut t = Table::new(&[
            "n",
            "mean e_p (%)",
            "paper",
            "max e_p (%)",
            "paper",
            "mean e_r (°)",
            "paper",
            "max e_r (°)",
            "paper",
            "solves/s",
            "paper (Hz)",
            "iter",
            "default: mean e_p (%)",
            "max e_p (%)",
            "mean e_r (°)",
            "solves/s",
        ]);
        for (n, p) in paper {
            let run = measure(ctx, &rod, &Settings::paper_collocation(n, order))?;
            let (ep, ep_max, er, er_max) = sweep::errors(&run, &reference, rod.length());
            let ours = measure(ctx, &rod, &Settings::collocation(n, order))?;
            let (oep, oep_max, oer, oer_max) = sweep::errors(&ours, &reference, rod.length());
            t.row(vec![
                n.to_string(),
                format!("{ep:.3e}"),
                format!("{}", p[0]),
                format!("{ep_max:.3e}"),
                format!("{}", p[1]),
                format!("{er:.3e}"),
                format!("{}", p[2]),
                format!("{er_max:.3e}"),
                format!("{}", p[3]),
                format!("{:.0}", run.rate()),
                format!("{}", p[4]),
                format!("{:.2}", run.mean_iterations()),
                format!("{oep:.3e}"),
                format!("{oep_max:.3e}"),
                format!("{oer:.3e}"),
                format!("{:.0}", ours.rate()),
            ]);
            for (scheme, r, (a, b, c, d)) in [
                ("nearest-tip", &run, (ep, ep_max, er, er_max)),
                ("nearest-base", &ours, (oep, oep_max, oer, oer_max)),
            ] {
                csv.row(vec![
                    order.to_string(),
                    n.to_string(),
                    scheme.to_string(),
                    format!("{a:e}"),
                    format!("{b:e}"),
                    format!("{c:e}"),
                    format!("{d:e}"),
                    format!("{:.1}", r.rate()),
                    format!("{:.3}", r.mean_iterations()),
                    r.failures.to_string(),
                    p[0].to_string(),
                    p[1].to_string(),
                    p[2].to_string(),
                    p[3].to_string(),
                    p[4].to_string(),
                ]);
                if r.failures > 0 {
                    writeln!(
                        o.summary,
                        "order {order}, n = {n}, {scheme}: {} solves failed",
                        r.failures
                    )?;
                }
            }
        }
        writeln!(
            o.summary,
            "{} ({}th-order Magnus):",
            if order == 4 { "Table III" } else { "Table IV" },
            order
        )?;
        o.summary += &t.text();
        o.write(
            ctx,
            &format!("{name}.md"),
            &format!("{}th-order Magnus, ours beside the paper's", order),
            &t.markdown(),
        )?;
    }
    let shooting = Settings::Shooting {
        integrator: "dp45",
        steps: None,
        step: None,
        tolerance: Some(solvers::DEFAULT_DP45_TOLERANCE),
    };
    let run = measure(ctx, &rod, &shooting)?;
    let (ep, ep_max, er, er_max) = sweep::errors(&run, &reference, rod.length());
    writeln!(
        o.summary,
        "shooting ({shooting}): {:.0} solves/s (paper: {PAPER_SHOOTING_HZ} Hz), mean e_p {ep:.2e} %, \
         max e_p {ep_max:.2e} %, mean e_r {er:.2e}°, max e_r {er_max:.2e}°, {:.2} iterations/solve",
        run.rate(),
        run.mean_iterations()
    )?;
    writeln!(
        o.summary,
        "Columns 2–12 use the paper's eq. 13 as printed (the curvature equation at the node \
         nearest the tip left out); the last four use our default, which leaves out the one \
         nearest the base instead. Errors against shooting with Dormand–Prince at tolerance \
         {REFERENCE_TOLERANCE:e}; the paper's reference was MATLAB ode45 + fsolve at 1e-9. Rates \
         are solves per second of solver time on one thread (each solve timed on the worker \
         thread that ran it; other workers may share the machine)."
    )?;
    o.write(
        ctx,
        "tables3-4.csv",
        "Tables III and IV with the paper's values (CSV)",
        &csv.csv(),
    )?;
    Ok(o)
}

fn fig5(ctx: &Context) -> Result<Outcome> {
    let rod = nitinol()?;
    let set = paper_load_set();
    let settings = Settings::collocation(10, 6);
    let mut solver = solvers::build(&settings, &rod)?;
    let arc: Vec<f64> = (0..=40).map(|i| rod.length() * i as f64 / 40.0).collect();
    let mut xz = Panel {
        title: "x–z projection".into(),
        x_label: "x (mm)".into(),
        y_label: "z (mm)".into(),
        equal_aspect: true,
        ..Panel::default()
    };
    let mut yz = Panel {
        title: "y–z projection".into(),
        x_label: "y (mm)".into(),
        y_label: "z (mm)".into(),
        equal_aspect: true,
        ..Panel::default()
    };
    // Every 13th wrench of the set (56 shapes), each reached by the paper's ramp.
    let mut shown = 0;
    for (i, w) in set.iter().enumerate().step_by(13) {
        let run = sweep::run_sequence(solver.as_mut(), None, w, PAPER_RAMP_STEPS);
        if run.failures > 0 {
            continue;
        }
        let pts: Vec<_> = solver
            .samples(&arc)?
            .iter()
            .map(|x| x.world_from_body.translation.vector * 1e3)
            .collect();
        for (panel, pick) in [(&mut xz, 0usize), (&mut yz, 1)] {
            panel.series.push(Series {
                label: String::new(),
                points: pts.iter().map(|p| (p[pick], p.z)).collect(),
                style: Style::Line,
                color: i,
            });
        }
        shown += 1;
    }
    plot::write_svg(
        &Figure {
            panels: vec![xz, yz],
            panel_size: (520, 520),
        },
        &ctx.out.join("fig5-shapes.svg"),
    )?;
    let mut o = Outcome::default();
    o.record(
        "fig5-shapes.svg",
        "Fig. 5: a sample of the 729 final shapes (collocation n = 10, order 6)",
    );
    writeln!(
        o.summary,
        "{shown} of the 729 final shapes drawn (every 13th wrench)"
    )?;
    Ok(o)
}

/// The configurations of the work–precision study, by family.
fn work_precision_families() -> Vec<(String, Vec<Settings>)> {
    let mut families = Vec::new();
    for order in [4, 6] {
        families.push((
            format!("collocation, Magnus order {order}"),
            (2..=16)
                .step_by(2)
                .map(|n| Settings::collocation(n, order))
                .collect(),
        ));
    }
    for (label, integrator) in [("shooting RK4", "rk4"), ("shooting AB4", "ab4")] {
        families.push((
            label.to_string(),
            [4usize, 8, 16, 32, 64, 128, 256]
                .into_iter()
                .map(|steps| Settings::Shooting {
                    integrator,
                    steps: Some(steps),
                    step: None,
                    tolerance: None,
                })
                .collect(),
        ));
    }
    families.push((
        "shooting DP45".to_string(),
        [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]
            .into_iter()
            .map(|tolerance| Settings::Shooting {
                integrator: "dp45",
                steps: None,
                step: None,
                tolerance: Some(tolerance),
            })
            .collect(),
    ));
    families
}

fn work_precision(ctx: &Context) -> Result<Outcome> {
    let rod = nitinol()?;
    let reference = reference_run(ctx, &rod)?;
    let mut t = Table::new(&[
        "method",
        "settings",
        "µs/solve",
        "mean e_p (%)",
        "max e_p (%)",
        "mean e_r (°)",
        "iter",
        "failures",
    ]);
    let mut error_panel = Panel {
        title: "work–precision, 2,187-solve set".into(),
        x_label: "mean solver time per solve (µs, 1 thread)".into(),
        y_label: "mean tip position error e_p (% of L)".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        legend_right: true,
        ..Panel::default()
    };
    for (k, (family, list)) in work_precision_families().into_iter().enumerate() {
        let mut points = Vec::new();
        for settings in &list {
            let run = measure(ctx, &rod, settings)?;
            let (ep, ep_max, er, _) = sweep::errors(&run, &reference, rod.length());
            let micros = 1e6 / run.rate();
            t.row(vec![
                family.clone(),
                settings.to_string(),
                format!("{micros:.1}"),
                format!("{ep:.3e}"),
                format!("{ep_max:.3e}"),
                format!("{er:.3e}"),
                format!("{:.2}", run.mean_iterations()),
                run.failures.to_string(),
            ]);
            if run.failures == 0 {
                points.push((micros, ep));
            }
        }
        error_panel.series.push(Series {
            label: family.clone(),
            points: points.clone(),
            style: Style::Line,
            color: k,
        });
        error_panel.series.push(Series {
            label: String::new(),
            points,
            style: Style::Markers,
            color: k,
        });
    }
    plot::write_svg(
        &Figure {
            panels: vec![error_panel],
            panel_size: (760, 560),
        },
        &ctx.out.join("work-precision.svg"),
    )?;
    let mut o = Outcome::default();
    write_table(ctx, &mut o, "work-precision", "work–precision data", &t)?;
    o.record("work-precision.svg", "work–precision diagram (log–log)");
    writeln!(
        o.summary,
        "Errors against shooting DP45 at tolerance {REFERENCE_TOLERANCE:e}; errors at or below \
         ~1e-10 % are the reference's own level. Failed configurations are left out of the figure."
    )?;
    Ok(o)
}
