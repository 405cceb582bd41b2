"""Problems cross processes (pickle, copy); arguments are checked by name; the small rules the
command line and the file format share."""

import copy
import pickle

import pytest

import tolalloc
from conftest import PROBLEMS, PUMA_DH, PUMA_TOLERANCES

ALLOC = PROBLEMS / "puma560_alloc.toml"
PUMA = PROBLEMS / "puma560.toml"


def same_problem(a, b):
    assert a.name == b.name and a.path == b.path and a.toml == b.toml
    assert a.sources == b.sources and a.poses == b.poses
    for key in ("accuracy", "repeatability", "degree_of_influence"):
        assert tolalloc.analyze(a)[key] == tolalloc.analyze(b)[key]


def test_a_problem_read_from_a_file_keeps_its_text():
    p = tolalloc.Problem.from_path(PUMA)
    assert p.toml == PUMA.read_text(encoding="utf-8")


def test_problems_pickle_and_copy_round_trip():
    built = tolalloc.Problem.from_dh(PUMA_DH, PUMA_TOLERANCES, convention="modified", name="p")
    for p in [
        tolalloc.Problem.from_path(ALLOC),
        tolalloc.Problem.from_toml(PUMA.read_text(encoding="utf-8"), "puma.toml"),
        built,
    ]:
        same_problem(pickle.loads(pickle.dumps(p)), p)
        assert copy.copy(p) is p and copy.deepcopy(p) is p  # immutable


def test_a_pickle_keeps_the_tolerances_applied():
    p = tolalloc.Problem.from_path(ALLOC)
    allocation = tolalloc.allocate(p)
    designed = p.with_tolerances(allocation)
    copied = pickle.loads(pickle.dumps(designed))
    assert copied.tolerances == designed.tolerances != p.tolerances
    same_problem(copied, designed)


def test_counts_are_checked_by_name():
    for bad in (-5, 0):
        with pytest.raises(tolalloc.InputError, match="samples: expected a whole number") as info:
            tolalloc.verify(PUMA, samples=bad)
        assert info.value.key == "samples" and info.value.exit_code == 64
    with pytest.raises(tolalloc.InputError, match="seed: expected a whole number from 0") as info:
        tolalloc.verify(PUMA, samples=10, seed=-1)
    assert info.value.key == "seed"
    with pytest.raises(TypeError, match="samples: expected a whole number, found float"):
        tolalloc.verify(PUMA, samples=10.5)
    with pytest.raises(tolalloc.InputError, match="steps"):
        tolalloc.pareto(ALLOC, "0.5 mm", "1 mm", -2)


def test_a_measure_argument_of_the_wrong_type_is_named():
    # The message is Python's own for that argument, as verify gives for its own dist and k.
    with pytest.raises(TypeError, match="argument 'k': must be real number, not str"):
        tolalloc.verify(PUMA, samples=10, dist="normal", k="3")
    for call in (tolalloc.analyze, tolalloc.allocate, tolalloc.errors):
        args = (PUMA, [0.0] * 6) if call is tolalloc.errors else (ALLOC,)
        with pytest.raises(TypeError, match="argument 'k': must be real number, not str"):
            call(*args, k="3")
        with pytest.raises(TypeError, match="argument 'measure': "):
            call(*args, measure=3)
        with pytest.raises(TypeError, match="argument 'dist': "):
            call(*args, dist=1)


def test_k_with_a_uniform_distribution_is_an_error():
    with pytest.raises(ValueError, match="k applies to the normal distribution only"):
        tolalloc.verify(PUMA, samples=10, dist="uniform", k=3)
    with pytest.raises(ValueError, match="k applies to the normal distribution only"):
        tolalloc.analyze(PUMA, dist="uniform", k=3)


def test_the_pareto_document_has_units_like_the_others():
    sweep = tolalloc.pareto(ALLOC, "0.5 mm", "1 mm", 2)
    assert sweep["units"] == tolalloc.analyze(ALLOC)["units"]
    assert sweep["unit"] == sweep["units"]["length"]


def test_joint_counts_name_their_argument():
    rows = [[0, 0, 0, 0], [0, 0, 0, 0]]
    with pytest.raises(tolalloc.InputError, match="limits: 1 entries for 2 DH rows") as info:
        tolalloc.Problem.from_dh(rows, PUMA_TOLERANCES, convention="modified", limits=[None])
    assert info.value.key == "limits"
    with pytest.raises(TypeError, match="convention"):
        tolalloc.Problem.from_dh(rows, PUMA_TOLERANCES)


def test_centimetres_are_a_unit():
    in_cm = [[row[0], *(f"{float(v.split()[0]) / 10} cm" for v in row[1:3]), row[3]] for row in PUMA_DH]
    p = tolalloc.Problem.from_dh(
        in_cm, PUMA_TOLERANCES, convention="modified", units={"length": "cm", "angle": "deg"}
    )
    reference = tolalloc.Problem.from_dh(PUMA_DH, PUMA_TOLERANCES, convention="modified")
    cm = tolalloc.analyze(p, measure="paper")["accuracy"]["position"]
    mm = tolalloc.analyze(reference, measure="paper")["accuracy"]["position"]
    assert cm == pytest.approx(mm / 10, rel=1e-12)
