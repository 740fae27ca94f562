//! End-to-end tests of `cosserat ctr`: JSON shapes, agreement of the Jacobian methods, errors.

mod common;

use common::{matrix, relative_frobenius as relative, run, scratch, stdout_json as json};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// An output's `tip_position`.
fn tip_position(v: &Value) -> Vec<f64> {
    v["tip_position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn robot() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/ctr-table1.toml")
        .to_string_lossy()
        .into_owned()
}

const Q: &str = "0.3,-0.2,0.1,-0.25,-0.15,-0.05";

#[test]
fn solve_reports_shape_jacobian_compliance_and_stability() {
    let r = robot();
    let dp = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        Q,
        "--wrench",
        "0.05,0,0,0,0,0",
        "--at",
        "0.1,0.2",
    ]));
    assert_eq!(dp["converged"], true);
    assert_eq!(
        dp["stable"], true,
        "a small lateral force on the Table I robot is stable"
    );
    assert!((dp["tip_arc_length"].as_f64().unwrap() - 0.35).abs() < 1e-12);
    let j = matrix(&dp["tip_jacobian"], 6, 6);
    matrix(&dp["tip_compliance"], 6, 6);
    matrix(&dp["tip_position_jacobian"], 3, 6);
    let samples = dp["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 2);
    assert_eq!(samples[0]["tube_angles"].as_array().unwrap().len(), 3);
    matrix(&samples[1]["jacobian"], 6, 6);
    // The methods agree.
    let fd = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        Q,
        "--wrench",
        "0.05,0,0,0,0,0",
        "--jacobian",
        "bvp-fd",
    ]));
    let e = relative(&matrix(&fd["tip_jacobian"], 6, 6), &j);
    assert!(e < 1e-5, "BVP-FD vs DP Jacobian: {e:.2e}");
    let ec = relative(
        &matrix(&fd["tip_compliance"], 6, 6),
        &matrix(&dp["tip_compliance"], 6, 6),
    );
    assert!(ec < 1e-5, "BVP-FD vs DP compliance: {ec:.2e}");
    // A tip moment: the stability test runs and says the loads are not conservative; with
    // --stability off it is not run.
    let m = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        Q,
        "--wrench",
        "0,0,0,0.001,0,0",
        "--jacobian",
        "none",
    ]));
    assert_eq!(m["stable"], Value::Bool(true));
    assert_eq!(m["stability_conservative"], Value::Bool(false));
    assert!(m["stability_margin"].as_f64().unwrap() > 0.0);
    assert!(m.get("tip_jacobian").is_none());
    assert_eq!(m["unknowns"].as_array().unwrap().len(), 5);
    let off = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        Q,
        "--jacobian",
        "none",
        "--stability",
        "off",
    ]));
    assert_eq!(off["stable"], Value::Null);
    assert_eq!(off["stability_margin"], Value::Null);
    assert_eq!(off["settings"]["stability"], Value::from("off"));
    // The paper's fixed-step setting is one flag away and close to the accurate default.
    let ab4 = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        Q,
        "--wrench",
        "0.05,0,0,0,0,0",
        "--integrator",
        "ab4",
        "--step",
        "0.01",
    ]));
    let d: f64 = tip_position(&ab4)
        .iter()
        .zip(tip_position(&dp))
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(d < 1e-3, "AB4 at 0.01 m vs adaptive: {d:e} m");
}

#[test]
fn invalid_configurations_are_one_line_errors() {
    let r = robot();
    for (q, needle) in [
        ("0,0,0,-0.25,-0.15,0.05", "tube 3"),
        ("0,0,0,-0.1,-0.15,-0.05", "tube 1"),
        ("0,0,0,-0.25,-0.15", "6"),
        ("0,0,0,-0.25,-0.3,-0.35", "tube"),
    ] {
        let out = run(&["ctr", "solve", &r, "--q", q]);
        assert!(!out.status.success(), "{q} must be rejected");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("error: ") && err.contains(needle),
            "{q}: {err}"
        );
    }
    let out = run(&["ctr", "solve", &r, "--q", Q, "--step", "0.01"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--step"));
}

#[test]
fn batch_warm_starts_and_reports_bad_lines() {
    let dir = scratch("ctr-batch");
    let cases: PathBuf = dir.join("cases.jsonl");
    std::fs::write(
        &cases,
        [
            r#"{"q": [0, 0, 0, -0.25, -0.15, -0.05]}"#,
            r#"{"q": [0.05, 0, 0, -0.25, -0.15, -0.05], "wrench": [0, 0.05, 0, 0, 0, 0]}"#,
            r#"{"q": [0.05, 0, 0, -0.25, -0.15, 0.05]}"#,
            r#"{"q": [0.1, 0, 0, -0.25, -0.15, -0.05], "reset": true}"#,
            r#"nonsense"#,
        ]
        .join("\n"),
    )
    .unwrap();
    let out = run(&[
        "ctr",
        "batch",
        &robot(),
        "--cases",
        cases.to_str().unwrap(),
        "--integrator",
        "ab4",
    ]);
    assert!(!out.status.success());
    let lines = common::stdout_lines(&out);
    assert_eq!(lines.len(), 5);
    for i in [0, 1, 3] {
        assert_eq!(lines[i]["converged"], true, "{}", lines[i]);
        assert_eq!(lines[i]["line"], i + 1);
        matrix(&lines[i]["tip_jacobian"], 6, 6);
        assert!(lines[i]["solve_seconds"].as_f64().unwrap() > 0.0);
    }
    assert!(
        lines[1]["iterations"].as_u64().unwrap() <= 15,
        "warm start: {}",
        lines[1]
    );
    assert_eq!(lines[2]["converged"], false);
    assert!(
        lines[2]["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 3")
    );
    assert_eq!(lines[4]["error"]["kind"], "malformed");
}

#[test]
fn servo_tracks_the_v_loaded_and_unloaded() {
    let dir = scratch("ctr-servo");
    let out = run(&["ctr", "servo", &robot(), "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for file in ["servo-unloaded.svg", "servo-loaded.svg", "servo.csv"] {
        assert!(dir.join(file).exists(), "{file} missing: {text}");
    }
    // The worst tip error over both runs is within the issue's 0.5 mm.
    let worst: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("worst tip error over both runs: "))
        .and_then(|v| v.trim_end_matches(" mm").parse().ok())
        .expect("worst error line");
    assert!(worst <= 0.5, "{text}");
    let csv = std::fs::read_to_string(dir.join("servo.csv")).unwrap();
    assert!(csv.starts_with("case,step,on_path,commanded_x"));
    assert!(csv.lines().any(|l| l.starts_with("loaded,")));
    assert!(csv.lines().any(|l| l.starts_with("unloaded,")));
    // Column 11 is the stability test of each accepted step.
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(10) != Some("false")),
        "every accepted step is stable"
    );
    let svg = std::fs::read_to_string(dir.join("servo-loaded.svg")).unwrap();
    assert!(svg.contains("inner tube") && svg.contains("x (mm)"));
}

/// `bench ctr` prints a row per trajectory and load with finite rates and errors, the settings
/// in its header; invalid arguments are one-line errors.
#[test]
fn bench_ctr_prints_rates_beside_accuracy() {
    let out = run(&["bench", "ctr", "--configurations", "101", "--repeats", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // The defaults of `ctr solve` unless told otherwise, printed in the header.
    assert!(
        text.contains("dp45 tolerance 1e-10") && text.contains("Newton tolerance 1e-12"),
        "{text}"
    );
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.starts_with("paper path") || l.starts_with("all joints"))
        .map(|l| l.split('|').collect())
        .collect();
    assert_eq!(rows.len(), 8, "{text}");
    for r in &rows {
        let numbers: Vec<f64> = r[1..]
            .iter()
            .flat_map(|c| c.split_whitespace())
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(numbers.len(), 7, "{r:?}");
        assert!(numbers.iter().all(|v| v.is_finite() && *v >= 0.0), "{r:?}");
        // Rates, and errors at the coarse fixed step: small but not zero.
        assert!(numbers[0] > 0.0 && numbers[2] > 0.0, "{r:?}");
        assert!(numbers[4] > 0.0 && numbers[4] < 1e-3, "tip error {r:?}");
        assert!(numbers[6] > 0.0 && numbers[6] < 1e-2, "[J C] error {r:?}");
    }
    let bad = run(&["bench", "ctr", "--repeats", "0"]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("--repeats"), "{err}");
}

#[test]
fn unknowns_round_trip_through_solve_and_batch() {
    let r = robot();
    let q = "-2.9025,2.3639,-0.2028,-0.23054,-0.18080,-0.045236";
    let cold = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        q,
        "--wrench",
        "0,0,-0.4,0,0,0",
        "--jacobian",
        "none",
    ]));
    assert_eq!(cold["stable"], Value::Bool(true));
    assert!(cold["snapped"].as_f64().unwrap() > 0.0, "{cold}");
    let unknowns: Vec<String> = cold["unknowns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| format!("{:e}", v.as_f64().unwrap()))
        .collect();
    let warm = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        q,
        "--wrench",
        "0,0,-0.4,0,0,0",
        "--jacobian",
        "none",
        "--unknowns",
        &unknowns.join(","),
    ]));
    assert_eq!(warm["snapped"], Value::Null);
    // At most one iteration (the cold solve's last residual came from a pass with the unknowns'
    // sensitivities, whose adaptive steps differ), so the tips agree to the Newton tolerance.
    assert!(warm["iterations"].as_u64().unwrap() <= 1, "{warm}");
    let gap = tip_position(&warm)
        .iter()
        .zip(tip_position(&cold))
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(gap < 1e-9, "{gap:e}: {warm} {cold}");
    // The same from a batch line; unknowns of the wrong length are invalid input.
    let dir = scratch("ctr-unknowns");
    let cases = dir.join("cases.jsonl");
    std::fs::write(
        &cases,
        format!(
            "{{\"q\": [{q}], \"wrench\": [0, 0, -0.4, 0, 0, 0], \"unknowns\": {}}}\n\
             {{\"q\": [{q}], \"unknowns\": [1, 2]}}\n",
            cold["unknowns"]
        ),
    )
    .unwrap();
    let out = run(&[
        "ctr",
        "batch",
        &r,
        "--cases",
        cases.to_str().unwrap(),
        "--jacobian",
        "none",
    ]);
    let lines = common::stdout_lines(&out);
    let gap = tip_position(&lines[0])
        .iter()
        .zip(tip_position(&cold))
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(gap < 1e-9, "{gap:e}: {}", lines[0]);
    assert_eq!(lines[1]["error"]["kind"], "invalid_input", "{}", lines[1]);
}

/// `bench ctr-cold` prints a row per load with finite times and no failures on a small sample;
/// `bench ctr --work-precision` a row per setting.
#[test]
fn cold_and_work_precision_benches_print_their_rows() {
    let out = run(&[
        "bench",
        "ctr-cold",
        "--configurations",
        "4",
        "--jacobian",
        "none",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| l.starts_with("none") || l.starts_with("0.4 N") || l.starts_with("mixed"))
        .map(|l| {
            l.split('|')
                .skip(1)
                .flat_map(|c| c.split_whitespace())
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 3, "{text}");
    for r in &rows {
        assert_eq!(r.len(), 8, "{r:?}");
        assert!(r[0] > 0.0 && r[1] >= r[0], "{r:?}");
        assert_eq!(r[3], 0.0, "failures: {text}");
        assert!(r[7] < 1e-6, "tip error: {text}");
    }
    let out = run(&[
        "bench",
        "ctr",
        "--work-precision",
        "--configurations",
        "101",
        "--repeats",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let settings = text
        .lines()
        .filter(|l| {
            ["ab4 ", "rk23 ", "rk4 ", "rk45 ", "dp45 "]
                .iter()
                .any(|p| l.starts_with(p))
        })
        .count();
    assert_eq!(settings, 16, "{text}");
}

/// `ctr solve`'s `settings`, passed back as flags, reproduce the run; the load words; the
/// deprecated six-vector alias gives the same result and cannot be mixed with them.
#[test]
fn ctr_settings_reproduce_the_run_and_loads_are_force_and_moment() {
    let r = robot();
    let q = "0.3,-0.2,0.1,-0.25,-0.15,-0.05";
    for extra in [
        vec![],
        vec![
            "--integrator",
            "ab4",
            "--step",
            "0.01",
            "--newton-tolerance",
            "1e-9",
        ],
        vec![
            "--jacobian",
            "ivp-fd",
            "--integrator",
            "rk4",
            "--stability",
            "off",
        ],
    ] {
        let mut args = vec!["ctr", "solve", &r, "--q", q, "--force", "0,0,-0.2"];
        args.extend(&extra);
        let first = json(&run(&args));
        let flags = common::settings_as_flags(&first["settings"]);
        let mut again = vec!["ctr", "solve", &r, "--q", q, "--force", "0,0,-0.2"];
        again.extend(flags.iter().map(String::as_str));
        let second = json(&run(&again));
        assert_eq!(first["settings"], second["settings"], "{flags:?}");
        assert_eq!(first["tip_position"], second["tip_position"], "{flags:?}");
        assert_eq!(first["force"], serde_json::json!([0.0, 0.0, -0.2]));
        assert_eq!(first["moment"], serde_json::json!([0.0, 0.0, 0.0]));
    }
    let alias = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        q,
        "--wrench",
        "0,0,-0.2,0,0,0",
        "--jacobian",
        "none",
    ]));
    let words = json(&run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        q,
        "--force",
        "0,0,-0.2",
        "--jacobian",
        "none",
    ]));
    assert_eq!(alias["tip_position"], words["tip_position"]);
    let mixed = run(&[
        "ctr",
        "solve",
        &r,
        "--q",
        q,
        "--wrench",
        "0,0,0,0,0,0",
        "--force",
        "0,0,1",
    ]);
    assert!(!mixed.status.success());
}

/// `bench ctr-cold --cases` picks the load cases; `--force-magnitude` sets the force of `down`
/// and `random-force`; `--no-reference` skips the tip comparison (NaN columns); every case
/// lists its slowest configurations.
#[test]
fn cold_bench_runs_the_chosen_load_cases() {
    let out = run(&[
        "bench",
        "ctr-cold",
        "--configurations",
        "3",
        "--cases",
        "random-force,down",
        "--force-magnitude",
        "0.2",
        "--no-reference",
        "--list",
        "2",
        "--jacobian",
        "none",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let labels: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(" | "))
        .map(|l| l.split('|').next().unwrap().trim())
        .collect();
    assert_eq!(
        labels,
        ["tip load", "0.2 N, random dir.", "0.2 N along −z"],
        "{text}"
    );
    assert_eq!(text.matches("  slow (").count(), 4, "{text}");
    assert!(text.contains("reference: off"), "{text}");
    for l in text.lines().filter(|l| l.starts_with("0.2 N")) {
        let cols: Vec<&str> = l
            .split('|')
            .skip(1)
            .flat_map(|c| c.split_whitespace())
            .collect();
        assert_eq!(cols[3], "0", "failures: {text}");
        assert_eq!(cols[6], "NaN", "{text}");
    }
}

/// Shape = solution (issue 18): at dp45 1e-4 the sample at the tip is `tip_position` exactly,
/// with J and C by derivative propagation or without, for few and many samples (1.3 µm apart
/// before: the samples cut the steps, and the shape pass was plain after an augmented solve).
#[test]
fn the_tip_sample_is_the_tip_at_a_loose_tolerance() {
    let r = robot();
    let q = "0.3,1.0,-0.5,-0.25,-0.15,-0.05";
    for jacobian in ["dp", "none"] {
        for at in [
            "0.35",
            "0.01,0.02,0.05,0.11,0.13,0.17,0.23,0.29,0.31,0.34,0.35",
        ] {
            let out = json(&run(&[
                "ctr",
                "solve",
                &r,
                "--q",
                q,
                "--force",
                "0.05,0,-0.1",
                "--integrator",
                "dp45",
                "--tolerance",
                "1e-4",
                "--jacobian",
                jacobian,
                "--at",
                at,
            ]));
            assert_eq!(out["tip_arc_length"].as_f64().unwrap(), 0.35);
            let samples = out["samples"].as_array().unwrap();
            let last = &samples[samples.len() - 1]["position"];
            assert_eq!(*last, out["tip_position"], "{jacobian} at {at}");
        }
    }
}

/// The keys every robot's solution gives (issue 18, `RobotSolution`), the CTR's the TDCR's way:
/// `cold` on the first line only, `continuation_steps` (the cold path's steps on the first line,
/// none on the warm ones, which need no path), and `warm_fallback` (present, true) on the line
/// whose move the quasi-Newton warm path could not make.
#[test]
fn batch_reports_cold_and_the_warm_fallback() {
    let dir = scratch("ctr-fallback");
    let cases: PathBuf = dir.join("cases.jsonl");
    std::fs::write(
        &cases,
        [
            r#"{"q": [0, 1, -0.5, -0.25, -0.15, -0.05], "wrench": [0, 0, -0.1, 0, 0, 0]}"#,
            r#"{"q": [1.5, 2.5, -0.5, -0.2, -0.15, -0.05], "wrench": [0, 0, -0.1, 0, 0, 0]}"#,
            r#"{"q": [3, -2, -0.5, -0.2, -0.15, -0.05], "wrench": [0, 0, -0.1, 0, 0, 0]}"#,
        ]
        .join("\n"),
    )
    .unwrap();
    let out = run(&[
        "ctr",
        "batch",
        &robot(),
        "--cases",
        cases.to_str().unwrap(),
        "--jacobian",
        "none",
    ]);
    assert!(out.status.success());
    let lines = common::stdout_lines(&out);
    assert_eq!(lines.len(), 3);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["converged"], true, "{l}");
        assert_eq!(l["cold"], i == 0, "{l}");
        let steps = l["continuation_steps"].as_u64().unwrap();
        assert_eq!(steps > 0, i == 0, "{l}");
    }
    assert!(lines[1].get("warm_fallback").is_none(), "{}", lines[1]);
    assert_eq!(lines[2]["warm_fallback"], true, "{}", lines[2]);
}
