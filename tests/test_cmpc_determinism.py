"""The constrained MPC gives the same bytes in every process (proxsuite's solutions polished).

ProxQP's last bits depend on where its buffers lie in memory, so two processes (two sweep
workers, a Dask worker and the local pool, a resumed sweep) got solutions 1e-15 apart. Its
solutions are polished on their active set (``controllers/qp_polish.py``): these tests shift
the heap by a few bytes, in one process and in several, and ask for identical bytes; and
check that the polished point is the QP's exact solution, within the solver's tolerance of
ProxQP's own.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from twolink_pin.controllers import ConstrainedMPC, ConstrainedMPCSettings
from twolink_pin.controllers.qp import QPProblem, make_qp_solver
from twolink_pin.controllers.qp_polish import polish_on_active_set

from twolink_pin.simulation.simulator import SimulationOptions, simulate
from twolink_pin.studies.cmpc_spec import CMPCSpec
from twolink_pin.studies.controller_specs import MPCSpec
from twolink_pin.studies.paper import Q0, Q_REF, paper_robot
from twolink_pin.studies.scenario import (
    ReferenceSection,
    RobotSection,
    Scenario,
    SimulationSection,
)
from twolink_pin.studies.sweep import sweep

#: Heap shifts [bytes] before a solve; each of 8, 64 and 5000 changed ProxQP's own last bits.
HEAP_SHIFTS = (0, 8, 24, 40, 64, 1000, 5000, 70000)
#: The polished point's stationarity and bound residuals (|x| up to ~450, |z| ~ 250 here),
#: below the solver's tolerance of 1e-9.
POLISHED_KKT_ATOL = 1e-9
#: Distance of an active row to its bound, relative to 1 + |bound|: rounding.
ACTIVE_ROW_RTOL = 1e-12
#: ProxQP's own solution against the polished one: its tolerance, 1e-9 (scaled problem).
SOLVER_ATOL = 1e-7
SETTINGS = ConstrainedMPCSettings(horizon=30, dt=0.01, v_weight=(0.006, 0.01), tau_max=100.0)


def _malloc():
    name = ctypes.util.find_library("c")
    if name is None:
        pytest.skip("no C library to shift the heap with")
    libc = ctypes.CDLL(name)
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    return libc.malloc


@pytest.fixture(scope="module")
def qp_sequence():
    """The QPs of 0.5 s of the paper's maneuver under 100 N m (limits active at first)."""
    robot = paper_robot()
    controller = ConstrainedMPC(robot, SETTINGS)
    problems = []
    compute = controller.compute

    def recording(t, q, v, ref):
        out = compute(t, q, v, ref)
        step = controller.last_step
        problems.append((step.problem, step.result))
        return out

    controller.compute = recording
    options = SimulationOptions(duration=0.5, control_rate=100.0, torque_limits=100.0)
    simulate(robot, controller, Q_REF, Q0, options=options)
    return controller.H, problems


def _solve_all(H, problems, polish: bool) -> bytes:
    solver = make_qp_solver("proxsuite", polish=polish)
    solver.setup(H, problems[0][0].C.shape[0])
    out = []
    for problem, _ in problems:
        result = solver.solve(problem.g, problem.C, problem.lower, problem.upper)
        out.append(result.x.tobytes() + result.z.tobytes())
    return b"".join(out)


def test_polished_solutions_do_not_depend_on_the_heap_layout(qp_sequence):
    H, problems = qp_sequence
    malloc = _malloc()
    keep = []
    answers = set()
    for shift in HEAP_SHIFTS:
        keep.extend(malloc(shift + 1) for _ in range(3))
        answers.add(_solve_all(H, problems, polish=True))
    assert len(answers) == 1


def test_every_step_of_the_maneuver_is_polished_to_an_exact_kkt_point(qp_sequence):
    _, problems = qp_sequence
    active_steps = 0
    for problem, result in problems:
        assert result.solved and result.polished
        kkt = problem.kkt_residuals(result.x, result.z)
        assert max(kkt.stationarity, kkt.primal) <= POLISHED_KKT_ATOL
        assert kkt.dual_sign == 0.0
        Cx = problem.C @ result.x
        bound = np.where(result.z > 0, problem.upper, problem.lower)
        active = result.z != 0.0
        gap = np.abs(Cx - bound)[active] / (1.0 + np.abs(bound[active]))
        assert gap.max(initial=0.0) <= ACTIVE_ROW_RTOL
        active_steps += bool(np.any(active))
    assert active_steps >= 10  # the torque limits are active over the first steps


def test_polished_solution_is_proxsuites_within_its_tolerance(qp_sequence):
    H, problems = qp_sequence
    solver = make_qp_solver("proxsuite", polish=False)
    solver.setup(H, problems[0][0].C.shape[0])
    for problem, polished in problems:
        raw = solver.solve(problem.g, problem.C, problem.lower, problem.upper)
        assert not raw.polished
        np.testing.assert_allclose(raw.x, polished.x, rtol=0, atol=SOLVER_ATOL)


def test_polish_solves_a_small_qp_exactly_and_refuses_a_wrong_active_set():
    """min 1/2 |x|^2 - (2, 1) x  s.t.  x1 <= 1: x = (1, 1), z = 1 on the bound."""
    H_inv = np.eye(2)
    g, C = np.array([-2.0, -1.0]), np.array([[1.0, 0.0]])
    lower, upper = np.array([-1e20]), np.array([1.0])
    polished = polish_on_active_set(H_inv, g, C, lower, upper, np.array([1.0, 1.0 + 1e-12]),
                                    np.array([0.999]), 1e-9)  # fmt: skip
    assert polished is not None
    np.testing.assert_array_equal(polished[0], [1.0, 1.0])
    np.testing.assert_array_equal(polished[1], [1.0])
    problem = QPProblem(np.eye(2), g, C, lower, upper)
    assert problem.kkt_residuals(*polished).max() == 0.0
    # A point that leaves the bound inactive would put x1 = 2 above it: not a KKT point.
    assert polish_on_active_set(H_inv, g, C, lower, upper, np.array([1.0, 1.0]),
                                np.array([0.0]), 1e-9) is None  # fmt: skip


#: Each process shifts its heap, then runs the CLI (as sweep workers with other histories do).
_SHIFTED_CLI = (
    "import ctypes, ctypes.util, sys\n"
    "libc = ctypes.CDLL(ctypes.util.find_library('c'))\n"
    "libc.malloc.restype = ctypes.c_void_p\n"
    "libc.malloc.argtypes = [ctypes.c_size_t]\n"
    "keep = [libc.malloc(int(sys.argv[1]) + 1) for _ in range(3)]\n"
    "from twolink_pin.cli import main\n"
    "sys.exit(main(sys.argv[2:]))\n"
)


@pytest.mark.slow
@pytest.mark.xdist_group("cmpc in several processes")
def test_cmpc_runs_in_several_processes_save_identical_files(tmp_path):
    _malloc()
    argv = ["simulate", "--controller", "cmpc", "--gravity", "10", "--tau-max", "100",
            "--duration", "1"]  # fmt: skip
    shifts = HEAP_SHIFTS[:6]
    paths = [tmp_path / f"det_{i}.csv" for i in range(len(shifts))]
    for batch in range(0, len(shifts), 3):
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _SHIFTED_CLI, str(shift), *argv, "--save", str(path)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )  # fmt: skip
            for shift, path in zip(shifts[batch : batch + 3], paths[batch : batch + 3])
        ]
        for proc in procs:
            _, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, err.decode()
    files = {path.read_bytes() for path in paths}
    assert len(files) == 1


def _cmpc_scenario() -> Scenario:
    return Scenario(
        robot=RobotSection(name="two_link", gravity=10.0),
        reference=ReferenceSection(
            q0=(-math.pi / 2, math.pi / 2), target=(math.pi / 2, -math.pi / 2)
        ),
        simulation=SimulationSection(duration=1.0),
        controllers=(
            MPCSpec(label="MPC", w0=3.5, zeta=0.9),
            CMPCSpec(label="CMPC", horizon=30, dt=0.01, tau_max=100.0),
        ),
    )


def test_sweep_with_cmpc_rows_one_job_equals_two_jobs(tmp_path):
    scenario = _cmpc_scenario()
    grid = ["controllers.cmpc.horizon=10,20,30,40"]
    one = sweep(scenario, grid, jobs=1, out=tmp_path / "one")
    two = sweep(scenario, grid, jobs=2, out=tmp_path / "two")
    assert [r.status for r in one.where(controller="CMPC")] == ["ok"] * 4
    assert one.to_csv() == two.to_csv()
    assert (tmp_path / "one/results.csv").read_bytes() == (
        tmp_path / "two/results.csv"
    ).read_bytes()


def test_dask_and_resume_with_cmpc_rows_end_with_the_same_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario = _cmpc_scenario()
    grid = ["controllers.cmpc.horizon=10,20,30,40"]
    full = sweep(scenario, grid, jobs=1, out=tmp_path / "full")
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
        dashboard_address=None, protocol="tcp://",
    )  # fmt: skip
    try:
        with distributed.Client(cluster, set_as_default=False) as client:
            on_dask = sweep(scenario, grid, client=client)
    finally:
        cluster.close()
    assert on_dask.to_csv() == full.to_csv()
    part = tmp_path / "part"
    part.mkdir()
    shutil.copy(tmp_path / "full/sweep.json", part)
    lines = (tmp_path / "full/results.csv").read_text().splitlines(keepends=True)
    (part / "results.csv").write_text("".join(lines[:3]))  # the header and two rows
    resumed = sweep(scenario, grid, jobs=1, out=part, resume=True)
    assert resumed.reused >= 1 and resumed.computed >= 3  # CMPC rows computed again
    assert (part / "results.csv").read_bytes() == (tmp_path / "full/results.csv").read_bytes()
