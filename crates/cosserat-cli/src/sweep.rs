//! The collocation paper's benchmark protocol over a load set: each wrench is reached from the
//! straight rod in equal ramp steps, each step warm-started from the previous one. Independent
//! wrench sequences run in parallel on a rayon pool; results come back in input order, and each
//! solve is timed on the thread that ran it.

use crate::solvers::{self, Settings};
use anyhow::{Result, anyhow};
use cosserat::jacobian::{RodModel, RodStability};
use cosserat::{Rod, RodSolver, Wrench};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::IsometryMatrix3;
use rayon::prelude::*;
use std::time::Instant;

/// What one pass over a load set produced, in input order (wrench-major, ramp step minor).
#[derive(Clone, Debug, Default)]
pub struct SetRun {
    /// Tip pose of every solve (`None` where it failed).
    pub tips: Vec<Option<IsometryMatrix3<f64>>>,
    /// Solver seconds of each solve.
    pub seconds: Vec<f64>,
    /// Newton/LM iterations over all solves.
    pub iterations: usize,
    /// Solves that did not converge.
    pub failures: usize,
    /// Solves found unstable, when the stability test ran.
    pub unstable: usize,
}

impl SetRun {
    /// Solves per second of summed solver time (one thread's rate).
    pub fn rate(&self) -> f64 {
        self.seconds.len() as f64 / self.seconds.iter().sum::<f64>()
    }

    /// Mean iterations per solve.
    pub fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.seconds.len().max(1) as f64
    }
}

/// One wrench's ramp on an existing solver; with `stability`, each solve is followed by the
/// stability test (as `rod solve` and `rod batch` do by default), timed with it.
pub fn run_sequence(
    solver: &mut dyn RodSolver,
    mut stability: Option<&mut RodStability<'_>>,
    wrench: &Wrench,
    ramp_steps: usize,
) -> SetRun {
    let mut run = SetRun::default();
    solver.reset();
    for k in 1..=ramp_steps {
        let load = wrench.scaled(k as f64 / ramp_steps as f64);
        let start = Instant::now();
        let mut result = solver.solve(&load);
        if let (Ok(_), Some(test)) = (&result, stability.as_deref_mut()) {
            match test.test(solver, &load) {
                Ok(verdict) => run.unstable += usize::from(!verdict.stable),
                Err(e) => result = Err(e),
            }
        }
        run.seconds.push(start.elapsed().as_secs_f64());
        match result {
            Ok(stats) => {
                run.iterations += stats.iterations;
                run.tips.push(Some(solver.world_from_tip()));
            }
            Err(_) => {
                run.failures += 1;
                run.tips.push(None);
                solver.reset();
            }
        }
    }
    run
}

/// A progress bar on stderr that draws only when stderr is a terminal.
pub fn progress(len: u64, message: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{msg:<40} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_string());
    bar
}

/// A rayon pool of `threads` workers (0: all cores).
pub fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow!("cannot start {threads} worker threads: {e}"))
}

/// Runs the whole set with one solver per worker thread (and, with `stability`, the stability
/// test after every solve).
pub fn run_set(
    settings: &Settings,
    rod: &Rod,
    set: &[Wrench],
    ramp_steps: usize,
    stability: bool,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<SetRun> {
    // Validate the settings once on this thread so errors are reported, not panicked.
    solvers::build(settings, rod)?;
    let model = RodModel::new(rod.clone());
    RodStability::new(&model)?;
    let parts: Vec<SetRun> = pool.install(|| {
        set.par_iter()
            .map_init(
                || {
                    let solver = solvers::build(settings, rod).expect("settings validated above");
                    let test = RodStability::new(&model).expect("model validated above");
                    (solver, test)
                },
                |(solver, test), w| {
                    let run =
                        run_sequence(solver.as_mut(), stability.then_some(test), w, ramp_steps);
                    bar.inc(1);
                    run
                },
            )
            .collect()
    });
    let mut all = SetRun::default();
    for p in parts {
        all.tips.extend(p.tips);
        all.seconds.extend(p.seconds);
        all.iterations += p.iterations;
        all.failures += p.failures;
        all.unstable += p.unstable;
    }
    Ok(all)
}

/// Mean and max of e_p (%) and e_r (°) of `run` against `reference`, over the solves that both
/// converged: `(mean e_p, max e_p, mean e_r, max e_r)`.
pub fn errors(run: &SetRun, reference: &SetRun, length: f64) -> (f64, f64, f64, f64) {
    let (mut ep_sum, mut ep_max, mut er_sum, mut er_max, mut n) =
        (0.0, 0.0f64, 0.0, 0.0f64, 0usize);
    for (tip, reference) in run.tips.iter().zip(&reference.tips) {
        if let (Some(tip), Some(reference)) = (tip, reference) {
            let (ep, er) = cosserat::metrics::pose_errors(tip, reference, length);
            ep_sum += ep;
            er_sum += er;
            ep_max = ep_max.max(ep);
            er_max = er_max.max(er);
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    (ep_sum / n, ep_max, er_sum / n, er_max)
}
