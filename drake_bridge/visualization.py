"""Meshcat on localhost (the replay it writes: station/replay.py), and image helpers."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.sensors import ImageRgba8U

from drake_bridge.outputs import write_bytes


def start_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only (the default binds every interface). It
    records a replay written to a file; its "listening on http://..." line is not printed,
    since nothing is served once the run ends."""
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)
    try:
        return Meshcat(MeshcatParams(host="localhost"))
    finally:
        drake_logger.setLevel(level)


def rgb_array(image: ImageRgba8U) -> np.ndarray:
    """H x W x 3 uint8 RGB copy of a Drake colour image."""
    return np.array(image.data[:, :, :3], dtype=np.uint8, copy=True)


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    """The image as a PNG, encoded in memory and written whole through Python's own file
    I/O (cv2.imwrite takes a C string: a name that is not valid UTF-8 crashed it)."""

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise OSError(f"could not encode {path} as PNG")
    return write_bytes(path, encoded.tobytes())
