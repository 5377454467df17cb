"""The forward dynamics and the shooting step of the minimum-time problem as CasADi expressions.

``pinocchio.casadi`` is not in the ``pin`` wheel. The robot's dynamics enter
CasADi instead through the one RNEA of the project: Pinocchio's recursion
traced once on symbols with the model's numbers folded in
(:mod:`twolink_pin.models.batch_dynamics`, :mod:`twolink_pin.models.tracing`),
whose straight-line operations (``+``, ``-``, ``*``, ``sin``, ``cos``) are
evaluated here on CasADi ``SX`` scalars. From the inverse dynamics
``tau = ID(q, v, a) = M(q) a + b(q, v)`` (Guechi et al., Eq. 6, with
``b = C(q, v) + G(q)``), linear in ``a``:

.. math::

    M(q) = \\frac{\\partial\\, ID}{\\partial a}, \\qquad
    b(q, v) = ID(q, v, 0), \\qquad
    \\ddot q = M(q)^{-1} (\\tau - b(q, v)),

``M^{-1}`` by CasADi's symbolic solve (minor expansion up to 3 joints, QR
beyond). The forward dynamics agree with ``pinocchio.aba`` to 1e-12
(``tests/test_shooting_dynamics.py``), and CasADi differentiates them exactly
(forward and reverse mode, any order): IPOPT gets exact first derivatives with
no Python in its loop.

The shooting step ``(x, tau, h) -> x(h)``, ``x = (q, v)``, is ``substeps``
classical Runge-Kutta steps of ``xdot = (v, qdd)`` with the torque held (a
zero-order hold, as the simulator applies it).
"""

from __future__ import annotations

from typing import Any

import pinocchio as pin

from ..exceptions import ParameterError
from ..models.batch_dynamics import BatchInverseDynamics
from ..models.tracing import Tape


def supports(model: pin.Model) -> bool:
    """True when the model's dynamics can be written here: a configuration that is a
    vector (``nq == nv``) of revolute or prismatic joints."""
    return model.nq == model.nv and BatchInverseDynamics.supports(model)


def inverse_dynamics_function(model: pin.Model) -> Any:
    """``tau = ID(q, v, a)`` as a CasADi ``Function`` of three ``nv``-vectors (SX).

    Raises:
        ParameterError: a model that :func:`supports` refuses.
    """
    import casadi as ca

    if not supports(model):
        kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
        raise ParameterError(
            "robot", kinds, "revolute or prismatic joints, a configuration that is a vector"
        )
    n = model.nv
    tape = Tape()
    q = [tape.input(f"q{i}") for i in range(n)]
    v = [tape.input(f"v{i}") for i in range(n)]
    a = [tape.input(f"a{i}") for i in range(n)]
    tau, _ = BatchInverseDynamics(model)._recursion(q, v, a)
    names = [tape.value(t) for t in tau]
    body, _ = tape.lines(names)
    source = "\n".join(
        [
            "def inverse_dynamics(q, v, a):",
            f"    {', '.join(x.name for x in q)}, = q",
            f"    {', '.join(x.name for x in v)}, = v",
            f"    {', '.join(x.name for x in a)}, = a",
            *body,
            f"    return [{', '.join(names)}]",
        ]
    )
    namespace: dict[str, Any] = {"cos": ca.cos, "sin": ca.sin, **tape.constants}
    exec(compile(source, "<shooting_dynamics>", "exec"), namespace)  # noqa: S102
    qs, vs, as_ = (ca.SX.sym(name, n) for name in ("q", "v", "a"))
    scalars = [[x[i] for i in range(n)] for x in (qs, vs, as_)]
    out = ca.vertcat(*namespace["inverse_dynamics"](*scalars))
    return ca.Function("inverse_dynamics", [qs, vs, as_], [out])


def forward_dynamics_function(model: pin.Model) -> Any:
    """``xdot = (v, M(q)^-1 (tau - b(q, v)))`` as a CasADi ``Function`` of ``x = (q, v)``
    and ``tau`` (SX; see the module docstring)."""
    import casadi as ca

    n = model.nv
    inverse = inverse_dynamics_function(model)
    q, v, a, tau = (ca.SX.sym(name, n) for name in ("q", "v", "a", "tau"))
    id_expr = inverse(q, v, a)
    mass = ca.jacobian(id_expr, a)  # exact: ID is linear in a
    bias = ca.substitute(id_expr, a, ca.DM.zeros(n))
    qdd = ca.solve(mass, tau - bias)
    return ca.Function("forward_dynamics", [ca.vertcat(q, v), tau], [ca.vertcat(v, qdd)])


def shooting_step(model: pin.Model, substeps: int) -> Any:
    """``(x, tau, h) -> x(h)``: ``substeps`` RK4 steps of :func:`forward_dynamics_function`."""
    import casadi as ca

    n = model.nv
    f = forward_dynamics_function(model)
    x0, tau, h = ca.SX.sym("x", 2 * n), ca.SX.sym("tau", n), ca.SX.sym("h")
    x, hs = x0, h / substeps
    for _ in range(substeps):
        k1 = f(x, tau)
        k2 = f(x + 0.5 * hs * k1, tau)
        k3 = f(x + 0.5 * hs * k2, tau)
        k4 = f(x + hs * k3, tau)
        x = x + hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("shooting_step", [x0, tau, h], [x])
