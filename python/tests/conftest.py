"""Shared fixtures: the repository's bundled problems."""

import os
import subprocess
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


def cli_binary(command):
    """The built ``tolalloc`` binary (``TOLALLOC_BIN``, else target/release or target/debug),
    or skip the test when there is none or it lacks ``command``."""
    given = os.environ.get("TOLALLOC_BIN")
    candidates = [Path(given)] if given else [ROOT / "target" / p / "tolalloc" for p in ("release", "debug")]
    for binary in candidates:
        if binary.exists():
            ok = subprocess.run([str(binary), command, "--help"], capture_output=True).returncode == 0
            if ok:
                return binary
            pytest.skip(f"{binary} has no `{command}` command")
    pytest.skip("no tolalloc binary built (set TOLALLOC_BIN)")
