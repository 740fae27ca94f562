"""A CTR dataset: N random valid configurations of the Table I robot (or a robot file) under
random tip forces, solved with J and C, written to Parquet shard by shard.

    python examples/python/ctr_dataset.py --count 20000 --out out/ctr-dataset            # local threads
    python examples/python/ctr_dataset.py --count 200000 --workers 2 --out out/ctr-dataset  # Dask LocalCluster
    python examples/python/ctr_dataset.py --scheduler tcp://host:8786 ...                 # any Dask cluster

Needs pyarrow (and dask[distributed] with --workers / --scheduler). Prints a progress bar, the
rate and the failures (each failed row stays in the dataset with converged = False and its
reason). Read it back with ``cosserat.parquet.read_dataset(out)`` or any Parquet reader.
"""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import sys
import time
from typing import Iterator, Optional, Tuple

import numpy as np

import cosserat
import cosserat.parquet


def random_configurations(robot: cosserat.CtrRobot, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` configurations drawn uniformly from the valid set: α_i in [−π, π) and, outermost
    tube first, β_n in [−Ls_n, 0], β_i in [max(−Ls_i, β_{i+1} + L_{i+1} − L_i), β_{i+1}]
    (CONVENTIONS.md), each kept 1 mm inside its bounds."""
    tubes = robot.tubes
    n = len(tubes)
    margin = 1e-3
    q = np.empty((count, 2 * n))
    q[:, :n] = rng.uniform(-np.pi, np.pi, (count, n))
    upper = np.zeros(count)
    for i in reversed(range(n)):
        t = tubes[i]
        lower = np.full(count, -t.straight_length)
        if i + 1 < n:
            lower = np.maximum(lower, q[:, n + i + 1] + tubes[i + 1].length - t.length)
        lo, hi = lower + margin, upper - margin
        if np.any(hi < lo):
            raise ValueError(f"tube {i + 1}: no room for the 1 mm margins")
        q[:, n + i] = rng.uniform(lo, hi)
        upper = q[:, n + i]
    return q


def chunks(
    robot: cosserat.CtrRobot, count: int, chunk: int, seed: int, max_force: float
) -> Iterator[Tuple[np.ndarray, np.ndarray]]:
    """The dataset's chunks, generated lazily (nothing of size ``count`` is ever held)."""
    for index, start in enumerate(range(0, count, chunk)):
        rng = np.random.default_rng([seed, index])
        b = min(chunk, count - start)
        q = random_configurations(robot, b, rng)
        wrench = np.zeros((b, 6))
        wrench[:, :3] = rng.uniform(-max_force, max_force, (b, 3))
        yield q, wrench


class Progress:
    """A one-line progress bar on stderr: rows done, rate, failures."""

    def __init__(self, total: int) -> None:
        self.total, self.start = total, time.perf_counter()

    def __call__(self, done: int, failed: int) -> None:
        elapsed = time.perf_counter() - self.start
        width = 30
        filled = int(width * done / max(self.total, 1))
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        sys.stderr.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} rows, "
            f"{rate:,.0f} rows/s, {failed} failed, ETA {eta:,.0f} s "
        )
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


def run_local(solver, source, out, jacobian, warm, threads, progress) -> dict:
    done = failed = shards = 0
    for index, (q, wrench) in enumerate(source):
        result = solver.solve_many(q, wrench, jacobian=jacobian, warm=warm, threads=threads)
        counts = cosserat.parquet.write_shard(out, index, done, q, wrench, result)
        done += counts["rows"]
        failed += counts["failed"]
        shards += 1
        progress(done, failed)
    return {"rows": done, "converged": done - failed, "failed": failed, "shards": shards}


def main(argv: Optional[list] = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--count", type=int, default=20_000, help="configurations (default 20000)")
    p.add_argument("--out", default="out/ctr-dataset", help="output directory (replaced)")
    p.add_argument("--robot", help="robot TOML file (default: the Table I robot)")
    p.add_argument("--chunk", type=int, default=5_000, help="rows per shard (default 5000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-force", type=float, default=0.2, help="tip force components in ±F (N)")
    p.add_argument("--integrator", default="ab4")
    p.add_argument("--step", type=float, default=0.01)
    p.add_argument("--jacobian", default="dp", help="dp | ivp-fd | bvp-fd | none")
    p.add_argument("--warm", action="store_true",
                   help="warm-start each row from the previous one (random rows: off by default)")
    p.add_argument("--threads", type=int, default=None, help="local threads (default: all cores)")
    p.add_argument("--workers", type=int, default=0, help="Dask LocalCluster workers (0: local)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    args = p.parse_args(argv)

    robot = cosserat.CtrRobot.from_toml(args.robot) if args.robot else cosserat.CtrRobot.table1()
    step = None if args.integrator == "dp45" else args.step
    solver = cosserat.CtrSolver(robot, integrator=args.integrator, step=step)
    jacobian = None if args.jacobian == "none" else args.jacobian
    if os.path.isdir(args.out):
        shutil.rmtree(args.out)
    source = chunks(robot, args.count, args.chunk, args.seed, args.max_force)
    progress = Progress(args.count)
    start = time.perf_counter()
    if args.workers or args.scheduler:
        from distributed import Client, LocalCluster

        from cosserat import dask as cosserat_dask

        cluster = None
        if args.scheduler:
            client = Client(args.scheduler)
        else:
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None)
            client = Client(cluster)
        try:
            summary = cosserat_dask.to_parquet(
                client, solver, source, args.out, jacobian=jacobian, warm=args.warm,
                progress=lambda c: progress(c["totals"]["rows"], c["totals"]["failed"]),
            )
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        summary = run_local(solver, source, args.out, jacobian, args.warm, args.threads, progress)
    progress.close()
    seconds = time.perf_counter() - start
    summary["seconds"] = seconds
    summary["rate"] = summary["rows"] / seconds
    print(f"{summary['rows']} configurations in {summary['shards']} shards under {args.out}: "
          f"{summary['converged']} converged, {summary['failed']} failed, "
          f"{seconds:.1f} s, {summary['rate']:,.0f} configurations/s")
    if summary["failed"]:
        data = cosserat.parquet.read_dataset(args.out)
        # Group by the reason's kind (its text before the numbers).
        reasons = collections.Counter(r.split(":")[0] for r in data["reason"] if r)
        for reason, k in reasons.most_common(5):
            print(f"  {k} × {reason}")
    return summary


if __name__ == "__main__":
    main()
