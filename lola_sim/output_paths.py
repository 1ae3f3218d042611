"""Output files and folders checked before a run, and written so that no reader sees half a file.

:func:`check_output_file` and :func:`check_output_dir` run before the walk starts (the command line's
``--json``, ``--record`` and ``--out``, ``RunConfig.record_path``), so that a path that cannot be written
fails at once instead of after the walk; they create the missing folders and probe them with a temporary
file. :func:`temporary_name` gives each writer its own temporary file next to the target, which
:func:`os.replace` then moves into place atomically: concurrent runs to one path leave one whole file, never
a mix. :func:`write_failure` words an ``OSError`` (a full disk first) as a one-line reason.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import overload

from planners.errors import OutputPathError, WriteError

#: Less free space than this in an output's file system is reported as a full disk [bytes].
FULL_DISK_BYTES = 1 << 20


def temporary_name(path: Path, suffix: str = ".partial") -> Path:
    """A hidden temporary file next to ``path``, unique to this writer (process id and a random part)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{suffix}")


def write_failure(path: Path, exc: BaseException) -> str:
    """A one-line reason why writing ``path`` failed: a full disk when its file system has (almost) no room
    left or the error says so, else the error's own message."""
    if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
        return "no space left on the device"
    try:
        if shutil.disk_usage(path.parent).free < FULL_DISK_BYTES:
            return f"no space left on the device ({exc})"
    except OSError:
        pass
    return str(exc) if not isinstance(exc, OSError) else f"{exc.strerror or exc}"


def _make_folder(option: str, folder: Path, given: str) -> None:
    try:
        for parent in (folder, *folder.parents):
            if parent.exists():
                if not parent.is_dir():
                    raise OutputPathError(option, given, f"{parent} is a file, not a folder")
                break
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise OutputPathError(option, given, f"cannot be used: {exc.strerror or exc}") from None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = f"cannot create the folder {folder}: {exc.strerror or exc}"
        raise OutputPathError(option, given, reason) from None
    probe = temporary_name(folder / "probe", ".tmp")
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        reason = f"cannot write in the folder {folder}: {exc.strerror or exc}"
        raise OutputPathError(option, given, reason) from None


@overload
def check_output_file(option: str, path: str | os.PathLike) -> Path: ...
@overload
def check_output_file(option: str, path: None) -> None: ...
def check_output_file(option: str, path: str | os.PathLike | None) -> Path | None:
    """Check that ``path`` can be written as a file (its folder is created); ``None`` passes.

    Every file is written to a temporary file and renamed over ``path`` (:func:`temporary_name`), so an
    existing ``path`` must be a regular file: renaming over a device, a pipe or a socket replaces it (as
    root, ``--json /dev/null`` left a regular file in place of ``/dev/null``).

    Raises:
        OutputPathError: an empty path, a path ending in ``/``, an existing folder, device, pipe or socket,
            a path below a regular file, or a folder that cannot be created or written; the message names
            ``option`` (e.g. ``--json``) and the reason.
    """
    if path is None:
        return None
    text = str(path)
    if not text.strip() or text in (".", ".."):
        raise OutputPathError(option, text, "an empty path; give a file name")
    if text.endswith(("/", os.sep)):
        raise OutputPathError(option, text, "ends in '/', a folder's name; give a file name")
    path = Path(path)
    try:
        if path.is_dir():
            raise OutputPathError(option, str(path), "is a folder; give a file name")
        if path.exists() and not path.is_file():
            raise OutputPathError(
                option, str(path), "is not a regular file (a device, pipe or socket); give a file name"
            )
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise OutputPathError(option, str(path), f"cannot be used: {exc.strerror or exc}") from None
    _make_folder(option, path.parent, str(path))
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(option, str(path), "the file exists and is not writable")
    return path


def check_output_dir(option: str, path: str | os.PathLike) -> Path:
    """Check that ``path`` is, or can be created as, a writable folder (it is created).

    Raises:
        OutputPathError: an empty path, an existing file, a path below a file, or no permission.
    """
    if not str(path).strip():
        raise OutputPathError(option, str(path), "an empty path; give a folder")
    path = Path(path)
    try:
        is_file = path.exists() and not path.is_dir()
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise OutputPathError(option, str(path), f"cannot be used: {exc.strerror or exc}") from None
    if is_file:
        raise OutputPathError(option, str(path), "is a file; give a folder")
    _make_folder(option, path, str(path))
    return path


def check_distinct(paths: dict[str, Path | None]) -> None:
    """Two outputs (option -> path) may not name the same file.

    Raises:
        OutputPathError: two options resolve to one file.
    """
    seen: dict[Path, str] = {}
    for option, path in paths.items():
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            reason = f"the same file as {seen[key]}; give two different files"
            raise OutputPathError(option, str(path), reason)
        seen[key] = option


@contextlib.contextmanager
def replacing(path: str | os.PathLike, suffix: str = ".tmp", result: object = None) -> Iterator[Path]:
    """Write a file whole or not at all: the block writes the temporary file this yields (next to ``path``,
    unique to this writer, ending in ``suffix``: Pillow picks an image's format by it), which then replaces
    ``path`` (a reader never sees half a file; concurrent writers to one path leave one whole file).

    Raises:
        WriteError: the folder, the file or the rename failed (an ``OSError``: a full disk, no permission),
            naming ``path`` and why (:func:`write_failure`), with ``result`` (a run's result that must not be
            lost); no temporary file is left.
    """
    path = Path(path)
    tmp = temporary_name(path, suffix)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        reason = write_failure(tmp, exc)  # before the unlink frees the space (tmp is next to path)
        tmp.unlink(missing_ok=True)
        raise WriteError(str(path), reason, result=result) from None


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) into ``path`` whole or not at all (:func:`replacing`).

    Raises:
        WriteError: it cannot be written (a full disk), naming the file; no temporary file is left.
    """
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
