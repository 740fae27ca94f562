"""Quick start: a rod and a concentric-tube robot from Python.

    pip install ./crates/cosserat-py
    python examples/python/quickstart.py
"""

import numpy as np

import cosserat

# A rod: the collocation paper's Nitinol rod (0.2 m, 2 mm diameter, E = 70 GPa, ν = 0.3)
# under a world-frame tip force (N) that bends it by 50°.
rod = cosserat.Rod(0.2, radius=1e-3, youngs_modulus=70e9, poisson_ratio=0.3)
solver = cosserat.RodSolver(rod, "collocation", nodes=10)
r = solver.solve(force=[0.0, 3.63, 0.362], at=np.linspace(0.0, 0.2, 5), compliance="ift")
print(f"rod tip at {r.tip_pose[:3, 3]} m after {r.iterations} iterations ({r.termination})")
print("curvature along the rod (1/m):\n", r.samples["curvature"])
print("tip compliance C (rows [v; ω], columns [f; l]):\n", np.array2string(r.compliance, precision=3))

# Many loads at once, each warm-started from the previous one (failures would be NaN rows).
forces = np.random.default_rng(0).uniform(-1.0, 1.0, (1000, 3))
batch = solver.solve_many(forces, moments=[0.0, 0.0, 0.1])
print(f"{batch['converged'].sum()} of {len(forces)} loads solved; tip x range",
      batch["tip_pose"][:, 0, 3].min(), batch["tip_pose"][:, 0, 3].max())

# A concentric-tube robot: the Jacobian paper's Table I robot, q = (α₁, α₂, α₃, β₁, β₂, β₃).
robot = cosserat.CtrRobot.table1()
ctr = cosserat.CtrSolver(robot, integrator="ab4", step=0.01)
q = [0.0, 0.5, -0.5, -0.25, -0.15, -0.05]
wrench = [0.0, 0.0, -0.4, 0.0, 0.0, 0.0]  # [f; l]: 0.4 N along −z at the tip
r = ctr.solve(q, wrench, jacobian="dp")
print(f"CTR tip at {r.tip_pose[:3, 3]} m, stable: {r.stable}")
print("spatial Jacobian J (rows [v; ω], columns α₁…α₃, β₁…β₃):\n", np.array2string(r.jacobian, precision=3))

# A trajectory of configurations: tip poses, J and C for every row, in parallel threads.
t = np.linspace(0.0, 1.0, 500)
qs = np.tile(q, (len(t), 1))
qs[:, 0] += 0.3 * np.sin(t)
out = ctr.solve_many(qs, wrench, jacobian="dp", warm=True, threads=2)
print("batch arrays:", {k: v.shape for k, v in out.items() if hasattr(v, "shape")})
