"""docs/api.md runs: its Python blocks, in order, in one namespace, as a notebook would.

The blocks assert what they show (a point of the region is feasible, the
tightest bound is no looser than the file's, the figure went into the given
Axes); the checks below add what the page promises about the public surface.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import gough_design

PAGE = Path(__file__).resolve().parents[1] / "docs" / "api.md"

pytestmark = pytest.mark.skipif(not PAGE.exists(), reason="docs/api.md is not shipped here")


def blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.S)


@pytest.mark.slow
def test_every_block_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:  # noqa: ANN001
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "api_doc"}
    found = blocks()
    assert len(found) >= 6
    for k, code in enumerate(found, 1):
        exec(compile(code, f"{PAGE.name} block {k}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "units: expected a string" in out  # the last block's ProblemError names the key
    assert (tmp_path / "region-and-margin.png").stat().st_size > 0


def test_the_table_names_every_public_name() -> None:
    text = PAGE.read_text(encoding="utf-8")
    table = text.split("## ", 1)[0]
    for name in gough_design.__all__:
        if name != "__version__":
            assert f"`{name}" in table, name
