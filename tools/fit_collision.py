"""Fit collision shapes of a shipped arm to its vendor's collision meshes; print [[link]] TOML.

    python tools/fit_collision.py CONFIG VENDOR.urdf MESH_DIR [--skip REGEX] [--most N]
        [--names URDF_LINK=NAME ...] [--source TEXT]
    python tools/fit_collision.py CONFIG --allow POSE ...   # the [collision] allow list

The vendor URDF (a plain one: expand a xacro first with ``xacro``, ``pip install xacro``) is
read for its links' ``<collision>`` elements (:mod:`armctl.kinematics.urdf_collision`); each is
put into the frame of the armctl config's joint that carries it - found, not assumed: the config
frame whose transform to the URDF link stays constant over random joint vectors (the printed
residual is how far it strays: the config's kinematics against the vendor's). Joints the config
lacks (a gripper's fingers) are swept over their limits so the shape covers every position of
the part. Meshes (under MESH_DIR, found by file name) become covering capsules
(:mod:`armctl.kinematics.shape_fit`); primitives are kept. The meshes are read, never shipped:
the printed TOML (with the source in its comments) is.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from armctl.config import load_config
from armctl.kinematics.chain import Chain
from armctl.kinematics.shape_fit import fit_box, fit_capsules, load_triangles
from armctl.kinematics.spatial import matrix_to_rpy
from armctl.kinematics.urdf_collision import (
    capsule_entries,
    geometry_shapes,
    link_collisions,
    mesh_triangles,
    shape_entry,
)

SAMPLES = 12  # random joint vectors a carrier must hold rigidly over


def _spread(rel: list[np.ndarray]) -> float:
    """How far transforms ``rel`` stray from the first: m, plus rad x 0.1 m (a link's size)."""
    return max(float(np.linalg.norm(r[:3, 3] - rel[0][:3, 3])
                     + 0.1 * np.linalg.norm(r[:3, :3] - rel[0][:3, :3])) for r in rel)


def carrier(cfg, urdf: Path, base_link: str, link: str, rng) -> tuple[int, list[np.ndarray],
                                                                         float]:
    """(config frame index, [config frame <- URDF link] over swept extra joints, residual) of
    ``link``: the frame with the least spread over random joint vectors (the residual)."""
    ours = cfg.chain
    if link == base_link:
        return 0, [np.linalg.inv(ours.base)], 0.0
    sub = Chain.from_urdf(urdf, base_link=base_link, tip_link=link)
    n = min(sub.dof, ours.dof)
    lo, hi = ours.limits[:, 0], ours.limits[:, 1]
    Q = [lo + rng.random(ours.dof) * (hi - lo) for _ in range(SAMPLES)]
    mid_extra = [0.5 * (sub.limits[k, 0] + sub.limits[k, 1]) for k in range(n, sub.dof)]
    best = None
    for frame in range(n + 1):
        rel = [np.linalg.inv(ours.fk_frames(q)[frame]) @ sub.fk(np.r_[q[:n], mid_extra])
               for q in Q]
        if best is None or _spread(rel) < best[2] - 1e-12:
            best = (frame, rel[0], _spread(rel))
    frame, rel0, residual = best
    if sub.dof == n:
        return frame, [rel0], residual
    sweep = []
    for t in np.linspace(0.0, 1.0, 9):
        extra = [sub.limits[k, 0] + t * (sub.limits[k, 1] - sub.limits[k, 0])
                 for k in range(n, sub.dof)]
        q = Q[0]
        sweep.append(np.linalg.inv(ours.fk_frames(q)[frame]) @ sub.fk(np.r_[q[:n], extra]))
    return frame, sweep, residual


def box_triangles(size: list[float]) -> np.ndarray:
    """(12, 3, 3) triangles of a box of ``size`` centred on the origin."""
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * \
        (np.asarray(size) / 2)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return np.array([c[[a, b, d]] for a, b, _, d in faces] + [c[[b, e, d]] for _, b, e, d in faces])


def fit_part(tri: np.ndarray, name: str, most: int, box: bool) -> list[str]:
    """The TOML entries covering triangles ``tri``: capsules, or (``box``) the box where it
    is smaller."""
    caps = fit_capsules(tri, most)
    if box:
        b = fit_box(tri, [np.eye(3)])
        if b.volume < sum(c.volume for c in caps):
            return [shape_entry({"box": list(b.size), "center": list(b.center),
                                 "rpy": list(matrix_to_rpy(b.rotation)), "mesh": name})]
    return [shape_entry(s) for s in capsule_entries(tri, name, most)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config")
    ap.add_argument("urdf", type=Path, nargs="?")
    ap.add_argument("mesh_dir", type=Path, nargs="?")
    ap.add_argument("--base-link", default=None)
    ap.add_argument("--source", default="", help="where the URDF and meshes come from")
    ap.add_argument("--skip", default=None, help="leave out URDF links matching this regex")
    ap.add_argument("--most", type=int, default=3, help="capsules per mesh at most")
    ap.add_argument("--merge", default=None, help="URDF links matching this regex: one fit over "
                    "all their parts (fewer capsules) instead of one per part")
    ap.add_argument("--box", default=None, help="URDF links matching this regex: each part a "
                    "box where smaller than its capsules (plates; a box pair costs more to check)")
    ap.add_argument("--per-frame", metavar="PATTERN", default=None,
                    help="no URDF: mesh PATTERN.format(i) under MESH_DIR (the first argument "
                    "after CONFIG) is in the config's frame i (0 = base), as Corke's Robotics "
                    "Toolbox draws its DH models")
    ap.add_argument("--names", nargs="*", default=[], metavar="URDF_LINK=NAME")
    ap.add_argument("--allow", metavar="POSE", nargs="*", default=None,
                    help="print only the [collision] allow list (shapes already in the config), "
                    "with the pairs that touch in these rest poses")
    args = ap.parse_args(argv)
    if args.allow is not None:
        print(allowed_list(args.config, args.allow))
        return 0
    cfg = load_config(args.config)
    names = ("base", *cfg.chain.joint_names)
    if args.per_frame:
        print(f"# Collision shapes fitted by tools/fit_collision.py to {args.source}")
        print("# (each mesh, in the frame of its joint: 1-3 covering capsules over slabs along "
              "its principal axis, every vertex inside)")
        F = cfg.chain.fk_frames(np.zeros(cfg.chain.dof))
        for i, joint in enumerate(names):
            path = args.urdf / args.per_frame.format(i)
            # DH frame i is joint i's frame moved by its link (d, a, alpha): at q = 0 that is
            # where joint i+1's frame is (the TCP's after the last joint, the tool being I)
            rel = np.linalg.inv(F[i]) @ F[i + 1] if i else np.eye(4)
            tri = load_triangles(path).reshape(-1, 3) @ rel[:3, :3].T + rel[:3, 3]
            lines = fit_part(tri.reshape(-1, 3, 3), path.name, args.most,
                             i == 0 and bool(args.box))
            print(f'\n[[link]]\nname = "link{i}"\njoint = "{joint}"')
            print("collision = [\n" + "\n".join(lines) + "\n]")
        return 0
    rename = dict(kv.split("=", 1) for kv in args.names)
    root = ET.parse(args.urdf).getroot()
    base_link = args.base_link or root.find("link").get("name")
    rng = np.random.default_rng(0)
    print(f"# Collision shapes fitted by tools/fit_collision.py to {args.source or args.urdf.name}")
    print("# (each mesh: 1-3 covering capsules over slabs along its principal axis, every "
          "vertex inside; residual = how far the config's frame strays from the URDF link's)")
    for link, items in link_collisions(root, args.urdf.name):
        if args.skip and re.search(args.skip, link):
            continue
        frame, poses, residual = carrier(cfg, args.urdf, base_link, link, rng)
        lines, merged = [], []
        for T_lg, geom in items:
            mesh, box = geom.find("mesh"), geom.find("box")
            if mesh is None and (box is None or len(poses) == 1):
                lines += [shape_entry(s) for s in geometry_shapes(
                    geom, poses[0] @ T_lg, link, [args.mesh_dir], args.most)]
                continue
            if mesh is not None:
                tri, name = mesh_triangles(mesh, [args.mesh_dir], link), \
                    Path(mesh.get("filename")).name
            else:  # a box on a swept part: its faces, swept like a mesh
                tri, name = box_triangles([float(v) for v in box.get("size").split()]), "box"
            tri = tri.reshape(-1, 3)
            posed = np.concatenate([tri @ (P @ T_lg)[:3, :3].T + (P @ T_lg)[:3, 3]
                                    for P in poses]).reshape(-1, 3, 3)
            if args.merge and re.search(args.merge, link):
                merged.append(posed)
                continue
            lines += fit_part(posed, name, args.most, bool(args.box and re.search(args.box, link)))
        if merged:
            lines += fit_part(np.concatenate(merged), "all its parts", args.most,
                              bool(args.box and re.search(args.box, link)))
        short = rename.get(link, link.split("/")[-1].removesuffix("_link"))
        note = f"   # residual {residual * 1e3:.3f} mm" + \
            ("; swept over the joints the config lacks" if len(poses) > 1 else "")
        print(f'\n[[link]]\nname = "{short}"\njoint = "{names[frame]}"{note}')
        print("collision = [\n" + "\n".join(lines) + "\n]")
    return 0


def allowed_list(config: str, rest_poses: list[str], n: int = 2000) -> str:
    """The ``[collision]`` allow list of a config whose ``[[link]]`` shapes are in place: links
    on consecutive frames (joined by a joint), and pairs that touch in the named rest poses
    (a folded arm nests parts the capsules cannot), each with how far apart it ever gets over
    ``n`` random joint vectors (rounded up to 5 mm); a pair that never comes within the
    clearance is left checked."""
    from armctl.kinematics.geometry import CollisionModel
    from armctl.motion.safety import CollisionGuard

    cfg = load_config(config)
    g = CollisionGuard.from_config(cfg)
    bodies = {b.name: b for b in g.model.bodies}
    rng = np.random.default_rng(1)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = np.vstack([lo + rng.random((n, len(lo))) * (hi - lo), *cfg.poses.values()])
    F = cfg.chain.model.frames_batch(Q)
    links = [lk.name for lk in cfg.collision.links]
    frame = {b.name: b.frame for b in g.model.bodies}
    pairs: dict[tuple[str, str], str] = {}
    for i, a in enumerate(links):
        for b in links[i + 1:]:
            if frame[a] is not None and frame[b] is not None and abs(frame[a] - frame[b]) <= 1:
                pairs[(a, b)] = "adjacent: joined by a joint" if frame[a] != frame[b] \
                    else "adjacent: on the same frame"
    for pose in rest_poses:
        d = g.distances(cfg.pose(pose))[0]
        for p in np.flatnonzero(d < g.clearance):
            pairs.setdefault(g.model.pair_bodies(int(p)), f"touch in the {pose} pose (the "
                             "capsules cover the parts that nest there)")
    out = ["[collision]", "clearance = 0.002       # m: every checked pair stays this far apart",
           "allow = ["]
    for (a, b), why in pairs.items():
        m = CollisionModel([bodies[a], bodies[b]])
        closest = np.min(m.distances(F), axis=1)
        if closest.min() >= g.clearance:
            continue  # never within the clearance: checked, not allowed
        most = max(0.0, math.ceil(float(closest.max()) * 200 - 1e-9) / 200)
        out.append(f'  {{ links = ["{a}", "{b}"], reason = "{why}", apart_at_most = {most:.3f} }},')
    return "\n".join([*out, "]"])


if __name__ == "__main__":
    sys.exit(main())
