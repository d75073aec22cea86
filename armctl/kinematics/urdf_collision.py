"""A URDF's ``<collision>`` elements as armctl ``[[link]]`` collision shapes (stdlib XML).

Each URDF link's collision geometry is put into the frame of the moving joint that carries
it (walking up through fixed joints; the root link's is ``base``), with its ``<origin>``:

* ``<box size>`` -> a box (center, rpy), ``<sphere radius>`` -> a sphere;
* ``<cylinder radius length>`` -> the capsule on its axis with the cylinder's radius and
  length (it covers the cylinder: a link carries capsules, spheres and boxes only);
* ``<capsule radius length>`` (Gazebo's and Drake's extension) -> that capsule;
* ``<mesh filename scale>`` -> covering capsules (:mod:`armctl.kinematics.shape_fit`) when the
  mesh file is found under one of ``mesh_dirs`` (by its name; ``package://`` and
  ``file://`` prefixes dropped): STL with numpy, other formats where trimesh is installed.

Links that get no shape - a mesh not found or not readable, a link below a moving joint the
chain lacks (a finger) - are listed in :attr:`ImportedShapes.lacking` with the reason.
Lengths in metres, angles in radians (URDF's own units).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypedDict

import numpy as np

from armctl.errors import URDFError
from armctl.kinematics.shape_fit import fit_capsules, load_triangles
from armctl.kinematics.spatial import make_pose, matrix_to_rpy
from armctl.kinematics.urdf import _floats, _Tree

__all__ = ["ImportedShapes", "capsule_entries", "geometry_shapes", "link_collisions",
           "mesh_triangles", "shape_entry", "shapes_from_urdf", "shapes_toml"]

class Shape(TypedDict, total=False):
    """One entry of a ``[[link]]`` collision list, as the config writes it (m, rad): a
    ``capsule`` (two points) or ``sphere`` (a centre) with its ``radius``, or a ``box``
    (sizes) at ``center`` turned by ``rpy``; ``mesh``: the file it was fitted to."""

    capsule: list[list[float]]
    sphere: list[float]
    box: list[float]
    radius: float
    center: list[float]
    rpy: list[float]
    mesh: str


@dataclass
class ImportedShapes:
    """``links``: [(URDF link name, carrying joint or "base", [shape entries])];
    ``lacking``: [(URDF link name, why it has no shape)]."""

    links: list[tuple[str, str, list[Shape]]] = field(default_factory=list)
    lacking: list[tuple[str, str]] = field(default_factory=list)


def _pose(el: ET.Element | None, where: str) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = _floats(el.get("xyz"), 3, (0.0, 0.0, 0.0), f"{where} origin xyz")
    rpy = _floats(el.get("rpy"), 3, (0.0, 0.0, 0.0), f"{where} origin rpy")
    return make_pose(xyz, rpy)


def _point(T: np.ndarray, p) -> list[float]:
    return [float(v) for v in (T[:3, :3] @ np.asarray(p, float) + T[:3, 3])]


def _capsule_along_z(T: np.ndarray, radius: float, length: float) -> Shape:
    return {"capsule": [_point(T, [0, 0, -length / 2]), _point(T, [0, 0, length / 2])],
            "radius": radius}


def _find_mesh(filename: str, mesh_dirs: list[Path]) -> Path | None:
    name = filename.split("://", 1)[-1]
    for d in mesh_dirs:
        if (d / name).is_file():
            return d / name
        hits = sorted(d.rglob(Path(name).name))
        if hits:
            return hits[0]
    return None


def mesh_triangles(el: ET.Element, mesh_dirs: list[Path], where: str) -> np.ndarray:
    """(m, 3, 3) triangles of a ``<mesh>`` element, scaled (metres, the mesh's own frame).
    Raises LookupError with the reason when the file is not found or not readable."""
    filename = el.get("filename") or ""
    path = _find_mesh(filename, mesh_dirs)
    if path is None:
        raise LookupError(f"mesh {filename!r} not found"
                          + (f" under {', '.join(map(str, mesh_dirs))}" if mesh_dirs
                             else " (give the folder of the meshes)"))
    try:
        tri = load_triangles(path)
    except ImportError as exc:
        raise LookupError(str(exc)) from None
    return tri * np.asarray(_floats(el.get("scale"), 3, (1.0, 1.0, 1.0), f"{where} mesh scale"))


def capsule_entries(tri: np.ndarray, mesh: str, most: int = 3) -> list[Shape]:
    """The covering capsules of triangles ``tri`` (m, 3, 3) as collision entries."""
    return [{"capsule": [[float(v) for v in c.a], [float(v) for v in c.b]],
             "radius": c.radius, "mesh": mesh} for c in fit_capsules(tri, most)]


def link_collisions(root: ET.Element, source: str) -> list[tuple[str, list[tuple[np.ndarray,
                                                                              ET.Element]]]]:
    """[(link name, [(link <- geometry transform, <geometry> element)])] of every link with
    ``<collision>`` elements, in file order."""
    out = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        items = []
        for k, col in enumerate(link.findall("collision")):
            geom = col.find("geometry")
            if geom is not None:
                items.append((_pose(col.find("origin"), f"{source}: link {name!r} "
                                    f"collision[{k}]"), geom))
        if items:
            out.append((name, items))
    return out


def geometry_shapes(geom: ET.Element, T: np.ndarray, where: str, mesh_dirs: list[Path],
              most: int) -> list[Shape]:
    """The shape entries of one ``<geometry>`` posed by ``T`` (carrying frame <- geometry).
    Raises LookupError with the reason when it gives none."""
    el = next(iter(geom), None)
    if el is None:
        raise LookupError("an empty <geometry>")
    if el.tag == "box":
        size = _floats(el.get("size"), 3, (), f"{where} box size")
        return [{"box": list(size), "center": _point(T, [0, 0, 0]),
                 "rpy": [float(v) for v in matrix_to_rpy(T[:3, :3])]}]
    if el.tag == "sphere":
        r = _floats(el.get("radius"), 1, (), f"{where} sphere radius")[0]
        return [{"sphere": _point(T, [0, 0, 0]), "radius": r}]
    if el.tag in ("cylinder", "capsule"):
        r = _floats(el.get("radius"), 1, (), f"{where} {el.tag} radius")[0]
        length = _floats(el.get("length"), 1, (), f"{where} {el.tag} length")[0]
        return [_capsule_along_z(T, r, length)]
    if el.tag == "mesh":
        tri = mesh_triangles(el, mesh_dirs, where)  # a mesh not found is refused there
        posed = (tri.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]).reshape(-1, 3, 3)
        found = _find_mesh(el.get("filename") or "", mesh_dirs)
        return capsule_entries(posed, "" if found is None else found.name, most)
    raise LookupError(f"unknown geometry <{el.tag}>")


def shapes_from_urdf(path: str | os.PathLike[str], joints: list[str] | None = None,
                     mesh_dirs: Sequence[str | os.PathLike[str]] = (), most: int = 3
                     ) -> ImportedShapes:
    """The collision shapes of the URDF at ``path``, per link, in the frame of the moving
    joint carrying it (``joints``: the moving joints the arm has, by URDF name; default all;
    a link below any other moving joint is lacking). ``most``: capsules per mesh at most."""
    p = Path(path)
    try:
        root = ET.fromstring(p.read_text(encoding="utf-8"))
    except (OSError, ET.ParseError) as exc:
        raise URDFError(f"{p}: cannot read: {exc}") from None
    tree = _Tree(root, str(p))
    dirs = [Path(d) for d in mesh_dirs]
    out = ImportedShapes()
    for name, items in link_collisions(root, p.name):
        T, carrier, edge = np.eye(4), None, tree.by_child.get(name)
        while edge is not None:  # up through fixed joints to the carrying moving joint
            if edge.joint is None:
                break
            if edge.moving:
                carrier = edge.name
                break
            T = edge.joint.origin @ T
            edge = tree.by_child.get(edge.parent)
        if edge is None:
            carrier = "base"
        if carrier is None or (carrier != "base" and joints is not None
                               and carrier not in joints):
            why = (f"it moves with joint {edge.name!r}, which the arm does not have"
                   if edge is not None else "its joint cannot be read")
            out.lacking.append((name, why))
            continue
        shapes: list[Shape] = []
        for T_g, geom in items:
            try:
                shapes += geometry_shapes(geom, T @ T_g, f"{p.name}: link {name!r}", dirs, most)
            except LookupError as exc:
                out.lacking.append((name, str(exc)))
        if shapes:
            out.links.append((name, carrier, shapes))
    return out


def _v(x) -> str:
    return "[" + ", ".join(f"{float(v):.4f}" for v in x) + "]"


def shape_entry(s: Shape) -> str:
    """One collision entry as a TOML inline table (metres, 0.1 mm), with its mesh as comment."""
    if "capsule" in s:
        body = f"capsule = [{_v(s['capsule'][0])}, {_v(s['capsule'][1])}], radius = " \
               f"{s['radius']:.4f}"
    elif "sphere" in s:
        body = f"sphere = {_v(s['sphere'])}, radius = {s['radius']:.4f}"
    else:
        body = f"box = {_v(s['box'])}, center = {_v(s['center'])}, rpy = {_v(s['rpy'])}"
    return f"  {{ {body} }}," + (f"  # {s['mesh']}" if s.get("mesh") else "")


def shapes_toml(imported: ImportedShapes, names: dict[str, str] | None = None) -> str:
    """``[[link]]`` tables of ``imported`` (``names``: URDF link -> armctl link name)."""
    names = names or {}
    blocks = []
    for link, joint, shapes in imported.links:
        blocks.append(f'[[link]]\nname = "{names.get(link, link)}"\njoint = "{joint}"\n'
                      "collision = [\n" + "\n".join(shape_entry(s) for s in shapes) + "\n]")
    return "\n\n".join(blocks)
