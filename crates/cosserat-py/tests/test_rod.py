"""Rods: shapes and dtypes, errors, agreement with the CLI, pickling, physics."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

import cosserat
from conftest import SCENARIOS, run_json, run_lines

F50 = [0.0, 3.63, 0.362]  # the collocation paper's 50° load (N)


def test_solve_shapes_and_dtypes():
    solver = cosserat.RodSolver(cosserat.Rod.paper())
    r = solver.solve(F50, at=[0.0, 0.1, 0.2], compliance="ift")
    assert r.converged and r.termination == "residual below tolerance"
    assert r.tip_pose.shape == (4, 4) and r.tip_pose.dtype == np.float64
    np.testing.assert_array_equal(r.tip_pose[3], [0, 0, 0, 1])
    assert r.compliance.shape == (6, 6)
    s = r.samples
    assert s["pose"].shape == (3, 4, 4) and s["curvature"].shape == (3, 3)
    assert s["internal_force"].shape == (3, 3) and s["s"].tolist() == [0.0, 0.1, 0.2]
    np.testing.assert_array_equal(s["pose"][-1], r.tip_pose)
    # n(L) is the tip force.
    np.testing.assert_allclose(s["internal_force"][-1], F50, atol=1e-9)


def test_solve_many_shapes_and_warm_rows():
    solver = cosserat.RodSolver(cosserat.Rod.paper())
    forces = np.random.default_rng(1).uniform(-1, 1, (50, 3))
    out = solver.solve_many(forces, [0.0, 0.0, 0.1], threads=1)
    assert out["tip_pose"].shape == (50, 4, 4) and out["converged"].dtype == np.bool_
    assert out["iterations"].dtype == np.int64 and out["residual"].shape == (50,)
    assert out["converged"].all() and out["reason"] == [""] * 50
    # Row k equals a single solve warm-started from row k - 1's solution.
    single = cosserat.RodSolver(cosserat.Rod.paper())
    for k in range(3):
        r = single.solve(forces[k], [0.0, 0.0, 0.1])
        np.testing.assert_array_equal(r.tip_pose, out["tip_pose"][k])


def test_solve_agrees_with_cli_to_the_last_bit(cli):
    scenario = SCENARIOS / "nitinol-rod-50deg.toml"
    for args, kwargs in [
        ([], {}),
        (["--method", "shooting", "--integrator", "rk4", "--step", "1e-3"],
         {"method": "shooting", "integrator": "rk4", "step": 1e-3}),
        (["--nodes", "14", "--magnus-order", "4"], {"nodes": 14, "magnus_order": 4}),
    ]:
        ref = run_json(cli, "rod", "solve", str(scenario), *args)
        sc = cosserat.load_scenario(scenario)
        r = cosserat.RodSolver(sc.rod, **kwargs).solve(sc.force, sc.moment)
        np.testing.assert_array_equal(r.tip_pose[:3, 3], ref["tip_position"])
        np.testing.assert_array_equal(r.tip_pose[:3, :3], ref["tip_rotation"])
        assert r.iterations == ref["iterations"]


@pytest.mark.parametrize("method", ["ift", "dp"])
def test_compliance_agrees_with_cli(cli, method):
    scenario = SCENARIOS / "nitinol-rod-50deg.toml"
    ref = run_json(cli, "rod", "solve", str(scenario), "--compliance", method)
    sc = cosserat.load_scenario(scenario)
    r = cosserat.RodSolver(sc.rod).solve(sc.force, sc.moment, compliance=method)
    np.testing.assert_array_equal(r.compliance, ref["tip_compliance"])


def test_solve_many_agrees_with_rod_batch(cli, tmp_path):
    rng = np.random.default_rng(7)
    # The CLI reads JSON numbers exactly (serde_json with float_roundtrip).
    forces = rng.uniform(-2, 2, (40, 3))
    moments = rng.uniform(-0.3, 0.3, (40, 3))
    loads = tmp_path / "loads.jsonl"
    loads.write_text(
        "".join(json.dumps({"force": f.tolist(), "moment": m.tolist()}) + "\n"
                for f, m in zip(forces, moments))
    )
    lines = run_lines(cli, "rod", "batch", str(SCENARIOS / "nitinol-rod.toml"), "--loads", str(loads))
    out = cosserat.RodSolver(cosserat.Rod.from_scenario(SCENARIOS / "nitinol-rod.toml")).solve_many(
        forces, moments, threads=1
    )
    assert len(lines) == 40
    for k, line in enumerate(lines):
        assert line["converged"] == bool(out["converged"][k])
        np.testing.assert_array_equal(out["tip_pose"][k, :3, 3], line["tip_position"])


def test_small_load_compliance_is_euler_bernoulli():
    # Cantilever under a tiny tip force f_x: ∂p_x/∂f_x = L³/3EI and the tip turns about y by
    # ∂θ_y/∂f_x = L²/2EI; the spatial compliance's linear row is v = ∂p/∂f − ω × p with
    # p = (0, 0, L), so C[0, 0] = L³/3EI − L · L²/2EI = −L³/6EI and C[4, 0] = L²/2EI.
    rod = cosserat.Rod.paper()
    ei, length = rod.stiffness[0], rod.length
    for method in ["ift", "dp"]:
        c = cosserat.RodSolver(rod).solve([1e-6, 0, 0], compliance=method).compliance
        assert abs(c[0, 0] + length**3 / (6 * ei)) < 1e-5 * length**3 / (6 * ei)
        assert abs(c[4, 0] - length**2 / (2 * ei)) < 1e-5 * length**2 / (2 * ei)


def test_threads_restart_warm_starts_only():
    solver = cosserat.RodSolver(cosserat.Rod.paper())
    forces = np.random.default_rng(3).uniform(-1, 1, (64, 3))
    one, two = solver.solve_many(forces, threads=1), solver.solve_many(forces, threads=2)
    np.testing.assert_array_equal(one["tip_pose"][:32], two["tip_pose"][:32])
    np.testing.assert_allclose(one["tip_pose"], two["tip_pose"], atol=1e-9)


def test_invalid_input_raises_value_error_naming_it():
    rod = cosserat.Rod.paper()
    solver = cosserat.RodSolver(rod)
    with pytest.raises(ValueError, match=r"force\[1\] must be finite, got NaN"):
        solver.solve([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r"force must have shape \(3,\), got \(2,\)"):
        solver.solve([0.0, 1.0])
    with pytest.raises(ValueError, match=r"force must have shape \(4, 3\) or \(3,\), got \(4, 2\)"):
        solver.solve_many(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="radius must be .*-0.001"):
        cosserat.Rod(0.2, radius=-1e-3, youngs_modulus=70e9, poisson_ratio=0.3)
    with pytest.raises(ValueError, match="exactly one of shear_modulus and poisson_ratio"):
        cosserat.Rod(0.2, radius=1e-3, youngs_modulus=70e9)
    with pytest.raises(ValueError, match="method must be"):
        cosserat.RodSolver(rod, "magic")
    with pytest.raises(ValueError, match="compliance='ift' needs method='collocation'"):
        cosserat.RodSolver(rod, "shooting").solve(F50, compliance="ift")
    with pytest.raises(ValueError, match="arc length s = 0.3"):
        solver.solve(F50, at=[0.3])
    with pytest.raises(ValueError, match="threads must be at least 1"):
        solver.solve_many(np.zeros((2, 3)), threads=0)
    with pytest.raises(ValueError, match="lenght"):
        cosserat.parse_scenario("[rod]\nlenght = 0.2\n")
    with pytest.raises(OSError, match="cannot read scenario"):
        cosserat.load_scenario("no-such-file.toml")


def test_failed_solve_raises_convergence_error_with_statistics():
    solver = cosserat.RodSolver(cosserat.Rod.paper(), max_iterations=1)
    with pytest.raises(cosserat.ConvergenceError) as info:
        solver.solve([0.0, 18.9, 1.89])
    e = info.value
    assert isinstance(e, cosserat.SolveError) and e.termination == "iteration limit reached"
    assert e.iterations >= 1 and e.residual_norm > 0 and e.last_iterate.shape == solver.unknowns.shape


def test_failed_rows_are_data():
    solver = cosserat.RodSolver(cosserat.Rod.paper(), max_iterations=1)
    out = solver.solve_many([[0.0, 0.0, 0.0], [0.0, 18.9, 1.89], [0.0, 0.0, 0.0]], threads=1)
    assert out["converged"].tolist() == [True, False, True]
    assert np.isnan(out["tip_pose"][1]).all() and not np.isnan(out["tip_pose"][[0, 2]]).any()
    assert out["reason"][1].startswith("solver did not converge") and out["reason"][0] == ""


def test_pickle_round_trip():
    rod = cosserat.Rod(0.15, inner_radius=0.4e-3, outer_radius=0.6e-3, youngs_modulus=60e9,
                       shear_modulus=23e9, precurvature=[5.0, 0, 0], density=6450.0,
                       base_position=[0.01, 0, 0], base_rotation_vector=[0, 0.3, 0])
    solver = cosserat.RodSolver(rod, "shooting", integrator="ab4", step=2e-3)
    copy = pickle.loads(pickle.dumps(solver))
    assert repr(copy) == repr(solver)
    for key in ["stiffness", "precurvature", "distributed_force", "world_from_base"]:
        np.testing.assert_array_equal(getattr(copy.rod, key), getattr(rod, key))
    a = solver.solve([0.1, 0.0, 0.0])
    b = copy.solve([0.1, 0.0, 0.0])
    np.testing.assert_array_equal(a.tip_pose, b.tip_pose)


def test_euler_buckling_is_flagged_on_both_sides():
    # A straight cantilever under an axial compressive dead load P is stable iff
    # P < π² EI / (4 L²); the straight solution is an equilibrium on both sides.
    rod = cosserat.Rod.paper()
    ei, length = rod.stiffness[0], rod.length
    p_c = np.pi**2 * ei / (4 * length**2)
    for method in ["collocation", "shooting"]:
        solver = cosserat.RodSolver(rod, method)
        below = solver.solve([0.0, 0.0, -0.98 * p_c])
        above = solver.solve([0.0, 0.0, -1.02 * p_c])
        assert below.stable is True and above.stable is False, method
        # The margin of a straight column is cos²(L √(P/EI)).
        k = np.sqrt(0.98 * p_c / ei)
        assert abs(below.stability_margin - np.cos(k * length) ** 2) < 1e-5
        assert above.stability_margin < 0
        out = solver.solve_many(np.array([[0, 0, -0.98], [0, 0, -1.02]]) * p_c, threads=1)
        assert out["stable"].tolist() == [1.0, 0.0]
        np.testing.assert_allclose(out["stability_margin"][0], below.stability_margin, atol=1e-9)
        # The dp compliance pass carries the test itself.
        assert solver.solve([0.0, 0.0, -1.02 * p_c], compliance="dp").stable is False
    off = cosserat.RodSolver(rod, stability_check=False)
    r = off.solve([0.0, 0.0, -1.02 * p_c])
    assert r.stable is None and r.stability_margin is None
    # Every robot's batch has `stable`: NaN where the test did not run.
    assert np.isnan(off.solve_many(np.zeros((2, 3)), threads=1)["stable"]).all()
    assert pickle.loads(pickle.dumps(off)).solve([0.0, 0.0, -1.02 * p_c]).stable is None
