"""URDF in and out for a :class:`~armctl.kinematics.chain.Chain` (stdlib XML only).

* :func:`chain_from_urdf` reads the serial path ``base_link`` → ``tip_link`` of a URDF:
  revolute, continuous (a revolute joint limited to ±pi), prismatic and fixed joints with
  their ``origin``, ``axis`` (URDF's default 1 0 0) and ``limit``. Files are read as whole
  robots are written: only the joints on the requested chain must follow these rules (a wheel
  or leg joint elsewhere may be of any type); the tip defaults to the one leaf reached through
  a moving joint (leaves behind fixed joints only, like ROS-Industrial's ``base``, are no
  tips; when several remain, the error lists them). The subtrees hanging off the chain
  (fingers, tool and sensor frames) are kept as branch frames, so ``fk_all`` names them by
  their joints. Visuals, inertia and mimic tags are ignored.
* :func:`chain_to_urdf` writes a chain as a kinematics-only URDF (links without geometry):
  ``world`` (only when the base is not the identity) → ``base_link`` → one link per joint
  (``<joint>_link``) → ``flange`` → ``tool`` (the TCP), plus every side-branch frame. Any URDF
  viewer shows the frames; reading the file back gives the same FK and the same branches.

Errors are :class:`URDFError` naming the file and the element.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armctl.errors import URDFError
from armctl.kinematics.chain import Chain, Joint
from armctl.kinematics.spatial import make_pose, matrix_to_rpy

__all__ = ["URDFError", "chain_from_urdf", "chain_from_urdf_string", "chain_to_urdf"]

_SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")


def _floats(text: str | None, n: int, default: tuple[float, ...], where: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise URDFError(f"{where}: expected {n} numbers, got {text!r}") from None
    if len(values) != n:
        raise URDFError(f"{where}: expected {n} numbers, got {text!r}")
    return values


@dataclass(frozen=True)
class _Edge:
    """One ``<joint>`` element as the tree sees it: where it hangs, and the joint (or why not).

    A joint that breaks a rule keeps its place in the tree with ``error`` set: the error is
    raised only when the requested chain runs through that joint.
    """

    parent: str
    child: str
    name: str
    joint: Joint | None
    error: str | None = None

    @property
    def moving(self) -> bool:
        return self.joint is None or self.joint.type != "fixed"


def _parse_joint(el: ET.Element, source: str) -> Joint:
    """The :class:`Joint` of one ``<joint>`` element; URDFError naming the rule it breaks."""
    name = el.get("name") or "?"
    where = f"{source}: joint {name!r}"
    jtype = el.get("type") or "?"
    if jtype not in _SUPPORTED:
        raise URDFError(f"{where}: type {jtype!r} is not supported (use one of {_SUPPORTED})")
    origin = el.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, (0.0, 0.0, 0.0),
                  f"{where} origin xyz")
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, (0.0, 0.0, 0.0),
                  f"{where} origin rpy")
    axis_el = el.find("axis")
    ax, ay, az = _floats(axis_el.get("xyz") if axis_el is not None else None, 3,
                         (1.0, 0.0, 0.0), f"{where} axis")
    axis = (ax, ay, az)
    limits = None
    kind = {"continuous": "revolute"}.get(jtype, jtype)
    if jtype in ("revolute", "prismatic"):
        lim = el.find("limit")
        if lim is None or lim.get("lower") is None or lim.get("upper") is None:
            raise URDFError(f"{where}: a {jtype} joint needs <limit lower=... upper=...>")
        lo = _floats(lim.get("lower"), 1, (0.0,), f"{where} limit lower")[0]
        hi = _floats(lim.get("upper"), 1, (0.0,), f"{where} limit upper")[0]
        if not lo < hi:
            raise URDFError(f"{where}: limit lower ({lo}) must be below upper ({hi})")
        limits = (lo, hi)
    if kind != "fixed" and float(np.linalg.norm(axis)) < 1e-12:
        raise URDFError(f"{where}: axis must not be zero")
    return Joint(name, kind, make_pose(xyz, rpy), axis if kind != "fixed" else (0.0, 0.0, 1.0),
                 limits)


class _Tree:
    """The link tree of a URDF: every joint element as an :class:`_Edge`, checked lazily."""

    def __init__(self, root: ET.Element, source: str):
        self.source = source
        self.by_child: dict[str, _Edge] = {}
        self.children: dict[str, list[_Edge]] = {}
        self.twice: set[str] = set()  # links with two parent joints (an error on the chain)
        for el in root.findall("joint"):
            parent, child = el.find("parent"), el.find("child")
            name = el.get("name") or "?"
            if parent is None or child is None or not parent.get("link") \
                    or not child.get("link"):
                continue  # it has no place in the tree, so no chain can pass through it
            try:
                joint, error = _parse_joint(el, source), None
            except URDFError as exc:
                joint, error = None, str(exc)
            edge = _Edge(str(parent.get("link")), str(child.get("link")), name, joint, error)
            if edge.child in self.by_child:
                self.twice.add(edge.child)
                continue
            self.by_child[edge.child] = edge
            self.children.setdefault(edge.parent, []).append(edge)
        named = {str(el.get("name")) for el in root.findall("link") if el.get("name")}
        self.links = named | set(self.children) | set(self.by_child)

    def path(self, base: str, tip: str) -> list[_Edge] | None:
        """The edges base → tip, or None when ``tip`` is not below ``base``."""
        out: list[_Edge] = []
        link = tip
        while link != base:
            edge = self.by_child.get(link)
            if edge is None:
                return None
            out.append(edge)
            link = edge.parent
        out.reverse()
        return out

    def below(self, link: str) -> list[str]:
        """Every link below ``link``."""
        out, todo = [], [link]
        while todo:
            for e in self.children.get(todo.pop(), []):
                out.append(e.child)
                todo.append(e.child)
        return out

    def tip_below(self, base: str) -> str:
        """The one tip link below ``base``: a leaf with a moving joint on its path.

        Leaves reached from ``base`` through fixed joints only (ROS-Industrial's ``base``
        frame, a mount plate) are no tips. Of several tips, the only one whose joints all
        follow the rules is taken (a broken wheel joint is no rival), else one named ``tool0``
        (ROS-Industrial's tool frame) or ``tool`` (what :func:`chain_to_urdf` writes).
        """
        leaves = sorted(n for n in self.below(base) if n not in self.children)
        tips: dict[str, int] = {}
        clean: list[str] = []  # tips whose every joint follows the rules
        for leaf in leaves:
            edges = self.path(base, leaf) or []
            if any(e.moving for e in edges):
                tips[leaf] = sum(e.moving for e in edges)
                if all(e.joint is not None for e in edges):
                    clean.append(leaf)
        if len(tips) == 1:
            return next(iter(tips))  # a broken joint on it is reported by the caller
        if len(clean) == 1:
            return clean[0]
        named = [t for t in ("tool0", "tool") if t in clean]
        if named:
            return named[0]
        if not tips:
            raise URDFError(f"{self.source}: no link below {base!r} is reached through a moving "
                            f"joint (leaves: {', '.join(leaves) or 'none'}): pass tip_link")
        counts = ", ".join(str(k) for k in tips.values())
        raise URDFError(f"{self.source}: several tip links below {base!r}: {', '.join(tips)} "
                        f"(after {counts} moving joints); pass tip_link to choose one")


def chain_from_urdf_string(text: str, base_link: str | None = None, tip_link: str | None = None,
                           *, source: str = "<urdf>") -> Chain:
    """Like :func:`chain_from_urdf`, from URDF text."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(f"{source}: not valid XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"{source}: the root element must be <robot>, got <{root.tag}>")
    tree = _Tree(root, source)
    if base_link is None:
        roots = sorted(n for n in tree.links if n not in tree.by_child)
        if len(roots) != 1:
            raise URDFError(f"{source}: {len(roots)} root links {roots}: pass base_link")
        base_link = roots[0]
    if base_link not in tree.links:
        raise URDFError(f"{source}: no link named {base_link!r}")
    if tip_link is None:
        tip_link = tree.tip_below(base_link)
    if tip_link not in tree.links:
        raise URDFError(f"{source}: no link named {tip_link!r}")
    edges = tree.path(base_link, tip_link)
    if edges is None:
        raise URDFError(f"{source}: link {tip_link!r} is not below {base_link!r}")
    for e in edges:  # only the joints on the requested chain must follow the rules
        if e.child in tree.twice:
            raise URDFError(f"{source}: link {e.child!r} has two parent joints")
        if e.error is not None:
            raise URDFError(e.error)
    path = [e.joint for e in edges if e.joint is not None]
    tool = np.eye(4)
    links = [e.child for e in edges]
    if "flange" in links and all(j.type == "fixed" for j in path[links.index("flange"):]):
        # a link named flange after the last moving joint (as chain_to_urdf writes it): the
        # fixed joints past it are the tool, still named as frames by the branches below
        k = links.index("flange") + 1
        for j in path[k:]:
            tool = tool @ j.origin
        path = path[:k]
    name = root.get("name") or "urdf"
    try:
        return Chain([*path, *_branches(tree, base_link, edges[:len(path)])], tool=tool,
                     name=name)
    except ValueError as exc:
        raise URDFError(f"{source}: {exc}") from None


def _branches(tree: _Tree, base_link: str, edges: list[_Edge]) -> list[Joint]:
    """The subtrees hanging off the chain (fingers, tool and sensor frames) as joints with a
    ``parent``: the chain frame of the link they hang from (``base`` or a joint's name).

    A subtree whose joint breaks a rule is left out with everything below it: a wheel or a leg
    elsewhere in the file must not stop the arm from loading.
    """
    frame_of = {base_link: "base"} | {e.child: e.name for e in edges}
    on_path = {e.name for e in edges}
    out: list[Joint] = []
    todo = [base_link, *(e.child for e in edges)]
    while todo:
        link = todo.pop(0)
        for e in tree.children.get(link, []):
            if e.name in on_path or e.joint is None or e.child in tree.twice:
                continue
            j = e.joint
            out.append(Joint(j.name, j.type, j.origin, j.axis, j.limits, parent=frame_of[link]))
            frame_of[e.child] = e.name
            todo.append(e.child)
    return out


def chain_from_urdf(path: str | os.PathLike[str], base_link: str | None = None,
                    tip_link: str | None = None) -> Chain:
    """A chain from the URDF file ``path``, serial path ``base_link`` → ``tip_link``.

    ``base_link`` defaults to the root link; ``tip_link`` to the only leaf below it (a URDF
    with several leaves - e.g. fingers and a TCP frame - needs it named).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise URDFError(f"{p}: cannot read: {exc}") from None
    return chain_from_urdf_string(text, base_link, tip_link, source=str(p))


# ------------------------------------------------------------------------------ export
def _num(v: float) -> str:
    v = float(v)
    if v == 0.0:
        return "0"
    return repr(v)


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    rpy = matrix_to_rpy(T[:3, :3])
    ET.SubElement(parent, "origin", xyz=" ".join(_num(v) for v in T[:3, 3]),
                  rpy=" ".join(_num(v) for v in rpy))


def _add_joint(robot: ET.Element, name: str, jtype: str, parent: str, child: str, T: np.ndarray,
               axis: Sequence[float] | np.ndarray | None = None,
               limits: tuple[float, float] | None = None,
               velocity: float | None = None, effort: float | None = None) -> None:
    el = ET.SubElement(robot, "joint", name=name, type=jtype)
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=child)
    _origin(el, T)
    if jtype != "fixed":
        if axis is None:
            raise URDFError(f"joint {name}: a {jtype} joint needs its axis")
        ET.SubElement(el, "axis", xyz=" ".join(_num(v) for v in axis))
        lo, hi = limits if limits is not None else (-math.pi, math.pi)
        ET.SubElement(el, "limit", lower=_num(lo), upper=_num(hi),
                      effort=_num(effort if effort is not None else 1.0),
                      velocity=_num(velocity if velocity is not None else 1.0))


def chain_to_urdf(chain: Chain, robot_name: str | None = None,
                  velocities: Mapping[str, float] | None = None,
                  efforts: Mapping[str, float] | None = None) -> str:
    """URDF text of ``chain`` (kinematics only). ``velocities``/``efforts`` by joint name fill
    the URDF ``<limit velocity effort>`` attributes (URDF requires them; default 1)."""
    velocities = dict(velocities or {})
    efforts = dict(efforts or {})
    robot = ET.Element("robot", name=robot_name or chain.name)
    robot.append(ET.Comment(" kinematics only, written by armctl (armctl urdf) "))
    link_of = {"base": "base_link", "flange": "flange", "tool": "tool"}
    for nm in chain.joint_names:
        link_of[nm] = f"{nm}_link"
    for _, j in chain.branches:
        link_of[j.name] = f"{j.name}_link"
    base = chain.base
    if not np.allclose(base, np.eye(4), atol=0.0):
        ET.SubElement(robot, "link", name="world")
        _add_joint(robot, "world_to_base", "fixed", "world", "base_link", base)
    ET.SubElement(robot, "link", name="base_link")
    parent = "base_link"
    for i, nm in enumerate(chain.joint_names):
        child = link_of[nm]
        ET.SubElement(robot, "link", name=child)
        _add_joint(robot, nm, chain.joint_types[i], parent, child, chain.origins[i],
                   chain.axes[i], tuple(chain.limits[i]), velocities.get(nm), efforts.get(nm))
        parent = child
    ET.SubElement(robot, "link", name="flange")
    _add_joint(robot, "flange_joint", "fixed", parent, "flange", chain.flange)
    ET.SubElement(robot, "link", name="tool")
    _add_joint(robot, "tool_joint", "fixed", "flange", "tool", chain.tool)
    for parent_frame, j in chain.branches:
        child = link_of[j.name]
        ET.SubElement(robot, "link", name=child)
        _add_joint(robot, j.name, j.type, link_of[parent_frame], child, j.origin, j.axis,
                   j.limits, velocities.get(j.name), efforts.get(j.name))
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
