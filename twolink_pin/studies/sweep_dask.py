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
        reply = asyncio.run(_identity(address, timeout))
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
