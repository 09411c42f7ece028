"""Figures written to files: the format from the suffix, whole or not at all."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from matplotlib.figure import Figure

from gough_design import OutputError
from gough_design.figures.save import figure_format, save_figure


def line_figure() -> Figure:
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [0, 1])
    return fig


@pytest.mark.parametrize(
    ("name", "magic"),
    [("f.png", b"\x89PNG"), ("f.svg", b"<?xml"), ("f.pdf", b"%PDF"), ("F.SVG", b"<?xml")],
)
def test_save_figure_format_from_suffix(tmp_path: Path, name: str, magic: bytes) -> None:
    save_figure(line_figure(), tmp_path / name)
    assert (tmp_path / name).read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.parametrize("name", ["f.jpg", "f", "f.png.bak"])
def test_unknown_figure_suffix_writes_nothing(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputError, match=r"use \.png, \.svg or \.pdf"):
        save_figure(line_figure(), tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_figure_format() -> None:
    assert [figure_format(p) for p in ("a.png", "b.svg", "c.PDF")] == ["png", "svg", "pdf"]


def test_failed_rendering_keeps_old_file(tmp_path: Path) -> None:
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    fig = line_figure()

    def broken(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("renderer failed")

    fig.savefig = broken  # type: ignore[method-assign]
    with pytest.raises(RuntimeError):
        save_figure(fig, target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]
