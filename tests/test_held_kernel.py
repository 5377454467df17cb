"""The compiled held period: its forward dynamics against ``pin.aba``, whole sampled runs
against the plain path, the build cache, and the Python path where no compiler works."""

from __future__ import annotations

import ctypes

import numpy as np
import pinocchio as pin
import pytest
from twolink_pin.controllers import (
    PD,
    PID,
    AnalyticMPC,
    ComputedTorque,
    IntegralActionSettings,
    IntegralComputedTorque,
)

from twolink_pin import (
    PAPER_GRAVITY,
    SimulationDiverged,
    SimulationOptions,
    fast_paths,
    load_robot,
    load_two_link,
    native,
    simulate,
)
from twolink_pin.models.forward_dynamics_c import forward_dynamics_c, supports
from twolink_pin.simulation import held_kernel as kernel_module
from twolink_pin.simulation import intervals
from twolink_pin.simulation.held_kernel import held_kernel, period_source
from twolink_pin.simulation.integrator import IntegrationCounters
from twolink_pin.simulation.plant import Friction, Plant

#: The compiled forward dynamics against ``pin.aba``, relative to the largest
#: acceleration: the same dynamics by another factorisation (Cholesky of ``M``).
FD_RTOL = 1e-12
#: Whole 1.5-s runs, compiled periods against the plain path [rad, rad/s, N m]:
#: rounding, carried through the closed loop.
STATE_ATOL = 1e-10
TORQUE_ATOL = 1e-8

Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
needs_compiler = pytest.mark.skipif(native.compiler() is None, reason="no C compiler here")


def compiled_fd(model: pin.Model):
    source, params = forward_dynamics_c(model)
    source += "\nvoid fd_of(const double *p, const double *x, const double *u, double *a)"
    source += " { fd(p, x, u, a); }\n"
    library = native.load(source)
    assert library is not None
    function = library.fd_of
    function.argtypes = (ctypes.c_void_p,) * 4
    prm = np.array(params + [0.0])

    def fd(q, v, u):
        x, u, a = np.concatenate([q, v]), np.array(u, dtype=float), np.empty(model.nv)
        function(prm.ctypes.data, x.ctypes.data, u.ctypes.data, a.ctypes.data)
        return a

    return fd


def prismatic_tree() -> pin.Model:
    """Unaligned revolute and prismatic joints, two branches, armature, angular gravity."""
    model = pin.Model()
    rng = np.random.default_rng(4)
    axis = rng.standard_normal(3)
    joints = [
        (0, pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))),
        (1, pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, 0.8]))),
        (1, pin.JointModelPZ()),
        (3, pin.JointModelRX()),
    ]
    for k, (parent, joint) in enumerate(joints):
        j = model.addJoint(parent, joint, pin.SE3.Random(), f"j{k}")
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    model.gravity = pin.Motion(rng.standard_normal(6))
    model.armature = rng.random(model.nv)
    return model


def pinocchio_model(name: str) -> pin.Model:
    """The paper's arm, a registry robot, or :func:`prismatic_tree`."""
    if name == "two_link":
        return load_two_link(gravity=PAPER_GRAVITY).model
    if name == "prismatic_tree":
        return prismatic_tree()
    return load_robot(name).model


@needs_compiler
@pytest.mark.parametrize("name", ["two_link", "ur5", "double_pendulum", "prismatic_tree"])
def test_compiled_forward_dynamics_is_pinocchio_aba(name):
    model = pinocchio_model(name)
    assert supports(model)
    fd, data = compiled_fd(model), model.createData()
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, model.nq)
        v, u = 3.0 * rng.standard_normal(model.nv), 20.0 * rng.standard_normal(model.nv)
        expected = pin.aba(model, data, q, v, u)
        scale = max(1.0, float(np.abs(expected).max()))
        np.testing.assert_allclose(fd(q, v, u), expected, rtol=0, atol=FD_RTOL * scale)


def test_continuous_joints_and_plant_subclasses_take_the_python_path():
    pendulum = load_robot("double_pendulum_continuous")
    assert not supports(pendulum.model)  # nq != nv: not a vector to add to
    assert held_kernel(Plant(pendulum)) is None

    class OwnDynamics(Plant):  # a subclass may change the dynamics
        pass

    arm = load_two_link(gravity=PAPER_GRAVITY)
    assert held_kernel(OwnDynamics(arm, Friction(viscous=0.5, coulomb=0.5))) is None
    if native.compiler() is not None:
        assert held_kernel(Plant(arm, Friction(viscous=0.5, coulomb=0.5))) is not None


def sampled_run(robot, controller, rate, counters=None, duration=1.5, **options):
    model = robot.model if isinstance(robot, Plant) else robot
    q0 = Q0 if model.nv == 2 else model.neutral()
    target = Q_REF if model.nv == 2 else model.neutral() + 0.5
    run_options = SimulationOptions(duration=duration, control_rate=rate, **options)
    return simulate(robot, controller, target, q0, options=run_options, counters=counters)


def cases():
    mpc = AnalyticMPC.from_damping(0.9, 3.5)
    arm = load_two_link(gravity=PAPER_GRAVITY)
    ur5 = load_robot("ur5")
    pid = IntegralComputedTorque(
        arm, PID.from_natural_frequency(3.5), IntegralActionSettings(tau_max=100.0)
    )
    sticky = Friction(viscous=0.5, coulomb=0.5)  # robust_friction.toml's plant
    # Coulomb friction on three of six joints: blocks of free joints solved together.
    ur5_sticky = Friction(viscous=0.2, coulomb=(3.0, 0.0, 3.0, 0.0, 0.5, 0.0))
    return {
        "two-link PID, Karnopp friction": (Plant(arm, sticky), pid, 1000.0, {}),
        "two-link MPC, viscous friction": (
            Plant(arm, Friction(viscous=0.5)),
            ComputedTorque(arm, mpc),
            1000.0,
            {},
        ),
        "ur5 MPC, Karnopp friction on 3 joints": (
            Plant(ur5, ur5_sticky),
            ComputedTorque(ur5, mpc),
            500.0,
            {},
        ),
        "two-link 1 kHz": (arm, ComputedTorque(arm, mpc), 1000.0, {}),
        "two-link 100 Hz, limits": (arm, ComputedTorque(arm, mpc), 100.0, {"torque_limits": 30.0}),
        "ur5 500 Hz": (ur5, ComputedTorque(ur5, mpc), 500.0, {}),
        # a sample inside every other period: those periods run in Python, the others compiled
        "outputs inside some periods": (
            arm,
            ComputedTorque(arm, mpc),
            1000.0,
            {"output_dt": 2.5e-3},
        ),
    }


@needs_compiler
@pytest.mark.parametrize("case", list(cases()))
def test_compiled_periods_agree_with_the_plain_path(case):
    plant, controller, rate, options = cases()[case]
    plant = plant if isinstance(plant, Plant) else Plant(plant)
    assert held_kernel(plant) is not None
    counted, counted_plain = IntegrationCounters(), IntegrationCounters()
    fast = sampled_run(plant, controller, rate, counted, **options)
    with fast_paths.disabled():
        plain = sampled_run(plant, controller, rate, counted_plain, **options)
    for name, atol in (("q", STATE_ATOL), ("v", STATE_ATOL), ("tau", TORQUE_ATOL)):
        np.testing.assert_allclose(getattr(fast, name), getattr(plain, name), rtol=0, atol=atol)
    assert counted == counted_plain  # the same steps, accepted and rejected


@needs_compiler
def test_a_diverging_run_stops_where_the_plain_one_does():
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, PD(kp=3600.0, kd=120.0))
    with pytest.raises(SimulationDiverged) as fast:
        sampled_run(arm, controller, 10.0, duration=2.0)
    with fast_paths.disabled(), pytest.raises(SimulationDiverged) as plain:
        sampled_run(arm, controller, 10.0, duration=2.0)
    assert fast.value.reason.split()[:2] == plain.value.reason.split()[:2]
    assert fast.value.time == pytest.approx(plain.value.time, rel=1e-9)


def test_without_a_compiler_the_run_is_the_python_paths(monkeypatch, tmp_path):
    """A new machine without a compiler: nothing built, nothing cached."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(native, "_loaded", {})  # as a new process
    monkeypatch.setenv(native.CACHE_ENVIRONMENT_VARIABLE, str(tmp_path / "cache"))
    arm = load_two_link(gravity=PAPER_GRAVITY)  # a new model: nothing built for it yet
    assert held_kernel(Plant(arm)) is None
    assert not (tmp_path / "cache").exists()
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    ours = sampled_run(arm, controller, 1000.0, duration=0.3)
    monkeypatch.setattr(intervals, "held_kernel", lambda plant: None)
    python = sampled_run(arm, controller, 1000.0, duration=0.3)
    np.testing.assert_array_equal(ours.q, python.q)


@needs_compiler
def test_a_built_library_is_cached_and_loaded_without_compiling(monkeypatch, tmp_path):
    monkeypatch.setenv(native.CACHE_ENVIRONMENT_VARIABLE, str(tmp_path))
    source = "int twice(int x) { return 2 * x; }\n/* " + str(tmp_path) + " */\n"
    library = native.load(source)
    assert library is not None and library.twice(21) == 42
    built = list((tmp_path / "native").glob("*.so"))
    assert len(built) == 1
    assert not list((tmp_path / "native").glob(".build-*"))  # the work folder is gone

    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(native, "_loaded", {})  # as a new process
    monkeypatch.setattr(native, "_build", no_compiling)
    again = native.load(source)
    assert again is not None and again.twice(4) == 8


def test_a_source_that_does_not_compile_gives_none(monkeypatch, tmp_path):
    monkeypatch.setenv(native.CACHE_ENVIRONMENT_VARIABLE, str(tmp_path))
    assert native.load("this is not C " + str(tmp_path)) is None
    assert not list((tmp_path / "native").glob("*.so"))


def test_the_kernel_is_a_fast_path(monkeypatch):
    def refuse(plant):
        raise AssertionError("the compiled periods asked for with fast paths off")

    monkeypatch.setattr(intervals, "held_kernel", refuse)
    arm = load_two_link(gravity=PAPER_GRAVITY)
    controller = ComputedTorque(arm, AnalyticMPC.from_damping(0.9, 3.5))
    with fast_paths.disabled():
        sampled_run(arm, controller, 1000.0, duration=0.05)
    assert kernel_module.period_source(arm.model)[0].count("int held_period(") == 1


def test_the_environment_variable_turns_compiled_code_off(monkeypatch):
    monkeypatch.setenv(native.ENVIRONMENT_VARIABLE, "0")
    assert native.load("int one(void) { return 1; }") is None
    assert held_kernel(Plant(load_two_link(gravity=PAPER_GRAVITY))) is None


@needs_compiler
def test_a_cached_library_of_another_source_is_rebuilt_not_loaded(monkeypatch, tmp_path):
    """Two sources with one checksum: the library kept is the other source's, so it is rebuilt."""
    monkeypatch.setenv(native.CACHE_ENVIRONMENT_VARIABLE, str(tmp_path))
    source = "int three(void) { return 3; }\n/* " + str(tmp_path) + " */\n"
    assert native.load(source).three() == 3
    (made_of,) = (tmp_path / "native").glob("*.txt")
    made_of.write_text("another source")
    monkeypatch.setattr(native, "_loaded", {})
    built = []
    real_build = native._build
    monkeypatch.setattr(native, "_build", lambda *args: built.append(1) or real_build(*args))
    assert native.load(source).three() == 3
    assert built == [1]
    assert made_of.read_text().endswith(source)


def test_models_that_differ_only_in_their_masses_share_one_source():
    """A payload, a mismatched link or every row of a payload sweep: one library, built once
    (the masses, levers and inertias are its inputs)."""
    from pathlib import Path

    from twolink_pin import RobotModel

    heavier = Path(__file__).resolve().parent.parent / "examples/scenarios/two_link_m2_1.5.urdf"
    light = load_two_link(gravity=PAPER_GRAVITY).model
    heavy = RobotModel.from_urdf(heavier, gravity=PAPER_GRAVITY, validate=False).model
    (source, params), (other, other_params) = period_source(light), period_source(heavy)
    assert source == other
    assert params != other_params and len(params) == len(other_params)
    assert float(np.asarray(heavy.inertias[2].mass)) in other_params


@pytest.mark.parametrize("name", ["two_link", "ur5", "prismatic_tree"])
def test_the_inputs_read_without_tracing_are_the_traced_sources(name):
    """The kernels keep one source per structure and read a new model's inputs without
    tracing it: in the order the traced sources take them."""
    from twolink_pin.models.forward_dynamics_c import structure_and_inputs
    from twolink_pin.simulation.loop_kernel import loop_source

    model = pinocchio_model(name)
    _, inputs = structure_and_inputs(model)
    assert period_source(model)[1] == inputs
    assert loop_source(model, model, model.nframes - 1)[1] == (inputs, inputs, inputs)
