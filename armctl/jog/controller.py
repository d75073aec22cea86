"""The jog controller: key intents in, one limited joint goal per tick out. No UI, no thread.

The UI thread calls :meth:`JogController.press` (cheap: it only queues the intent with its time);
the loop thread calls :meth:`JogController.tick` at a fixed rate. Each tick:

1. apply queued intents (settings, stop, confirmations, the held motion key);
2. deadman: a glide ends when no fresh key event arrived for ``command_timeout`` (terminals send
   no key-release events, so autorepeat keeps a glide alive and silence stops it);
3. the jog increment for this tick (step remainder or glide speed × period, ramped up) moves a
   Cartesian reference pose in the chosen frame (or one joint, in joint mode);
4. IK warm-started from the last goal → checks (IK failure, jump, soft limits, workspace,
   singularity) → rate limit (joint speed, per-tick step) → one goal to the :class:`JoggedArm`.

A refused increment sends nothing and names the reason in the status; an increment that moves
*away* from a limit or singularity is always allowed. Tap = one step, hold = glide:

* a key event for a new motion starts one step (the step size);
* another event of the same key within ``command_timeout`` (an autorepeat) turns it into a glide;
* in step mode every event is at most one step, and events during a running step are dropped.

Front ends without keys send the same intents with values (:class:`KeyAction` ``aim``: a TCP
pose to follow, as a dragged handle gives; ``joints``: a joint goal, as sliders give). An aim
is a glide toward that pose: the same speeds, ramp, IK, checks and deadman as a held key (it
ends ``command_timeout`` after the last aim, or at once on ``aim_end``).

Its parts, one job each: :class:`~armctl.jog.inbox.Inbox` (intents and the exit, across
threads), :class:`~armctl.jog.settings.JogSettings` (mode, frame, speed, step),
:class:`~armctl.jog.latch.SafetyLatch` (the latched stop, torque, the tripped key),
:class:`~armctl.jog.checks.Guard` (the limits), :class:`~armctl.jog.reads.PresentReads` (the
read schedule and what it read) and :class:`~armctl.jog.status.JogStatus` (the status line and
counters). The controller itself keeps the goal: the last goal sent, the Cartesian reference,
the motion held, a joint goal (home / park / sliders) and the gripper's.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from armctl.clock import as_clock
from armctl.errors import ArgumentError, ArmctlError, BusError, MotionRefusedError
from armctl.jog.checks import Guard, fmt_joint
from armctl.jog.frames import azimuth, frame_rotation
from armctl.jog.inbox import Inbox
from armctl.jog.jogged_arm import JoggedArm, JointHealth
from armctl.jog.keymap import AXIS_NAMES, KeyAction, arrow_joint_sign
from armctl.jog.latch import MotionKey, SafetyLatch
from armctl.jog.params import JogParams
from armctl.jog.reads import PresentReads
from armctl.jog.settings import SPEED_MIN, JogSettings
from armctl.jog.solver import JogRef, JogSolver, served_axes, unserved_hint
from armctl.jog.state import JogSnapshot, Refusal
from armctl.jog.status import JogStatus
from armctl.kinematics.chain import Chain
from armctl.kinematics.spatial import inv_pose

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock

GRIPPER_STEP = 0.1  # fraction of the gripper range per z/x event (coarse: 2.5x)
JUMP_LIMIT = math.radians(20)  # an IK answer farther than this from the last goal is a branch jump
# a goal may lead the measured joint by this share of the following-error bound, no more: a
# joint held back (an obstacle, a load it cannot lift) stops the jog there, pressing with
# what that lead asks of its servo, instead of winding the goal on until a servo overloads
MAX_LEAD_SHARE = 0.5


@dataclass
class _Motion:
    """The motion key currently held (or the step it started)."""

    key: MotionKey
    kind: str  # "step" | "glide"
    remaining: float  # step distance still to go (m or rad); unused while gliding
    last_event: float
    speed: float = 0.0  # current (ramped) speed, m/s or rad/s
    R_frame: np.ndarray = field(default_factory=lambda: np.eye(3))


class JogController:
    """Turns key intents into limited joint goals for one arm (see the module docstring)."""

    def __init__(self, chain: Chain, arm: JoggedArm, params: JogParams, *,
                 solver: JogSolver | None = None, clock: Clock | None = None) -> None:
        if chain.dof != params.dof:
            raise ArgumentError(f"chain has {chain.dof} joints but the jog params "
                                f"{params.dof}")
        self.chain = chain
        self.jogged = arm
        self.p = params
        self.solver = solver or JogSolver(chain)
        self.clock = as_clock(clock)  # the one clock interface
        self._base_inv = inv_pose(np.asarray(chain.base, dtype=float))
        self._served = served_axes(chain.dof)
        self.guard = Guard(chain, params)
        self.wake: Callable[[], None] | None = None  # set by the loop: call to tick early
        self.inbox = Inbox()
        self.settings = JogSettings(params)
        self.latch = SafetyLatch(params.safety.command_timeout)
        self.figures = JogStatus(self.clock)
        # the goal
        q0 = np.asarray(arm.read_joints(), dtype=float)
        self.reads = PresentReads(q0, chain.dof)
        self.q_goal = q0.copy()
        self._ref: JogRef | None = None  # Cartesian reference, set when a Cartesian motion starts
        self._motion: _Motion | None = None
        self._joint_goal: np.ndarray | None = None  # home / park / slider target
        self.busy: str | None = None  # what the joint goal is, in words
        self._aim: np.ndarray | None = None  # base-frame TCP pose an aim follows
        self.confirm: str | None = None  # the question waiting for y
        self.gripper: float | None = 1.0 if params.has_gripper else None
        self._gripper_dirty = False
        if any(self._served):
            self.solver.warm_up(q0, self._fk_base(q0))
        self.snapshot = self._make_snapshot(self.clock.now())

    # ------------------------------------------- the public names of the parts' figures
    @property
    def mode(self) -> str:
        return self.settings.mode

    @property
    def frame(self) -> str:
        return self.settings.frame

    @property
    def speed(self) -> float:
        """The speed fraction (of the configured jog speeds)."""
        return self.settings.speed

    @speed.setter
    def speed(self, fraction: float) -> None:
        self.settings.speed = float(fraction)

    @property
    def continuous(self) -> bool:
        return self.settings.continuous

    @property
    def step_index(self) -> int:
        return self.settings.step_index

    @property
    def selected_joint(self) -> int:
        return self.settings.selected_joint

    @property
    def stopped(self) -> bool:
        return self.latch.stopped

    @property
    def torque_on(self) -> bool:
        return self.latch.torque_on

    @property
    def q_present(self) -> np.ndarray:
        """The present joints last read (rad / m)."""
        return self.reads.q

    @property
    def health(self) -> tuple[JointHealth, ...]:
        return self.reads.health

    @property
    def state_read_hz(self) -> float:
        """Present-position reads per second while moving (a panel publishing faster raises
        it; while still, at most the screen's)."""
        return self.reads.hz

    @state_read_hz.setter
    def state_read_hz(self, hz: float) -> None:
        self.reads.hz = float(hz)

    @property
    def status(self) -> str:
        """The status code (``OK``, ``CONFIRM``, a refusal's code ...)."""
        return self.figures.code

    @property
    def status_message(self) -> str:
        return self.figures.message

    @property
    def last_refusal(self) -> Refusal | None:
        return self.figures.last_refusal

    @property
    def goals_sent(self) -> int:
        return self.figures.goals_sent

    @property
    def latencies(self) -> deque[float]:
        """Key event -> goal sent (s), the last few thousand."""
        return self.figures.latencies

    @property
    def tick_count(self) -> int:
        return self.figures.ticks

    @property
    def exit_done(self) -> bool:
        return self.inbox.exit_done

    @property
    def exit_message(self) -> str:
        return self.inbox.exit_message

    # ------------------------------------------------------------ UI thread side
    def press(self, action: KeyAction, t: float | None = None) -> None:
        """Queue one key intent (from any thread); it takes effect at the next tick."""
        self.inbox.put(self.clock.now() if t is None else t, action)
        if self.wake is not None:
            self.wake()

    def request_exit(self) -> None:
        """Stop motion and run the exit policy at the next tick; a second call aborts a park."""
        self.inbox.request_exit()
        if self.wake is not None:
            self.wake()

    @property
    def wants_tick_now(self) -> bool:
        """Queued input that should not wait for the next scheduled tick: STOP or quit always,
        any key while nothing moves (during a glide the fixed rate serves autorepeats)."""
        if self.inbox.exit_pending:
            return True
        urgent = self.inbox.urgency()
        if urgent is None:
            return False
        return urgent or (self._motion is None and self._joint_goal is None)

    @property
    def finished(self) -> bool:
        """True once the exit policy has run: the loop may end."""
        return self.inbox.exit_done

    # ----------------------------------------------------------- loop thread side
    def tick(self, now: float | None = None) -> JogSnapshot:
        """One control step (loop thread only). Returns and publishes the new snapshot."""
        now = self.clock.now() if now is None else now
        self.figures.ticks += 1
        events = self.inbox.take()
        try:
            if self.inbox.exit_pending:
                self._run_exit()
            else:
                sent = self.goals_sent
                for t_ev, action in events:
                    self._handle(action, t_ev)
                self._advance(now)
                if self.goals_sent == sent and not self.stopped and self.torque_on:
                    self.jogged.idle()
                moving = self._motion is not None or self._joint_goal is not None
                self.reads.tick(self.jogged, now, moving=moving, period=self.p.period)
        except ArmctlError as exc:
            # a bus fault, or the Arm's own safety stop (following error, overheating...): it
            # holds already; latch the stop, say why, keep the UI alive
            code = "COMM_FAULT" if isinstance(exc, BusError) else "SAFETY_STOP"
            m = self._motion
            if code == "SAFETY_STOP" and m is not None:
                # This key pushed into what stopped us: holding it on after `r` must not push
                # again; only a fresh press of it (or another key) moves (see _motion_event).
                self.latch.trip(m.key, m.last_event)
            self._cancel_goal()
            self._refuse(*self.latch.latch(code, f"{exc} — press r to resume"))
        self.snapshot = self._make_snapshot(now)
        return self.snapshot

    # ------------------------------------------------------------------ intents
    def _handle(self, a: KeyAction, t: float) -> None:
        if a.kind == "stop":
            self._do_stop()
            return
        if self.confirm is not None:
            pending, self.confirm = self.confirm, None
            if a.kind == "confirm":
                self._confirmed(pending)
            else:
                self._set_status("OK", f"{pending.replace('_', ' ')} cancelled")
            return
        s = self.settings
        if a.is_motion:
            self._motion_event(a, t)
        elif a.kind == "aim":
            self._aim_event(a, t)
        elif a.kind == "aim_end":
            if self._motion is not None and self._motion.key[0] == "aim":
                self._clear_motion()  # the drag ended: no goal after this one
        elif a.kind == "joints":
            self._joints_event(a)
        elif a.kind == "halt":
            self._halt()
        elif a.kind == "set_speed" and a.value:
            s.set_speed(a.value[0])
        elif a.kind == "set_gripper" and a.value:
            if self.gripper is None:
                self._refuse("NO_GRIPPER", "this arm has no gripper in its config")
            elif not self._blocked():
                self.gripper = min(max(float(a.value[0]), 0.0), 1.0)
                self._gripper_dirty = True
        elif a.kind == "select":
            if a.axis < self.chain.dof:
                self._clear_motion()
                self._set_status("OK", s.select(a.axis))
        elif a.kind == "mode":
            self._clear_motion()
            self._set_status("OK", s.toggle_mode())
        elif a.kind == "frame":
            self._clear_motion()
            self._set_status("OK", s.cycle_frame())
        elif a.kind == "stepmode":
            self._clear_motion()
            self._set_status("OK", s.toggle_continuous())
        elif a.kind == "speed":
            self._set_status("OK", s.nudge_speed(a.sign))
        elif a.kind == "stepsize":
            s.nudge_step(a.sign)
        elif a.kind == "gripper":
            self._gripper_event(a)
        elif a.kind in ("home", "park"):
            self._ask_pose(a.kind)
        elif a.kind == "resume":
            self._resume()
        elif a.kind == "torque":
            if self.torque_on:
                self.confirm = "torque_off"
                self._set_status("CONFIRM", "torque OFF: the arm may drop. Press y to confirm")
            else:
                self._torque(True)
        # "help", "quit", "confirm" without a question: handled by the UI / nothing to do

    def _aim_event(self, a: KeyAction, t: float) -> None:
        """A pose to follow (a dragged handle): start or refresh the aim glide."""
        if self.busy is not None:  # as any motion key: an aim cancels a home/park move
            self._joint_goal = None
            self.busy = None
        if self._blocked() or not any(self._served) or a.value is None:
            if not any(self._served):
                self._refuse("DISABLED", unserved_hint(0, self.chain.dof))
            return
        self._aim = np.asarray(a.value, dtype=float).reshape(4, 4)
        m = self._motion
        if m is not None and m.key[0] == "aim":
            m.last_event = t
            return
        self._start_motion(("aim", 0, 1, False), t).kind = "glide"

    def _joints_event(self, a: KeyAction) -> None:
        """A joint goal (sliders): moved to as home is, clipped to the soft limits."""
        if a.value is None or len(a.value) != self.chain.dof or self._blocked():
            return
        self._clear_motion()
        lo, hi = self.p.soft_limits[:, 0], self.p.soft_limits[:, 1]
        goal = np.asarray(a.value, dtype=float)
        self._joint_goal = np.clip(goal, lo, hi)
        self.busy = "moving to the joint goal"
        note = " (clipped to the soft limits)" if np.any(self._joint_goal != goal) else ""
        self._set_status("OK", self.busy + note)

    def _ask_pose(self, name: str) -> None:
        if name not in self.p.poses:
            self._refuse("UNKNOWN_POSE", f"the config defines no '{name}' pose")
            return
        if self._blocked():
            return
        self.confirm = name
        self._set_status("CONFIRM", f"move to '{name}'? Press y to confirm, any other key cancels")

    def _confirmed(self, what: str) -> None:
        if what == "torque_off":
            self._torque(False)
            return
        if self._blocked():
            return
        lo, hi = self.p.soft_limits[:, 0], self.p.soft_limits[:, 1]
        goal = np.asarray(self.p.poses[what], dtype=float)
        clipped = np.clip(goal, lo, hi)
        self._clear_motion()
        self._joint_goal = clipped
        self.busy = "homing" if what == "home" else f"moving to {what}"
        note = " (clipped to the soft limits)" if np.any(clipped != goal) else ""
        self._set_status("OK", f"{self.busy}{note}; any motion key or Space cancels")

    def _blocked(self) -> bool:
        """Refuse motion while stopped or with torque off (and say why)."""
        why = self.latch.blocked()
        if why is not None:
            self._refuse(*why)
        return why is not None

    def _do_stop(self) -> None:
        self._cancel_goal()
        self.confirm = None
        reason = self.latch.latch("STOPPED", "STOP: holding position, press r to resume")
        self.jogged.stop()
        self._resync()
        self._set_status(*reason)

    def _halt(self) -> None:
        """Hold where the arm is, unlatched (the driving page left, or something else moved
        the arm meanwhile): motion cleared, goal and reference from the present."""
        self._cancel_goal()
        if self.torque_on:
            self.jogged.stop()
        self._resync()

    def _resume(self) -> None:
        if not self.stopped:
            return
        # Drop whatever the arm still meant to send and hold at the present, so the
        # first goal after `r` is where the arm is (never the goal from before the stop).
        self.jogged.stop()
        self._resync()
        self.latch.stopped = False
        self._set_status("OK", "resumed")

    def _torque(self, on: bool) -> None:
        self._cancel_goal()
        self.jogged.set_torque(on)
        self.latch.torque_on = on
        self._resync()
        if on:
            self._set_status("OK", "torque on (holding the present position)")
        else:
            self._set_status("TORQUE_OFF", "torque off: the arm moves freely. ! turns it on")

    def _resync(self) -> None:
        """Goal and reference := where the arm is now (after stop, torque, resume)."""
        self.q_goal = self.reads.read_now(self.jogged)
        self._ref = None

    def _gripper_event(self, a: KeyAction) -> None:
        if self.gripper is None:
            self._refuse("NO_GRIPPER", "this arm has no gripper in its config")
            return
        if self._blocked():
            return
        step = GRIPPER_STEP * (2.5 if a.coarse else 1.0)
        self.gripper = min(max(self.gripper + a.sign * step, 0.0), 1.0)
        self._gripper_dirty = True

    def _clear_motion(self) -> None:
        self._motion = None
        self.figures.awaiting(None)

    def _cancel_goal(self) -> None:
        """No motion, no joint goal: nothing more is sent until a new intent."""
        self._clear_motion()
        self._joint_goal = None
        self.busy = None

    def _motion_event(self, a: KeyAction, t: float) -> None:
        if self.busy is not None:  # any motion key cancels a home/park move
            self._joint_goal = None
            self.busy = None
            self._set_status("OK", "move cancelled")
            return
        s = self.settings
        key: MotionKey
        if s.mode == "joint":
            sign = arrow_joint_sign(a) if a.kind == "arrow" else a.sign
            joint = s.selected_joint if a.kind == "arrow" else a.axis
            if joint >= self.chain.dof:
                self._refuse("DISABLED", f"this arm has {self.chain.dof} joints")
                return
            key = ("joint", joint, sign, a.coarse)
        else:
            if not self._served[a.axis]:
                self._refuse("DISABLED", unserved_hint(a.axis, self.chain.dof))
                return
            key = ("cart", a.axis, a.sign, a.coarse)
        if self.latch.still_held(key, t):
            if not self.stopped:
                self._refuse("SAFETY_STOP", "release the key that caused the stop, then press "
                             "it again to move that way")
            return
        if self._blocked():
            return
        m = self._motion
        if m is not None and m.key == key:
            gap = t - m.last_event
            m.last_event = t
            if s.continuous:
                if gap <= self.p.safety.command_timeout:
                    m.kind = "glide"  # an autorepeat: the key is being held
                else:
                    # a deliberate new tap of the same key: one more step (never more than 2 queued)
                    m.kind = "step"
                    m.remaining = min(m.remaining + s.step(key), 2 * s.step(key))
            elif m.remaining <= 0.0:  # step mode: a new step once the last one is done
                m.kind = "step"
                m.remaining = s.step(key)
            return
        self._start_motion(key, t)

    def _start_motion(self, key: MotionKey, t: float) -> _Motion:
        m = _Motion(key=key, kind="step", remaining=self.settings.step(key), last_event=t)
        if key[0] == "aim":
            T = self._fk_base(self.q_goal)
            self._ref = self.solver.ref_at(self.q_goal, T)
        elif key[0] == "cart":
            # a new motion starts from where the goal is (discarding any earlier reference error)
            T = self._fk_base(self.q_goal)
            self._ref = self.solver.ref_at(self.q_goal, T)
            m.R_frame = frame_rotation(self.settings.frame, T, azimuth(T))
        self._motion = m
        self.figures.awaiting(t)
        return m

    # ------------------------------------------------------------------ motion
    def _advance(self, now: float) -> None:
        if self._gripper_dirty and self.gripper is not None:
            self._gripper_dirty = False
            try:
                self.jogged.set_gripper(self.gripper)
            except MotionRefusedError as exc:  # e.g. torque off: say so, nothing to stop
                self._refuse("REFUSED", f"gripper: {exc}")
        if self._joint_goal is not None:
            self._joint_move()
            return
        m = self._motion
        if m is None:
            return
        dt = self.p.period
        if m.kind == "glide" and now - m.last_event > self.p.safety.command_timeout:
            self._clear_motion()  # deadman: no fresh key, no motion (nothing pending is kept)
            self._set_status("OK", "")
            return
        if m.kind == "step" and m.remaining <= 1e-12:
            if now - m.last_event > self.p.safety.command_timeout:
                self._motion = None
            return
        v_set = self.settings.speed_for(m.key)
        m.speed = min(v_set, m.speed + v_set * dt / self.p.ramp_time)
        mag = m.speed * dt
        if m.kind == "step":
            mag = min(mag, m.remaining)
        if m.key[0] == "aim":
            self._aim_cycle(m)
            return
        done = self._joint_cycle(m, mag) if m.key[0] == "joint" else self._cart_cycle(m, mag)
        if m.kind == "step":
            m.remaining = 0.0 if done is None else m.remaining - done

    def _joint_cycle(self, m: _Motion, mag: float) -> float | None:
        _space, j, sign, _coarse = m.key
        lo, hi = self.p.soft_limits[j]
        name = self.p.joint_names[j]
        q = self.q_goal.copy()
        cur = q[j]
        if (sign > 0 and cur >= hi - 1e-9) or (sign < 0 and cur <= lo + 1e-9):
            self._refuse("JOINT_BOUND", f"{name} at its soft limit "
                         f"({fmt_joint(hi if sign > 0 else lo, self.chain.joint_types[j])})")
            return None
        mag = min(mag, self.p.safety.max_step_per_tick,
                  float(self.p.max_velocity[j]) * self.p.period)
        q[j] = min(max(cur + sign * mag, lo), hi)
        moved = abs(q[j] - cur)
        self._commit(q, None)
        if q[j] in (lo, hi):
            self._set_status("JOINT_BOUND", f"{name} reached its soft limit")
        elif self.status != "OK":
            self._set_status("OK", "")
        return moved

    def _cart_cycle(self, m: _Motion, mag: float) -> float | None:
        _space, axis, sign, _coarse = m.key
        ref = self._ref
        assert ref is not None
        d = np.zeros(6)
        d[axis] = sign * mag
        swing_angle = 0.0
        if self.settings.frame == "arm" and axis == 1 and self.chain.dof < 6:
            # lateral motion of a yaw-plus-planar arm is a swing about base z: move the tool along
            # the arc at the set linear speed
            r = max(math.hypot(ref.T[0, 3], ref.T[1, 3]), 0.02)
            swing_angle = sign * mag / r
            d[:] = 0.0
        def candidate(scale: float) -> JogRef:
            if swing_angle:
                return self.solver.swung(ref, swing_angle * scale)
            return self.solver.moved(ref, d * scale, m.R_frame)

        scale = self._try_increment(candidate, f"{'+' if sign > 0 else '-'}{AXIS_NAMES[axis]}")
        return None if scale is None else mag * scale

    def _aim_cycle(self, m: _Motion) -> None:
        """One tick of an aim: the reference moves toward the aimed pose at the set speed."""
        ref, aim = self._ref, self._aim
        assert ref is not None and aim is not None
        v = m.speed / max(self.p.jog.linear_speed, 1e-9)  # the ramped fraction of full speed
        lin = v * self.p.jog.linear_speed * self.p.period
        ang = v * self.p.jog.angular_speed * self.p.period
        full = self.solver.toward(ref, aim, self.q_goal, lin, ang)
        if full is None:
            return  # there: nothing to send (the deadman ends the aim when the drag stops)

        def candidate(scale: float) -> JogRef:
            if scale >= 1.0:
                return full
            return self.solver.toward(ref, aim, self.q_goal, lin * scale, ang * scale) or full

        self._try_increment(candidate, "drag")

    def _try_increment(self, candidate: Callable[[float], JogRef], what: str) -> float | None:
        """Solve and check ``candidate(scale)``, scaling the increment down while a limit
        asks (joint speed, singularity, soft-limit slow-down); commit the first that passes.
        Returns the scale committed, or None when refused (the status says why)."""
        scale = 1.0
        note = ("OK", "")
        for _attempt in range(4):
            cand = candidate(scale)
            # slow-downs (singularity, soft limit) are judged once, on the full increment
            verdict = self._check_candidate(cand, what, slowdowns=_attempt == 0)
            if isinstance(verdict, Refusal) and verdict.code == "BLOCKED":
                self._do_stop()  # latched, holding where it is: it no longer presses
                self._refuse(*self.latch.latch(verdict.code,
                                               f"{verdict.message} — press r to resume"))
                return None
            if isinstance(verdict, Refusal):
                self._refusal(verdict)
                return None
            q_new, need, why = verdict
            if need <= 1.0 + 1e-6:
                self._commit(q_new, cand)
                if why is not None:
                    note = why
                self._set_status(*note)
                return scale
            scale /= need * (1.0 if _attempt == 0 else 1.02)
            note = why or note
        self._refuse("STEP_CLAMPED", f"{what}: cannot keep within the joint speed limits")
        return None

    def _check_candidate(self, cand: JogRef, axis_name: str, *, slowdowns: bool = True
                         ) -> Refusal | tuple[np.ndarray, float, tuple[str, str] | None]:
        """IK + every limit for one candidate reference.

        Returns a Refusal, or ``(q, need, note)``: ``need`` > 1 means "scale the increment down by
        this factor" (joint speed, singularity or soft-limit slow-down), ``note`` a status to show.
        """
        now = self.clock.now()
        sol = self.solver.solve(cand, self.q_goal)
        if not sol.ok:
            return Refusal("UNREACHABLE", f"{axis_name}: {sol.message or 'no IK solution'}", now)
        q_new = sol.q
        dq = q_new - self.q_goal
        worst = int(np.argmax(np.abs(dq)))
        if abs(dq[worst]) > JUMP_LIMIT:
            return Refusal("IK_JUMP", f"{axis_name}: IK wanted {self.p.joint_names[worst]} to jump "
                           f"{math.degrees(abs(dq[worst])):.0f}° — refused", now)
        lead = np.abs(q_new - self.q_present)
        ahead = (lead > MAX_LEAD_SHARE * self.p.safety.following_error) & (
            lead > np.abs(self.q_goal - self.q_present))
        if ahead.any():
            j = int(np.argmax(np.where(ahead, lead, 0.0)))
            return Refusal("BLOCKED", f"{axis_name}: {self.p.joint_names[j]} is "
                           f"{math.degrees(float(lead[j])):.0f}° behind its goal (an obstacle, "
                           "or more load than it lifts): stopped", now)
        assert self._ref is not None
        v = self.guard.check(self.q_goal, q_new, self._ref.T[:3, 3], cand.T[:3, 3],
                             slowdowns=slowdowns)
        if v.refused:
            return Refusal(str(v.code), f"{axis_name}: {v.message}", now)
        note = None if v.note is None else (v.note[0], f"{axis_name}: {v.note[1]}")
        return q_new, v.need, note

    def _joint_move(self) -> None:
        """One tick of a home / park move: all joints arrive together, at the set speed."""
        goal = self._joint_goal
        assert goal is not None
        dq = goal - self.q_goal
        v = np.maximum(self.p.max_velocity * max(self.settings.speed, SPEED_MIN), 1e-6)
        step = np.minimum(v * self.p.period, self.p.safety.max_step_per_tick)
        r = float(np.max(np.abs(dq) / step))
        if r <= 1.0:
            self._commit(goal.copy(), None)
            self._joint_goal = None
            done, self.busy = self.busy, None
            self._set_status("OK", f"{done}: arrived")
        else:
            self._commit(self.q_goal + dq / r, None)

    def _commit(self, q: np.ndarray, asked: JogRef | None) -> None:
        """Send one goal; move the Cartesian reference along (``asked``: what was solved for)."""
        # last line of defence: never a goal further outside a soft limit than the last one
        q = self.guard.clip_goal(self.q_goal, q)
        self.jogged.send_goal(q)
        self.figures.sent()
        self.q_goal = q
        self._ref = None if asked is None else self.solver.followed(asked, self._fk_base(q))

    # ------------------------------------------------------------------ state
    def _run_exit(self) -> None:
        self._cancel_goal()
        self.snapshot = replace(self.snapshot, exiting=True)
        inbox = self.inbox
        try:
            inbox.exit_message = self.jogged.run_exit_policy(inbox.abort)
        except ArmctlError as exc:
            inbox.exit_message = f"exit policy failed: {exc}"
        finally:
            inbox.exit_done = True

    def _approach_pitch(self) -> float | None:
        """Approach pitch of the present pose (rad) on arms jogged by position + pitch."""
        if self.solver.task != "position+pitch" or not any(self._served):
            return None
        return self.solver.pitch_of(self._fk_base(self.q_present))

    def _fk_base(self, q: np.ndarray) -> np.ndarray:
        return self._base_inv @ self.chain.fk(q)

    def _set_status(self, code: str, message: str) -> None:
        self.figures.set(code, message)

    def _refuse(self, code: str, message: str) -> None:
        self.figures.refuse(code, message)

    def _refusal(self, r: Refusal) -> None:
        self.figures.refusal(r)

    def _make_snapshot(self, now: float) -> JogSnapshot:
        s, f = self.settings, self.figures
        q = self.q_present
        pose = self._fk_base(q)
        table_z = self.p.safety.table_z
        return JogSnapshot(
            t=now, label=self.jogged.label, joint_names=self.p.joint_names,
            soft_limits=self.p.soft_limits, q=q.copy(), q_goal=self.q_goal.copy(),
            pose=pose, mode=s.mode, frame=s.frame, speed=s.speed,
            continuous=s.continuous, linear_step=s.linear_step, angular_step=s.angular_step,
            selected_joint=s.selected_joint, served=self._served, stopped=self.stopped,
            torque_on=self.torque_on, status=f.code, status_message=f.message,
            last_refusal=f.last_refusal, confirm=self.confirm, busy=self.busy,
            gripper=self.gripper, health=self.health, goals_sent=f.goals_sent,
            warn_temperature_c=float(self.p.safety.warn_temperature_c),
            approach_pitch=self._approach_pitch(),
            table_clearance=None if table_z is None else float(pose[2, 3] - table_z),
            nearest=self.guard.nearest(q),
            exiting=self.inbox.exit_requested, exit_done=self.exit_done,
            exit_message=self.exit_message,
        )
