"""A pointer on the panel's page, for the browser tests and the benchmark (as
:mod:`armctl.jog.wiretap` is for the jog's): where a world point shows on a page, and a
press on the tool handle's arrows that starts a drag.

``page`` is a Playwright page (its ``mouse``); ``camera`` a viser client's camera (its
position, orientation ``wxyz`` in OpenCV axes: x right, y down, z forward, and vertical
field of view ``fov``, rad). Pixels count from the page's top left corner.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any  # Any: Playwright's page and viser's camera and handles (untyped here)

import numpy as np

from armctl.kinematics.spatial import quat_to_matrix

ARROW_FRACTIONS = (0.85, 0.7, 0.95, 0.55)  # where along an arrow (of the handle's size) to press
START_PX = 4.0  # pointer steps that carry a press past the drag threshold


def pixel(camera: Any, point: Any, size: tuple[int, int]) -> np.ndarray:
    """Pixel (x, y) of world ``point`` (m) on a page of ``size`` (width, height) px."""
    w, x, y, z = camera.wxyz
    local = quat_to_matrix([x, y, z, w]).T @ (np.asarray(point, dtype=float)
                                              - np.asarray(camera.position, dtype=float))
    f = (size[1] / 2) / math.tan(camera.fov / 2)
    return np.array([size[0] / 2 + f * local[0] / local[2], size[1] / 2 + f * local[1] / local[2]])


def grab_handle(page: Any, camera: Any, handle: Any, handle_size: float, size: tuple[int, int],
                dragged: Callable[[], bool], *, wait: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Press on the handle's X, Z or Y arrow and move until ``dragged()`` says the panel got
    a drag; returns (the pixel held now, the unit pixel direction of the arrow). The mouse
    stays down. ``wait``: seconds to wait for each try (a hang guard)."""
    w, x, y, z = handle.wxyz
    R, P = quat_to_matrix([x, y, z, w]), np.asarray(handle.position, dtype=float)
    for axis in (0, 2, 1):
        for frac in ARROW_FRACTIONS:
            a = pixel(camera, P + R[:, axis] * frac * handle_size, size)
            b = pixel(camera, P + R[:, axis] * (frac + 0.2) * handle_size, size)
            d = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)
            page.mouse.move(*a)
            page.mouse.down()
            for k in range(1, 4):
                page.mouse.move(*(a + d * START_PX * k))
            end = time.monotonic() + wait
            while not dragged() and time.monotonic() < end:
                time.sleep(0.005)
            if dragged():
                return a + d * START_PX * 3, d
            page.mouse.up()
    raise RuntimeError("no arrow of the handle took the pointer (is the page showing the arm?)")
