"""The Dask path on a LocalCluster(n_workers=2, threads_per_worker=1) against the local call,
and the Parquet shards. Skipped when the optional extras are not installed."""

from __future__ import annotations

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

import cosserat  # noqa: E402
import cosserat.dask  # noqa: E402
from cosserat.parquet import read_dataset  # noqa: E402

PUSH = np.array([0.0, 0.0, -0.4, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def solver():
    return cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", step=0.01)


@pytest.fixture(scope="module")
def configurations(solver):
    return solver.robot.sample_configurations(150)


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if key == "reason":
            assert list(a[key]) == list(b[key])
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_dask_solve_many_equals_the_local_call(client, solver, configurations):
    local = solver.solve_many(configurations, PUSH, warm=False, threads=1)
    remote = cosserat.dask.solve_many(client, solver, configurations, PUSH, warm=False, chunk_size=32)
    assert_same(local, remote)


def test_dask_warm_chunks_equal_local_chunks(client, solver, configurations):
    q = configurations[:60]
    remote = cosserat.dask.solve_many(client, solver, q, PUSH, chunk_size=25)
    parts = [solver.solve_many(q[i : i + 25], PUSH, threads=1) for i in range(0, 60, 25)]
    local = {k: (sum((p[k] for p in parts), []) if k == "reason" else np.concatenate([p[k] for p in parts]))
             for k in parts[0]}
    assert_same(local, remote)


def test_parquet_shards_hold_every_row_in_order(client, solver, configurations, tmp_path):
    seen = []
    summary = cosserat.dask.to_parquet(client, solver, configurations, tmp_path, wrench=PUSH,
                                       warm=False, chunk_size=40, progress=seen.append)
    local = solver.solve_many(configurations, PUSH, warm=False, threads=1)
    assert summary["rows"] == 150 and summary["shards"] == 4 and len(seen) == 4
    assert summary["converged"] + summary["failed"] == 150
    assert summary["converged"] == int(local["converged"].sum())
    back = read_dataset(tmp_path)
    np.testing.assert_array_equal(back["row"], np.arange(150))
    np.testing.assert_array_equal(back["q"], configurations)
    np.testing.assert_array_equal(back["wrench"], np.tile(PUSH, (150, 1)))
    for key in local:
        if key == "reason":
            assert list(back[key]) == local[key]
        else:
            np.testing.assert_array_equal(back[key], local[key], err_msg=key)


def test_parquet_from_a_generator_of_chunks(client, solver, configurations, tmp_path):
    def chunks():
        for i in range(0, 90, 30):
            yield configurations[i : i + 30], np.tile(PUSH * (1 + i / 30), (30, 1))

    summary = cosserat.dask.to_parquet(client, solver, chunks(), tmp_path, warm=False,
                                       max_in_flight=1)
    back = read_dataset(tmp_path)
    assert summary["rows"] == 90 and back["q"].shape == (90, 6)
    np.testing.assert_array_equal(back["wrench"][60], PUSH * 3)
    local = solver.solve_many(configurations[60:90], PUSH * 3, warm=False, threads=1)
    np.testing.assert_array_equal(back["jacobian"][60:], local["jacobian"])


def test_invalid_configurations_fail_before_anything_is_sent(client, solver, tmp_path):
    bad = np.array([[0, 0, 0, -0.25, -0.15, -0.05], [0, 0, 0, 0.1, 0, 0]])
    with pytest.raises(ValueError, match="insertion"):
        cosserat.dask.solve_many(client, solver, bad)
    with pytest.raises(ValueError, match="chunk 0, row 1"):
        cosserat.dask.to_parquet(client, solver, bad, tmp_path)
    with pytest.raises(ValueError, match="chunk_size"):
        cosserat.dask.solve_many(client, solver, bad[:1], chunk_size=0)
