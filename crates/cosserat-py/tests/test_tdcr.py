"""Tendon-driven robots: shapes, agreement with the CLI, displacement control, pickling."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import cosserat
from conftest import SCENARIOS, run_json

T = [0.0, 0.0, 0.0, 3.0, 1.0, 0.0]


def test_solve_shapes_and_agreement_with_the_cli(cli):
    robot = cosserat.TdcrRobot.benchmark()
    assert robot.tendon_count == 6 and robot.model == "cosserat" and robot.length == 0.4
    r = cosserat.TdcrSolver(robot).solve(T, force=[0.2, 0, 0], at=[0.1, 0.4])
    assert r.converged and r.stable is True
    assert r.jacobian.shape == (6, 6) and r.compliance.shape == (6, 6)
    assert r.disks.shape == (20, 3) and r.tendon_lengths.shape == (6,)
    s = r.samples
    assert s["tendon_points"].shape == (2, 6, 3)
    # Tendons 1–3 end at 0.2 m: NaN at the tip.
    assert np.isnan(s["tendon_points"][1, 0]).all() and not np.isnan(s["tendon_points"][1, 3]).any()
    ref = run_json(cli, "tdcr", "solve", str(SCENARIOS / "tdcr-two-segment.toml"),
                   "--tensions", ",".join(map(str, T)), "--force", "0.2,0,0")
    np.testing.assert_array_equal(r.tip_pose[:3, 3], ref["tip_position"])
    np.testing.assert_array_equal(r.jacobian, ref["tip_jacobian"])


def test_displacements_and_slack():
    solver = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark())
    r = solver.solve(displacements=[1e-3, -1e-3, -1e-3, 0, -1e-3, -1e-3], jacobian=None)
    assert r.tensions[0] > 0 and not r.slack[0]
    assert (r.slack == (r.tensions == 0)).all()


def test_solve_many_rows_and_failures_are_data():
    solver = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark(), max_iterations=30)
    t = np.zeros((20, 6))
    t[:, 3] = np.linspace(0, 5, 20)
    out = solver.solve_many(t, [0.0, 0.05, 0.0], threads=2)
    assert out["converged"].all() and out["jacobian"].shape == (20, 6, 6)
    single = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark())
    r = single.solve(t[7], force=[0.0, 0.05, 0.0])
    np.testing.assert_allclose(r.tip_pose, out["tip_pose"][7], atol=1e-9)
    with pytest.raises(ValueError, match="tension"):
        solver.solve_many(-np.ones((2, 6)))


def test_a_cold_path_that_stops_raises_where_it_stopped():
    # 10⁵ N on one tendon: no equilibrium on the way, and the error says where the last of the
    # cold paths stopped (the CTR's ConvergenceError: iterations are the path steps taken).
    solver = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark())
    with pytest.raises(cosserat.ConvergenceError) as info:
        solver.solve([1e5, 0, 0, 0, 0, 0])
    e = info.value
    assert e.termination == "quasi-static path" and "t = " in str(e)
    assert "tensions and load" in str(e) and e.last_iterate.shape == (6,)


def test_invalid_input_and_pickling():
    robot = cosserat.TdcrRobot.benchmark()
    solver = cosserat.TdcrSolver(robot, integrator="ab4", step=2e-3)
    with pytest.raises(ValueError, match="tensions must have shape"):
        solver.solve([1.0, 2.0])
    with pytest.raises(ValueError, match="exactly one"):
        solver.solve(T, displacements=T)
    with pytest.raises(ValueError, match="integrator"):
        cosserat.TdcrSolver(robot, integrator="euler")
    with pytest.raises(ValueError, match="offset"):
        cosserat.TdcrRobot.parse_toml(
            (SCENARIOS / "tdcr-two-segment.toml").read_text().replace("offset = 0.01", "offset = -1"))
    again = pickle.loads(pickle.dumps(solver))
    a, b = solver.solve(T, jacobian=None), again.solve(T, jacobian=None)
    np.testing.assert_array_equal(a.tip_pose, b.tip_pose)


def test_robot_fields_are_the_ctrs_too():
    # RobotResult and the batch columns of the one core RobotSolution: tip_arc_length (the
    # length), snapped (None / NaN: not reported by the TDCR), cold on the first solve only.
    solver = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark())
    r = solver.solve(T, force=[0.2, 0, 0])
    assert isinstance(r, cosserat.RobotResult) and isinstance(r, cosserat.SolveResult)
    assert r.cold and r.tip_arc_length == 0.4 and r.snapped is None
    assert isinstance(r.warm_fallback, bool) and r.continuation_steps >= 0
    again = solver.solve(T, force=[0.2, 0, 0])
    assert not again.cold
    out = solver.solve_many(np.tile(T, (3, 1)), [0.2, 0, 0], threads=1)
    assert out["converged"].all() and (out["tip_arc_length"] == 0.4).all()
    assert np.isnan(out["snapped"]).all() and out["cold"].tolist() == [True, False, False]
    assert out["warm_fallback"].dtype == np.bool_ and out["continuation_steps"].dtype == np.int64
    failed = solver.solve_many([T, [0.0, 0.0, 0.0, 1e6, 0.0, 0.0]], threads=1)
    assert failed["converged"].tolist() == [True, False]
    assert failed["tip_arc_length"].tolist() == [0.4, 0.4]
