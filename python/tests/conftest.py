"""Shared fixtures: the repository's bundled problems."""

from pathlib import Path

import pytest

import tolalloc

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "problems"

#: The DH table of problems/puma560.toml (Table 2 of the paper), as Python rows.
PUMA_DH = [
    ["0 deg", "0 mm", "0 mm", "0 deg"],
    ["-90 deg", "0 mm", "0 mm", "0 deg"],
    ["0 deg", "431.8 mm", "124.46 mm", "0 deg"],
    ["-90 deg", "20.32 mm", "431.8 mm", "0 deg"],
    ["90 deg", "0 mm", "0 mm", "0 deg"],
    ["-90 deg", "0 mm", "0 mm", "0 deg"],
]
PUMA_TOLERANCES = {
    "length": "0.127 mm",
    "angle": "0.005 deg",
    "joint_resolution": "0.005 deg",
    "tool": "exact",
}


@pytest.fixture
def puma() -> tolalloc.Problem:
    return tolalloc.Problem.from_path(PROBLEMS / "puma560.toml")
