//! Property tests of the whole command line: mutated scenario files, robot files, batch lines
//! and argument lists, run through the same code as the binary, must end in a result or an
//! error — never a panic, never a hang (each case runs under a time bound).
//!
//! Cases per suite (13,600 mutated inputs in all): scenario files 3,000, CTR robot files 1,600,
//! TDCR robot files 1,000, rod batch lines 4,000 (40 batches of 100), CTR batch lines 1,200
//! (40 batches of 30), argument lists 2,800 (the counts are fixed: `PROPTEST_CASES` does not change them).

use crate::args::{Cli, Command, CtrCommand, RodCommand};
use crate::commands;
use crate::robot::RobotScenario;
use crate::scenario::Scenario;
use clap::Parser;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

const SCENARIO: &str = commands::bench::NITINOL_ROD;
const ROBOT: &str = commands::bench::CTR_TABLE1;
const TDCR: &str = include_str!("../../../scenarios/tdcr-two-segment.toml");
const ROD_LINE: &str = r#"{"force": [0.0, 1.5, 0.2], "moment": [0.0, 0.0, 0.01], "reset": false}"#;
const CTR_LINE: &str = r#"{"q": [0.3, -0.2, 0.1, -0.25, -0.15, -0.05], "force": [0.0, 0.0, -0.2], "moment": [0.0, 0.0, 0.0]}"#;

/// The longest a case may take before it counts as a hang. Legitimate cases are slow too: a
/// mutation to `straight_length = 0x450` (a valid 1,104 m tube) takes 16–23 s alone (110,000
/// steps a pass of the cold path), and more than 30 s when the suite's other tests share the
/// cores; a hang runs forever.
const TIME_BOUND: Duration = Duration::from_secs(120);

/// Values that stress validation: signs, zeros, tiny, huge, non-finite, wrong types.
const WEIRD: &[&str] = &[
    "0",
    "-0.0",
    "1",
    "-1",
    "2",
    "1e-300",
    "-1e-300",
    "1e300",
    "-1e300",
    "1e400",
    "nan",
    "inf",
    "-inf",
    "NaN",
    "3.5",
    "-7",
    "1000000",
    "\"text\"",
    "[]",
    "[1, 2]",
    "[0, 0, 0]",
    "[1e300, 0, 0]",
    "true",
    "{}",
    "null",
    "0.2",
    "-0.25",
    "12",
];

/// One edit of a text.
#[derive(Clone, Debug)]
enum Edit {
    /// Replace the k-th number with a weird value.
    Number(usize, usize),
    /// Delete the k-th line.
    DeleteLine(usize),
    /// Duplicate the k-th line.
    DuplicateLine(usize),
    /// Insert a line `key = value` (or `"key": value,` style garbage) at the k-th line.
    InsertLine(usize, usize),
    /// Replace the character at a position with one from a small alphabet.
    Char(usize, usize),
    /// Cut the text at a position.
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), 0..WEIRD.len()).prop_map(|(k, v)| Edit::Number(k, v)),
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        1 => (any::<usize>(), 0..WEIRD.len()).prop_map(|(k, v)| Edit::InsertLine(k, v)),
        2 => (any::<usize>(), 0..16usize).prop_map(|(k, c)| Edit::Char(k, c)),
        1 => any::<usize>().prop_map(Edit::Truncate),
    ]
}

/// Spans of the numeric literals in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let start_ok = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if start_ok
            && (b[i].is_ascii_digit()
                || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()))
        {
            let start = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(text: &str, edits: &[Edit], toml: bool) -> String {
    let mut t = text.to_string();
    for e in edits {
        match *e {
            Edit::Number(k, v) => {
                let spans = numbers(&t);
                if !spans.is_empty() {
                    let (a, b) = spans[k % spans.len()];
                    t.replace_range(a..b, WEIRD[v]);
                }
            }
            Edit::DeleteLine(k) | Edit::DuplicateLine(k) | Edit::InsertLine(k, _) => {
                let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
                if lines.is_empty() {
                    continue;
                }
                let k = k % lines.len();
                match *e {
                    Edit::DeleteLine(_) => {
                        lines.remove(k);
                    }
                    Edit::DuplicateLine(_) => {
                        let l = lines[k].clone();
                        lines.insert(k, l);
                    }
                    Edit::InsertLine(_, v) => {
                        let l = if toml {
                            format!("extra_key = {}", WEIRD[v])
                        } else {
                            format!("\"extra\": {},", WEIRD[v])
                        };
                        lines.insert(k, l);
                    }
                    _ => {}
                }
                t = lines.join("\n");
            }
            Edit::Char(k, c) => {
                let chars: Vec<char> = t.chars().collect();
                if !chars.is_empty() {
                    let k = k % chars.len();
                    let alphabet = [
                        '0', '9', '-', '.', 'e', ',', '[', ']', '{', '}', '"', '=', ' ', '\n', 'x',
                        '#',
                    ];
                    let mut chars = chars;
                    chars[k] = alphabet[c];
                    t = chars.into_iter().collect();
                }
            }
            Edit::Truncate(k) => {
                let chars: Vec<char> = t.chars().collect();
                let k = k % (chars.len() + 1);
                t = chars[..k].iter().collect();
            }
        }
    }
    t
}

/// Runs `f` on another thread: its panic fails the case, and so does running past the bound.
fn bounded<T: Send + 'static>(
    what: String,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let r = f();
        let _ = tx.send(());
        r
    });
    match rx.recv_timeout(TIME_BOUND) {
        Ok(()) => handle
            .join()
            .map_err(|_| TestCaseError::fail(format!("panic: {what}"))),
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "no result within {TIME_BOUND:?}: {what}"
        ))),
        // The thread ended without sending: it panicked.
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("panic: {what}")))
        }
    }
}

/// A runner with a fixed seed: CI sees the same inputs every run (set `COSSERAT_FUZZ_RANDOM=1`
/// for fresh ones when hunting).
fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    };
    if std::env::var_os("COSSERAT_FUZZ_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cosserat-fuzz-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn mutated_scenario_files_give_a_result_or_an_error() {
    runner(3_000)
        .run(&prop::collection::vec(edit(), 1..5), |edits| {
            let text = apply(SCENARIO, &edits, true);
            let what = format!("scenario\n{text}");
            bounded(what, move || {
                if let Ok(s) = Scenario::parse(&text, "fuzz") {
                    // A valid rod under a valid load: one default solve (result or error).
                    let solver = cosserat::solver::collocation::CollocationSolver::new(
                        &s.rod,
                        Default::default(),
                    );
                    if let Ok(mut solver) = solver {
                        let _ = cosserat::RodSolver::solve(&mut solver, &s.tip_load);
                    }
                }
            })
        })
        .unwrap();
}

#[test]
fn mutated_robot_files_give_a_result_or_an_error() {
    let q = [0.3, -0.2, 0.1, -0.25, -0.15, -0.05];
    runner(1_600)
        .run(&prop::collection::vec(edit(), 1..5), |edits| {
            let text = apply(ROBOT, &edits, true);
            let what = format!("robot\n{text}");
            bounded(what, move || {
                if let Ok(r) = RobotScenario::parse(&text, "fuzz") {
                    let model = cosserat::ctr::CtrModel::new(r.robot.clone());
                    let options = cosserat::ctr::CtrOptions {
                        integrator: cosserat::jacobian::Integrator::Rk4 { step: 0.02 },
                        ..Default::default()
                    };
                    if let Ok(mut solver) = cosserat::ctr::CtrSolver::new(&model, options) {
                        let n = r.robot.tube_count();
                        let mut qn = vec![0.0; 2 * n];
                        for i in 0..n {
                            qn[i] = if i < 3 { q[i] } else { 0.0 };
                            qn[n + i] = if i < 3 { q[3 + i] } else { -0.01 };
                        }
                        let _ = solver.solve(&qn, &cosserat::Wrench::zero());
                    }
                }
            })
        })
        .unwrap();
}

#[test]
fn mutated_tdcr_files_give_a_result_or_an_error() {
    runner(1_000)
        .run(&prop::collection::vec(edit(), 1..5), |edits| {
            let text = apply(TDCR, &edits, true);
            let what = format!("tdcr robot\n{text}");
            bounded(what, move || {
                if let Ok(r) = crate::robot::TdcrScenario::parse(&text, "fuzz") {
                    let model = cosserat::tdcr::TdcrModel::new(r.robot.clone(), r.kind);
                    if let Ok(mut solver) =
                        cosserat::tdcr::TdcrSolver::new(&model, Default::default())
                    {
                        let m = r.robot.tendon_count();
                        let tensions: Vec<f64> = (0..m).map(|i| (i % 3) as f64).collect();
                        let _ = solver.solve(&tensions, &cosserat::Wrench::zero());
                    }
                }
            })
        })
        .unwrap();
}

/// `count` mutated lines of `line`, one per output line expected.
fn mutated_lines(line: &str, count: usize) -> impl Strategy<Value = Vec<String>> {
    let line = line.to_string();
    prop::collection::vec(prop::collection::vec(edit(), 0..4), count).prop_map(move |all| {
        all.iter()
            .map(|edits| apply(&line, edits, false).replace('\n', " "))
            .collect()
    })
}

/// The batch's output has one line per non-blank input line.
fn check_batch_output(input: &[String], out: &[u8]) -> Result<(), String> {
    let expected = input.iter().filter(|l| !l.trim().is_empty()).count();
    let text = String::from_utf8_lossy(out);
    let got = text.lines().count();
    if got != expected {
        return Err(format!("{got} output lines for {expected} input lines"));
    }
    for l in text.lines() {
        serde_json::from_str::<serde_json::Value>(l).map_err(|e| format!("{e}: {l}"))?;
    }
    Ok(())
}

fn run_batch(
    args: Vec<&'static str>,
    file: &Path,
    lines: Vec<String>,
) -> Result<Result<(), String>, TestCaseError> {
    std::fs::write(file, lines.join("\n")).unwrap();
    let mut argv: Vec<String> = vec!["cosserat".into()];
    argv.extend(args.iter().map(|s| s.to_string()));
    argv.push(file.to_string_lossy().into_owned());
    let what = format!("batch {argv:?}\n{}", lines.join("\n"));
    bounded(what, move || {
        let cli = Cli::try_parse_from(&argv).expect("the batch arguments are valid");
        let mut out = Vec::new();
        let r = match cli.command {
            Command::Rod(RodCommand::Batch(a)) => commands::batch::run(&a, &mut out).map(|_| ()),
            Command::Ctr(CtrCommand::Batch(a)) => commands::ctr::batch(&a, &mut out).map(|_| ()),
            _ => unreachable!("a batch command"),
        };
        match r {
            Ok(()) => check_batch_output(&lines, &out),
            Err(e) => Err(format!("the batch failed as a whole: {e:#}")),
        }
    })
}

#[test]
fn mutated_rod_batch_lines_give_a_line_each() {
    let dir = scratch("rod-batch");
    let file = dir.join("loads.jsonl");
    let scenario: &'static str = Box::leak(
        format!(
            "{}/../../scenarios/nitinol-rod.toml",
            env!("CARGO_MANIFEST_DIR")
        )
        .into_boxed_str(),
    );
    runner(40)
        .run(&mutated_lines(ROD_LINE, 100), |lines| {
            run_batch(vec!["rod", "batch", scenario, "--loads"], &file, lines)?
                .map_err(TestCaseError::fail)
        })
        .unwrap();
}

#[test]
fn mutated_ctr_batch_lines_give_a_line_each() {
    let dir = scratch("ctr-batch");
    let file = dir.join("cases.jsonl");
    let robot: &'static str = Box::leak(
        format!(
            "{}/../../scenarios/ctr-table1.toml",
            env!("CARGO_MANIFEST_DIR")
        )
        .into_boxed_str(),
    );
    runner(40)
        .run(&mutated_lines(CTR_LINE, 30), |lines| {
            run_batch(
                vec![
                    "ctr",
                    "batch",
                    robot,
                    "--integrator",
                    "rk4",
                    "--step",
                    "0.02",
                    "--jacobian",
                    "none",
                    "--cases",
                ],
                &file,
                lines,
            )?
            .map_err(TestCaseError::fail)
        })
        .unwrap();
}

/// Tokens of argument lists: flags of every solve/batch command and values, valid and not.
const FLAGS: &[&str] = &[
    "--method",
    "--nodes",
    "--magnus-order",
    "--omitted-equation",
    "--integrator",
    "--step",
    "--tolerance",
    "--max-iterations",
    "--newton-tolerance",
    "--stability",
    "--format",
    "--samples",
    "--at",
    "--compliance",
    "--jacobian",
    "--force",
    "--moment",
    "--wrench",
    "--q",
    "--unknowns",
    "--tensions",
    "--displacements",
];
const VALUES: &[&str] = &[
    "collocation",
    "shooting",
    "dp45",
    "rk4",
    "ab4",
    "rk45",
    "rk23",
    "nearest-tip",
    "nearest-base",
    "on",
    "off",
    "json",
    "table",
    "dp",
    "ivp-fd",
    "bvp-fd",
    "ift",
    "none",
    "0",
    "1",
    "-1",
    "2",
    "3",
    "4",
    "6",
    "1e-3",
    "0.05",
    "1e9",
    "1e-20",
    "nan",
    "inf",
    "-inf",
    "0,0,0",
    "1,2",
    "0,0,-0.4",
    "0,1.5,0",
    "0,0,-0.4,0,0,0",
    "0.3,-0.2,0.1,-0.25,-0.15,-0.05",
    "0,0,0,0,0,0",
    "1,2,3,4,5,6,7",
    "0,0.1,0.2",
    "0.1,0.5",
    "-0.1",
    "",
    ",",
    "1e400",
    "0,0,0,0,0",
];

fn tail() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(
        prop_oneof![
            3 => (0..FLAGS.len()).prop_map(|i| FLAGS[i].to_string()),
            4 => (0..VALUES.len()).prop_map(|i| VALUES[i].to_string()),
        ],
        0..7,
    )
}

#[test]
fn random_argument_lists_give_a_result_or_an_error() {
    let root = format!("{}/../../scenarios", env!("CARGO_MANIFEST_DIR"));
    let prefixes: Vec<Vec<String>> = vec![
        vec![
            "rod".into(),
            "solve".into(),
            format!("{root}/nitinol-rod-50deg.toml"),
        ],
        vec![
            "rod".into(),
            "solve".into(),
            format!("{root}/precurved-tube-gravity.toml"),
        ],
        vec![
            "ctr".into(),
            "solve".into(),
            format!("{root}/ctr-table1.toml"),
        ],
        vec![
            "tdcr".into(),
            "solve".into(),
            format!("{root}/tdcr-two-segment.toml"),
            "--tensions".into(),
            "0,0,0,3,1,0".into(),
        ],
        vec![
            "ctr".into(),
            "solve".into(),
            format!("{root}/ctr-table1.toml"),
            "--q".into(),
            "0.3,-0.2,0.1,-0.25,-0.15,-0.05".into(),
            "--integrator".into(),
            "rk4".into(),
        ],
    ];
    let prefix_count = prefixes.len();
    runner(2_800)
        .run(&(0..prefix_count, tail()), |(p, tail)| {
            let mut argv: Vec<String> = vec!["cosserat".into()];
            argv.extend(prefixes[p].iter().cloned());
            argv.extend(tail);
            let what = format!("{argv:?}");
            bounded(what, move || {
                let Ok(cli) = Cli::try_parse_from(&argv) else {
                    return;
                };
                let _ = match cli.command {
                    Command::Rod(RodCommand::Solve(a)) => commands::solve::run(&a).map(|_| ()),
                    Command::Ctr(CtrCommand::Solve(a)) => commands::ctr::solve(&a).map(|_| ()),
                    Command::Tdcr(crate::args::TdcrCommand::Solve(a)) => {
                        commands::tdcr::solve(&a).map(|_| ())
                    }
                    _ => Ok(()),
                };
            })
        })
        .unwrap();
}
