"""Masses and inertias of an arm's links, keyed by the joint that moves each link.

One link is everything a joint carries up to the next moving joint: the child link of the
joint and whatever hangs off it by fixed joints. Its inertial is written in that joint's
frame after its motion (the frame the config's kinematics gives the joint), so the data
follow the config's joint names, whatever the vendor's description calls its links.

The shipped data live in ``armctl/data/physics/<arm>.toml`` (with their licences and
sources beside them). :func:`urdf_inertials` reads the ``<inertial>`` elements of a URDF
into the same form (``tools/import_inertials.py`` writes the files with it).

Units: kg, m, kg m^2; the inertia tensor is about the centre of mass, in the joint frame's
axes, given as (ixx, iyy, izz, ixy, ixz, iyz).
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armctl.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DATA_DIR = Path(__file__).resolve().parents[2] / "data" / "physics"
# a desk arm's part cannot spin like a 0.5 m ring: such an inertial is a URDF placeholder
_MAX_GYRATION_M = 0.5


@dataclass(frozen=True)
class LinkInertia:
    """One rigid body: ``mass`` kg, ``com`` m and ``inertia`` kg m^2 (about the com,
    joint-frame axes, (ixx, iyy, izz, ixy, ixz, iyz))."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]

    def matrix(self) -> np.ndarray:
        """The 3x3 inertia tensor about the com (kg m^2)."""
        xx, yy, zz, xy, xz, yz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)

    def moved(self, T: np.ndarray) -> LinkInertia:
        """The same body seen from a frame in which its own frame sits at ``T`` (4x4)."""
        R = T[:3, :3]
        com = R @ np.asarray(self.com) + T[:3, 3]
        return _link(self.mass, com, R @ self.matrix() @ R.T)

    def plus(self, other: LinkInertia) -> LinkInertia:
        """Both bodies rigidly joined (parallel-axis theorem); both in the same frame."""
        m = self.mass + other.mass
        com = (self.mass * np.asarray(self.com) + other.mass * np.asarray(other.com)) / m
        total = np.zeros((3, 3))
        for body in (self, other):
            d = np.asarray(body.com) - com
            total += body.matrix() + body.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        return _link(m, com, total)


def _link(mass: float, com: Iterable[float], I: np.ndarray) -> LinkInertia:
    c = tuple(float(v) for v in com)
    return LinkInertia(float(mass), (c[0], c[1], c[2]),
                       (float(I[0, 0]), float(I[1, 1]), float(I[2, 2]),
                        float(I[0, 1]), float(I[0, 2]), float(I[1, 2])))


def check_link(name: str, link: LinkInertia, where: str) -> None:
    """Refuse a body the physics cannot take: a mass <= 0, a non-finite number, an inertia
    that is not positive definite or breaks the triangle inequality."""
    values = [link.mass, *link.com, *link.inertia]
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{where}: link {name!r} has a non-finite mass, com or inertia")
    if not link.mass > 0:
        raise ConfigError(f"{where}: link {name!r} mass must be > 0 kg, got {link.mass}")
    eig = np.linalg.eigvalsh(link.matrix())
    if eig[0] <= 0 or eig[2] > eig[0] + eig[1] + 1e-12:
        raise ConfigError(f"{where}: link {name!r} inertia {link.inertia} kg m^2 is not a "
                          "rigid body's (principal moments must be > 0 and each at most the "
                          "sum of the other two)")


def data_file(arm: str) -> Path:
    """Where the shipped inertial data of arm ``arm`` live (the file may not exist)."""
    return DATA_DIR / f"{arm}.toml"


def read_table(path: str | Path, name: str, what: str) -> Mapping[str, object] | None:
    """Table ``name`` of physics file ``path`` (None: the file has none); an unreadable
    file, or a ``name`` that is no table, is refused naming ``what`` was read from it. Its
    values are the file's: the loaders read them with :func:`toml_number` and
    :func:`toml_list` (a TypeError or ValueError for a wrong one, which they turn into a
    ConfigError saying what is wanted)."""
    p = Path(path)
    try:
        table: object = tomllib.loads(p.read_text(encoding="utf-8")).get(name)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the {what} ({exc})") from exc
    if table is not None and not isinstance(table, dict):
        raise ConfigError(f"{p}: [{name}] must be a table, got {table!r}")
    return table


def toml_number(value: object) -> float:
    """A TOML number (int or float) as a float; TypeError for anything else (a string, a
    bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{value!r} is no number")
    return float(value)


def toml_list(value: object, size: int | None = None) -> list[object]:
    """A TOML array (of ``size`` items when given); TypeError / ValueError otherwise."""
    if not isinstance(value, list):
        raise TypeError(f"{value!r} is no list")
    if size is not None and len(value) != size:
        raise ValueError(f"{value!r} has {len(value)} items, not {size}")
    return value


def toml_numbers(value: object, size: int) -> tuple[float, ...]:
    """A TOML array of ``size`` numbers as floats (see :func:`toml_number`)."""
    return tuple(toml_number(v) for v in toml_list(value, size))


def load_inertials(path: str | Path) -> dict[str, LinkInertia]:
    """Read an inertial data file: ``[links.<joint>]`` tables of mass, com, inertia."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the link masses ({exc})") from exc
    out: dict[str, LinkInertia] = {}
    for name, table in (data.get("links") or {}).items():
        try:
            com = tuple(table["com"])
            mass, com3 = float(table["mass"]), (float(com[0]), float(com[1]), float(com[2]))
            inertia = tuple(float(v) for v in table["inertia"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ConfigError(f"{p}: link {name!r} needs mass (kg), com [x, y, z] (m) and "
                              "inertia [ixx, iyy, izz, ixy, ixz, iyz] (kg m^2)") from exc
        if len(inertia) != 6:
            raise ConfigError(f"{p}: link {name!r} inertia needs 6 numbers, got {len(inertia)}")
        ixx, iyy, izz, ixy, ixz, iyz = inertia
        link = LinkInertia(mass, com3, (ixx, iyy, izz, ixy, ixz, iyz))
        check_link(name, link, str(p))
        out[name] = link
    return out


def require(inertials: Mapping[str, LinkInertia], names: Iterable[str], where: str) -> None:
    """Refuse when a moving joint has no link data, naming every missing one."""
    missing = [n for n in names if n not in inertials]
    if missing:
        raise ConfigError(f"{where}: no mass data for {', '.join(missing)}; add "
                          f"[links.<name>] mass/com/inertia for each (tools/import_inertials.py "
                          "reads them from a URDF's <inertial>)")


def to_toml(inertials: Mapping[str, LinkInertia], header: str = "") -> str:
    """An inertial data file's text (``header`` lines become comments)."""
    lines = [f"# {h}".rstrip() for h in header.splitlines()]
    for name, link in inertials.items():
        lines += ["", f"[links.{name}]", f"mass = {link.mass:.9g}  # kg",
                  "com = [" + ", ".join(f"{v:.9g}" for v in link.com) + "]  # m, joint frame",
                  "inertia = [" + ", ".join(f"{v:.9g}" for v in link.inertia)
                  + "]  # kg m^2 at the com: ixx iyy izz ixy ixz iyz"]
    return "\n".join(lines) + "\n"


# ---- URDF <inertial> import ---------------------------------------------------------------
def _floats(text: str | None, default: tuple[float, float, float]) -> np.ndarray:
    return np.array([float(v) for v in text.split()] if text else default, dtype=float)


def _origin(el: ET.Element | None) -> np.ndarray:
    """4x4 of a URDF <origin> (rpy: fixed-axis roll, pitch, yaw)."""
    T = np.eye(4)
    if el is None:
        return T
    r, p, y = _floats(el.get("rpy"), (0.0, 0.0, 0.0))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    T[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                 [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                 [-sp, cp * sr, cp * cr]]
    T[:3, 3] = _floats(el.get("xyz"), (0.0, 0.0, 0.0))
    return T


def _link_inertial(link: ET.Element) -> LinkInertia | None:
    el = link.find("inertial")
    mass_el = el.find("mass") if el is not None else None
    if el is None or mass_el is None:
        return None
    mass = float(mass_el.get("value", "0"))
    i = el.find("inertia")
    g = (lambda k: float(i.get(k, "0"))) if i is not None else (lambda k: 0.0)
    body = LinkInertia(mass, (0.0, 0.0, 0.0), (g("ixx"), g("iyy"), g("izz"), g("ixy"),
                                               g("ixz"), g("iyz")))
    if mass <= 0 or max(body.inertia[:3]) > mass * _MAX_GYRATION_M ** 2:
        return None  # a placeholder (no mass, or a dummy inertia)
    return body.moved(_origin(el.find("origin")))


def _link_of(joint: ET.Element, tag: str) -> str:
    """The link a URDF joint's <parent> / <child> names (ConfigError when it names none)."""
    link = el.get("link") if (el := joint.find(tag)) is not None else None
    if not link:
        raise ConfigError(f"URDF joint {joint.get('name')!r} has no <{tag} link=...>")
    return link


def urdf_inertials(text: str, joints: Mapping[str, str]) -> dict[str, LinkInertia]:
    """The link data of ``joints`` (config joint name -> URDF joint name) from a URDF.

    Each joint's body is its child link plus every link below it that no listed joint
    moves, lumped at the zero of the joints in between (fixed mounts, mimic fingers).
    Placeholder inertials (no mass, or a radius of gyration above 0.5 m) are skipped.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ConfigError(f"URDF does not parse: {exc}") from exc
    links = {el.get("name"): el for el in root.findall("link")}
    by_name = {el.get("name"): el for el in root.findall("joint")}
    below: dict[str, list[ET.Element]] = {}
    for el in root.findall("joint"):
        below.setdefault(_link_of(el, "parent"), []).append(el)
    driven = set(joints.values())
    unknown = sorted(driven - set(by_name))
    if unknown:
        raise ConfigError(f"URDF has no joint named {', '.join(unknown)}")
    out: dict[str, LinkInertia] = {}
    for name, urdf_joint in joints.items():
        child = _link_of(by_name[urdf_joint], "child")
        total: LinkInertia | None = None
        todo = [(child, np.eye(4))]
        while todo:
            link, T = todo.pop()
            body = _link_inertial(links[link]) if link in links else None
            if body is not None:
                body = body.moved(T)
                total = body if total is None else total.plus(body)
            for j in below.get(link, []):
                if j.get("name") not in driven:
                    todo.append((_link_of(j, "child"), T @ _origin(j.find("origin"))))
        if total is None:
            raise ConfigError(f"URDF joint {urdf_joint!r} moves no link with an <inertial>")
        out[name] = total
    return out
