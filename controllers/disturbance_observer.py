"""An observer of the acceleration the model failed to predict (offset-free MPC).

Under computed torque (Guechi et al., Eq. 8) with an exact model the robot is
``qdd = v`` (Eq. 10). With a model whose masses, payload or friction differ
from the plant's it is

.. math::

    \\ddot q = M_m(q)^{-1} (\\tau - h_m(q, \\dot q)) + d = v + d ,

``d`` [rad/s^2] being the acceleration the model does not predict. It is
estimated from successive measured states and the torque applied in between:

1. **prediction**: the model's own forward dynamics
   ``qdd = M_m^-1 (tau_{k-1} - h_m)`` integrated from the measured state at
   ``t_{k-1}`` over the control period with the held torque ``tau_{k-1}`` (RK4,
   steps of at most :data:`MAX_PREDICTION_STEP`), giving the velocity
   ``qd_pred`` the model expects at ``t_k``;
2. **innovation**: ``d_k = (qd_k - qd_pred) / (t_k - t_{k-1})``, the mean of
   ``d`` over the period (a velocity difference, not a second difference of
   positions: one differentiation less, so less noise);
3. **filter**: ``d^_k = d^_{k-1} + (1 - exp(-dt / T)) (d_k - d^_{k-1})``, a
   first-order low-pass of time constant ``T`` [s] (the observer of the model
   ``d' = 0`` with a velocity measurement).

Why the model's prediction rather than ``qd_{k-1} + dt v_{k-1}``: under a
zero-order hold the torque is constant over the period but ``M(q)`` and
``h(q, qd)`` are not, so even an exact model does not give ``qdd = v``
exactly inside the period. Predicting with the model's dynamics makes ``d^``
zero (to the integrators' tolerance) when model and plant agree, so an
offset-free controller then behaves as the plain one; only what the model
really fails to predict is estimated.

At rest with a constant model error, ``d^ -> -M_m^-1 (tau - G_m)``: the
acceleration that the model thinks the held torque should give but that the
plant does not show.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .dynamics import RobotDynamics
from .exceptions import InvalidParameterError

Vector = NDArray[np.float64]

#: Longest RK4 step [s] of the model's prediction over one control period: with an exact
#: model the estimate then stays within about 1e-6 rad/s^2 of zero on the paper's maneuver
#: (RK4's error falls as the fourth power of the step: 4e-5 at 2.5 ms).
MAX_PREDICTION_STEP: float = 1e-3
#: Most RK4 steps per prediction (a longer control period takes longer steps).
MAX_PREDICTION_STEPS: int = 40


@runtime_checkable
class DynamicsFunctions(Protocol):
    """The model's ``M(q)``, ``C(q, v) + G(q)`` and ``q (+) dq`` as three functions with
    fewer Python calls than its methods (no argument checks, no copies) and the same numbers.
    """

    def dynamics_functions(
        self,
    ) -> (
        tuple[
            Callable[[Vector], NDArray[np.float64]],
            Callable[[Vector, Vector], Vector],
            Callable[[Vector, Vector], Vector],
        ]
        | None
    ):
        """``(mass_matrix(q), bias(q, v), integrate(q, dq))``, or ``None`` for the model's
        own methods. Their results are read before the next call of the same function."""
        ...


class AccelerationDisturbanceObserver:
    """``d^`` [rad/s^2] in ``qdd = v + d`` from measured states (see the module docstring).

    Args:
        model: the controller's model (``mass_matrix``, ``nonlinear_effects``;
            ``integrate`` for robots whose configuration is not a vector).
        time_constant: ``T`` [s] of the first-order filter (> 0).
        functions: where the model's ``M``, bias and ``integrate`` come from with fewer
            Python calls (:class:`DynamicsFunctions`, the same numbers); ignored when it
            does not have that capability or gives ``None``.

    Raises:
        InvalidParameterError: ``time_constant`` not a finite number > 0.
    """

    def __init__(
        self, model: RobotDynamics, time_constant: float, functions: object = None
    ) -> None:
        ok = isinstance(time_constant, (int, float, np.floating)) and not isinstance(
            time_constant, bool
        )
        if not (ok and math.isfinite(time_constant) and time_constant > 0):
            raise InvalidParameterError(
                "disturbance_time_constant", time_constant, "a finite number > 0 [s]"
            )
        self.model = model
        self.time_constant = float(time_constant)
        self._integrate = getattr(model, "integrate", None)
        self._functions = functions if isinstance(functions, DynamicsFunctions) else None
        self.reset()

    def reset(self) -> None:
        """Forget the estimate and the last measurement (``d^ = 0``)."""
        self.estimate: Vector = np.zeros(int(self.model.nv))
        self._last: tuple[float, Vector, Vector, Vector] | None = None

    def update(self, t: float, q: Vector, v: Vector) -> Vector:
        """The estimate at ``t`` [s] from the state ``(q, v)`` measured there.

        Uses the state and torque of the last :meth:`record`; returns the
        current estimate unchanged before the first one or when no time passed.
        """
        if self._last is None:
            return self.estimate
        t0, q0, v0, tau = self._last
        dt = float(t) - t0
        if dt <= 0.0:
            return self.estimate
        v_pred = self.predict_velocity(q0, v0, tau, dt)
        innovation = (np.asarray(v, dtype=float) - v_pred) / dt
        gain = -math.expm1(-dt / self.time_constant)
        self.estimate = self.estimate + gain * (innovation - self.estimate)
        return self.estimate

    def record(self, t: float, q: Vector, v: Vector, tau: Vector) -> None:
        """The state measured at ``t`` and the torque applied from then on."""
        self._last = (float(t), np.array(q, dtype=float), np.array(v, dtype=float), np.array(tau))

    def predict_velocity(self, q: Vector, v: Vector, tau: Vector, dt: float) -> Vector:
        """The model's velocity after ``dt`` [s] under the constant torque ``tau`` (RK4).

        Each stage's ``M(q)^-1 (tau - C(q, v) - G(q))`` is solved by LAPACK's ``gesv``
        called as ``np.linalg.solve`` calls it, without its wrapper (the same bits, a
        sixth of the cost), with ``M`` and the bias from the :class:`DynamicsFunctions`
        given, if any. Where that gives a non-finite velocity (a singular ``M``, a
        diverging state) the prediction is made again with ``np.linalg.solve`` and the
        model's methods: their result, warnings and errors.
        """
        direct = None if self._functions is None else self._functions.dynamics_functions()
        with np.errstate(all="ignore"):
            fast = self._predict(q, v, tau, dt, _solve, direct)
        if (_solve is np.linalg.solve and direct is None) or np.isfinite(fast).all():
            return fast
        return self._predict(q, v, tau, dt, np.linalg.solve, None)

    def _predict(self, q, v, tau, dt: float, solve, direct) -> Vector:
        """RK4 with ``solve`` and ``direct`` (:class:`DynamicsFunctions`) or the model's methods."""
        steps = min(MAX_PREDICTION_STEPS, max(1, math.ceil(dt / MAX_PREDICTION_STEP - 1e-9)))
        h = dt / steps
        # The scalar factors once (``0.5 * h * k`` is ``(0.5 * h) * k``: the same bits).
        half, sixth = 0.5 * h, h / 6.0
        model = self.model
        if direct is not None:
            mass_matrix, bias, step = direct
        else:
            mass_matrix, bias = model.mass_matrix, model.nonlinear_effects
            step = operator.add if self._integrate is None else self._integrate
        for _ in range(steps):
            k1v = solve(mass_matrix(q), tau - bias(q, v))
            k2q = v + half * k1v
            qk = step(q, half * v)
            k2v = solve(mass_matrix(qk), tau - bias(qk, k2q))
            k3q = v + half * k2v
            qk = step(q, half * k2q)
            k3v = solve(mass_matrix(qk), tau - bias(qk, k3q))
            k4q = v + h * k3v
            qk = step(q, h * k3q)
            k4v = solve(mass_matrix(qk), tau - bias(qk, k4q))
            q = step(q, sixth * (v + 2.0 * k2q + 2.0 * k3q + k4q))
            v = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        return v

    def _step(self, q: Vector, dq: Vector) -> Vector:
        return self._integrate(q, dq) if self._integrate is not None else q + dq


def _solve_kernel():
    """``np.linalg.solve``'s gufunc for one right-hand side (``A x = b``, ``b`` a vector),
    or ``np.linalg.solve`` itself where this numpy does not have it."""
    try:
        from numpy.linalg import _umath_linalg

        kernel = _umath_linalg.solve1
    except (ImportError, AttributeError):
        return np.linalg.solve
    return kernel


_solve = _solve_kernel()
