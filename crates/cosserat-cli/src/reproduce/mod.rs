//! `cosserat reproduce PAPER`: a registry of named experiments per paper. Each experiment writes
//! its tables (Markdown and CSV) and figures (SVG) into the output directory and returns a short
//! summary; the run ends with a `README.md` there listing what was produced and how.

pub mod collocation;
pub mod jacobians;
mod table;

pub use table::Table;

use anyhow::{Result, bail};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What an experiment may use.
pub struct Context {
    /// Output directory (exists).
    pub out: PathBuf,
    /// Worker pool for independent load sequences.
    pub pool: rayon::ThreadPool,
    /// Its size.
    pub threads: usize,
}

/// What an experiment produced.
#[derive(Default)]
pub struct Outcome {
    /// Text for the terminal and the output README.
    pub summary: String,
    /// Files written, relative to the output directory, with a one-line description each.
    pub files: Vec<(String, String)>,
}

impl Outcome {
    /// Writes `contents` to `name` in the output directory and records it.
    pub fn write(&mut self, ctx: &Context, name: &str, what: &str, contents: &str) -> Result<()> {
        let path = ctx.out.join(name);
        std::fs::write(&path, contents)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        self.files.push((name.to_string(), what.to_string()));
        Ok(())
    }

    /// Records a file written by someone else (a figure).
    pub fn record(&mut self, name: &str, what: &str) {
        self.files.push((name.to_string(), what.to_string()));
    }
}

/// One named experiment.
pub struct Experiment {
    /// Short name (`table1`, `work-precision`, …).
    pub name: &'static str,
    /// What it reproduces.
    pub title: &'static str,
    /// Runs it.
    pub run: fn(&Context) -> Result<Outcome>,
}

/// One paper and its experiments.
pub struct Paper {
    /// Name used on the command line.
    pub name: &'static str,
    /// Citation.
    pub citation: &'static str,
    /// Its experiments, in run order.
    pub experiments: &'static [Experiment],
}

/// Every paper that can be reproduced.
pub const PAPERS: &[Paper] = &[collocation::PAPER, jacobians::PAPER];

/// Runs `paper`'s experiments (all, or those named in `only`) into `out`; returns terminal text.
pub fn run(paper: &str, out: &Path, threads: usize, only: &[String]) -> Result<String> {
    let Some(paper) = PAPERS.iter().find(|p| p.name == paper) else {
        let names: Vec<&str> = PAPERS.iter().map(|p| p.name).collect();
        bail!("unknown paper {paper:?}; known: {}", names.join(", "));
    };
    for name in only {
        if !paper.experiments.iter().any(|e| e.name == name) {
            let names: Vec<&str> = paper.experiments.iter().map(|e| e.name).collect();
            bail!(
                "{} has no experiment {name:?}; it has: {}",
                paper.name,
                names.join(", ")
            );
        }
    }
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", out.display()))?;
    let pool = crate::sweep::pool(threads)?;
    let ctx = Context {
        out: out.to_path_buf(),
        threads: pool.current_num_threads(),
        pool,
    };
    let started = Instant::now();
    let mut text = String::new();
    let mut readme = format!(
        "# Reproduction: {}\n\nProduced by `cosserat reproduce {}` (cosserat {}).\n\n\
         - machine: {}\n- worker threads: {} (timings are per solve, measured on the thread that \
         ran it)\n\n",
        paper.citation,
        paper.name,
        env!("CARGO_PKG_VERSION"),
        crate::commands::bench::machine(),
        ctx.threads
    );
    for e in paper.experiments {
        if !only.is_empty() && !only.iter().any(|n| n == e.name) {
            continue;
        }
        let t = Instant::now();
        let outcome = (e.run)(&ctx)?;
        let seconds = t.elapsed().as_secs_f64();
        writeln!(
            text,
            "== {} — {} ({seconds:.1} s)\n{}",
            e.name, e.title, outcome.summary
        )?;
        writeln!(
            readme,
            "## {} — {}\n\n```text\n{}```\n",
            e.name, e.title, outcome.summary
        )?;
        for (file, what) in &outcome.files {
            writeln!(readme, "- [`{file}`]({file}): {what}")?;
        }
        writeln!(readme, "\n(run time {seconds:.1} s)\n")?;
    }
    let total = started.elapsed().as_secs_f64();
    writeln!(readme, "Total run time: {total:.1} s.")?;
    std::fs::write(out.join("README.md"), readme)
        .map_err(|e| anyhow::anyhow!("cannot write README.md: {e}"))?;
    writeln!(
        text,
        "wrote {} ({total:.1} s)",
        out.join("README.md").display()
    )?;
    Ok(text)
}
