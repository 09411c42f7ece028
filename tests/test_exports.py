"""The public surface: exactly what ``gough_design.__all__`` names."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

import gough_design

EXPECTED = [
    "Box",
    "Choice",
    "DesignPlane",
    "GoughDesignError",
    "Joint",
    "JointAngle",
    "LegLength",
    "LegVelocity",
    "OutputError",
    "Planes",
    "Problem",
    "ProblemError",
    "Region",
    "Robot",
    "Segment",
    "UnsupportedError",
    "__version__",
    "check",
    "choose",
    "correct_region",
    "demo_problem",
    "feature_maps",
    "levels_figure",
    "load_problem",
    "pareto_figure",
    "parse_problem",
    "region_figure",
    "robot_figure",
    "tightest",
    "workspace_figure",
    "write_choice",
]


def test_all_is_the_expected_list() -> None:
    assert sorted(gough_design.__all__) == sorted(EXPECTED)
    assert len(gough_design.__all__) == len(set(gough_design.__all__))


def test_every_exported_name_is_importable() -> None:
    module = importlib.import_module("gough_design")
    for name in gough_design.__all__:
        assert hasattr(module, name), name
        exec(f"from gough_design import {name}", {})


def test_exported_members_belong_to_the_package() -> None:
    # Like httpx's test_exported_members: every exported class and function is
    # defined inside gough_design (not re-exported from a dependency).
    for name in gough_design.__all__:
        member = getattr(gough_design, name)
        if hasattr(member, "__module__"):
            assert member.__module__.startswith("gough_design"), (name, member.__module__)


def test_functions_named_like_their_module_are_the_functions() -> None:
    # The module gough_design.tightest is imported by the CLI and by choose; the
    # package's attribute must stay the function whatever was imported first.
    import gough_design.choose
    import gough_design.tightest  # noqa: F401
    from gough_design import choose, tightest

    assert callable(tightest) and tightest.__name__ == "tightest"
    assert callable(choose) and choose.__name__ == "choose"


def test_import_loads_neither_matplotlib_nor_scipy() -> None:
    # Start-up: the command line imports the package; the figures' matplotlib and
    # SciPy (spatial, optimize) load only when a command needs them.
    import subprocess
    import sys

    code = (
        "import sys, gough_design, gough_design.cli; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'scipy'}))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]", done.stdout


def test_the_figures_load_at_their_first_use() -> None:
    from gough_design import report
    from gough_design.figures import region

    assert gough_design.region_figure is region.figure
    assert gough_design.feature_maps is report.feature_maps
    assert set(gough_design.__all__) <= set(dir(gough_design))


def test_check_loads_only_what_it_needs(tmp_path: Path) -> None:
    # Start-up (bench/bench_startup.py): `check` on a small problem does milliseconds of work;
    # the region's geometry (shapely), the certified engine, the G-code reader,
    # choose and the figures are for other commands and must not load with it.
    import subprocess
    import sys

    from gough_design.demo import DEMO_TOML

    problem = tmp_path / "demo.toml"
    problem.write_text(DEMO_TOML, encoding="utf-8")
    code = (
        "import sys; from gough_design.cli import main; "
        f"status = main(['check', {str(problem)!r}, '--R1', '1.8', '--r1', '0.3']); "
        "print(status, sorted(m for m in sys.modules if m.split('.')[0] in "
        "{'shapely', 'scipy', 'matplotlib'} or m in {'gough_design.certify', "
        "'gough_design.gcode', 'gough_design.region', 'gough_design.choose', "
        "'gough_design.tightest'}))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.splitlines()[-1] == "0 []", done.stdout


def test_the_package_pickles_by_name() -> None:
    # A module pickles by name under cloudpickle (dask's client.run returns the
    # package from a worker's __import__); the package's own module type must too.
    import pickle

    assert pickle.loads(pickle.dumps(gough_design)) is gough_design
    cloudpickle = pytest.importorskip("cloudpickle")
    assert cloudpickle.loads(cloudpickle.dumps(gough_design)) is gough_design
