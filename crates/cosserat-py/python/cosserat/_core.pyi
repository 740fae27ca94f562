"""Type stubs of the extension module ``cosserat._core`` (hand-written; keep in step with
``crates/cosserat-py/src``). Units are SI, arrays float64 with the batch axis first."""

from os import PathLike
from typing import Literal, Mapping, Optional, TypedDict, Union, final

from typing_extensions import Self, disjoint_base

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
Path = Union[str, PathLike[str]]

class SolveError(RuntimeError):
    """A solve failed (e.g. a singular shooting Jacobian)."""

    termination: str
    """Why the iteration stopped."""
    iterations: Optional[int]
    """Iterations spent, over all attempts (None where not applicable)."""
    residual_norm: Optional[float]
    """Residual norm at the last iterate (None where not applicable)."""
    last_iterate: Optional[F64]
    """The unknowns at the last iterate (None where not applicable)."""

class ConvergenceError(SolveError):
    """The nonlinear solve did not meet its residual tolerance, or (``termination ==
    "quasi-static path"``) a CTR solve's quasi-static path found no equilibrium to go on with:
    the message says where (the path parameter and phase) and why; ``iterations`` is then the
    path steps taken, ``last_iterate`` the unknowns of the last path point."""

@disjoint_base
class SolveResult:
    """The result of one solve, any robot (the base of ``RodResult`` and ``RobotResult``, so of
    ``CtrResult`` and ``TdcrResult``)."""

    @property
    def tip_pose(self) -> F64:
        """``world_from_tip``, 4 x 4."""
    @property
    def converged(self) -> bool:
        """Whether the residual tolerance was met."""
    @property
    def termination(self) -> str:
        """Why the iteration stopped."""
    @property
    def iterations(self) -> int:
        """Newton iterations, over every attempt and continuation step."""
    @property
    def residual_norm(self) -> float:
        """The residual norm reached."""
    @property
    def stable(self) -> Optional[bool]:
        """The conjugate-point stability test: False means unstable (under a tip moment: past a divergence); None where it did not run."""
    @property
    def stability_margin(self) -> Optional[float]:
        """min over s of det B_u(s) / det B_u(0), negative past a conjugate point (positive means stable); None where the test did not run."""
    @property
    def unknowns(self) -> F64:
        """The solved unknowns (the robot's layout), the batch's ``unknowns`` row."""
    @property
    def compliance(self) -> Optional[F64]:
        """Tip compliance C^s (6, 6), rows ``[v; ω]``, columns ``[f; l]``; None unless computed."""
    @property
    def samples(self) -> Optional[Mapping[str, object]]:
        """The solution at ``at``: a dict of arrays, K first (None without ``at``)."""

JacobianName = Literal["dp", "ivp-fd", "bvp-fd"]

@final
class Rod:
    """A Cosserat (Kirchhoff) rod, validated at construction and immutable.

    The section is solid (``radius``) or a tube (``outer_radius``, optional ``inner_radius``);
    the material takes exactly one of ``shear_modulus`` and ``poisson_ratio``. ``gravity``
    (m/s², world frame, default ``(0, 0, -9.81)``) applies with ``density`` (kg/m³).
    """

    def __new__(
        cls,
        length: float,
        *,
        youngs_modulus: float,
        radius: Optional[float] = None,
        inner_radius: Optional[float] = None,
        outer_radius: Optional[float] = None,
        shear_modulus: Optional[float] = None,
        poisson_ratio: Optional[float] = None,
        precurvature: Optional[ArrayLike] = None,
        distributed_force: Optional[ArrayLike] = None,
        density: Optional[float] = None,
        gravity: Optional[ArrayLike] = None,
        base_position: Optional[ArrayLike] = None,
        base_rotation_vector: Optional[ArrayLike] = None,
    ) -> Self: ...
    @staticmethod
    def paper() -> Rod:
        """The collocation paper's rod: solid Nitinol, 2 mm diameter, 0.2 m, E = 70 GPa, ν = 0.3."""
    @staticmethod
    def from_scenario(path: Path) -> Rod:
        """The rod of a scenario TOML file (the CLI's format)."""
    @property
    def length(self) -> float:
        """Length L (m)."""
    @property
    def stiffness(self) -> F64:
        """diag(EI, EI, GJ) (N m²), (3,)."""
    @property
    def precurvature(self) -> F64:
        """Body-frame precurvature u* (1/m), (3,)."""
    @property
    def distributed_force(self) -> F64:
        """World-frame force per length (N/m), gravity included, (3,)."""
    @property
    def world_from_base(self) -> F64:
        """The base pose, 4 x 4."""

@final
class Scenario:
    """A scenario file: name, rod and world-frame tip load."""

    @property
    def name(self) -> str:
        """The file's ``name``, else its stem."""
    @property
    def rod(self) -> Rod:
        """The rod."""
    @property
    def force(self) -> F64:
        """Tip force (N), (3,)."""
    @property
    def moment(self) -> F64:
        """Tip moment (N m), (3,)."""

def load_scenario(path: Path) -> Scenario:
    """Reads a scenario TOML file; OSError if it cannot be read, ValueError if invalid."""

def parse_scenario(text: str, name: str = "scenario") -> Scenario:
    """Parses scenario TOML text."""

class RodSamples(TypedDict):
    """The solution at the requested arc lengths (K of them)."""

    s: F64
    pose: F64
    curvature: F64
    internal_moment: F64
    internal_force: F64

@final
class RodResult(SolveResult):
    """The result of one rod solve (``unknowns`` in the solver's layout)."""

    @property
    def residual_evaluations(self) -> int:
        """Residual evaluations."""
    @property
    def jacobian_evaluations(self) -> int:
        """Jacobian evaluations."""
    @property
    def load_steps(self) -> int:
        """Equal load steps taken from the previous state."""
    @property
    def continuation_steps(self) -> int:
        """Continuation steps of the fallback from the straight rod (0: none)."""
    @property
    def magnus_bound_warning(self) -> bool:
        """Collocation: a Magnus step exceeded the convergence bound."""
    @property
    def samples(self) -> Optional[RodSamples]:
        """The solution at ``at`` (None without ``at``)."""

class RodBatch(TypedDict, total=False):
    """``RodSolver.solve_many``'s arrays (B rows)."""

    tip_pose: F64
    compliance: F64
    converged: npt.NDArray[np.bool_]
    iterations: npt.NDArray[np.int64]
    residual: F64
    continuation_steps: npt.NDArray[np.int64]
    reason: list[str]
    stable: F64
    stability_margin: F64
    unknowns: F64

@final
class RodSolver:
    """A rod solver (collocation with ``nodes`` / ``magnus_order``, or shooting with
    ``integrator`` / ``step`` / ``tolerance``) holding its current state; with
    ``stability_check`` (default) every solve also runs the elastic-stability test."""

    def __new__(
        cls,
        rod: Rod,
        method: Literal["collocation", "shooting"] = "collocation",
        *,
        nodes: int = 10,
        magnus_order: Literal[4, 6] = 6,
        omitted_equation: Literal["nearest-base", "nearest-tip"] = "nearest-base",
        integrator: Literal["dp45", "rk4", "ab4"] = "dp45",
        step: Optional[float] = None,
        tolerance: Optional[float] = None,
        max_iterations: int = 50,
        stability_check: bool = True,
    ) -> Self: ...
    @property
    def rod(self) -> Rod:
        """The rod."""
    @property
    def unknowns(self) -> F64:
        """The current unknowns (solver-specific layout)."""
    def reset(self) -> None:
        """Makes the straight rod the current state."""
    def solve(
        self,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        *,
        wrench: Optional[ArrayLike] = None,
        compliance: Optional[Literal["ift", "dp", "ivp-fd", "bvp-fd"]] = None,
        at: Optional[ArrayLike] = None,
        warm: bool = True,
    ) -> RodResult:
        """Solves for a world-frame tip ``force`` (N) and ``moment`` (N m) (or ``wrench``),
        from the current state (``warm``) or the straight rod; raises ConvergenceError if it
        fails."""
    def solve_many(
        self,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        *,
        wrench: Optional[ArrayLike] = None,
        compliance: Optional[Literal["ift", "dp", "ivp-fd", "bvp-fd"]] = None,
        warm: bool = True,
        threads: Optional[int] = None,
        forces: Optional[ArrayLike] = None,
        moments: Optional[ArrayLike] = None,
    ) -> RodBatch:
        """Solves loads (B, 3) (or ``wrench`` (B, 6)) each warm-started from the previous row,
        a row that fails warm retried cold; failures are data. ``forces`` / ``moments``: the
        older spellings of ``force`` / ``moment``."""

@final
class Tube:
    """One tube (SI units), validated with its robot."""

    def __new__(
        cls,
        *,
        inner_diameter: float,
        outer_diameter: float,
        straight_length: float,
        curved_length: float,
        curvature: float,
        youngs_modulus: float,
        shear_modulus: float,
    ) -> Self: ...
    @property
    def inner_diameter(self) -> float:
        """Inner diameter (m)."""
    @property
    def outer_diameter(self) -> float:
        """Outer diameter (m)."""
    @property
    def straight_length(self) -> float:
        """Straight length (m)."""
    @property
    def curved_length(self) -> float:
        """Curved length (m)."""
    @property
    def curvature(self) -> float:
        """Precurvature (1/m)."""
    @property
    def youngs_modulus(self) -> float:
        """E (Pa)."""
    @property
    def shear_modulus(self) -> float:
        """G (Pa)."""
    @property
    def length(self) -> float:
        """Straight + curved length (m)."""

@final
class CtrRobot:
    """A concentric-tube robot, tubes innermost first; ``q = (α₁…α_n, β₁…β_n)``."""

    def __new__(cls, tubes: list[Tube], name: str = "ctr") -> Self: ...
    @staticmethod
    def table1() -> CtrRobot:
        """The Jacobian paper's Table I robot (3 tubes)."""
    @staticmethod
    def from_toml(path: Path) -> CtrRobot:
        """Reads a robot TOML file (the CLI's format)."""
    @staticmethod
    def parse_toml(text: str, name: str = "ctr") -> CtrRobot:
        """Parses robot TOML text."""
    @property
    def name(self) -> str:
        """The robot's name."""
    @property
    def tubes(self) -> list[Tube]:
        """The tubes, innermost first."""
    @property
    def tube_count(self) -> int:
        """n."""
    @property
    def actuator_count(self) -> int:
        """2n."""
    def validate(self, q: ArrayLike) -> None:
        """Raises ValueError naming the broken rule if ``q`` (2n,) is invalid."""
    def is_valid(self, q: ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each row of ``q`` (B, 2n) is valid."""
    def sample_configurations(self, count: int) -> F64:
        """``count`` evenly spread valid configurations (Halton), (count, 2n)."""
    def tip_arc_length(self, q: ArrayLike) -> float:
        """Tube 1's tip arc length β₁ + L₁ (m)."""

class CtrSamples(TypedDict, total=False):
    """The robot at the requested arc lengths (K of them)."""

    s: F64
    pose: F64
    curvature: F64
    angles: F64
    torsions: F64
    present: npt.NDArray[np.bool_]
    jacobian: F64
    compliance: F64

@disjoint_base
class RobotResult(SolveResult):
    """The result of one solve of an actuated robot (the base of ``CtrResult`` and
    ``TdcrResult``): what every robot's solver fills the same way."""

    @property
    def tip_arc_length(self) -> float:
        """The tip's arc length (m): the CTR's β₁ + L₁, the TDCR's length L."""
    @property
    def snapped(self) -> Optional[float]:
        """Where the solve's quasi-static path first snapped (CTR cold: path parameter, rotations in (0, 1], then the wrench in (1, 2]; CTR warm: fraction of the move; TDCR: λ of the path that gave the solution); None if it did not."""
    @property
    def cold(self) -> bool:
        """Whether the solve ran from the straight robot (started cold, or fell back to the cold path)."""
    @property
    def warm_fallback(self) -> bool:
        """Whether the quasi-Newton warm path gave up and the full solve ran instead."""
    @property
    def continuation_steps(self) -> int:
        """Steps of the quasi-static paths the solve followed (0 for a warm solve that needed none)."""

@final
class CtrResult(RobotResult):
    """The result of one CTR solve (``unknowns``: y_u = (u₁ₓ, u₁ᵧ, u₁z, u₂z … u_nz)(0), (n + 2,))."""

    @property
    def jacobian(self) -> Optional[F64]:
        """J^s (6, 2n): rows ``[v; ω]``, columns α₁…α_n, β₁…β_n."""
    @property
    def position_jacobian(self) -> Optional[F64]:
        """∂p/∂q (3, 2n)."""
    @property
    def samples(self) -> Optional[CtrSamples]:
        """The robot at ``at`` (None without ``at``)."""

class CtrBatch(TypedDict, total=False):
    """``CtrSolver.solve_many``'s arrays (B rows)."""

    tip_pose: F64
    jacobian: F64
    compliance: F64
    tip_arc_length: F64
    converged: npt.NDArray[np.bool_]
    stable: F64
    stability_margin: F64
    snapped: F64
    cold: npt.NDArray[np.bool_]
    warm_fallback: npt.NDArray[np.bool_]
    continuation_steps: npt.NDArray[np.int64]
    unknowns: F64
    residual: F64
    iterations: npt.NDArray[np.int64]
    reason: list[str]

@final
class CtrSolver:
    """A CTR solver: options and the last solution (the next solve's initial guess)."""

    def __new__(
        cls,
        robot: CtrRobot,
        *,
        integrator: Literal["dp45", "rk45", "rk23", "ab4", "rk4"] = "dp45",
        step: Optional[float] = None,
        tolerance: Optional[float] = None,
        residual_tolerance: Optional[float] = None,
        max_iterations: int = 50,
        stability_check: bool = True,
    ) -> Self: ...
    @property
    def robot(self) -> CtrRobot:
        """The robot."""
    @property
    def unknowns(self) -> Optional[F64]:
        """The last solution's unknowns, or None."""
    def reset(self) -> None:
        """The next solve starts from the straight robot."""
    def solve(
        self,
        q: ArrayLike,
        wrench: Optional[ArrayLike] = None,
        *,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        jacobian: Optional[JacobianName] = "dp",
        at: Optional[ArrayLike] = None,
        warm: bool = True,
    ) -> CtrResult:
        """Solves ``q`` (2n,) under the tip ``force`` and ``moment`` (3,) (or the six-vector
        ``wrench`` ``[f; l]``) from the last solution (``warm``) or the straight robot; raises
        ConvergenceError if it fails."""
    def solve_many(
        self,
        q: ArrayLike,
        wrench: Optional[ArrayLike] = None,
        *,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        jacobian: Optional[JacobianName] = "dp",
        warm: bool = True,
        threads: Optional[int] = None,
    ) -> CtrBatch:
        """Solves ``q`` (B, 2n) under ``force``/``moment`` (B, 3) or (3,) (or ``wrench`` (B, 6)
        or (6,)), a row that fails warm retried cold; failures are data."""

@final
class TdcrRobot:
    """A tendon-driven robot (segments, disks, tendons with their routing), validated and
    immutable; the TOML robot format of ``cosserat tdcr``."""

    @staticmethod
    def benchmark() -> TdcrRobot:
        """The benchmark robot of Rao et al. 2021 (``scenarios/tdcr-two-segment.toml``)."""
    @staticmethod
    def from_toml(path: Path) -> TdcrRobot:
        """Reads a robot file."""
    @staticmethod
    def parse_toml(text: str, name: str = "tdcr") -> TdcrRobot:
        """Parses robot TOML text."""
    @property
    def name(self) -> str:
        """The robot's name."""
    @property
    def tendon_count(self) -> int:
        """Number of tendons m."""
    @property
    def length(self) -> float:
        """Backbone length (m)."""
    @property
    def model(self) -> Literal["cosserat", "kirchhoff"]:
        """The backbone's rod theory."""

class TdcrSamples(TypedDict):
    """The robot at the requested arc lengths (K of them)."""

    s: F64
    pose: F64
    curvature: F64
    strain: F64
    tendon_points: F64

@final
class TdcrResult(RobotResult):
    """The result of one TDCR solve (``unknowns`` (6,): (v(0), u(0)) Cosserat, (n(0), u(0))
    Kirchhoff)."""

    @property
    def tensions(self) -> F64:
        """Tensions (m,), N: the given ones or those displacement control found."""
    @property
    def slack(self) -> Optional[npt.NDArray[np.bool_]]:
        """Displacement control: which tendons went slack; None for tensions."""
    @property
    def jacobian(self) -> Optional[F64]:
        """``J^s`` (6, m), rows ``[v; ω]``, columns the tendons (per N)."""
    @property
    def position_jacobian(self) -> Optional[F64]:
        """``∂p/∂τ`` (3, m)."""
    @property
    def tendon_lengths(self) -> F64:
        """Each tendon's length from the base to its end (m,), m."""
    @property
    def disks(self) -> F64:
        """The disks' positions (D, 3), world frame, m."""
    @property
    def samples(self) -> Optional[TdcrSamples]:
        """The robot at ``at`` (None without ``at``)."""

class TdcrBatch(TypedDict, total=False):
    """``TdcrSolver.solve_many``'s arrays (B rows)."""

    tip_pose: F64
    jacobian: F64
    compliance: F64
    tip_arc_length: F64
    converged: npt.NDArray[np.bool_]
    stable: F64
    stability_margin: F64
    snapped: F64
    cold: npt.NDArray[np.bool_]
    warm_fallback: npt.NDArray[np.bool_]
    continuation_steps: npt.NDArray[np.int64]
    unknowns: F64
    residual: F64
    iterations: npt.NDArray[np.int64]
    reason: list[str]

@final
class TdcrSolver:
    """A TDCR solver: options and the last solution (the next solve's start)."""

    def __new__(
        cls,
        robot: TdcrRobot,
        *,
        integrator: Literal["dp45", "rk45", "rk23", "ab4", "rk4"] = "rk45",
        step: Optional[float] = None,
        tolerance: Optional[float] = None,
        residual_tolerance: Optional[float] = None,
        max_iterations: int = 30,
        stability_check: bool = True,
    ) -> Self: ...
    @property
    def robot(self) -> TdcrRobot:
        """The robot."""
    def reset(self) -> None:
        """The next solve is cold (from the straight robot)."""
    def solve(
        self,
        tensions: Optional[ArrayLike] = None,
        *,
        displacements: Optional[ArrayLike] = None,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        wrench: Optional[ArrayLike] = None,
        jacobian: Optional[JacobianName] = "dp",
        at: Optional[ArrayLike] = None,
        warm: bool = True,
    ) -> TdcrResult:
        """Solves ``tensions`` (m,) or tendon ``displacements`` (m,) under the tip ``force`` and
        ``moment`` (or ``wrench``) from the last solution (``warm``) or the straight robot;
        raises ConvergenceError if it fails."""
    def solve_many(
        self,
        tensions: ArrayLike,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        *,
        wrench: Optional[ArrayLike] = None,
        jacobian: Optional[JacobianName] = "dp",
        warm: bool = True,
        threads: Optional[int] = None,
    ) -> TdcrBatch:
        """Solves tensions (B, m) under ``force``/``moment`` (B, 3) or (3,) (or ``wrench``),
        each warm-started from the previous row, a row that fails warm retried cold; failures
        are data."""
