"""The in-process Meshcat server: loopback only, next free port, clean stop, no child."""

from __future__ import annotations

import logging
import os
import socket
import threading
import urllib.request
from pathlib import Path

import pytest
from _browser import listening_sockets, open_tcp_sockets

from twolink_pin.exceptions import ParameterError
from twolink_pin.visualization.meshcat_server import LOOPBACK, MeshcatServer, MeshcatServerError

HTTP_TIMEOUT_S = 5.0


def _geometry():
    """meshcat.geometry, imported after twolink_pin.visualization.meshcat_server (which silences
    meshcat's DeprecationWarning about zmq.eventloop.ioloop)."""
    import meshcat.geometry

    return meshcat.geometry


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            status = (entry / "status").read_text()
        except OSError:
            continue
        for line in status.splitlines():
            if line.startswith("PPid:") and int(line.split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _server_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "meshcat-server"]


def _zmq_port(server: MeshcatServer) -> int:
    return int(server.zmq_url.rsplit(":", 1)[1])


def test_listens_on_loopback_only_and_closes_everything():
    before_listen, before_open = listening_sockets(), open_tcp_sockets()
    children_before = set(_children(os.getpid()))
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        vis["box"].set_object(_geometry().Box([0.1, 0.2, 0.3]))
        during = listening_sockets() - before_listen
        assert during == {(LOOPBACK, server.port), (LOOPBACK, _zmq_port(server))}
        assert server.web_url == f"http://127.0.0.1:{server.port}/static/"
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        with urllib.request.urlopen(server.web_url, timeout=HTTP_TIMEOUT_S) as reply:
            assert reply.status == 200
            assert b"MeshCat.Viewer" in reply.read()
        assert set(_children(os.getpid())) == children_before, "a child process was started"
    assert listening_sockets() == before_listen
    assert open_tcp_sockets() == before_open
    assert not server.running
    assert _server_threads() == []


def test_not_reachable_on_other_interfaces():
    """Nothing listens on the wildcard address: connecting via a non-loopback IP fails."""
    with MeshcatServer(port=0) as server:
        assert all(ip == LOOPBACK for ip, _ in listening_sockets())
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.connect(("10.255.255.255", 1))  # no packet is sent for UDP connect
            own_ip = probe.getsockname()[0]
        except OSError:
            own_ip = "0.0.0.0"
        finally:
            probe.close()
        if own_ip in ("0.0.0.0", LOOPBACK):
            pytest.skip("this machine has no non-loopback address to probe")
        with pytest.raises(OSError):
            socket.create_connection((own_ip, server.port), timeout=HTTP_TIMEOUT_S).close()


def test_busy_port_takes_the_next_free_one_and_says_so(caplog):
    blocker = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        blocker.bind((LOOPBACK, 0))
        blocker.listen(1)
        busy = blocker.getsockname()[1]
        with caplog.at_level(logging.INFO, logger="twolink_pin.visualization.meshcat_server"):
            with MeshcatServer(port=busy) as server:
                assert server.port > busy
                assert f"port {busy} is busy" in server.port_note
                assert f"port {server.port}" in server.port_note
                assert (LOOPBACK, server.port) in listening_sockets()
        assert any(f"port {busy} is busy" in r.getMessage() for r in caplog.records)
    finally:
        blocker.close()


def test_free_requested_port_is_used_without_note():
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.bind((LOOPBACK, 0))
    port = probe.getsockname()[1]
    probe.close()
    with MeshcatServer(port=port) as server:
        assert server.port == port
        assert server.port_note == ""


def test_stops_cleanly_on_keyboard_interrupt():
    before = listening_sockets()
    with pytest.raises(KeyboardInterrupt):
        with MeshcatServer(port=0) as server:
            server.visualizer()["sphere"].set_object(_geometry().Sphere(0.1))
            raise KeyboardInterrupt
    assert listening_sockets() == before
    assert not server.running
    assert _server_threads() == []


def test_close_is_idempotent_and_refuses_new_clients():
    server = MeshcatServer(port=0)
    try:
        assert server.running
        assert "running" in repr(server)
    finally:
        server.close()
    server.close()
    assert not server.running
    with pytest.raises(MeshcatServerError):
        server.visualizer()


def test_static_html_holds_the_scene():
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        vis["a/b"].set_object(_geometry().Box([1.0, 1.0, 1.0]))
        page = vis.static_html()
    assert page.lstrip().startswith("<!DOCTYPE html>")
    assert "viewer.handle_command_bytearray" in page


@pytest.mark.parametrize("port", [-1, 65536, 1.5, True, "7000"])
def test_bad_port_is_a_parameter_error(port):
    with pytest.raises(ParameterError, match="port"):
        MeshcatServer(port=port)


def test_no_free_port_in_range_is_a_clear_error(monkeypatch):
    monkeypatch.setattr("twolink_pin.visualization.meshcat_server.PORT_ATTEMPTS", 1)
    blocker = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        blocker.bind((LOOPBACK, 0))
        blocker.listen(1)
        busy = blocker.getsockname()[1]
        before = listening_sockets()
        with pytest.raises(MeshcatServerError, match=f"no free port in {busy}"):
            MeshcatServer(port=busy)
        assert listening_sockets() == before
        assert _server_threads() == []
    finally:
        blocker.close()
