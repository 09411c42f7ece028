#!/usr/bin/env python3
"""One script for every job, called by the README and by CI alike.

    python3 dev.py demo     set up .venv if needed, run the demo
    python3 dev.py run ...  set up .venv if needed, run gough-design with these arguments
    python3 dev.py test     set up .venv if needed, run the test suite (tests marked slow left out)
    python3 dev.py test-all the same with the slow tests
    python3 dev.py thorough every test, hypothesis in its thorough profile (a long random hunt)
    python3 dev.py bench    set up .venv if needed, run the benchmarks
    python3 dev.py lint     ruff check, ruff format --check, mypy (strict) on the package

Needs nothing but python3: it makes a virtual environment in .venv and
installs the package (editable) with its test extras from PyPI.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
PY = VENV / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
STAMP = VENV / ".installed"

#: What ``lint`` runs (``python -m`` each); mypy is strict by pyproject.toml's [tool.mypy].
LINTERS = (
    ("ruff", "check", "src", "tests", "bench"),
    ("ruff", "format", "--check", "src", "tests", "bench"),
    ("mypy", "src/gough_design"),
)


#: pytest-xdist: one test process per core (the suite is CPU-bound and its tests independent).
PARALLEL = ("-n", "auto")


def run(*cmd: str | os.PathLike[str], here: bool = False) -> int:
    """Run a command in the repository (``here``: where the user stands)."""
    return subprocess.call([str(c) for c in cmd], cwd=None if here else ROOT)


def say(text: str) -> None:
    print(f"dev.py: {text}", flush=True)


def setup(extra: str = "dev") -> None:
    """Create .venv and install the package, once per pyproject.toml change."""
    want = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + extra.encode()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == want and PY.exists():
        return
    if not PY.exists():
        say(f"creating the virtual environment {VENV.name} ...")
        subprocess.check_call([sys.executable, "-m", "venv", str(VENV)])
    pip = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    say("upgrading pip ...")
    subprocess.check_call([*pip, "--upgrade", "pip"])
    tools = {"dev": "test tools", "dev,bench": "test tools, codac for the benchmarks"}
    say(
        "installing gough-design and its dependencies (numpy, scipy, shapely, matplotlib, rtoml, "
        "dask, pyarrow and geopandas for sweep, "
        f"{tools.get(extra, extra)}) into .venv; this takes about a minute ..."
    )
    subprocess.check_call([*pip, "-e", f".[{extra}]"], cwd=ROOT)
    STAMP.write_text(want)
    say(f"done: {VENV.name} is ready (set up again only when pyproject.toml changes)")


def main(argv: list[str]) -> int:
    job = argv[0] if argv else "help"
    rest = argv[1:]
    if job == "demo":
        setup()
        return run(PY, "-m", "gough_design", "demo", *rest, here=True)
    if job == "run":
        setup()
        return run(PY, "-m", "gough_design", *rest, here=True)
    if job == "test":
        setup()
        return run(PY, "-m", "pytest", *PARALLEL, *rest)
    if job in ("test-all", "thorough"):
        setup()
        env = dict(os.environ, HYPOTHESIS_PROFILE="thorough") if job == "thorough" else None
        cmd = [str(PY), "-m", "pytest", *PARALLEL, "-m", "", *rest]
        return subprocess.call(cmd, cwd=ROOT, env=env)
    if job == "bench":
        setup("dev,bench")
        status = 0
        for script in sorted((ROOT / "bench").glob("bench_*.py")):
            print(f"== {script.name}", flush=True)
            status |= run(PY, script, *rest)
        return status
    if job == "lint":
        setup()
        failed = False
        for check in LINTERS:
            failed |= run(PY, "-m", *check) != 0  # every linter runs, whatever the others say
        return 1 if failed else 0
    print(__doc__)
    return 0 if job == "help" else 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
