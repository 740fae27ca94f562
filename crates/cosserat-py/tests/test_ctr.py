"""Concentric-tube robots: shapes and dtypes, errors, agreement with the CLI, threads, the GIL,
pickling."""

from __future__ import annotations

import json
import pickle
import threading
import time

import numpy as np
import pytest

import cosserat
from conftest import SCENARIOS, run_json, run_lines

Q0 = [0.0, 0.5, -0.5, -0.25, -0.15, -0.05]
PUSH = [0.0, 0.0, -0.4, 0.0, 0.0, 0.0]


def trajectory(count: int, dt: float = 1e-2) -> np.ndarray:
    """The benchmark trajectory about Q0 (cosserat::fixtures::ctr_trajectory)."""
    t = np.arange(count) * dt
    q = np.tile(Q0, (count, 1))
    q[:, 0] += 0.3 * np.sin(t)
    q[:, 1] += 0.2 * t
    q[:, 3] += 0.02 * np.sin(t)
    return q


@pytest.fixture(scope="module")
def solver() -> cosserat.CtrSolver:
    return cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", step=0.01)


def test_solve_shapes_and_dtypes(solver):
    r = solver.solve(Q0, PUSH, at=[0.0, 0.1, 0.2])
    assert r.converged and r.stable is True
    assert r.tip_pose.shape == (4, 4) and r.jacobian.shape == (6, 6)
    assert r.compliance.shape == (6, 6) and r.position_jacobian.shape == (3, 6)
    assert r.unknowns.shape == (5,) and r.tip_pose.dtype == np.float64
    s = r.samples
    assert s["pose"].shape == (3, 4, 4) and s["angles"].shape == (3, 3)
    assert s["present"].dtype == np.bool_ and s["jacobian"].shape == (3, 6, 6)
    assert r.tip_arc_length == pytest.approx(0.35)


def test_solve_many_shapes_and_dtypes(solver):
    out = solver.solve_many(trajectory(20), PUSH, threads=1)
    shapes = {k: v.shape for k, v in out.items() if k != "reason"}
    assert shapes == {
        "tip_pose": (20, 4, 4), "jacobian": (20, 6, 6), "compliance": (20, 6, 6),
        "tip_arc_length": (20,), "converged": (20,), "stable": (20,), "stability_margin": (20,),
        "snapped": (20,), "cold": (20,), "warm_fallback": (20,), "continuation_steps": (20,),
        "unknowns": (20, 5), "residual": (20,), "iterations": (20,),
    }
    assert out["converged"].dtype == np.bool_ and out["iterations"].dtype == np.int64
    assert out["converged"].all() and (out["stable"] == 1.0).all() and out["reason"] == [""] * 20
    plain = solver.solve_many(trajectory(5), jacobian=None, threads=1)
    assert "jacobian" not in plain and plain["tip_pose"].shape == (5, 4, 4)


def test_stable_is_evaluated_under_a_tip_moment(solver):
    # The conjugate-point test runs under a (non-conservative) tip moment too: a divergence test.
    out = solver.solve_many(trajectory(3), [0, 0, 0, 0.01, 0, 0], threads=1)
    assert out["converged"].all() and np.isin(out["stable"], [0.0, 1.0]).all()
    assert solver.solve(Q0, [0, 0, 0, 0.01, 0, 0]).stable is not None


def test_solve_agrees_with_cli_to_the_last_bit(cli):
    robot = SCENARIOS / "ctr-table1.toml"
    q = [0.3, -0.2, 0.1, -0.25, -0.15, -0.05]
    for args, kwargs, method in [
        (["--integrator", "ab4", "--step", "0.01"], {"integrator": "ab4", "step": 0.01}, "dp"),
        ([], {}, "dp"),
        (["--integrator", "rk4", "--jacobian", "ivp-fd"], {"integrator": "rk4"}, "ivp-fd"),
    ]:
        ref = run_json(cli, "ctr", "solve", str(robot), "--q", ",".join(map(str, q)),
                       "--force", "0,0,-0.4", *args)
        s = cosserat.CtrSolver(cosserat.CtrRobot.from_toml(robot), **kwargs)
        r = s.solve(q, PUSH, jacobian=method)
        np.testing.assert_array_equal(r.tip_pose[:3, 3], ref["tip_position"])
        np.testing.assert_array_equal(r.tip_pose[:3, :3], ref["tip_rotation"])
        np.testing.assert_array_equal(r.jacobian, ref["tip_jacobian"])
        np.testing.assert_array_equal(r.compliance, ref["tip_compliance"])
        np.testing.assert_array_equal(r.position_jacobian, ref["tip_position_jacobian"])
        assert r.stable == ref["stable"] and r.iterations == ref["iterations"]


def test_solve_many_agrees_with_ctr_batch(cli, tmp_path, solver):
    # The CLI reads JSON numbers exactly (serde_json with float_roundtrip).
    q = trajectory(60)
    cases = tmp_path / "cases.jsonl"
    cases.write_text("".join(
        json.dumps({"q": row.tolist(), "force": PUSH[:3], "moment": PUSH[3:]}) + "\n" for row in q
    ))
    lines = run_lines(cli, "ctr", "batch", str(SCENARIOS / "ctr-table1.toml"), "--cases", str(cases),
                      "--integrator", "ab4", "--step", "0.01")
    out = solver.solve_many(q, PUSH, threads=1)
    assert len(lines) == 60
    for k, line in enumerate(lines):
        assert line["converged"] and out["converged"][k]
        np.testing.assert_array_equal(out["tip_pose"][k, :3, 3], line["tip_position"])
        np.testing.assert_array_equal(out["jacobian"][k], line["tip_jacobian"])
        np.testing.assert_array_equal(out["compliance"][k], line["tip_compliance"])


def test_tube_parameters_file_and_table1_agree():
    t1 = cosserat.CtrRobot.table1()
    tubes = [
        cosserat.Tube(inner_diameter=i * 1e-3, outer_diameter=o * 1e-3, straight_length=ls,
                      curved_length=lc, curvature=k, youngs_modulus=60e9, shear_modulus=23.1e9)
        for i, o, ls, lc, k in [(0.5, 1.0, 0.45, 0.15, 20.0), (1.25, 1.75, 0.25, 0.15, 10.0),
                                (2.0, 2.5, 0.10, 0.10, 5.0)]
    ]
    robots = [t1, cosserat.CtrRobot(tubes), cosserat.CtrRobot.from_toml(SCENARIOS / "ctr-table1.toml")]
    poses = [cosserat.CtrSolver(r, integrator="ab4").solve(Q0).tip_pose for r in robots]
    for p in poses[1:]:
        np.testing.assert_array_equal(p, poses[0])


def test_threads_warm_false_is_bitwise_identical(solver):
    q = cosserat.CtrRobot.table1().sample_configurations(40)
    one = solver.solve_many(q, PUSH, warm=False, threads=1)
    two = solver.solve_many(q, PUSH, warm=False, threads=2)
    for key in one:
        if key == "reason":
            assert one[key] == two[key]
        else:
            np.testing.assert_array_equal(one[key], two[key])
    # And each row is the single cold solve.
    for k in [0, 17]:
        r = cosserat.CtrSolver(solver.robot, integrator="ab4", step=0.01).solve(q[k], PUSH)
        if one["converged"][k]:
            np.testing.assert_array_equal(r.jacobian, one["jacobian"][k])


def test_threads_warm_true_differs_only_by_warm_starts(solver):
    # A slow trajectory on one equilibrium branch (on a faster one the Table I robot's cold
    # start at row 100 lands on another branch than the warm trajectory followed: see the
    # solve_many docstring).
    q = trajectory(200, dt=1e-3)
    one = solver.solve_many(q, PUSH, threads=1)
    two = solver.solve_many(q, PUSH, threads=2)
    assert one["converged"].all() and two["converged"].all()
    # The first chunk is the same work; the second restarts from the straight robot.
    np.testing.assert_array_equal(one["tip_pose"][:100], two["tip_pose"][:100])
    np.testing.assert_allclose(one["tip_pose"], two["tip_pose"], atol=1e-8)
    np.testing.assert_allclose(one["jacobian"], two["jacobian"], rtol=1e-5, atol=1e-7)


def test_gil_is_released_during_a_batch(solver):
    q = trajectory(8000)  # about half a second
    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.1)
    a, t0 = ticks, time.perf_counter()
    time.sleep(0.2)
    alone = (ticks - a) / (time.perf_counter() - t0)  # ticks/s with the main thread asleep
    before = ticks
    start = time.perf_counter()
    solver.solve_many(q, PUSH, threads=1)
    elapsed = time.perf_counter() - start
    during = ticks - before
    stop.set()
    t.join()
    # Holding the GIL for the call would leave the counter at most one switch interval (5 ms)
    # of ticks, ~1 % of the call; released, it keeps at least a share of a core.
    assert elapsed > 0.2 and during > 0.1 * alone * elapsed, (elapsed, during, alone)


def test_invalid_input_raises_value_error_naming_it(solver):
    with pytest.raises(ValueError, match=r"q\[1\] = .*tube 1: insertion β = 0.1 m must be ≤"):
        solver.solve_many([Q0, [0, 0, 0, 0.1, 0, 0]])
    with pytest.raises(ValueError, match=r"q must have shape \(B, 6\), got \(3, 5\)"):
        solver.solve_many(np.zeros((3, 5)))
    with pytest.raises(ValueError, match=r"wrench must have shape \(2, 6\) or \(6,\), got \(3, 6\)"):
        solver.solve_many([Q0, Q0], np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"q\[2\] must be finite, got inf"):
        solver.solve([0, 0, np.inf, -0.25, -0.15, -0.05])
    with pytest.raises(ValueError, match="jacobian must be"):
        solver.solve(Q0, jacobian="magic")
    with pytest.raises(ValueError, match="threads must be at least 1"):
        solver.solve_many([Q0], threads=0)
    with pytest.raises(ValueError, match="step=0.01 applies to the fixed-step integrators"):
        cosserat.CtrSolver(solver.robot, step=0.01)
    with pytest.raises(ValueError, match="outside"):
        solver.solve(Q0, at=[0.5])
    with pytest.raises(ValueError, match="tube 1: .*diameter"):
        cosserat.CtrRobot([cosserat.Tube(inner_diameter=1e-3, outer_diameter=0.5e-3,
                                         straight_length=0.1, curved_length=0.1, curvature=1.0,
                                         youngs_modulus=1e9, shear_modulus=1e9)])
    with pytest.raises(ValueError, match="curvatur"):
        cosserat.CtrRobot.parse_toml("[[tube]]\ncurvatur = 1.0\n")
    assert solver.robot.is_valid([Q0, [0, 0, 0, 0.1, 0, 0]]).tolist() == [True, False]


def test_failures_raise_with_statistics_and_are_data_in_a_batch():
    s = cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4", max_iterations=1)
    with pytest.raises(cosserat.ConvergenceError) as info:
        s.solve([0.0, 2.5, -2.0, -0.25, -0.15, -0.05])
    # One Newton iteration per step cannot follow the path: the error says where it stopped
    # (iterations: the path steps taken) and the unknowns of its last point.
    e = info.value
    assert e.termination == "quasi-static path" and "t = " in str(e)
    assert e.iterations >= 1 and e.last_iterate.shape == (5,)
    impossible = cosserat.CtrSolver(cosserat.CtrRobot.table1(), integrator="ab4",
                                    residual_tolerance=1e-300, max_iterations=2)
    out = impossible.solve_many(trajectory(3), threads=1)
    assert not out["converged"].any() and np.isnan(out["tip_pose"]).all()
    assert np.isnan(out["jacobian"]).all() and np.isnan(out["stable"]).all()
    assert all(r.startswith("solver did not converge") for r in out["reason"])


def test_pickle_round_trip(solver):
    robot = pickle.loads(pickle.dumps(solver.robot))
    assert [t.__repr__() for t in robot.tubes] == [t.__repr__() for t in solver.robot.tubes]
    copy = pickle.loads(pickle.dumps(solver))
    assert repr(copy) == repr(solver)
    a = solver.solve_many(trajectory(10), PUSH, threads=1)
    b = copy.solve_many(trajectory(10), PUSH, threads=1)
    np.testing.assert_array_equal(a["jacobian"], b["jacobian"])


def test_cold_solves_follow_the_path_and_report_snaps_and_margins():
    # The configuration whose former cold solve failed after ~40 s: the quasi-static path
    # snaps once in the rotations and ends on a stable equilibrium.
    q = [-2.9025, 2.3639, -0.2028, -0.23054, -0.18080, -0.045236]
    fresh = cosserat.CtrSolver(cosserat.CtrRobot.table1())
    r = fresh.solve(q, PUSH)
    assert r.converged and r.stable is True and r.stability_margin > 0.0
    assert 0.0 < r.snapped <= 1.0
    out = cosserat.CtrSolver(cosserat.CtrRobot.table1()).solve_many([q, q], PUSH, warm=False,
                                                                    threads=1)
    assert np.all(out["snapped"] == r.snapped) and np.all(out["stability_margin"] > 0.0)
    np.testing.assert_allclose(out["tip_pose"][0], r.tip_pose, rtol=0, atol=1e-9)
    # Warm from its unknowns: no snap, the same equilibrium (at most one iteration: the cold
    # solve's last pass carried the unknowns' sensitivities in its adaptive error norm, so a
    # plain pass at the same unknowns takes other steps and its residual may exceed 1e-12).
    again = fresh.solve(q, PUSH)
    assert again.snapped is None and again.iterations <= 1
    np.testing.assert_allclose(again.tip_pose, r.tip_pose, rtol=0, atol=1e-9)


def test_force_and_moment_are_the_wrench(solver):
    solver.reset()
    a = solver.solve(Q0, PUSH, jacobian=None)
    solver.reset()
    b = solver.solve(Q0, force=PUSH[:3], moment=PUSH[3:], jacobian=None)
    np.testing.assert_array_equal(a.tip_pose, b.tip_pose)
    q = trajectory(4)
    m1 = solver.solve_many(q, PUSH, jacobian=None, threads=1)
    m2 = solver.solve_many(q, force=PUSH[:3], jacobian=None, threads=1)
    np.testing.assert_array_equal(m1["tip_pose"], m2["tip_pose"])
    with pytest.raises(ValueError, match="not both"):
        solver.solve(Q0, PUSH, force=[0, 0, 1])


def test_robot_fields_are_the_tdcrs_too():
    # RobotResult and the batch columns of the one core RobotSolution: cold on the first solve
    # only, warm_fallback where the quasi-Newton warm path could not make the move,
    # continuation_steps (the cold path's steps on the first solve, none on a warm one).
    push = [0.0, 0.0, -0.1, 0.0, 0.0, 0.0]
    near, far = [1.5, 2.5, -0.5, -0.2, -0.15, -0.05], [3.0, -2.0, -0.5, -0.2, -0.15, -0.05]
    fresh = cosserat.CtrSolver(cosserat.CtrRobot.table1())
    first = fresh.solve(Q0, push, jacobian=None)
    assert isinstance(first, cosserat.RobotResult) and isinstance(first, cosserat.SolveResult)
    assert first.cold and first.continuation_steps > 0 and first.tip_arc_length == 0.35
    again = fresh.solve(Q0, push, jacobian=None)
    assert not again.cold and again.snapped is None and again.continuation_steps == 0
    out = fresh.solve_many([[0.0, 1.0, -0.5, -0.25, -0.15, -0.05], near, far], push,
                           jacobian=None, threads=1)
    assert out["converged"].all(), out["reason"]
    assert out["cold"].tolist() == [True, False, False]
    assert out["warm_fallback"].tolist() == [False, False, True]
    steps = out["continuation_steps"]
    assert steps.dtype == np.int64 and steps[0] > 0 and (steps[1:] == 0).all()
