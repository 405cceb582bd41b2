"""A calibrated problem through the package: the same documents as the command line's."""

import json
import subprocess

import pytest

import tolalloc
from conftest import PROBLEMS, cli_binary

THETA = PROBLEMS / "puma560_calibrated_theta.toml"
FULL = PROBLEMS / "puma560_calibrated.toml"
NONE = PROBLEMS / "puma560_uncalibrated.toml"


def test_analyze_reports_uncalibrated_and_calibrated_figures():
    doc = tolalloc.analyze(THETA)
    cal = doc["calibration"]
    assert cal["identification"]["rank"] == 5  # theta6 does not move the tool point
    assert [t["source"] for t in cal["identification"]["unidentifiable"][0]["terms"]] == ["theta6"]
    un = cal["uncalibrated"]["accuracy"]["position"]
    # Without calibration the analysis of the same robot is the uncalibrated file's.
    assert un == pytest.approx(tolalloc.analyze(NONE)["accuracy"]["position"], rel=1e-12)
    # The document's own accuracy is the calibrated residual.
    assert doc["accuracy"]["position"] == pytest.approx(cal["calibrated"]["accuracy"]["position"])
    with_noise = cal["calibrated"]["accuracy_with_noise"]["position"]
    assert cal["calibrated"]["accuracy"]["position"] <= with_noise


def test_allocate_matches_the_command_line_and_saves_cost():
    doc = tolalloc.allocate(THETA)
    cal = doc["calibration"]
    reference = tolalloc.allocate(NONE)
    assert cal["uncalibrated_cost"] == pytest.approx(reference["total_cost"], rel=1e-6)
    assert cal["saving"] == pytest.approx(cal["uncalibrated_cost"] - doc["total_cost"])
    assert cal["saving"] > 0
    relaxed = {r["name"] for r in cal["relaxed"]}
    assert {"theta1", "theta2", "theta3"} <= relaxed
    out = subprocess.run(
        [cli_binary("allocate"), "allocate", str(THETA), "--format", "json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout)["calibration"]["saving"] == pytest.approx(cal["saving"])


def test_allocate_with_verify_runs_the_simulated_check():
    doc = tolalloc.allocate(FULL, verify=200, seed=2)
    rounds = doc["calibration"]["rounds"]
    assert rounds[-1]["passed"] is True
    assert doc["calibration"]["monte_carlo"]["within_target"] == 1.0
    assert tolalloc.exit_code(doc) == 0


def test_verify_simulates_calibration_reproducibly():
    a = tolalloc.verify(THETA, samples=300, seed=4)
    b = tolalloc.verify(THETA, samples=300, seed=4)
    assert a["position"] == b["position"]
    assert a["calibration_poses"] == 50 and a["iterations"] == 3
    # The nonlinear simulation and the linear prediction of the same robots agree closely at
    # these tolerances.
    assert a["position"]["max"] == pytest.approx(a["linear_position"]["max"], rel=1e-2)


def test_calibration_poses_and_its_snippet():
    doc = tolalloc.calibration_poses(THETA, 6, candidates=60, seed=3)
    assert len(doc["chosen"]) == 6
    best_random = max(r["log_det"] for r in doc["random"])
    assert doc["observability"]["log_det"] >= best_random
    assert doc["toml"].startswith("[calibration.poses]")
    with pytest.raises(tolalloc.InputError):
        tolalloc.calibration_poses(NONE, 5)
    with pytest.raises(tolalloc.InputError):
        tolalloc.calibration_poses(THETA, 0)


def test_a_urdf_robot_calibrates_through_the_package():
    urdf = PROBLEMS / "ur5e_urdf_calibrated.toml"
    doc = tolalloc.allocate(urdf)
    cal = doc["calibration"]
    # The same robot and target without calibration is the bundled uncalibrated URDF problem.
    reference = tolalloc.allocate(PROBLEMS / "ur5e_urdf.toml")
    assert cal["uncalibrated_cost"] == pytest.approx(reference["total_cost"], rel=1e-6)
    assert cal["saving"] == pytest.approx(cal["uncalibrated_cost"] - doc["total_cost"])
    assert cal["saving"] > 0
    # Each pose is held to the target less its own noise: the figures range over the poses.
    noise = cal["noise"]
    assert 0 < noise["smallest"]["position"] <= noise["largest"]["position"]
    assert doc["achieved"]["position"] <= doc["targets"]["position"] * (1 + 1e-6)
    assert doc["achieved"]["orientation"] == pytest.approx(doc["targets"]["orientation"], rel=1e-6)
    out = subprocess.run(
        [cli_binary("allocate"), "allocate", str(urdf), "--format", "json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout)["total_cost"] == pytest.approx(doc["total_cost"], rel=1e-9)
