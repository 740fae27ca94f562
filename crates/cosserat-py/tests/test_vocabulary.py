"""The one keyword vocabulary and batch machinery of every robot (rod, CTR, TDCR), called the
same way on each: loads as force/moment or wrench, the sensitivity keyword, warm=, threads=,
the batch's dict of arrays, failed rows as data and the result base."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import pytest

import cosserat

Q0 = np.array([0.0, 0.5, -0.5, -0.25, -0.15, -0.05])
T0 = np.array([0.0, 0.0, 0.0, 3.0, 1.0, 0.0])
COMMON = {"tip_pose", "converged", "stable", "stability_margin", "unknowns", "residual",
          "iterations", "reason"}


@dataclass
class Robot:
    """A robot's solver, its actuation (None: a rod) and the name of its sensitivity keyword."""

    name: str
    make: Callable[..., Any]
    actuation: np.ndarray | None
    sensitivity: str
    unknowns: int

    def rows(self, count: int) -> tuple:
        """The positional actuation of a batch of `count` rows along a slow sweep."""
        if self.actuation is None:
            return ()
        a = np.tile(self.actuation, (count, 1))
        a[:, 0 if self.name == "ctr" else 4] += np.linspace(0.0, 0.2, count)
        return (a,)

    def one(self, rows: tuple, k: int) -> tuple:
        return () if not rows else (rows[0][k],)


def forces(count: int) -> np.ndarray:
    """Tip forces (count, 3) about FORCE: a batch's loads (they give a rod's row count)."""
    f = np.tile(FORCE, (count, 1))
    f[:, 0] += np.linspace(0.0, 0.05, count)
    return f


ROBOTS = [
    Robot("rod", lambda **kw: cosserat.RodSolver(cosserat.Rod.paper(), **kw), None,
          "compliance", 33),
    Robot("ctr", lambda **kw: cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4",
                                                 step=0.01, **kw), Q0, "jacobian", 5),
    Robot("tdcr", lambda **kw: cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark(), **kw), T0,
          "jacobian", 6),
]
FORCE = np.array([0.02, 0.05, -0.1])
MOMENT = np.array([0.0, 0.002, 0.0])


@pytest.fixture(params=ROBOTS, ids=[r.name for r in ROBOTS])
def robot(request) -> Robot:
    return request.param


def test_force_and_moment_are_the_wrench_in_solve_and_solve_many(robot):
    rows = robot.rows(4)
    kw = {robot.sensitivity: "dp"}
    f = forces(4)
    a = robot.make().solve_many(*rows, force=f, moment=MOMENT, threads=1, **kw)
    wrench = np.hstack([f, np.tile(MOMENT, (4, 1))])
    b = robot.make().solve_many(*rows, wrench=wrench, threads=1, **kw)
    assert a["converged"].all() and set(a) == set(b)
    for key in a:
        if key != "reason":
            np.testing.assert_array_equal(a[key], b[key])
    one = robot.make().solve(*robot.one(rows, 0), force=f[0], moment=MOMENT, **kw)
    six = robot.make().solve(*robot.one(rows, 0), wrench=wrench[0], **kw)
    np.testing.assert_array_equal(one.tip_pose, six.tip_pose)
    np.testing.assert_array_equal(one.compliance, six.compliance)
    with pytest.raises(ValueError, match="not both"):
        robot.make().solve(*robot.one(rows, 0), force=FORCE, wrench=wrench[0])
    with pytest.raises(ValueError, match=r"wrench must have shape \(4, 6\) or \(6,\)"):
        robot.make().solve_many(*rows, wrench=np.zeros((4, 5)))


def test_the_dict_of_arrays_is_the_same_for_every_robot(robot):
    rows = robot.rows(3)
    plain = robot.make().solve_many(*rows, force=forces(3), threads=1,
                                    **{robot.sensitivity: None})
    assert COMMON <= set(plain) and "compliance" not in plain and "jacobian" not in plain
    assert plain["tip_pose"].shape == (3, 4, 4) and plain["converged"].dtype == np.bool_
    assert plain["iterations"].dtype == np.int64 and plain["unknowns"].shape == (3, robot.unknowns)
    assert plain["reason"] == ["", "", ""] and np.isin(plain["stable"], [0.0, 1.0]).all()
    full = robot.make().solve_many(*rows, force=forces(3), threads=1, **{robot.sensitivity: "dp"})
    assert full["compliance"].shape == (3, 6, 6)
    assert ("jacobian" in full) == (robot.actuation is not None)
    with pytest.raises(ValueError, match=f"{robot.sensitivity} must be"):
        robot.make().solve_many(*rows, force=forces(3), **{robot.sensitivity: "magic"})
    with pytest.raises(ValueError, match="threads must be at least 1"):
        robot.make().solve_many(*rows, force=forces(3), threads=0)


def test_warm_false_rows_are_cold_single_solves_for_any_thread_count(robot):
    rows, f = robot.rows(6), forces(6)
    one = robot.make().solve_many(*rows, force=f, warm=False, threads=1)
    two = robot.make().solve_many(*rows, force=f, warm=False, threads=2)
    for key in one:
        if key != "reason":
            np.testing.assert_array_equal(one[key], two[key])
    solver = robot.make()
    for k in [0, 3, 5]:
        r = solver.solve(*robot.one(rows, k), force=f[k], warm=False)
        np.testing.assert_array_equal(r.tip_pose, one["tip_pose"][k])
        np.testing.assert_array_equal(r.unknowns, one["unknowns"][k])
    # Warm rows follow the sweep from the previous solution: the same equilibria.
    warm = robot.make().solve_many(*rows, force=f, warm=True, threads=1)
    np.testing.assert_allclose(warm["tip_pose"], one["tip_pose"], rtol=0, atol=1e-8)


def test_single_solves_return_the_result_base(robot):
    rows = robot.rows(1)
    r = robot.make().solve(*robot.one(rows, 0), force=FORCE, **{robot.sensitivity: "dp"})
    assert isinstance(r, cosserat.SolveResult) and r.converged and r.stable is True
    assert r.tip_pose.shape == (4, 4) and r.unknowns.shape == (robot.unknowns,)
    assert r.compliance.shape == (6, 6) and r.iterations >= 0 and r.residual_norm >= 0
    assert r.termination == "residual below tolerance" and r.stability_margin > 0
    assert repr(r).startswith(type(r).__name__ + "(converged=True")
    s = robot.make().solve(*robot.one(rows, 0), force=FORCE, at=[0.0, 0.1])
    assert s.samples["s"].tolist() == [0.0, 0.1] and s.samples["pose"].shape == (2, 4, 4)
    with pytest.raises(ValueError, match="arc length s = 9"):
        robot.make().solve(*robot.one(rows, 0), at=[9.0])


def test_failed_rows_are_data_and_the_next_row_starts_cold(robot):
    if robot.actuation is None:
        solver = robot.make(max_iterations=1)
        out = solver.solve_many([[0, 0, 0], [0, 18.9, 1.89], [0, 0, 0]], threads=1)
        assert out["converged"].tolist() == [True, False, True]
        failed = 1
    else:
        solver = robot.make(residual_tolerance=1e-300, max_iterations=2)
        out = solver.solve_many(*robot.rows(2), force=forces(2), threads=1)
        assert not out["converged"].any()
        failed = 0
    assert np.isnan(out["tip_pose"][failed]).all() and np.isnan(out["unknowns"][failed]).all()
    assert np.isnan(out["stable"][failed])
    assert out["reason"][failed].startswith("solver did not converge")
