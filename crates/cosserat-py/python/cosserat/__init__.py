"""cosserat: statics of Cosserat rods and continuum robots, from Rust.

Rods (``Rod``, ``RodSolver``) are solved by Chebyshev collocation with the Magnus expansion or
by shooting; concentric-tube robots (``CtrRobot``, ``CtrSolver``) and tendon-driven robots
(``TdcrRobot``, ``TdcrSolver``) by shooting, with the spatial Jacobian and compliance by
derivative propagation or finite differences.

Conventions (``CONVENTIONS.md`` of the repository): SI units, float64, batch axis first;
poses are 4 x 4 homogeneous matrices ``world_from_body``; Jacobians and compliances have rows
``[v; w]`` (linear first).

One vocabulary for every robot's ``solve`` and ``solve_many``:

* the actuation comes first: nothing for a rod, ``q`` (2n,) or (B, 2n) for a CTR, ``tensions``
  (m,) or (B, m) for a TDCR (its ``solve`` also takes ``displacements=``);
* ``force=`` (N) and ``moment=`` (N m), the world-frame tip load, (3,) or, in a batch, (B, 3)
  (a (3,) applies to every row); or ``wrench=``, the same load as the six-vector ``[f; l]``,
  (6,) or (B, 6), not with ``force`` / ``moment``. (Positional: a rod takes ``force, moment``,
  a CTR ``q, wrench``, a TDCR batch ``tensions, force, moment``.)
* the sensitivities: ``jacobian=`` where the robot has actuators (CTR, TDCR: J, C and dp/dq,
  default ``"dp"``), ``compliance=`` for a rod (C, default None; also ``"ift"`` with
  collocation); the methods are ``"dp"``, ``"ivp-fd"``, ``"bvp-fd"`` or None, and a batch has
  the arrays ``jacobian`` / ``compliance`` exactly when they were asked for;
* ``at=`` (``solve``): arc lengths (K,) where ``result.samples`` gives the solution;
* ``warm=True`` starts from the last solution, ``warm=False`` from the straight robot (for a
  batch: every row);
* ``threads=`` (``solve_many``): contiguous chunks run in parallel (None: all cores).

A single ``solve`` returns a ``SolveResult`` (``RodResult``, ``CtrResult``, ``TdcrResult``:
``tip_pose``, ``converged``, ``termination``, ``iterations``, ``residual_norm``, ``stable``,
``stability_margin``, ``unknowns``, ``compliance``, ``samples`` and the robot's own; the CTR's
and the TDCR's are a ``RobotResult`` with ``tip_arc_length``, ``snapped``, ``cold``,
``warm_fallback`` and ``continuation_steps``, which their batches have as arrays too) and raises
``ConvergenceError`` carrying the statistics when it fails (the solver then starts cold).
``solve_many`` releases the GIL and returns a dict of arrays, batch axis first, for every
robot ``tip_pose``, ``converged``, ``stable`` (1.0 / 0.0 / NaN where the test did not run),
``stability_margin``, ``unknowns``, ``residual``, ``iterations`` and ``reason`` (a list of
str, "" where converged); each chunk starts cold and goes on warm, a row that fails warm is
retried once cold, and a row that still fails is data (NaN, ``converged`` False, its
``reason``). Invalid input raises ``ValueError`` naming the parameter and value.
``cosserat.dask`` spreads large CTR sweeps over a Dask cluster.
"""

from ._core import (
    ConvergenceError,
    CtrResult,
    CtrRobot,
    CtrSolver,
    Rod,
    RodResult,
    RodSolver,
    RobotResult,
    Scenario,
    SolveError,
    SolveResult,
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
    "RobotResult",
    "Scenario",
    "SolveError",
    "SolveResult",
    "TdcrResult",
    "TdcrRobot",
    "TdcrSolver",
    "Tube",
    "load_scenario",
    "parse_scenario",
]
__version__ = "0.1.0"
