"""Collision shapes in a viser scene: each shape a simple primitive under the node of the
frame that carries it, so the page moves it with that frame and nothing is sent per shape
while the arm moves.

Shapes are :mod:`armctl.kinematics.geometry`'s (metres, in their frame's coordinates); a
capsule is drawn as a cylinder between two spheres; half spaces (the table) are not drawn
(the table grid shows it). Low polygon counts and no shadows: the page may render in
software.
"""

from __future__ import annotations

from typing import Any  # Any: viser's scene and the handles it returns (untyped)

import numpy as np

from armctl.kinematics.geometry import Box, Capsule, Cylinder, Sphere

SHAPE_RGB = (70, 130, 180)  # the arm's shapes
OBSTACLE_RGB = (214, 120, 40)  # fixed objects of the scene
OPACITY = 0.3
_LOOK = {"opacity": OPACITY, "cast_shadow": False, "receive_shadow": False}


def _wxyz_z_to(d: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) turning +z onto the unit vector ``d``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1.0 + 1e-12:  # opposite: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def add_shape(scene: Any, name: str, shape: Any, color: tuple[int, int, int]) -> list[Any]:
    """Add ``shape`` under the scene node ``name`` (its frame); the handles added."""
    from armctl.viz.live import _wxyz

    if isinstance(shape, Sphere):
        return [scene.add_icosphere(name, radius=shape.radius, color=color, subdivisions=1,
                                    position=shape.center, **_LOOK)]
    if isinstance(shape, Capsule):
        a, b = np.asarray(shape.a, float), np.asarray(shape.b, float)
        out = [scene.add_icosphere(f"{name}/a", radius=shape.radius, color=color,
                                   subdivisions=1, position=a, **_LOOK)]
        length = float(np.linalg.norm(b - a))
        if length > 1e-9:
            out.append(scene.add_icosphere(f"{name}/b", radius=shape.radius, color=color,
                                           subdivisions=1, position=b, **_LOOK))
            out.append(scene.add_cylinder(f"{name}/c", radius=shape.radius, height=length,
                                          color=color, radial_segments=12,
                                          position=(a + b) / 2,
                                          wxyz=_wxyz_z_to((b - a) / length), **_LOOK))
        return out
    if isinstance(shape, Box):
        return [scene.add_box(name, dimensions=shape.size, color=color, position=shape.center,
                              wxyz=_wxyz(np.asarray(shape.rotation, float)), **_LOOK)]
    if isinstance(shape, Cylinder):
        return [scene.add_cylinder(name, radius=shape.radius, height=shape.length, color=color,
                                   radial_segments=12, position=shape.center,
                                   wxyz=_wxyz(np.asarray(shape.rotation, float)), **_LOOK)]
    return []  # a half space: the table grid draws it


def add_bodies(scene: Any, bodies: Any, frame_nodes: list[str]) -> list[Any]:
    """Every shape of ``bodies`` (:class:`armctl.kinematics.geometry.Body`): a body carried by
    frame ``k`` goes under the node ``frame_nodes[k]`` (the nodes of ``Chain.fk_frames``:
    base, joints, tool), a fixed one (world coordinates) at the root. Returns the handles."""
    handles: list[Any] = []
    for n, body in enumerate(bodies):
        fixed = body.frame is None
        parent = "/obstacles" if fixed else frame_nodes[body.frame]
        color = OBSTACLE_RGB if fixed else SHAPE_RGB
        for k, shape in enumerate(body.shapes):
            handles += add_shape(scene, f"{parent}/collision{n}_{k}", shape, color)
    return handles
