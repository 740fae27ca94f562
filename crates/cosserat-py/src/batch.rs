//! The one batch path of every robot's `solve_many`: rows in contiguous chunks on a rayon
//! pool made per call (the GIL released), each chunk one core solver warm-started along its
//! rows, a failed warm row retried once cold, a row that still fails written as data (NaN,
//! `converged` False, its `reason`), and the columns returned as a dict of numpy arrays.
//!
//! A robot supplies [`Rows`] (reset and solve one row into a [`Table`]) and the table's
//! columns; [`run`] does the rest. The actuated robots (CTR, TDCR), whose solvers fill the one
//! core `RobotSolution`, share all of it ([`RobotBatch`] over a [`RobotSolver`]) but reading and
//! checking their actuations and building a chunk's solver.

use crate::convert::{Array, chain, push_pose, push_rows, to_numpy, value_error};
use crate::vocabulary::{jacobian_method, loads};
use cosserat::ctr::{CtrError, CtrSolver};
use cosserat::jacobian::{JacobianMethod, Stability};
use cosserat::robot::RobotJacobians;
use cosserat::tdcr::{TdcrError, TdcrSolver};
use cosserat::{SolveError as CoreSolveError, Wrench};
use nalgebra::IsometryMatrix3;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::ops::Range;

/// The dtype a column becomes in numpy.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    F64,
    Bool,
    I64,
}

/// A named column: each row an array of `shape`, kept as float64 (exact for bools and for
/// counts below 2⁵³) and given its `kind` when it becomes a numpy array.
#[derive(Clone)]
struct Column {
    name: &'static str,
    shape: Vec<usize>,
    kind: Kind,
    data: Vec<f64>,
}

/// Named columns of rows (a batch's outputs, or a solve's samples along s): a row gives each
/// column its values; [`Table::end_row`] gives the columns it left out NaN (False, 0), so a
/// failed row writes only what it knows.
#[derive(Clone, Default)]
pub struct Table {
    columns: Vec<Column>,
    reason: Vec<String>,
    rows: usize,
}

impl Table {
    /// A float64 column whose rows have `shape`.
    pub fn f64(self, name: &'static str, shape: &[usize]) -> Self {
        self.add(name, shape, Kind::F64)
    }

    /// A bool column whose rows have `shape`.
    pub fn bool(self, name: &'static str, shape: &[usize]) -> Self {
        self.add(name, shape, Kind::Bool)
    }

    /// An int64 column of one number a row.
    pub fn i64(self, name: &'static str) -> Self {
        self.add(name, &[], Kind::I64)
    }

    fn add(mut self, name: &'static str, shape: &[usize], kind: Kind) -> Self {
        let (shape, data) = (shape.to_vec(), Vec::new());
        self.columns.push(Column {
            name,
            shape,
            kind,
            data,
        });
        self
    }

    /// The batch columns every robot returns: `tip_pose` (4, 4), `jacobian` (6, m) with
    /// `jacobian_columns = Some(m)`, `compliance` (6, 6) with `compliance`, `converged`,
    /// `stable` (1.0 / 0.0 / NaN where the test did not run), `stability_margin`, `unknowns`
    /// (`unknowns`,), `residual` and `iterations`.
    pub fn batch(jacobian_columns: Option<usize>, compliance: bool, unknowns: usize) -> Self {
        let mut t = Table::default().f64("tip_pose", &[4, 4]);
        if let Some(m) = jacobian_columns {
            t = t.f64("jacobian", &[6, m]);
        }
        if compliance {
            t = t.f64("compliance", &[6, 6]);
        }
        t.bool("converged", &[])
            .f64("stable", &[])
            .f64("stability_margin", &[])
            .f64("unknowns", &[unknowns])
            .f64("residual", &[])
            .i64("iterations")
    }

    /// [`Table::batch`] for an actuated robot (CTR, TDCR): `jacobian` (6, m) and `compliance`
    /// with `jacobian_columns = Some(m)`, and the columns of the core's `RobotSolution` every
    /// such robot fills: `tip_arc_length`, `snapped` (NaN: no snap), `cold`, `warm_fallback`,
    /// `continuation_steps`.
    pub fn robot_batch(jacobian_columns: Option<usize>, unknowns: usize) -> Self {
        Self::batch(jacobian_columns, jacobian_columns.is_some(), unknowns)
            .f64("tip_arc_length", &[])
            .f64("snapped", &[])
            .bool("cold", &[])
            .bool("warm_fallback", &[])
            .i64("continuation_steps")
    }

    fn column(&mut self, name: &str, kind: Kind) -> &mut Vec<f64> {
        let c = self.columns.iter_mut().find(|c| c.name == name);
        let c = c.unwrap_or_else(|| panic!("no column {name:?} in this table"));
        assert!(c.kind == kind, "column {name:?} has another dtype");
        &mut c.data
    }

    /// Row values of float64 column `name`.
    pub fn put(&mut self, name: &str, values: &[f64]) {
        self.column(name, Kind::F64).extend_from_slice(values);
    }

    /// Row values of bool column `name`.
    pub fn put_bools(&mut self, name: &str, values: &[bool]) {
        let c = self.column(name, Kind::Bool);
        c.extend(values.iter().map(|&b| f64::from(u8::from(b))));
    }

    /// A row value of int64 column `name`.
    pub fn put_int(&mut self, name: &str, value: usize) {
        self.column(name, Kind::I64).push(value as f64);
    }

    /// A pose (4 × 4) into column `name`.
    pub fn put_pose(&mut self, name: &str, pose: &IsometryMatrix3<f64>) {
        push_pose(self.column(name, Kind::F64), pose);
    }

    /// A matrix, row by row, into column `name`.
    pub fn put_matrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
        &mut self,
        name: &str,
        m: &nalgebra::Matrix<f64, R, C, S>,
    ) {
        push_rows(self.column(name, Kind::F64), m);
    }

    /// The columns of [`Table::batch`] a converged row gives besides its sensitivities.
    pub fn put_solution(
        &mut self,
        world_from_tip: &IsometryMatrix3<f64>,
        iterations: usize,
        residual_norm: f64,
        stability: Option<&Stability>,
        unknowns: &[f64],
    ) {
        self.put_pose("tip_pose", world_from_tip);
        self.put_bools("converged", &[true]);
        self.put("stable", &[stable_value(stability)]);
        self.put(
            "stability_margin",
            &[stability.map_or(f64::NAN, |s| s.margin)],
        );
        self.put("unknowns", unknowns);
        self.put("residual", &[residual_norm]);
        self.put_int("iterations", iterations);
    }

    /// The columns of [`Table::robot_batch`] of a converged row of any robot: its solution and,
    /// where `computed`, its tip `jacobian` and `compliance`.
    pub fn put_robot(&mut self, out: &RobotJacobians, computed: bool) {
        let s = &out.solution;
        self.put_solution(
            &s.world_from_tip,
            s.iterations,
            s.report.residual_norm,
            s.stability.as_ref(),
            &s.unknowns,
        );
        self.put("tip_arc_length", &[s.tip_arc_length]);
        self.put("snapped", &[s.snapped.unwrap_or(f64::NAN)]);
        self.put_bools("cold", &[s.cold]);
        self.put_bools("warm_fallback", &[s.warm_fallback]);
        self.put_int("continuation_steps", s.continuation_steps);
        if computed {
            let x = &out.sensitivities;
            self.put_matrix("jacobian", &x.tip.jacobian);
            self.put_matrix("compliance", &x.tip.compliance);
        }
    }

    /// Ends a row: columns it gave no value get NaN (False, 0); `reason` is "" for a row that
    /// converged.
    pub fn end_row(&mut self, reason: String) {
        self.rows += 1;
        for c in &mut self.columns {
            let fill = if c.kind == Kind::F64 { f64::NAN } else { 0.0 };
            let width: usize = c.shape.iter().product();
            c.data.resize(width * self.rows, fill);
        }
        self.reason.push(reason);
    }

    /// A failed row: its `iterations` and `residual` where the solve ran, and its `reason`.
    pub fn fail_row(&mut self, e: RowError) {
        self.put_int("iterations", e.iterations);
        self.put("residual", &[e.residual_norm]);
        self.end_row(e.reason);
    }

    /// `other`'s rows after this table's (the same columns).
    fn append(&mut self, other: Table) {
        for (c, o) in self.columns.iter_mut().zip(other.columns) {
            c.data.extend(o.data);
        }
        self.reason.extend(other.reason);
        self.rows += other.rows;
    }

    /// The columns as a dict of numpy arrays, the row axis first, and with `reason` the rows'
    /// reasons as a list of str.
    pub fn into_dict(self, py: Python<'_>, reason: bool) -> PyResult<Py<PyDict>> {
        let d = PyDict::new(py);
        for c in self.columns {
            let shape: Vec<usize> = std::iter::once(self.rows).chain(c.shape).collect();
            let a = match c.kind {
                Kind::F64 => to_numpy(py, c.data, &shape)?,
                Kind::Bool => to_numpy(py, c.data.iter().map(|&x| x != 0.0).collect(), &shape)?,
                Kind::I64 => to_numpy(py, c.data.iter().map(|&x| x as i64).collect(), &shape)?,
            };
            d.set_item(c.name, a)?;
        }
        if reason {
            d.set_item("reason", self.reason)?;
        }
        Ok(d.unbind())
    }
}

/// The stability verdict as a number: 1.0 stable (no conjugate point along s), 0.0 unstable,
/// NaN where the test did not run. Under a tip moment the loads are not conservative and the
/// verdict is the divergence test only (`cosserat::jacobian::stability`).
pub fn stable_value(stability: Option<&Stability>) -> f64 {
    match stability.map(|s| s.stable) {
        Some(true) => 1.0,
        Some(false) => 0.0,
        None => f64::NAN,
    }
}

/// Why a row failed: its message, and the iterations and residual norm where a solve ran.
pub struct RowError {
    /// The error and its causes on one line.
    pub reason: String,
    /// Iterations spent (0 where no Newton iteration ran to its end).
    pub iterations: usize,
    /// The residual norm reached (NaN where unknown).
    pub residual_norm: f64,
}

impl RowError {
    /// `reason` with the statistics of `solve` where it did not converge.
    pub fn new(reason: String, solve: Option<&CoreSolveError>) -> Self {
        let (iterations, residual_norm) = match solve {
            Some(CoreSolveError::DidNotConverge {
                iterations,
                residual_norm,
                ..
            }) => (*iterations, *residual_norm),
            _ => (0, f64::NAN),
        };
        Self {
            reason,
            iterations,
            residual_norm,
        }
    }
}

/// A robot's core solver as the batch loop drives it.
pub trait Rows {
    /// Forgets the warm state: the next row is solved cold, from the straight robot.
    fn reset(&mut self);

    /// Solves row `i` (warm from the last row's solution unless reset) and, if it converges,
    /// gives `out` the row's values (without ending the row).
    fn solve(&mut self, i: usize, out: &mut Table) -> Result<(), RowError>;

    /// What a failed row `i` knows anyway (e.g. the CTR's tip arc length); nothing by default.
    fn failed(&self, _i: usize, _out: &mut Table) {}
}

/// The solver of an actuated robot (CTR, TDCR) as the binding drives it: both fill the core's
/// one `RobotJacobians`, so a single solve and a batch row are one code for both.
pub trait RobotSolver {
    /// The robot's error.
    type Error: std::error::Error;

    /// Forgets the warm state: the next solve is cold, from the straight robot.
    fn reset(&mut self);

    /// Solves `actuation` under `w` into `out.solution` and, with a `method`, computes the
    /// sensitivities into `out.sensitivities` (returns whether it did).
    fn solve_robot(
        &mut self,
        method: Option<JacobianMethod>,
        actuation: &[f64],
        w: &Wrench,
        out: &mut RobotJacobians,
    ) -> Result<bool, Self::Error>;

    /// The solve's failure in `e`, where it is one (a failed row's iterations and residual).
    fn solve_error(e: &Self::Error) -> Option<&CoreSolveError>;
}

/// [`RobotSolver`] by the robot solver's own methods of those names.
macro_rules! robot_solver {
    ($solver:ty, $error:ident) => {
        impl RobotSolver for $solver {
            type Error = $error;
            fn reset(&mut self) {
                <$solver>::reset(self);
            }
            fn solve_robot(
                &mut self,
                method: Option<JacobianMethod>,
                a: &[f64],
                w: &Wrench,
                out: &mut RobotJacobians,
            ) -> Result<bool, $error> {
                match method {
                    Some(m) => self.compute_into(m, a, w, out)?,
                    None => self.solve_into(a, w, &mut out.solution)?,
                }
                Ok(method.is_some())
            }
            fn solve_error(e: &$error) -> Option<&CoreSolveError> {
                match e {
                    $error::Solve(s) => Some(s),
                    _ => None,
                }
            }
        }
    };
}
robot_solver!(CtrSolver<'_>, CtrError);
robot_solver!(TdcrSolver<'_>, TdcrError);

/// The batch of an actuated robot (CTR, TDCR): its actuations (rows of `width`), each row's
/// load and tip arc length (a failed row has it too), and how the rows are solved.
pub struct RobotBatch {
    actuation: Vec<f64>,
    width: usize,
    loads: Vec<Wrench>,
    tip_arc_length: Vec<f64>,
    method: Option<JacobianMethod>,
    warm: bool,
}

/// The tip load keywords `force`, `moment` and `wrench`.
pub type LoadKeywords<'a, 'py> = [Option<&'a Bound<'py, PyAny>>; 3];

impl RobotBatch {
    /// Reads a batch: the rows (B, `width`) of the actuation `name`, each checked by `row`,
    /// which gives its tip arc length (ValueError names the first invalid row: `q[1] = [...]:
    /// …`); their loads ([`loads`] of `force`, `moment`, `wrench`); the Jacobian method.
    pub fn read<E: std::fmt::Display>(
        name: &str,
        actuation: &Bound<'_, PyAny>,
        width: usize,
        row: impl Fn(&[f64]) -> Result<f64, E>,
        [force, moment, wrench]: LoadKeywords<'_, '_>,
        jacobian: Option<&str>,
        warm: bool,
    ) -> PyResult<Self> {
        let actuation = Array::rows(actuation, name, width, None)?;
        let mut tip_arc_length = Vec::with_capacity(actuation.len() / width);
        for (i, r) in actuation.chunks(width).enumerate() {
            let s = row(r).map_err(|e| value_error(format!("{name}[{i}] = {r:?}: {e}")))?;
            tip_arc_length.push(s);
        }
        Ok(Self {
            loads: loads(force, moment, wrench, Some(tip_arc_length.len()))?,
            method: jacobian_method(jacobian)?,
            actuation,
            width,
            tip_arc_length,
            warm,
        })
    }

    /// Solves the batch ([`run`]) with `unknowns` unknowns a row: `chunk` builds a chunk's
    /// solver and gives it to [`Self::solve_chunk`]; an error building it becomes Python's by
    /// `to_py`.
    pub fn run<E: Send>(
        &self,
        py: Python<'_>,
        unknowns: usize,
        threads: Option<usize>,
        chunk: impl Fn(Range<usize>, &mut Table) -> Result<(), E> + Sync,
        to_py: impl Fn(Python<'_>, &E) -> PyErr,
    ) -> PyResult<Py<PyDict>> {
        let columns = Table::robot_batch(self.method.map(|_| self.width), unknowns);
        run(
            py,
            columns,
            self.tip_arc_length.len(),
            threads,
            chunk,
            to_py,
        )
    }

    /// Solves the rows `range` by `solver`, the chunk's own, into `out` ([`solve_rows`]).
    pub fn solve_chunk<S: RobotSolver>(&self, solver: S, range: Range<usize>, out: &mut Table) {
        let mut rows = RobotRows {
            solver,
            batch: self,
            out: RobotJacobians::empty(),
        };
        solve_rows(&mut rows, range, self.warm, out);
    }
}

/// A chunk of a robot batch: its solver and the last row's solution (the next one's storage).
struct RobotRows<'a, S> {
    solver: S,
    batch: &'a RobotBatch,
    out: RobotJacobians,
}

impl<S: RobotSolver> Rows for RobotRows<'_, S> {
    fn reset(&mut self) {
        self.solver.reset();
    }

    fn solve(&mut self, i: usize, table: &mut Table) -> Result<(), RowError> {
        let b = self.batch;
        let a = &b.actuation[i * b.width..][..b.width];
        let computed = (self.solver)
            .solve_robot(b.method, a, &b.loads[i], &mut self.out)
            .map_err(|e| RowError::new(chain(&e), S::solve_error(&e)))?;
        table.put_robot(&self.out, computed);
        Ok(())
    }

    fn failed(&self, i: usize, table: &mut Table) {
        table.put("tip_arc_length", &[self.batch.tip_arc_length[i]]);
    }
}

/// Solves the rows `range` in order into `out`: each warm from the last (cold after
/// [`Rows::reset`], which `warm = false` does before every row); a row that fails warm is
/// retried once cold; a row that still fails is data and the next row starts cold.
pub fn solve_rows(rows: &mut dyn Rows, range: Range<usize>, warm: bool, out: &mut Table) {
    let mut cold = true;
    for i in range {
        if !warm && !cold {
            rows.reset();
            cold = true;
        }
        let mut result = rows.solve(i, out);
        if result.is_err() && !cold {
            rows.reset();
            result = rows.solve(i, out);
        }
        match result {
            Ok(()) => {
                cold = false;
                out.end_row(String::new());
            }
            Err(e) => {
                rows.failed(i, out);
                out.fail_row(e);
                rows.reset();
                cold = true;
            }
        }
    }
}

/// `threads=None` → all cores; otherwise at least 1.
fn thread_count(threads: Option<usize>) -> PyResult<usize> {
    match threads {
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        Some(0) => Err(PyValueError::new_err(
            "threads must be at least 1 (or None for all cores), got 0",
        )),
        Some(t) => Ok(t),
    }
}

/// Runs `f` on `threads` contiguous chunks of `rows` rows (fewer when there are fewer rows) in a
/// rayon pool made for this call, results in chunk order; one thread runs inline.
fn run_chunks<T, F>(rows: usize, threads: usize, f: F) -> PyResult<Vec<T>>
where
    T: Send,
    F: Fn(Range<usize>) -> T + Sync,
{
    use rayon::prelude::*;
    let k = threads.min(rows).max(1);
    if k == 1 {
        return Ok(vec![f(0..rows)]);
    }
    let ranges: Vec<_> = (0..k)
        .map(|i| (i * rows / k)..((i + 1) * rows / k))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(k)
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start {k} threads: {e}")))?;
    Ok(pool.install(|| ranges.into_par_iter().map(&f).collect()))
}

/// A batch of `rows` rows with the GIL released: `chunk` builds a chunk's core solver and
/// solves its rows into a copy of `columns` (normally by [`solve_rows`]); an error building it
/// becomes Python's by `to_py`. Returns the columns of all rows as a dict of numpy arrays with
/// `reason`.
pub fn run<E: Send>(
    py: Python<'_>,
    columns: Table,
    rows: usize,
    threads: Option<usize>,
    chunk: impl Fn(Range<usize>, &mut Table) -> Result<(), E> + Sync,
    to_py: impl Fn(Python<'_>, &E) -> PyErr,
) -> PyResult<Py<PyDict>> {
    let threads = thread_count(threads)?;
    let chunks = py.detach(|| {
        run_chunks(rows, threads, |range| {
            let mut t = columns.clone();
            chunk(range, &mut t).map(|()| t)
        })
    })?;
    let mut all = columns;
    for c in chunks {
        all.append(c.map_err(|e| to_py(py, &e))?);
    }
    all.into_dict(py, true)
}
