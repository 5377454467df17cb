"""An in-process Meshcat server that listens on the loopback interface only.

``meshcat.Visualizer()`` with no argument spawns ``python -m meshcat.servers.zmqserver``
as a child process whose web port listens on *every* interface (0.0.0.0) and
which is orphaned when the parent is killed. :class:`MeshcatServer` instead runs
Meshcat's own bridge (:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`, bound to
the loopback by :class:`~twolink_pin.visualization.loopback_bridge.LoopbackBridge`:
the scene tree, the ZeroMQ command socket, the websocket fan-out, the bundled
three.js viewer) in a thread of the current process, with its own asyncio /
tornado event loop:

- the web app (viewer page + websocket) listens on ``127.0.0.1`` only, on the
  requested port or, when that one is busy, on the next free one (said in
  :attr:`MeshcatServer.port_note`);
- the ZeroMQ REP socket binds ``tcp://127.0.0.1`` on a port chosen by the OS;
- :meth:`MeshcatServer.close` (also run by ``__exit__``, whatever the exception,
  ``KeyboardInterrupt`` included) stops the loop, closes every socket and joins
  the thread. No child process is ever started, so nothing outlives the caller.

Example::

    with MeshcatServer(port=7000) as server:
        vis = server.visualizer()
        vis["box"].set_object(meshcat.geometry.Box([0.1, 0.1, 0.1]))
        print(server.web_url)
"""

from __future__ import annotations

import asyncio
import logging
import threading
import warnings
from types import TracebackType

import tornado.ioloop
import zmq

with warnings.catch_warnings():
    # meshcat 0.3.2 imports the long-deprecated zmq.eventloop.ioloop.
    warnings.simplefilter("ignore", DeprecationWarning)
    from meshcat.visualizer import ViewerWindow, Visualizer

from ..exceptions import ParameterError, TwoLinkPinError
from .loopback_bridge import LOOPBACK, LoopbackBridge, MeshcatServerError

__all__ = [
    "DEFAULT_WEB_PORT",
    "LOOPBACK",
    "MeshcatServer",
    "MeshcatServerError",
]

log = logging.getLogger(__name__)

#: Web port tried first (Meshcat's own default).
DEFAULT_WEB_PORT: int = 7000

#: How many consecutive ports are tried when the requested one is busy.
PORT_ATTEMPTS: int = 100

#: Seconds to wait for the server thread to start or to stop.
THREAD_TIMEOUT_S: float = 10.0

#: Seconds a visualizer waits for the server's answer to one command.
REPLY_TIMEOUT_S: float = 60.0


class _LocalWindow(ViewerWindow):
    """A meshcat ``ViewerWindow`` talking to a known server, with a closable socket.

    Meshcat's own window connects twice (leaking the first REQ socket), prints
    the URL, and waits forever for a reply; this one connects once, knows the
    URL already and gives up after :data:`REPLY_TIMEOUT_S`.
    """

    def __init__(self, context: zmq.Context, zmq_url: str, web_url: str) -> None:
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._context = context
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self._context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, int(REPLY_TIMEOUT_S * 1000))
        self.zmq_socket.connect(self.zmq_url)

    def send(self, command: object) -> None:
        try:
            super().send(command)
        except zmq.Again as error:
            raise MeshcatServerError(
                f"the Meshcat server at {self.zmq_url} did not answer within {REPLY_TIMEOUT_S} s"
            ) from error

    def get_scene(self) -> str:
        try:
            return super().get_scene()
        except zmq.Again as error:
            raise MeshcatServerError(
                f"the Meshcat server at {self.zmq_url} did not answer within {REPLY_TIMEOUT_S} s"
            ) from error

    def close(self) -> None:
        """Close the REQ socket (``Visualizer.close`` calls this)."""
        if not self.zmq_socket.closed:
            self.zmq_socket.close(linger=0)


class MeshcatServer:
    """A Meshcat server running in a thread of this process, on 127.0.0.1 only.

    Args:
        port: web port tried first; when it is busy the next free port is taken
            and :attr:`port_note` says so (also logged at WARNING level).
            ``0`` lets the operating system choose a free port.
        page_script: JavaScript run in the viewer's page right after the
            viewer's code (``""``: Meshcat's page as it is).

    Attributes:
        port: the web port actually listened on.
        port_note: ``""``, or a sentence saying which busy port was skipped.
        web_url: the viewer's address, ``http://127.0.0.1:<port>/static/``.
        zmq_url: the ZeroMQ command endpoint, ``tcp://127.0.0.1:<port>``.

    The server starts in the constructor and stops in :meth:`close`; use it as
    a context manager so that it stops whatever happens.
    """

    def __init__(self, port: int = DEFAULT_WEB_PORT, page_script: str = "") -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ParameterError("port", port, "an integer in 0..65535 (0: any free port)")
        self._context = zmq.Context()
        self._windows: list[_LocalWindow] = []
        self._bridge: LoopbackBridge | None = None
        self._ioloop: tornado.ioloop.IOLoop | None = None
        self._ready = threading.Event()
        self._startup_error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(
            target=self._serve, args=(port, page_script), name="meshcat-server", daemon=True
        )
        try:
            self._thread.start()
            if not self._ready.wait(THREAD_TIMEOUT_S):
                raise MeshcatServerError(
                    f"the Meshcat server did not start in {THREAD_TIMEOUT_S} s"
                )
            if self._startup_error is not None:
                error = self._startup_error
                if isinstance(error, TwoLinkPinError):
                    raise error
                raise MeshcatServerError(f"the Meshcat server cannot start: {error}") from error
        except BaseException:
            self.close()
            raise
        bridge = self._bridge
        if bridge is None:  # pragma: no cover - the thread sets it before `ready`
            self.close()
            raise MeshcatServerError("the Meshcat server thread ended while starting")
        self.port: int = bridge.fileserver_port
        self.port_note: str = bridge.port_note
        self.web_url: str = bridge.web_url
        self.zmq_url: str = bridge.zmq_url
        if self.port_note:
            log.info("Meshcat server: %s", self.port_note)  # callers print it once

    # ------------------------------------------------------------- the thread
    def _serve(self, port: int, page_script: str) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        ioloop = tornado.ioloop.IOLoop.current()
        try:
            try:
                bridge = LoopbackBridge(self._context, port, PORT_ATTEMPTS, page_script)
            except BaseException as error:  # reported by the constructor
                self._startup_error = error
                return
            self._bridge = bridge
            self._ioloop = ioloop
            ioloop.add_callback(self._ready.set)
            try:
                ioloop.start()
            finally:
                bridge.shutdown()
                loop.run_until_complete(asyncio.sleep(0))  # let the closes propagate
        finally:
            try:
                pending = [task for task in asyncio.all_tasks(loop) if not task.done()]
                for task in pending:
                    task.cancel()
                if pending:
                    loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
            finally:
                ioloop.close(all_fds=False)
                loop.close()
                asyncio.set_event_loop(None)
                self._ready.set()

    # -------------------------------------------------------------- clients
    def visualizer(self) -> Visualizer:
        """A new :class:`meshcat.Visualizer` connected to this server.

        Each call opens its own ZeroMQ socket (use one per thread); all of them
        are closed by :meth:`close`.
        """
        if self._closed:
            raise MeshcatServerError("the Meshcat server is closed")
        window = _LocalWindow(self._context, self.zmq_url, self.web_url)
        self._windows.append(window)
        return Visualizer(window=window)

    @property
    def running(self) -> bool:
        """Whether the server thread is alive."""
        return self._thread.is_alive() and not self._closed

    def close(self) -> None:
        """Stop the server: close every socket and join the thread. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            for window in self._windows:
                window.close()
            self._windows.clear()
            if self._thread.is_alive():  # still starting: wait until it can be stopped
                self._ready.wait(THREAD_TIMEOUT_S)
            if self._ioloop is not None and self._thread.is_alive():
                self._ioloop.add_callback(self._ioloop.stop)
            if self._thread.is_alive():
                self._thread.join(THREAD_TIMEOUT_S)
        finally:
            self._context.destroy(linger=0)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "closed"
        return f"MeshcatServer({getattr(self, 'web_url', '?')}, {state})"
