"""Parquet shards of CTR batch results (needs the optional ``pyarrow``).

A dataset is a directory of shards ``part-00000.parquet``, ``part-00001.parquet``, ... in input
order. Each row is one configuration: ``row`` (its index in the whole input), ``q`` (2n,),
``wrench`` (6,), ``tip_pose`` (16, the 4 x 4 matrix row by row), ``jacobian`` (6 * 2n, row by
row) and ``compliance`` (36) when computed, ``unknowns`` (n + 2), ``tip_arc_length``,
``converged``, ``stable`` (1.0 / 0.0 / NaN: see ``CtrSolver.solve_many``), ``stability_margin``,
``snapped`` (NaN: none), ``cold``, ``warm_fallback``, ``continuation_steps``, ``residual``,
``iterations`` and ``reason`` ("" when converged). Vectors are fixed-size list columns, so any
Parquet reader (pandas, polars, Spark, DuckDB) can read them; :func:`read_dataset` gives them
back as shaped numpy arrays.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np

_MATRICES = {"tip_pose": (4, 4), "compliance": (6, 6)}


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "writing Parquet needs pyarrow: pip install 'cosserat[parquet]' (or pyarrow)"
        ) from e
    return pa, pq


def shard_path(directory: str | os.PathLike[str], index: int) -> str:
    """The file of shard ``index`` in ``directory``."""
    return os.path.join(os.fspath(directory), f"part-{index:05d}.parquet")


def write_shard(
    directory: str | os.PathLike[str],
    index: int,
    first_row: int,
    q: np.ndarray,
    wrench: np.ndarray,
    result: Mapping[str, Any],
) -> dict[str, int]:
    """Writes one shard: the inputs ``q`` (B, 2n) and ``wrench`` (B, 6), and the ``result`` of
    ``CtrSolver.solve_many`` on them; rows are numbered from ``first_row``. Returns the shard's
    counts ``{"index", "rows", "converged", "failed"}``."""
    pa, pq = _pyarrow()
    b = q.shape[0]

    def fixed(a: np.ndarray) -> Any:
        flat = np.ascontiguousarray(a, dtype=np.float64).reshape(b, -1)
        return pa.FixedSizeListArray.from_arrays(pa.array(flat.ravel()), flat.shape[1])

    columns = {
        "row": pa.array(np.arange(first_row, first_row + b, dtype=np.int64)),
        "q": fixed(q),
        "wrench": fixed(wrench),
        "tip_pose": fixed(result["tip_pose"]),
    }
    for name in ("jacobian", "compliance"):
        if name in result:
            columns[name] = fixed(result[name])
    columns["unknowns"] = fixed(result["unknowns"])
    for name in ("tip_arc_length", "stable", "stability_margin", "snapped", "residual"):
        columns[name] = pa.array(np.asarray(result[name], dtype=np.float64))
    for name in ("converged", "cold", "warm_fallback"):
        columns[name] = pa.array(np.asarray(result[name], dtype=bool))
    for name in ("continuation_steps", "iterations"):
        columns[name] = pa.array(np.asarray(result[name], dtype=np.int64))
    columns["reason"] = pa.array(list(result["reason"]), type=pa.string())
    os.makedirs(os.fspath(directory), exist_ok=True)
    path = shard_path(directory, index)
    # Write then rename, so a shard is either complete or absent.
    tmp = path + ".tmp"
    pq.write_table(pa.table(columns), tmp)
    os.replace(tmp, path)
    converged = int(np.count_nonzero(columns["converged"].to_numpy(zero_copy_only=False)))
    return {"index": index, "rows": b, "converged": converged, "failed": b - converged}


def read_dataset(directory: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Reads every shard of ``directory`` in order into numpy arrays shaped as
    ``CtrSolver.solve_many`` returns them (plus ``row``, ``q`` and ``wrench``)."""
    pa, pq = _pyarrow()
    names = sorted(
        f for f in os.listdir(os.fspath(directory)) if f.startswith("part-") and f.endswith(".parquet")
    )
    if not names:
        raise FileNotFoundError(f"no part-*.parquet shards in {os.fspath(directory)!r}")
    table = pa.concat_tables(pq.read_table(os.path.join(os.fspath(directory), n)) for n in names)
    out: dict[str, np.ndarray] = {}
    b = table.num_rows
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(col.type):
            width = col.type.list_size
            values = col.flatten().to_numpy(zero_copy_only=False).reshape(b, width)
            if name in _MATRICES:
                values = values.reshape(b, *_MATRICES[name])
            elif name == "jacobian":
                values = values.reshape(b, 6, width // 6)
            out[name] = values
        elif name == "reason":
            out[name] = np.asarray(col.to_pylist(), dtype=object)
        else:
            out[name] = col.to_numpy(zero_copy_only=False)
    return out
