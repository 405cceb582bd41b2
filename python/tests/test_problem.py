"""Problems from files, TOML text and Python data; their properties; bad input."""

import json

import pytest

import tolalloc
from conftest import PROBLEMS, PUMA_DH, PUMA_TOLERANCES


def without_file(document):
    """An analysis document without the keys that name where the problem came from."""
    return {k: v for k, v in document.items() if k not in ("file", "per_pose")}


def test_from_path_reads_a_bundled_problem(puma):
    assert puma.name == "PUMA 560"
    assert puma.kind == "chain"
    assert puma.path.endswith("puma560.toml")
    assert puma.source.startswith("Shiakolas")
    assert puma.units == {"length": "mm", "angle": "deg"}
    assert puma.poses == [("zero", [0.0] * 6)]
    assert puma.toml == (PROBLEMS / "puma560.toml").read_text(encoding="utf-8")
    assert not puma.has_allocation
    names = [s["name"] for s in puma.sources]
    assert names[:4] == ["alpha0", "a0", "d1", "theta1"]
    assert puma.tolerances["a2"] == pytest.approx(0.127)
    assert puma.tolerances["theta1"] is None
    assert "6 joints, 1 poses" in repr(puma)


def test_from_path_accepts_pathlib_and_str():
    p = tolalloc.Problem.from_path(str(PROBLEMS / "planar2r.toml"))
    assert p.name == "Planar 2R"
    assert [name for name, _ in p.poses] == ["stretched", "elbow", "folded"]
    assert p.poses[1][1] == pytest.approx([0.0, 90.0])


def test_from_toml_names_the_problem_after_the_given_file_name():
    text = (PROBLEMS / "planar2r.toml").read_text().replace('name = "Planar 2R"\n', "")
    p = tolalloc.Problem.from_toml(text, "two_link.toml")
    assert p.name == "two_link"
    assert p.toml == text
    assert p.path is None


def test_a_linear_problem():
    p = tolalloc.Problem.from_path(PROBLEMS / "stackup.toml")
    assert p.kind == "linear"
    assert all(q == [] for _, q in p.poses)
    assert p.has_allocation


def test_from_dh_gives_the_results_of_the_file(puma):
    built = tolalloc.Problem.from_dh(
        PUMA_DH,
        PUMA_TOLERANCES,
        convention="modified",
        poses={"named": {"zero": [0, 0, 0, 0, 0, 0]}},
        analysis={"measure": "paper"},
        name="PUMA 560",
    )
    assert [s["name"] for s in built.sources] == [s["name"] for s in puma.sources]
    assert built.tolerances == puma.tolerances
    assert without_file(tolalloc.analyze(built)) == without_file(tolalloc.analyze(puma))


def test_from_dict_takes_rows_or_tables_and_bare_numbers(puma):
    rows_as_tables = [
        {"alpha": alpha, "a": a, "d": d, "theta": theta} for alpha, a, d, theta in PUMA_DH
    ]
    bare = [[-90, 0, 0, 0] if i == 1 else row for i, row in enumerate(PUMA_DH)]
    for links in (rows_as_tables, bare):
        built = tolalloc.Problem.from_dict(
            {
                "name": "PUMA 560",
                "units": {"length": "mm", "angle": "deg"},
                "chain": {"convention": "modified", "links": links},
                "tolerances": PUMA_TOLERANCES,
                "analysis": {"measure": "paper"},
            }
        )
        assert without_file(tolalloc.analyze(built)) == without_file(tolalloc.analyze(puma))


def test_from_dh_joint_kinds_limits_and_pose_lists():
    tolerances = {
        "length": "0.1 mm",
        "angle": "0.01 deg",
        "joint_resolution": "0.01 deg",
        "joint_resolution_linear": "0.01 mm",
    }
    p = tolalloc.Problem.from_dh(
        [[0, 0, 0, 0], [-90, 0, "100 mm", 0]],
        tolerances,
        convention="modified",
        joints="RP",
        limits=[None, ["0 mm", "300 mm"]],
        poses=[[0, 50], [90, 200]],
        tool={"xyz": [0, 0, "50 mm"]},
    )
    assert [name for name, _ in p.poses] == ["pose 1", "pose 2"]
    assert p.poses[1][1] == pytest.approx([90.0, 200.0])
    assert p.tolerances["tool_z"] == pytest.approx(0.1)
    assert '[[chain.links]]' in p.toml and 'joint = "prismatic"' in p.toml
    with pytest.raises(tolalloc.InputError, match="joints: 1 joint kinds for 2 DH rows") as info:
        tolalloc.Problem.from_dh([[0, 0, 0, 0], [0, 0, 0, 0]], {}, joints="R", convention="modified")


def test_strings_keep_quotes_backslashes_and_non_ascii():
    description = 'a "quoted" \\ backslash, µm and a\nnewline'
    p = tolalloc.Problem.from_dh(
        [[0, 500, 0, 0]],
        {"length": "5 µm", "angle": "0.01 deg", "joint_resolution": "0.01 deg"},
        convention="standard",
        description=description,
    )
    assert p.description == description
    assert p.tolerances["a1"] == pytest.approx(0.005)


def test_with_tolerances_applies_an_allocation_document(puma, tmp_path):
    document = {"tolerances": [{"name": "a2", "value": 0.05, "unit": "mm", "cost": 1.5}]}
    for given in (document, document["tolerances"]):
        changed = puma.with_tolerances(given)
        assert changed.tolerances["a2"] == pytest.approx(0.05)
        assert puma.tolerances["a2"] == pytest.approx(0.127)
    path = tmp_path / "alloc.json"
    path.write_text(json.dumps({"tolerances": [{"name": "d3", "value": None}]}))
    assert puma.with_tolerances(path).tolerances["d3"] is None
    with pytest.raises(tolalloc.InputError, match=r"tolerances\[0\]\.name: unknown source \"a9\""):
        puma.with_tolerances([{"name": "a9", "value": 1}])
    with pytest.raises(tolalloc.FileError):
        puma.with_tolerances(tmp_path / "missing.json")


def test_a_bad_file_names_line_key_and_what_was_expected(tmp_path):
    text = (PROBLEMS / "planar2r.toml").read_text()
    lines = text.splitlines(keepends=True)
    line = next(i for i, l in enumerate(lines) if l.startswith("alpha = 0")) + 1
    lines[line - 1] = 'alpha = "3 mm"\n'
    path = tmp_path / "bad.toml"
    path.write_text("".join(lines))
    with pytest.raises(tolalloc.InputError) as info:
        tolalloc.Problem.from_path(path)
    e = info.value
    assert str(e).startswith(f"{path}:{line}:9: chain.links[0].alpha: expected an angle")
    assert "mm is a length unit" in str(e)
    assert (e.file, e.line, e.column, e.key) == (str(path), line, 9, "chain.links[0].alpha")
    assert e.exit_code == 2
    assert isinstance(e, tolalloc.TolallocError) and isinstance(e, ValueError)


def test_bad_python_data_names_the_key_and_the_line_of_the_generated_toml():
    dh = [row[:] for row in PUMA_DH]
    dh[1][0] = "3 mm"
    with pytest.raises(tolalloc.InputError) as info:
        tolalloc.Problem.from_dh(dh, PUMA_TOLERANCES, convention="modified")
    e = info.value
    assert e.key == "chain.links[1].alpha"
    assert e.file == "<dict>"
    assert e.toml.splitlines()[e.line - 1] == 'alpha = "3 mm"'
    assert str(e).startswith(f"<dict>:{e.line}:9: chain.links[1].alpha: expected an angle")


def test_unknown_keys_and_short_rows_are_input_errors():
    with pytest.raises(tolalloc.InputError, match=r"chain\.links\[0\]\.foo: unknown key `foo`"):
        tolalloc.Problem.from_dh([{"alpha": 0, "a": 1, "d": 0, "theta": 0, "foo": 1}], PUMA_TOLERANCES, convention="modified")
    with pytest.raises(tolalloc.InputError, match=r"chain\.links\[0\]: a DH row is"):
        tolalloc.Problem.from_dh([[0, 1, 0]], PUMA_TOLERANCES, convention="modified")
    with pytest.raises(tolalloc.InputError, match="missing required key `tolerances`|tolerances"):
        tolalloc.Problem.from_dict({"chain": {"convention": "modified", "links": PUMA_DH}})


def test_values_without_a_toml_form_are_type_errors():
    with pytest.raises(TypeError, match=r"chain\.links\[0\]\.alpha: cannot write a value of type object"):
        tolalloc.Problem.from_dh([[object(), 0, 0, 0]], PUMA_TOLERANCES, convention="modified")
    with pytest.raises(ValueError, match=r"poses\.list\[0\]: None"):
        tolalloc.Problem.from_dh(PUMA_DH, PUMA_TOLERANCES, poses=[None], convention="modified")
    with pytest.raises(TypeError):
        tolalloc.Problem.from_dict(["not", "a", "dict"])


def test_a_missing_file_is_a_file_error_with_the_cli_message():
    with pytest.raises(tolalloc.FileError) as info:
        tolalloc.Problem.from_path("no/such/file.toml")
    e = info.value
    assert str(e).startswith("cannot access no/such/file.toml: ")
    assert e.filename == "no/such/file.toml"
    assert e.exit_code == 2
    assert isinstance(e, OSError)


def test_numpy_values_are_written_as_numbers():
    np = pytest.importorskip("numpy")
    dh = np.array([[0.0, 500.0, 0.0, 0.0], [0.0, 500.0, 0.0, 0.0]])
    p = tolalloc.Problem.from_dh(
        dh,
        {"length": "0.1 mm", "angle": "0.01 deg", "joint_resolution": "0.01 deg"},
        convention="standard",
        poses=np.array([[0, 0], [0, 90]]),
    )
    assert p.poses[1][1] == pytest.approx([0.0, 90.0])
