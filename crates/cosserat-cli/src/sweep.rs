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

    /// Appends `other`'s solves.
    pub fn append(&mut self, other: SetRun) {
        self.tips.extend(other.tips);
        self.seconds.extend(other.seconds);
        self.iterations += other.iterations;
        self.failures += other.failures;
        self.unstable += other.unstable;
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

/// Runs the whole set with one solver per worker thread.
pub fn run_set(
    settings: &Settings,
    rod: &Rod,
    set: &[Wrench],
    ramp_steps: usize,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<SetRun> {
    // Validate the settings once on this thread so errors are reported, not panicked.
    solvers::build(settings, rod)?;
    let parts: Vec<SetRun> = pool.install(|| {
        set.par_iter()
            .map_init(
                || solvers::build(settings, rod).expect("settings validated above"),
                |solver, w| {
                    let run = run_sequence(solver.as_mut(), None, w, ramp_steps);
                    bar.inc(1);
                    run
                },
            )
            .collect()
    });
    let mut all = SetRun::default();
    for p in parts {
        all.append(p);
    }
    Ok(all)
}

/// The whole set on this thread twice over, wrench by wrench: each ramp once without and once
/// with the stability test after every solve (two solvers, each warm-started from its own
/// ramp), so that both runs see the same machine. Returns `(off, on)`.
pub fn run_set_stability_pair(
    settings: &Settings,
    rod: &Rod,
    set: &[Wrench],
    ramp_steps: usize,
) -> Result<(SetRun, SetRun)> {
    let mut solver_off = solvers::build(settings, rod)?;
    let mut solver_on = solvers::build(settings, rod)?;
    let model = RodModel::new(rod.clone());
    let mut test = RodStability::new(&model)?;
    let (mut off, mut on) = (SetRun::default(), SetRun::default());
    for w in set {
        off.append(run_sequence(solver_off.as_mut(), None, w, ramp_steps));
        on.append(run_sequence(
            solver_on.as_mut(),
            Some(&mut test),
            w,
            ramp_steps,
        ));
    }
    Ok((off, on))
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
