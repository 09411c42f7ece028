"""``gough_design.testing``: the shared test helpers stay independent of what they judge.

The reference evaluator (and the sliding robots' sampler, ``sliding``) is the
truth of many tests, so it imports no module of the package; the hand-made
problems and the strategies build problems from the input classes only
(``problem``, the kinds' classes, the demo's file); hypothesis, a test
dependency, is imported by ``strategies`` alone.
The imports are read with :mod:`ast` (function-level ones included).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

import gough_design.testing

HERE = Path(gough_design.testing.__file__).parent
PACKAGE = "gough_design.testing"

#: What the problem builders may import from the package: the input model.
INPUT_MODEL = {
    "gough_design.problem",
    "gough_design.constraints",
    "gough_design.demo",
    "gough_design.testing",
    "gough_design.testing.reference",
}


def imported(path: Path) -> set[str]:
    """Every module an ``import`` of the file names (``from . import x``: ``pkg.x`` too)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = PACKAGE.split(".")[: len(PACKAGE.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names if (HERE / f"{a.name}.py").exists()}
    return out


def test_imported_resolves_relative_imports() -> None:
    got = imported(HERE / "problems.py")
    assert "gough_design.problem" in got and "gough_design.testing.reference" in got


@pytest.mark.parametrize("name", ["reference.py", "sliding.py"])
def test_the_reference_imports_no_module_of_the_package(name: str) -> None:
    ours = {m for m in imported(HERE / name) if m.split(".")[0] == "gough_design"}
    assert not ours, (name, ours)


def test_problems_and_strategies_import_only_the_input_model() -> None:
    for name in ("problems.py", "strategies.py"):
        ours = {m for m in imported(HERE / name) if m.split(".")[0] == "gough_design"}
        assert ours <= INPUT_MODEL, (name, ours - INPUT_MODEL)


def test_only_the_strategies_import_hypothesis() -> None:
    assert "hypothesis" in {m.split(".")[0] for m in imported(HERE / "strategies.py")}
    code = (
        "import sys\n"
        "import gough_design.testing, gough_design.testing.problems\n"
        "import gough_design.testing.reference, gough_design.testing.sliding\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'hypothesis'))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=dict(os.environ),
        timeout=120,
    )
    assert out.stdout.strip() == "[]", out.stdout


def test_problem_toml_round_trips_titles_with_quotes_and_escapes() -> None:
    import numpy as np

    from gough_design.load import read_toml
    from gough_design.testing.problems import demo
    from gough_design.testing.strategies import problem_toml

    problem = demo()
    for title in ["plain", 'it\'s "quoted"', "back\\slash", "tab\there\nline", "é ✓"]:
        data = read_toml(problem_toml(problem, title))
        assert data["title"] == title
        assert np.allclose(data["plane"]["R1"], problem.plane.R1)
