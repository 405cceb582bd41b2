"""The chain at joint values a script gives: fk, jacobian, errors, ik and with_poses, checked
against closed forms, central differences of fk and the documents of analyze."""

import math
import pickle

import numpy as np
import pytest

import tolalloc
from conftest import PROBLEMS

PUMA = PROBLEMS / "puma560.toml"
UR5 = PROBLEMS / "ur5.toml"
POSES = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [30.0, -45.0, 60.0, 10.0, -70.0, 25.0],
        [-120.0, 20.0, -35.0, 90.0, 40.0, -150.0],
    ]
)


def test_fk_at_zero_is_the_papers_wrist_centre():
    # Eq. (3) of the paper: at θ = 0 the PUMA's wrist centre is at (a2 + a3, d3, −d4).
    t = tolalloc.fk(PUMA, [0, 0, 0, 0, 0, 0])
    assert t.shape == (4, 4)
    np.testing.assert_allclose(t[:3, 3], [431.8 + 20.32, 124.46, -431.8], atol=1e-9)
    np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(t[3], [0, 0, 0, 1])


def test_fk_is_vectorised_over_poses():
    many = tolalloc.fk(PUMA, POSES)
    assert many.shape == (3, 4, 4)
    for q, t in zip(POSES, many):
        np.testing.assert_array_equal(tolalloc.fk(PUMA, q), t)


def rotation_vector(r):
    """Axis times angle of a small rotation matrix (first order is enough here)."""
    return np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2


@pytest.mark.parametrize("path", [PUMA, UR5])
def test_every_jacobian_column_is_a_central_difference_of_the_as_built_fk(path):
    p = tolalloc.Problem.from_path(path)
    q = POSES[1]
    jac = tolalloc.jacobian(p, q)
    assert jac.values.shape == (6, len(p.sources))
    assert jac.sources == [s["name"] for s in p.sources]
    deg = math.pi / 180
    for s, source in enumerate(p.sources):
        # Steps of 1e-5 in the source's display unit (mm or deg).
        h = 1e-5
        d = np.zeros(len(p.sources))
        d[s] = h
        plus, minus = tolalloc.fk(p, q, d), tolalloc.fk(p, q, -d)
        dp = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        dr = rotation_vector(plus[:3, :3] @ minus[:3, :3].T) / (2 * h) / deg  # deg per unit
        np.testing.assert_allclose(jac.values[:3, s], dp, atol=1e-6, err_msg=source["name"])
        np.testing.assert_allclose(jac.values[3:, s], dr, atol=1e-6, err_msg=source["name"])


def test_joint_offset_columns_are_differences_of_fk_in_the_joints():
    # A joint's zero-offset error moves the tool as the joint itself does.
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    names = [s["name"] for s in p.sources]
    q = POSES[2]
    jac = tolalloc.jacobian(p, q).values
    h = 1e-5
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        dp = (tolalloc.fk(p, q + dq)[:3, 3] - tolalloc.fk(p, q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(jac[:3, names.index(f"theta{j + 1}")], dp, atol=1e-6)


def test_jacobians_stack_over_poses():
    jac = tolalloc.jacobian(PUMA, POSES)
    assert jac.values.shape == (3, 6, len(jac.sources))
    np.testing.assert_array_equal(jac.values[2], tolalloc.jacobian(PUMA, POSES[2]).values)


@pytest.mark.parametrize("measure", ["paper", "worst-case", "rss"])
def test_error_vectors_have_the_analysis_figures_as_norms(measure):
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    q = np.array([pose for _, pose in p.poses])
    vectors = tolalloc.errors(p, q, measure=measure)
    assert vectors.shape == (len(q), 6)
    report = tolalloc.analyze(p, measure=measure)
    np.testing.assert_allclose(
        np.linalg.norm(vectors[:, :3], axis=1),
        report["per_pose"]["accuracy_position"],
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        np.linalg.norm(vectors[:, 3:], axis=1),
        report["per_pose"]["accuracy_orientation"],
        rtol=1e-12,
    )


def test_the_paper_error_vector_is_the_jacobian_times_the_tolerances():
    p = tolalloc.Problem.from_path(PUMA)
    t = np.array([s["tolerance"] or 0.0 for s in p.sources])
    q = POSES[1]
    np.testing.assert_allclose(
        tolalloc.errors(p, q, measure="paper"), tolalloc.jacobian(p, q).values @ t, rtol=1e-12
    )
    np.testing.assert_allclose(
        tolalloc.errors(p, q, measure="worst-case"),
        np.abs(tolalloc.jacobian(p, q).values) @ t,
        rtol=1e-12,
    )


def test_ik_finds_the_pose_it_started_from():
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    q = POSES[1]
    target = tolalloc.fk(p, q)
    result = tolalloc.ik(p, target)
    assert result.reachable
    for sol in result.solutions:
        np.testing.assert_allclose(tolalloc.fk(p, sol), target, atol=1e-7)
    # The pose it came from is among the solutions (angles modulo a turn).
    gap = [np.max(np.abs((s - q + 180) % 360 - 180)) for s in result.solutions]
    assert min(gap) < 1e-5
    # A point alone: every solution puts the tool there, in any orientation.
    point = tolalloc.ik(p, target[:3, 3])
    assert point.reachable and point.orientation_residual == 0
    for sol in point.solutions:
        np.testing.assert_allclose(tolalloc.fk(p, sol)[:3, 3], target[:3, 3], atol=1e-7)


def test_ik_reports_an_unreachable_target_and_is_vectorised():
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    reach = 431.8 + 20.32 + 124.46 + 431.8
    results = tolalloc.ik(p, [[0, 0, 2 * reach], tolalloc.fk(p, POSES[0])[:3, 3]])
    assert isinstance(results, list) and len(results) == 2
    far, near = results
    assert not far.reachable and far.position_residual > 0.5 * reach
    assert near.reachable


def test_ik_refuses_a_matrix_that_is_not_a_rotation():
    bad = np.eye(4)
    bad[0, 1] = 0.5
    with pytest.raises(ValueError, match="not a rotation"):
        tolalloc.ik(PUMA, bad)


def test_bad_joint_values_name_the_pose():
    with pytest.raises(ValueError, match="pose 2: expected 6 joint values, found 5"):
        tolalloc.fk(PUMA, [[0] * 6, [0] * 5])
    with pytest.raises(tolalloc.InputError, match="pose 1: joint 2 is NaN") as e:
        tolalloc.fk(PUMA, [0, math.nan, 0, 0, 0, 0])
    assert e.value.key == "q"
    stackup = tolalloc.Problem.from_path(PROBLEMS / "stackup.toml")
    with pytest.raises(tolalloc.InputError, match="linear model"):
        tolalloc.fk(stackup, [0])


def test_with_poses_replaces_the_pose_set_and_survives_pickling():
    p = tolalloc.Problem.from_path(UR5)
    moved = p.with_poses(POSES)
    assert [name for name, _ in moved.poses] == ["pose 1", "pose 2", "pose 3"]
    np.testing.assert_allclose([q for _, q in moved.poses], POSES, atol=1e-12)
    report = tolalloc.analyze(moved)
    np.testing.assert_allclose(
        report["per_pose"]["accuracy_position"],
        np.linalg.norm(tolalloc.errors(p, POSES, measure=report["measure"])[:, :3], axis=1),
        rtol=1e-12,
    )
    copy = pickle.loads(pickle.dumps(moved))
    assert copy.poses == moved.poses
    with pytest.raises(tolalloc.InputError, match="pose 1: joint 5: 400 is outside") as e:
        p.with_poses([[0, 0, 0, 0, 400, 0]])
    assert e.value.key == "poses"


def test_pareto_points_carry_their_allocations():
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    sweep = tolalloc.pareto(p, "0.45 mm", "0.6 mm", steps=2)
    for point in sweep["points"]:
        alone = tolalloc.allocate(p, target=f"{point['target']} mm")
        assert point["total_cost"] == pytest.approx(alone["total_cost"], rel=1e-9)
        assert [t["name"] for t in point["tolerances"]] == [t["name"] for t in alone["tolerances"]]
        for a, b in zip(point["tolerances"], alone["tolerances"]):
            if b["value"] is None:  # an exact source
                assert a["value"] is None
            else:
                assert a["value"] == pytest.approx(b["value"], rel=1e-6, abs=1e-12)


@pytest.mark.parametrize(
    "call, kind",
    [
        (lambda: tolalloc.analyze(PROBLEMS / "puma560_alloc.toml"), tolalloc.AnalysisDocument),
        (lambda: tolalloc.allocate(PROBLEMS / "puma560_alloc.toml", verify=200), tolalloc.AllocationDocument),
        (lambda: tolalloc.pareto(PROBLEMS / "puma560_alloc.toml", 0.5, 0.6, 2), tolalloc.ParetoDocument),
        (lambda: tolalloc.verify(PROBLEMS / "puma560_alloc.toml", samples=200), tolalloc.VerifyDocument),
    ],
)
def test_the_typed_documents_name_every_key(call, kind):
    document = call()
    assert set(document) <= set(kind.__annotations__), set(document) - set(kind.__annotations__)


def test_the_worst_pose_is_at_least_as_bad_as_its_seeds_and_is_what_errors_say():
    p = tolalloc.Problem.from_path(PROBLEMS / "puma560_alloc.toml")
    q = np.array([pose for _, pose in p.poses])
    seeded = tolalloc.errors(p, q, measure="worst-case")
    found = tolalloc.worst_pose(p, measure="worst-case", seeds=q, starts=64, local_searches=2)
    # Ascent from every seed only climbs, so the pose set's worst is a floor.
    assert found.value >= np.max(np.linalg.norm(seeded[:, :3], axis=1)) * (1 - 1e-12)
    # The value reported is the measure at the pose reported.
    at = tolalloc.errors(p, found.q, measure="worst-case")
    assert found.value == pytest.approx(np.linalg.norm(at[:3]), rel=1e-9)
    assert found.starts == 64
    for value, pose in found.others:
        assert value <= found.value
        assert np.linalg.norm(tolalloc.errors(p, pose, measure="worst-case")[:3]) == pytest.approx(value, rel=1e-9)
    with pytest.raises(ValueError, match="target"):
        tolalloc.worst_pose(p, target="speed")


def rpy_matrix(roll, pitch, yaw):
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (f(math.radians(a)) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


@pytest.mark.parametrize("name", ["puma560_alloc.toml", "ur5e_urdf.toml", "panda_urdf.toml"])
def test_fk_is_the_nominal_tool_pose_the_analysis_reports(name):
    p = tolalloc.Problem.from_path(PROBLEMS / name)
    report = tolalloc.analyze(p)
    q = np.array([pose for _, pose in p.poses])
    frames = tolalloc.fk(p, q)
    for row, frame in zip(report["poses"], frames):
        nominal = row["nominal"]
        np.testing.assert_allclose(frame[:3, 3], nominal["position"], atol=1e-9)
        np.testing.assert_allclose(frame[:3, :3], rpy_matrix(*nominal["rpy"]), atol=1e-9)
