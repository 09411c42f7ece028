"""The source distribution carries what the tests read, and the README's links lead somewhere.

MANIFEST.in is read here with its own few rules (``include``,
``recursive-include``, ``global-exclude``), independently of setuptools; the
README's links are checked against the files and their headings, with
GitHub's anchors (lower case, punctuation dropped, spaces as hyphens).
"""

from __future__ import annotations

import fnmatch
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _manifest() -> tuple[set[str], list[tuple[str, list[str]]], list[str]]:
    files: set[str] = set()
    trees: list[tuple[str, list[str]]] = []
    excluded: list[str] = []
    for line in (ROOT / "MANIFEST.in").read_text(encoding="utf-8").splitlines():
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        if words[0] == "include":
            files.update(words[1:])
        elif words[0] == "recursive-include":
            trees.append((words[1], words[2:]))
        elif words[0] == "global-exclude":
            excluded += words[1:]
        else:
            raise AssertionError(f"MANIFEST.in: a rule this test does not read: {line}")
    return files, trees, excluded


def shipped(path: str) -> bool:
    """Whether MANIFEST.in puts ``path`` (relative to the root) in the sdist (or src/)."""
    files, trees, excluded = _manifest()
    name = path.rsplit("/", 1)[-1]
    if any(fnmatch.fnmatch(name, p) or fnmatch.fnmatch(path, p) for p in excluded):
        return False
    if path in files or path.startswith("src/") or path in ("pyproject.toml", "MANIFEST.in"):
        return True
    return any(
        path.startswith(folder.rstrip("/") + "/") and any(fnmatch.fnmatch(name, p) for p in pats)
        for folder, pats in trees
    )


def test_the_sdist_ships_every_file_of_tests_and_docs() -> None:
    # From an unpacked sdist the tests read docs/examples, tests/data, dev.py, .ci/run.
    wanted = [ROOT / "dev.py", ROOT / ".ci" / "run"]
    for folder in ("tests", "docs"):
        wanted += [p for p in (ROOT / folder).rglob("*") if p.is_file()]
    missing = [
        str(p.relative_to(ROOT))
        for p in wanted
        if "__pycache__" not in p.parts and not shipped(str(p.relative_to(ROOT)))
    ]
    assert missing == []


def test_the_manifest_reader_refuses_what_it_should() -> None:
    assert not shipped("tests/__pycache__/x.cpython-311.pyc")
    assert not shipped("notes/plan.md")
    assert not shipped("tests/data/x.bin")
    assert shipped("tests/data/linuxcnc/cone.ngc")


def _anchor(heading: str) -> str:
    text = heading.strip().lstrip("#").strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    fenced = False
    found = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            found.add(_anchor(line))
    return found


def test_readme_links_lead_to_shipped_files_and_headings_and_name_them() -> None:
    """On a package index page the relative links cannot resolve (the project has no
    public address): each one names the file it points to, which the sdist ships."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)", readme)
    relative = [(image, text, target) for image, text, target in links if "://" not in target]
    assert len(relative) >= 20  # the reader below finds them
    bad = []
    for image, text, target in relative:
        path, _, anchor = target.partition("#")
        if not path:
            ok = anchor in _anchors(ROOT / "README.md")
        else:
            file = ROOT / path
            ok = file.is_file() and shipped(path)
            ok = ok and (not anchor or anchor in _anchors(file))
            ok = ok and (bool(image) or path in text)
        if not ok:
            bad.append(target)
    assert bad == []


def test_the_anchor_rule_is_githubs_on_known_headings() -> None:
    assert _anchor("## `check --json`") == "check---json"
    assert _anchor("### Orientation along a path (6-DOF tasks)") == (
        "orientation-along-a-path-6-dof-tasks"
    )


def test_the_classifiers_say_the_python_versions_the_project_requires() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    low = project["requires-python"].removeprefix(">=")
    versions = [
        c.rsplit(":: ", 1)[1]
        for c in project["classifiers"]
        if re.fullmatch(r"Programming Language :: Python :: 3\.\d+", c)
    ]
    assert versions and versions[0] == low, (versions, low)
    assert any(c.startswith("Development Status ::") for c in project["classifiers"])
    assert any(c.startswith("Operating System ::") for c in project["classifiers"])
