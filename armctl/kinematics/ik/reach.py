"""A fast, conservative reachability test that answers before any iteration.

Every point on the chain moves rigidly with the joints before it, so for revolute joints the
distance between consecutive joint-axis points never changes. Hence the TCP stays within
``R = Σ |link|`` of the second joint's axis point, which itself runs on a circle about the
first axis: a target farther than R from that circle cannot be reached (the *reach shell*),
and one closer than ``longest link - the others`` cannot either (the *dead zone*). Prismatic
joints add their largest stroke to R and disable the dead-zone test. Both tests are exact
bounds, never false alarms; closed-form solvers then know the exact boundary.
"""

from __future__ import annotations

import math

import numpy as np

from armctl.kinematics.ik.model import KinModel

__all__ = ["Reach"]


class Reach:
    """Reach bounds of one chain (computed once per chain)."""

    def __init__(self, model: KinModel):
        P = model.points0
        tip = model.tip0[:3, 3]
        pts = np.vstack([P, tip[None, :]])
        self.first_prismatic = bool(model.prismatic[0])
        start = 1 if model.dof > 1 and not self.first_prismatic else 0
        links = np.linalg.norm(np.diff(pts[start:], axis=0), axis=1)
        stroke = sum(max(abs(lo), abs(hi)) for lo, hi, pri in
                     zip(model.lower, model.upper, model.prismatic) if pri)
        self.outer = float(links.sum() + stroke)
        self.inner = 0.0 if stroke > 0 else max(0.0, float(2 * links.max() - links.sum()))
        self.axis = model.axes0[0]
        self.centre_on_axis = P[0]
        # the circle the second joint's point runs on when joint 1 turns
        if start == 1:
            r = P[1] - P[0]
            h = float(r @ self.axis)
            self.c = P[0] + h * self.axis
            self.rho = float(np.linalg.norm(r - h * self.axis))
        else:
            self.c, self.rho = pts[0], 0.0
        self._c, self._a = tuple(self.c.tolist()), tuple(self.axis.tolist())

    def distance_range(self, p: np.ndarray) -> tuple[float, float]:
        """(min, max) distance from p to the circle of the second joint's point."""
        cx, cy, cz = self._c
        ax, ay, az = self._a
        dx, dy, dz = float(p[0]) - cx, float(p[1]) - cy, float(p[2]) - cz
        h = dx * ax + dy * ay + dz * az
        r = math.sqrt(max(0.0, dx * dx + dy * dy + dz * dz - h * h))
        near = math.hypot(h, r - self.rho)
        far = math.hypot(h, r + self.rho)
        return near, far

    def check(self, p: np.ndarray) -> str | None:
        """None when p may be reachable, else a sentence saying why it is not."""
        near, far = self.distance_range(p)
        if near > self.outer + 1e-9:
            # "reach" itself is one figure (armctl.kinematics.reach); this is its bound
            return (f"the target is out of reach: it is {near - self.outer:.4f} m beyond the "
                    f"{self.outer:.4f} m that the links from the shoulder (the second joint) "
                    "add up to")
        if self.inner > 0.0 and far < self.inner - 1e-9:
            return (f"the target is inside the arm's dead zone: it must be at least "
                    f"{self.inner:.4f} m from the shoulder, it is {far:.4f} m")
        return None
