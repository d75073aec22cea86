"""The physics world behind a simulated bus: MuJoCo steps the arm the servos drive.

    world = PhysicsWorld(spec, clock)           # spec: armctl.sim.physics.mjcf.ArmSpec
    world.attach(servo, "shoulder_lift", tick0, ticks_per_rad)
    bus.world = world                           # the bus's clock now steps the physics

Time: the world steps in fixed ``TIMESTEP_S`` (1 ms) steps up to the clock's ``now()`` when
anything asks (a packet, a test reading a servo), so with the stepped clock the same commands
give the same motion, bit for bit. Everything the world is told from outside (push a link,
place or remove a box, set a payload) is checked first and refused with what to fix.

A physics failure (a state that is no longer finite) is not a hang: the world stops, every
servo on it goes silent (the host's lost-link stop) and :attr:`failure` says what happened.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from armctl.errors import ConfigError, PhysicsError
from armctl.sim.physics.drive import ServoDrive
from armctl.sim.physics.mjcf import TIMESTEP_S, ArmSpec, BoxObject, check_box, to_mjcf

INSTALL_HINT = "pip install 'armctl-servos[physics]' (MuJoCo >= 4, Python >= 3.11)"


def load_mujoco() -> Any:
    """The ``mujoco`` module, or a PhysicsError saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise PhysicsError(f"physics needs MuJoCo, which is not installed: {INSTALL_HINT}") \
            from exc
    return mujoco


class PhysicsWorld:
    """MuJoCo model + data of one arm, stepped on ``clock`` (see module doc)."""

    def __init__(self, spec: ArmSpec, clock: Any) -> None:
        self.mujoco = load_mujoco()
        self.spec = spec
        self.clock = clock
        self.drives: list[ServoDrive] = []
        self.failure: str | None = None
        self._pushes: list[tuple[int, np.ndarray, float]] = []  # body, force N, until s
        self._t = float(clock.now())
        self._compile(None)

    # ---- the model ------------------------------------------------------------------------
    def _compile(self, old: Any) -> None:
        mj = self.mujoco
        try:
            self.model = mj.MjModel.from_xml_string(to_mjcf(self.spec))
        except ValueError as exc:
            raise PhysicsError(f"{self.spec.name}: MuJoCo refused the model: {exc}") from exc
        self.data = mj.MjData(self.model)
        if old is not None:  # carry the arm's state over; objects start where placed
            for name in (b.name for b in self.spec.bodies):
                jn, jo = self.model.joint(name), old.model.joint(name)
                self.data.qpos[jn.qposadr[0]] = old.data.qpos[jo.qposadr[0]]
                self.data.qvel[jn.dofadr[0]] = old.data.qvel[jo.dofadr[0]]
            self.data.time = old.data.time
        mj.mj_forward(self.model, self.data)
        self._body_ids = {b.name: self.model.body(b.name).id for b in self.spec.bodies}
        for drive in self.drives:
            j = self.model.joint(drive.joint)
            drive.dof, drive.qpos_adr = int(j.dofadr[0]), int(j.qposadr[0])

    def _rebuild(self, spec: ArmSpec) -> None:
        class _Old:
            model, data = self.model, self.data
        self.advance_to(self.clock.now())
        self.spec = spec
        self._compile(_Old)
        self._pushes.clear()

    def joint_q(self, joint: str) -> float:
        """Present joint value (rad or m) of ``joint``."""
        return float(self.data.qpos[self.model.joint(joint).qposadr[0]])

    def set_q(self, joint: str, q: float) -> None:
        """Put ``joint`` at ``q`` at rest (a hand moving a torque-off horn)."""
        j = self.model.joint(joint)
        self.data.qpos[j.qposadr[0]] = q
        self.data.qvel[j.dofadr[0]] = 0.0
        self.mujoco.mj_forward(self.model, self.data)

    def tool_pose(self) -> np.ndarray:
        """4x4 world <- tool of the physics model now."""
        site = self.data.site("tool")
        T = np.eye(4)
        T[:3, :3] = np.asarray(site.xmat).reshape(3, 3)
        T[:3, 3] = site.xpos
        return T

    # ---- servos ---------------------------------------------------------------------------
    def attach(self, servo: Any, joint: str, tick0: float, k: float) -> ServoDrive:
        """Let ``servo`` drive ``joint``: it counts ``ticks = tick0 + k q``. The joint starts
        where the servo's present position says."""
        if joint not in self._body_ids:
            raise ConfigError(f"{self.spec.name}: no joint {joint!r} in the physics model")
        j = self.model.joint(joint)
        drive = ServoDrive(servo, joint, int(j.dofadr[0]), int(j.qposadr[0]), tick0, k)
        drive.world = self
        self.set_q(joint, drive.q_of(servo.position))
        servo._t = self._t
        self.drives.append(drive)
        return drive

    # ---- time -----------------------------------------------------------------------------
    def advance_to(self, now: float) -> None:
        """Step the world (and every attached servo) up to ``now`` seconds."""
        h = TIMESTEP_S
        n = math.floor((now - self._t) / h + 1e-9)
        if n <= 0 or self.failure is not None:
            return
        for d in self.drives:
            d.read_registers()
        mj, m, data = self.mujoco, self.model, self.data
        qpos, qvel, qfrc, xfrc = data.qpos, data.qvel, data.qfrc_applied, data.xfrc_applied
        drives = self.drives
        for _ in range(n):
            qfrc[:] = 0.0
            for d in drives:
                qfrc[d.dof] += d.control(qpos[d.qpos_adr], qvel[d.dof], h)
            xfrc[:] = 0.0
            if self._pushes:
                now_s = self._t
                self._pushes = [p for p in self._pushes if p[2] > now_s + 1e-12]
                for body, force, _until in self._pushes:
                    xfrc[body, :3] += force
            mj.mj_step(m, data)
            self._t += h
        if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            self._fail("the simulated state stopped being finite (an unstable contact or "
                       "an impossible force)")
            return
        for d in drives:
            d.sense(qpos[d.qpos_adr], qvel[d.dof])
            d.servo._t = now
            d.servo._check_temperature()

    def _fail(self, why: str) -> None:
        self.failure = f"{self.spec.name}: physics stopped at t = {self._t:.3f} s: {why}"
        for d in self.drives:
            d.servo.faults.unplugged = True

    # ---- the world's things (checked first: a refusal changes nothing) ---------------------
    def push(self, joint: str, force: Any, duration: float) -> None:
        """Push the body moved by ``joint`` with ``force`` (N, world frame, at its centre of
        mass) for ``duration`` s from now."""
        f = np.asarray(force, dtype=float).reshape(-1)
        if f.shape != (3,) or not np.isfinite(f).all():
            raise ConfigError(f"push: force must be 3 finite numbers (N), got {force!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"push: duration must be > 0 s, got {duration!r}")
        if joint not in self._body_ids:
            raise ConfigError(f"push: no link {joint!r}; links: {', '.join(self._body_ids)}")
        self.advance_to(self.clock.now())
        self._pushes.append((self._body_ids[joint], f, self._t + float(duration)))

    def place(self, name: str, box: BoxObject) -> None:
        """Put box ``name`` into the world (replacing one of that name)."""
        check_box(name, box, self.spec.table_z)
        self._rebuild(replace(self.spec, objects={**self.spec.objects, name: box}))

    def remove(self, name: str) -> None:
        """Take box ``name`` out of the world."""
        if name not in self.spec.objects:
            known = ", ".join(self.spec.objects) or "none"
            raise ConfigError(f"no object named {name!r} (objects: {known})")
        self._rebuild(replace(self.spec, objects={k: v for k, v in self.spec.objects.items()
                                                  if k != name}))

    def set_payload(self, kg: float) -> None:
        """A point mass of ``kg`` at the tool (0 takes it away)."""
        if not (math.isfinite(kg) and kg >= 0):
            raise ConfigError(f"payload must be a finite mass >= 0 kg, got {kg!r}")
        self._rebuild(replace(self.spec, payload_kg=float(kg)))

    def object_pose(self, name: str) -> np.ndarray:
        """4x4 world <- box ``name`` now."""
        if name not in self.spec.objects:
            raise ConfigError(f"no object named {name!r}")
        b = self.data.body(f"object:{name}")
        T = np.eye(4)
        T[:3, :3] = np.asarray(b.xmat).reshape(3, 3)
        T[:3, 3] = b.xpos
        return T
