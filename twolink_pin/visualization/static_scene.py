"""A Meshcat scene written as one self-contained HTML page, each geometry embedded once.

:class:`SceneRecorder` is a Meshcat "window" (what a
:class:`meshcat.Visualizer` sends its commands to) that records them instead
of talking to a server, so writing a replay page opens no socket. When a
``set_object`` draws a geometry already drawn elsewhere (the same Python
geometry object, hence the same uuid: the links of every robot copy), only a
*copy* entry is recorded: the path already holding it, the new path and the
new material. :meth:`SceneRecorder.page` writes:

- Meshcat's viewer (its bundled JavaScript, inlined) and :data:`RUNTIME_JS`;
- every command, base64-encoded msgpack, decoded and handled in order,
  synchronously, once the page has loaded;
- the copies: a three.js mesh sharing the first geometry, in its own material;
- the start: the animation (sent paused) plays from the end of the loading,
  and starts again from t = 0 once the scene has been drawn twice, so that
  neither the decoding nor the first (slow) frames eat into it
  (``window.twolinkReplay.startedAt`` says when, in ``performance.now()`` ms).

:data:`RUNTIME_JS` (also injected in the live viewer's page) gives every
three.js object the number property ``twolinkDrawCount``: setting it draws
only that many triangle indices of the object's meshes, which is how an
animation makes a trace grow; and it restarts from t = 0, once the scene has
been drawn twice, an animation that plays as soon as it arrives (the live
server's), so that the meshes sent with it do not eat into it.
"""

from __future__ import annotations

import base64
import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import umsgpack

__all__ = ["RUNTIME_JS", "SceneCopy", "SceneRecorder", "viewer_javascript"]

#: The page-side runtime: ``twolinkDrawCount`` on every three.js object.
RUNTIME_JS: str = """
(function () {
    const THREE = MeshCat.THREE;
    Object.defineProperty(THREE.Object3D.prototype, "twolinkDrawCount", {
        configurable: true,
        get() {
            let count = 0;
            this.traverse(o => {
                if (o.geometry && o.geometry.index && Number.isFinite(o.geometry.drawRange.count)) {
                    count = o.geometry.drawRange.count;
                }
            });
            return count;
        },
        set(value) {
            const n = Math.max(0, 3 * Math.floor(value / 3));
            this.traverse(o => {
                if (o.geometry && o.geometry.index) { o.geometry.setDrawRange(0, n); }
            });
        },
    });
    // An animation that plays on arrival starts again from t = 0 once the scene has been
    // drawn twice: the meshes sent with it and the first (slow) frames do not eat into it.
    const setAnimation = MeshCat.Viewer.prototype.set_animation;
    MeshCat.Viewer.prototype.set_animation = function (animations, options) {
        setAnimation.call(this, animations, options);
        const animator = this.animator;
        if (animator.playing) {
            requestAnimationFrame(() => requestAnimationFrame(() => {
                if (animator.playing) { animator.seek(0); animator.play(); }
            }));
        }
    };
})();
"""

#: Runs the recorded scene: commands in order, then copies, then the start.
_LOADER_JS: str = """
(function () {
    const start = performance.now();
    const commands = %(commands)s;
    const copies = %(copies)s;
    const split = p => p.split("/").filter(s => s.length > 0);
    for (const c of commands) {
        const text = atob(c.slice(c.indexOf(",") + 1));
        const bytes = new Uint8Array(text.length);
        for (let i = 0; i < text.length; i++) { bytes[i] = text.charCodeAt(i); }
        viewer.handle_command_bytearray(bytes);
    }
    const decoded = performance.now();
    const loader = new MeshCat.THREE.MaterialLoader();
    for (const c of copies) {
        const source = viewer.scene_tree.find(split(c.source).concat(["<object>"])).object;
        const copy = source.clone();
        copy.material = loader.parse(c.material);
        viewer.set_object(split(c.path), copy);
    }
    const animator = viewer.animator;
    const state = {startMs: start, commandsMs: decoded - start, loadMs: 0, startedAt: null};
    window.twolinkReplay = state;
    if (animator.actions.length > 0) {
        // Playing from now on; once the scene has been drawn twice (the first frames
        // compile the shaders, which takes long) it starts again from t = 0.
        animator.play();
        animator.seek(0);
        if (!%(autoplay)s) { animator.pause(); }
        requestAnimationFrame(() => requestAnimationFrame(() => {
            if (animator.playing) { animator.seek(0); animator.play(); }
            state.startedAt = performance.now();
        }));
    }
    viewer.set_dirty();
    state.loadMs = performance.now() - start;
})();
"""


@dataclass(frozen=True)
class SceneCopy:
    """A drawn geometry drawn again: at ``path``, in ``material`` (three.js JSON)."""

    source: str
    path: str
    material: dict[str, Any]


def viewer_javascript() -> str:
    """Meshcat's bundled viewer (``main.min.js``), to be inlined."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers.zmqserver import VIEWER_ROOT
    return (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")


def _plain(value: Any) -> Any:
    """A lowered material as JSON-ready values (no msgpack extensions in materials)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


class SceneRecorder:
    """A Meshcat window that records the scene for :meth:`page` (see the module doc).

    Use it as ``meshcat.Visualizer(window=SceneRecorder())``.
    """

    def __init__(self) -> None:
        self.commands: list[bytes] = []
        self.copies: list[SceneCopy] = []
        self._drawn: dict[str, str] = {}  # geometry uuid -> the path that holds it

    def send(self, command: Any) -> None:
        """Record one command (a geometry already drawn is recorded as a copy)."""
        data = command.lower()
        if data["type"] == "set_object":
            obj = data["object"]
            uuid = obj["object"].get("geometry")
            if uuid in self._drawn and obj.get("materials"):
                self.copies.append(
                    SceneCopy(
                        self._drawn[uuid],
                        data["path"],
                        _plain(obj["materials"][0]),
                    )
                )
                return
            if uuid is not None:
                self._drawn[uuid] = data["path"]
        self.commands.append(umsgpack.packb(data))

    def close(self) -> None:
        """Nothing to close (``Visualizer.close`` calls it)."""

    def get_scene(self) -> str:
        """The page with nothing added (``Visualizer.static_html`` calls it)."""
        return self.page()

    def page(self, extra_html: str = "", autoplay: bool = True, title: str = "MeshCat") -> str:
        """The self-contained HTML page of the recorded scene, ``extra_html`` at its end."""
        commands = [
            "data:application/octet-binary;base64," + base64.b64encode(c).decode("ascii")
            for c in self.commands
        ]
        copies = [{"source": c.source, "path": c.path, "material": c.material} for c in self.copies]
        loader = _LOADER_JS % {
            "commands": json.dumps(commands).replace('","', '",\n"'),
            "copies": json.dumps(copies),
            "autoplay": "true" if autoplay else "false",
        }
        return (
            "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>"
            f"{title}</title>\n<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; "
            "height: 100vh; overflow: hidden;}</style></head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n'
            f"<script>\n{viewer_javascript()}\n</script>\n"
            f"<script>\n{RUNTIME_JS}</script>\n"
            '<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            f"{loader}</script>\n{extra_html}\n</body>\n</html>\n"
        )
