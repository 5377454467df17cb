"""Meshcat commands read back from a replay page, independently of the code that wrote them.

A page embeds each command as base64-encoded msgpack (``data:application/octet-binary;
base64,...``); typed arrays travel as msgpack extensions, read here with numpy. Arms drawn
from a geometry sent once are listed in the page's ``copies``.
"""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import umsgpack


def commands(page: str) -> list[dict]:
    """The Meshcat commands embedded in a page, in order."""
    blobs = re.findall(r"data:application/octet-binary;base64,([^\"]+)\"", page)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def objects(commands: list[dict]) -> dict[str, dict]:
    """The object each ``set_object`` draws, by path."""
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def animation(commands: list[dict]) -> dict[str, dict]:
    """The clip of each animated path of the (only) ``set_animation``."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def track(clip: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times [frames], values (n, k)) of one track; both travel as float64 arrays."""
    (found,) = [t for t in clip["tracks"] if t["name"] == f".{name}"]
    times = np.frombuffer(found["times"].data, dtype=np.float64)
    values = np.frombuffer(found["values"].data, dtype=np.float64).reshape(len(times), -1)
    return times, values


def buffer(attribute: dict) -> np.ndarray:
    """A geometry buffer attribute as a numpy array."""
    dtype = {"Float32Array": np.float32, "Uint16Array": np.uint16, "Uint32Array": np.uint32}
    return np.frombuffer(attribute["array"].data, dtype=dtype[attribute["type"]])


def page_copies(page: str) -> list[dict]:
    """The arms drawn as copies: ``{"source", "path", "material"}`` each."""
    (copies,) = re.findall(r"const copies = (\[.*?\]);\n", page)
    return json.loads(copies)
