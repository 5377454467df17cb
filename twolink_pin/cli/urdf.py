"""``twolink-pin urdf``: write a two-link URDF with other masses and lengths.

The file is built with yourdfpy's object model and checked by
:func:`twolink_pin.models.urdf_builder.validate_urdf`'s rules before it is written
(all or nothing, to ``--out``, which must end in ``.urdf`` or ``.xml``; to
stdout without it). Robustness studies use it to
make a plant that differs from the controller's model::

    twolink-pin urdf --m2 1.5 --out heavy.urdf
    twolink-pin simulate --urdf heavy.urdf
"""

from __future__ import annotations

import sys
from pathlib import Path

from . import command_help, say_wrote
from ._args import number

#: Accepted suffixes of ``--out``.
URDF_SUFFIXES = (".urdf", ".xml")

_FLAGS = {
    "m1": "point mass at the tip of link 1 [kg] (default 1)",
    "m2": "point mass at the tip of link 2 [kg] (default 1)",
    "l1": "length of link 1 [m] (default 1)",
    "l2": "length of link 2 [m] (default 1)",
    "effort": "torque limit of each joint [N m] (default 100)",
}


def add_urdf(sub) -> None:
    parser = sub.add_parser(
        "urdf",
        help=command_help("urdf"),
        description=(
            "Write the paper's planar two-link arm (point masses at the link tips, angles from "
            "the upward vertical, joints about +y) with the given masses and lengths, built and "
            "validated with yourdfpy. Defaults are the paper's: m1 = m2 = 1 kg, l1 = l2 = 1 m."
        ),
    )
    # Flags left out are None here and take TwoLinkParameters' defaults when the
    # command runs (the builder and yourdfpy load then, not with every parser).
    for name, text in _FLAGS.items():
        parser.add_argument(f"--{name}", type=number, help=text)
    parser.add_argument("--name", help="robot name in the URDF")
    parser.add_argument(
        "--out", type=Path, metavar="FILE", help="file to write (default: standard output)"
    )
    parser.set_defaults(run=run_urdf)


def run_urdf(args) -> int:
    from ..exceptions import ParameterError
    from ..models.urdf_builder import (
        TwoLinkParameters,
        check_urdf_text,
        two_link_xml,
        write_two_link,
    )
    from ..outputs import check_output_path

    given = {name: getattr(args, name) for name in (*_FLAGS, "name")}
    try:
        params = TwoLinkParameters(**{k: v for k, v in given.items() if v is not None})
    except ParameterError as error:  # report the flag as the user spelled it
        flag = f"--{error.name}" if error.name in _FLAGS or error.name == "name" else error.name
        raise ParameterError(flag, error.value, error.expected) from None
    if args.out is None:
        text = two_link_xml(params)
        check_urdf_text(text, "<generated two-link URDF>")
        sys.stdout.write(text)
        return 0
    check_output_path(args.out, suffixes=URDF_SUFFIXES, what="--out")
    path = write_two_link(args.out, params)
    detail = (
        f"two-link arm m1 = {params.m1:g} kg, m2 = {params.m2:g} kg, "
        f"l1 = {params.l1:g} m, l2 = {params.l2:g} m"
    )
    say_wrote([path], detail=detail)
    return 0
