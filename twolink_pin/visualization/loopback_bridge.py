"""Meshcat's ZMQ/websocket bridge, bound to the loopback interface only.

:class:`LoopbackBridge` is Meshcat's own bridge
(:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`: the scene tree, the
ZeroMQ command socket, the websocket fan-out, the bundled three.js viewer)
with every socket on ``127.0.0.1``: the web app on the requested port or the
next free one, ZeroMQ on a port chosen by the OS. Its websocket handler
prints nothing and accepts only the viewer's image replies. Given a
``page_script``, it serves the viewer's page with that script run after the
viewer's code (a replay's runtime, :data:`.static_scene.RUNTIME_JS`).
:class:`~twolink_pin.visualization.meshcat_server.MeshcatServer` runs it in a
thread of its own.
"""

from __future__ import annotations

import base64
import binascii
import errno
import json
import logging
import socket
import warnings
from pathlib import Path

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

from ..exceptions import TwoLinkPinError

__all__ = ["LOOPBACK", "LoopbackBridge", "MeshcatServerError"]

log = logging.getLogger("twolink_pin.visualization.meshcat_server")

#: The only interface the server listens on.
LOOPBACK: str = "127.0.0.1"


class MeshcatServerError(TwoLinkPinError, RuntimeError):
    """The in-process Meshcat server could not start or did not answer."""


class _QuietWebSocketHandler(tornado.websocket.WebSocketHandler):
    """Meshcat's websocket handler, without its prints to stderr.

    The only message a viewer sends is its answer to ``capture_image``:
    ``{"data": "data:image/png;base64,..."}``. Anything else (or an image nobody
    asked for) is logged as one line and ignored; the server goes on.
    """

    def initialize(self, bridge: LoopbackBridge) -> None:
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


class _ViewerPageHandler(tornado.web.RequestHandler):
    """Meshcat's viewer page with a script of the caller's run after the viewer's code."""

    def initialize(self, page: str) -> None:
        self.page = page

    def get(self) -> None:
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
        self.write(self.page)


def viewer_page(script: str) -> str:
    """Meshcat's ``index.html`` with ``script`` run right after the viewer's JavaScript."""
    page = (Path(VIEWER_ROOT) / VIEWER_HTML).read_text(encoding="utf-8")
    tag = '<script type="text/javascript" src="main.min.js"></script>'
    if tag not in page:  # pragma: no cover - another meshcat release
        raise MeshcatServerError(f"meshcat's {VIEWER_HTML} has no {tag}")
    return page.replace(tag, f"{tag}\n<script>\n{script}\n</script>", 1)


def _no_access_log(handler: tornado.web.RequestHandler) -> None:
    """Replaces tornado's per-request log (its 404 for /favicon.ico reaches stderr)."""


class LoopbackBridge(ZMQWebSocketBridge):
    """Meshcat's ZMQ/websocket bridge bound to 127.0.0.1, built inside the server thread.

    The web app listens on ``port``, else on the next free one of ``attempts``
    ports (0: a port chosen by the OS); ZeroMQ on a port chosen by the OS.

    The base ``__init__`` is not called: it would listen on all interfaces and
    use the shared class-level ZeroMQ context. Everything else (the command
    handling, the scene tree, the static-HTML export) is Meshcat's.
    """

    def __init__(
        self, context: zmq.Context, port: int, attempts: int, page_script: str = ""
    ) -> None:
        self.host = LOOPBACK
        self.page_script = page_script
        self.attempts = attempts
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
        pages = []
        if self.page_script:
            page = {"page": viewer_page(self.page_script)}
            pages = [(rf"/static/(?:{VIEWER_HTML.replace('.', '[.]')})?", _ViewerPageHandler, page)]
        return tornado.web.Application(
            [
                *pages,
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
            for candidate in range(port, min(port + self.attempts, 65536)):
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
                    f"no free port in {port}..{port + self.attempts - 1} on {LOOPBACK}"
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
