"""The ``twolink-pin`` command line.

Every user mistake (bad number, missing file, diverging closed loop) ends as
one line on stderr, ``twolink-pin: error: ...``, and exit status 2, with no
traceback and no partial output file.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from controllers import ControllerError

from ..exceptions import TwoLinkPinError
from ._args import ArgumentParser, UsageError
from .reproduce import add_reproduce
from .simulate import add_simulate

#: Exit status of user errors.
EXIT_USAGE = 2


def build_parser() -> ArgumentParser:
    """The argument parser with all subcommands."""
    parser = ArgumentParser(
        prog="twolink-pin",
        description="Computed-torque control (analytic MPC, LQ, PD) of robot arms with Pinocchio.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    add_reproduce(sub)
    add_simulate(sub)
    from .compare import add_compare

    add_compare(sub)
    _add_optional_commands(sub)
    return parser


def _add_optional_commands(sub) -> None:
    """Commands that live in modules of their own (replay, urdf)."""
    try:
        from .replay import add_replay
    except ImportError:  # pragma: no cover - module not present
        add_replay = None
    if add_replay is not None:
        add_replay(sub)
    try:
        from .urdf import add_urdf
    except ImportError:  # pragma: no cover - module not present
        add_urdf = None
    if add_urdf is not None:
        add_urdf(sub)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.run(args) or 0)
    except UsageError as error:
        text = str(error)
        prefix = "" if text.startswith("twolink-pin") else "twolink-pin: error: "
        print(f"{prefix}{text}", file=sys.stderr)
        return EXIT_USAGE
    except (TwoLinkPinError, ControllerError) as error:
        print(f"twolink-pin: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("twolink-pin: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `twolink-pin reproduce | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
