"""Fit the Koch v1.1 follower's collision shapes to its CAD parts; print [[link]] TOML.

    python tools/fit_koch_collision.py STEP_DIR [--config koch]

STEP_DIR holds jess-moss/koch-v1-1's ``hardware/follower/STEP/*.STEP`` (the assembly
``Follower_Arm.STEP`` and the part files it names). Nothing of them is shipped: the printed
TOML (with the source in its comments) is.

How the parts reach armctl's link frames (koch.toml, whose joints are [U]'s v1.0 URDF):
1. Each servo's output axis is the line most of its circles are centred on
   (:func:`step_edges.main_axis`); placed by the assembly, the six servos give the six joint
   axes (the instances below, by the assembly's entity ids at the pinned commit).
2. armctl's base frame in the assembly: z up (the assembly's +Y), y forward (+Z, where the arm
   reaches), origin on the pan axis at the plate's underside.
3. The joint angles of the assembly's pose, one after the other: pan from the lift axis's
   direction, lift from where the elbow axis is, elbow from the direction wrist-flex axis to
   elbow axis, wrist flex from the roll axis's direction, roll from the gripper axis's.
4. Each link's parts go into its joint frame at that pose, moved so that its joint's CAD axis
   is armctl's (the perpendicular offset removed) and, where the next axis crosses it, so that
   the two meet along it. What is left over is printed: the residual.
5. The CAD forearm (elbow to wrist-flex axis) is 100.5 mm, [U]'s 90.5 mm: the wrist-flex
   servo and the beam's far half are moved back onto [U]'s wrist axis (the beam keeps its
   cross-section and loses 10 mm of length), so the shapes sit where armctl's kinematics put
   the joints.
6. A servo's horn turns with the next link: the pan servo's (above its body) goes with the
   shoulder. The moving jaw is swept over its range: from touching the fixed jaw (found) to
   90 deg open (the config's range above its closed end).
Then :func:`armctl.kinematics.shape_fit.fit_capsules` (or ``fit_box`` for the base) per
region below; radii and half sizes grow by 0.1 mm so the printed 0.1 mm rounding still covers.
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from pathlib import Path

import numpy as np

from armctl.config import load_config
from armctl.kinematics.shape_fit import FittedBox, FittedCapsule, _inside, fit_box, fit_capsules
from armctl.kinematics.spatial import matrix_to_rpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import step_edges as se  # beside this file (tools/ is no package)

# the servo instance (assembly relationship id) whose output axis is each joint's
SERVO = {"shoulder_pan": 157, "shoulder_lift": 1655, "elbow_flex": 1868, "wrist_flex": 944,
         "wrist_roll": 1989, "gripper": 1524}
# the parts each link carries (relationship ids), on the frame index of the config's chain
LINKS: dict[str, tuple[int, list[int]]] = {
    "base": (0, [2044, 157, 827, 1377, 1805, 1928]),   # plate, pan XL430, its spacers
    "shoulder": (1, [432, 1655, 446, 571, 1207, 1597]),  # plate on the pan horn, lift XL430
    "upper_arm": (2, [1164, 1868, 1219]),   # U bracket, elbow XL330, HN11 idler
    "forearm": (3, [2205, 857, 944]),       # beam (the "extension"), FPX330 frame, wrist XL330
    "wrist": (4, [42, 473, 1989]),          # FPX330 frame, bracket, wrist-roll XL330
    "gripper": (5, [613, 1524]),            # fixed jaw, gripper XL330
    "jaw": (5, [484, 100]),                 # moving jaw, FPX330 frame (swept)
}
Plane = tuple[tuple[float, float, float], float]
# link: [(parts, "box" | capsules at most, region (n . p <= c, mm, link frame), note)]
PLAN: dict[str, list[tuple[list[int], str | int, list[Plane], str]]] = {
    "base": [([2044], "box", [], ""), ([157, 827, 1377, 1805, 1928], "box", [],
                                       "below its horn")],
    "shoulder": [(LINKS["shoulder"][1], 1, [], "")],
    "upper_arm": [
        (LINKS["upper_arm"][1], 1, [((0, 0, 1), 20.0), ((-1, 0, 0), -12.0)],
         "the U's idler-side leg (x > 12 mm, z < 20 mm)"),
        (LINKS["upper_arm"][1], 1, [((0, 0, 1), 20.0), ((1, 0, 0), -15.0)],
         "the U's horn-side leg (x < -15 mm, z < 20 mm)"),
        (LINKS["upper_arm"][1], 3, [((0, 0, -1), -20.0)], "z > 20 mm")],
    "forearm": [(LINKS["forearm"][1], 3, [], "")],
    "wrist": [(LINKS["wrist"][1], 2, [((0, 0, -1), 19.0)],
               "z > -19 mm (around the wrist-flex servo)"),
              (LINKS["wrist"][1], 2, [((0, 0, 1), -19.0)], "z < -19 mm (the wrist-roll servo)")],
    "gripper": [(LINKS["gripper"][1], 3, [], "")],
    "jaw": [(LINKS["jaw"][1], 3, [], "swept over the jaw's range")],
}
PAN_HORN_Z = 38.0   # mm, base frame: the pan XL430's body top; its horn above turns with the pan
JAW_OPEN_DEG = 90.0
JAW_FINGER_Z = -35.0  # mm, gripper frame: the fingers, below the gripper servo
PAD = 0.1           # mm
NAMES = {"Follower_Base": "Follower_Base", "Robotis_DYNAMIXEL_XL430_W250_T": "XL430",
         "Robotis_DYNAMIXEL_XL330_M288_T": "XL330", "Robotis_DYNAMIXEL_XL430_Spacer": "spacers",
         "Robotis_HN11_I101": "HN11 idler", "Robotis_FPX330_H101": "FPX330 frame"}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perp(p: np.ndarray, d: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The offset of point q from the line p + t d (normal to it)."""
    w = q - p
    return w - d * (w @ d)


def _rotate(p: np.ndarray, o: np.ndarray, e: np.ndarray, angle: float) -> np.ndarray:
    """Points p (n, 3) turned by ``angle`` (rad) about the line o + t e."""
    K = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    return (p - o) @ R.T + o


class KochCad:
    """The assembly's parts, the joint axes they give and their placement in armctl's frames
    (mm throughout; the config's chain is in m and scaled here)."""

    def __init__(self, step_dir: Path, config: str) -> None:
        self.cfg = load_config(config)
        self.chain = self.cfg.chain
        asm = se.assembly(se.read(step_dir / "Follower_Arm.STEP"))
        self.inst = asm
        self.parts: dict[str, list[np.ndarray]] = {}
        self.axes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, _ in asm.values():
            if name not in self.parts:
                E = se.read(step_dir / f"{name}.STEP")
                self.parts[name] = se.edge_polylines(E)
                if name.startswith("Robotis_DYNAMIXEL_XL"):
                    self.axes[name] = se.main_axis(E)
        self.joint = {j.name: j for j in self.chain.joints}
        self.joint.update({j.name: j for _, j in self.chain.branches})
        base_low = min(float((p @ asm[2044][1][:3, :3].T + asm[2044][1][:3, 3])[:, 1].min())
                       for p in self.parts["Follower_Base"])
        pan = self.cad_axis("shoulder_pan")[0]
        B = np.eye(4)
        B[:3, :3] = np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]]).T  # columns: x, y, z in CAD
        B[:3, 3] = [pan[0], base_low, pan[2]]
        self.to_base = np.linalg.inv(B)
        self.q = self._pose_angles()
        self.F = self._frames(self.q)

    def cad_axis(self, joint: str, T: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(point, direction) of a joint's servo axis in the assembly (or moved by T)."""
        name, P = self.inst[SERVO[joint]]
        c, d = self.axes[name]
        M = P if T is None else T @ P
        return M[:3, :3] @ c + M[:3, 3], M[:3, :3] @ d

    def _frames(self, q: np.ndarray) -> list[np.ndarray]:
        out = []
        for f in self.chain.fk_frames(q):
            f = f.copy()
            f[:3, 3] *= 1e3
            out.append(f)
        return out

    def child_axis(self, k: int) -> tuple[str, np.ndarray, np.ndarray]:
        """The joint after frame k: name, point and direction in frame k (mm)."""
        name = ([*self.chain.joint_names, "gripper"])[k]
        j = self.joint[name]
        return name, j.origin[:3, 3] * 1e3, j.origin[:3, :3] @ np.asarray(j.axis)

    def _axis_in(self, F: list[np.ndarray], k: int) -> tuple[np.ndarray, np.ndarray]:
        """The axis of the joint after frame k, in the base frame, at frames F."""
        _, o, e = self.child_axis(k)
        return F[k][:3, :3] @ o + F[k][:3, 3], F[k][:3, :3] @ e

    def _pose_angles(self) -> np.ndarray:
        """The assembly's joint angles (rad), one joint after the other (see the module)."""
        from scipy.optimize import minimize_scalar

        cad = {j: self.cad_axis(j, self.to_base) for j in SERVO}
        names = [*self.chain.joint_names, "gripper"]
        q = np.zeros(self.chain.dof)

        def cost(k: int, a: float) -> float:
            qq = q.copy()
            qq[k] = a
            F = self._frames(qq)
            p, d = self._axis_in(F, k + 1)
            cp, cd = cad[names[k + 1]]
            if k == 1:   # lift: where the elbow axis is
                return float(np.linalg.norm(_perp(p, d, cp)))
            if k == 2:   # elbow: the direction to the wrist axis (the forearms' lengths differ)
                e0, e1 = self._axis_in(F, 2)
                c0, c1 = cad[names[2]]
                return float(np.linalg.norm(_unit(_perp(e0, e1, p)) - _unit(_perp(c0, c1, cp))))
            return float(np.linalg.norm(np.cross(d, cd)))

        for k in range(self.chain.dof):
            q[k] = minimize_scalar(lambda a, k=k: cost(k, a), bounds=(-1.5, 1.5),
                                   method="bounded", options={"xatol": 1e-10}).x
        return q

    def placement(self, k: int) -> tuple[np.ndarray, float]:
        """(frame k <- assembly, mm) and the residual (mm): how far the next joint's CAD axis
        stays from armctl's after the moves of step 4 (the forearm's is its length's)."""
        T = np.linalg.inv(self.F[k]) @ self.to_base
        if k == 0:
            return T, 0.0
        a = np.asarray(self.joint[self.chain.joint_names[k - 1]].axis)
        p, _ = self.cad_axis(self.chain.joint_names[k - 1], T)
        T[:3, 3] -= p - a * (a @ p)
        name, o, e = self.child_axis(k)
        if abs(a @ e) < 0.5:   # the next axis crosses this one: slide along a until they meet
            T[:3, 3] -= a * (a @ _perp(o, e, self.cad_axis(name, T)[0]))
        return T, float(np.linalg.norm(_perp(o, e, self.cad_axis(name, T)[0])))

    def forearm_shift(self) -> np.ndarray:
        """In the forearm's frame: the CAD wrist axis's offset from [U]'s (mm)."""
        T, _ = self.placement(3)
        _, o, e = self.child_axis(3)
        return _perp(o, e, self.cad_axis("wrist_flex", T)[0])

    def part(self, i: int, T: np.ndarray) -> np.ndarray:
        """Instance i's edge segments moved by T @ its placement (mm)."""
        name, P = self.inst[i]
        M = T @ P
        return se.segments([p @ M[:3, :3].T + M[:3, 3] for p in self.parts[name]])

    def link(self, name: str, ids: list[int]) -> np.ndarray:
        """The segments of parts ``ids`` of link ``name`` in its frame (steps 4-6)."""
        k = LINKS[name][0]
        T, _ = self.placement(k)
        out = []
        for i in ids:
            tri = self.part(i, T)
            if name == "base" and i == SERVO["shoulder_pan"]:
                tri = se.clip(tri, [((0, 0, 1), PAN_HORN_Z)])
            if name == "forearm" and i in (SERVO["wrist_flex"], 2205):
                tri = self._shortened(tri, whole=i != 2205)
            out.append(tri)
        if name == "shoulder" and 432 in ids:
            horn = se.clip(self.part(SERVO["shoulder_pan"], self.placement(0)[0]),
                           [((0, 0, -1), -PAN_HORN_Z)])
            Fi = np.linalg.inv(self.F[1])
            out.append((horn.reshape(-1, 3) @ Fi[:3, :3].T + Fi[:3, 3]).reshape(-1, 3, 3))
        tri = np.concatenate(out)
        return self._swept(tri) if name == "jaw" else tri

    def _shortened(self, tri: np.ndarray, whole: bool) -> np.ndarray:
        """Step 5: all of ``tri`` (the wrist servo) or its part beyond the middle (the beam)
        moved back onto [U]'s wrist axis."""
        sh = self.forearm_shift()
        if whole:
            return tri - sh
        u = _unit(self.child_axis(3)[1])
        s = tri.reshape(-1, 3) @ u
        mid = 0.5 * (s.min() + s.max())
        near = se.clip(tri, [(tuple(u), mid)])
        far = se.clip(tri, [(tuple(-u), -mid)]) - sh
        return np.concatenate([near, far])

    @functools.cached_property
    def jaw_closing(self) -> float:
        """The angle (rad) about armctl's gripper axis that brings the moving jaw's finger
        (below JAW_FINGER_Z) to the fixed jaw (within 0.5 mm of its edges), searched both ways
        in 1 deg steps."""
        from scipy.spatial import cKDTree

        _, o, e = self.child_axis(5)
        fixed = cKDTree(_dense(self.link("gripper", LINKS["gripper"][1])))
        jaw = _dense(self.link("gripper", LINKS["jaw"][1]))
        jaw = jaw[jaw[:, 2] < JAW_FINGER_Z]
        for deg in range(1, 60):
            for sign in (1, -1):
                a = math.radians(sign * deg)
                if fixed.query(_rotate(jaw, o, e, a))[0].min() < 0.5:
                    return a
        raise ValueError("the moving jaw never meets the fixed one")

    def _swept(self, tri: np.ndarray) -> np.ndarray:
        _, o, e = self.child_axis(5)
        closed = self.jaw_closing
        opening = -math.copysign(math.radians(JAW_OPEN_DEG), closed)
        pts = tri.reshape(-1, 3)
        return np.concatenate([_rotate(pts, o, e, closed + t * opening).reshape(-1, 3, 3)
                               for t in np.linspace(0.0, 1.0, 31)])


def _dense(tri: np.ndarray, step: float = 0.5) -> np.ndarray:
    """Points every ``step`` mm along segments (a, b, b)."""
    a, b = tri[:, 0], tri[:, 1]
    n = np.maximum(1, (np.linalg.norm(b - a, axis=1) / step).astype(int))
    t = np.concatenate([np.linspace(0, 1, k + 1) for k in n])
    rep = np.repeat(np.arange(len(a)), n + 1)
    return a[rep] + t[:, None] * (b[rep] - a[rep])


def _ceil(x: float) -> float:
    return math.ceil(x * 10 - 1e-9) / 10


def _v(p: np.ndarray | list[float]) -> str:
    return "[" + ", ".join(f"{float(x) / 1e3:.4f}" for x in p) + "]"


def _entry(s: FittedBox | FittedCapsule, note: str) -> str:
    if isinstance(s, FittedBox):
        rpy = ", ".join(f"{float(x):.4f}" for x in matrix_to_rpy(s.rotation))
        body = f"box = {_v([_ceil(x + 2 * PAD) for x in s.size])}, center = {_v(s.center)}, " \
               f"rpy = [{rpy}]"
    else:
        body = f"capsule = [{_v(s.a)}, {_v(s.b)}], radius = {_ceil(s.radius + PAD) / 1e3:.4f}"
    return f"  {{ {body} }},  # {note}"


def _covered(shapes: list[FittedBox | FittedCapsule], p: np.ndarray) -> bool:
    """Whether every point of ``p`` (n, 3) lies in some box or capsule of ``shapes``."""
    inside = _inside([s for s in shapes if isinstance(s, FittedCapsule)], p, 1e-6)
    for b in shapes:
        if isinstance(b, FittedBox):
            inside |= np.all(np.abs((p - b.center) @ b.rotation) <= b.size / 2 + 1e-6, axis=1)
    return bool(inside.all())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("step_dir", type=Path)
    ap.add_argument("--config", default="koch")
    args = ap.parse_args(argv)
    cad = KochCad(args.step_dir, args.config)
    frame_joint = ("base", *cad.chain.joint_names)
    print("# assembly pose (deg): " + ", ".join(
        f"{n} {math.degrees(a):.2f}" for n, a in zip(cad.chain.joint_names, cad.q)))
    print(f"# forearm: CAD wrist axis {np.round(cad.forearm_shift(), 2).tolist()} mm from [U]'s")
    print(f"# jaw closes at {math.degrees(cad.jaw_closing):.1f} deg from the assembly's")
    for name, plan in PLAN.items():
        k = LINKS[name][0]
        _, residual = cad.placement(k)
        lines, shapes = [], []
        for ids, kind, region, note in plan:
            tri = cad.link(name, ids)
            tri = se.clip(tri, region) if region else tri
            parts = " + ".join(dict.fromkeys(NAMES.get(cad.inst[i][0], cad.inst[i][0])
                                             for i in ids))
            if name == "shoulder":
                parts += " + the pan XL430's horn"
            label = parts + (f": {note}" if note else "")
            fitted: list[FittedBox | FittedCapsule] = \
                [fit_box(tri, [np.eye(3)])] if kind == "box" else list(fit_capsules(tri, int(kind)))
            shapes += fitted
            lines += [_entry(s, label) for s in fitted]
        every = cad.link(name, LINKS[name][1]).reshape(-1, 3)
        if name == "base":
            every = every[every[:, 2] <= PAN_HORN_Z + 1e-6]
        if not _covered(shapes, every):
            print(f"{name}: some edge point is outside its shapes (a region left out?)",
                  file=sys.stderr)
            return 1
        print(f'\n[[link]]\nname = "{name}"\njoint = "{frame_joint[k]}"   # residual '
              f"{residual:.2f} mm")
        print("collision = [\n" + "\n".join(lines) + "\n]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
