"""C compiled at run time for a fast path: built once per source text, cached on disk.

:func:`load` compiles a C source into a shared library with the system's C
compiler (``$CC``, else ``cc``), keeps it in a cache folder, and loads it with
:mod:`ctypes`. A library ``KEY.so`` is kept beside ``KEY.txt``, the flags and the
source it was built from (``KEY``: a checksum of both); it is loaded only where that source
equals the one asked for, character for character, so a second process or run
with the same source loads it without compiling, and a checksum that two
sources share costs a rebuild, never a wrong library. Files are written under
temporary names and renamed into place, so that processes that build the same
library at once never read a half-written one.

Where no compiler is found, or it fails, :func:`load` returns ``None`` (once per
source and process: a failed build is not retried) and the caller takes its
plain path; nothing is printed. The flags keep IEEE arithmetic as written
(``-O2``, no ``-ffast-math``, no contraction of a product and a sum into a
fused multiply-add; ``-fno-math-errno`` only lets the compiler take a sine and
a cosine of one angle in one call), so a library computes the same numbers on
every machine where it builds.

Loading a cached library imports nothing beyond :mod:`zlib` (the command line's
start-up); a build starts the compiler with ``os.posix_spawnp`` and waits for it
with ``os.waitpid`` (at most :data:`BUILD_TIMEOUT` seconds; a stop signal kills it).

``TWOLINK_PIN_NATIVE=0`` in the environment turns compiled code off (every
caller then takes its Python path), as ``TWOLINK_PIN_FAST_PATHS=0`` does with
every other fast path too.

The cache folder is ``$TWOLINK_PIN_CACHE`` when set, else
``$XDG_CACHE_HOME/twolink-pin`` (``~/.cache/twolink-pin``), with a subfolder
``native``; where it cannot be written, a folder of the system's temporary
directory is used.
"""

from __future__ import annotations

import ctypes
import itertools
import os
import time
from pathlib import Path

#: The environment variable that turns compiled code off (``0``, ``false``, ``no``, ``off``).
ENVIRONMENT_VARIABLE: str = "TWOLINK_PIN_NATIVE"
#: The environment variable naming the cache folder.
CACHE_ENVIRONMENT_VARIABLE: str = "TWOLINK_PIN_CACHE"
#: The compiler's flags: optimised, position-independent, a shared library, IEEE
#: arithmetic as written (no fused multiply-add), no errno from math functions.
FLAGS: tuple[str, ...] = (
    "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno",
)  # fmt: skip
#: Seconds a build may take before it is taken as failed.
BUILD_TIMEOUT: float = 120.0

_OFF_WORDS = frozenset({"0", "false", "no", "off"})
_loaded: dict[str, ctypes.CDLL | None] = {}  # by source: None for a failed build
_names = itertools.count()  # temporary names of this process


def enabled() -> bool:
    """False where ``TWOLINK_PIN_NATIVE`` turns compiled code off."""
    return os.environ.get(ENVIRONMENT_VARIABLE, "1").strip().lower() not in _OFF_WORDS


def cache_folder() -> Path:
    """Where compiled libraries are kept (the module docstring)."""
    root = os.environ.get(CACHE_ENVIRONMENT_VARIABLE)
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
        root = os.path.join(base, "twolink-pin")
    return Path(root) / "native"


def compiler() -> str | None:
    """The C compiler's path (``$CC``, else ``cc`` on ``PATH``), or ``None`` when there is none."""
    name = os.environ.get("CC") or "cc"
    if os.sep in name:
        return name if os.access(name, os.X_OK) and os.path.isfile(name) else None
    for folder in os.environ.get("PATH", os.defpath).split(os.pathsep):
        path = os.path.join(folder or ".", name)
        if os.access(path, os.X_OK) and os.path.isfile(path):
            return path
    return None


def load(source: str) -> ctypes.CDLL | None:
    """The library built from ``source`` (C), or ``None`` when it cannot be built here."""
    if not enabled():
        return None
    if source in _loaded:
        return _loaded[source]
    import zlib

    text = "\0".join((*FLAGS, source))
    key = f"{zlib.crc32(text.encode()):08x}{zlib.adler32(text.encode()):08x}{len(text):x}"
    library = None
    spare = Path(os.environ.get("TMPDIR") or "/tmp") / f"twolink-pin-{os.getuid()}" / "native"
    for folder in (cache_folder(), spare):
        so_file, made_of = folder / f"{key}.so", folder / f"{key}.txt"
        try:
            if not (so_file.is_file() and _reads(made_of) == text):
                cc = compiler()
                if cc is None or not hasattr(os, "posix_spawnp"):
                    break
                _build(cc, text, source, folder, so_file, made_of)
            library = ctypes.CDLL(str(so_file))
            break
        except OSError:
            continue
    _loaded[source] = library
    return library


def _reads(path: Path) -> str | None:
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError):
        return None


def _build(cc: str, text: str, source: str, folder: Path, so_file: Path, made_of: Path) -> None:
    """Compile ``source`` into ``so_file`` and keep ``text`` (flags and source) as ``made_of``.

    Raises:
        OSError: the folder cannot be written, or the compiler failed or timed out.
    """
    folder.mkdir(parents=True, exist_ok=True)
    work = folder / f".build-{os.getpid()}-{next(_names)}"
    work.mkdir()
    built, kept = work / "kernel.so", work / "kernel.txt"
    code = work / "kernel.c"
    try:
        code.write_text(source)
        _run([cc, *FLAGS, "-o", str(built), str(code), "-lm"])
        kept.write_text(text)
        os.replace(built, so_file)  # the library first: its source marks it complete
        os.replace(kept, made_of)
    finally:
        for path in (built, kept, code):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        work.rmdir()


def _run(argv: list[str]) -> None:
    """Run the compiler, its output discarded; OSError unless it exits with status 0."""
    quiet = [(os.POSIX_SPAWN_OPEN, fd, os.devnull, os.O_RDWR, 0) for fd in (0, 1, 2)]
    pid = os.posix_spawnp(argv[0], argv, os.environ, file_actions=quiet)
    deadline = time.monotonic() + BUILD_TIMEOUT
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                raise OSError(f"{argv[0]} took more than {BUILD_TIMEOUT:g} s")
            time.sleep(0.005)
        pid = 0
    finally:
        if pid:  # timed out, or a stop signal while waiting
            os.kill(pid, 9)
            os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise OSError(f"{argv[0]} failed")


__all__ = [
    "BUILD_TIMEOUT",
    "CACHE_ENVIRONMENT_VARIABLE",
    "ENVIRONMENT_VARIABLE",
    "FLAGS",
    "cache_folder",
    "compiler",
    "enabled",
    "load",
]
