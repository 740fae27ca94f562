//! `cosserat demo`: the collocation paper's Fig. 4 on its rod (`scenarios/nitinol-rod.toml`) —
//! (a) tip forces from the elliptic-integral solution at tip angles 20°, 50°, 80°, (b) pure tip
//! moments (constant curvature, closed form), (c) combined forces and moments — each solved by
//! collocation (n = 10, 6th-order Magnus, as in the paper) and by shooting (Dormand–Prince at the
//! default tolerance), compared with each other and with the analytic solution where there is one.

use crate::args::DemoArgs;
use crate::commands::bench::NITINOL_ROD;
use crate::plot::{Figure, Panel, Series, Style};
use crate::scenario::Scenario;
use crate::solvers::{self, Settings};
use anyhow::{Context, Result};
use cosserat::reference::cantilever::{ElasticaCantilever, force_angle};
use cosserat::reference::pure_moment::PureMomentRod;
use cosserat::{Rod, RodSolver, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Samples per shape in the figure.
const SHAPE_SAMPLES: usize = 61;

/// Which panel of Fig. 4 a case belongs to.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Group {
    Force,
    Moment,
    Combined,
}

/// One load case with its analytic reference, if any.
struct Case {
    name: String,
    group: Group,
    load: Wrench,
    /// Reference tip position (m) and, for pure moments, the reference shape.
    reference_tip: Option<Vector3<f64>>,
    reference_shape: Option<Vec<Vector3<f64>>>,
}

/// A solved case.
struct Solved {
    tip: IsometryMatrix3<f64>,
    shape: Vec<Vector3<f64>>,
    iterations: usize,
    micros: f64,
}

fn cases(rod: &Rod) -> Result<Vec<Case>> {
    let length = rod.length();
    let ei = rod.stiffness().x;
    let mut list = Vec::new();
    let elastica = ElasticaCantilever::from_rod(rod)?;
    // f_z / f_y = 0.1, as in the paper's three cases.
    let phi = force_angle(1.0, 0.1)?;
    for degrees in [20.0_f64, 50.0, 80.0] {
        let solution = elastica.with_tip_angle(degrees.to_radians(), phi)?;
        list.push(Case {
            name: format!("elliptic {degrees:.0}°"),
            group: Group::Force,
            load: Wrench::new(solution.force(), Vector3::zeros()),
            reference_tip: Some(solution.tip_position()),
            reference_shape: None,
        });
    }
    // Pure moments about −x bend the rod toward +y; tip rotations of 45°, 90° and 180°.
    for degrees in [45.0_f64, 90.0, 180.0] {
        let moment = Vector3::new(-degrees.to_radians() * ei / length, 0.0, 0.0);
        let exact = PureMomentRod::from_rod(rod, moment)?;
        let shape = (0..SHAPE_SAMPLES)
            .map(|i| {
                let s = length * i as f64 / (SHAPE_SAMPLES - 1) as f64;
                exact.world_from_body(s).map(|t| t.translation.vector)
            })
            .collect::<Result<Vec<_>, _>>()?;
        list.push(Case {
            name: format!("moment {degrees:.0}°"),
            group: Group::Moment,
            load: Wrench::new(Vector3::zeros(), moment),
            reference_tip: shape.last().copied(),
            reference_shape: Some(shape),
        });
    }
    for (name, force, moment) in [
        ("combined planar", [0.0, 2.0, 0.0], [0.15, 0.0, 0.0]),
        ("combined spatial", [0.5, 1.0, -0.5], [0.0, 0.1, 0.05]),
    ] {
        list.push(Case {
            name: name.into(),
            group: Group::Combined,
            load: Wrench::new(Vector3::from(force), Vector3::from(moment)),
            reference_tip: None,
            reference_shape: None,
        });
    }
    Ok(list)
}

fn solve(solver: &mut dyn RodSolver, case: &Case) -> Result<Solved> {
    let start = Instant::now();
    let stats = solver
        .solve_from_straight(&case.load)
        .with_context(|| format!("{} ({})", case.name, solver.name()))?;
    let micros = start.elapsed().as_secs_f64() * 1e6;
    let length = solver.rod().length();
    let arc: Vec<f64> = (0..SHAPE_SAMPLES)
        .map(|i| length * i as f64 / (SHAPE_SAMPLES - 1) as f64)
        .collect();
    let shape = solver
        .samples(&arc)?
        .iter()
        .map(|x| x.world_from_body.translation.vector)
        .collect();
    Ok(Solved {
        tip: solver.world_from_tip(),
        shape,
        iterations: stats.iterations,
        micros,
    })
}

fn yz_mm(points: &[Vector3<f64>]) -> Vec<(f64, f64)> {
    points.iter().map(|p| (p.y * 1e3, p.z * 1e3)).collect()
}

/// Runs the demo; returns the text to print.
pub fn run(args: &DemoArgs) -> Result<String> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let path = args.out.join("fig4-shapes.svg");
    let mut text = fig4(&path)?;
    writeln!(text, "figure: {}", path.display())?;
    Ok(text)
}

/// Solves the Fig. 4 cases, writes their figure to `path`, and returns the comparison table.
pub fn fig4(path: &Path) -> Result<String> {
    let scenario = Scenario::parse(NITINOL_ROD, "nitinol-rod")?;
    let rod = &scenario.rod;
    let length = rod.length();
    let collocation_settings = Settings::collocation(10, 6);
    let shooting_settings = Settings::Shooting {
        integrator: "dp45",
        steps: None,
        step: None,
        tolerance: Some(solvers::DEFAULT_DP45_TOLERANCE),
    };
    let mut collocation = solvers::build(&collocation_settings, rod)?;
    let mut shooting = solvers::build(&shooting_settings, rod)?;

    let mut text = String::new();
    writeln!(
        text,
        "Collocation paper, Fig. 4: {} (L = {} mm, EI = {:.5} N·m²)",
        scenario.name,
        length * 1e3,
        rod.stiffness().x
    )?;
    writeln!(text, "  collocation: {collocation_settings}")?;
    writeln!(text, "  shooting:    {shooting_settings}")?;
    writeln!(
        text,
        "  errors are tip-position distances in % of L (e_p) and tip-rotation angles (e_r)\n"
    )?;
    writeln!(
        text,
        "{:<17} {:>22} {:>26} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "case",
        "tip force (N)",
        "tip moment (N·m)",
        "coll−ref",
        "shoot−ref",
        "coll−shoot",
        "e_r (°)",
        "iter c/s",
        "µs c/s"
    )?;
    writeln!(
        text,
        "{:<17} {:>22} {:>26} {:>10} {:>10} {:>10} {:>10}",
        "", "", "", "e_p (%)", "e_p (%)", "e_p (%)", "coll−shoot"
    )?;

    let mut panels = [
        panel("(a) tip forces (elliptic integrals)"),
        panel("(b) tip moments (constant curvature)"),
        panel("(c) combined forces and moments"),
    ];
    for (index, case) in cases(rod)?.iter().enumerate() {
        let c = solve(collocation.as_mut(), case)?;
        let s = solve(shooting.as_mut(), case)?;
        let ep = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).norm() / length * 100.0;
        let fmt_ref = |tip: &IsometryMatrix3<f64>| {
            case.reference_tip
                .map(|r| format!("{:.2e}", ep(&tip.translation.vector, &r)))
                .unwrap_or_else(|| "—".into())
        };
        let (_, er) = cosserat::metrics::pose_errors(&c.tip, &s.tip, length);
        let f = case.load.force;
        let l = case.load.moment;
        writeln!(
            text,
            "{:<17} {:>22} {:>26} {:>10} {:>10} {:>10.2e} {:>10.2e} {:>9} {:>9}",
            case.name,
            format!("[{:.3}, {:.3}, {:.3}]", f.x, f.y, f.z),
            format!("[{:.4}, {:.4}, {:.4}]", l.x, l.y, l.z),
            fmt_ref(&c.tip),
            fmt_ref(&s.tip),
            ep(&c.tip.translation.vector, &s.tip.translation.vector),
            er,
            format!("{}/{}", c.iterations, s.iterations),
            format!("{:.0}/{:.0}", c.micros, s.micros),
        )?;

        let p = &mut panels[match case.group {
            Group::Force => 0,
            Group::Moment => 1,
            Group::Combined => 2,
        }];
        let color = index % 3;
        p.series.push(Series {
            label: format!("{} shooting", case.name),
            points: yz_mm(&s.shape),
            style: Style::Line,
            color,
        });
        p.series.push(Series {
            label: format!("{} collocation", case.name),
            points: yz_mm(&c.shape),
            style: Style::Dashed,
            color: color + 3,
        });
        if let Some(shape) = &case.reference_shape {
            p.series.push(Series {
                label: "closed form".into(),
                points: yz_mm(shape).into_iter().step_by(6).collect(),
                style: Style::Markers,
                color: 7,
            });
        } else if let Some(tip) = case.reference_tip {
            p.series.push(Series {
                label: "elliptic-integral tip".into(),
                points: yz_mm(&[tip]),
                style: Style::Markers,
                color: 7,
            });
        }
    }
    // One legend entry for the reference markers per panel.
    for p in &mut panels {
        let mut seen = false;
        for s in &mut p.series {
            if s.style == Style::Markers {
                if seen {
                    s.label.clear();
                }
                seen = true;
            }
        }
    }
    crate::plot::write_svg(
        &Figure {
            panels: panels.into(),
            panel_size: (520, 560),
        },
        path,
    )?;
    writeln!(
        text,
        "\nreference: elliptic integrals (a), closed-form constant curvature (b); (c) has none,\n\
         so coll−shoot is the check there. Shapes are projected onto the world y–z plane."
    )?;
    Ok(text)
}

fn panel(title: &str) -> Panel {
    Panel {
        title: title.into(),
        x_label: "y (mm)".into(),
        y_label: "z (mm)".into(),
        equal_aspect: true,
        ..Panel::default()
    }
}
