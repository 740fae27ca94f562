"""cosserat: Cosserat-rod and concentric-tube-robot statics, from Rust.

Rods (``Rod``, ``RodSolver``) are solved by Chebyshev collocation with the Magnus expansion or
by shooting; concentric-tube robots (``CtrRobot``, ``CtrSolver``) by shooting, with the spatial
Jacobian and compliance by derivative propagation or finite differences.

Conventions (``CONVENTIONS.md`` of the repository): SI units, float64, batch axis first;
world-frame tip loads given as ``force`` (N) and ``moment`` (N m), and ``wrench`` only for the
six-vector ``[f; l]`` (force first); poses are 4 x 4 homogeneous matrices ``world_from_body``;
Jacobians and compliances have rows ``[v; w]`` (linear first).

Batches (``solve_many``) release the GIL and run in threads; a row that fails to solve is data
(NaN, ``converged`` False, a ``reason``), invalid input raises ``ValueError``, and a single
``solve`` that fails raises ``ConvergenceError`` carrying the statistics. ``cosserat.dask``
spreads large sweeps over a Dask cluster.
"""

from ._core import (
    ConvergenceError,
    CtrResult,
    CtrRobot,
    CtrSolver,
    Rod,
    RodResult,
    RodSolver,
    Scenario,
    SolveError,
    TdcrResult,
    TdcrRobot,
    TdcrSolver,
    Tube,
    load_scenario,
    parse_scenario,
)

__all__ = [
    "ConvergenceError",
    "CtrResult",
    "CtrRobot",
    "CtrSolver",
    "Rod",
    "RodResult",
    "RodSolver",
    "Scenario",
    "SolveError",
    "TdcrResult",
    "TdcrRobot",
    "TdcrSolver",
    "Tube",
    "load_scenario",
    "parse_scenario",
]
__version__ = "0.1.0"
