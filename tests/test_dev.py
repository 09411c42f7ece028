"""dev.py, the one script of the README's quick start."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _dev(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[ModuleType, list[Any]]:
    """dev.py as a module, its venv in ``tmp_path`` and its subprocesses recorded."""
    spec = importlib.util.spec_from_file_location("dev_under_test", ROOT / "dev.py")
    assert spec is not None and spec.loader is not None
    dev = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(dev)
    calls: list[Any] = []
    venv = tmp_path / ".venv"
    monkeypatch.setattr(dev, "VENV", venv)
    monkeypatch.setattr(dev, "PY", venv / "bin" / "python")
    monkeypatch.setattr(dev, "STAMP", venv / ".installed")

    def check_call(cmd: list[str], **kwargs: Any) -> int:
        calls.append(("check_call", cmd, kwargs))
        if cmd[1:3] == ["-m", "venv"]:
            (venv / "bin").mkdir(parents=True)
            (venv / "bin" / "python").write_text("")
        return 0

    def call(cmd: list[str], **kwargs: Any) -> int:
        calls.append(("call", cmd, kwargs))
        return 0

    monkeypatch.setattr(dev.subprocess, "check_call", check_call)
    monkeypatch.setattr(dev.subprocess, "call", call)
    return dev, calls


def test_setup_says_what_it_is_doing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    dev, calls = _dev(tmp_path, monkeypatch)
    assert dev.main(["demo"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any("creating the virtual environment" in line for line in lines), lines
    assert any("installing" in line and "about a minute" in line for line in lines), lines
    assert lines[-1].startswith("dev.py: done")
    # then the demo itself, from where the user stands
    kind, cmd, kwargs = calls[-1]
    assert (kind, cmd[1:]) == ("call", ["-m", "gough_design", "demo"])
    assert kwargs["cwd"] is None
    # a second run is silent: nothing to set up
    assert dev.main(["demo"]) == 0
    assert capsys.readouterr().out == ""


def test_run_passes_arguments_to_the_command_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    dev, calls = _dev(tmp_path, monkeypatch)
    argv = ["check", "gough-design-demo/demo.toml", "--R1", "1", "--r1", "1"]
    assert dev.main(["run", *argv]) == 0
    kind, cmd, kwargs = calls[-1]
    assert cmd == [str(dev.PY), "-m", "gough_design", *argv]
    assert kwargs["cwd"] is None  # relative paths are the user's
    assert "run ..." in dev.__doc__


def test_lint_runs_every_linter_and_fails_if_any_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dev, calls = _dev(tmp_path, monkeypatch)
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "python").write_text("")
    monkeypatch.setattr(dev, "setup", lambda extra="dev": None)
    status = {"ruff check": 1}  # ruff check fails: the others still run

    def call(cmd: list[str], **kwargs: Any) -> int:
        calls.append(cmd[2:])
        return status.get(" ".join(cmd[2:4]), 0)

    monkeypatch.setattr(dev.subprocess, "call", call)
    assert dev.main(["lint"]) == 1
    assert calls == [
        ["ruff", "check", "src", "tests", "bench"],
        ["ruff", "format", "--check", "src", "tests", "bench"],
        ["mypy", "src/gough_design"],
    ]
    status.clear()
    assert dev.main(["lint"]) == 0


def test_mypy_is_strict_on_the_package() -> None:
    """``mypy src/gough_design`` (dev.py lint) is strict by the configuration itself."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert config["strict"] is True


@pytest.mark.parametrize(("fail", "want"), [("", 0), ("test", 1), ("lint", 1)])
def test_ci_runs_the_tests_and_the_linters(tmp_path: Path, fail: str, want: int) -> None:
    """.ci/run calls dev.py test, dev.py lint and the slow tests, all; fails if any does."""
    import os
    import shutil
    import subprocess

    log = tmp_path / "calls"
    fake = tmp_path / "python3"  # stands for python3 on PATH: records, fails on demand
    fake.write_text('#!/bin/sh\necho "$*" >> "$LOG"\n[ "$2" = "$FAIL" ] && exit 3\nexit 0\n')
    fake.chmod(0o755)
    bash = shutil.which("bash")
    assert bash is not None
    env = {**os.environ, "PATH": f"{tmp_path}{os.pathsep}{os.environ['PATH']}"}
    env.update(LOG=str(log), FAIL=fail)
    done = subprocess.run([bash, str(ROOT / ".ci" / "run")], env=env, check=False)
    assert done.returncode == want
    assert log.read_text().splitlines() == ["dev.py test", "dev.py lint", "dev.py test -m slow"]
