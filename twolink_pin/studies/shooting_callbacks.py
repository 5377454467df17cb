"""Stop signals during the IPOPT solves of the minimum-time problem
(:mod:`twolink_pin.studies.min_time`).

- :func:`stop_callback`: a CasADi iteration callback that stops IPOPT once a
  stop was requested;
- :func:`stop_requests`: a stop signal (Ctrl-C, SIGTERM, SIGHUP) during the
  solves is recorded, stops IPOPT at its next iteration (and the starts not
  yet run), and is raised once the solve has returned.

The dynamics are CasADi expressions (:mod:`.shooting_dynamics`): the iteration
callback is the only Python code that IPOPT calls, once an iteration, and so
the place where Python runs the signal handlers during a solve.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager


class StopState:
    """What stopped the solves: a recorded signal, or an exception raised by a handler.

    Attributes:
        interrupt: a ``KeyboardInterrupt`` raised inside the iteration callback (by
            a signal handler other than those :func:`stop_requests` holds). CasADi
            would catch it and let IPOPT report a failure: it is kept here, IPOPT
            is stopped, and :func:`stop_requests` raises it.
    """

    def __init__(self) -> None:
        self.interrupt: BaseException | None = None
        self.requested: Callable[[], bool] = lambda: False

    def __call__(self) -> bool:
        return self.interrupt is not None or self.requested()


def stop_callback(state: StopState, sizes: dict[str, int]):
    """A CasADi iteration callback that stops IPOPT once ``state()`` is true.

    ``sizes``: the lengths of the solver's outputs ``x``, ``g`` and ``p``.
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
            try:
                return [1 if state() else 0]
            except KeyboardInterrupt as interrupt:  # see StopState.interrupt
                state.interrupt = interrupt
                return [1]

    return Stop()


@contextmanager
def stop_requests() -> Iterator[StopState]:
    """Hold stop signals during the solves; yields the :class:`StopState`; raises the signal.

    CasADi checks for Python signals between IPOPT iterations and turns the
    ``KeyboardInterrupt`` of a Ctrl-C into a warning line and a failed solve. Here
    the command line's handlers only record the signal (:func:`interrupts.deferred`),
    or, from Python with the default SIGINT handler, a recording handler replaces
    it; the iteration callback then stops IPOPT, and the signal is raised once the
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
    state = StopState()
    state.requested = lambda: bool(caught) or interrupts.pending() is not None
    try:
        with interrupts.deferred():  # raises a recorded stop signal at its end
            yield state
    finally:
        if own:
            signal.signal(signal.SIGINT, previous)
    if state.interrupt is not None:
        raise state.interrupt
    if caught:
        raise KeyboardInterrupt
