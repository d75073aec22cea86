"""Read the edges of a STEP (ISO 10303-21, text) part and the placements of an assembly's parts.

Only what a covering fit needs, with numpy: every B-rep edge as a polyline (a line its two
ends, a circle's arc sampled every few degrees, a B-spline its control polygon, which holds the
curve), and each part instance's placement in an assembly that references its parts by file
(``REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION`` over two ``AXIS2_PLACEMENT_3D``). The
faces are bounded by these edges: planes, cylinders and cones lie in the hull of their edges;
a fillet's torus or sphere bulges past its edges by at most 0.3 x its radius. Units are the
file's (the Koch v1.1 parts: mm).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_ENTITY = re.compile(r"#(\d+)\s*=\s*(.*?);\s*(?=#\d+\s*=|ENDSEC)", re.S)
_REF = re.compile(r"#(\d+)")
_NUMBERS = re.compile(r"\(\s*([-+\d.Ee,\s]+)\)\s*\)$")


def entities(text: str) -> dict[int, str]:
    """The DATA section's entities: id -> its text (type and arguments, one line)."""
    data = text.split("DATA;", 1)[1]
    return {int(m.group(1)): " ".join(m.group(2).split()) for m in _ENTITY.finditer(data)}


def read(path: Path) -> dict[int, str]:
    return entities(path.read_text(errors="ignore"))


def refs(s: str) -> list[int]:
    """The entity ids an entity's text names, in order."""
    return [int(x) for x in _REF.findall(s)]


def _triple(E: dict[int, str], i: int, kind: str) -> np.ndarray:
    s = E[i]
    if not s.startswith(kind):
        raise ValueError(f"#{i} is not a {kind}: {s[:40]}")
    m = _NUMBERS.search(s)
    if m is None:
        raise ValueError(f"#{i}: no coordinates in {s[:60]}")
    return np.array([float(v) for v in m.group(1).split(",")])


def point(E: dict[int, str], i: int) -> np.ndarray:
    return _triple(E, i, "CARTESIAN_POINT")


def placement(E: dict[int, str], i: int) -> np.ndarray:
    """4x4 pose of an AXIS2_PLACEMENT_3D (location, z axis, x axis made normal to z)."""
    r = refs(E[i])
    if not E[i].startswith("AXIS2_PLACEMENT_3D"):
        raise ValueError(f"#{i} is not an AXIS2_PLACEMENT_3D")
    z = _triple(E, r[1], "DIRECTION")
    z /= np.linalg.norm(z)
    x = _triple(E, r[2], "DIRECTION")
    x -= z * (x @ z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, point(E, r[0])
    return T


def _arc(E: dict[int, str], circle: str, v1: np.ndarray, v2: np.ndarray, same_sense: bool,
         step_deg: float) -> np.ndarray:
    """Points along a CIRCLE from v1 to v2 (counter-clockwise about its axis when
    ``same_sense``; the whole circle when the ends meet)."""
    T = placement(E, refs(circle)[0])
    radius = float(circle.rsplit(",", 1)[1].strip(" )"))
    c, ex, ey = T[:3, 3], T[:3, 0], T[:3, 1]

    def angle(p: np.ndarray) -> float:
        return float(np.arctan2((p - c) @ ey, (p - c) @ ex))

    a1, a2 = (angle(v1), angle(v2)) if same_sense else (angle(v2), angle(v1))
    span = (a2 - a1) % (2 * np.pi) or 2 * np.pi
    t = a1 + np.linspace(0.0, span, max(2, int(np.degrees(span) / step_deg) + 2))
    return c + radius * (np.outer(np.cos(t), ex) + np.outer(np.sin(t), ey))


def edge_polylines(E: dict[int, str], step_deg: float = 5.0) -> list[np.ndarray]:
    """Every EDGE_CURVE of the file as a polyline (k, 3)."""
    out = []
    for s in E.values():
        if not s.startswith("EDGE_CURVE"):
            continue
        r = refs(s)
        v1, v2 = (point(E, refs(E[v])[0]) for v in r[:2])
        curve = E[r[2]]
        if curve.startswith("LINE"):
            out.append(np.array([v1, v2]))
        elif curve.startswith("CIRCLE"):
            out.append(_arc(E, curve, v1, v2, s.replace(" ", "").endswith(".T.)"), step_deg))
        else:  # a B-spline (plain or a complex entity): its control points hold the curve
            m = re.search(r"\(\s*(#\d+(?:\s*,\s*#\d+)*)\s*\)", curve)
            if m is None:
                raise ValueError(f"edge #{r[2]}: an unread curve {curve[:40]}")
            ctrl = [point(E, k) for k in refs(m.group(1)) if E[k].startswith("CARTESIAN_POINT")]
            out.append(np.array([v1, *ctrl, v2]))
    return out


def segments(polylines: list[np.ndarray]) -> np.ndarray:
    """(m, 3, 3) degenerate triangles (a, b, b), one per polyline segment: what
    :func:`armctl.kinematics.shape_fit.fit_capsules` cuts into slabs (its edges' crossings)."""
    return np.concatenate([np.stack([p[:-1], p[1:], p[1:]], axis=1) for p in polylines
                           if len(p) > 1])


def clip(tri: np.ndarray, planes: list[tuple[tuple[float, float, float], float]]) -> np.ndarray:
    """The segments of ``tri`` (a, b, b) cut to the region n . p <= c of every (n, c)."""
    a, b = tri[:, 0].copy(), tri[:, 1].copy()
    keep = np.ones(len(a), bool)
    for n, c in planes:
        sa, sb = a @ np.asarray(n, float) - c, b @ np.asarray(n, float) - c
        keep &= (sa <= 0) | (sb <= 0)
        t = np.divide(sa, sa - sb, out=np.zeros_like(sa), where=(sa - sb) != 0)
        cut = a + t[:, None] * (b - a)
        a = np.where(((sa > 0) & (sb <= 0))[:, None], cut, a)
        b = np.where(((sb > 0) & (sa <= 0))[:, None], cut, b)
    return np.stack([a[keep], b[keep], b[keep]], axis=1)


def assembly(E: dict[int, str]) -> dict[int, tuple[str, np.ndarray]]:
    """An assembly's part instances: relationship id -> (part name, 4x4 assembly <- part)."""
    names = {i: re.findall(r"'([^']*)'", s)[0] for i, s in E.items()
             if s.startswith("SHAPE_REPRESENTATION")}
    out = {}
    for i, s in sorted(E.items()):
        if "REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION" in s:
            r = refs(s)
            placed, own = refs(E[r[2]])[:2]
            out[i] = (names[r[1]], placement(E, placed) @ np.linalg.inv(placement(E, own)))
    return out


def main_axis(E: dict[int, str]) -> tuple[np.ndarray, np.ndarray]:
    """(point, unit direction) of the line most circles of the part are centred on: a servo's
    output axis (its horn's and case's rings)."""
    lines: dict[tuple[float, ...], list[np.ndarray]] = {}
    for s in E.values():
        if s.startswith("CIRCLE"):
            T = placement(E, refs(s)[0])
            d = T[:3, 2] * np.sign(T[:3, 2][np.argmax(np.abs(T[:3, 2]))])
            foot = T[:3, 3] - d * (T[:3, 3] @ d)
            lines.setdefault(tuple(np.round(np.r_[d, foot], 1)), []).append(np.r_[d, foot])
    ring = np.mean(max(lines.values(), key=len), axis=0)
    return ring[3:], ring[:3] / np.linalg.norm(ring[:3])
