"""A Dask scheduler given by address, checked before a client is made of it.

``distributed.Client(address, timeout=...)`` bounds the TCP connection but not
the handshake that follows it: a server that accepts and never answers keeps it
waiting for ever (Ctrl-C included, which then leaves a client that reports a
``TimeoutError`` from its ``__del__`` seconds later), and an address of another
scheme (``http://``, ``udp://``) is refused only after a client object exists,
which says so again from its ``__del__``. So the address is checked first, with
no client at all:

- :func:`check_scheme`: the scheme is one of :data:`SCHEMES`;
- :func:`probe_scheduler`: one connection, Dask's handshake and an ``identity``
  request, all within ``timeout`` seconds on an event loop of its own (so that
  Ctrl-C ends it at once), and the answer comes from a scheduler.

Each failure is one :class:`SchedulerError` naming the address and why.
"""

from __future__ import annotations

import asyncio
from typing import Any

from ..exceptions import TwoLinkPinError

#: Address schemes of a scheduler reachable over the network (Dask's comm backends).
SCHEMES: tuple[str, ...] = ("tcp", "tls", "ws", "wss")


class SchedulerError(TwoLinkPinError, ConnectionError):
    """The Dask scheduler cannot be reached (or Dask is not installed)."""


def check_scheme(address: str) -> None:
    """Refuse an address whose scheme is not one of :data:`SCHEMES`.

    Raises:
        SchedulerError: naming the scheme and the accepted ones.
    """
    scheme, sep, _ = address.partition("://")
    if not sep or scheme.lower() not in SCHEMES:
        got = f"scheme {scheme!r}" if sep else "no scheme"
        accepted = ", ".join(f"{s}://" for s in SCHEMES)
        raise SchedulerError(
            f"--scheduler {address}: expected a Dask scheduler address tcp://HOST:PORT "
            f"({accepted}), got {got}"
        )


def probe_scheduler(address: str, timeout: float) -> dict[str, Any]:
    """The scheduler's ``identity`` reply, within ``timeout`` seconds in all.

    Raises:
        SchedulerError: nothing answers, the handshake or the reply does not come
            in time, or what answers is not a Dask scheduler.
        KeyboardInterrupt: on Ctrl-C, at once (the connection is dropped).
    """
    try:
        reply = _run(_identity(address, timeout))
    except (asyncio.TimeoutError, TimeoutError):
        raise SchedulerError(
            f"--scheduler {address}: cannot reach the scheduler: no Dask handshake "
            f"within {timeout:g} s (is a Dask scheduler listening there?)"
        ) from None
    except (OSError, ValueError, TypeError, EOFError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise SchedulerError(
            f"--scheduler {address}: cannot reach the scheduler: {reason}"
        ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise SchedulerError(
            f"--scheduler {address}: cannot reach the scheduler: it answers as {kind!r}, "
            "not as a Dask scheduler"
        )
    return reply


def _run(coroutine) -> Any:
    """``coroutine`` run to its end on an event loop of its own.

    A signal whose handler raises (Ctrl-C: ``KeyboardInterrupt``) while the loop
    runs stops it at once; every task left is then cancelled or read, so that
    none reports "exception was never retrieved" when it is collected.
    """
    loop = asyncio.new_event_loop()
    made: list[asyncio.Task] = []

    def factory(loop, coro, **kwargs):
        task = asyncio.Task(coro, loop=loop, **kwargs)
        made.append(task)
        return task

    loop.set_task_factory(factory)
    try:
        try:
            return loop.run_until_complete(loop.create_task(coroutine))
        except BaseException:
            _settle(loop, made)
            made.clear()  # their tracebacks hold the frames that hold the comm
            _drop_dangling_comms()
            raise
    finally:
        loop.close()


def _drop_dangling_comms() -> None:
    """Collect, now and silently, a connection the interrupted handshake left open.

    A TCP comm that ``connect`` had made when it was cancelled is closed when it is
    collected, with a "Closing dangling stream" warning from ``distributed.comm``;
    dropping it is what an interrupt means, so it is collected here with that
    logger's warnings held back, and the command's one line stays one line.
    """
    import gc
    import logging

    logger = logging.getLogger("distributed.comm")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        gc.collect()
    finally:
        logger.setLevel(level)


def _settle(loop: asyncio.AbstractEventLoop, tasks: list[asyncio.Task]) -> None:
    """Cancel the tasks still pending, wait for them, and read every task's exception."""
    pending = [task for task in tasks if not task.done()]
    for task in pending:
        task.cancel()
    if pending:
        try:
            loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
        except BaseException:  # noqa: BLE001 - a second interrupt: leave them
            pass
    for task in tasks:
        if task.done() and not task.cancelled():
            task.exception()


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect

    async def ask() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    return await asyncio.wait_for(ask(), timeout)


__all__ = ["SCHEMES", "SchedulerError", "check_scheme", "probe_scheduler"]
