"""An in-process Meshcat server that listens on the loopback interface only.

``meshcat.Visualizer()`` with no argument spawns ``python -m meshcat.servers.zmqserver``
as a child process whose web port listens on *every* interface (0.0.0.0) and
which is orphaned when the parent is killed. :class:`MeshcatServer` instead runs
Meshcat's own bridge (:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`:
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
import base64
import binascii
import errno
import json
import logging
import socket
import threading
import warnings
from types import TracebackType

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import tornado.websocket
import zmq
from zmq.eventloop.zmqstream import ZMQStream

with warnings.catch_warnings():
    # meshcat 0.3.2 imports the long-deprecated zmq.eventloop.ioloop.
    warnings.simplefilter("ignore", DeprecationWarning)
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        ZMQWebSocketBridge,
    )
    from meshcat.visualizer import ViewerWindow, Visualizer

from ..exceptions import ParameterError, TwoLinkPinError

__all__ = [
    "DEFAULT_WEB_PORT",
    "LOOPBACK",
    "MeshcatServer",
    "MeshcatServerError",
]

log = logging.getLogger(__name__)

#: The only interface the server listens on.
LOOPBACK: str = "127.0.0.1"

#: Web port tried first (Meshcat's own default).
DEFAULT_WEB_PORT: int = 7000

#: How many consecutive ports are tried when the requested one is busy.
PORT_ATTEMPTS: int = 100

#: Seconds to wait for the server thread to start or to stop.
THREAD_TIMEOUT_S: float = 10.0

#: Seconds a visualizer waits for the server's answer to one command.
REPLY_TIMEOUT_S: float = 60.0


class MeshcatServerError(TwoLinkPinError, RuntimeError):
    """The in-process Meshcat server could not start or did not answer."""


class _QuietWebSocketHandler(tornado.websocket.WebSocketHandler):
    """Meshcat's websocket handler, without its prints to stderr.

    The only message a viewer sends is its answer to ``capture_image``:
    ``{"data": "data:image/png;base64,..."}``. Anything else (or an image nobody
    asked for) is logged as one line and ignored; the server goes on.
    """

    def initialize(self, bridge: _LoopbackBridge) -> None:
        self.bridge = bridge

    def open(self) -> None:
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_message(self, message: str | bytes) -> None:
        image, problem = _image_reply(message)
        if problem is None and not self.bridge.awaiting_image:
            problem = "an image that was not asked for"
        if problem is not None:
            log.warning("Meshcat server: ignored a websocket message: %s", problem)
            return
        self.bridge.awaiting_image = False
        self.bridge.zmq_stream.send(image)

    def on_close(self) -> None:
        self.bridge.websocket_pool.discard(self)


def _image_reply(message: str | bytes) -> tuple[bytes, None] | tuple[None, str]:
    """The image bytes of a viewer's ``capture_image`` answer, or what is wrong with it."""
    try:
        doc = json.loads(message)
    except (ValueError, TypeError, RecursionError):  # UnicodeDecodeError is a ValueError
        return None, f"not JSON ({len(message)} {type(message).__name__})"
    data = doc.get("data") if isinstance(doc, dict) else None
    if not isinstance(data, str) or not data.startswith("data:image/") or "," not in data:
        return None, 'not an image reply ({"data": "data:image/...;base64,..."})'
    try:
        return base64.b64decode(data.split(",", 1)[1], validate=True), None
    except (ValueError, binascii.Error):
        return None, "the image is not valid base64"


def _no_access_log(handler: tornado.web.RequestHandler) -> None:
    """Replaces tornado's per-request log (its 404 for /favicon.ico reaches stderr)."""


class _LoopbackBridge(ZMQWebSocketBridge):
    """Meshcat's ZMQ/websocket bridge bound to 127.0.0.1, built inside the server thread.

    The base ``__init__`` is not called: it would listen on all interfaces and
    use the shared class-level ZeroMQ context. Everything else (the command
    handling, the scene tree, the static-HTML export) is Meshcat's.
    """

    def __init__(self, context: zmq.Context, port: int) -> None:
        self.host = LOOPBACK
        self.context = context
        self.websocket_pool: set[_QuietWebSocketHandler] = set()
        self.tree = SceneTree()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.app = self.make_app()
        self.http_server: tornado.httpserver.HTTPServer | None = None
        self.zmq_socket = None
        self.zmq_stream = None
        self.awaiting_image = False  # a capture_image was forwarded to the viewers
        try:
            self.fileserver_port, self.port_note = self._listen(port)
            self.zmq_socket, self.zmq_stream, self.zmq_url = self.setup_zmq(f"tcp://{LOOPBACK}:*")
        except BaseException:
            self.shutdown()
            raise
        self.web_url = f"http://{LOOPBACK}:{self.fileserver_port}/static/"

    def make_app(self) -> tornado.web.Application:
        return tornado.web.Application(
            [
                (
                    r"/static/(.*)",
                    StaticFileHandlerNoCache,
                    {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML},
                ),
                (r"/", _QuietWebSocketHandler, {"bridge": self}),
            ],
            log_function=_no_access_log,
        )

    def setup_zmq(self, url: str) -> tuple[zmq.Socket, ZMQStream, str]:
        zmq_socket = self.context.socket(zmq.REP)
        zmq_socket.setsockopt(zmq.LINGER, 0)
        try:
            zmq_socket.bind(url)
        except zmq.ZMQError:
            zmq_socket.close(linger=0)
            raise
        endpoint = zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
        zmq_stream = ZMQStream(zmq_socket)
        zmq_stream.on_recv(self.handle_zmq)
        return zmq_socket, zmq_stream, endpoint

    def handle_zmq(self, frames: list[bytes]) -> None:
        if frames and frames[0] == b"capture_image" and self.websocket_pool:
            self.awaiting_image = True
        super().handle_zmq(frames)

    def _listen(self, port: int) -> tuple[int, str]:
        """Bind the web app on 127.0.0.1: ``port``, else the next free port."""
        if port == 0:
            sockets = tornado.netutil.bind_sockets(0, address=LOOPBACK, family=socket.AF_INET)
            chosen = sockets[0].getsockname()[1]
            note = ""
        else:
            sockets, chosen = None, port
            for candidate in range(port, min(port + PORT_ATTEMPTS, 65536)):
                try:
                    sockets = tornado.netutil.bind_sockets(
                        candidate, address=LOOPBACK, family=socket.AF_INET
                    )
                except OSError as error:
                    if error.errno == errno.EACCES:  # not busy: this user may not bind it
                        raise MeshcatServerError(
                            f"permission denied for port {candidate} on {LOOPBACK} (ports "
                            "below 1024 need root): choose a port of 1024 or above"
                        ) from None
                    if error.errno == errno.EADDRINUSE:
                        continue
                    raise
                chosen = candidate
                break
            if sockets is None:
                raise MeshcatServerError(
                    f"no free port in {port}..{port + PORT_ATTEMPTS - 1} on {LOOPBACK}"
                )
            note = "" if chosen == port else f"port {port} is busy; using port {chosen} instead"
        self.http_server = tornado.httpserver.HTTPServer(self.app)
        self.http_server.add_sockets(sockets)
        return chosen, note

    def shutdown(self) -> None:
        """Close every socket (to be called on the server thread, loop stopped or not)."""
        if self.http_server is not None:
            self.http_server.stop()
            self.http_server = None
        for websocket in list(self.websocket_pool):
            connection = websocket.ws_connection
            websocket.close()
            if connection is not None and connection.stream is not None:
                connection.stream.close()  # do not wait for the browser's close frame
        self.websocket_pool.clear()
        if self.zmq_stream is not None:
            self.zmq_stream.close(linger=0)  # also closes zmq_socket
            self.zmq_stream = None
        if self.zmq_socket is not None and not self.zmq_socket.closed:
            self.zmq_socket.close(linger=0)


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

    Attributes:
        port: the web port actually listened on.
        port_note: ``""``, or a sentence saying which busy port was skipped.
        web_url: the viewer's address, ``http://127.0.0.1:<port>/static/``.
        zmq_url: the ZeroMQ command endpoint, ``tcp://127.0.0.1:<port>``.

    The server starts in the constructor and stops in :meth:`close`; use it as
    a context manager so that it stops whatever happens.
    """

    def __init__(self, port: int = DEFAULT_WEB_PORT) -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ParameterError("port", port, "an integer in 0..65535 (0: any free port)")
        self._context = zmq.Context()
        self._windows: list[_LocalWindow] = []
        self._bridge: _LoopbackBridge | None = None
        self._ioloop: tornado.ioloop.IOLoop | None = None
        self._ready = threading.Event()
        self._startup_error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(
            target=self._serve, args=(port,), name="meshcat-server", daemon=True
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
    def _serve(self, port: int) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        ioloop = tornado.ioloop.IOLoop.current()
        try:
            try:
                bridge = _LoopbackBridge(self._context, port)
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
