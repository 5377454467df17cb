"""The one check of a path the user gives to be read: is it a file (or a folder) at all?

Every input of the package (a scenario file, a URDF, its mesh folders, a
trajectory to replay) is checked here before it is opened, so that what is
wrong is said in the same words everywhere, and none of them ends in a
traceback or a hang:

- ``no such file`` / ``no such folder``;
- ``it is a folder, not a file`` (and ``it is a file, not a folder``);
- ``it is a character device (like /dev/null), not a file``, a block device,
  a FIFO (named pipe: reading it would wait for a writer), a socket;
- ``it is a loop of symbolic links`` (a link to itself);
- ``the path holds a NUL character`` (no file system accepts one);
- ``permission denied``, ``the path is too long``, or the system's words.

:func:`file_problem` and :func:`folder_problem` return the reason (``None``
when the path is fine); each caller raises its own error with it
(:class:`~twolink_pin.exceptions.ScenarioError`,
:class:`~twolink_pin.exceptions.UrdfError`,
:class:`~twolink_pin.exceptions.TrajectoryFileError`). :func:`resolved` makes a
path absolute without failing on a symbolic-link loop or a NUL character.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

#: Missing-path reasons (a caller may word "no such file" its own way).
NO_SUCH_FILE: str = "no such file"
NO_SUCH_FOLDER: str = "no such folder"

_KINDS: tuple[tuple[object, str], ...] = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device (like /dev/null)"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (a named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _stat(path: str | os.PathLike) -> tuple[os.stat_result | None, str | None]:
    """``(stat, None)`` of the file ``path`` leads to, or ``(None, reason)``."""
    text = os.fspath(path)
    if isinstance(text, bytes) or "\x00" in text:
        return None, "the path holds a NUL character"
    try:
        return os.stat(text), None
    except OSError as error:
        if error.errno == errno.ELOOP:
            return None, "it is a loop of symbolic links"
        if error.errno in (errno.ENOENT, errno.ENOTDIR):
            return None, ""
        if error.errno == errno.EACCES:
            return None, "permission denied"
        if error.errno == errno.ENAMETOOLONG:
            return None, "the path is too long"
        return None, f"cannot read it ({error.strerror or error})"
    except ValueError:  # pragma: no cover - other unrepresentable paths
        return None, "the path cannot be represented on this system"


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):  # type: ignore[operator]
            return name
    return "not a regular file"  # pragma: no cover - every kind is listed


def file_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be read as a regular file, or ``None`` when it can.

    Symbolic links are followed (a link to a file is that file).
    """
    info, reason = _stat(path)
    if info is None:
        return reason or NO_SUCH_FILE
    if stat.S_ISREG(info.st_mode):
        return None
    return f"it is {_kind(info.st_mode)}, not a file"


def folder_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` is not a folder, or ``None`` when it is one."""
    info, reason = _stat(path)
    if info is None:
        return reason or NO_SUCH_FOLDER
    if stat.S_ISDIR(info.st_mode):
        return None
    kind = "a file" if stat.S_ISREG(info.st_mode) else _kind(info.st_mode)
    return f"it is {kind}, not a folder"


def resolved(path: str | os.PathLike) -> Path:
    """``path`` made absolute, its symbolic links followed as far as they go.

    Unlike :meth:`pathlib.Path.resolve` it raises nothing: a loop of links is
    left as it is (:func:`file_problem` names it), a path with a NUL character
    is only made absolute.
    """
    text = os.fspath(path)
    if "\x00" in text:
        return Path(os.path.abspath(text))
    return Path(os.path.realpath(text))


__all__ = ["NO_SUCH_FILE", "NO_SUCH_FOLDER", "file_problem", "folder_problem", "resolved"]
