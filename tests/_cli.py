"""Helpers shared by the CLI tests: run ``twolink-pin`` in-process and check user errors."""

from __future__ import annotations

from twolink_pin.cli import main


def run(capsys, *argv):
    """``(exit status, stdout, stderr)`` of ``twolink-pin *argv``."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def assert_user_error(status, err, *fragments):
    """Exit status 2 and exactly one stderr line, containing every fragment, no traceback."""
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("twolink-pin"), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
