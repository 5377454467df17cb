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


#: What the package does: the description of ``twolink-pin --help``.
DESCRIPTION = (
    "Computed-torque control of robot arms with Pinocchio: the paper's analytic MPC, LQ and "
    "PD, a constrained receding-horizon MPC under torque limits (QP), PID, LQI and an "
    "adaptive law; scenarios compared side by side, sweeps and Meshcat replays."
)

#: Every subcommand, in the order of ``twolink-pin --help``: its module (which
#: defines ``add_<name>(sub)``) and its one-line help.
COMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": (
        "reproduce",
        "reproduce Tables 1 and 2 of Guechi et al. (and, with --out, Figures 3-7)",
    ),
    "simulate": ("simulate", "simulate one closed-loop run and print its metrics"),
    "replay": (
        "replay",
        "replay saved trajectories in Meshcat (self-contained HTML or a live server)",
    ),
    "urdf": ("urdf", "write a two-link URDF with other masses and lengths"),
    "compare": (
        "compare",
        "run every controller of a scenario file and print their metrics side by side",
    ),
    "min-time": (
        "min_time",
        "the shortest rest-to-rest maneuver under torque limits (an upper bound on it)",
    ),
    "sweep": (
        "sweep",
        "run every variant of a scenario over a grid of parameters (parallel, resumable)",
    ),
}


def command_help(name: str) -> str:
    """The one-line help of subcommand ``name`` (its parser and ``twolink-pin --help``)."""
    return COMMANDS[name][1]


def build_parser(command: str | None = None):
    """The argument parser with all subcommands.

    With ``command``, only that subcommand gets its arguments (and imports the
    module that defines them); the others are listed by name and help line, so
    that ``twolink-pin --help`` and one command's start-up import no other
    command's parser.
    """
    from importlib import import_module

    from ._args import ArgumentParser

    parser = ArgumentParser(prog="twolink-pin", description=DESCRIPTION)
    parser.add_argument("--version", action=_version_action(), help="show the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    for name, (module, text) in COMMANDS.items():
        if command is None or name == command:
            add = getattr(import_module(f"{__name__}.{module}"), f"add_{module}")
            add(sub)
        else:
            sub.add_parser(name, help=text, add_help=False)
    return parser


#: :func:`build_parser` as :func:`_parser` calls it (with one argument).
_build_parser = build_parser
#: The parser that :func:`_parser` built last: ``{"key": ..., "parser": ...}``.
_PARSERS: dict = {}
#: The registry of controller kinds (its flags are ``simulate``'s).
_REGISTRY = "twolink_pin.studies.controller_specs"


def command_of(argv: Sequence[str]) -> str | None:
    """The subcommand that ``argv`` names (its first argument that is no option), or ``None``.

    The top-level parser's only options (``--version``, ``--help``) take no value,
    so argparse takes the same word for the subcommand.
    """
    for i, word in enumerate(argv):
        if word == "--":
            return argv[i + 1] if i + 1 < len(argv) else None
        if not word.startswith("-"):
            return word
    return None


def _registry_key() -> tuple | None:
    """The registered controller kinds, if the registry is loaded (else no parser read it)."""
    registry = sys.modules.get(_REGISTRY)
    return None if registry is None else tuple(registry.CONTROLLER_KINDS.items())


def _parser(argv: Sequence[str] | None = None):
    """The parser of :func:`build_parser` for the subcommand of ``argv``, built again
    only for another subcommand or when the registry of controller kinds changed
    (~20 ms; a program that calls :func:`main` many times, the test suite, builds it
    once). A word that names no subcommand gets every subcommand listed by name: the
    error then names the choices."""
    command = command_of(sys.argv[1:] if argv is None else argv)
    if command not in COMMANDS:
        command = ""
    key = (command, _registry_key())
    if _PARSERS.get("key") != key:
        parser = _build_parser(command)
        _PARSERS.update(key=(command, _registry_key()), parser=parser)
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


def _run(argv: Sequence[str] | None) -> int:
    # A signal during these imports is held until they are done: numpy and
    # other C extensions turn an exception raised inside them into ImportError.
    with interrupts.deferred():
        import re

        from twolink_pin.controllers import ControllerError

        from ..exceptions import TwoLinkPinError
        from ._args import UsageError

        parser = _parser(argv)
    try:
        args = parser.parse_args(argv)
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
    """Entry point of the console script; returns the exit status.

    Run as the program (``argv`` is ``None``: the command line's own arguments),
    it ends by moving every object still alive out of the cyclic garbage
    collector's reach (``gc.freeze``): the interpreter's exit then does not walk
    the heap of numpy, Pinocchio and the package (two full collections, ~30 M
    instructions of a bare ``import pinocchio``'s 670 M) to find garbage that the
    process is about to drop anyway. Called with an argument list (a program or
    a test that runs many commands), nothing is frozen.
    """
    try:
        return _main(argv)
    finally:
        if argv is None:
            import gc

            gc.freeze()


def _main(argv: Sequence[str] | None) -> int:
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
