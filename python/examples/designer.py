"""A designer's script: the PUMA 560 typed from its drawing as named DH columns, its forward
kinematics checked against points measured on the CAD assembly, the cheapest tolerances for a
0.5 mm worst-case accuracy, and the cost of accuracy from 0.3 to 0.8 mm (a plot if matplotlib
is installed).

    python python/examples/designer.py [pareto.png]
"""

import sys
from typing import List

import numpy as np

import tolalloc

# Modified DH (Craig), named columns: no doubt which number is which.
dh = [
    {"alpha": "0 deg", "a": "0 mm", "d": "0 mm", "theta": "0 deg"},
    {"alpha": "-90 deg", "a": "0 mm", "d": "0 mm", "theta": "0 deg"},
    {"alpha": "0 deg", "a": "431.8 mm", "d": "124.46 mm", "theta": "0 deg"},
    {"alpha": "-90 deg", "a": "20.32 mm", "d": "431.8 mm", "theta": "0 deg"},
    {"alpha": "90 deg", "a": "0 mm", "d": "0 mm", "theta": "0 deg"},
    {"alpha": "-90 deg", "a": "0 mm", "d": "0 mm", "theta": "0 deg"},
]
limits = np.array([[-160, 160], [-225, 45], [-45, 225], [-110, 170], [-100, 100], [-266, 266]])
poses = np.random.default_rng(1).uniform(limits[:, 0], limits[:, 1], size=(200, 6))

problem = tolalloc.Problem.from_dh(
    dh,
    tolerances={"length": "0.127 mm", "angle": "0.005 deg", "joint_resolution": "exact", "tool": "exact"},
    convention="modified",
    limits=limits,
    poses=poses,
    name="PUMA 560 (designer)",
    allocation={
        "measure": "worst-case",
        "target": "0.5 mm",
        "free_joint_resolution": False,
        "bounds": {"length": ["0.005 mm", "1 mm"], "angle": ["0.0005 deg", "0.1 deg"]},
        "cost": {
            "length": {"model": "reciprocal", "a": 1.0, "b": 0.0508, "unit": "mm"},
            "angle": {"model": "reciprocal", "a": 1.0, "b": 0.002, "unit": "deg"},
        },
    },
)

# The wrist centre measured on the CAD assembly (mm) at two joint settings (deg).
cad = [
    ([0, 0, 0, 0, 0, 0], [452.12, 124.46, -431.8]),
    ([90, 0, 0, 0, 0, 0], [-124.46, 452.12, -431.8]),
]
worst = 0.0
for q, measured in cad:
    tool = tolalloc.fk(problem, q)
    worst = max(worst, float(np.max(np.abs(tool[:3, 3] - measured))))
print(f"FK against CAD: largest difference {worst:.2e} mm")
if worst > 1e-6:
    sys.exit("the DH table does not match the CAD model")

allocation = tolalloc.raise_for_status(tolalloc.allocate(problem))
print(f"cost {allocation['total_cost']:.2f} for {allocation['targets']['position']} mm worst case")
tight: List[str] = [t["name"] for t in allocation["tolerances"] if t["at_lower"]]
print(f"at their tightest bound: {', '.join(tight) or 'none'}")

sweep = tolalloc.pareto(problem, "0.3 mm", "0.8 mm", steps=6)
for point in sweep["points"]:
    cost = point["total_cost"]
    print(f"  {point['target']:.2f} mm  {'-' if cost is None else f'{cost:.2f}'}  {point['status']}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
else:
    columns = sweep["per_point"]
    fig, ax = plt.subplots()
    ax.plot(columns["target"], columns["total_cost"], marker="o")
    ax.set_xlabel(f"worst-case accuracy target ({sweep['units']['length']})")
    ax.set_ylabel("total cost")
    out = sys.argv[1] if len(sys.argv) > 1 else "pareto.png"
    fig.savefig(out)
    print(f"plot written to {out}")
