"""The one writer of every command's output files: all of them, or none.

Every file a command writes goes through :func:`write_outputs`:

1. each target is checked (not a folder, FIFO, device or socket; not one of the
   command's inputs; its folder exists), and a symlink is followed to the file
   it points to, which is the one written;
2. every file is written to a temporary file beside its target,
   ``.NAME.twolink-pin-PID-TOKEN.tmp``, and flushed to disk (``fsync``);
3. every target that already exists gets a backup, a hard link
   ``.NAME.twolink-pin-PID-TOKEN.bak`` to the same bytes (a copy where the file
   system has no hard links);
4. only then is each temporary renamed onto its target;
5. the backups are removed.

If anything fails, or SIGINT, SIGTERM or SIGHUP arrives, before the last step,
every temporary is removed and every target that existed is renamed back from
its backup: each file that existed before the run is byte for byte (and mode
for mode) what it was, and no new file is left. An existing file keeps its mode
(a new one gets ``0o666 & ~umask``). Temporaries and backups of a process that no
longer runs (killed with SIGKILL) are recognised by their pattern and removed by
the next write into the same folder.

:func:`check_output_path` and :func:`prepare_output_dir` are the early checks a
command makes before any work, so that a bad path costs no simulation.
"""

from __future__ import annotations

import errno
import os
import re
import signal
import stat
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

from .exceptions import OutputPathError
from .interrupts import STOP_SIGNALS, Interrupted

__all__ = [
    "Interrupted",
    "check_output_path",
    "prepare_output_dir",
    "remove_stale_temporaries",
    "write_outputs",
]

#: Marker in the names of our temporaries and backups.
TEMP_MARK = "twolink-pin"
#: ``.NAME.twolink-pin-PID-TOKEN.tmp`` / ``.bak``: what :func:`remove_stale_temporaries` removes.
TEMP_PATTERN = re.compile(rf"^\..*\.{TEMP_MARK}-(?P<pid>\d+)-[0-9a-f]+\.(tmp|bak)$")
#: Signals that abort a write (and are re-raised once the files are restored).
ABORT_SIGNALS = STOP_SIGNALS
_CHUNK = 1 << 20
_KINDS = {
    stat.S_ISDIR: "a folder",
    stat.S_ISFIFO: "a named pipe (FIFO)",
    stat.S_ISCHR: "a character device",
    stat.S_ISBLK: "a block device",
    stat.S_ISSOCK: "a socket",
}


# ------------------------------------------------------------------ checks
def _kind(mode: int) -> str | None:
    """What a non-regular file is ("a FIFO"...), or None for a regular file."""
    for test, name in _KINDS.items():
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _same_file(a: Path, b: Path) -> bool:
    """Same path once symlinks are resolved, or the same inode (hard links)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _real_target(path: Path, inputs: Sequence[Path], what: str | None) -> Path:
    """The file that writing ``path`` changes (through symlinks), checked.

    Raises:
        OutputPathError: ``path`` is a folder or not a regular file, its folder
            is missing, or it is one of ``inputs``.
    """
    path = Path(path)
    subject, prefix = (what, f"{what}: ") if what else ("it", "")
    real = Path(os.path.realpath(path))
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as error:
        raise OutputPathError(path, f"{prefix}{error.strerror or error}") from None
    if mode is not None:
        kind = _kind(mode)
        if kind is not None:
            raise OutputPathError(path, f"{subject} is {kind}, not a regular file")
    folder = _folder(real)
    if not folder.is_dir():
        raise OutputPathError(path, f"{prefix}folder {_folder(path)} does not exist")
    for source in inputs:
        if _same_file(path, Path(source)):
            raise OutputPathError(
                path, f"{subject} is also an input of this command ({source}); choose another file"
            )
    return real


def _probe(folder: Path, path: Path, what: str) -> None:
    """Create and remove a temporary in ``folder``: it is writable (else blame ``path``)."""
    try:
        fd, tmp = _create_temp(folder, "probe", "tmp")
    except OSError as error:
        reason = f"{what}: folder {folder} is not writable ({error.strerror or error})"
        raise OutputPathError(path, reason) from None
    os.close(fd)
    _unlink(tmp)


def check_output_path(
    path: str | Path,
    *,
    suffixes: tuple[str, ...],
    inputs: Sequence[str | Path] = (),
    what: str = "--out",
) -> Path:
    """Check, before any work, that ``path`` can be written as an output file.

    Args:
        path: the output file as the user gave it.
        suffixes: accepted suffixes, lower case with the dot (``(".html",)``);
            empty: any.
        inputs: the command's input files; ``path`` must be none of them (same
            path through symlinks, or the same file through hard links).
        what: the flag the path came from, for messages (``"--html"``).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputPathError: wrong suffix, a folder, a FIFO/device/socket, one of
            the inputs, a missing or unwritable folder (the message names ``what``).
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        got = f"its suffix is '{path.suffix}'" if path.suffix else "it has no suffix"
        raise OutputPathError(path, f"{what} must end in {' or '.join(suffixes)} ({got})")
    real = _real_target(path, [Path(p) for p in inputs], what)
    _probe(_folder(real), path, what)
    return path


def prepare_output_dir(path: str | Path, *, what: str = "--out") -> Path:
    """Create the folder ``path`` if needed and check that files can be written in it.

    Raises:
        OutputPathError: it exists and is not a folder, cannot be created, or
            is not writable.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(path, f"{what} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputPathError(path, f"{what}: {error.strerror or error}") from None
    _probe(path, path, what)
    return path


# --------------------------------------------------------- stale temporaries
def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove our temporaries and backups left in ``folder`` by dead processes.

    A name matching :data:`TEMP_PATTERN` whose process id no longer runs was
    left by a killed run (SIGKILL, power loss). A backup is always a redundant
    copy (the target keeps its old or its new bytes throughout a write), so both
    kinds can go. Errors are ignored: this is housekeeping.

    Returns:
        The paths removed.
    """
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        match = TEMP_PATTERN.match(name)
        if match is None or _alive(int(match.group("pid"))):
            continue
        candidate = Path(folder, name)
        try:
            if stat.S_ISREG(os.lstat(candidate).st_mode):
                os.unlink(candidate)
                removed.append(candidate)
        except OSError:
            pass
    return removed


# ------------------------------------------------------------------ signals
class _SignalGuard:
    """Records SIGINT/SIGTERM/SIGHUP during a write instead of raising at once.

    The writer polls :meth:`check` at safe points; cleaning up is therefore
    never itself interrupted. Outside the main thread it does nothing.
    """

    def __init__(self) -> None:
        self.pending: int | None = None
        self._previous: dict[int, object] = {}

    def _handler(self, signum, frame) -> None:
        if self.pending is None:
            self.pending = signum

    def __enter__(self) -> _SignalGuard:
        import threading  # only where a file is written (start-up of the CLI)

        if threading.current_thread() is threading.main_thread():
            for signum in ABORT_SIGNALS:
                previous = signal.getsignal(signum)
                if previous in (signal.SIG_IGN, None):
                    continue  # ignored (nohup, background job): stays ignored
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def check(self) -> None:
        """Raise :class:`Interrupted` if one of the signals arrived."""
        if self.pending is not None:
            raise Interrupted(self.pending)

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)  # type: ignore[arg-type]
        late = self.pending
        if late is not None and not isinstance(exc[1], Interrupted):
            # It came after the last check (the files are written) or with
            # another error: deliver it to whatever handled it before.
            signal.raise_signal(late)


# ------------------------------------------------------------------ writing
def _create_temp(folder: Path, name: str, kind: str) -> tuple[int, str]:
    import secrets  # loads OpenSSL (~10 ms): only when a file is written

    token = secrets.token_hex(4)
    tmp = os.path.join(folder, f".{name[:160]}.{TEMP_MARK}-{os.getpid()}-{token}.{kind}")
    return os.open(
        tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o600
    ), tmp


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_all(fd: int, data: bytes, guard: _SignalGuard) -> None:
    view = memoryview(data)
    while view:
        guard.check()
        written = os.write(fd, view[:_CHUNK])
        view = view[written:]
    os.fsync(fd)


def _backup(target: Path, guard: _SignalGuard) -> str:
    """A second name for the old bytes of ``target`` (hard link, else a copy)."""
    import secrets

    while True:
        token = secrets.token_hex(4)
        backup = os.path.join(
            _folder(target), f".{target.name[:160]}.{TEMP_MARK}-{os.getpid()}-{token}.bak"
        )
        try:
            os.link(target, backup, follow_symlinks=False)
            return backup
        except FileExistsError:
            continue
        except OSError as error:
            if error.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EMLINK, errno.ENOSYS):
                raise
        fd, backup = _create_temp(_folder(target), target.name, "bak")
        import shutil  # only for a copy (start-up of the CLI)

        try:
            with open(target, "rb") as src, os.fdopen(fd, "wb") as dst:
                shutil.copyfileobj(src, dst)
                guard.check()
                dst.flush()
                os.fsync(dst.fileno())
            shutil.copystat(target, backup)
        except BaseException:
            _unlink(backup)
            raise
        return backup


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def _transaction(targets: list[Path]) -> Iterator[tuple[dict, dict, list]]:
    """Temporaries, backups and renamed targets, undone on any exception."""
    temps: dict[Path, str] = {}
    backups: dict[Path, str] = {}
    renamed: list[Path] = []
    try:
        yield temps, backups, renamed
    except BaseException as failure:
        lost = []
        for target in reversed(renamed):
            try:
                if target in backups:
                    backup = backups.pop(target)
                    os.rename(backup, target)
                    _unlink(backup)  # rename does nothing when both names are one file
                else:
                    _unlink(str(target))
            except OSError:
                lost.append(target)
        for path in list(temps.values()) + [b for t, b in backups.items() if t not in lost]:
            _unlink(path)
        if lost:
            kept = ", ".join(f"{t} (old bytes kept in {backups[t]})" for t in lost if t in backups)
            raise OutputPathError(
                lost[0], f"could not restore it after: {failure}; {kept}"
            ) from failure
        raise
    else:
        for backup in backups.values():
            _unlink(backup)


def write_outputs(
    files: Mapping[str | Path, bytes], *, inputs: Sequence[str | Path] = ()
) -> list[Path]:
    """Write every file of ``files`` (``{path: bytes}``), or none of them.

    See the module docstring for the steps. A symlink is written through to the
    file it points to; an existing file keeps its mode.

    Args:
        files: the outputs, made in memory beforehand.
        inputs: the command's input files; none of them may be overwritten.

    Returns:
        The paths of ``files``, in their order, as given.

    Raises:
        OutputPathError: a target cannot be written (folder, FIFO, device,
            socket, one of the inputs, twice the same file, missing folder,
            disk full, permission...). Every file is then as it was.
        Interrupted: SIGINT, SIGTERM or SIGHUP arrived during the write. Every
            file is then as it was.
    """
    paths = [Path(p) for p in files]
    inputs = [Path(p) for p in inputs]
    targets = [_real_target(p, inputs, None) for p in paths]
    seen: dict[Path, Path] = {}
    for path, target in zip(paths, targets):
        if target in seen:
            raise OutputPathError(path, f"the same file as {seen[target]}, written twice")
        seen[target] = path
    for folder in dict.fromkeys(_folder(t) for t in targets):
        remove_stale_temporaries(folder)
    new_mode = 0o666 & ~_umask()
    with _SignalGuard() as guard, _transaction(targets) as (temps, backups, renamed):
        current = paths[0] if paths else None
        try:
            for path, target, data in zip(paths, targets, files.values()):
                current = path
                guard.check()
                fd, temps[target] = _create_temp(_folder(target), target.name, "tmp")
                try:
                    try:
                        old = os.stat(target)
                    except FileNotFoundError:
                        old = None
                    os.fchmod(fd, stat.S_IMODE(old.st_mode) if old else new_mode)
                    if old is not None and os.geteuid() == 0:
                        _try(os.fchown, fd, old.st_uid, old.st_gid)
                    _write_all(fd, bytes(data), guard)
                finally:
                    os.close(fd)
            for path, target in zip(paths, targets):
                current = path
                guard.check()
                if target.exists():
                    backups[target] = _backup(target, guard)
            guard.check()
            for path, target in zip(paths, targets):
                current = path
                renamed.append(target)  # first: undone even if the rename is cut short
                os.replace(temps[target], target)
                del temps[target]
            for folder in dict.fromkeys(_folder(t) for t in targets):
                _fsync_folder(folder)
            guard.check()  # the last moment a signal undoes the write
        except OSError as error:
            raise OutputPathError(current, error.strerror or str(error)) from error
    return paths


def _try(function, *args) -> None:
    try:
        function(*args)
    except OSError:
        pass
