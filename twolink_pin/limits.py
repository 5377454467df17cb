"""Resource limits: every size that a user's number drives, estimated before it is allocated.

The generic bounds on memory and time that inputs (durations, sample periods,
control rates, replay speeds, URDF files) can ask for; an estimate of one
component's cost lives beside that component (the constrained MPC's QP in
:mod:`twolink_pin.controllers.constrained_mpc_cost`, the minimum-time problem in
:mod:`twolink_pin.studies.min_time`), and a run is checked once, where it is
prepared (:mod:`twolink_pin.studies.run_costs`). Each check
estimates the cost *before* anything is allocated or parsed and raises the
project's error naming the parameter, what it would cost and what fits. The
names in the messages are the caller's (``"duration"`` in the library,
``"--duration"`` from the CLI), so that a user reads the flag they typed.

Budgets (constants below):

- samples of a simulation: at most :data:`MAX_SAMPLE_BYTES` (2 GB) of arrays,
  estimated by :func:`sample_bytes` from the joint counts (calibrated with
  ``tracemalloc`` on the peak of :func:`twolink_pin.simulate` for 2-, 4-, 6-
  and 7-coordinate robots) and the file being made (CSV text costs about 52
  bytes per value, NPZ 14);
- zero-order-hold control: at least one control period in the run and at most
  :data:`MAX_CONTROL_PERIODS` (:func:`check_control_periods`);
- continuous control: at most :data:`MAX_INTEGRATION_STEPS`, estimated from the
  fastest closed-loop pole, which bounds the integrator's stable step
  (:func:`check_integration_steps`);
- replays: their speed, length and animation size are bounded beside the
  replay, in :mod:`twolink_pin.visualization.replay_limits`;
- sweeps: the table of rows held in memory is bounded beside the sweep's store,
  in :mod:`twolink_pin.studies.sweep_store` (``check_sweep_rows``);
- URDF files: at most :data:`MAX_URDF_BYTES` and :data:`MAX_URDF_LINKS` links,
  counted on the raw bytes before any parser runs (:func:`check_urdf_file`):
  Pinocchio's parser takes time quadratic in the number of links (0.2 s for
  5000, 3 s for 20000, minutes for 200000) and cannot be interrupted.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from .exceptions import ParameterError, UrdfError

__all__ = [
    "CSV_BYTES_PER_VALUE",
    "MAX_CONTROL_PERIODS",
    "MAX_INTEGRATION_STEPS",
    "MAX_PAYLOAD",
    "MAX_SAMPLES",
    "MAX_SAMPLE_BYTES",
    "MAX_URDF_BYTES",
    "MAX_URDF_LINKS",
    "NPZ_BYTES_PER_VALUE",
    "fastest_pole",
    "check_control_periods",
    "check_integration_steps",
    "check_reference_steps",
    "check_sample_count",
    "check_sample_memory",
    "check_urdf_file",
    "format_bytes",
    "sample_bytes",
]

# ------------------------------------------------------------------ simulation
#: Largest memory for the samples of one run (arrays of the simulation and of its file) [bytes].
MAX_SAMPLE_BYTES: int = 2 * 10**9
#: Largest number of recorded samples, whatever the robot (a first check that needs no model).
MAX_SAMPLES: int = 10_000_000
#: Floats per output sample at the simulation's peak: ``a + b nq + c nv``. Measured
#: with ``tracemalloc`` (peak of ``simulate``, 8 s and 20 s runs; the 8-s runs bind):
#: 34.2 floats for the two-link arm (nq = nv = 2), 36.7 for the continuous double
#: pendulum (4, 2), 83.2 for UR5 (6, 6), 99.2 for Panda (7, 7); rounded up.
SIMULATION_FLOATS: tuple[int, int, int] = (11, 2, 11)
#: Peak bytes per value of the CSV text (``Trajectory.csv_bytes``: text buffer, string, bytes).
CSV_BYTES_PER_VALUE: int = 52
#: Peak bytes per value of the NPZ form (``Trajectory.npz_bytes``).
NPZ_BYTES_PER_VALUE: int = 14
#: Largest number of zero-order-hold periods in one run (each costs ~20 us of Python: ~20 s).
MAX_CONTROL_PERIODS: int = 1_000_000

#: Most integrator steps a run may be expected to take (about 100 us each here: ~2 minutes).
MAX_INTEGRATION_STEPS: int = 1_000_000
#: Integrator steps per period of a sine reference tracked continuously, at ``rtol =
#: 1e-6``; measured 11-12 (1 to 1000 Hz, amplitudes 0.01 to 0.5 rad), 18 at 1 Hz. A
#: fifth-order method takes ``rtol^(-1/5)`` more (44 at 1e-9, measured).
STEPS_PER_SINE_PERIOD: float = 18.0
#: Steps per unit of ``duration x fastest pole`` [1/rad]: an explicit Dormand-Prince 5(4)
#: step is stable up to ``h |s| ~ 3.3`` on the negative real axis; measured 1 step per 3.3
#: (overdamped, zeta = 1e4) to 5.6 (w0 = 1e4) rad of the fastest pole.
STEPS_PER_RADIAN: float = 1.0 / 3.3

#: Heaviest payload [kg] of a plant (``plant.payload``, ``--payload``, ``add_payload``):
#: ten tonnes, beyond any arm.
MAX_PAYLOAD: float = 1e4

# ----------------------------------------------------------------------- URDFs
#: Largest URDF file read [bytes] (example-robot-data's largest, tiago_dual, is 211 kB).
MAX_URDF_BYTES: int = 10 * 10**6
#: Most ``<link>`` elements in a URDF (tiago_dual has 130).
MAX_URDF_LINKS: int = 5000
_LINK_TAG = re.compile(rb"<link[\s/>]")


def format_bytes(n: float) -> str:
    """``1.3e10`` -> ``"13 GB"`` (decimal units, two significant digits)."""
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.2g} {unit}"
    return f"{n:.0f} bytes"


def _check_positive(name: str, value: float, unit: str) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0):
        raise ParameterError(name, value, f"a finite number > 0 [{unit}]")


def check_sample_count(
    duration: float, output_dt: float, *, duration_name: str = "duration"
) -> int:
    """Number of samples ``floor(duration / output_dt) + 1``, at most :data:`MAX_SAMPLES`.

    Raises:
        ParameterError: more samples than :data:`MAX_SAMPLES` (named ``duration_name``).
    """
    _check_positive(duration_name, duration, "s")
    _check_positive("output step", output_dt, "s")
    ratio = duration / output_dt
    if not math.isfinite(ratio) or ratio > MAX_SAMPLES:
        raise ParameterError(
            duration_name,
            duration,
            f"at most {MAX_SAMPLES:.0e} output samples: duration / output step "
            f"= {ratio:.3g} (output step {output_dt:g} s)",
        )
    return int(math.floor(ratio + 1e-9)) + 1


def sample_bytes(n_samples: int, nq: int, nv: int, file_suffix: str | None = None) -> int:
    """Estimated peak memory [bytes] of a run of ``n_samples`` samples.

    The simulation's arrays (:data:`SIMULATION_FLOATS`) plus, when a file of
    suffix ``.csv`` or ``.npz`` is made from it, that file's form in memory.
    """
    a, b, c = SIMULATION_FLOATS
    per_sample = 8 * (a + b * nq + c * nv)
    values = 1 + 2 * nq + 2 * nv + 3  # t, q, v, tau, q_ref, ee: the file's columns
    if file_suffix == ".csv":
        per_sample += CSV_BYTES_PER_VALUE * values
    elif file_suffix == ".npz":
        per_sample += NPZ_BYTES_PER_VALUE * (values + 2 * nv)  # + v_cmd, error
    return int(n_samples) * per_sample


def check_sample_memory(
    duration: float,
    output_dt: float,
    nq: int,
    nv: int,
    *,
    file_suffix: str | None = None,
    duration_name: str = "duration",
    step_name: str = "output_dt",
) -> int:
    """Refuse a run whose samples would need more than :data:`MAX_SAMPLE_BYTES`.

    Returns the estimate [bytes].

    Raises:
        ParameterError: named ``duration_name``, saying what the run needs, the
            longest duration that fits, and to raise ``step_name`` instead.
    """
    n = check_sample_count(duration, output_dt, duration_name=duration_name)
    need = sample_bytes(n, nq, nv, file_suffix)
    if need <= MAX_SAMPLE_BYTES:
        return need
    per_sample = need / n
    longest = _round_down((MAX_SAMPLE_BYTES / per_sample - 1) * output_dt)
    joints = f"{nv} joint{'s' if nv != 1 else ''}" + (f" (nq = {nq})" if nq != nv else "")
    made = f" and its {file_suffix} file need" if file_suffix else " needs"
    raise ParameterError(
        duration_name,
        duration,
        f"at most {format_bytes(MAX_SAMPLE_BYTES)} of samples: with {joints}, one sample "
        f"every {output_dt:g} s, the run{made} ~{format_bytes(need)}; "
        f"lower {duration_name} (at most {longest:g} s) or raise {step_name}",
    )


def _round_down(x: float, digits: int = 4) -> float:
    """``x`` rounded down to ``digits`` significant digits (a bound quoted must hold)."""
    if x <= 0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.floor(x / scale) * scale


def check_control_periods(
    duration: float,
    control_rate: float,
    *,
    rate_name: str = "control_rate",
    duration_name: str = "duration",
) -> int:
    """Number of zero-order-hold periods ``ceil(duration x rate)``: at least 1, at most
    :data:`MAX_CONTROL_PERIODS`.

    Raises:
        ParameterError: named ``rate_name``, with the accepted range of rates.
    """
    _check_positive(duration_name, duration, "s")
    _check_positive(rate_name, control_rate, "Hz")
    periods = duration * control_rate
    lowest = 1.0 / duration
    highest = MAX_CONTROL_PERIODS / duration
    accepted = f"{lowest:.3g}..{highest:.3g} Hz for {duration_name} {duration:g} s"
    if not math.isfinite(periods) or periods > MAX_CONTROL_PERIODS:
        raise ParameterError(
            rate_name,
            control_rate,
            f"at most {MAX_CONTROL_PERIODS:.0e} control periods in the run "
            f"(each costs ~20 us of Python): {periods:.3g} periods; rates {accepted}",
        )
    n = int(math.ceil(periods - 1e-9))
    if n < 1:
        raise ParameterError(
            rate_name,
            control_rate,
            f"at least one control period in the run: the period {1.0 / control_rate:.3g} s "
            f"is longer than {duration_name} {duration:g} s; rates {accepted}",
        )
    return n


def fastest_pole(k1, k2) -> float:
    """Largest ``|s|`` [rad/s] over the joints' closed loops ``s^2 + k2 s + k1`` (Eq. 19)."""
    import numpy as np

    k1, k2 = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
    disc = k2**2 - 4.0 * k1
    over = (k2 + np.sqrt(np.maximum(disc, 0.0))) / 2.0
    return float(np.max(np.where(disc > 0.0, over, np.sqrt(k1))))


def check_integration_steps(
    duration: float, pole: float, *, duration_name: str = "duration", tuning: str = "the gains"
) -> float:
    """Refuse a continuous-control run expected to take more than :data:`MAX_INTEGRATION_STEPS`.

    The adaptive integrator's step is bounded by stability: about ``3.3 / |s|``
    for the fastest closed-loop pole ``s`` (:func:`fastest_pole`), so a run needs
    ``~ duration |s| / 3.3`` steps whatever the tolerances. Returns that estimate.

    Raises:
        ParameterError: named ``duration_name``, with the longest duration that
            fits and the advice to soften ``tuning``.
    """
    steps = duration * pole * STEPS_PER_RADIAN
    if steps <= MAX_INTEGRATION_STEPS:
        return steps
    longest = _round_down(MAX_INTEGRATION_STEPS / (pole * STEPS_PER_RADIAN))
    raise ParameterError(
        duration_name,
        duration,
        f"at most {MAX_INTEGRATION_STEPS:.0e} integrator steps: the fastest closed-loop pole, "
        f"{pole:.3g} rad/s, limits each step to ~{1.0 / (pole * STEPS_PER_RADIAN):.2g} s, so the "
        f"run needs ~{steps:.2g} steps; lower {duration_name} (at most {longest:g} s) or "
        f"soften {tuning}",
    )


def check_reference_steps(
    duration: float, frequency: float, rtol: float, *, frequency_name: str = "frequency"
) -> float:
    """Refuse a continuous run whose sine reference asks for more than
    :data:`MAX_INTEGRATION_STEPS` (:data:`STEPS_PER_SINE_PERIOD` per period, scaled
    by ``(1e-6 / rtol)^(1/5)``). Returns the estimate.

    Raises:
        ParameterError: named ``frequency_name``, with the highest frequency that fits.
    """
    per_period = STEPS_PER_SINE_PERIOD * max(1.0, (1e-6 / rtol) ** 0.2)
    steps = duration * frequency * per_period
    if steps <= MAX_INTEGRATION_STEPS:
        return steps
    highest = _round_down(MAX_INTEGRATION_STEPS / (duration * per_period))
    raise ParameterError(
        frequency_name,
        frequency,
        f"at most {MAX_INTEGRATION_STEPS:.0e} integrator steps: ~{per_period:.3g} steps per "
        f"period of the reference, {duration * frequency:.3g} periods in {duration:g} s, "
        f"~{steps:.2g} steps; at most {highest:g} Hz for this duration",
    )


def check_urdf_file(path: str | Path) -> int:
    """Refuse a URDF above :data:`MAX_URDF_BYTES` or :data:`MAX_URDF_LINKS` links, unparsed.

    The size comes from the file system and the links are counted as
    ``<link`` tags in the raw bytes (comments included: an upper bound), so
    that nothing of the file reaches a parser. Returns the size [bytes].

    Raises:
        UrdfError: the file is too large or has too many links.
    """
    path = Path(path)
    try:
        size = os.stat(path).st_size
    except OSError as error:
        raise UrdfError(path, f"cannot read it ({error.strerror or error})") from error
    if size > MAX_URDF_BYTES:
        raise UrdfError(
            path,
            f"it is {format_bytes(size)}: at most {format_bytes(MAX_URDF_BYTES)} is read "
            "(URDFs of real robots are below 1 MB; meshes belong in separate files)",
        )
    try:
        data = path.read_bytes()
    except OSError as error:
        raise UrdfError(path, f"cannot read it ({error.strerror or error})") from error
    links = len(_LINK_TAG.findall(data))
    if links > MAX_URDF_LINKS:
        raise UrdfError(
            path,
            f"it has {links} <link> elements: at most {MAX_URDF_LINKS} are accepted "
            "(Pinocchio's parser takes time quadratic in the number of links)",
        )
    return size
