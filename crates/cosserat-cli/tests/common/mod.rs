//! Helpers shared by the end-to-end tests of the `cosserat` binary.
#![allow(dead_code)] // each test binary uses some of these helpers

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cosserat"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A fresh per-process scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cosserat-cli-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Stdout as JSON, after asserting success (stderr in the message otherwise).
pub fn stdout_json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Each line of stdout as JSON (a batch's output).
pub fn stdout_lines(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("each stdout line is JSON"))
        .collect()
}

/// A JSON matrix (rows) of the given shape.
pub fn matrix(v: &Value, rows: usize, cols: usize) -> Vec<Vec<f64>> {
    let m: Vec<Vec<f64>> = v
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(m.len(), rows);
    assert!(m.iter().all(|r| r.len() == cols));
    m
}

/// `‖a − b‖_F / ‖b‖_F`.
pub fn relative_frobenius(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let (mut d, mut n) = (0.0, 0.0);
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.iter().zip(rb) {
            d += (x - y) * (x - y);
            n += y * y;
        }
    }
    (d / n).sqrt()
}

/// A JSON output's `settings` object as the flags that produced it (`max_iterations` →
/// `--max-iterations 50`).
pub fn settings_as_flags(settings: &Value) -> Vec<String> {
    let mut flags = Vec::new();
    for (key, value) in settings.as_object().expect("settings is an object") {
        flags.push(format!("--{}", key.replace('_', "-")));
        flags.push(match value {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        });
    }
    flags
}
