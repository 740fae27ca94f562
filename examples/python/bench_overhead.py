"""The Python package's overhead and scaling, measured in one run (issue 11's targets).

    cargo build --release -p cosserat-cli && pip install "./crates/cosserat-py[dask]"
    python examples/python/bench_overhead.py            # about 5 minutes on 2 cores

1. CTR: ``CtrSolver.solve_many`` over 10,000 warm configurations (AB4, 0.01 m, J + C by
   derivative propagation, one thread) against ``cosserat bench ctr`` on the same trajectories
   and settings (Newton tolerance 1e-9, no stability test: the bench's setting), the Rust
   program's own allocation-free loop.
2. Rods: ``RodSolver.solve_many`` over 100,000 loads (collocation n = 10, one thread) against
   the solver time that ``cosserat rod batch`` reports for the same loads (its per-line
   ``solve_seconds``, JSON I/O excluded).
3. ``threads=2`` against ``threads=1`` on a 100,000-configuration CTR batch.
4. A 200,000-configuration CTR dataset written to Parquet: Dask ``LocalCluster`` with 2
   single-threaded workers against one local thread (chunks of 10,000 along smooth
   trajectories, warm-started), every row accounted for; and the same for ``--random`` random
   valid configurations (cold solves, no warm start).

Rates are medians over ``--repeats`` runs; ratios are of medians measured in this run. The
machine's load average is printed: other work on the cores skews the thread and worker ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import cosserat
import cosserat.parquet

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
FAILED_RUST: set = set()
Q0 = np.array([0.0, 0.5, -0.5, -0.25, -0.15, -0.05])
PUSH = np.array([0.0, 0.0, -0.4, 0.0, 0.0, 0.0])
PUSH_SMALL = np.array([0.0, 0.0, -0.1, 0.0, 0.0, 0.0])  # the tip load of `cosserat bench ctr`


def trajectory(count: int, dt: float, centre=Q0, phase: float = 0.0) -> np.ndarray:
    """``cosserat::fixtures::ctr_trajectory``: α₁ += 0.3 sin t, α₂ += 0.2 t, β₁ += 0.02 sin t."""
    t = phase + np.arange(count) * dt
    q = np.tile(centre, (count, 1))
    q[:, 0] += 0.3 * np.sin(t)
    q[:, 1] += 0.2 * t
    q[:, 3] += 0.02 * np.sin(t)
    return q


def median_time(f, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def joint_trajectory(count: int, dt: float, phase: float, centre=Q0) -> np.ndarray:
    """``cosserat::fixtures::ctr_joint_trajectory``: every joint moves,
    α_i += 0.5 sin(ω_i t + φ_i), β_i += 0.015 sin(ν_i t + φ_i + 1), φ_i = phase (i + 1)."""
    omega, nu = (1.0, 1.3, 0.7), (1.2, 0.9, 1.1)
    t = np.arange(count) * dt
    q = np.tile(centre, (count, 1))
    for i in range(3):
        phi = phase * (i + 1)
        q[:, i] += 0.5 * np.sin(omega[i] * t + phi)
        q[:, 3 + i] += 0.015 * np.sin(nu[i] * t + phi + 1.0)
    return q


def rust_ctr_rates(cli: str, count: int, repeats: int) -> dict:
    """+J+C+stab/s of ``cosserat bench ctr`` per (all-joint trajectory, load)."""
    run = subprocess.run(
        [cli, "bench", "ctr", "--integrator", "ab4", "--step", "0.01", "--newton-tolerance", "1e-9",
         "--configurations", str(count), "--repeats", str(repeats)],
        capture_output=True, text=True,
    )
    if run.returncode != 0:
        FAILED_RUST.add(run.stderr.strip().splitlines()[-1])
    rates = {}
    for line in run.stdout.splitlines():
        parts = line.split("|")
        if not line.startswith("all joints"):
            continue
        if "failed" in parts[1]:
            FAILED_RUST.add(line.strip())
            continue
        name = parts[0].split()
        dt = 0.0075 if name[2] == "fast" else 0.002
        phase = float(name[3].split("=")[1])
        load = "none" if name[4] == "none" else "push"
        rates[(dt, phase, load)] = float(parts[2].split()[0])
    return rates


def bench_ctr_overhead(cli: str, count: int, repeats: int) -> None:
    print(f"\n1. CTR solve + J + C (dp) + stability, AB4 0.01 m, Newton 1e-9, {count:,} warm "
          "configurations on the all-joint trajectories of `cosserat bench ctr`, 1 thread")
    solver = cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", step=0.01,
                                residual_tolerance=1e-9, stability_check=True)
    rust: dict = {}
    python: dict = {}
    # Interleaved (one Rust run, then the same work from Python, repeated), so that other load
    # on the machine skews both alike.
    for _ in range(repeats):
        for key, rate in rust_ctr_rates(cli, count, 1).items():
            rust.setdefault(key, []).append(rate)
            dt, phase, load = key
            q = joint_trajectory(count, dt, phase)
            w = PUSH_SMALL if load == "push" else None
            start = time.perf_counter()
            out = solver.solve_many(q, w, threads=1)
            python.setdefault(key, []).append(count / (time.perf_counter() - start))
            assert out["converged"].all()
    for message in sorted(FAILED_RUST):
        print(f"   (cosserat bench ctr: {message})")
    print(f"   {'Δt':<7} {'φ':<4} {'tip load':<9} {'Rust /s':>10} {'Python /s':>10} {'ratio':>7}")
    for key in sorted(rust):
        r, p = float(np.median(rust[key])), float(np.median(python[key]))
        print(f"   {key[0]:<7g} {key[1]:<4g} {key[2]:<9} {r:>10,.0f} {p:>10,.0f} {p / r:>7.3f}")


def bench_rod_overhead(cli: str, count: int, repeats: int) -> None:
    print(f"\n2. Rod solves, collocation n = 10, {count:,} warm loads, 1 thread")
    rng = np.random.default_rng(0)
    # Multiples of 1/256: read exactly by the CLI's JSON parser, so both solve the same loads.
    forces = np.round(rng.uniform(-1, 1, (count, 3)) * 256) / 256
    moments = np.round(rng.uniform(-0.1, 0.1, (count, 3)) * 256) / 256
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "loads.jsonl")
        with open(path, "w") as f:
            for fr, m in zip(forces, moments):
                f.write(json.dumps({"force": fr.tolist(), "moment": m.tolist()}) + "\n")
        solver = cosserat.RodSolver(cosserat.Rod.paper())
        rust_times, py_times = [], []
        for _ in range(repeats):  # interleaved, as in part 1
            # With the stability test on both sides (the default of both).
            out = subprocess.run([cli, "rod", "batch", os.path.join(ROOT, "scenarios", "nitinol-rod.toml"),
                                  "--loads", path], capture_output=True, text=True).stdout
            rust_times.append(sum(json.loads(line).get("solve_seconds", 0.0) for line in out.splitlines()))
            start = time.perf_counter()
            result = solver.solve_many(forces, moments, threads=1)
            py_times.append(time.perf_counter() - start)
    t = float(np.median(py_times))
    rust = count / float(np.median(rust_times))
    out = result
    print(f"   Rust (rod batch solver time) {rust:,.0f} /s, Python solve_many {count / t:,.0f} /s, "
          f"ratio {count / t / rust:.3f} ({int(out['converged'].sum()):,} converged)")


def bench_threads(count: int, repeats: int) -> None:
    print(f"\n3. CTR solve_many threads=2 vs threads=1, {count:,} configurations (Δt 1e-3, J + C)")
    solver = cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", step=0.01,
                                residual_tolerance=1e-9, stability_check=False)
    q = trajectory(count, 1e-3)
    times: dict = {1: [], 2: []}
    for _ in range(repeats):  # interleaved
        for threads in (1, 2):
            start = time.perf_counter()
            solver.solve_many(q, PUSH, threads=threads)
            times[threads].append(time.perf_counter() - start)
    rates = {k: count / float(np.median(v)) for k, v in times.items()}
    print(f"   threads=1 {rates[1]:,.0f} /s, threads=2 {rates[2]:,.0f} /s, "
          f"speed-up {rates[2] / rates[1]:.2f}")


def dataset_chunks(count: int, chunk: int, random: bool, robot):
    sys.path.insert(0, HERE)
    from ctr_dataset import random_configurations

    for index, start in enumerate(range(0, count, chunk)):
        b = min(chunk, count - start)
        rng = np.random.default_rng([1, index])
        if random:
            q = random_configurations(robot, b, rng)
        else:
            centre = Q0.copy()
            centre[:3] = rng.uniform(-np.pi, np.pi, 3)
            q = trajectory(b, 1e-3, centre, phase=rng.uniform(0, 10))
        yield q, np.tile(PUSH, (b, 1))


def bench_dataset(count: int, chunk: int, random: bool, workers: int) -> None:
    from distributed import Client, LocalCluster

    import cosserat.dask as cdask

    kind = "random valid configurations, cold (warm=False)" if random else "smooth trajectories, warm"
    print(f"\n4{'b' if random else 'a'}. dataset of {count:,} configurations ({kind}), chunks of {chunk:,}, Parquet")
    robot = cosserat.CtrRobot.table1()
    solver = cosserat.CtrSolver(robot, integrator="ab4", step=0.01)
    warm = not random
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        rows = failed = 0
        for index, (q, w) in enumerate(dataset_chunks(count, chunk, random, robot)):
            r = solver.solve_many(q, w, warm=warm, threads=1)
            c = cosserat.parquet.write_shard(os.path.join(tmp, "local"), index, rows, q, w, r)
            rows += c["rows"]
            failed += c["failed"]
        local = time.perf_counter() - start
        back = cosserat.parquet.read_dataset(os.path.join(tmp, "local"))
        assert len(back["row"]) == count and (back["reason"][~back["converged"]] != "").all()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None)
        client = Client(cluster)
        try:
            client.submit(sum, [1]).result()  # workers up before the clock starts
            s = cdask.to_parquet(client, solver, dataset_chunks(count, chunk, random, robot),
                                 os.path.join(tmp, "dask"), warm=warm)
        finally:
            client.close()
            cluster.close()
        back = cosserat.parquet.read_dataset(os.path.join(tmp, "dask"))
        assert len(back["row"]) == count and s["rows"] == count and s["failed"] == failed
    print(f"   one local thread {count / local:,.0f} /s ({failed} failed, each with its reason); "
          f"Dask {workers} workers {s['rate']:,.0f} /s; speed-up {s['rate'] * local / count:.2f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cli", default=os.path.join(ROOT, "target", "release", "cosserat"))
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--ctr", type=int, default=10_000)
    p.add_argument("--rod", type=int, default=100_000)
    p.add_argument("--threads-batch", type=int, default=100_000)
    p.add_argument("--dataset", type=int, default=200_000)
    p.add_argument("--random", type=int, default=4_000, help="random-configuration dataset size")
    p.add_argument("--skip", default="", help="comma-separated parts to skip: 1,2,3,4")
    args = p.parse_args()
    skip = set(args.skip.split(","))
    print(f"cosserat {cosserat.__version__} bench_overhead: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}, load average {os.getloadavg()}")
    if "1" not in skip:
        bench_ctr_overhead(args.cli, args.ctr, args.repeats)
    if "2" not in skip:
        bench_rod_overhead(args.cli, args.rod, max(1, args.repeats // 2))
    if "3" not in skip:
        bench_threads(args.threads_batch, max(1, args.repeats // 2))
    if "4" not in skip:
        bench_dataset(args.dataset, 10_000, False, 2)
        if args.random:
            bench_dataset(args.random, max(50, args.random // 10), True, 2)
    print(f"\nload average at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
