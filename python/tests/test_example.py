"""The README's quick start runs as written and prints Table 3."""

import runpy
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "quickstart.py"


def test_quickstart_prints_table_3(capsys):
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["d", "0.402", "mm", "degree", "0.430"]
    assert out[6].split() == ["d,", "a,", "alpha", "0.934", "mm", "degree", "1.000"]
    assert out[7] == "repeatability 0.1034 mm"


def test_the_readme_shows_the_quickstart_as_it_is():
    readme = (EXAMPLE.parents[2] / "README.md").read_text(encoding="utf-8")
    code = EXAMPLE.read_text(encoding="utf-8").split('"""\n\n', 1)[1].rstrip()
    assert f"```python\n{code}\n```" in readme


DESIGNER = EXAMPLE.parent / "designer.py"


def test_the_designer_example_checks_fk_allocates_and_sweeps(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr("sys.argv", ["designer.py", str(tmp_path / "pareto.png")])
    runpy.run_path(str(DESIGNER), run_name="__main__")
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("FK against CAD: largest difference")
    assert float(out[0].split()[-2]) < 1e-9
    assert out[1].startswith("cost ") and out[1].endswith("for 0.5 mm worst case")
    costs = [float(line.split()[2]) for line in out if line.startswith("  ") and "solved" in line]
    assert len(costs) >= 4
    # A looser target never costs more.
    assert all(a >= b - 1e-9 for a, b in zip(costs, costs[1:]))
