//! The `cosserat` command: a thin layer over the `cosserat` library.
//!
//! Raw arguments ([`args`]) are validated into library options ([`solvers`], [`scenario`]), the
//! library solves, and [`output`] / [`plot`] render the results. Every error reaches the user as
//! one line on stderr and a non-zero exit code.

mod args;
mod commands;
mod compliance;
mod output;
mod plot;
mod reproduce;
// The file formats live in `cosserat-files` (shared with the Python package); these names keep
// the commands' `crate::scenario::…` / `crate::robot::…` paths.
use cosserat_files as robot;
use cosserat_files as scenario;
mod solvers;
mod sweep;

use args::{BenchCommand, Cli, Command, CtrCommand, RodCommand};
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
            let summary = commands::batch::run(&a, &mut out)?;
            drop(out);
            eprintln!("{}", summary.line());
            if summary.errors() > 0 {
                eprintln!(
                    "error: {} of {} lines produced no solution (see their \"error\" objects)",
                    summary.errors(),
                    summary.lines
                );
                return Ok(ExitCode::FAILURE);
            }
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
        Command::Ctr(CtrCommand::Solve(a)) => {
            let text = commands::ctr::solve(&a)?;
            stdout.lock().write_all(text.as_bytes())?;
        }
        Command::Ctr(CtrCommand::Batch(a)) => {
            let mut out = std::io::BufWriter::new(stdout.lock());
            let (lines, failures) = commands::ctr::batch(&a, &mut out)?;
            drop(out);
            if failures > 0 {
                eprintln!("error: {failures} of {lines} lines produced no solution");
                return Ok(ExitCode::FAILURE);
            }
        }
        Command::Ctr(CtrCommand::Servo(a)) => {
            let text = commands::ctr::servo(&a)?;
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
