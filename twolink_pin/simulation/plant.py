"""The simulated plant: a robot model plus what the controller's model does not know.

A :class:`Plant` is what :func:`~twolink_pin.simulation.simulator.simulate`
integrates when the plant differs from the controller's model by more than its
URDF:

- **friction** (:class:`Friction`), a torque of the plant only: the forward
  dynamics become ``qdd = ABA(q, qd, tau - tau_f)`` with
  ``tau_f = b qd + tau_c(q, qd, tau)`` (viscous ``b`` [N m s/rad], Coulomb
  level ``tau_c`` [N m]);
- **measurement noise** (:class:`MeasurementNoise`): the controller sees
  ``q (+) n_q(t)`` and ``qd + n_v(t)``; the plant itself is never perturbed.

Another URDF (heavier links) or a payload
(:func:`twolink_pin.models.payload.add_payload`) is simply another
:class:`~twolink_pin.models.robot_model.RobotModel` in ``Plant.model``.

Coulomb friction: a Karnopp stick-slip model
--------------------------------------------
A plain ``tau_c sign(qd)`` never holds a joint: at ``qd = 0`` the sign flips
back and forth (chattering) and the joint creeps, so the dead band of a PD law
cannot be measured. We use Karnopp's model (D. Karnopp, "Computer simulation of
stick-slip friction in mechanical dynamic systems", J. Dyn. Sys. Meas. Control
107, 1985), extended to coupled joints:

- a joint with ``tau_c > 0`` and ``|qd| >= stick_velocity`` *slides*:
  its Coulomb torque is ``tau_c sign(qd)``;
- a joint inside the velocity band ``|qd| < stick_velocity`` *sticks* if the
  friction torque ``f`` needed to hold it is at most ``tau_c``. Holding means
  ``qdd_i = -qd_i / stick_time`` (the small velocity left on entering the band
  decays, so that the joint really stops instead of creeping at up to
  ``stick_velocity``); ``f`` follows from the rows of
  ``M qdd = tau - C - G - b qd - f`` with the sliding joints' accelerations
  free (a block solve with ``M``, exact for coupled joints);
- if ``|f_i| > tau_c_i`` the joint with the largest excess breaks away: it
  gets ``tau_c sign(f_i)`` (friction opposing the motion about to start), and
  the others are checked again.

The law is evaluated by :class:`~.friction_dynamics.FrictionDynamics` with
Pinocchio's RNEA, CRBA and ABA (its module says how, in few calls).

At rest under a PD/MPC law ``v = k1 e - k2 qd`` with computed torque on an
exact model, the net torque at a joint is ``M k1 e``, so a joint holds wherever
``|e| <= tau_c / (k1 M)``: that is the dead band.

Noise: a deterministic function of time
---------------------------------------
``n(t)`` is a seeded sequence of independent normal draws held constant over
``[k / rate, (k + 1) / rate)`` (zero-order hold at ``rate`` Hz). Being a
function of time, it keeps the continuous closed loop an ODE between its
switching instants (the simulator integrates each interval separately) and the
same seed gives identical runs; longer runs extend the same sequence.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError
from ..models.robot_model import RobotModel
from .friction_dynamics import FrictionDynamics

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Default half-width of Karnopp's velocity band [rad/s].
STICK_VELOCITY: float = 1e-4
#: Default decay time of the velocity of a stuck joint [s].
STICK_TIME: float = 1e-2


def _per_joint(name: str, value: ArrayLike, unit: str) -> tuple[float, ...]:
    """A scalar or a list of finite numbers >= 0, as a tuple (1 value = every joint)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ParameterError(name, value, f"a number or one number per joint [{unit}]") from error
    if arr.ndim > 1 or arr.size == 0 or isinstance(value, (bool, str)):
        raise ParameterError(name, value, f"a number or one number per joint [{unit}]")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise ParameterError(name, arr.tolist(), f"finite numbers >= 0 [{unit}]")
    return tuple(float(x) for x in arr.reshape(-1))


def _broadcast(name: str, values: tuple[float, ...], nv: int) -> Vector:
    if len(values) == 1:
        return np.full(nv, values[0])
    if len(values) != nv:
        raise ParameterError(name, list(values), f"1 value or {nv} (one per joint)")
    return np.array(values)


def _positive(name: str, value: float, unit: str) -> float:
    if isinstance(value, bool) or not (
        isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0
    ):
        raise ParameterError(name, value, f"a finite number > 0 [{unit}]")
    return float(value)


@dataclass(frozen=True)
class Friction:
    """Joint friction of the plant: viscous ``b qd`` plus Karnopp stick-slip Coulomb.

    See the module docstring for the stick-slip rules.

    Attributes:
        viscous: ``b`` [N m s/rad], a number (every joint) or one per joint, >= 0.
        coulomb: ``tau_c`` [N m], a number or one per joint, >= 0.
        stick_velocity: half-width of the band ``|qd| < stick_velocity`` [rad/s]
            in which a joint may stick (> 0).
        stick_time: time constant [s] with which the velocity of a stuck joint
            decays to zero (> 0).

    Raises:
        ParameterError: a negative, non-finite or non-numeric value.
    """

    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    stick_velocity: float = STICK_VELOCITY
    stick_time: float = STICK_TIME

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "viscous", _per_joint("friction.viscous", self.viscous, "N m s/rad")
        )
        object.__setattr__(self, "coulomb", _per_joint("friction.coulomb", self.coulomb, "N m"))
        _positive("friction.stick_velocity", self.stick_velocity, "rad/s")
        _positive("friction.stick_time", self.stick_time, "s")

    def per_joint(self, nv: int) -> tuple[Vector, Vector]:
        """``(b, tau_c)`` broadcast to ``nv`` joints (error naming the field if sizes differ)."""
        return (
            _broadcast("friction.viscous", self.viscous, nv),  # type: ignore[arg-type]
            _broadcast("friction.coulomb", self.coulomb, nv),  # type: ignore[arg-type]
        )

    @property
    def is_zero(self) -> bool:
        """True when every coefficient is zero (the plant then has no friction)."""
        return not any(self.viscous) and not any(self.coulomb)  # type: ignore[arg-type]


@dataclass(frozen=True)
class MeasurementNoise:
    """Gaussian noise on the state the controller measures (never on the plant).

    ``q_meas = q (+) n_q(t)``, ``qd_meas = qd + n_v(t)``, with
    ``n(t) = std * z_k`` for ``t`` in ``[k / rate, (k + 1) / rate)`` and ``z_k``
    independent standard normal draws from ``numpy.random.default_rng(seed)``.

    Attributes:
        q_std: standard deviation of the position noise [rad], number or per joint, >= 0.
        v_std: standard deviation of the velocity noise [rad/s], number or per joint, >= 0.
        seed: seed of the draws (an integer >= 0): the same seed gives the same run.
        rate: rate at which a new draw is taken [Hz] (> 0).

    Raises:
        ParameterError: a negative or non-finite std, a seed that is not an
            integer >= 0, a rate that is not a finite number > 0.
    """

    q_std: float | tuple[float, ...] = 0.0
    v_std: float | tuple[float, ...] = 0.0
    seed: int = 0
    rate: float = 1000.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_std", _per_joint("noise.q_std", self.q_std, "rad"))
        object.__setattr__(self, "v_std", _per_joint("noise.v_std", self.v_std, "rad/s"))
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or self.seed < 0
        ):
            raise ParameterError("noise.seed", self.seed, "an integer >= 0")
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "rate", _positive("noise.rate", self.rate, "Hz"))

    def samples(self, duration: float, nv: int) -> tuple[Matrix, Matrix]:
        """The held values over ``[0, duration]``: ``(n_q, n_v)``, each ``(K, nv)``.

        Row ``k`` holds on ``[k / rate, (k + 1) / rate)``; ``K = floor(duration rate) + 1``.
        Draws are made row by row (``q`` then ``v``), so a longer run extends the
        same sequence.
        """
        q_std = _broadcast("noise.q_std", self.q_std, nv)  # type: ignore[arg-type]
        v_std = _broadcast("noise.v_std", self.v_std, nv)  # type: ignore[arg-type]
        count = int(math.floor(duration * self.rate + 1e-9)) + 1
        z = np.random.default_rng(self.seed).standard_normal((count, 2 * nv))
        return z[:, :nv] * q_std, z[:, nv:] * v_std

    def index(self, t: ArrayLike) -> NDArray[np.int64]:
        """Row of :meth:`samples` that holds at time(s) ``t`` [s]."""
        return np.floor(np.asarray(t, dtype=float) * self.rate + 1e-9).astype(np.int64)


@dataclass(frozen=True, eq=False)
class Plant:
    """What the simulation integrates: a robot model, its friction, the measurement noise.

    Attributes:
        model: the plant's dynamics (another URDF, a payload: another
            :class:`~twolink_pin.models.robot_model.RobotModel`).
        friction: joint friction of the plant, or ``None``.
        noise: noise on the state given to the controller, or ``None``.

    Raises:
        ParameterError: ``model`` is not a RobotModel, or a per-joint friction
            or noise list does not have 1 or ``model.nv`` values.
    """

    model: RobotModel
    friction: Friction | None = None
    noise: MeasurementNoise | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, RobotModel):
            raise ParameterError("plant.model", type(self.model).__name__, "a RobotModel")
        if self.friction is not None:
            if not isinstance(self.friction, Friction):
                raise ParameterError("plant.friction", self.friction, "a Friction or None")
            self.friction.per_joint(self.model.nv)
        if self.noise is not None:
            if not isinstance(self.noise, MeasurementNoise):
                raise ParameterError("plant.noise", self.noise, "a MeasurementNoise or None")
            self.noise.samples(0.0, self.model.nv)

    @staticmethod
    def of(plant: RobotModel | Plant) -> Plant:
        """``plant`` itself, or a robot model as a Plant without friction or noise.

        What :func:`~twolink_pin.simulation.simulator.simulate` and
        :func:`~twolink_pin.simulation.batch.simulate_batch` do with their
        ``plant`` argument, once, where it enters.

        Raises:
            ParameterError: ``plant`` is neither a RobotModel nor a Plant.
        """
        if isinstance(plant, Plant):
            return plant
        if isinstance(plant, RobotModel):
            return Plant(plant)
        raise ParameterError("plant", type(plant).__name__, "a RobotModel or a Plant")

    @property
    def has_pinocchio_dynamics(self) -> bool:
        """True when the forward dynamics are Pinocchio's ABA on ``model`` itself:
        no friction, and ``model`` a :class:`RobotModel` (not a subclass that may
        change its dynamics)."""
        return not self.has_friction and type(self.model) is RobotModel

    def torques_and_ee(self, q: Matrix, v: Matrix, a: Matrix) -> tuple[Matrix, Matrix] | None:
        """Inverse dynamics ``tau = M a + C v + G`` [N m] of ``model`` and its
        end-effector positions [m] for ``N`` states in one vectorized pass, or
        ``None`` where that pass does not apply or pay off (a fast path: the
        arguments are ``(N, nq)``, ``(N, nv)``, ``(N, nv)`` float arrays, unchecked):
        the model's :meth:`~twolink_pin.models.batch_forms.BatchForms.traced_torques_and_ee`."""
        return self.model.batch.traced_torques_and_ee(q, v, a)

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def has_friction(self) -> bool:
        return self.friction is not None and not self.friction.is_zero

    def forward_dynamics_function(self) -> Callable[[Vector, Vector, Vector], Vector]:
        """``(q, qd, tau) -> qdd`` [rad/s^2] of the plant, friction included.

        Without friction this is the model's ABA itself (no overhead).
        """
        if not self.has_friction:
            return self.model.forward_dynamics
        return friction_dynamics(self.model, self.friction).acceleration  # type: ignore[arg-type]

    def friction_torque(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Vector:
        """Friction torque ``tau_f`` [N m] the plant applies at ``(q, qd)`` under ``tau``."""
        if not self.has_friction:
            return np.zeros(self.nv)
        dyn = friction_dynamics(self.model, self.friction)  # type: ignore[arg-type]
        q, v, tau = (np.asarray(x, dtype=float) for x in (q, v, tau))
        return dyn.evaluate(q, v, tau)[1]


def friction_dynamics(model: RobotModel, friction: Friction) -> FrictionDynamics:
    """The forward dynamics of ``model`` with ``friction`` (its coefficients per joint)."""
    b, tau_c = friction.per_joint(model.nv)
    return FrictionDynamics(model, b, tau_c, friction.stick_velocity, friction.stick_time)
