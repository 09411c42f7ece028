"""The public surface: exactly what ``gough_design.__all__`` names."""

from __future__ import annotations

import importlib

import gough_design

EXPECTED = [
    "Box",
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
    "Robot",
    "Segment",
    "UnsupportedError",
    "__version__",
    "check",
    "correct_region",
    "demo_problem",
    "load_problem",
    "parse_problem",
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
