"""Files written by ``twolink-pin reproduce --out DIR``: Section 5 of the paper, seen.

The files are made in memory by :func:`twolink_pin.studies.paper_outputs.paper_files`
and written all or nothing (:func:`twolink_pin.outputs.write_outputs`).
"""

from __future__ import annotations

from pathlib import Path

from ..outputs import write_outputs
from ..visualization.replay_limits import check_speed

TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from ..studies.comparison import Comparison
    from ..studies.min_time import MinimumTimeResult
    from ..studies.paper import RowResult


def write_paper_outputs(
    out: Path,
    table1: list[RowResult],
    table2: list[RowResult],
    section5: Comparison,
    bound: MinimumTimeResult,
    speed: float = 1.0,
) -> list[Path]:
    """Write the figures, trajectories, metrics and replay; return the paths.

    Every file is made in memory first and only then written, all or nothing,
    by :func:`twolink_pin.outputs.write_outputs`: a failure leaves ``out`` as it
    was (files of an earlier run included).
    """
    from ..studies.paper_outputs import paper_files

    check_speed(speed, "--speed")
    files = paper_files(table1, table2, section5, bound, speed=speed)
    return write_outputs({out / name: data for name, data in files.items()})
