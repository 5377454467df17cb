"""The one check of an input path, and the one formatter of user text in messages.

Every file input (a scenario, a URDF of the robot or the plant, mesh folders, a
trajectory to replay) says what a path is when it is not a readable file, in one
line, and no message carries a raw control character.
"""

from __future__ import annotations

import os
import sys

import pytest
from _cli import assert_user_error, run

from twolink_pin import input_paths
from twolink_pin.exceptions import ScenarioError, TrajectoryFileError, UrdfError
from twolink_pin.messages import printable, printable_utf8, shown
from twolink_pin.models.urdf_check import validate_urdf
from twolink_pin.simulation.trajectory import Trajectory
from twolink_pin.studies.scenario import load_scenario

MINIMAL = '[[controllers]]\nkind = "mpc"\n'


@pytest.fixture
def odd_paths(tmp_path):
    """A folder, a FIFO, a link to itself, a character device and a missing file."""
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    loop = tmp_path / "loop.urdf"
    loop.symlink_to(loop)
    return {
        "folder": (tmp_path, "it is a folder, not a file"),
        "fifo": (fifo, "it is a FIFO (a named pipe), not a file"),
        "loop": (loop, "it is a loop of symbolic links"),
        "device": ("/dev/null", "it is a character device (like /dev/null), not a file"),
        "zero": ("/dev/zero", "it is a character device (like /dev/null), not a file"),
        "missing": (tmp_path / "none.urdf", "no such file"),
        "nul": (str(tmp_path / "a\x00b.urdf"), "the path holds a NUL character"),
    }


def test_file_problem_names_what_the_path_is(odd_paths, tmp_path):
    for path, reason in odd_paths.values():
        assert input_paths.file_problem(path) == reason
    good = tmp_path / "a.urdf"
    good.write_text("x")
    assert input_paths.file_problem(good) is None
    link = tmp_path / "link.urdf"
    link.symlink_to(good)
    assert input_paths.file_problem(link) is None


def test_folder_problem_and_resolved(odd_paths, tmp_path):
    assert input_paths.folder_problem(tmp_path) is None
    assert input_paths.folder_problem(tmp_path / "none") == "no such folder"
    assert input_paths.folder_problem(odd_paths["fifo"][0]) == (
        "it is a FIFO (a named pipe), not a folder"
    )
    assert input_paths.folder_problem(odd_paths["loop"][0]) == "it is a loop of symbolic links"
    (tmp_path / "f").write_text("x")
    assert input_paths.folder_problem(tmp_path / "f") == "it is a file, not a folder"
    # resolved() raises on neither a loop nor a NUL character (Path.resolve does).
    assert input_paths.resolved(odd_paths["loop"][0]).is_absolute()
    assert input_paths.resolved("a\x00b").is_absolute()


@pytest.mark.parametrize("key", ["robot", "plant"])
@pytest.mark.parametrize("case", ["folder", "fifo", "loop", "device", "zero", "nul"])
def test_scenario_urdf_paths_say_what_they_are(tmp_path, odd_paths, key, case):
    path, reason = odd_paths[case]
    text = f"[{key}]\nurdf = {str(path)!r}\n" if case != "nul" else f'[{key}]\nurdf = "a\\u0000b"\n'
    file = tmp_path / "s.toml"
    file.write_text(text.replace("'", '"') + MINIMAL)
    with pytest.raises(ScenarioError) as error:
        load_scenario(file)
    message = str(error.value)
    assert f"{key}.urdf: {reason}" in message and "\n" not in message, message
    assert "\x00" not in message


@pytest.mark.parametrize("case", ["folder", "fifo", "loop", "device", "missing"])
def test_urdf_loader_and_trajectory_reader_use_the_same_words(odd_paths, case):
    path, reason = odd_paths[case]
    with pytest.raises(UrdfError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        validate_urdf(path)
    with pytest.raises(TrajectoryFileError) as error:
        Trajectory.load(path)
    assert reason in str(error.value)


def test_scenario_file_that_is_not_a_file(odd_paths):
    for case in ("folder", "fifo", "device", "loop"):
        path, reason = odd_paths[case]
        with pytest.raises(ScenarioError, match="not a file|loop"):
            load_scenario(path)


@pytest.mark.parametrize("case", ["folder", "fifo", "loop", "device", "zero"])
def test_cli_urdf_flags_say_what_the_path_is(capsys, odd_paths, case):
    path, reason = odd_paths[case]
    status, _, err = run(capsys, "simulate", "--duration", "0.05", "--urdf", str(path))
    assert_user_error(status, err, "--urdf", reason)
    status, _, err = run(capsys, "simulate", "--duration", "0.05", "--plant-urdf", str(path))
    assert_user_error(status, err, "--plant-urdf", reason)


def test_replay_of_a_fifo_does_not_wait(capsys, odd_paths, tmp_path):
    fifo = tmp_path / "run.csv"
    os.mkfifo(fifo)
    status, _, err = run(capsys, "replay", str(fifo), "--html", str(tmp_path / "r.html"))
    assert_user_error(status, err, "it is a FIFO")
    assert not (tmp_path / "r.html").exists()


# ------------------------------------------------------------------ the formatter
@pytest.mark.parametrize(
    "text, expected",
    [
        ("plain", "plain"),
        ("gr\navity", "gr\\navity"),
        ("\x1b[31mred", "\\x1b[31mred"),
        ("tab\there", "tab\\there"),
        ("line\u2028sep", "line\\u2028sep"),
        ("a\udcffb", "a\\udcffb"),
        ("caf\u00e9 \u00b5 \u0661", "caf\u00e9 \u00b5 \u0661"),  # printable letters are kept
    ],
)
def test_printable_escapes_every_unprintable_character(text, expected):
    assert printable(text) == expected
    assert printable(expected) == expected


def test_shown_quotes_and_cuts_long_text():
    assert shown("a\nb") == "'a\\nb'"
    long = shown("x" * 500)
    assert "500 characters" in long and len(long) < 120
    assert not printable_utf8("\udcff") and not printable_utf8("a\nb") and printable_utf8("a b")


def test_every_project_error_is_one_printable_line():
    error = ScenarioError("s\n.toml", "gr\navity", "unknown key \x1b[31m")
    assert str(error) == "s\\n.toml: gr\\navity: unknown key \\x1b[31m"
    assert error.key == "gr\navity"  # the data keeps the user's text


@pytest.mark.parametrize(
    "key",
    ['"gr\\navity" = 1', '"\\u001b[31mred" = 1', '"a\\u2028b" = 1', '"\\u0007" = 1'],
)
def test_toml_keys_with_control_characters_give_one_line(capsys, tmp_path, key):
    file = tmp_path / "k.toml"
    file.write_text(key + "\n" + MINIMAL)
    status, _, err = run(capsys, "compare", str(file))
    assert_user_error(status, err, "unknown key")
    assert "\x1b" not in err and "\x07" not in err and "\u2028" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ("simulate", "--duration", "0.05", "--urdf", "a\nb.urdf"),
        ("simulate", "--duration", "0.05", "--lock", "j\nx"),
        ("simulate", "--duration", "0.05", "--ee-frame", "\x1b[2J"),
        ("simulate", "--duration", "0.05", "--save", "a\nb.txt"),
    ],
)
def test_command_line_values_with_control_characters_give_one_line(capsys, argv):
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert len(err.strip().splitlines()) == 1, err
    assert "\x1b" not in err


def test_scenario_paths_with_control_characters_give_one_line(capsys, tmp_path):
    for text in ('[robot]\nurdf = "a\\nb"\n', '[robot]\npackage_dirs = ["a\\nb"]\n'):
        file = tmp_path / "p.toml"
        file.write_text(text + MINIMAL)
        status, _, err = run(capsys, "compare", str(file))
        assert_user_error(status, err, "robot.")


# ------------------------------------------------------------------ a closed stdout
@pytest.mark.parametrize(
    "argv",
    [
        ("simulate", "--duration", "0.05"),
        ("simulate", "--duration", "0.05", "--format", "json"),
        ("urdf",),
    ],
)
def test_a_closed_stdout_is_exit_1_with_one_line(capsys, monkeypatch, argv):
    from twolink_pin.cli import main

    monkeypatch.setattr(sys, "stdout", None)  # what Python makes of `>&-`
    status = main(list(argv))
    monkeypatch.undo()
    _, err = capsys.readouterr()
    assert status == 1
    assert err.strip() == (
        "twolink-pin: error: cannot write to standard output (standard output is closed)"
    )


def test_a_closed_stdout_is_no_error_for_a_command_that_prints_nothing(
    capsys, monkeypatch, tmp_path
):
    from twolink_pin.cli import main

    monkeypatch.setattr(sys, "stdout", None)
    status = main(["urdf", "--out", str(tmp_path / "a.urdf")])
    monkeypatch.undo()
    assert status == 0 and (tmp_path / "a.urdf").is_file()


def test_a_closed_stdout_descriptor_in_a_real_process(tmp_path):
    """``twolink-pin urdf >&-``: descriptor 1 closed before Python starts."""
    import subprocess

    done = subprocess.run(
        [sys.executable, "-m", "twolink_pin.cli", "urdf"],
        stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path, timeout=120,
        preexec_fn=lambda: os.close(1), text=True,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert done.stderr.strip().splitlines() == [
        "twolink-pin: error: cannot write to standard output (standard output is closed)"
    ]
    assert not list(tmp_path.iterdir())
