"""Atomic files: a file is written whole, or not at all.

Every regular file is written atomically: the bytes go to a temporary file in
the target's directory, are flushed to disk, then renamed over the target.  A
symbolic link is followed (its target is replaced, the link stays); a device
or a pipe (``-o /dev/null``, a FIFO) is written in place, as a shell
redirection would, since renaming over it would replace the device.  A
failure at any point (a full disk, a permission, Ctrl-C) leaves the old file
as it was and no temporary file behind.  ``OSError`` becomes
:class:`~gough_design.errors.OutputError` with a one-line message naming the
file.  JSON answers are encoded in full before any file is touched.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, BinaryIO

from ..errors import OutputError

if TYPE_CHECKING:
    from pathlib import Path

__all__ = [
    "atomic_file",
    "atomic_write_bytes",
    "check_output_path",
    "ensure_directory",
    "json_text",
    "write_json",
]


def _cannot_write(path: Path, exc: OSError) -> OutputError:
    reason = exc.strerror or str(exc) or type(exc).__name__
    return OutputError(f"{path}: cannot write: {reason}")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: all of it, or nothing changed.

    The bytes go to a temporary file next to ``path`` (same directory, so the
    final rename cannot cross file systems), are fsync'ed, and the file is
    renamed over ``path``.  On any failure, or an interrupt, the temporary
    file is removed and ``path`` keeps its old content.  A new file gets the
    usual permissions (0o666 less the umask).

    Raises
    ------
    OutputError
        The file cannot be written; the message is one line naming ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "answer.txt")
    ...     atomic_write_bytes(target, b"42\\n")
    ...     print(target.read_bytes(), sorted(p.name for p in pathlib.Path(d).iterdir()))
    b'42\\n' ['answer.txt']

    A directory that does not exist is an :class:`OutputError`:

    >>> atomic_write_bytes(pathlib.Path("/nonexistent-dir/x.txt"), b"")
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: /nonexistent-dir/x.txt: cannot write: No such file or directory
    """
    with atomic_file(path) as f:
        f.write(data)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` piece by piece, atomically: it appears whole at the end.

    :func:`atomic_write_bytes` for an answer too long to hold in memory (a
    sweep's tables, streamed row by row): the writes go to a temporary file
    next to ``path``, renamed over it when the ``with`` block ends without an
    exception; on an exception (or Ctrl-C) the temporary file is removed and
    ``path`` keeps its old content.  A device or a pipe is written in place.

    Raises
    ------
    OutputError
        The file cannot be written; the message is one line naming ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "rows.csv")
    ...     with atomic_file(target) as f:
    ...         _ = f.write(b"a,b\\n")
    ...         _ = f.write(b"1,2\\n")
    ...     print(target.read_bytes(), sorted(p.name for p in pathlib.Path(d).iterdir()))
    b'a,b\\n1,2\\n' ['rows.csv']
    """
    from pathlib import Path

    path = Path(path)
    try:
        target = _write_target(path)
        if target is None:  # a device, a pipe: written in place
            with open(path, "wb") as device:
                yield device
            return
        directory = target.parent
        fd, tmp = _create_temporary(directory, target.name)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    replaced = False
    try:
        with os.fdopen(fd, "wb") as f:
            try:
                yield f
                f.flush()
                os.fsync(f.fileno())
            except OSError as exc:
                raise _cannot_write(path, exc) from None
        os.replace(tmp, target)
        replaced = True
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise _cannot_write(path, exc) from None
    finally:
        if not replaced:
            with contextlib.suppress(OSError):
                tmp.unlink()
    _fsync_directory(directory)


def _write_target(path: Path) -> Path | None:
    """The regular file a write to ``path`` replaces, or ``None`` to write in place.

    A symbolic link is followed (its target is replaced, the link stays); a
    path that exists and is not a regular file (``/dev/null``, a FIFO, a
    terminal) is written in place: renaming over it would replace the device.
    """
    from pathlib import Path

    target = Path(os.path.realpath(path))
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory")
    return target if stat.S_ISREG(mode) else None


def _create_temporary(directory: Path, name: str) -> tuple[int, Path]:
    """A new hidden file next to the target: ``(descriptor, path)``."""
    # Keep the temporary's name within the usual 255-byte limit when the
    # target's own name is near it (the rename then reports a name too long).
    name = name.encode("utf-8", "surrogateescape")[:200].decode("utf-8", "ignore")
    while True:
        tmp = directory / f".{name}.{os.urandom(4).hex()}.tmp"
        try:
            # 0o666 lets the umask decide the mode, as for any new file
            # (tempfile.mkstemp would force 0o600).
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:
            continue


def check_output_path(path: str | os.PathLike[str]) -> None:
    """Fail early, before any long computation, if ``path`` obviously cannot be written.

    Checks that the directory exists and is writable and that ``path`` is not
    a directory.  :func:`atomic_write_bytes` still reports any later failure.

    Raises
    ------
    OutputError

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_output_path(f"{d}/region.geojson")
    ...     check_output_path(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: ...: cannot write: is a directory
    """
    from pathlib import Path

    path = Path(path)
    try:
        target = _write_target(path)
        if target is None:  # a device or a pipe: it is written in place
            if not os.access(path, os.W_OK):
                raise OutputError(f"{path}: cannot write: permission denied")
            return
        directory = target.parent
        if not directory.is_dir():
            raise OutputError(f"{path}: cannot write: no directory {str(directory)!r}")
        if not os.access(directory, os.W_OK | os.X_OK):
            raise OutputError(f"{path}: cannot write: permission denied in {str(directory)!r}")
        if len(os.fsencode(target.name)) > _name_max(directory):
            raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG))
    except OutputError:
        raise
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def _name_max(directory: Path) -> int:
    """The longest file name ``directory`` takes, in bytes (255 if unknown)."""
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def ensure_directory(path: str | os.PathLike[str]) -> Path:
    """Create directory ``path`` (and its parents) unless it exists.

    Raises
    ------
    OutputError
        ``path`` is a file, or cannot be created.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     ensure_directory(pathlib.Path(d, "a", "b")).is_dir()
    True
    """
    from pathlib import Path

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OutputError(f"{path}: cannot create directory: {reason}") from None
    return path


def _fsync_directory(directory: Path) -> None:
    """Make the rename itself durable (POSIX); best effort elsewhere."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def json_text(obj: Any) -> str:
    """Strict JSON text (NaN and infinity refused), indented, ending in a newline.

    Raises
    ------
    OutputError
        ``obj`` holds NaN, infinity or a value JSON cannot encode.

    Examples
    --------
    >>> print(json_text({"leg": None, "area": 0.5}), end="")
    {
      "leg": null,
      "area": 0.5
    }
    >>> json_text({"area": float("nan")})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.OutputError: cannot encode as JSON: Out of range float values ...
    """
    import json  # at the call: a check printing its table needs none

    try:
        return json.dumps(obj, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise OutputError(f"cannot encode as JSON: {exc}") from None


def write_json(obj: Any, path: str | os.PathLike[str]) -> None:
    """Write ``obj`` as strict JSON (UTF-8, indented) to ``path``, atomically.

    The text is encoded before anything touches the disk, so an unencodable
    value leaves no file.

    Raises
    ------
    OutputError
        ``obj`` cannot be encoded, or the file cannot be written.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = pathlib.Path(d, "out.json")
    ...     write_json({"feasible": True}, target)
    ...     json.loads(target.read_text())
    {'feasible': True}
    """
    from pathlib import Path

    path = Path(path)
    try:
        text = json_text(obj)
    except OutputError as exc:
        raise OutputError(f"{path}: {exc}") from None
    atomic_write_bytes(path, text.encode("utf-8"))
