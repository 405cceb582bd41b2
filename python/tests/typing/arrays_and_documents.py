"""Not run: type-checked by mypy (see pyproject.toml) as a user's script would be, so the stubs
accept numpy arrays where the package does and the documents' keys have their types."""

import numpy as np

import tolalloc

problem = tolalloc.Problem.from_dh(
    np.array([[0, 0, 0, 0], [0, 1, 0, 0]]),
    {"length": "0.1 mm", "angle": "0.01 deg", "joint_resolution": "exact"},
    convention="standard",
    poses=np.zeros((3, 2)),
    limits=np.array([[-90, 90], [-90, 90]]),
)
moved: tolalloc.Problem = problem.with_poses(np.zeros((5, 2)))
frames = tolalloc.fk(moved, np.zeros((5, 2)))
jac: tolalloc.Jacobian = tolalloc.jacobian(moved, [0.0, 0.0])
names: list = jac.sources
allocation: tolalloc.AllocationDocument = tolalloc.allocate(problem)
tolerances = [t["value"] for t in allocation["tolerances"]]
worst: float = tolalloc.verify(problem, samples=100, threads=1, progress=lambda d, n: None)["position"]["max"]
measure: tolalloc.Measure = "worst-case"
