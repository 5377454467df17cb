"""Forward dynamics with viscous and Karnopp stick-slip friction, in few calls.

The law is the one stated in :mod:`twolink_pin.simulation.plant` (Karnopp, 1985,
extended to coupled joints): ``qdd = ABA(q, qd, tau - tau_f)`` with
``tau_f = b qd + tau_c(q, qd, tau)``; a joint with ``tau_c > 0`` and
``|qd| < stick_velocity`` sticks (``qdd_i = -qd_i / stick_time``) while the
friction ``f_i`` needed to hold it is at most ``tau_c_i``; otherwise the joint
with the largest excess ``|f_i| / tau_c_i`` breaks away with
``tau_c sign(f_i)`` and the others are checked again.

It is evaluated at every integrator stage, so it is written with the fewest
calls, every product of the inertia matrix with an acceleration left to
Pinocchio's RNEA (``M a + C qd + G = RNEA(q, qd, a)``):

- no joint in the band: one ``ABA(q, qd, tau - b qd - tau_c sign(qd))``;
- stuck set ``S``, free set ``F``, ``d = tau - b qd``: with ``a_S = -qd_S /
  stick_time`` and ``a_F = 0``, ``RNEA(q, qd, a) = M_{:S} a_S + C + G``, so the
  free joints' rows of ``M qdd = d - f`` give
  ``M_FF qdd_F = d_F - tau_c sign(qd_F) - RNEA(q, qd, a)_F`` (a division for
  one free joint, else a solve with the CRBA's block); the holding torques are
  ``f_S = d_S - RNEA(q, qd, qdd)_S``;
- every joint broken free: ``ABA(q, qd, d - f)``.

:meth:`FrictionDynamics.evaluate` does this with numpy for any number of
joints. For two joints, while :func:`twolink_pin.fast_paths.enabled`, the same
operations run on plain floats (a fast path: no index arrays, no masks, one
small array per Pinocchio call): every value is the same IEEE operation on the
same operands as in the numpy form, and the Pinocchio calls get the same
arguments, so both forms give the same numbers to the bit
(``tests/test_friction_dynamics.py`` checks it on random stuck, sliding and breakaway states).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .. import fast_paths
from ..models.robot_model import RobotModel

Vector = NDArray[np.float64]


def _sign(x: float) -> float:
    """``numpy.sign`` of a float: 1.0, -1.0, 0.0 (also for -0.0) or NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


class FrictionDynamics:
    """Forward dynamics of ``model`` with viscous ``b`` and stick-slip Coulomb ``tau_c``.

    Args:
        model: the plant's dynamics.
        viscous: ``b`` [N m s/rad], one per joint.
        coulomb: ``tau_c`` [N m], one per joint (0: no Coulomb friction there).
        stick_velocity: half-width of the sticking band [rad/s] (> 0).
        stick_time: decay time of a stuck joint's velocity [s] (> 0).
    """

    def __init__(
        self,
        model: RobotModel,
        viscous: Vector,
        coulomb: Vector,
        stick_velocity: float,
        stick_time: float,
    ) -> None:
        self.model = model
        self.nv = int(model.nv)
        self.b = np.array(viscous, dtype=float).reshape(self.nv)
        self.tau_c = np.array(coulomb, dtype=float).reshape(self.nv)
        self.has_coulomb = bool(np.any(self.tau_c > 0.0))
        self.stick_velocity = float(stick_velocity)
        self.stick_rate = 1.0 / float(stick_time)
        self._pin_model, self._data = model.model, model.model.createData()
        #: Joints with Coulomb friction (the only ones that may stick).
        self._coulomb_joints = [i for i in range(self.nv) if self.tau_c[i] > 0.0]
        self._two = self.nv == 2 and fast_paths.enabled()
        if self._two:
            self._b0, self._b1 = self.b.tolist()
            self._c0, self._c1 = self.tau_c.tolist()

    def acceleration(self, q: Vector, v: Vector, tau: Vector) -> Vector:
        """``qdd`` [rad/s^2] under the applied torque ``tau`` [N m]."""
        if not self.has_coulomb:
            return pin.aba(self._pin_model, self._data, q, v, tau - self.b * v)
        if self._two:
            return self._two_joints(q, v, tau, False)[0]
        return self._any_joints(q, v, tau)[0]

    def evaluate(self, q: Vector, v: Vector, tau: Vector) -> tuple[Vector, Vector]:
        """``(qdd, tau_f)``: acceleration [rad/s^2] and total friction torque [N m]."""
        if self._two:
            return self._two_joints(q, v, tau, True)  # type: ignore[return-value]
        return self._any_joints(q, v, tau)

    # ------------------------------------------------------------- any joints
    def _any_joints(self, q: Vector, v: Vector, tau: Vector) -> tuple[Vector, Vector]:
        """The law with numpy, for any number of joints (the plain form)."""
        model, data = self._pin_model, self._data
        tau_c = self.tau_c
        viscous = self.b * v
        driven = tau - viscous
        coulomb = tau_c * np.sign(v)
        band = self.stick_velocity
        velocities = v.tolist()
        stuck = [i for i in self._coulomb_joints if -band < velocities[i] < band]
        M = None
        while stuck:
            free = [i for i in range(self.nv) if i not in stuck]
            qdd = np.zeros(self.nv)
            qdd[stuck] = -v[stuck] * self.stick_rate
            if free:
                rhs = driven[free] - coulomb[free] - pin.rnea(model, data, q, v, qdd)[free]
                if M is None:
                    M = pin.crba(model, data, q)
                if len(free) == 1:
                    qdd[free] = rhs / M[free[0], free[0]]
                else:
                    qdd[free] = np.linalg.solve(M[np.ix_(free, free)], rhs)
            # Holding torque of the stuck joints: rows S of M qdd = d - f.
            hold = driven[stuck] - pin.rnea(model, data, q, v, qdd)[stuck]
            excess = np.abs(hold) / tau_c[stuck]
            worst = int(np.argmax(excess))
            if excess[worst] <= 1.0:
                coulomb[stuck] = hold
                return qdd, viscous + coulomb
            joint = stuck.pop(worst)
            coulomb[joint] = tau_c[joint] * np.sign(hold[worst])
        qdd = pin.aba(model, data, q, v, driven - coulomb)
        return qdd, viscous + coulomb

    # ------------------------------------------------------------- two joints
    def _two_joints(
        self, q: Vector, v: Vector, tau: Vector, with_torque: bool
    ) -> tuple[Vector, Vector | None]:
        """:meth:`_any_joints` for two joints on floats (the same operations, the same bits)."""
        model, data = self._pin_model, self._data
        v0, v1 = v.tolist()
        t0, t1 = tau.tolist()
        b0, b1, c0, c1 = self._b0, self._b1, self._c0, self._c1
        f0, f1 = b0 * v0, b1 * v1  # viscous
        d0, d1 = t0 - f0, t1 - f1  # driven
        s0, s1 = c0 * _sign(v0), c1 * _sign(v1)  # Coulomb
        band = self.stick_velocity
        stuck0 = c0 > 0.0 and -band < v0 < band
        stuck1 = c1 > 0.0 and -band < v1 < band
        if stuck0 and stuck1:
            rate = self.stick_rate
            qdd = np.array([-v0 * rate, -v1 * rate])
            r0, r1 = pin.rnea(model, data, q, v, qdd).tolist()
            h0, h1 = d0 - r0, d1 - r1
            e0, e1 = abs(h0) / c0, abs(h1) / c1
            # numpy.argmax: the first of equal values, the first NaN.
            worst = 1 if (e1 > e0 or (e1 != e1 and e0 == e0)) else 0
            if (e1 if worst else e0) <= 1.0:
                return qdd, (np.array([f0 + h0, f1 + h1]) if with_torque else None)
            if worst:
                s1, stuck1 = c1 * _sign(h1), False
            else:
                s0, stuck0 = c0 * _sign(h0), False
        if stuck0 or stuck1:
            joint = 0 if stuck0 else 1
            qdd = np.zeros(2)
            qdd[joint] = -(v1 if joint else v0) * self.stick_rate
            r = pin.rnea(model, data, q, v, qdd).tolist()
            diagonal = pin.crba(model, data, q).item(1 - joint, 1 - joint)
            if joint:
                qdd[0] = (d0 - s0 - r[0]) / diagonal
            else:
                qdd[1] = (d1 - s1 - r[1]) / diagonal
            hold = (d1 if joint else d0) - pin.rnea(model, data, q, v, qdd).item(joint)
            limit = c1 if joint else c0
            if abs(hold) / limit <= 1.0:
                if not with_torque:
                    return qdd, None
                if joint:
                    return qdd, np.array([f0 + s0, f1 + hold])
                return qdd, np.array([f0 + hold, f1 + s1])
            if joint:
                s1 = c1 * _sign(hold)
            else:
                s0 = c0 * _sign(hold)
        qdd = pin.aba(model, data, q, v, np.array([d0 - s0, d1 - s1]))
        return qdd, (np.array([f0 + s0, f1 + s1]) if with_torque else None)


__all__ = ["FrictionDynamics"]
