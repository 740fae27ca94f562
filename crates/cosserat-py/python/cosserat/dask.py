"""Distributed CTR sweeps on a Dask cluster (needs the optional ``dask[distributed]``).

The functions take a ``distributed.Client`` connected to *any* Dask cluster — a
``LocalCluster`` on one machine, ``dask_jobqueue.SLURMCluster`` / ``PBSCluster`` on an HPC
system, ``dask_kubernetes`` — and run unchanged on each. The solver (a picklable
``CtrSolver``) is sent to every worker once; the configurations go out in chunks, each chunk is
one task solved by ``CtrSolver.solve_many(..., threads=1)`` (start workers with
``threads_per_worker=1``: the parallelism is across workers), warm-started along its rows.

* :func:`solve_many` gathers the results, in input order, as numpy arrays — for batches whose
  results fit in the client's memory.
* :func:`to_parquet` has each worker write its chunk as a Parquet shard (``pyarrow``) and only
  counts come back, so nothing has to fit in one process; the chunks may come from a generator,
  at most ``max_in_flight`` of them submitted at a time. The output directory must be visible
  to the workers (a shared file system on a cluster).

Results equal the local call on the same chunks: with ``warm=False`` they are bitwise identical
to ``solver.solve_many(q, wrench, warm=False)``; with ``warm=True`` each chunk restarts from the
straight robot, as a local thread's chunk does.

Slurm example (``pip install dask-jobqueue``)::

    from dask_jobqueue import SLURMCluster
    from distributed import Client
    import cosserat, cosserat.dask

    cluster = SLURMCluster(cores=32, processes=32, memory="64GB", walltime="02:00:00")
    cluster.scale(jobs=8)                       # 8 nodes x 32 single-threaded workers
    client = Client(cluster)
    solver = cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", step=0.01)
    summary = cosserat.dask.to_parquet(client, solver, chunks, "/scratch/ctr-dataset")
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Iterable, Iterator, Optional, Tuple, Union

import numpy as np

from . import parquet as _parquet

Chunk = Union[np.ndarray, Tuple[np.ndarray, Optional[np.ndarray]]]

__all__ = ["solve_many", "to_parquet"]


def _distributed():
    try:
        import distributed
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "cosserat.dask needs dask.distributed: pip install 'cosserat[dask]'"
        ) from e
    return distributed


def _solve_chunk(solver: Any, q: np.ndarray, wrench: Any, jacobian: Optional[str], warm: bool):
    """Worker task: one chunk on one thread."""
    return solver.solve_many(q, wrench, jacobian=jacobian, warm=warm, threads=1)


def _write_chunk(
    solver: Any,
    q: np.ndarray,
    wrench: np.ndarray,
    jacobian: Optional[str],
    warm: bool,
    directory: str,
    index: int,
    first_row: int,
) -> dict:
    """Worker task: solve one chunk on one thread and write it as shard ``index``."""
    result = solver.solve_many(q, wrench, jacobian=jacobian, warm=warm, threads=1)
    return _parquet.write_shard(directory, index, first_row, q, wrench, result)


def _split(q: np.ndarray, wrench: Any, chunk_size: int) -> Iterator[Tuple[np.ndarray, Any]]:
    for start in range(0, q.shape[0], chunk_size):
        w = wrench
        if w is not None and np.ndim(w) == 2:
            w = w[start : start + chunk_size]
        yield q[start : start + chunk_size], w


def _check_chunk_size(chunk_size: int) -> None:
    if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
        raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")


def solve_many(
    client: Any,
    solver: Any,
    q: np.ndarray,
    wrench: Optional[np.ndarray] = None,
    *,
    jacobian: Optional[str] = "dp",
    warm: bool = True,
    chunk_size: int = 10_000,
) -> dict:
    """Solves configurations ``q`` (B, 2n) under ``wrench`` ((B, 6), (6,) or None) on the
    cluster of ``client`` in chunks of ``chunk_size`` rows, and returns the arrays of
    ``CtrSolver.solve_many`` for all rows, in input order."""
    _distributed()
    _check_chunk_size(chunk_size)
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2:
        raise ValueError(f"q must have shape (B, 2n), got {q.shape}")
    if wrench is not None:
        wrench = np.asarray(wrench, dtype=np.float64)
        if wrench.ndim == 2 and wrench.shape[0] != q.shape[0]:
            raise ValueError(f"wrench has {wrench.shape[0]} rows but q has {q.shape[0]}")
    # Invalid input is an error before anything is sent.
    invalid = np.flatnonzero(~solver.robot.is_valid(q))
    if invalid.size:
        i = int(invalid[0])
        solver.robot.validate(q[i])
    # hash=False: a key of its own per call (a hashed key shared with an earlier call can be
    # released by that call while this one still needs it).
    remote = client.scatter(solver, broadcast=True, hash=False)
    futures = [
        client.submit(_solve_chunk, remote, qc, wc, jacobian, warm, pure=False)
        for qc, wc in _split(q, wrench, chunk_size)
    ]
    parts = client.gather(futures)
    out: dict = {}
    for key in parts[0]:
        if key == "reason":
            out[key] = [r for p in parts for r in p[key]]
        else:
            out[key] = np.concatenate([p[key] for p in parts])
    return out


def _chunks_of(chunks: Union[np.ndarray, Iterable[Chunk]], chunk_size: int) -> Iterator[Tuple[np.ndarray, Any]]:
    if isinstance(chunks, np.ndarray):
        yield from _split(chunks, None, chunk_size)
        return
    for c in chunks:
        if isinstance(c, tuple):
            q, w = c
        else:
            q, w = c, None
        yield np.asarray(q, dtype=np.float64), w


def to_parquet(
    client: Any,
    solver: Any,
    chunks: Union[np.ndarray, Iterable[Chunk]],
    directory: Union[str, os.PathLike],
    *,
    wrench: Optional[np.ndarray] = None,
    jacobian: Optional[str] = "dp",
    warm: bool = True,
    chunk_size: int = 10_000,
    max_in_flight: Optional[int] = None,
    progress: Optional[Callable[[dict], None]] = None,
) -> dict:
    """Solves configurations on the cluster of ``client`` and writes the results to
    ``directory`` as Parquet shards ``part-00000.parquet``, ... in input order (see
    :mod:`cosserat.parquet` for the columns).

    ``chunks`` is an array (B, 2n), split into ``chunk_size`` rows, or an iterable (e.g. a
    generator) of arrays (b, 2n) or of ``(q, wrench)`` pairs, one shard each. ``wrench``
    ((6,) or None) applies to chunks given without one. At most ``max_in_flight`` chunks
    (default: twice the workers) are submitted at once, so a generator is consumed as the
    workers progress. ``progress`` is called with each finished shard's counts and the totals
    so far. Returns ``{"rows", "converged", "failed", "shards", "seconds", "rate"}``.
    """
    _distributed()
    _check_chunk_size(chunk_size)
    from distributed import as_completed

    directory = os.fspath(directory)
    os.makedirs(directory, exist_ok=True)
    if max_in_flight is None:
        max_in_flight = 2 * max(1, len(client.scheduler_info().get("workers", {})))
    default_wrench = None if wrench is None else np.asarray(wrench, dtype=np.float64)
    # hash=False: a key of its own per call (a hashed key shared with an earlier call can be
    # released by that call while this one still needs it).
    remote = client.scatter(solver, broadcast=True, hash=False)
    start = time.perf_counter()
    totals = {"rows": 0, "converged": 0, "failed": 0, "shards": 0}
    source = enumerate(_chunks_of(chunks, chunk_size))
    first_row = 0
    done = as_completed()
    in_flight = 0

    def submit_next() -> bool:
        nonlocal first_row, in_flight
        try:
            index, (q, w) = next(source)
        except StopIteration:
            return False
        if q.ndim != 2 or q.shape[1] != solver.robot.actuator_count:
            raise ValueError(
                f"chunk {index}: q must have shape (b, {solver.robot.actuator_count}), got {q.shape}"
            )
        invalid = np.flatnonzero(~solver.robot.is_valid(q))
        if invalid.size:
            i = int(invalid[0])
            try:
                solver.robot.validate(q[i])
            except ValueError as e:
                raise ValueError(f"chunk {index}, row {i}: {e}") from None
        w = default_wrench if w is None else np.asarray(w, dtype=np.float64)
        w = np.zeros((q.shape[0], 6)) if w is None else np.broadcast_to(w, (q.shape[0], 6)).copy()
        f = client.submit(
            _write_chunk, remote, q, w, jacobian, warm, directory, index, first_row, pure=False
        )
        first_row += q.shape[0]
        done.add(f)
        in_flight += 1
        return True

    while in_flight < max_in_flight and submit_next():
        pass
    for f in done:
        counts = f.result()
        in_flight -= 1
        for k in ("rows", "converged", "failed"):
            totals[k] += counts[k]
        totals["shards"] += 1
        if progress is not None:
            elapsed = time.perf_counter() - start
            progress({**counts, "totals": dict(totals), "seconds": elapsed})
        while in_flight < max_in_flight and submit_next():
            pass
    seconds = time.perf_counter() - start
    totals["seconds"] = seconds
    totals["rate"] = totals["rows"] / seconds if seconds > 0 else float("nan")
    return totals
