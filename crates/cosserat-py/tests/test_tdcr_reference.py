"""TdcrSolver against Rucker & Webster 2011 written again here (numpy only, nothing of the
package): from the base state the solver reports, a classical RK4 integration of the paper's
equations (Cosserat backbone, state (v - e3, u), the rotation integrated entry by entry) must
reach the reported tip and meet the tip condition.  At the end of segment 1, where tendons 1-3
end and 4-6 pass, the total force and moment across the cut (backbone plus every tendon that
crosses it) is continuous: the ending tendons' force and the point force of the passing tendons
whose tangent turns there."""

from __future__ import annotations

import numpy as np

import cosserat

RADIUS, E, NU = 0.7e-3, 54e9, 0.3
G = E / (2 * (1 + NU))
AREA = np.pi * RADIUS**2
I2 = np.pi * RADIUS**4 / 4
K_SE = np.array([G * AREA, G * AREA, E * AREA])
K_BT = np.array([E * I2, E * I2, G * 2 * I2])
ANGLES = np.radians([90, -30, 210, 90, -30, 210])
OFFSETS = 0.01 * np.stack([np.cos(ANGLES), np.sin(ANGLES), 0 * ANGLES], axis=1)
ENDS = np.array([0.2, 0.2, 0.2, 0.4, 0.4, 0.4])
E3 = np.array([0.0, 0.0, 1.0])


def hat(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def rate(x, tau, present):
    """(p', R', (v - e3)', u') of the paper's eqs. (17)-(18), straight routing."""
    rot = x[3:12].reshape(3, 3)
    dv, u = x[12:15], x[15:18]
    v = E3 + dv
    n, m = K_SE * dv, K_BT * u
    uh = hat(u)
    big = np.zeros((6, 6))
    big[:3, :3] = np.diag(K_SE)
    big[3:, 3:] = np.diag(K_BT)
    a_vec, b_vec = np.zeros(3), np.zeros(3)
    for i in present:
        r = OFFSETS[i]
        pd = uh @ r + v
        pdh = hat(pd)
        ai = -tau[i] * pdh @ pdh / np.linalg.norm(pd) ** 3
        rh = hat(r)
        big[:3, :3] += ai
        big[:3, 3:] -= ai @ rh
        big[3:, :3] += rh @ ai
        big[3:, 3:] -= rh @ ai @ rh
        a = ai @ (uh @ pd)
        a_vec += a
        b_vec += rh @ a
    d = -uh @ n - a_vec
    c = -uh @ m - hat(v) @ n - b_vec
    sol = np.linalg.solve(big, np.concatenate([d, c]))
    return np.concatenate([rot @ v, (rot @ uh).ravel(), sol])


def total(y, tau, present):
    """The force and moment across a cut (body frame): backbone plus the tendons present."""
    dv, u = y[:3], y[3:]
    f, l = K_SE * dv, K_BT * u
    for i in present:
        pd = np.cross(u, OFFSETS[i]) + E3 + dv
        t = pd / np.linalg.norm(pd)
        f = f + tau[i] * t
        l = l + tau[i] * np.cross(OFFSETS[i], t)
    return np.concatenate([f, l])


def transition(y, tau):
    """y+ with W(y+; tendons 4-6) = W(y-; all six), by Newton (central differences)."""
    target = total(y, tau, range(6))
    y = y.copy()
    for _ in range(20):
        f0 = total(y, tau, range(3, 6)) - target
        jac = np.zeros((6, 6))
        for c in range(6):
            h = 1e-7 * (1e-5 if c < 3 else 1.0)
            e = np.zeros(6)
            e[c] = h
            jac[:, c] = (total(y + e, tau, range(3, 6)) - total(y - e, tau, range(3, 6))) / (2 * h)
        step = np.linalg.solve(jac, f0)
        y -= step
        if np.abs(step).max() < 1e-17:
            break
    return y


def shoot(v0, u0, tau, steps):
    x = np.concatenate([np.zeros(3), np.eye(3).ravel(), v0 - E3, u0])
    for seg, (s0, s1) in enumerate([(0.0, 0.2), (0.2, 0.4)]):
        present = [i for i in range(6) if ENDS[i] > s0 + 1e-9]
        h = (s1 - s0) / steps
        for _ in range(steps):
            k1 = rate(x, tau, present)
            k2 = rate(x + 0.5 * h * k1, tau, present)
            k3 = rate(x + 0.5 * h * k2, tau, present)
            k4 = rate(x + h * k3, tau, present)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if seg == 0:
            x[12:18] = transition(x[12:18], tau)
    rot = x[3:12].reshape(3, 3)
    return x[:3], rot, total(x[12:18], tau, range(3, 6))


TAU = np.array([2.789444354945191, 1.357282642969781, 0.06750886038999138,
                0.6392947764199239, 3.985743502158682, 0.0])
FORCE = np.array([0.05731197489562778, -0.1335995815794486, -0.1397849163158887])


def test_the_reported_base_state_reaches_the_reported_tip_and_meets_the_tip_condition():
    solver = cosserat.TdcrSolver(cosserat.TdcrRobot.benchmark(), integrator="dp45",
                                 tolerance=1e-12, residual_tolerance=1e-11)
    r = solver.solve(TAU, force=FORCE)
    assert r.converged and r.stable is True
    v0, u0 = r.unknowns[:3], r.unknowns[3:]
    p, rot, w = shoot(v0, u0, TAU, 400)
    p2, _, _ = shoot(v0, u0, TAU, 800)
    assert np.linalg.norm(p - p2) < 2e-9  # the reference's own step convergence
    assert np.linalg.norm(p2 - r.tip_pose[:3, 3]) < 1e-8
    f_body, l_body = rot.T @ FORCE, np.zeros(3)
    assert np.abs(w[:3] - f_body).max() < 1e-7  # N
    assert np.abs(w[3:] - l_body).max() < 1e-9  # N m


def test_position_jacobian_against_central_differences_of_resolves():
    robot = cosserat.TdcrRobot.benchmark()
    solver = cosserat.TdcrSolver(robot, integrator="dp45", tolerance=1e-12,
                                 residual_tolerance=1e-11)
    r = solver.solve(TAU, force=FORCE)
    h = 1e-4
    fd = np.zeros((3, 6))
    for i in range(6):
        tp, tm = TAU.copy(), TAU.copy()
        tp[i] += h
        tm[i] = max(tm[i] - h, 0.0)
        pp = solver.solve(tp, force=FORCE, jacobian=None).tip_pose[:3, 3]
        pm = solver.solve(tm, force=FORCE, jacobian=None).tip_pose[:3, 3]
        fd[:, i] = (pp - pm) / (tp[i] - tm[i])
    # One-sided at τ₆ = 0: first order there.
    np.testing.assert_allclose(r.position_jacobian[:, :5], fd[:, :5], rtol=0, atol=1e-6)
    np.testing.assert_allclose(r.position_jacobian[:, 5], fd[:, 5], rtol=0, atol=1e-3)
