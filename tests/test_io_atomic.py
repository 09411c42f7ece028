"""Atomic files and strict JSON: a file is written whole, or not at all."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from gough_design import OutputError
from gough_design.io.atomic import (
    atomic_file,
    atomic_write_bytes,
    check_output_path,
    ensure_directory,
    json_text,
    write_json,
)

# --- JSON -----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), {1, 2}])
def test_json_text_refuses_what_json_cannot_hold(bad: Any) -> None:
    with pytest.raises(OutputError, match="cannot encode as JSON"):
        json_text({"x": bad})


def test_write_json_writes_nothing_when_encoding_fails(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    with pytest.raises(OutputError) as info:
        write_json({"area": float("nan")}, target)
    assert str(target) in str(info.value) and "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_write_json_round_trip(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    write_json({"leg": None, "area": 0.25, "feasible": True}, target)
    assert json.loads(target.read_text(encoding="utf-8")) == {
        "leg": None,
        "area": 0.25,
        "feasible": True,
    }
    assert target.read_text(encoding="utf-8").endswith("}\n")


# --- atomic writes ---------------------------------------------------------------------


def test_atomic_write_creates_and_replaces(tmp_path: Path) -> None:
    target = tmp_path / "f.bin"
    atomic_write_bytes(target, b"first")
    atomic_write_bytes(target, b"second")
    assert target.read_bytes() == b"second"
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]


def test_new_file_mode_follows_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        atomic_write_bytes(tmp_path / "f", b"x")
    finally:
        os.umask(old)
    assert (tmp_path / "f").stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("failing", ["write", "fsync", "replace"])
def test_failed_write_keeps_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, failing: str
) -> None:
    target = tmp_path / "region.geojson"
    target.write_bytes(b"old")

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise OSError(28, "No space left on device")

    if failing == "write":
        real_fdopen = os.fdopen

        class FullDisk:
            def __init__(self, fd: int, mode: str) -> None:
                self.file = real_fdopen(fd, mode)

            def __enter__(self) -> FullDisk:
                return self

            def __exit__(self, *exc: object) -> None:
                self.file.close()

            write = staticmethod(boom)

        monkeypatch.setattr(os, "fdopen", FullDisk)
    else:
        monkeypatch.setattr(os, failing, boom)
    with pytest.raises(OutputError) as info:
        atomic_write_bytes(target, b"new content")
    monkeypatch.undo()
    assert str(info.value) == f"{target}: cannot write: No space left on device"
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["region.geojson"]


def test_interrupted_write_keeps_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "region.geojson"
    target.write_bytes(b"old")

    def interrupt(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupt)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(target, b"new")
    monkeypatch.undo()
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["region.geojson"]


def test_unwritable_targets_are_output_errors(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="No such file or directory"):
        atomic_write_bytes(tmp_path / "missing" / "f", b"x")
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match="cannot write"):
        atomic_write_bytes(tmp_path / "d", b"x")
    assert [p.name for p in tmp_path.iterdir()] == ["d"]
    assert list((tmp_path / "d").iterdir()) == []


def test_check_output_path(tmp_path: Path) -> None:
    check_output_path(tmp_path / "new.geojson")
    with pytest.raises(OutputError, match="no directory"):
        check_output_path(tmp_path / "missing" / "new.geojson")
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(tmp_path)


def test_ensure_directory(tmp_path: Path) -> None:
    assert ensure_directory(tmp_path / "a" / "b").is_dir()
    ensure_directory(tmp_path / "a")  # exists: fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="cannot create directory"):
        ensure_directory(tmp_path / "file")


# --- what -o may point at --------------------------------------------------------------------


def test_symlink_target_is_written_and_link_kept(tmp_path: Path) -> None:
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    check_output_path(link)
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


def test_dangling_symlink_creates_its_target(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "sub" / "made.json")
    atomic_write_bytes(link, b"x")
    assert link.is_symlink() and (tmp_path / "sub" / "made.json").read_bytes() == b"x"


def test_fifo_is_written_in_place(tmp_path: Path) -> None:
    import stat
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    check_output_path(fifo)
    atomic_write_bytes(fifo, b"through the pipe")
    reader.join(timeout=30)
    assert received == [b"through the pipe"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still a pipe, not a regular file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def _null_device(tmp_path: Path) -> Path:
    """A private copy of /dev/null (same device numbers) in ``tmp_path``.

    The test writes to its own node, never to the system's /dev/null: were the
    fix to break, renaming over the node would replace the copy, not /dev/null.
    """
    import stat

    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.stat(os.devnull).st_rdev)
        with open(node, "wb") as f:
            f.write(b"probe")
    except OSError as exc:  # not root, or a nodev file system
        pytest.skip(f"cannot make a character device here: {exc}")
    return node


def test_character_device_stays_a_device(tmp_path: Path) -> None:
    import stat

    device = _null_device(tmp_path)
    before = os.stat(device)
    assert stat.S_ISCHR(before.st_mode)
    check_output_path(device)
    atomic_write_bytes(device, b"discarded")
    write_json({"a": 1}, device)
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_name_too_long_is_one_line(tmp_path: Path) -> None:
    long = tmp_path / ("x" * 300 + ".json")
    for write in (check_output_path, lambda p: atomic_write_bytes(p, b"")):
        with pytest.raises(OutputError) as info:
            write(long)
        assert "\n" not in str(info.value) and "name too long" in str(info.value)
    assert list(tmp_path.iterdir()) == []
    # a name of 250 bytes is fine: the temporary's name is shortened
    ok = tmp_path / ("y" * 245 + ".json")
    atomic_write_bytes(ok, b"1")
    assert [p.name for p in tmp_path.iterdir()] == [ok.name]


# --- streamed writes -------------------------------------------------------------------


def test_streamed_write_appears_whole_at_the_end(tmp_path: Path) -> None:
    target = tmp_path / "rows.csv"
    with atomic_file(target) as f:
        f.write(b"a,b\n")
        # mid-stream: the target does not exist yet, only the hidden temporary
        assert not target.exists()
        assert [p.name.startswith(".rows.csv.") for p in tmp_path.iterdir()] == [True]
        f.write(b"1,2\n")
    assert target.read_bytes() == b"a,b\n1,2\n"
    assert [p.name for p in tmp_path.iterdir()] == ["rows.csv"]


@pytest.mark.parametrize("failure", [RuntimeError("a row failed"), KeyboardInterrupt()])
def test_failed_stream_leaves_no_partial_file(tmp_path: Path, failure: BaseException) -> None:
    """An error half-way through a streamed answer: the old file whole, nothing else."""
    target = tmp_path / "rows.csv"
    target.write_bytes(b"old rows\n")
    with pytest.raises(type(failure)), atomic_file(target) as f:
        f.write(b"new header\n" * 1000)
        raise failure
    assert target.read_bytes() == b"old rows\n"
    assert [p.name for p in tmp_path.iterdir()] == ["rows.csv"]
    # and a new file that fails leaves nothing at all
    new = tmp_path / "new.csv"
    with pytest.raises(type(failure)), atomic_file(new) as f:
        f.write(b"x")
        raise failure
    assert [p.name for p in tmp_path.iterdir()] == ["rows.csv"]
