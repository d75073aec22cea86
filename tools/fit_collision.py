"""Fit collision shapes of a shipped arm to its vendor's collision meshes; print [[link]] TOML.

    python tools/fit_collision.py so101 VENDOR.urdf MESH_DIR [--base-link L] [--tip-link L]

The vendor URDF (a plain one, with ``<collision>`` meshes) is read for its links' collision
meshes and their origins; each mesh is put into the frame of the armctl config's joint that
carries it (found, not assumed: the config frame whose transform to the URDF link stays constant
over random joint vectors; joints the config lacks, such as a gripper's, are swept over their
limits so the shape covers every position of the part). Per mesh, the tool fits the capsule along
the principal axis that contains every vertex (``--boxes``: or the smallest box, when smaller).
The meshes are read, never shipped: the printed TOML (with the source in its comments) is.

Binary and ASCII STL are read with numpy alone.
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from armctl.config import load_config
from armctl.kinematics.chain import Chain
from armctl.kinematics.spatial import make_pose, matrix_to_rpy


def read_stl(path: Path) -> np.ndarray:
    """(n, 3) unique vertices of an STL file (binary or ASCII), in the file's units."""
    data = path.read_bytes()
    if data[:5].lower() == b"solid" and b"facet" in data[:1000]:
        pts = [list(map(float, ln.split()[1:4])) for ln in data.decode(errors="ignore").splitlines()
               if ln.strip().startswith("vertex")]
        return np.unique(np.array(pts), axis=0)
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    tri = np.frombuffer(data[84:84 + n * 50], dtype=rec)
    return np.unique(tri["v"].reshape(-1, 3).astype(float), axis=0)


def fit_capsule(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(a, b, radius, volume) of a capsule along the points' principal axis that holds them all."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    u = vt[0]
    s = (p - c) @ u
    perp = np.linalg.norm((p - c) - np.outer(s, u), axis=1)
    best = None
    for r in np.linspace(perp.max(), perp.max() * 1.6, 13):  # a fatter capsule may be shorter
        room = np.sqrt(np.maximum(r * r - perp * perp, 0.0))
        lo, hi = np.max(s - room), np.min(s + room)  # segment ends: every point in a cap
        if lo > hi:
            lo = hi = 0.5 * (lo + hi)
            r = float(np.max(np.linalg.norm(p - (c + lo * u), axis=1)))
        vol = math.pi * r * r * (hi - lo) + 4.0 / 3.0 * math.pi * r ** 3
        if best is None or vol < best[3]:
            best = (c + lo * u, c + hi * u, float(r), vol)
    return best


def fit_capsules(p: np.ndarray, most: int = 4) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Capsules that together hold every point: the points cut into slices along their
    principal axis (and in two across a flat part), one covering capsule per slice; the cut
    with the least total volume (each more capsule counted 10 % dearer: it is one more pair to
    check) wins."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    s = (p - c) @ vt.T
    best, best_cost = None, np.inf
    for n_u in range(1, most + 1):
        for n_v in (1, 2):
            if n_u * n_v > most:
                continue
            cu = np.quantile(s[:, 0], np.linspace(0, 1, n_u + 1))
            cv = np.quantile(s[:, 1], np.linspace(0, 1, n_v + 1))
            iu = np.clip(np.searchsorted(cu, s[:, 0], side="right") - 1, 0, n_u - 1)
            iv = np.clip(np.searchsorted(cv, s[:, 1], side="right") - 1, 0, n_v - 1)
            caps, vol = [], 0.0
            for a in range(n_u):
                for b in range(n_v):
                    chunk = p[(iu == a) & (iv == b)]
                    if len(chunk) < 4:
                        continue
                    ca, cb, r, v = fit_capsule(chunk)
                    caps.append((ca, cb, r))
                    vol += v
            cost = vol * (1.0 + 0.1 * (len(caps) - 1))
            if cost < best_cost:
                best, best_cost = caps, cost
    return best


def fit_box(p: np.ndarray, axes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                              float]:
    """(center, size, rotation, volume) of the smallest box that holds the points, among the
    principal axes and the rotations ``axes`` (the mesh's own and the carrying frame's)."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    R = vt.T
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1
    best = None
    for Rk in [R, *axes]:
        loc = (p - c) @ Rk
        lo, hi = loc.min(axis=0), loc.max(axis=0)
        vol = float(np.prod(hi - lo))
        if best is None or vol < best[3]:
            best = (c + Rk @ (0.5 * (lo + hi)), hi - lo, Rk, vol)
    return best


def _origin(el: ET.Element | None) -> np.ndarray:
    if el is None:
        return np.eye(4)
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return make_pose(xyz, rpy)


def link_meshes(urdf: Path, mesh_dir: Path) -> dict[str, list[tuple[np.ndarray, Path, float]]]:
    """URDF link -> [(link <- mesh transform, mesh file, scale)] of its collision meshes."""
    out: dict[str, list] = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        for col in link.iter("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            scale = float(mesh.get("scale", "1 1 1").split()[0])
            name = mesh.get("filename").split("/")[-1]
            out.setdefault(link.get("name"), []).append((_origin(col.find("origin")),
                                                         mesh_dir / name, scale))
    return out


def carrier(cfg, urdf: Path, base_link: str, link: str, rng) -> tuple[int, list[np.ndarray]]:
    """(config frame index, [config frame <- URDF link] over swept extra joints) of ``link``."""
    if link == base_link:
        return 0, [np.linalg.inv(cfg.chain.base)]
    sub = Chain.from_urdf(urdf, base_link=base_link, tip_link=link)
    n = min(sub.dof, cfg.chain.dof)
    ours = cfg.chain
    for frame in range(n, -1, -1):
        rel = []
        for _ in range(6):
            q = ours.mid() + (rng.random(ours.dof) - 0.5) * (ours.limits[:, 1] - ours.limits[:, 0])
            extra = [sub.limits[k, 0] + rng.random() * (sub.limits[k, 1] - sub.limits[k, 0])
                     for k in range(n, sub.dof)]
            F = ours.fk_frames(q)[frame]
            rel.append(np.linalg.inv(F) @ sub.fk(np.concatenate([q[:n], extra])))
        if sub.dof == n and all(np.allclose(rel[0], r, atol=1e-6) for r in rel):
            return frame, [rel[0]]
        if sub.dof > n and frame == n:
            sweep = []
            for t in np.linspace(0.0, 1.0, 9):
                q = ours.mid()
                extra = [sub.limits[k, 0] + t * (sub.limits[k, 1] - sub.limits[k, 0])
                         for k in range(n, sub.dof)]
                F = ours.fk_frames(q)[frame]
                sweep.append(np.linalg.inv(F) @ sub.fk(np.concatenate([q[:n], extra])))
            return frame, sweep
    raise SystemExit(f"{link}: no config frame carries it rigidly")


def _v(x) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in np.asarray(x, float)) + "]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config")
    ap.add_argument("urdf", type=Path, nargs="?")
    ap.add_argument("mesh_dir", type=Path, nargs="?")
    ap.add_argument("--base-link", default=None)
    ap.add_argument("--source", default="", help="where the URDF and meshes come from")
    ap.add_argument("--allow", metavar="POSE", nargs="*", default=None,
                    help="print only the [collision] allow list (shapes already in the config), "
                    "with the pairs that touch in these rest poses")
    ap.add_argument("--boxes", action="store_true",
                    help="keep a box where it is smaller than the capsule (box pairs cost ~20x "
                    "a capsule pair to check)")
    args = ap.parse_args(argv)
    if args.allow is not None:
        print(allowed_list(args.config, args.allow))
        return 0
    cfg = load_config(args.config)
    boxes = args.boxes
    names = ("base", *cfg.chain.joint_names)
    base_link = args.base_link or ET.parse(args.urdf).getroot().find("link").get("name")
    rng = np.random.default_rng(0)
    print(f"# Collision shapes fitted by tools/fit_collision.py to {args.source or args.urdf.name}")
    print("# (each collision mesh: capsules over slices along its principal axis that hold "
          "every vertex" + (", or the box, when smaller)" if boxes else ")"))
    for link, meshes in link_meshes(args.urdf, args.mesh_dir).items():
        frame, poses = carrier(cfg, args.urdf, base_link, link, rng)
        lines = []
        for T_lm, path, scale in meshes:
            v = read_stl(path) * scale
            pts = np.concatenate([(P @ T_lm @ np.c_[v, np.ones(len(v))].T).T[:, :3]
                                  for P in poses])
            a, b, r, vol_c = fit_capsule(pts)
            c, size, R, vol_b = fit_box(pts, [np.eye(3), (poses[0] @ T_lm)[:3, :3]])
            if vol_c <= vol_b or not boxes:
                for a, b, r in fit_capsules(pts):
                    lines.append(f"  {{ capsule = [{_v(a)}, {_v(b)}], radius = {r:.4f} }},"
                                 f"  # {path.name}")
            else:
                rpy = matrix_to_rpy(R)
                lines.append(f"  {{ box = {_v(size)}, center = {_v(c)}, rpy = {_v(rpy)} }},"
                             f"  # {path.name}")
        print(f'\n[[link]]\nname = "{link.split("/")[-1].removesuffix("_link")}"\n'
              f'joint = "{names[frame]}"'
              + ("   # swept over the joints the config lacks" if len(poses) > 1 else ""))
        print("collision = [\n" + "\n".join(lines) + "\n]")
    return 0


def allowed_list(config: str, rest_poses: list[str], n: int = 2000) -> str:
    """The ``[collision]`` allow list of a config whose ``[[link]]`` shapes are in place: links
    on consecutive frames (joined by a joint), and pairs that touch in the named rest poses
    (a folded arm nests parts the capsules cannot), each with how far apart it ever gets over
    ``n`` random joint vectors (rounded up to 5 mm)."""
    from armctl.kinematics.geometry import CollisionModel
    from armctl.motion.safety import CollisionGuard

    cfg = load_config(config)
    g = CollisionGuard.from_config(cfg)
    bodies = {b.name: b for b in g.model.bodies}
    rng = np.random.default_rng(1)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + rng.random((n, len(lo))) * (hi - lo)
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
        gap = float(np.max(np.min(m.distances(F), axis=1)))
        most = max(0.0, math.ceil(gap * 200 - 1e-9) / 200)
        out.append(f'  {{ links = ["{a}", "{b}"], reason = "{why}", apart_at_most = {most:.3f} }},')
    return "\n".join([*out, "]"])


if __name__ == "__main__":
    sys.exit(main())
