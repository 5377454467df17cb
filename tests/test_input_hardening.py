"""What a user can type that is refused in one line: numbers, TOML, names, grids, noise rates.

One number parser (CLI flags, TOML strings, sweep axes), one TOML reader (nesting and
integer sizes bounded), names that a URDF can hold, the noise rate a run can use, and
sweep-axis messages that name the path and the value where the user typed them.
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import pytest
from _cli import assert_user_error, deadline, run

from twolink_pin.exceptions import ParameterError, ScenarioError
from twolink_pin.models.urdf_builder import TwoLinkParameters
from twolink_pin.numbers import NumberSyntaxError, parse_exact, parse_integer, parse_number
from twolink_pin.studies.grid import Grid, GridSizeError, PathNotFoundError, ValueRange
from twolink_pin.studies.scenario import load_scenario, scenario_from_dict
from twolink_pin.studies.sections import NoiseSection, PlantSection, RobotSection
from twolink_pin.studies.toml_file import MAX_NESTING, nesting, parse_toml

MINIMAL = '[[controllers]]\nkind = "mpc"\n'


# ------------------------------------------------------------------ the number parser
@pytest.mark.parametrize(
    "text, value",
    [
        ("3.5", 3.5), ("-1e-3", -0.001), ("1/150", 1 / 150), (" -1/2 ", -0.5), ("-3/-4", 0.75),
        ("1 / 150", 1 / 150), (".5", 0.5), ("5.", 5.0), ("+.5e+2", 50.0), ("1e15", 1e15),
        ("1e-500", 0.0), ("0.1", 0.1),
    ],
)  # fmt: skip
def test_numbers_that_are_read(text, value):
    assert parse_number(text) == value
    assert float(parse_exact(text)) == value


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("1/2/3", "expected a number"),
        ("1_50", "expected a number"),
        ("\u0661/\u0661\u0665\u0660", "expected a number"),  # Arabic-Indic digits
        ("\uff11", "expected a number"),  # a full-width 1
        ("0x10", "expected a number"),
        ("inf", "finite"),
        ("-Infinity", "finite"),
        ("nan", "finite"),
        ("1/0", "division by zero"),
        ("1e16", "magnitude"),
        ("1e999999999", "magnitude"),
        ("1e999999999/1e999999990", "below 1e400"),
        ("1/1e-999999999", "magnitude"),
        ("", "expected a number"),
        ("1" * 65, "at most 64 characters"),
    ],
)
def test_numbers_that_are_refused(text, fragment):
    with deadline(5.0):  # an exponent of a billion is never expanded
        with pytest.raises(NumberSyntaxError, match=fragment):
            parse_number(text)
        with pytest.raises(NumberSyntaxError, match=fragment):
            parse_exact(text)


def test_exact_values_and_whole_numbers():
    assert parse_exact("0.1") == Fraction(1, 10)
    assert parse_exact("1/3") == Fraction(1, 3)
    assert parse_integer(" -3 ") == -3
    for text in ("1.0", "1_000", "\u0661", "1e3", "", "+"):
        with pytest.raises(NumberSyntaxError, match="whole number"):
            parse_integer(text)


@pytest.mark.parametrize(
    "argv, fragments",
    [
        (("simulate", "--controller", "lq", "--R", "1/2/3"), ("--R", "1/2/3")),
        (("simulate", "--w0", "1_50"), ("--w0", "1_50")),
        (("simulate", "--w0", "\u0663"), ("--w0",)),
        (("simulate", "--seed", "1_0"), ("--seed", "whole number")),
        (("simulate", "--seed", "1.5"), ("--seed", "whole number")),
        (("simulate", "--seed", "9" * 30), ("--seed", "30-digit whole number")),
        (("urdf", "--m1", "1/2/3"), ("--m1", "1/2/3")),
        (("min-time", "--nodes", "1_0"), ("--nodes", "whole number")),
        (("min-time", "--substeps", "1.5"), ("--substeps", "whole number")),
        (("replay", "x.csv", "--port", "7_000"), ("--port", "whole number")),
    ],
)
def test_the_command_line_reads_numbers_with_the_same_parser(capsys, argv, fragments):
    status, out, err = run(capsys, *argv)
    assert_user_error(status, err, *fragments)
    assert out == ""


@pytest.mark.parametrize("text", ['"1/2/3"', '"1_50"', '"\u0661/\u0661\u0665\u0660"'])
def test_scenario_strings_read_numbers_with_the_same_parser(text):
    data = parse_toml(f'[[controllers]]\nkind = "lq"\nR = {text}\n', "s.toml")
    with pytest.raises(ScenarioError, match=r"controllers\[0\]\.R: expected a number"):
        scenario_from_dict(data)


@pytest.mark.parametrize("spec", ["1/2/3", "1_0", "\u0661", "1:2:1_0", "1/2/3:4"])
def test_sweep_axes_read_numbers_with_the_same_parser(spec):
    with pytest.raises(ParameterError, match="expected a number"):
        Grid.parse([f"controllers.mpc.w0={spec}"])


# ------------------------------------------------------------------ the TOML reader
@pytest.mark.parametrize(
    "text",
    [
        "gravity = " + "[" * 5000 + "]" * 5000,
        "a = " + "{b = " * 3000 + "1" + "}" * 3000,
        "[sweep]\n" + ".".join(["a"] * 3000) + " = 1",
        "x = " + "[" * (MAX_NESTING + 1) + "]" * (MAX_NESTING + 1),
    ],
)
def test_deep_nesting_is_refused_in_one_line(text):
    with pytest.raises(ScenarioError, match=f"nested deeper than {MAX_NESTING} levels"):
        parse_toml(text, "deep.toml")


def test_nesting_is_counted_without_recursion():
    value: list = []
    for _ in range(100_000):
        value = [value]
    assert nesting(value) == MAX_NESTING + 1  # stops counting past the bound
    assert nesting({"a": [1, {"b": [2]}]}) == 4
    assert nesting(3) == 0


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("[robot]\ngravity = " + "9" * 400, "robot.gravity: expected a number of magnitude"),
        ("[plant.noise]\nseed = " + "9" * 400, "plant.noise.seed: expected a whole number <="),
        ('[[controllers]]\nkind = "mpc"\nw0 = ' + "9" * 400, "controllers[0].w0: expected"),
        ("[robot]\ngravity = " + "9" * 5000, "more than 4300 digits"),
        ("[robot]\ngravity = 1e400", "finite"),
    ],
)
def test_huge_integers_are_refused_by_size(tmp_path, text, fragment):
    file = tmp_path / "big.toml"
    file.write_text(text + "\n" + (MINIMAL if "controllers" not in text else ""))
    with pytest.raises(ScenarioError) as error:
        load_scenario(file)
    message = str(error.value)
    assert fragment in message and len(message) < 200, message
    if "400" not in fragment and "4300" not in fragment and "finite" not in fragment:
        assert "400-digit whole number" in message


# ------------------------------------------------------------------ names
@pytest.mark.parametrize(
    "make, key",
    [
        (lambda: RobotSection(lock="joint1"), "robot.lock"),
        (lambda: RobotSection(lock=("j\nx",)), "robot.lock[0]"),
        (lambda: RobotSection(lock=("\udcff",)), "robot.lock[0]"),
        (lambda: RobotSection(ee_frame="\udcff"), "robot.ee_frame"),
        (lambda: RobotSection(ee_frame="a\x1bb"), "robot.ee_frame"),
        (lambda: RobotSection(name="\udcff"), "robot.name"),
    ],
)
def test_names_must_be_printable_utf8_and_lock_a_list(make, key):
    with pytest.raises(ScenarioError) as error:
        make()
    assert error.value.key == key
    assert "\n" not in str(error.value) and "\x1b" not in str(error.value)


def test_a_lock_string_says_a_list_is_expected(tmp_path):
    file = tmp_path / "lock.toml"
    file.write_text('[robot]\nlock = "joint1"\n' + MINIMAL)
    with pytest.raises(
        ScenarioError, match=r'robot\.lock: expected a list of names \(\["joint1"\]\)'
    ):
        load_scenario(file)
    assert RobotSection(lock=["joint1"]).lock == ("joint1",)


@pytest.mark.parametrize("name", ["\x14", "a\udcffb", "\ufffe", "a\nb"])
def test_urdf_robot_names_must_be_xml_text(capsys, name):
    with pytest.raises(ParameterError, match="printable UTF-8"):
        TwoLinkParameters(name=name)
    status, out, err = run(capsys, "urdf", "--name", name)
    assert_user_error(status, err, "--name")
    assert out == ""


@pytest.mark.parametrize(
    "argv, flag",
    [
        (("simulate", "--ee-frame", "\udcff"), "--ee-frame"),
        (("simulate", "--lock", "\udcff"), "--lock"),
        (("simulate", "--robot", "\udcff"), "--robot"),
        (("min-time", "--ee-frame", "\udcff"), "--ee-frame"),
        (("min-time", "--lock", "a\nb"), "--lock"),
    ],
)
def test_undecodable_arguments_are_refused_by_flag(capsys, argv, flag):
    status, _, err = run(capsys, *argv)
    assert_user_error(status, err, flag)
    assert "\udcff" not in err


# ------------------------------------------------------------------ the noise rate
@pytest.mark.parametrize("rate", [1e-12, 1e-9, 0.5])
def test_a_noise_rate_below_one_draw_per_run_is_refused(rate):
    plant = PlantSection(noise=NoiseSection(q_std=0.01, rate=rate))
    data = {"simulation": {"duration": 1.0}, "controllers": [{"kind": "mpc"}]}
    base = scenario_from_dict(data)
    with pytest.raises(ScenarioError, match=r"plant\.noise\.rate: expected at least one noise"):
        base.__class__(plant=plant, simulation=base.simulation, controllers=base.controllers)


def test_a_noise_rate_of_one_draw_per_run_is_accepted_and_deterministic(capsys, tmp_path):
    file = tmp_path / "n.toml"
    file.write_text(
        "[plant.noise]\nq_std = 0.01\nrate = 2\n[simulation]\nduration = 0.5\n" + MINIMAL
    )
    outs = []
    for _ in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            status, out, err = run(capsys, "compare", str(file))
        assert status == 0, err
        outs.append(out)
    assert outs[0] == outs[1]
    inactive = PlantSection(noise=NoiseSection(rate=1e-12))  # no noise: the rate is unused
    assert inactive.noise.rate == 1e-12


# ------------------------------------------------------------------ sweep axes
@pytest.fixture
def mpc_scenario():
    return scenario_from_dict({"controllers": [{"kind": "mpc", "label": "MPC"}]})


def test_an_unknown_path_is_named_where_it_was_typed(mpc_scenario):
    with pytest.raises(PathNotFoundError) as error:
        Grid.parse(["controllers.MPC.label=1"]).count(mpc_scenario)
    message = str(error.value)
    assert message.startswith("--param controllers.MPC.label: not a numeric value")
    assert "= 'controllers" not in message


def test_a_grid_too_large_is_refused_from_its_sizes(mpc_scenario):
    with deadline(5.0):  # 749251 values are never made
        grid = Grid.parse(
            ["controllers.MPC.w0=0.000001:0.749251:0.000001", "controllers.MPC.zeta=0.5:0.8:0.1"]
        )
        assert isinstance(grid.axes[0].values, ValueRange)
        with pytest.raises(GridSizeError) as error:
            grid.plan(mpc_scenario)
    message = str(error.value)
    assert message.startswith("--param: the grid has 2997004 rows")
    assert "controllers.MPC.w0 749251" in message and "--yes" in message


def test_a_range_equals_the_tuple_of_its_exact_values():
    values = Grid.parse(["plant.payload=0:0.3:0.1"]).axes[0].values
    assert values == (0.0, 0.1, 0.2, 0.3) and len(values) == 4
    assert list(values)[-1] == 0.3 and values[1] == 0.1
    seeds = Grid.parse(["plant.noise.seed=1:5"]).axes[0].values
    assert seeds == (1, 2, 3, 4, 5) and all(type(v) is int for v in seeds)
    thirds = Grid.parse(["plant.payload=0:1:1/3"]).axes[0].values
    assert thirds == tuple(float(Fraction(k, 3)) for k in range(4))
    assert hash(values) == hash((0.0, 0.1, 0.2, 0.3))


def test_sweep_cli_names_path_and_value(capsys, tmp_path):
    file = tmp_path / "s.toml"
    file.write_text(MINIMAL)
    out = tmp_path / "out"
    status, _, err = run(capsys, "sweep", str(file), "--out", str(out), "--param",
                         "controllers.mpc.label=1")  # fmt: skip
    assert_user_error(status, err, "--param controllers.mpc.label: not a numeric value")
    status, _, err = run(capsys, "sweep", str(file), "--out", str(out), "--param",
                         "controllers.mpc.w0=1/2/3")  # fmt: skip
    assert_user_error(status, err, "--param controllers.mpc.w0 = '1/2/3' is invalid")
    assert not out.exists()
