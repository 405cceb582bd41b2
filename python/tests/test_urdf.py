"""URDF chains: the bundled URDF problems load and analyse, allocate, verify and sweep from
Python as from the command line; the analysis carries the nominal tool pose and the
identifiability of the pose set."""

import math

import pytest

import tolalloc
from conftest import PROBLEMS

UR5E = PROBLEMS / "ur5e_urdf.toml"
PANDA = PROBLEMS / "panda_urdf.toml"


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def test_urdf_problems_load_with_their_urdf_joint_names():
    p = tolalloc.Problem.from_path(UR5E)
    assert p.kind == "chain"
    names = [s["name"] for s in p.sources]
    assert "shoulder_pan_joint.x" in names and "wrist_3_joint.resolution" in names
    # 9 joints on the path (3 of them fixed), 6 moving: 6 * 9 + 2 * 6 + 3 sources.
    assert len(names) == 69
    # The text is kept, so a copy reads the URDF again from the same place.
    text = UR5E.read_text()
    again = tolalloc.Problem.from_toml(text, str(UR5E))
    assert [s["name"] for s in again.sources] == names


def test_a_missing_urdf_file_is_an_input_error_naming_the_key(tmp_path):
    text = UR5E.read_text()
    with pytest.raises(tolalloc.InputError) as e:
        tolalloc.Problem.from_toml(text, str(tmp_path / "moved.toml"))
    assert "chain.urdf" in str(e.value)
    assert "cannot read URDF file" in str(e.value)


def test_analyze_reports_the_nominal_pose_and_identifiability():
    report = tolalloc.analyze(UR5E, measure="worst-case")
    pose = report["poses"][0]
    # The nominal pose is the UR5e's forward kinematics from the maker's DH table (standard
    # convention, base_link a half turn about z from the DH base), plus the 150 mm tool.
    q = [math.radians(x) for x in tolalloc.Problem.from_path(UR5E).poses[0][1]]
    dh = [(math.pi / 2, 0, 0.1625), (0, -0.425, 0), (0, -0.3922, 0),
          (math.pi / 2, 0, 0.1333), (-math.pi / 2, 0, 0.0997), (0, 0, 0.0996 + 0.150)]
    r = rz(math.pi)
    p = [0.0, 0.0, 0.0]
    for (alpha, a, d), qi in zip(dh, q):
        c, s, ca, sa = math.cos(qi), math.sin(qi), math.cos(alpha), math.sin(alpha)
        link_r = [[c, -s * ca, s * sa], [s, c * ca, -c * sa], [0.0, sa, ca]]
        link_p = [a * c, a * s, d]
        p = [p[i] + sum(r[i][k] * link_p[k] for k in range(3)) for i in range(3)]
        r = [[sum(r[i][k] * link_r[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    assert pose["nominal"]["position"] == pytest.approx([1000 * x for x in p], abs=1e-9)
    ident = report["identifiability"]
    assert ident["rank"] < ident["sources"]
    assert len(ident["independent"]) == ident["rank"]
    # Each wrist joint's rotation error about its own axis is its zero offset: one group.
    groups = [set(g["sources"]) for g in ident["groups"]]
    assert any({"wrist_3_joint.rz", "wrist_3_joint.offset"} <= g for g in groups)
    by_joint = {r["joint"] for r in report["degree_of_influence_by_joint"]}
    assert "elbow_joint" in by_joint


@pytest.mark.parametrize("path", [UR5E, PANDA])
def test_allocate_verify_and_pareto_on_urdf_problems(path):
    allocation = tolalloc.allocate(path, verify=2000, seed=3)
    assert allocation["status"] == "solved"
    assert allocation["check"]["passed"]
    assert allocation["monte_carlo"]["within_target"] > 0.99
    report = tolalloc.verify(path, samples=2000, seed=3, tolerances=allocation)
    assert report["within_target"] == pytest.approx(allocation["monte_carlo"]["within_target"], abs=1e-3)
    sweep = tolalloc.pareto(path, "0.8 mm", "2 mm", steps=3)
    costs = [pt["total_cost"] for pt in sweep["points"]]
    assert costs == sorted(costs, reverse=True)
