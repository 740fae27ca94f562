"""A figure of a solved concentric-tube robot: the backbone of the Table I robot at one
configuration, unloaded and under a 0.4 N tip force, each tube drawn where it is present
(matplotlib is optional: ``pip install matplotlib``).

    python examples/python/plot_ctr.py --out ctr.png
"""

from __future__ import annotations

import argparse

import numpy as np

import cosserat


def shape(solver: cosserat.CtrSolver, q, wrench, samples: int = 200):
    """Backbone points (K, 3) and, per tube, whether it is present there (K, n)."""
    tip = solver.robot.tip_arc_length(q)
    r = solver.solve(q, wrench, jacobian=None, at=np.linspace(0.0, tip, samples))
    return r.samples["pose"][:, :3, 3], r.samples["present"], r


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="ctr.png", help="image file (PNG, SVG or PDF)")
    p.add_argument("--q", default="0,1.2,-0.8,-0.25,-0.15,-0.05", help="α₁,α₂,α₃,β₁,β₂,β₃")
    args = p.parse_args(argv)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit("this example needs matplotlib: pip install matplotlib")

    q = [float(x) for x in args.q.split(",")]
    solver = cosserat.CtrSolver(cosserat.CtrRobot.table1())
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    widths = [1.5, 3.0, 4.5]
    everything = []
    for label, wrench, colour in [("unloaded", None, "tab:blue"),
                                  ("0.4 N along −z", [0, 0, -0.4, 0, 0, 0], "tab:red")]:
        points, present, r = shape(solver, q, wrench)
        everything.append(points)
        for i in reversed(range(present.shape[1])):  # outer tubes (thick) first
            where = present[:, i]
            ax.plot(*points[where].T, color=colour, linewidth=widths[i], alpha=0.35 + 0.2 * i,
                    label=f"{label}" if i == 0 else None)
        p_tip = r.tip_pose[:3, 3]
        ax.scatter(*p_tip, color=colour, s=20)
        print(f"{label}: tip at {np.round(p_tip * 1e3, 2)} mm, stable: {r.stable}")
    # Equal scales on the three axes, so that the shape is not distorted.
    allp = np.concatenate(everything + [np.zeros((1, 3))])
    ax.set_box_aspect(np.maximum(np.ptp(allp, axis=0), 1e-3))
    ax.view_init(elev=15, azim=-55)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"Table I robot, q = {q}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
