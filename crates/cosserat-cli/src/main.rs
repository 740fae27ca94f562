//! The `cosserat` command: a thin layer over the `cosserat` library.
//!
//! Raw arguments ([`args`]) are validated into library options ([`solvers`], [`scenario`]), the
//! library solves, and [`output`] / [`plot`] render the results. Every error reaches the user as
//! one line on stderr and a non-zero exit code.

mod args;
mod commands;
mod compliance;
#[cfg(test)]
mod fuzz;
mod lines;
mod output;
mod plot;
mod reproduce;
// The file formats live in `cosserat-files` (shared with the Python package); these names keep
// the commands' `crate::scenario::…` / `crate::robot::…` paths.
use cosserat_files as robot;
use cosserat_files as scenario;
mod solvers;
mod sweep;

use args::{BenchCommand, Cli, Command, CtrCommand, RodCommand, TdcrCommand};
use clap::Parser;
use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            // `{:#}` joins the context chain into one line: "scenario x.toml: radius must be …".
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let stdout = std::io::stdout();
    match cli.command {
        Command::Rod(RodCommand::Solve(a)) => {
            let text = commands::solve::run(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Rod(RodCommand::Batch(a)) => {
            let mut out = std::io::BufWriter::new(stdout.lock());
            let (summary, settings) = commands::batch::run(&a, &mut out)?;
            drop(out);
            return Ok(finish_batch(
                "rod batch",
                "by load continuation",
                &summary,
                &settings,
            ));
        }
        Command::Demo(a) => {
            let text = commands::demo::run(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Bench(BenchCommand::Rod(a)) => {
            commands::bench::run(&a, &mut stdout.lock())?;
        }
        Command::Bench(BenchCommand::Ctr(a)) => {
            commands::bench::ctr(&a, &mut stdout.lock())?;
        }
        Command::Bench(BenchCommand::CtrCold(a)) => {
            commands::bench_cold::run(&a, &mut stdout.lock())?;
        }
        Command::Bench(BenchCommand::TdcrWarm(a)) => {
            commands::bench_tdcr::run(&a, &mut stdout.lock())?;
        }
        Command::Ctr(CtrCommand::Solve(a)) => {
            let text = commands::ctr::solve(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Ctr(CtrCommand::Batch(a)) => {
            let mut out = std::io::BufWriter::new(stdout.lock());
            let (summary, settings) = commands::ctr::batch(&a, &mut out)?;
            drop(out);
            return Ok(finish_batch("ctr batch", "snapped", &summary, &settings));
        }
        Command::Tdcr(TdcrCommand::Solve(a)) => {
            let text = commands::tdcr::solve(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Tdcr(TdcrCommand::Batch(a)) => {
            let mut out = std::io::BufWriter::new(stdout.lock());
            let (summary, settings) = commands::tdcr::batch(&a, &mut out)?;
            drop(out);
            return Ok(finish_batch(
                "tdcr batch",
                "by continuation",
                &summary,
                &settings,
            ));
        }
        Command::Tdcr(TdcrCommand::Figure(a)) => {
            let text = commands::tdcr::figure(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Ctr(CtrCommand::Servo(a)) => {
            let text = commands::ctr_servo::servo(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Reproduce(a) => {
            let out = a
                .out
                .unwrap_or_else(|| format!("target/reproduce/{}", a.paper).into());
            let text = reproduce::run(&a.paper, &out, a.threads, &a.only)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The summary line of a batch on stderr, and its exit code (non-zero when a line produced no
/// solution): the same for every robot type.
fn finish_batch(
    command: &str,
    continued: &str,
    summary: &lines::BatchSummary,
    settings: &str,
) -> ExitCode {
    eprintln!("{}", summary.line(command, continued, settings));
    match summary.failure_message() {
        Some(m) => {
            eprintln!("error: {m}");
            ExitCode::FAILURE
        }
        None => ExitCode::SUCCESS,
    }
}
