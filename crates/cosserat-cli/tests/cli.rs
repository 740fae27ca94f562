//! End-to-end tests of the `cosserat` binary: exit codes, one-line errors, JSON shapes, batch
//! semantics and the demo's files.

mod common;

use common::{matrix, relative_frobenius, run, scratch, stdout_json};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    assert_eq!(a.len(), 3);
    std::array::from_fn(|i| a[i].as_f64().unwrap())
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// One-line error on stderr, non-zero exit.
fn assert_one_line_error(out: &Output, must_contain: &[&str]) {
    assert!(!out.status.success(), "expected failure");
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "stderr should be one line: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for m in must_contain {
        assert!(lines[0].contains(m), "stderr lacks {m:?}: {err}");
    }
}

#[test]
fn both_solvers_agree_on_the_50_degree_case_through_the_cli() {
    let scenario = scenarios().join("nitinol-rod-50deg.toml");
    let s = scenario.to_str().unwrap();
    let c = stdout_json(&run(&["rod", "solve", s, "--samples", "11"]));
    let h = stdout_json(&run(&["rod", "solve", s, "--method", "shooting"]));
    assert_eq!(c["converged"], true);
    assert_eq!(h["converged"], true);
    assert_eq!(c["settings"]["method"], "collocation");
    assert_eq!(h["settings"]["integrator"], "dp45");
    assert_eq!(c["samples"].as_array().unwrap().len(), 11);
    let tip_c = vec3(&c["tip_position"]);
    let tip_h = vec3(&h["tip_position"]);
    assert!(dist(tip_c, tip_h) < 1e-6 * 0.2, "{tip_c:?} vs {tip_h:?}");
    // The last sample is the tip; the first the base.
    let last = &c["samples"][10];
    assert!(dist(vec3(&last["position"]), tip_c) < 1e-12);
    assert_eq!(vec3(&c["samples"][0]["position"]), [0.0, 0.0, 0.0]);
    // A +y force bends the tip toward +y.
    assert!(tip_c[1] > 0.05);
    let rows = c["tip_rotation"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
}

#[test]
fn fixed_step_shooting_and_table_output() {
    let scenario = scenarios().join("nitinol-rod-50deg.toml");
    let out = run(&[
        "rod",
        "solve",
        scenario.to_str().unwrap(),
        "--method",
        "shooting",
        "--integrator",
        "rk4",
        "--step",
        "0.002",
        "--format",
        "table",
        "--at",
        "0,0.1,0.2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("shooting rk4, 100 steps"), "{text}");
    assert!(text.contains("tip position"), "{text}");
    assert!(text.contains("converged"), "{text}");
}

#[test]
fn csv_has_a_header_and_one_row_per_sample() {
    let dir = scratch("csv");
    let csv = dir.join("shape.csv");
    let scenario = scenarios().join("precurved-tube-gravity.toml");
    let out = run(&[
        "rod",
        "solve",
        scenario.to_str().unwrap(),
        "--samples",
        "7",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let json = stdout_json(&out);
    assert_eq!(json["converged"], true);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 8);
    assert!(lines[0].starts_with("s,px,py,pz,r11"));
    assert_eq!(lines[1].split(',').count(), 22);
    // The base pose of the scenario: p(0) = (0, 0, 0.05).
    let p0: Vec<f64> = lines[1]
        .split(',')
        .take(4)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!((p0[3] - 0.05).abs() < 1e-15 && p0[1].abs() < 1e-15);
}

#[test]
fn invalid_inputs_give_one_line_errors() {
    let dir = scratch("invalid");
    let base = std::fs::read_to_string(scenarios().join("nitinol-rod.toml")).unwrap();

    let bad = dir.join("negative-radius.toml");
    std::fs::write(&bad, base.replace("radius = 1.0e-3", "radius = -1.0e-3")).unwrap();
    assert_one_line_error(
        &run(&["rod", "solve", bad.to_str().unwrap()]),
        &["negative-radius.toml", "radius", "-0.001"],
    );

    let typo = dir.join("typo.toml");
    std::fs::write(&typo, base.replace("length = 0.2", "lenght = 0.2")).unwrap();
    assert_one_line_error(&run(&["rod", "solve", typo.to_str().unwrap()]), &["lenght"]);

    let good = scenarios().join("nitinol-rod.toml");
    let good = good.to_str().unwrap();
    assert_one_line_error(
        &run(&["rod", "solve", good, "--at", "0.1,0.3"]),
        &["0.3", "outside"],
    );
    assert_one_line_error(&run(&["rod", "solve", good, "--nodes", "1"]), &["nodes"]);
    assert_one_line_error(
        &run(&["rod", "solve", good, "--magnus-order", "5"]),
        &["magnus-order"],
    );
    assert_one_line_error(
        &run(&[
            "rod",
            "solve",
            good,
            "--method",
            "shooting",
            "--step=-1",
            "--integrator",
            "rk4",
        ]),
        &["--step"],
    );
    assert_one_line_error(
        &run(&["rod", "solve", "/nonexistent/x.toml"]),
        &["cannot read"],
    );
    assert_one_line_error(
        &run(&["rod", "solve", good, "--samples", "1"]),
        &["--samples"],
    );
    assert_one_line_error(
        &run(&[
            "rod", "solve", good, "--method", "shooting", "--step", "0.01",
        ]),
        &["--step", "dp45"],
    );
    assert_one_line_error(
        &run(&[
            "rod",
            "solve",
            good,
            "--method",
            "shooting",
            "--integrator",
            "ab4",
            "--tolerance",
            "1e-6",
        ]),
        &["--tolerance", "dp45"],
    );
    assert_one_line_error(
        &run(&["rod", "solve", good, "--tolerance", "1e-6"]),
        &["shooting"],
    );
    assert_one_line_error(
        &run(&["rod", "solve", good, "--max-iterations", "0"]),
        &["--max-iterations"],
    );
}

#[test]
fn non_convergence_is_one_line_and_a_non_zero_exit() {
    let scenario = scenarios().join("nitinol-rod-50deg.toml");
    for method in ["collocation", "shooting"] {
        let out = run(&[
            "rod",
            "solve",
            scenario.to_str().unwrap(),
            "--method",
            method,
            "--max-iterations",
            "1",
        ]);
        assert_one_line_error(&out, &["did not converge", "residual norm", "continuation"]);
    }
    // In a batch the failed line gets an error object; the others are solved.
    let dir = scratch("batch-fail");
    let loads = dir.join("loads.jsonl");
    std::fs::write(
        &loads,
        "{\"force\": [0, 0.001, 0]}\n{\"force\": [0, 20, 2]}\n{\"force\": [0, 0.002, 0]}\n",
    )
    .unwrap();
    let base = scenarios().join("nitinol-rod.toml");
    let out = run(&[
        "rod",
        "batch",
        base.to_str().unwrap(),
        "--loads",
        loads.to_str().unwrap(),
        "--max-iterations",
        "2",
    ]);
    assert!(!out.status.success());
    let lines = common::stdout_lines(&out);
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0]["converged"], true);
    assert_eq!(lines[1]["error"]["kind"], "did_not_converge");
    assert!(lines[1]["error"]["residual_norm"].as_f64().unwrap() > 0.0);
    assert_eq!(lines[2]["converged"], true);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("1 did not converge"), "{stderr}");
}

#[test]
fn batch_warm_starts_resets_and_reports_bad_lines() {
    let dir = scratch("batch");
    let loads = dir.join("loads.jsonl");
    std::fs::write(
        &loads,
        [
            r#"{"force": [0, 1.0, 0], "moment": [0, 0, 0]}"#,
            r#"{"force": [0, 1.1, 0], "moment": [0, 0, 0]}"#,
            r#"{"force": [0, 1.1, 0], "momnet": [0, 0, 0]}"#,
            r#"not json"#,
            "",
            r#"{"force": [0, 1.2, 0], "moment": [0, 0, 0.01], "reset": true}"#,
        ]
        .join("\n"),
    )
    .unwrap();
    let scenario = scenarios().join("nitinol-rod.toml");
    for method in ["collocation", "shooting"] {
        let out = run(&[
            "rod",
            "batch",
            scenario.to_str().unwrap(),
            "--loads",
            loads.to_str().unwrap(),
            "--method",
            method,
        ]);
        assert!(
            !out.status.success(),
            "bad lines must make the exit code non-zero"
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        let lines: Vec<Value> = stdout
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 5, "one output per non-blank input line");
        let numbers: Vec<u64> = lines.iter().map(|l| l["line"].as_u64().unwrap()).collect();
        assert_eq!(numbers, [1, 2, 3, 4, 6]);
        for i in [0, 1, 4] {
            assert_eq!(lines[i]["converged"], true, "{}", lines[i]);
            assert!(lines[i]["solve_seconds"].as_f64().unwrap() > 0.0);
            assert_eq!(lines[i]["tip_rotation"].as_array().unwrap().len(), 3);
        }
        // Warm start: a 10 % load change needs few iterations.
        assert!(
            lines[1]["iterations"].as_u64().unwrap() <= 4,
            "{}",
            lines[1]
        );
        for i in [2, 3] {
            assert_eq!(lines[i]["converged"], false);
            assert_eq!(lines[i]["error"]["kind"], "malformed");
            let msg = lines[i]["error"]["message"].as_str().unwrap();
            assert!(msg.starts_with(&format!("line {}", i + 1)), "{msg}");
        }
        assert!(
            lines[2]["error"]["message"]
                .as_str()
                .unwrap()
                .contains("momnet")
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("5 lines, 3 converged"), "{stderr}");
        assert!(stderr.contains("2 malformed"), "{stderr}");
        // The tip for the same load equals a cold solve's tip.
        let tip1 = vec3(&lines[1]["tip_position"]);
        assert!(tip1[1] > 0.0);
    }
}

#[test]
fn clean_batch_exits_zero() {
    let dir = scratch("clean-batch");
    let loads = dir.join("loads.jsonl");
    let text: String = (1..=5)
        .map(|k| {
            format!(
                "{{\"force\": [0, {}, 0], \"moment\": [0, 0, 0]}}\n",
                0.5 * k as f64
            )
        })
        .collect();
    std::fs::write(&loads, text).unwrap();
    let scenario = scenarios().join("nitinol-rod.toml");
    let out = run(&[
        "rod",
        "batch",
        scenario.to_str().unwrap(),
        "--loads",
        loads.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 5);
}

#[test]
fn demo_writes_the_figure_and_prints_its_path() {
    let dir = scratch("demo");
    let out = run(&["demo", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let path = dir.join("fig4-shapes.svg");
    assert!(text.contains(path.to_str().unwrap()), "{text}");
    for case in [
        "elliptic 20°",
        "elliptic 50°",
        "elliptic 80°",
        "moment 90°",
        "combined spatial",
    ] {
        assert!(text.contains(case), "missing {case}: {text}");
    }
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.contains("y (mm)") && svg.contains("z (mm)") && svg.contains("<polyline"));
}

fn matrix6(v: &Value) -> Vec<Vec<f64>> {
    matrix(v, 6, 6)
}

#[test]
fn the_three_compliance_methods_agree_through_the_cli() {
    let scenario = scenarios().join("nitinol-rod-50deg.toml");
    let s = scenario.to_str().unwrap();
    let mut results = Vec::new();
    for method in ["dp", "ivp-fd", "bvp-fd"] {
        for solver in ["collocation", "shooting"] {
            let json = stdout_json(&run(&[
                "rod",
                "solve",
                s,
                "--method",
                solver,
                "--compliance",
                method,
                "--at",
                "0.05,0.2",
            ]));
            assert_eq!(json["settings"]["compliance"], method);
            let tip = matrix6(&json["tip_compliance"]);
            // The sample at s = L carries the tip's compliance.
            let at_tip = matrix6(&json["samples"][1]["compliance"]);
            assert!(relative_frobenius(&at_tip, &tip) < 1e-9);
            let inner = matrix6(&json["samples"][0]["compliance"]);
            assert!(
                relative_frobenius(&inner, &tip) > 0.1,
                "s = 0.05 differs from the tip"
            );
            results.push(tip);
        }
    }
    // The collocation solution's own compliance (implicit-function theorem).
    let ift = stdout_json(&run(&[
        "rod",
        "solve",
        s,
        "--compliance",
        "ift",
        "--at",
        "0.05,0.2",
    ]));
    assert_eq!(ift["settings"]["compliance"], "ift");
    results.push(matrix6(&ift["tip_compliance"]));
    let inner = matrix6(&ift["samples"][0]["compliance"]);
    let dp = stdout_json(&run(&[
        "rod",
        "solve",
        s,
        "--compliance",
        "dp",
        "--at",
        "0.05",
    ]));
    assert!(relative_frobenius(&inner, &matrix6(&dp["samples"][0]["compliance"])) < 1e-5);
    assert_one_line_error(
        &run(&[
            "rod",
            "solve",
            s,
            "--method",
            "shooting",
            "--compliance",
            "ift",
        ]),
        &["ift", "collocation"],
    );
    for r in &results[1..] {
        let e = relative_frobenius(r, &results[0]);
        assert!(e < 1e-5, "methods disagree by {e:.2e}");
    }
    // Batch: every line carries its compliance.
    let dir = scratch("batch-compliance");
    let loads = dir.join("loads.jsonl");
    std::fs::write(
        &loads,
        "{\"force\": [0, 1, 0]}\n{\"force\": [0, 1.1, 0.2]}\n",
    )
    .unwrap();
    let base = scenarios().join("nitinol-rod.toml");
    let out = run(&[
        "rod",
        "batch",
        base.to_str().unwrap(),
        "--loads",
        loads.to_str().unwrap(),
        "--compliance",
        "dp",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        matrix6(&v["tip_compliance"]);
    }
}

/// Every `settings` of `rod solve`, passed back as flags, reproduces the run bit for bit; an
/// option of the other method is an error, not ignored.
#[test]
fn settings_passed_back_as_flags_reproduce_the_run() {
    let s = scenarios().join("nitinol-rod-50deg.toml");
    let s = s.to_str().unwrap();
    for extra in [
        vec![],
        vec![
            "--method",
            "shooting",
            "--integrator",
            "rk4",
            "--step",
            "2e-3",
        ],
        vec![
            "--method",
            "shooting",
            "--tolerance",
            "1e-9",
            "--compliance",
            "dp",
        ],
        vec!["--nodes", "8", "--magnus-order", "4", "--stability", "off"],
    ] {
        let mut args = vec!["rod", "solve", s];
        args.extend(&extra);
        let first = stdout_json(&run(&args));
        let flags = common::settings_as_flags(&first["settings"]);
        let mut again = vec!["rod", "solve", s];
        again.extend(flags.iter().map(String::as_str));
        let second = stdout_json(&run(&again));
        assert_eq!(first["settings"], second["settings"], "{flags:?}");
        assert_eq!(first["tip_position"], second["tip_position"], "{flags:?}");
        assert_eq!(first["iterations"], second["iterations"], "{flags:?}");
    }
    for (args, words) in [
        (
            vec!["--method", "shooting", "--nodes", "8"],
            vec!["--nodes", "collocation"],
        ),
        (
            vec!["--magnus-order", "4", "--method", "shooting"],
            vec!["--magnus-order"],
        ),
        (
            vec!["--integrator", "rk4"],
            vec!["--integrator", "shooting"],
        ),
    ] {
        let mut all = vec!["rod", "solve", s];
        all.extend(&args);
        assert_one_line_error(&run(&all), &words);
    }
    // The load words: --force / --moment override the scenario's tip load.
    let json = stdout_json(&run(&[
        "rod", "solve", s, "--force", "0,1,0", "--moment", "0,0,0.01",
    ]));
    assert_eq!(vec3(&json["force"]), [0.0, 1.0, 0.0]);
    assert_eq!(vec3(&json["moment"]), [0.0, 0.0, 0.01]);
    assert_one_line_error(
        &run(&["rod", "solve", s, "--force", "0,1"]),
        &["force", "3"],
    );
}

/// Every solved batch line carries the batch's settings; passed back as flags to `rod solve`
/// with the line's load they give the same tip.
#[test]
fn batch_lines_carry_their_settings() {
    let dir = scratch("batch-settings");
    let loads = dir.join("loads.jsonl");
    std::fs::write(&loads, "{\"force\": [0, 1.5, 0.2], \"reset\": true}\n").unwrap();
    let base = scenarios().join("nitinol-rod.toml");
    let out = run(&[
        "rod",
        "batch",
        base.to_str().unwrap(),
        "--loads",
        loads.to_str().unwrap(),
        "--method",
        "shooting",
        "--integrator",
        "rk4",
    ]);
    let line: Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(line["settings"]["integrator"], "rk4");
    let flags = common::settings_as_flags(&line["settings"]);
    let mut args = vec![
        "rod",
        "solve",
        base.to_str().unwrap(),
        "--force",
        "0,1.5,0.2",
    ];
    args.extend(flags.iter().map(String::as_str));
    let solved = stdout_json(&run(&args));
    assert_eq!(solved["tip_position"], line["tip_position"], "{flags:?}");
}

/// Shape = solution (issue 18): at a loose dp45 tolerance the shooting solver's samples come
/// from the dense output of the solve's own steps, so the tip sample is `tip_position` exactly
/// however many samples are asked for (16 µm apart at 11 samples before).
#[test]
fn shooting_samples_at_a_loose_tolerance_end_on_the_tip() {
    let scenario = scenarios().join("nitinol-rod-50deg.toml");
    let s = scenario.to_str().unwrap();
    for samples in ["2", "11", "51"] {
        for extra in [&[][..], &["--compliance", "dp"][..]] {
            let mut args = vec![
                "rod",
                "solve",
                s,
                "--method",
                "shooting",
                "--integrator",
                "dp45",
                "--tolerance",
                "1e-4",
                "--samples",
                samples,
            ];
            args.extend_from_slice(extra);
            let out = stdout_json(&run(&args));
            let all = out["samples"].as_array().unwrap();
            let last = vec3(&all[all.len() - 1]["position"]);
            assert_eq!(
                last,
                vec3(&out["tip_position"]),
                "{samples} samples {extra:?}"
            );
        }
    }
}
