//! End-to-end tests of `cosserat tdcr`: the benchmark robot file, solve (tensions and
//! displacements), batch with the shared error model, the figure.

mod common;

use common::{matrix, run, scratch, stdout_json as json};
use std::path::Path;

fn robot() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/tdcr-two-segment.toml")
        .to_string_lossy()
        .into_owned()
}

#[test]
fn solve_reports_shape_tendons_jacobian_and_reproduces_from_its_settings() {
    let r = robot();
    let out = json(&run(&[
        "tdcr",
        "solve",
        &r,
        "--tensions",
        "0,0,0,3,1,0",
        "--force",
        "0.2,0,0",
        "--at",
        "0.1,0.4",
    ]));
    assert_eq!(out["converged"], true);
    assert_eq!(out["robot"], "tdcr-two-segment");
    let j = matrix(&out["tip_jacobian"], 6, 6);
    matrix(&out["tip_compliance"], 6, 6);
    matrix(&out["tip_position_jacobian"], 3, 6);
    assert!(j.iter().flatten().any(|v| v.abs() > 1e-3));
    assert_eq!(out["disks"].as_array().unwrap().len(), 20);
    assert_eq!(out["tendon_lengths"].as_array().unwrap().len(), 6);
    let samples = out["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 2);
    // At the tip (s = 0.4) the sample is the tip; tendons 1–3 end at 0.2 m.
    for k in 0..3 {
        let (a, b) = (
            samples[1]["position"][k].as_f64().unwrap(),
            out["tip_position"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
    assert!(samples[1]["tendon_points"][0].is_null());
    assert!(!samples[1]["tendon_points"][3].is_null());
    assert_eq!(out["force"], serde_json::json!([0.2, 0.0, 0.0]));
    // The settings, passed back as flags, reproduce the run.
    let flags = common::settings_as_flags(&out["settings"]);
    let mut again = vec![
        "tdcr",
        "solve",
        &r,
        "--tensions",
        "0,0,0,3,1,0",
        "--force",
        "0.2,0,0",
        "--at",
        "0.1,0.4",
    ];
    again.extend(flags.iter().map(String::as_str));
    let second = json(&run(&again));
    assert_eq!(out["tip_position"], second["tip_position"], "{flags:?}");
    assert_eq!(out["settings"], second["settings"]);
}

#[test]
fn displacements_pull_and_slacken_tendons() {
    let out = json(&run(&[
        "tdcr",
        "solve",
        &robot(),
        "--displacements",
        "1e-3,-1e-3,-1e-3,0,-1e-3,-1e-3",
        "--jacobian",
        "none",
    ]));
    let tensions: Vec<f64> = out["tensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let slack: Vec<bool> = out["slack"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_bool().unwrap())
        .collect();
    assert!(tensions[0] > 0.0 && !slack[0], "{out}");
    for i in 0..6 {
        assert_eq!(slack[i], tensions[i] == 0.0, "tendon {}: {out}", i + 1);
    }
    assert!(out["length_residual"].as_f64().unwrap() < 1e-9);
}

#[test]
fn batch_uses_the_shared_error_model() {
    let dir = scratch("tdcr-batch");
    let cases = dir.join("cases.jsonl");
    std::fs::write(
        &cases,
        "{\"tensions\": [0, 0, 0, 1, 0, 0]}\n\
         {\"tensions\": [0, 0, 0, 2, 0, 0], \"force\": [0, 0.1, 0]}\n\
         {\"tensions\": [0, 0, 0, -1, 0, 0]}\n\
         {\"tensions\": [0, 0]}\n\
         {\"tension\": [0, 0, 0, 0, 0, 0]}\n\
         {\"displacements\": [0, 0, 0, 1e-3, 0, 0], \"reset\": true}\n",
    )
    .unwrap();
    let out = run(&[
        "tdcr",
        "batch",
        &robot(),
        "--cases",
        cases.to_str().unwrap(),
        "--jacobian",
        "none",
    ]);
    assert!(!out.status.success());
    let lines = common::stdout_lines(&out);
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[0]["converged"], true);
    assert_eq!(lines[1]["converged"], true);
    assert_eq!(lines[2]["error"]["kind"], "invalid_input");
    assert_eq!(lines[3]["error"]["kind"], "invalid_input");
    assert_eq!(lines[4]["error"]["kind"], "malformed");
    assert_eq!(lines[5]["converged"], true, "{}", lines[5]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("tdcr batch: 6 lines, 3 converged") && stderr.contains("2 invalid input"),
        "{stderr}"
    );
}

#[test]
fn figure_draws_backbone_disks_and_tendons() {
    let dir = scratch("tdcr-figure");
    let out = run(&[
        "tdcr",
        "figure",
        &robot(),
        "--tensions",
        "2,0,0,0,1,0",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(dir.join("tdcr-tdcr-two-segment.svg")).unwrap();
    assert!(svg.contains("backbone") && svg.contains("tendon 6") && svg.contains("disks"));
}

/// The benchmark robot with a Kirchhoff backbone, written into a scratch folder `name`.
fn kirchhoff_robot(name: &str) -> std::path::PathBuf {
    let file = scratch(name).join("k.toml");
    let text = std::fs::read_to_string(robot()).unwrap();
    std::fs::write(
        &file,
        text.replace("model = \"cosserat\"", "model = \"kirchhoff\""),
    )
    .unwrap();
    file
}

/// `--method collocation` (Kirchhoff backbones) agrees with shooting; J and C come from the
/// model form seeded with its solution; a Cosserat file or a collocation option with shooting
/// is a one-line error.
#[test]
fn collocation_agrees_with_shooting_on_a_kirchhoff_robot() {
    let file = kirchhoff_robot("tdcr-kirchhoff");
    let f = file.to_str().unwrap();
    let base = [
        "tdcr",
        "solve",
        f,
        "--tensions",
        "0,0,0,3,1,0",
        "--force",
        "0.2,0,0",
    ];
    let shoot = json(&run(&base));
    let mut args = base.to_vec();
    args.extend(["--method", "collocation", "--nodes", "12"]);
    let coll = json(&run(&args));
    assert_eq!(coll["settings"]["method"], "collocation");
    assert_eq!(coll["settings"]["nodes"], 12);
    for k in 0..3 {
        let (a, b) = (
            shoot["tip_position"][k].as_f64().unwrap(),
            coll["tip_position"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-7, "{a} {b}");
    }
    let (js, jc) = (
        matrix(&shoot["tip_jacobian"], 6, 6),
        matrix(&coll["tip_jacobian"], 6, 6),
    );
    assert!(common::relative_frobenius(&js, &jc) < 1e-6);
    let flags = common::settings_as_flags(&coll["settings"]);
    let mut again = base.to_vec();
    again.extend(flags.iter().map(String::as_str));
    assert_eq!(json(&run(&again))["tip_position"], coll["tip_position"]);
    let bad = run(&[
        "tdcr",
        "solve",
        &robot(),
        "--tensions",
        "0,0,0,1,0,0",
        "--method",
        "collocation",
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("Kirchhoff"));
    let bad = run(&[
        "tdcr",
        "solve",
        &robot(),
        "--tensions",
        "0,0,0,1,0,0",
        "--nodes",
        "8",
    ]);
    assert!(!bad.status.success());
}

/// `--method collocation` reports the Magnus convergence bound as the rod's collocation does:
/// 40 N on one tendon curves the distal segment so that a Magnus step of n = 2 integrates
/// `‖X‖` past π (a warning on stderr and `magnus_bound_warning` in the JSON); at n = 10 the
/// steps are short enough and neither appears.
#[test]
fn collocation_reports_the_magnus_bound() {
    let file = kirchhoff_robot("tdcr-magnus");
    let f = file.to_str().unwrap();
    let solve = |nodes: &str| {
        run(&[
            "tdcr",
            "solve",
            f,
            "--tensions",
            "0,0,0,40,0,0",
            "--method",
            "collocation",
            "--nodes",
            nodes,
            "--jacobian",
            "none",
        ])
    };
    let coarse = solve("2");
    assert!(coarse.status.success());
    assert!(String::from_utf8_lossy(&coarse.stderr).contains("convergence bound"));
    let w = &json(&coarse)["magnus_bound_warning"];
    assert!(
        w["integral"].as_f64().unwrap() > std::f64::consts::PI,
        "{w}"
    );
    assert!(w["step"].as_u64().is_some());
    let fine = solve("10");
    assert!(fine.status.success());
    assert!(!String::from_utf8_lossy(&fine.stderr).contains("convergence bound"));
    assert!(json(&fine).get("magnus_bound_warning").is_none());
}

/// `--unknowns` and a batch line's `"unknowns"` start Newton from a saved solution: the same
/// equilibrium comes back at once (at most one Newton iteration: the Cosserat unknowns are
/// saved as v(0), which holds the force K_se (v − e₃) with fewer digits), from a cold solver;
/// wrong lengths and
/// displacement lines are input errors.
#[test]
fn unknowns_start_from_a_saved_solution() {
    let r = robot();
    let args = [
        "tdcr",
        "solve",
        &r,
        "--tensions",
        "1,0,0.5,0,2,0",
        "--force",
        "0.1,-0.2,0.05",
        "--jacobian",
        "none",
    ];
    let first = json(&run(&args));
    assert_eq!(first["converged"], true);
    assert!(first["iterations"].as_u64().unwrap() > 0);
    let unknowns: Vec<String> = first["unknowns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| format!("{:e}", v.as_f64().unwrap()))
        .collect();
    let joined = unknowns.join(",");
    let mut again: Vec<&str> = args.to_vec();
    again.extend(["--unknowns", &joined]);
    let second = json(&run(&again));
    assert_eq!(second["converged"], true);
    assert!(second["iterations"].as_u64().unwrap() <= 1, "{second}");
    for k in 0..3 {
        let (a, b) = (
            first["tip_position"][k].as_f64().unwrap(),
            second["tip_position"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-9, "{a} {b}");
    }
    let mut bad: Vec<&str> = args.to_vec();
    bad.extend(["--unknowns", "1,2,3"]);
    let out = run(&bad);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--unknowns"));

    let dir = scratch("tdcr-unknowns");
    let cases = dir.join("cases.jsonl");
    std::fs::write(
        &cases,
        format!(
            "{{\"tensions\": [1, 0, 0.5, 0, 2, 0], \"force\": [0.1, -0.2, 0.05], \"unknowns\": [{joined}], \"reset\": true}}\n\
             {{\"tensions\": [1, 0, 0.5, 0, 2, 0], \"unknowns\": [1, 2]}}\n\
             {{\"displacements\": [0, 0, 0, 1e-3, 0, 0], \"unknowns\": [{joined}]}}\n"
        ),
    )
    .unwrap();
    let out = run(&[
        "tdcr",
        "batch",
        &r,
        "--cases",
        cases.to_str().unwrap(),
        "--jacobian",
        "none",
    ]);
    let lines = common::stdout_lines(&out);
    assert_eq!(lines[0]["converged"], true, "{}", lines[0]);
    assert!(lines[0]["iterations"].as_u64().unwrap() <= 1);
    assert_eq!(lines[0]["tip_position"], second["tip_position"]);
    assert_eq!(lines[1]["error"]["kind"], "invalid_input");
    assert_eq!(lines[2]["error"]["kind"], "invalid_input");
}

/// Shape = solution (issue 18): at dp45 1e-4 the last disk and the sample at the tip are
/// `tip_position` exactly, with J and C by derivative propagation or without (35 µm apart
/// without, 4 µm with, before: the shape pass had its own loop and error norm).
#[test]
fn the_last_disk_is_the_tip_at_a_loose_tolerance() {
    let r = robot();
    for jacobian in ["dp", "none"] {
        for at in ["0.4", "0.02,0.1,0.13,0.25,0.31,0.4"] {
            let out = json(&run(&[
                "tdcr",
                "solve",
                &r,
                "--tensions",
                "0,0,0,3,1,0",
                "--force",
                "0.1,0,-0.2",
                "--integrator",
                "dp45",
                "--tolerance",
                "1e-4",
                "--jacobian",
                jacobian,
                "--at",
                at,
            ]));
            let disks = out["disks"].as_array().unwrap();
            assert_eq!(
                disks[disks.len() - 1],
                out["tip_position"],
                "{jacobian} at {at}"
            );
            let samples = out["samples"].as_array().unwrap();
            let last = &samples[samples.len() - 1]["position"];
            assert_eq!(*last, out["tip_position"], "{jacobian} at {at}");
        }
    }
}

/// The keys every robot's solution gives (issue 18, `RobotSolution`), the TDCR's the CTR's way:
/// `tip_arc_length` (the robot's length), `snapped` (null: not reported by the TDCR) and `cold`
/// (the first solve, not one from saved unknowns).
#[test]
fn solve_reports_the_keys_every_robot_gives() {
    let r = robot();
    let args = [
        "tdcr",
        "solve",
        &r,
        "--tensions",
        "1,0,0.5,0,2,0",
        "--force",
        "0.1,-0.2,0.05",
    ];
    let first = json(&run(&args));
    assert_eq!(first["converged"], true);
    assert_eq!(first["cold"], true, "{first}");
    assert_eq!(first["snapped"], serde_json::Value::Null, "{first}");
    assert!(first["stability_arc_length"].as_f64().is_some(), "{first}");
    let length = first["tip_arc_length"].as_f64().unwrap();
    assert!(length > 0.0, "{first}");
    let at = format!("{length}");
    let shaped = json(&run(&[&args[..], &["--at", &at]].concat()));
    assert_eq!(shaped["samples"][0]["s"], first["tip_arc_length"]);
    let unknowns: Vec<String> = first["unknowns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| format!("{:e}", v.as_f64().unwrap()))
        .collect();
    let joined = unknowns.join(",");
    let second = json(&run(&[&args[..], &["--unknowns", &joined]].concat()));
    assert_eq!(
        (&second["converged"], &second["cold"]),
        (&true.into(), &false.into()),
        "{second}"
    );
}
