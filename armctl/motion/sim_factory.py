"""Build the simulated arm of a config: virtual servos on a SimBus behind a ``sim://`` URL.

``port="sim"`` in :meth:`armctl.arm.Arm.open` comes here. The servos get the config's ids
and models (shadows and the gripper included) and start at the ``home`` pose (else the
middle of the soft limits). The bus is registered under a unique name, and the Arm
then opens ``sim://<name>`` through :func:`armctl.servos.open_bus` like any port, so the
whole host stack (official SDKs included) is exercised.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig, ServoConfig
    from armctl.kinematics.chain import Chain
    from armctl.servos.calibration import Calibration
    from armctl.sim.bus import SimBus
    from armctl.sim.physics.inertia import LinkInertia
    from armctl.sim.physics.linkage import Fingers
    from armctl.sim.physics.mjcf import ArmSpec, BoxObject, FingerSpec
    from armctl.sim.physics.world import PhysicsWorld
    from armctl.sim.servo import VirtualServo

_counter = itertools.count(1)


@dataclass
class SimArm:
    """A simulated arm: the SimBus, its registered name and URL, and the clock it runs on.

    ``world`` is its :class:`armctl.sim.physics.world.PhysicsWorld` when built with physics
    (push, place, remove, set_payload), else None.
    """

    bus: SimBus
    name: str
    url: str
    clock: Clock
    ids: dict[str, int]  # joint (or "<joint> (shadow)", gripper name) -> servo id
    world: PhysicsWorld | None = None

    def servo(self, joint: str) -> VirtualServo:
        """The VirtualServo driving ``joint`` (test backdoor: faults, hand moves)."""
        return self.bus.servo(self.ids[joint])

    def close(self) -> None:
        from armctl.sim import unregister_bus

        unregister_bus(self.name)


def start_q(cfg: ArmConfig) -> np.ndarray:
    """Where the simulated arm starts (q, SI): the named pose ``home``, else mid soft limits."""
    named = getattr(cfg, "poses", {}) or {}
    if "home" in named:
        return np.asarray(named["home"], dtype=float)
    return np.array([(j.soft_limits[0] + j.soft_limits[1]) / 2.0 for j in cfg.joints])


def build_sim_arm(cfg: ArmConfig, calibration: Calibration, clock: Clock, *,
                  start: Sequence[float] | np.ndarray | None = None,
                  wire_timing: bool = False, physics: bool = False) -> SimArm:
    """Create and register the simulated servos of ``cfg`` (see module doc); with
    ``physics`` their motion comes from a MuJoCo world of the arm (refused, before anything
    is built, when the arm has no mass data or MuJoCo is missing)."""
    from armctl.motion.driver import _shadow_ticks
    from armctl.sim import SimBus, register_bus

    spec = physics_spec(cfg) if physics else None
    q0 = start_q(cfg) if start is None else np.asarray(start, dtype=float)
    bus = SimBus(cfg.bus.protocol, baudrate=int(cfg.bus.baudrate), clock=clock,
                 wire_timing=wire_timing)
    ids: dict[str, int] = {}
    for j, q in zip(cfg.joints, q0):
        entry = calibration[j.name]
        ticks = entry.calibration.ticks_unclamped(float(q))
        bus.add_servo(entry.servo_id, entry.model, position=ticks)
        ids[j.name] = entry.servo_id
        sh = entry.shadow
        if sh is not None:
            mode = getattr(sh, "mode", "mirrored")
            if mode == "secondary-id":
                servo = bus.add_servo(int(sh.id), str(sh.model), position=ticks)
                _set_secondary(servo, entry.servo_id,
                               reverse=int(sh.direction) != int(entry.calibration.direction))
            else:
                bus.add_servo(int(sh.id), str(sh.model), position=_shadow_ticks(entry, float(q)))
            ids[f"{j.name} (shadow)"] = int(sh.id)
    g = getattr(cfg, "gripper", None)
    if g is not None and g.servo is not None:
        entry = calibration[g.name]
        lo, hi = entry.calibration.limits
        gq = getattr(g, "open", None)
        gq = (lo + hi) / 2.0 if gq is None else min(max(float(gq), lo), hi)
        bus.add_servo(entry.servo_id, entry.model, position=entry.calibration.ticks_unclamped(gq))
        ids[g.name] = entry.servo_id
    world = _attach_world(cfg, calibration, bus, ids, spec, clock) if spec is not None else None
    name = f"{cfg.name}-{os.getpid()}-{next(_counter)}"
    register_bus(name, bus)
    return SimArm(bus, name, f"sim://{name}", clock, ids, world)


# ---- physics: the config's kinematics and the arm's mass data as a MuJoCo world ----------
def _driven(cfg: ArmConfig) -> list[tuple[str, ServoConfig]]:
    """(joint or gripper name, its ServoConfig) of every servo-driven axis."""
    out = [(j.name, j.servo) for j in cfg.joints if j.servo is not None]
    g = getattr(cfg, "gripper", None)
    if g is not None and g.servo is not None:
        out.append((g.name, g.servo))
    return out


def _drive_terms(servos: list[tuple[str, float]]) -> tuple[float, float]:
    """Reflected rotor inertia and gear friction at a joint driven by ``servos``
    ((model, horn radians per joint unit) each)."""
    from armctl.sim.physics import drive, physics

    armature = friction = 0.0
    for model, gear in servos:
        motor = drive.Motor.of(physics(model), model)
        armature += motor.rotor_inertia * gear * gear
        friction += drive.GEAR_FRICTION * motor.stall_nm * abs(gear)
    return armature, friction


def _gear(direction: int, gear_ratio: float) -> float:
    """Horn radians per joint unit of a servo (the calibration's scale, signed)."""
    return gear_ratio / direction  # q_per_tick = direction * rad_per_tick / gear_ratio


def physics_spec(cfg: ArmConfig) -> ArmSpec:
    """The :class:`armctl.sim.physics.mjcf.ArmSpec` of ``cfg``: joint frames from its
    chain, masses from ``armctl/data/physics/<arm>.toml`` (refused naming what is missing)."""
    from armctl.errors import ConfigError
    from armctl.sim.physics.inertia import data_file, load_inertials, require
    from armctl.sim.physics.jaws import load_jaws
    from armctl.sim.physics.linkage import load_fingers
    from armctl.sim.physics.mjcf import ArmSpec, BodySpec
    from armctl.sim.physics.world import load_mujoco

    path = data_file(cfg.name)
    names = [n for n, _ in _driven(cfg)]
    if not path.exists():
        raise ConfigError(f"{cfg.name}: no mass data for physics (looked for {path.name} in "
                          f"armctl/data/physics/); it needs [links.<name>] mass/com/inertia "
                          f"for {', '.join(names)} (tools/import_inertials.py reads a URDF)")
    links = load_inertials(path)
    require(links, names, f"{cfg.name} ({path.name})")
    load_mujoco()  # refuse now, not after the servos exist
    chain = cfg.chain
    frames = chain.fk_frames(np.zeros(chain.dof))
    tool = np.linalg.inv(frames[chain.dof]) @ frames[chain.dof + 1]
    fingers, jaws = load_fingers(path), load_jaws(path)
    # with sliding fingers the wrist's capsule ends where their rail is, with jaw faces at
    # their palm: the TCP lies between the pads, where the box goes
    wrist_end = tool[:3, 3] if fingers is None else (tool @ np.append(fingers.origin, 1.0))[:3]
    if jaws is not None:
        wrist_end = np.asarray(jaws.palm)
    servo_of = dict(_driven(cfg))
    bodies: list[BodySpec] = []
    for i, j in enumerate(cfg.joints):
        ends = [chain.origins[i + 1][:3, 3] if i + 1 < chain.dof else wrist_end]
        sv = servo_of.get(j.name)
        terms = [(sv.model, _gear(sv.direction, sv.gear_ratio))] if sv else []
        if sv is not None and sv.shadow is not None:
            terms.append((sv.shadow.model, abs(terms[0][1])))
        armature, friction = _drive_terms(terms)
        bodies.append(BodySpec(j.name, bodies[-1].name if bodies else None, chain.origins[i],
                               tuple(chain.axes[i]), chain.joint_types[i],
                               tuple(chain.limits[i]), links[j.name],
                               tuple(tuple(e) for e in ends), armature, friction))
    g = getattr(cfg, "gripper", None)
    for parent, joint in chain.branches:
        if g is None or joint.name != g.name or joint.type == "fixed":
            continue
        armature, friction = _drive_terms([(g.servo.model, _gear(
            g.servo.direction, g.servo.gear_ratio))])
        if jaws is not None:  # the faces measured on the vendor's jaws, no capsules
            into_jaw = np.linalg.inv(joint.origin)
            pads = tuple(tuple((into_jaw @ np.append(c, 1.0))[:3]) for c in jaws.spheres(True))
            bodies.append(BodySpec(g.name, parent, joint.origin, joint.axis, joint.type,
                                   tuple(g.limits), links[g.name], (), armature, friction,
                                   jaw_pads=pads, pad_radius=jaws.sphere_radius,
                                   fixed_pads=tuple(tuple(c) for c in jaws.spheres(False))))
            continue
        # the jaw reaches to where the tool is when closed; the fixed jaw is the moving one
        # just beyond closed (one jaw's thickness), so they meet at `closed`
        closed = np.linalg.inv(joint.origin @ joint.motion(g.closed))
        tip = (closed @ np.append(tool[:3, 3], 1.0))[:3]
        radius = _radius(chain)
        beyond = 2.0 * radius / (float(np.linalg.norm(tip)) if joint.type == "revolute" else 1.0)
        side = 1.0 if g.closed >= g.open else -1.0
        fixed = joint.origin @ joint.motion(g.closed + side * beyond)
        jaw = ((fixed @ np.array([0.0, 0.0, 0.0, 1.0]))[:3], (fixed @ np.append(tip, 1.0))[:3])
        bodies.append(BodySpec(g.name, parent, joint.origin, joint.axis, joint.type,
                               tuple(g.limits), links[g.name], (tuple(tip),), armature,
                               friction, (tuple(jaw[0]), tuple(jaw[1]))))
    if g is not None and g.servo is not None and g.name not in {b.name for b in bodies}:
        # no joint geometry in the config: the horn turns about the tool's x axis at the
        # tool (an assumption; its mass still loads the wrist), with no jaw geoms
        armature, friction = _drive_terms([(g.servo.model, _gear(
            g.servo.direction, g.servo.gear_ratio))])
        bodies.append(BodySpec(g.name, cfg.joints[-1].name, tool, (1.0, 0.0, 0.0), g.type,
                               tuple(g.limits), links[g.name], (), armature, friction))
    finger_specs = () if fingers is None or g is None else \
        _finger_specs(fingers, links, cfg.joints[-1].name, tool, tuple(g.limits), path.name)
    return ArmSpec(cfg.name, chain.base, tuple(bodies), cfg.joints[-1].name, tool,
                   cfg.safety.table_z, _radius(chain), fingers=finger_specs)


def _finger_specs(fingers: Fingers, links: dict[str, LinkInertia], parent: str, tool: np.ndarray,
                  horn_range: tuple[float, float], where: str) -> tuple[FingerSpec, ...]:
    """The two sliding fingers of ``fingers`` (a :class:`armctl.sim.physics.linkage.Fingers`)
    on body ``parent``: their frame at ``tool`` @ origin (the tool's axes), the first finger
    sliding along +y, the second along -y, both tied to the horn over ``horn_range`` rad."""
    from armctl.sim.physics.inertia import require
    from armctl.sim.physics.mjcf import FingerSpec

    require(links, fingers.names, where)
    origin = tool.copy()
    origin[:3, 3] = (tool @ np.append(fingers.origin, 1.0))[:3]
    coupling = fingers.linkage.coupling(*horn_range)
    half = ((fingers.pad_x[1] - fingers.pad_x[0]) / 2, fingers.pad_thickness / 2,
            fingers.pad_height / 2)
    out = []
    for side, name in zip((1.0, -1.0), fingers.names):
        # the gripping face lies pad_inset inward of the finger's travel; the pad behind it
        centre = ((fingers.pad_x[0] + fingers.pad_x[1]) / 2,
                  -side * (fingers.pad_inset - fingers.pad_thickness / 2), 0.0)
        out.append(FingerSpec(name, parent, origin, (0.0, side, 0.0), fingers.travel,
                              links[name], fingers.horn, coupling, (centre, half)))
    return tuple(out)


def _radius(chain: Chain) -> float:
    """The links' capsule radius (m): 3 % of the reach, 8..20 mm."""
    return float(min(0.02, max(0.008, 0.03 * chain.reach())))


def _attach_world(cfg: ArmConfig, calibration: Calibration, bus: SimBus, ids: dict[str, int],
                  spec: ArmSpec, clock: Clock) -> PhysicsWorld:
    """Build the world and let every servo (shadows too) drive its joint."""
    from armctl.sim.physics.world import PhysicsWorld

    world = PhysicsWorld(spec, clock)
    for name, servo_cfg in _driven(cfg):
        cal = calibration[name].calibration
        tick0, k = cal.linear()
        world.attach(bus.servo(ids[name]), name, tick0, k)
        sh = servo_cfg.shadow
        if sh is not None:
            shadow = bus.servo(ids[f"{name} (shadow)"])
            if getattr(sh, "mode", "mirrored") == "secondary-id":
                world.attach(shadow, name, tick0, k)  # counts as its primary (reverse bit)
            else:
                world.attach(shadow, name, *cal.mirrored(shadow.table, sh.direction).linear())
    bus.world = world
    return world


def _set_secondary(servo: VirtualServo, primary: int, *, reverse: bool) -> None:
    """Make a shadow listen to its primary's id (Dynamixel Secondary ID), turning the
    other way (Drive Mode bit 0) when it is mounted mirrored - as the arm's setup does."""
    servo.set("secondary_id", int(primary))
    if reverse:
        servo.set("drive_mode", servo.get("drive_mode") | 1)


def box_between_jaws(cfg: ArmConfig, world: PhysicsWorld, q: np.ndarray, side: float,
                     height: float, mass: float) -> BoxObject:
    """A box of ``side`` x ``side`` x ``height`` m and ``mass`` kg standing on the table
    between the open jaws of the arm at joints ``q``, as a
    :class:`armctl.sim.physics.mjcf.BoxObject` for ``world.place``: beside the closed tip,
    toward the open jaw; or, between sliding fingers, centred on the TCP, square to them."""
    from armctl.sim.physics.mjcf import BoxObject

    g = cfg.gripper
    if g is None:
        from armctl.errors import ArgumentError

        raise ArgumentError(f"box_between_jaws: {cfg.name} has no gripper in its config")
    tcp = cfg.chain.fk(q)[:3, 3]
    table = cfg.safety.table_z or 0.0
    if world.spec.fingers:  # sliding fingers close on the TCP from both sides
        R = cfg.chain.fk(q)[:3, :3]
        return BoxObject((side, side, height), mass,
                         (float(tcp[0]), float(tcp[1]), table + height / 2),
                         float(np.arctan2(R[1, 0], R[0, 0])))  # faces square to the pads
    jaw = next(b for b in world.spec.bodies if b.name == g.name)
    frames = cfg.chain.fk_all(q, {g.name: g.open})
    if jaw.fixed_pads:  # gripping faces: just clear of the fixed jaw's, square to it
        carrier = frames[jaw.parent or "base"]  # the body the fixed jaw is part of
        pads = [(carrier @ np.append(p, 1.0))[:3] for p in jaw.fixed_pads]
        fixed = np.mean(pads, axis=0)
        toward = (frames[g.name] @ np.append(np.mean(jaw.jaw_pads, axis=0), 1.0))[:3] - fixed
        toward[2] = 0.0
        toward /= np.linalg.norm(toward)
        # the jaws may lean: the face's nearest point below the box's top sets where it goes
        near = max(float((p - fixed) @ toward) for p in pads
                   if p[2] < table + height + jaw.pad_radius)
        c = fixed + toward * (near + side / 2 + jaw.pad_radius + 0.002)
        return BoxObject((side, side, height), mass, (float(c[0]), float(c[1]),
                                                      table + height / 2),
                         float(np.arctan2(toward[1], toward[0])))
    away = (frames[g.name] @ np.append(jaw.ends[0], 1.0))[:3] - tcp
    away[2] = 0.0
    away /= np.linalg.norm(away)
    c = tcp + away * (side / 2 + world.spec.radius + 0.002)
    return BoxObject((side, side, height), mass, (float(c[0]), float(c[1]), table + height / 2))
