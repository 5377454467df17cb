"""The ``twolink-pin`` command line.

Every user mistake (bad number, missing file, diverging closed loop) ends as
one line on stderr, ``twolink-pin: error: ...``, and exit status 2, with no
traceback and no partial output file. Ctrl-C, SIGTERM and SIGHUP at any moment
(imports included) end with ``twolink-pin: interrupted`` and exit status
``128 + signum`` (130 for Ctrl-C); a standard output that cannot be written
(``> /dev/full``) with one line and exit status 1; a closed pipe
(``| head``) silently.

Only :mod:`twolink_pin.interrupts` is imported with this module: the signal
handlers are in place before numpy, scipy or Pinocchio are loaded.
"""

from __future__ import annotations

import sys

from .. import interrupts

TYPE_CHECKING = False
if TYPE_CHECKING:
    from collections.abc import Sequence

#: Exit status of user errors.
EXIT_USAGE = 2
#: Exit status when standard output cannot be written.
EXIT_STDOUT = 1
#: Prefix of every error line.
ERROR_PREFIX = "twolink-pin: error: "
#: argparse's own prefix, ``twolink-pin simulate: error: `` (one prefix is kept).
_PARSER_PREFIX = r"^twolink-pin(?: [\w-]+)*: error: "
#: Imports that catch BaseException (trimesh, through pinocchio.visualize and
#: yourdfpy): loaded with signals held, so that a Ctrl-C there is not lost.
SWALLOWING_IMPORTS = ("pinocchio.visualize", "yourdfpy")


def build_parser():
    """The argument parser with all subcommands."""
    from ._args import ArgumentParser
    from .reproduce import add_reproduce
    from .simulate import add_simulate

    parser = ArgumentParser(
        prog="twolink-pin",
        description="Computed-torque control (analytic MPC, LQ, PD) of robot arms with Pinocchio.",
    )
    parser.add_argument("--version", action=_version_action(), help="show the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    add_reproduce(sub)
    add_simulate(sub)
    _add_optional_commands(sub)
    return parser


_PARSERS: dict = {}


def _parser():
    """The parser of :func:`build_parser`, built again only when the registry of
    controller kinds changed (~20 ms; a program that calls :func:`main` many times,
    the test suite, builds it once)."""
    from ..studies.controller_specs import CONTROLLER_KINDS

    key = (build_parser, tuple(CONTROLLER_KINDS.items()))
    if _PARSERS.get("key") != key:
        _PARSERS.update(key=key, parser=build_parser())
    return _PARSERS["parser"]


def _version_action():
    """``--version``: the installed release, read only when asked.

    ``importlib.metadata`` (and the email parser it loads) costs 20-30 ms of
    every command's start-up; only ``--version`` needs it.
    """
    import argparse

    class Version(argparse.Action):
        def __init__(self, option_strings, dest, **kwargs) -> None:
            kwargs.update(nargs=0, default=argparse.SUPPRESS)
            super().__init__(option_strings, argparse.SUPPRESS, **kwargs)

        def __call__(self, parser, namespace, values, option_string=None) -> None:
            from importlib.metadata import PackageNotFoundError, version

            try:
                release = version("twolink-pin")
            except PackageNotFoundError:  # pragma: no cover - run from a source tree
                release = "unknown"
            print(f"twolink-pin {release}")
            parser.exit()

    return Version


def _add_optional_commands(sub) -> None:
    """Commands that live in modules of their own (their heavy imports wait for their run)."""
    from .compare import add_compare
    from .min_time import add_min_time
    from .replay import add_replay
    from .sweep import add_sweep
    from .urdf import add_urdf

    for add in (add_replay, add_urdf, add_compare, add_min_time, add_sweep):
        add(sub)


class StdoutError(Exception):
    """Standard output cannot be written (disk full, I/O error); not a closed pipe."""

    def __init__(self, error: OSError) -> None:
        self.error = error
        super().__init__(error.strerror or str(error))


class _ClosedStdout:
    """What stands for a standard output that was closed before the start (``>&-``):
    Python then has no ``sys.stdout`` at all; writing to it is an error like any other."""

    def write(self, text: str) -> int:
        import errno

        raise OSError(errno.EBADF, "standard output is closed")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


class _GuardedStdout:
    """``sys.stdout`` whose write errors (other than a closed pipe) raise :class:`StdoutError`."""

    def __init__(self, stream) -> None:
        self._stream = _ClosedStdout() if stream is None else stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as error:
            raise StdoutError(error) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as error:
            raise StdoutError(error) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def say_wrote(paths, folder=None, detail: str = "") -> None:
    """Tell on stderr what a command wrote: the one convention of every command.

    ``twolink-pin: wrote PATH`` for each file, or ``twolink-pin: wrote N files
    to FOLDER`` when ``folder`` is given; ``detail`` is appended in parentheses.
    Called once every file is in place (after :func:`twolink_pin.outputs.write_outputs`).
    """
    suffix = f" ({detail})" if detail else ""
    if folder is not None:
        _say(f"twolink-pin: wrote {len(paths)} files to {folder}{suffix}")
        return
    for path in paths:
        _say(f"twolink-pin: wrote {path}{suffix}")


def _say(line: str) -> None:
    """One line on stderr (ignored if stderr itself cannot be written or is closed).

    The line goes through :func:`twolink_pin.messages.printable`, the one formatter of
    user text in messages: whatever a path, a key or an argument holds, it is one line
    and no escape sequence reaches the terminal.
    """
    from ..messages import printable

    if sys.stderr is None:  # `2>&-`: print(file=None) would write to stdout
        return
    try:
        print(printable(line), file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _silence_stdout(stream) -> None:
    """Point the real stdout at /dev/null so that the flush at exit cannot fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # capsys and other in-memory streams
        pass


def _reserve_stdout_descriptor() -> None:
    """With descriptor 1 closed (``>&-``), hold it with /dev/null: a file the command
    opens must not become descriptor 1, where C libraries print."""
    import os

    try:
        os.fstat(1)
    except OSError:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            if devnull != 1:
                os.dup2(devnull, 1)
                os.close(devnull)
        except OSError:  # pragma: no cover - no /dev/null
            pass


def _swallowing_imports_needed(args) -> bool:
    """Whether the command will import a library that catches BaseException."""
    return args.command in ("replay", "urdf", "compare") or any(
        getattr(args, name, None) is not None for name in ("html", "out", "urdf")
    )


def _run(argv: Sequence[str] | None) -> int:
    # A signal during these imports is held until they are done: numpy and
    # other C extensions turn an exception raised inside them into ImportError.
    with interrupts.deferred():
        import re

        from twolink_pin.controllers import ControllerError

        from ..exceptions import TwoLinkPinError
        from ._args import UsageError

        parser = _parser()
    try:
        args = parser.parse_args(argv)
        if _swallowing_imports_needed(args):
            interrupts.import_deferred(*SWALLOWING_IMPORTS)
        status = int(args.run(args) or 0)
        interrupts.check()  # an interrupt that a library swallowed
        sys.stdout.flush()
        return status
    except UsageError as error:
        interrupts.check()
        _say(ERROR_PREFIX + re.sub(_PARSER_PREFIX, "", str(error)))
        return EXIT_USAGE
    except (TwoLinkPinError, ControllerError) as error:
        interrupts.check()  # an error caused by an interrupt is an interrupt
        _say(f"{ERROR_PREFIX}{error}")
        return EXIT_USAGE
    except OSError as error:
        if error.filename is None or isinstance(error, BrokenPipeError):
            raise
        # A path the user named that the system refuses (a name too long, a
        # permission) where no check of the package saw it first: still one line.
        interrupts.check()
        _say(f"{ERROR_PREFIX}{error.filename}: {error.strerror or error}")
        return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    real_stdout = sys.stdout
    if real_stdout is None:
        _reserve_stdout_descriptor()
    with interrupts.stop_signals_raise():
        sys.stdout = _GuardedStdout(real_stdout)
        try:
            return _run(argv)
        except KeyboardInterrupt as error:
            _say("twolink-pin: interrupted")
            return getattr(error, "exit_status", 130)
        except StdoutError as error:
            _silence_stdout(real_stdout)
            _say(f"{ERROR_PREFIX}cannot write to standard output ({error})")
            return EXIT_STDOUT
        except BrokenPipeError:  # e.g. `twolink-pin reproduce | head`
            _silence_stdout(real_stdout)
            return 0
        except Exception:
            signum = interrupts.pending()
            if signum is None:
                raise
            # What a signal turned into (an ImportError raised by a C extension
            # around it, for one): report the signal.
            _say("twolink-pin: interrupted")
            return 128 + signum
        finally:
            sys.stdout = real_stdout


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
