"""C compiled at run time for a fast path: built once per source text, cached on disk.

:func:`load` compiles a C source into a shared library with the system's C
compiler (``$CC``, else ``cc``), keeps it in a cache folder under the SHA-256 of
the source and the flags, and loads it with :mod:`ctypes`. A second process, or
a second run, with the same source loads the cached file without compiling.
The file is written under a temporary name and renamed into place, so that
processes that build the same library at once never read a half-written one.

Where no compiler is found, or it fails, :func:`load` returns ``None`` (once per
source and process: a failed build is not retried) and the caller takes its
plain path; nothing is printed. The flags keep IEEE arithmetic as written
(``-O2``, no ``-ffast-math``, no contraction of a product and a sum into a
fused multiply-add), so a library computes the same numbers on every machine
where it builds.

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
import os
from pathlib import Path

#: The environment variable that turns compiled code off (``0``, ``false``, ``no``, ``off``).
ENVIRONMENT_VARIABLE: str = "TWOLINK_PIN_NATIVE"
#: The environment variable naming the cache folder.
CACHE_ENVIRONMENT_VARIABLE: str = "TWOLINK_PIN_CACHE"
#: The compiler's flags: optimised, position-independent, a shared library, IEEE
#: arithmetic as written (no fused multiply-add).
FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
#: Seconds a build may take before it is taken as failed.
BUILD_TIMEOUT: float = 120.0

_OFF_WORDS = frozenset({"0", "false", "no", "off"})
_loaded: dict[str, ctypes.CDLL | None] = {}  # by the source's key: None for a failed build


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
    """The C compiler's path (``$CC``, else ``cc``), or ``None`` when there is none."""
    import shutil

    name = os.environ.get("CC") or "cc"
    return shutil.which(name)


def load(source: str) -> ctypes.CDLL | None:
    """The library built from ``source`` (C), or ``None`` when it cannot be built here."""
    if not enabled():
        return None
    import hashlib
    import subprocess
    import tempfile

    cc = compiler()
    key = hashlib.sha256("\0".join((source, str(cc), *FLAGS)).encode()).hexdigest()[:24]
    if key in _loaded:
        return _loaded[key]
    library = None
    if cc is not None:
        for folder in (cache_folder(), Path(tempfile.gettempdir()) / f"twolink-pin-{os.getuid()}"):
            path = folder / f"{key}.so"
            try:
                if not path.is_file():
                    _build(cc, source, folder, path)
                library = ctypes.CDLL(str(path))
                break
            except (OSError, subprocess.SubprocessError):
                continue
    _loaded[key] = library
    return library


def _build(cc: str, source: str, folder: Path, path: Path) -> None:
    import subprocess
    import tempfile

    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as work:
        c_file = Path(work) / "kernel.c"
        c_file.write_text(source)
        built = Path(work) / "kernel.so"
        subprocess.run(
            [cc, *FLAGS, "-o", str(built), str(c_file), "-lm"],
            check=True, capture_output=True, timeout=BUILD_TIMEOUT, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        os.replace(built, path)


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
