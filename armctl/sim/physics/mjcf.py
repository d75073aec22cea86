"""The MJCF model of an arm: its joint frames, link masses, primitive geoms, table, objects.

The arm comes in as plain data (:class:`ArmSpec`: 4x4 frames, axes, limits, masses) so this
device-side module never reads a config: ``armctl.motion.sim_factory`` fills it in from the
config's kinematics, which makes the model's forward kinematics the config's.

Bodies are named after the joints that move them; the tool is the site ``tool``. Geoms are
capsules from each joint frame to the next (no meshes): they touch the table and objects but
not each other (self-contact is the collision layer's job, not the physics'). Sliding fingers
and revolute jaws with measured faces grip through small spheres at their faces' corners
(``_pads``). The table is a
plane at ``table_z`` in the base frame. Units SI; frames as in ``armctl.kinematics``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from armctl.errors import ConfigError
from armctl.sim.physics.inertia import LinkInertia

TIMESTEP_S = 0.001  # 1 kHz: the servos' firmware loops run at this rate too
# the loops' trajectory and limits are planned every PLAN_STEPS steps (10 ms); MuJoCo runs
# the loop law itself every step (armctl.sim.physics.drive.Plan)
PLAN_STEPS = 10
# while every servo rests on its goal (nothing to plan but the same law again), the loops'
# bookkeeping (heat, overload timer) runs every IDLE_PLAN_STEPS steps (100 ms) instead
IDLE_PLAN_STEPS = 100
# contact groups: the arm meets the world (table, objects), never itself
_ARM, _WORLD = 1, 2


@dataclass(frozen=True)
class BodySpec:
    """One moving body: the joint ``name`` that moves it, hung from ``parent`` (a body name,
    None for the base) at ``origin`` (4x4 parent <- joint frame before the motion, m), turning
    (revolute, rad) or sliding (prismatic, m) about ``axis`` within ``limits``.

    ``link`` is its mass data (joint frame); ``ends`` the points (joint frame, m) its capsule
    geoms reach to (the next joint, the tool); ``armature`` (kg m^2 or kg) and
    ``frictionloss`` (N m or N) are the drive's reflected rotor inertia and gear friction.
    """

    name: str
    parent: str | None
    origin: np.ndarray
    axis: tuple[float, float, float]
    kind: str
    limits: tuple[float, float]
    link: LinkInertia
    ends: tuple[tuple[float, float, float], ...] = ()
    armature: float = 0.0
    frictionloss: float = 0.0
    # a gripper's fixed jaw: a capsule (from, to) in the parent body's frame (m)
    fixed_jaw: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    # or the jaws' gripping faces (armctl.sim.physics.jaws): sphere centres of the moving
    # jaw (this body's frame) and of the fixed jaw (the parent's), radius ``pad_radius`` m
    jaw_pads: tuple[tuple[float, float, float], ...] = ()
    fixed_pads: tuple[tuple[float, float, float], ...] = ()
    pad_radius: float = 0.0


@dataclass(frozen=True)
class FingerSpec:
    """A finger sliding along ``axis`` (a unit vector of ``parent``'s frame) from ``origin``
    (4x4 parent <- finger frame at travel 0, m) within ``limits`` (m), its travel tied to
    the ``horn`` joint by ``coupling`` (travel = sum c_k q^k, q the horn's rad).

    ``link`` is its mass data (finger frame); ``pad`` its gripping pad, a box (centre and
    half sizes, m, finger frame) that touches through a sphere at each corner of its face.
    """

    name: str
    parent: str
    origin: np.ndarray
    axis: tuple[float, float, float]
    limits: tuple[float, float]
    link: LinkInertia
    horn: str
    coupling: tuple[float, ...]
    pad: tuple[tuple[float, float, float], tuple[float, float, float]]


# the fingers' coupling to their horn is a linkage of metal and hard plastic: a constraint
# as stiff as MuJoCo makes one (the shortest time constant it takes at a 1 ms step, the
# impedance at its maximum), so a squeeze reaches the horn with microns of give (tested:
# 3 um at 19 N per finger); MuJoCo's default (20 ms, 0.9-0.95) gave 4 mm
COUPLING_SOLREF, COUPLING_SOLIMP = "0.002 1", "0.9999 0.9999 0.001"
# the pads against a box: stiffer than MuJoCo's default contact (20 ms), which let a
# 19 N squeeze sink 2.4 mm into the box (now 0.5 mm); printed plastic on a rigid box gives
# far less
PAD_SOLREF, PAD_SOLIMP = "0.004 1", "0.99 0.999 0.001"


@dataclass(frozen=True)
class BoxObject:
    """A free box: ``size`` (x, y, z) m, ``mass`` kg, centre ``xyz`` m and ``yaw`` rad in
    the base frame."""

    size: tuple[float, float, float]
    mass: float
    xyz: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class ArmSpec:
    """An arm for the physics: ``base`` (4x4 world <- base), its bodies in parent-first
    order, the tool (a body and 4x4 body <- tool), the table plane height in the base frame
    (None: no table) and the capsule radius (m). ``fingers``: sliding fingers a horn drives
    (none: the gripper, if any, is one of ``bodies``)."""

    name: str
    base: np.ndarray
    bodies: tuple[BodySpec, ...]
    tool_body: str
    tool: np.ndarray
    table_z: float | None
    radius: float = 0.012
    friction: float = 1.0
    objects: dict[str, BoxObject] = field(default_factory=dict)
    payload_kg: float = 0.0
    fingers: tuple[FingerSpec, ...] = ()


def _quat(R: np.ndarray) -> str:
    """w x y z of a rotation matrix (Shepperd's method: the largest pivot first)."""
    t = float(np.trace(R))
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = ((R[k, j] - R[j, k]) / s, v[0], v[1], v[2])
    return " ".join(f"{c:.17g}" for c in q)


def _vec(v: Iterable[float]) -> str:
    return " ".join(f"{float(c):.17g}" for c in v)


def _place(el: ET.Element, T: np.ndarray) -> None:
    el.set("pos", _vec(T[:3, 3]))
    el.set("quat", _quat(T[:3, :3]))


def _capsules(body: ET.Element, ends: Iterable[Iterable[float]], radius: float) -> None:
    for k, end in enumerate(ends):
        p = np.asarray(end, dtype=float)
        kind, size = ("capsule", f"{radius}") if np.linalg.norm(p) > 1e-4 else ("sphere",
                                                                                f"{radius}")
        g = ET.SubElement(body, "geom", name=f"{body.get('name')}_{k}", type=kind, size=size,
                          contype=str(_ARM), conaffinity=str(_WORLD), mass="0")
        if kind == "capsule":
            g.set("fromto", _vec([0.0, 0.0, 0.0, *p]))


def check_box(name: str, box: BoxObject, table_z: float | None) -> None:
    """Refuse a box the physics cannot take: sizes and mass not positive and finite, a
    position not finite, or a box reaching into the table."""
    nums = [*box.size, box.mass, *box.xyz, box.yaw]
    if not all(math.isfinite(v) for v in nums):
        raise ConfigError(f"object {name!r}: every size, mass and position must be finite")
    if min(box.size) <= 0:
        raise ConfigError(f"object {name!r}: sizes must be > 0 m, got {box.size}")
    if box.mass <= 0:
        raise ConfigError(f"object {name!r}: mass must be > 0 kg, got {box.mass}")
    if table_z is not None and box.xyz[2] - box.size[2] / 2 < table_z - 1e-9:
        raise ConfigError(f"object {name!r}: its bottom ({box.xyz[2] - box.size[2] / 2:.4f} m) "
                          f"is inside the table (table_z {table_z:.4f} m); put its centre at "
                          f"z >= {table_z + box.size[2] / 2:.4f} m")


def _pads(body: ET.Element, name: str, centres: Iterable[Iterable[float]], radius: float,
          friction: float) -> None:
    """Gripping-face spheres of ``radius`` m at ``centres`` (the body's frame, m)."""
    for k, c in enumerate(centres):
        ET.SubElement(body, "geom", name=f"{name}_pad_{k}", type="sphere", size=f"{radius}",
                      pos=_vec(c), contype=str(_ARM), conaffinity=str(_WORLD), mass="0",
                      friction=f"{friction} 0.005 0.0001", solref=PAD_SOLREF,
                      solimp=PAD_SOLIMP)


def _fingers(root: ET.Element, spec: ArmSpec, made: dict[str, ET.Element]) -> None:
    """The sliding fingers' bodies, each with its pad, tied to its horn by a joint coupling."""
    if not spec.fingers:
        return
    equality = ET.SubElement(root, "equality")
    for f in spec.fingers:
        el = ET.SubElement(made[f.parent], "body", name=f.name)
        _place(el, f.origin)
        xx, yy, zz, xy, xz, yz = f.link.inertia
        ET.SubElement(el, "inertial", pos=_vec(f.link.com), mass=f"{f.link.mass:.17g}",
                      fullinertia=_vec((xx, yy, zz, xy, xz, yz)))
        ET.SubElement(el, "joint", name=f.name, type="slide", axis=_vec(f.axis),
                      range=_vec(f.limits), limited="true")
        # the pad as a sphere at each corner of its face (one contact each: a box pad on a
        # box made up to 8, and the contacts were most of a held grasp's step)
        (cx, cy, cz), (hx, hy, hz) = f.pad
        r = hy
        corners = [(cx + sx * (hx - r), cy, cz + sz * (hz - r))
                   for sx, sz in ((-1, -1), (-1, 1), (1, -1), (1, 1))]
        _pads(el, f.name, corners, r, spec.friction)
        ET.SubElement(equality, "joint", joint1=f.name, joint2=f.horn,
                      polycoef=_vec((*f.coupling, 0.0, 0.0, 0.0, 0.0, 0.0)[:5]),
                      solref=COUPLING_SOLREF, solimp=COUPLING_SOLIMP)


def to_mjcf(spec: ArmSpec) -> str:
    """The MJCF text of ``spec`` (model name = the arm's name)."""
    root = ET.Element("mujoco", model=spec.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    # impratio 10: friction as stiff as the normal force (MuJoCo advises > 1 for grasping;
    # at 1 a held box crept out of the fingers)
    ET.SubElement(root, "option", timestep=f"{TIMESTEP_S}", integrator="implicitfast",
                  impratio="10",
                  gravity="0 0 -9.81")
    world = ET.SubElement(root, "worldbody")
    base = ET.SubElement(world, "body", name="base")
    _place(base, spec.base)
    if spec.table_z is not None:
        ET.SubElement(base, "geom", name="table", type="plane", size="0 0 0.05",
                      pos=f"0 0 {spec.table_z:.17g}", contype=str(_WORLD),
                      conaffinity=str(_ARM), friction=f"{spec.friction} 0.005 0.0001")
    made: dict[str, ET.Element] = {}
    for b in spec.bodies:
        parent = base if b.parent is None else made[b.parent]
        el = ET.SubElement(parent, "body", name=b.name)
        _place(el, b.origin)
        link = b.link
        xx, yy, zz, xy, xz, yz = link.inertia
        ET.SubElement(el, "inertial", pos=_vec(link.com), mass=f"{link.mass:.17g}",
                      fullinertia=_vec((xx, yy, zz, xy, xz, yz)))
        ET.SubElement(el, "joint", name=b.name, type="hinge" if b.kind == "revolute" else "slide",
                      axis=_vec(b.axis), range=_vec(b.limits), limited="true",
                      armature=f"{b.armature:.17g}", frictionloss=f"{b.frictionloss:.17g}")
        _capsules(el, b.ends, spec.radius)
        if b.fixed_jaw is not None:
            ET.SubElement(parent, "geom", name=f"{b.name}_fixed_jaw", type="capsule",
                          size=f"{spec.radius}", fromto=_vec([*b.fixed_jaw[0], *b.fixed_jaw[1]]),
                          contype=str(_ARM), conaffinity=str(_WORLD), mass="0")
        _pads(el, b.name, b.jaw_pads, b.pad_radius, spec.friction)
        _pads(parent, f"{b.name}_fixed", b.fixed_pads, b.pad_radius, spec.friction)
        made[b.name] = el
    _fingers(root, spec, made)
    actuators = ET.SubElement(root, "actuator")
    for b in spec.bodies:  # the servos' position loop: gains, bias, limit set by the world
        ET.SubElement(actuators, "general", name=f"drive:{b.name}", joint=b.name,
                      dyntype="integrator", gaintype="fixed", biastype="affine",
                      gainprm="0", biasprm="0 0 0", forcelimited="true", forcerange="-1 1")
    tool_parent = made[spec.tool_body]
    tool = ET.SubElement(tool_parent, "site", name="tool", size="0.004")
    _place(tool, spec.tool)
    if spec.payload_kg > 0:
        payload = ET.SubElement(tool_parent, "body", name="payload")
        _place(payload, spec.tool)
        i = 0.4 * spec.payload_kg * 0.01 ** 2  # a 1 cm ball
        ET.SubElement(payload, "inertial", pos="0 0 0", mass=f"{spec.payload_kg:.17g}",
                      diaginertia=_vec((i, i, i)))
    for name, box in spec.objects.items():
        check_box(name, box, spec.table_z)
        T = np.eye(4)
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = box.xyz
        body = ET.SubElement(world, "body", name=f"object:{name}")  # free: a child of the world
        _place(body, spec.base @ T)
        ET.SubElement(body, "freejoint", name=f"object:{name}")
        ET.SubElement(body, "geom", name=f"object:{name}", type="box",
                      size=_vec(np.asarray(box.size) / 2), mass=f"{box.mass:.17g}",
                      contype=str(_ARM | _WORLD), conaffinity=str(_ARM | _WORLD),
                      friction=f"{spec.friction} 0.005 0.0001")
    return ET.tostring(root, encoding="unicode")
