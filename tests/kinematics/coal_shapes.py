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


def coal_shape(shape, T=None):
    """(coal geometry, coal.Transform3s) of an armctl shape posed by ``T`` (4x4, default I)."""
    import coal

    T = np.eye(4) if T is None else np.asarray(T, float)
    R0, p0 = T[:3, :3], T[:3, 3]
    if shape.kind == "sphere":
        g, R, p = coal.Sphere(shape.radius), np.eye(3), np.asarray(shape.center, float)
    elif shape.kind == "capsule":
        a, b = np.asarray(shape.a, float), np.asarray(shape.b, float)
        if np.linalg.norm(b - a) < 1e-12:
            g, R, p = coal.Sphere(shape.radius), np.eye(3), a
        else:
            g = coal.Capsule(shape.radius, np.linalg.norm(b - a))
            R, p = _frame_along(a, b), (a + b) / 2
    elif shape.kind == "box":
        g, R, p = coal.Box(*shape.size), np.asarray(shape.rotation, float), np.asarray(shape.center)
    elif shape.kind == "cylinder":
        g = coal.Cylinder(shape.radius, shape.length)
        R, p = np.asarray(shape.rotation, float), np.asarray(shape.center, float)
    else:
        n = np.asarray(shape.normal, float)
        g, R, p = coal.Halfspace(n / np.linalg.norm(n), shape.offset), np.eye(3), np.zeros(3)
    return g, coal.Transform3s(R0 @ R, R0 @ p + p0)
