"""CasADi callbacks of the minimum-time problem (:mod:`twolink_pin.studies.min_time`).

- :func:`shooting_callback`: the shooting map ``(x, tau, h) -> x(h)`` of a
  ``_RK4Shooting`` (RK4 steps of Pinocchio's ABA) as a CasADi function, with
  its exact Jacobian (``pinocchio.computeABADerivatives`` through the stages);
- :func:`stop_callback` and :func:`stop_requests`: a stop signal (Ctrl-C,
  SIGTERM, SIGHUP) during the IPOPT solve stops IPOPT at its next iteration
  and is raised once the solve has returned.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np


def shooting_callback(shooting):
    """CasADi functions for the shooting map and its Jacobian (kept alive by the caller)."""
    import casadi as ca

    n = shooting.n

    class Jacobian(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("shooting_jac", {"enable_fd": False})

        def get_n_in(self):
            return 4

        def get_n_out(self):
            return 3

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense([2 * n, n, 1, 2 * n][i], 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(2 * n, [2 * n, n, 1][i])

        def eval(self, args):
            if shooting.interrupt is not None:
                return [np.full((2 * n, m), np.nan) for m in (2 * n, n, 1)]
            try:
                x, tau, h = (np.array(a).reshape(-1) for a in args[:3])
                _, d = shooting.step(x, tau, float(h[0]), jacobian=True)
            except KeyboardInterrupt as interrupt:  # see _RK4Shooting.interrupt
                shooting.interrupt = interrupt
                return [np.full((2 * n, m), np.nan) for m in (2 * n, n, 1)]
            return [d[:, : 2 * n], d[:, 2 * n : 3 * n], d[:, 3 * n :]]

    class Step(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.jacobians: list = []  # CasADi keeps no reference: keep them alive
            self.construct("shooting", {"enable_fd": False})

        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense([2 * n, n, 1][i], 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(2 * n, 1)

        def eval(self, args):
            if shooting.interrupt is not None:
                return [np.full(2 * n, np.nan)]
            try:
                x, tau, h = (np.array(a).reshape(-1) for a in args)
                return [shooting.step(x, tau, float(h[0]), jacobian=False)[0]]
            except KeyboardInterrupt as interrupt:  # see _RK4Shooting.interrupt
                shooting.interrupt = interrupt
                return [np.full(2 * n, np.nan)]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self.jacobians.append(Jacobian())
            return self.jacobians[-1]

    return Step()


def stop_callback(stop_requested, sizes: dict[str, int]):
    """A CasADi iteration callback that stops IPOPT once ``stop_requested()`` is true.

    ``sizes``: the lengths of the solver's outputs ``x``, ``g`` (and ``p``).
    """
    import casadi as ca

    class Stop(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("stop_on_signal", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            return ca.Sparsity.dense(sizes[name.removeprefix("lam_")])

        def eval(self, args):
            return [1 if stop_requested() else 0]

    return Stop()


@contextmanager
def stop_requests(shooting):
    """Hold stop signals during the solve; yields whether one arrived; raises it afterwards.

    CasADi checks for Python signals between IPOPT iterations and turns the
    ``KeyboardInterrupt`` of a Ctrl-C into a warning line and a failed solve. Here
    the command line's handlers only record the signal (:func:`interrupts.deferred`),
    or, from Python with the default SIGINT handler, a recording handler replaces
    it; an iteration callback then stops IPOPT, and the signal is raised once the
    solve has returned (exit status 130 from the command line, ``KeyboardInterrupt``
    in Python).
    """
    import signal
    import threading

    from .. import interrupts

    caught: list[int] = []
    own = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    previous = (
        signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum)) if own else None
    )
    try:
        with interrupts.deferred():  # raises a recorded stop signal at its end
            yield (
                lambda: (
                    bool(caught)
                    or shooting.interrupt is not None
                    or (interrupts.pending() is not None)
                )
            )
    finally:
        if own:
            signal.signal(signal.SIGINT, previous)
    if shooting.interrupt is not None:
        raise shooting.interrupt
    if caught:
        raise KeyboardInterrupt
