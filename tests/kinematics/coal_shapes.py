"""armctl's collision shapes as coal (the independent checker) geometries, for the tests."""

from __future__ import annotations

import numpy as np


def _frame_along(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A rotation whose z axis points from ``a`` to ``b``."""
    z = (b - a) / np.linalg.norm(b - a)
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def coal_local(shape):
    """(coal geometry, R, p) of an armctl shape: the geometry and its pose in the shape's frame."""
    import coal

    if shape.kind == "sphere":
        return coal.Sphere(shape.radius), np.eye(3), np.asarray(shape.center, float)
    if shape.kind == "capsule":
        a, b = np.asarray(shape.a, float), np.asarray(shape.b, float)
        if np.linalg.norm(b - a) < 1e-12:
            return coal.Sphere(shape.radius), np.eye(3), a
        return coal.Capsule(shape.radius, np.linalg.norm(b - a)), _frame_along(a, b), (a + b) / 2
    if shape.kind == "box":
        return (coal.Box(*shape.size), np.asarray(shape.rotation, float),
                np.asarray(shape.center, float))
    if shape.kind == "cylinder":
        return (coal.Cylinder(shape.radius, shape.length), np.asarray(shape.rotation, float),
                np.asarray(shape.center, float))
    n = np.asarray(shape.normal, float)
    return coal.Halfspace(n / np.linalg.norm(n), shape.offset), np.eye(3), np.zeros(3)


def coal_shape(shape, T=None):
    """(coal geometry, coal.Transform3s) of an armctl shape posed by ``T`` (4x4, default I)."""
    g, R, p = coal_local(shape)
    return g, coal_posed(R, p, T)


def coal_posed(R, p, T=None):
    """coal.Transform3s of a local pose (R, p) moved by ``T`` (4x4, default I)."""
    import coal

    T = np.eye(4) if T is None else np.asarray(T, float)
    return coal.Transform3s(T[:3, :3] @ R, T[:3, :3] @ p + T[:3, 3])
