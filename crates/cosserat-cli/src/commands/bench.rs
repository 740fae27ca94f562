//! `cosserat bench rod`: solve rate and accuracy of the rod solvers on the collocation paper's
//! 2,187-solve set (`CONVENTIONS.md`), one thread, warm-started ramps, against a tight shooting
//! reference. Rates are medians over repeats; accuracy is that of the first repeat.

use crate::args::BenchRodArgs;
use crate::scenario::Scenario;
use crate::solvers::{self, Settings};
use crate::sweep::{self, SetRun};
use anyhow::{Result, bail};
use cosserat::metrics::{PAPER_RAMP_STEPS, paper_load_set};
use std::io::Write;

/// Tolerance of the Dormand–Prince reference solves.
pub const REFERENCE_TOLERANCE: f64 = 1e-13;

/// The paper's rod (`scenarios/nitinol-rod.toml`), built in so the commands run without files.
pub const NITINOL_ROD: &str = include_str!("../../../../scenarios/nitinol-rod.toml");

/// The reference settings of the accuracy columns.
pub fn reference_settings() -> Settings {
    Settings::Shooting {
        integrator: "dp45",
        steps: None,
        tolerance: Some(REFERENCE_TOLERANCE),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The configurations benchmarked: the defaults of each solver and the paper's settings.
fn configurations() -> Vec<Settings> {
    let mut list = Vec::new();
    for nodes in [6, 10] {
        for magnus_order in [4, 6] {
            list.push(Settings::collocation(nodes, magnus_order));
        }
        list.push(Settings::paper_collocation(nodes, 6));
    }
    list.push(Settings::Shooting {
        integrator: "dp45",
        steps: None,
        tolerance: Some(solvers::DEFAULT_DP45_TOLERANCE),
    });
    for integrator in ["rk4", "ab4"] {
        list.push(Settings::Shooting {
            integrator,
            steps: Some(solvers::DEFAULT_FIXED_STEPS),
            tolerance: None,
        });
    }
    list
}

/// CPU model, visible cores and build profile, for benchmark headers.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    format!("{cpu}, {cores} cores visible, {profile} build")
}

/// Runs the benchmark and prints its table to `out`.
pub fn run(args: &BenchRodArgs, out: &mut dyn Write) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let scenario = match &args.scenario {
        Some(path) => Scenario::load(path)?,
        None => Scenario::parse(NITINOL_ROD, "nitinol-rod")?,
    };
    let rod = &scenario.rod;
    let set = paper_load_set();
    let pool = sweep::pool(1)?;
    let hidden = indicatif::ProgressBar::hidden();
    writeln!(
        out,
        "cosserat bench rod: {} ({} wrenches × {PAPER_RAMP_STEPS} ramp steps = {} solves, warm-started)",
        scenario.name,
        set.len(),
        set.len() * PAPER_RAMP_STEPS
    )?;
    writeln!(out, "machine: {}, 1 thread", machine())?;
    let reference_settings = reference_settings();
    let reference = sweep::run_set(
        &reference_settings,
        rod,
        &set,
        PAPER_RAMP_STEPS,
        &pool,
        &hidden,
    )?;
    if reference.failures > 0 {
        bail!(
            "the reference ({reference_settings}) failed on {} solves",
            reference.failures
        );
    }
    writeln!(out, "reference: {reference_settings}\n")?;
    writeln!(
        out,
        "{:<52} {:>10} {:>7} {:>10} {:>10} {:>10} {:>10} {:>5}",
        "solver", "solves/s", "iter", "mean e_p%", "max e_p%", "mean e_r°", "max e_r°", "fail"
    )?;
    for settings in configurations() {
        let runs: Vec<SetRun> = (0..args.repeats)
            .map(|_| sweep::run_set(&settings, rod, &set, PAPER_RAMP_STEPS, &pool, &hidden))
            .collect::<Result<_>>()?;
        let first = &runs[0];
        let (ep_mean, ep_max, er_mean, er_max) = sweep::errors(first, &reference, rod.length());
        writeln!(
            out,
            "{:<52} {:>10.0} {:>7.2} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>5}",
            settings.to_string(),
            median(runs.iter().map(SetRun::rate).collect()),
            first.mean_iterations(),
            ep_mean,
            ep_max,
            er_mean,
            er_max,
            first.failures
        )?;
    }
    writeln!(
        out,
        "\nsolves/s: median over {} repeats of (solves / summed solver time); iter: mean Newton \
         iterations per solve; e_p, e_r against the reference (CONVENTIONS.md)",
        args.repeats
    )?;
    Ok(())
}
