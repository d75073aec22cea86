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
import os
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any  # Any: MuJoCo's module and models (no types)

import numpy as np

from armctl.clock import Clock
from armctl.errors import ArgumentError, ConfigError, PhysicsError
from armctl.sim.physics.drive import Plan, ServoDrive
from armctl.sim.physics.mjcf import (
    IDLE_PLAN_STEPS,
    PLAN_STEPS,
    TIMESTEP_S,
    ArmSpec,
    BoxObject,
    check_box,
    to_mjcf,
)

if TYPE_CHECKING:
    from armctl.sim.servo import VirtualServo

# the world is at rest when a whole idle period (IDLE_PLAN_STEPS, 0.1 s) stepped by MuJoCo
# moved no coordinate more than REST_MOVE (m or rad, quaternion parts too) and left no speed
# above REST_SPEED (m/s or rad/s): until something changes it is not stepped, only the
# loops' bookkeeping (heat, overload timer) runs on. What is lost is the end of a settling
# creep (joint friction and the contacts under load give way exponentially, a few seconds'
# time constant on a held grasp): a few microradians (3.2e-6 rad on a PX100 grasp after 35 s,
# tests/physics/test_physics_scenarios.py)
REST_MOVE = 1e-7
REST_SPEED = 1e-6
INSTALL_HINT = "pip install 'armctl-servos[physics]' (MuJoCo >= 4, Python >= 3.11)"


def load_mujoco() -> Any:
    """The ``mujoco`` module, or a PhysicsError saying how to install it.

    armctl never renders: unless the user chose an OpenGL backend (``MUJOCO_GL``), MuJoCo is
    imported without one, which saves the ~1-2 s its windowing library search costs."""
    unset = "MUJOCO_GL" not in os.environ
    if unset:
        os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco
    except ImportError as exc:
        raise PhysicsError(f"physics needs MuJoCo, which is not installed: {INSTALL_HINT}") \
            from exc
    finally:
        if unset:  # the process's environment is left as it was
            del os.environ["MUJOCO_GL"]
    return mujoco


class PhysicsWorld:
    """MuJoCo model + data of one arm, stepped on ``clock`` (see module doc)."""

    def __init__(self, spec: ArmSpec, clock: Clock) -> None:
        self.mujoco = load_mujoco()
        self.spec = spec
        self.clock = clock
        self.drives: list[ServoDrive] = []
        self.failure: str | None = None
        self._pushes: list[tuple[int, np.ndarray, int]] = []  # body, force N, until step
        self._t0 = self._t = float(clock.now())
        self._step = 0  # steps since _t0
        self._plan_left = 0  # steps before the servos' loops are planned again
        self._period = PLAN_STEPS  # steps of the period planned last
        self._replan = True
        self._pushed = False  # forces are on the bodies (cleared when the last push ends)
        self._rest = False  # nothing moves: the periods run the loops' bookkeeping only
        self._rest_qpos: np.ndarray | None = None  # the state at the last plan
        self._laws: list[Plan | None] = []  # the loops' laws planned last
        self.rest_steps = 0  # steps not stepped by MuJoCo because the world was at rest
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
        self._couple()
        mj.mj_forward(self.model, self.data)
        self._body_ids = {b.name: self.model.body(b.name).id for b in self.spec.bodies}
        m = self.model
        # MuJoCo's arrays the loops write, fetched once (each fetch builds a numpy view)
        self._act, self._ctrl = self.data.act, self.data.ctrl
        self._mj_arrays = (m.actuator_gainprm, m.actuator_biasprm, m.actuator_forcerange,
                           m.dof_damping)
        self._index_actuators()
        for drive in self.drives:
            j = self.model.joint(drive.joint)
            drive.dof, drive.qpos_adr = int(j.dofadr[0]), int(j.qposadr[0])

    def _index_actuators(self) -> None:
        """Each joint's actuator: its id, activation address, dof, qpos address, drives."""
        m = self.model
        self._actuators = []
        for b in self.spec.bodies:
            a, j = m.actuator(f"drive:{b.name}"), m.joint(b.name)
            self._actuators.append((a.id, int(m.actuator_actadr[a.id]), int(j.dofadr[0]),
                                    int(j.qposadr[0]),
                                    [d for d in self.drives if d.joint == b.name]))
        self._replan = True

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
        self._couple()
        self.mujoco.mj_forward(self.model, self.data)
        self._replan = True

    def _couple(self) -> None:
        """Put every finger where its horn's linkage holds it, moving as the horn does (the
        constraint then only keeps them there: nothing jumps when the model is built or a
        hand turns the horn)."""
        qpos, qvel = self.data.qpos, self.data.qvel
        for f in self.spec.fingers:
            h, j = self.model.joint(f.horn), self.model.joint(f.name)
            q, v = float(qpos[h.qposadr[0]]), float(qvel[h.dofadr[0]])
            qpos[j.qposadr[0]] = sum(c * q ** k for k, c in enumerate(f.coupling))
            qvel[j.dofadr[0]] = v * sum(k * c * q ** (k - 1)
                                        for k, c in enumerate(f.coupling) if k)

    def tool_pose(self) -> np.ndarray:
        """4x4 world <- tool of the physics model now."""
        site = self.data.site("tool")
        T = np.eye(4)
        T[:3, :3] = np.asarray(site.xmat).reshape(3, 3)
        T[:3, 3] = site.xpos
        return T

    # ---- servos ---------------------------------------------------------------------------
    def attach(self, servo: VirtualServo, joint: str, tick0: float, k: float) -> ServoDrive:
        """Let ``servo`` drive ``joint``: it counts ``ticks = tick0 + k q``. The joint starts
        where the servo's present position says."""
        if joint not in self._body_ids:
            raise ConfigError(f"{self.spec.name}: no joint {joint!r} in the physics model")
        j = self.model.joint(joint)
        drive = ServoDrive(servo, joint, int(j.dofadr[0]), int(j.qposadr[0]), tick0, k, self)
        self.set_q(joint, drive.q_of(servo.position))
        servo._t = self._t
        self.drives.append(drive)
        self._index_actuators()
        return drive

    # ---- time -----------------------------------------------------------------------------
    def advance_to(self, now: float) -> None:
        """Step the world (and every attached servo) up to ``now`` seconds.

        The servos' loops are planned once per ``PLAN_STEPS`` steps (``IDLE_PLAN_STEPS``
        while every servo rests on its goal, and at once when a register changed or a hand
        moved a joint); between plans MuJoCo steps them in C.
        """
        h = TIMESTEP_S
        n = math.floor((now - self._t) / h + 1e-9)
        if n <= 0 or self.failure is not None:
            return
        changed = [d.read_registers() for d in self.drives]
        if any(changed) or self._replan:
            self._plan()
        mj, m, data = self.mujoco, self.model, self.data
        qpos, qvel, xfrc = data.qpos, data.qvel, data.xfrc_applied
        bad = data.warning[self.mujoco.mjtWarning.mjWARN_BADQACC]
        while n > 0:
            chunk = min(n, self._plan_left)
            if self._pushes or self._pushed:  # the forces change only when a push starts/ends
                self._pushes = [p for p in self._pushes if p[2] > self._step]
                chunk = min([chunk, *(p[2] - self._step for p in self._pushes)])
                xfrc[:] = 0.0
                for body, force, _until in self._pushes:
                    xfrc[body, :3] += force
                self._pushed = bool(self._pushes)
            if self._rest:  # the same law on the same still state: nothing to integrate
                data.time += chunk * h
                self.rest_steps += chunk
            else:
                mj.mj_step(m, data, chunk)
            self._step += chunk
            self._t = self._t0 + self._step * h
            n -= chunk
            self._plan_left -= chunk
            # MuJoCo resets a diverged state itself and counts it: either is a failure
            if bad.number or not math.isfinite(float(qvel.sum()) + float(qpos.sum())):
                self._fail("the simulated state stopped being finite (an unstable contact "
                           "or an impossible force)")
                return
            since = (self._period - self._plan_left) * h
            for d in self.drives:
                d.account(qpos[d.qpos_adr], qvel[d.dof], chunk * h, since)
            if self._plan_left <= 0:
                self._plan()
        qpos, qvel = data.qpos, data.qvel
        for d in self.drives:
            d.sense(qpos[d.qpos_adr], qvel[d.dof])
            d.servo._t = now
            d.servo._check_temperature()

    def _plan(self) -> None:
        """Every joint's actuator for the next period: the sum of its servos' loops (the
        activation starts at their gain-weighted desired position and moves at its slope)."""
        period = PLAN_STEPS * TIMESTEP_S
        act, ctrl, qpos = self._act, self._ctrl, self.data.qpos
        gainprm, biasprm, forcerange, damping = self._mj_arrays
        laws: list[Plan | None] = []
        for a, adr, dof, qadr, drives in self._actuators:
            q = float(qpos[qadr])
            gain = bias = damp = limit = emf = pos = slope = 0.0
            for d in drives:
                p = d.plan(q, period)
                laws.append(p)
                if p is not None:
                    gain += p.gain
                    bias += p.bias
                    damp += p.damping
                    limit += p.limit
                    emf += p.emf
                    pos += p.gain * p.q_des
                    slope += p.gain * p.slope
            act[adr], ctrl[a] = (pos / gain, slope / gain) if gain > 0 else (q, 0.0)
            gainprm[a, 0] = gain
            biasprm[a, 0], biasprm[a, 1], biasprm[a, 2] = bias, -gain, -damp
            forcerange[a, 0], forcerange[a, 1] = -limit, limit
            damping[dof] = emf
        idle = not self._pushes and all(d.resting for d in self.drives)
        self._rest = self._still(idle, laws)
        self._period = self._plan_left = IDLE_PLAN_STEPS if idle else PLAN_STEPS
        self._replan = False

    def _still(self, idle: bool, laws: list[Plan | None]) -> bool:
        """Whether the next period may be skipped: idle, every loop's law the very one of
        the period before (no register, hand or world change), and that period, stepped by
        MuJoCo, left the state where it found it (REST_MOVE, REST_SPEED)."""
        same = idle and not self._replan and len(laws) == len(self._laws) and all(
            a is b for a, b in zip(laws, self._laws))
        qpos = self.data.qpos
        was, self._rest_qpos, self._laws = self._rest_qpos, qpos.copy(), laws
        if not same or was is None or was.shape != qpos.shape:
            return False
        if self._rest:
            return True  # still the same law on the same state
        return (self._period == IDLE_PLAN_STEPS
                and float(np.abs(qpos - was).max(initial=0.0)) <= REST_MOVE
                and float(np.abs(self.data.qvel).max(initial=0.0)) <= REST_SPEED)

    def _fail(self, why: str) -> None:
        self.failure = f"{self.spec.name}: physics stopped at t = {self._t:.3f} s: {why}"
        for d in self.drives:
            d.servo.faults.unplugged = True

    # ---- the world's things (checked first: a refusal changes nothing) ---------------------
    def push(self, joint: str, force: Sequence[float] | np.ndarray, duration: float) -> None:
        """Push the body moved by ``joint`` with ``force`` (N, world frame, at its centre of
        mass) for ``duration`` s from now."""
        f = np.asarray(force, dtype=float).reshape(-1)
        if f.shape != (3,) or not np.isfinite(f).all():
            raise ArgumentError(f"push: force must be 3 finite numbers (N), got {force!r}")
        if not (math.isfinite(duration) and duration > 0):
            raise ArgumentError(f"push: duration must be > 0 s, got {duration!r}")
        if joint not in self._body_ids:
            raise ArgumentError(f"push: no link {joint!r}; links: {', '.join(self._body_ids)}")
        self.advance_to(self.clock.now())
        steps = max(1, round(float(duration) / TIMESTEP_S))
        self._pushes.append((self._body_ids[joint], f, self._step + steps))
        self._rest = False  # a force moves what rested: MuJoCo steps it from now
        self._replan = True

    def place(self, name: str, box: BoxObject) -> None:
        """Put box ``name`` into the world (replacing one of that name)."""
        check_box(name, box, self.spec.table_z)
        self._rebuild(replace(self.spec, objects={**self.spec.objects, name: box}))

    def remove(self, name: str) -> None:
        """Take box ``name`` out of the world."""
        if name not in self.spec.objects:
            known = ", ".join(self.spec.objects) or "none"
            raise ArgumentError(f"no object named {name!r} (objects: {known})")
        self._rebuild(replace(self.spec, objects={k: v for k, v in self.spec.objects.items()
                                                  if k != name}))

    def set_payload(self, kg: float) -> None:
        """A point mass of ``kg`` at the tool (0 takes it away)."""
        if not (math.isfinite(kg) and kg >= 0):
            raise ArgumentError(f"payload must be a finite mass >= 0 kg, got {kg!r}")
        self._rebuild(replace(self.spec, payload_kg=float(kg)))

    def object_pose(self, name: str) -> np.ndarray:
        """4x4 world <- box ``name`` now."""
        if name not in self.spec.objects:
            raise ArgumentError(f"no object named {name!r}")
        b = self.data.body(f"object:{name}")
        T = np.eye(4)
        T[:3, :3] = np.asarray(b.xmat).reshape(3, 3)
        T[:3, 3] = b.xpos
        return T
