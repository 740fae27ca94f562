//! `cosserat ctr servo`: the Jacobian paper's resolved-rate servo study (Fig. 3): a "V" traced by
//! the tip, unloaded and under a constant tip force, with figures and a CSV of the tracking.

use super::ctr::integration_options;
use crate::robot::RobotScenario;
use anyhow::{Context, Result, bail};
use cosserat::Wrench;
use cosserat::ctr::{CtrModel, CtrSolver};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::time::Instant;

/// The servo study's tip load: 0.4 N along −z (the Jacobian paper's Fig. 3).
const SERVO_LOAD: [f64; 3] = [0.0, 0.0, -0.4];

/// `ctr servo`: resolved-rate servoing along a "V", once unloaded and once under a constant
/// 0.4 N tip force along −z, with figures of the tube shapes and a CSV of the tracking.
pub fn servo(args: &crate::args::CtrServoArgs) -> Result<String> {
    use crate::plot::{self, Figure, Panel, Series, Style};
    use cosserat::ctr::servo::{ServoOptions, VPath, servo_v};
    if args.path != "v" {
        bail!(
            "--path {:?}: the only path is \"v\" (the outline of a letter V)",
            args.path
        );
    }
    let robot = RobotScenario::load(&args.robot)?;
    let n = robot.robot.tube_count();
    let q0 = match &args.q {
        Some(q) => q.clone(),
        None if n == 3 => cosserat::ctr::servo::home_configuration().to_vec(),
        None => bail!("--q is required for a robot of {n} tubes"),
    };
    robot.robot.validate_configuration(&q0)?;
    let size = args.size;
    if !(size.is_finite() && size > 0.0 && size <= 0.2) {
        bail!("--size must be finite, > 0 and at most 0.2 m, got {size}");
    }
    let model = CtrModel::new(robot.robot.clone());
    let (options, settings) = integration_options(&args.integration)?;
    let mut solver = CtrSolver::new(&model, options)?;
    // The V: `size` wide and tall in the world x–z plane, its top-left corner `size/2` to −x of
    // the unloaded tip at q0 (so the robot starts at the middle of the first stroke's top).
    let start = solver
        .solve(&q0, &Wrench::zero())?
        .world_from_tip
        .translation
        .vector;
    let path = VPath::new(
        start - Vector3::x() * (size / 2.0),
        size,
        size,
        Vector3::x(),
        Vector3::z(),
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut text = String::new();
    let c = path.corners();
    writeln!(
        text,
        "V: {:.0} mm × {:.0} mm in the world x–z plane, corners (mm) {:?}, {:?}, {:?}",
        size * 1e3,
        size * 1e3,
        (c[0] * 1e3).as_slice(),
        (c[1] * 1e3).as_slice(),
        (c[2] * 1e3).as_slice()
    )?;
    writeln!(
        text,
        "robot {}: start q = {q0:?}; {}, Newton ≤ {} iterations, J by derivative propagation",
        robot.name,
        settings.integrator_description(),
        settings.max_iterations
    )?;
    let mut csv = String::from(
        "case,step,on_path,commanded_x,commanded_y,commanded_z,achieved_x,achieved_y,achieved_z,error_m,stable",
    );
    for i in 0..n {
        csv += &format!(",alpha{}", i + 1);
    }
    for i in 0..n {
        csv += &format!(",beta{}", i + 1);
    }
    csv.push('\n');
    let mut worst: f64 = 0.0;
    for (case, force) in [("unloaded", [0.0; 3]), ("loaded", SERVO_LOAD)] {
        let w = Wrench::new(Vector3::from(force), Vector3::zeros());
        solver.reset();
        let t = Instant::now();
        let r = servo_v(&mut solver, &q0, &w, &path, &ServoOptions::default())?;
        let seconds = t.elapsed().as_secs_f64();
        worst = worst.max(r.max_error);
        writeln!(
            text,
            "{case:>9} (tip force {force:?} N): {} waypoints, max tip error {:.4} mm, RMS {:.4} mm, \
             corners {:.4} / {:.4} / {:.4} mm, every step stable: {}, {seconds:.2} s",
            r.steps.len(),
            r.max_error * 1e3,
            r.rms_error * 1e3,
            r.corner_errors[0] * 1e3,
            r.corner_errors[1] * 1e3,
            r.corner_errors[2] * 1e3,
            r.all_stable
        )?;
        for (k, step) in r.steps.iter().enumerate() {
            let stable = match step.stable {
                Some(true) => "true",
                Some(false) => "false",
                None => "",
            };
            csv += &format!(
                "{case},{k},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{stable}",
                step.on_path,
                step.commanded.x,
                step.commanded.y,
                step.commanded.z,
                step.achieved.x,
                step.achieved.y,
                step.achieved.z,
                step.error
            );
            for v in &step.q {
                csv += &format!(",{v:e}");
            }
            csv.push('\n');
        }
        // Figure: the tubes at a few steps (inner red, middle blue, outer black, as in the
        // paper's Figs. 2–3), the commanded V and the achieved tip path, in two projections.
        let mut panels = [
            Panel {
                title: format!("{case}: x–z (the plane of the V)"),
                x_label: "x (mm)".into(),
                y_label: "z (mm)".into(),
                equal_aspect: true,
                ..Panel::default()
            },
            Panel {
                title: format!("{case}: y–z"),
                x_label: "y (mm)".into(),
                y_label: "z (mm)".into(),
                equal_aspect: true,
                ..Panel::default()
            },
        ];
        let shown: Vec<usize> = {
            let m = r.steps.len();
            let count = 6.min(m);
            (0..count)
                .map(|i| i * (m - 1) / (count - 1).max(1))
                .collect()
        };
        for (pi, (a, b)) in [(0usize, 2usize), (1, 2)].into_iter().enumerate() {
            for &k in &shown {
                let step = &r.steps[k];
                // Tube i is drawn from the previous tube's tip to its own: outer (black), middle
                // (blue), inner (red).
                let mut ends: Vec<f64> = step.tube_ends.clone();
                ends.sort_by(f64::total_cmp);
                let mut from = 0.0;
                for (j, &to) in ends.iter().enumerate() {
                    // From the last sample at or before `from` to the first at or after `to`,
                    // so consecutive tubes join.
                    let sl = &step.arc_lengths;
                    let i0 = sl.iter().rposition(|&s| s <= from + 1e-12).unwrap_or(0);
                    let i1 = sl
                        .iter()
                        .position(|&s| s >= to - 1e-12)
                        .unwrap_or(sl.len().saturating_sub(1));
                    let pts: Vec<(f64, f64)> = step.backbone[i0..=i1.max(i0)]
                        .iter()
                        .map(|p| (p[a] * 1e3, p[b] * 1e3))
                        .collect();
                    let color = match ends.len() - 1 - j {
                        0 => 1, // innermost: red
                        1 => 0, // middle: blue
                        _ => 8, // outer: black
                    };
                    panels[pi].series.push(Series {
                        label: if k == shown[0] {
                            ["inner tube", "middle tube", "outer tube"]
                                .get(ends.len() - 1 - j)
                                .map(|s| s.to_string())
                                .unwrap_or_default()
                        } else {
                            String::new()
                        },
                        points: pts,
                        style: Style::Line,
                        color,
                    });
                    from = to;
                }
            }
            let v: Vec<(f64, f64)> = c.iter().map(|p| (p[a] * 1e3, p[b] * 1e3)).collect();
            panels[pi].series.push(Series {
                label: "commanded V".into(),
                points: v,
                style: Style::Dashed,
                color: 2,
            });
            panels[pi].series.push(Series {
                label: "achieved tip".into(),
                points: r
                    .steps
                    .iter()
                    .map(|s| (s.achieved[a] * 1e3, s.achieved[b] * 1e3))
                    .collect(),
                style: Style::Line,
                color: 4,
            });
        }
        let file = args.out.join(format!("servo-{case}.svg"));
        plot::write_svg(
            &Figure {
                panels: panels.into(),
                panel_size: (560, 560),
            },
            &file,
        )?;
        writeln!(text, "figure: {}", file.display())?;
    }
    let csv_path = args.out.join("servo.csv");
    std::fs::write(&csv_path, csv)
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    writeln!(
        text,
        "tracking: {} (commanded vs achieved tip, q, stability per waypoint)",
        csv_path.display()
    )?;
    writeln!(
        text,
        "worst tip error over both runs: {:.4} mm",
        worst * 1e3
    )?;
    Ok(text)
}
