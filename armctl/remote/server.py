"""Serve one :class:`~armctl.arm.Arm` on Zenoh (see :mod:`armctl.remote`).

The server owns the arm. A control thread ticks at the arm's loop rate: it asks the
watchdog whether the driving client went silent (then holds the arm; between ticks it also
wakes when that silence passes the watchdog time), streams the latest target of the
driving client through :meth:`Arm.stream_goal` (the Arm's own soft limits, rate limiter,
step limit and workspace check), and hands the state to the publishing thread
(:mod:`.outbox`: serialising it and Zenoh's fan-out to every watcher happen there, the
newest state wins). Cartesian targets are solved off that thread (:mod:`.solver`): the
tick never runs an IK search and never waits on the network.

Every message is checked at the door (:mod:`.door`: size, JSON, shape, types, finite
values) before it changes anything; a refused one is counted in the state (``dropped``)
and, when it is a query, answered with the error. Commands arrive as queries and run in a
small thread pool (at most MAX_PENDING wait for it; more are answered "busy"); a move
always runs in the background on the server (the client waits for it with ``wait``
queries of bounded length), so no query ever blocks for the length of a move, and a move
counts as one only once it is planned (a refused plan leaves no state behind). ``joints``
and ``pose`` answer with the control loop's latest read (it reads every period), and no
read takes the server's lock, so watching clients never delay a tick. Only the Arm's
public API is used.
"""

from __future__ import annotations

import contextlib
import inspect
import itertools
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from armctl.clock import Rate
from armctl.errors import (
    ArgumentError,
    ArmctlError,
    MotionRefusedError,
    RemoteError,
    SafetyError,
    best_effort,
)
from armctl.remote import codec, door, keys
from armctl.remote.link import DEFAULT_ENDPOINT, check_listen, listen_warnings, open_session
from armctl.remote.notes import Notes
from armctl.remote.outbox import Outbox
from armctl.remote.solver import Job, TargetSolver
from armctl.remote.watchdog import Lease, default_timeout, public_label

if TYPE_CHECKING:  # pragma: no cover  (zenoh: an optional extra that ships its types)
    import zenoh

    from armctl.arm import Arm
    from armctl.armlike import MoveLike
    from armctl.config_types import Obstacle
    from armctl.motion.executor import TickResult
    from armctl.motion.plan import Plan
    from armctl.teach_files import KeyframeSequence, Recording

log = logging.getLogger("armctl.remote")


class _Sender(Protocol):
    """What the state is published through (a zenoh.Publisher; a test or the bench wraps it)."""

    def put(self, payload: bytes) -> object: ...


class _Declared(Protocol):
    """A Zenoh entity the server declared (publisher, queryable, subscriber)."""

    def undeclare(self) -> None: ...

PROTOCOL_VERSION = 1
READS = ("joints", "pose", "state", "pose_at_goal", "snap_to_ticks", "read_gripper")
MOVES = ("move_joints", "move_to", "move_relative", "move_spline", "go", "home", "park",
         "gripper", "execute")
JOBS = ("record",)  # blocking Arm calls: run as a move in the background (play and
# run_sequence are plan_play / plan_sequence and execute, on the client)
PLANS = ("plan_move_joints", "plan_go", "plan_move_to", "plan_move_relative",
         "plan_move_spline", "plan_gripper", "plan_sequence", "plan_play")
DRIVES = ("torque", "recover")
SCENE = ("add_box", "add_cylinder", "add_sphere", "remove", "clear")  # arm.scene's, as scene_*
WAIT_SLICE = 0.5  # s: longest a ``wait`` query blocks on the server
# the link's own commands and the keyword arguments each takes (no positional ones)
OTHERS = {"info": (), "ping": (), "wait": ("move", "timeout", "seen"), "release": (),
          "cancel": ("move",), "claim": (), "scene": ()}
ARM_CALLS = (*READS, *MOVES, *JOBS, *PLANS, *DRIVES, "stop")  # bound to the Arm's own signature
CALLBACKS = ("on_step", "on_sample", "stop", "on_status", "abort")  # cannot cross the link
FILES = {"plan_sequence": "sequence", "plan_play": "recording"}  # a file's text travels
NOTES_PER_WAIT = 500  # notes of a move (steps run, samples recorded) in one wait reply
KEPT_PLANS = 16  # plans kept for an ``execute`` (the oldest goes first)
PLAN_TTL = 60.0  # s a plan may wait for its ``execute``
HEALTH_PERIOD = 0.25  # s between full state reads (temperatures, loads, voltages, errors)
MAX_PENDING = 32  # queries waiting for the pool; more are answered "busy" at once
MAX_NOTES = 16  # clients with a note in the state (the oldest note goes first)
NOTE_TTL = 5.0  # s a refusal stays in the state
STREAM_ERROR_TTL = 30.0  # s the error that stopped a client's stream stays in the state
KEPT_MOVES = 32  # finished moves kept for a late ``wait``
DROP_LOG_PERIOD = 10.0  # s between log lines about dropped messages
WATCHDOG_SLACK = 1e-4  # s past the lease's deadline the loop wakes (then it has expired)


@dataclass
class _Move:
    """A move started over the link: planned in the pool (the reply does not wait for the
    planning), then run by the Arm in the background. It counts as a move of the arm
    (registered in ``_moves``) only once it is planned; a refused plan leaves its error."""

    token: str
    handle: MoveLike[object] | None = None
    error: BaseException | None = None  # the planning refused it
    planned: threading.Event = field(default_factory=threading.Event)
    held: str | None = None  # why the watchdog cancelled it, if it did
    cancelled: bool = False  # a client cancelled it (maybe before it was planned)
    notes: list[object] = field(default_factory=list)  # steps run, samples recorded (for wait)

    @property
    def done(self) -> bool:
        return self.planned.is_set() and (self.handle is None or self.handle.done)

    def cancel(self) -> None:
        self.cancelled = True
        if self.handle is not None:
            self.handle.cancel()


@dataclass
class _Stream:
    """The driver's streaming target: ``q`` the joints streamed toward (None until a
    Cartesian target is first solved), ``target`` the last one received."""

    token: str
    target: door.Target
    q: np.ndarray | None
    wanted: int = 0  # the newest Cartesian target handed to the solver (see TargetSolver)
    solved: int = 0  # the one ``q`` answers (results older than it are stale)


class ArmServer:
    """Serve ``arm`` as ``name`` on ``listen`` (see module doc). ``watchdog``: seconds of
    silence of the driving client before the arm holds (default a few control periods,
    :func:`~armctl.remote.watchdog.default_timeout`). ``start()`` opens the session;
    ``close()`` stops serving (the arm itself stays open: its owner closes it)."""

    def __init__(self, arm: Arm, *, name: str | None = None, listen: str = DEFAULT_ENDPOINT,
                 allow_remote: bool = False, watchdog: float | None = None,
                 zenoh_config: str | Path | None = None, scout: bool = False,
                 connect: tuple[str, ...] = ()) -> None:
        self.arm = arm
        self.name = keys.check_name(name or arm.cfg.name)
        self.listen = str(listen)
        self.warnings = check_listen(self.listen, allow_remote=allow_remote)
        self.rate_hz = float(arm.cfg.safety.control_rate_hz)
        self.period = 1.0 / self.rate_hz
        # seconds of the arm's clock per wall second (a RealTimeClock's speed; 1 otherwise)
        self._speed = float(getattr(arm.clock, "speed", 1.0))
        self._loop_error: str | None = None  # the control loop's last failure (logged once)
        if watchdog is not None and not watchdog > 0:
            raise ArgumentError(f"--watchdog must be > 0 s, got {watchdog}")
        self.lease = Lease(watchdog if watchdog is not None else default_timeout(self.rate_hz),
                           label=public_label)
        self._zenoh_config = zenoh_config
        self._scout = scout
        self._connect = tuple(connect)
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._moves: dict[int, _Move] = {}  # planned or refused moves, the latest few
        self._planning: dict[int, _Move] = {}  # moves being planned (streaming waits)
        self._ids = itertools.count(1)  # Cartesian targets and stream errors
        self._move_ids = itertools.count(1)
        self._plan_ids = itertools.count(1)
        self._stream: _Stream | None = None
        self._notes = Notes(limit=MAX_NOTES, ttl=NOTE_TTL)  # label -> why a target was not taken
        self._stream_errors = Notes(limit=MAX_NOTES, ttl=STREAM_ERROR_TTL)  # label -> error
        self._dropped: dict[str, int] = {"query": 0, "target": 0, "alive": 0}
        self._dropped_logged = 0.0
        self._pending = 0  # queries waiting for or running in the pool
        self._pending_lock = threading.Lock()
        self._last_tick: TickResult | None = None
        self._cycles = 0
        self._loop_cycles = 0  # control periods run by the loop (the state's ``tick``)
        self._published_cycles = 0
        self._cached: dict[str, object] = {}  # the latest health read's fields (ArmState's)
        self._cached_at = -1.0
        self._was_moving = False
        self._seq = 0
        self._session: zenoh.Session | None = None
        # a zenoh.Publisher once started, read at each send (a test or the bench may wrap it)
        self._publisher: _Sender | None = None
        self._outbox: Outbox | None = None
        self._entities: list[_Declared] = []
        self._thread: threading.Thread | None = None
        self._pool = ThreadPoolExecutor(max_workers=8, thread_name_prefix="armctl-remote")
        self._solver: TargetSolver | None = None
        self._signatures = {m: inspect.signature(getattr(arm, m)) for m in ARM_CALLS}
        self._signatures.update({f"scene_{m}": inspect.signature(getattr(arm.scene, m))
                                 for m in SCENE})
        self._plans = Notes(limit=KEPT_PLANS, ttl=PLAN_TTL)  # id -> (maker's token, Plan)
        self._signatures.update({m: inspect.Signature(  # the link's own: keywords only
            [inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=None) for k in names])
            for m, names in OTHERS.items()})
        self._previous_on_tick: Callable[[TickResult], None] | None = None
        # the control loop's latest read: (monotonic s, joints, pose, moves begun, moving)
        self._read: tuple[float, np.ndarray, np.ndarray, int, bool] = (
            -1.0, np.zeros(0), np.eye(4), 0, False)
        self._moves_begun = 0  # moves handed to the Arm: a read from before one is stale

    # ------------------------------------------------------------------ life cycle
    @property
    def watchdog(self) -> float:
        return self.lease.timeout

    def start(self) -> ArmServer:
        self.warnings += listen_warnings([self.listen], self._zenoh_config)
        self._session = open_session(listen=[self.listen], connect=self._connect,
                                     config_file=self._zenoh_config, scout=self._scout)
        s, n = self._session, self.name
        zenoh = __import__("zenoh")
        self._publisher = s.declare_publisher(
            keys.state(n), congestion_control=zenoh.CongestionControl.DROP, express=True)
        self._entities = [
            self._publisher,
            s.declare_queryable(keys.info(n), self._on_query),
            s.declare_queryable(keys.commands(n), self._on_query),
            s.declare_subscriber(keys.target(n), self._on_target),
            s.declare_subscriber(keys.alive(n), self._on_alive),
        ]
        self._solver = TargetSolver(self.arm.solve, self._solved)
        # the publisher is looked up at each send (a test or the bench may wrap it)
        self._outbox = Outbox(self._publish)
        self._previous_on_tick = self.arm.on_tick
        self.arm.on_tick = self._on_tick
        self._refresh()
        self._thread = threading.Thread(target=self._loop, name="armctl-remote-loop",
                                        daemon=True)
        self._thread.start()
        return self

    def _publish(self, message: bytes) -> None:
        if self._publisher is not None:  # set before the outbox starts
            self._publisher.put(message)

    def close(self) -> None:
        """Stop serving: hold any motion started over the link, close the session."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0 + self.period)
        if self._solver is not None:
            self._solver.close()
        if self._outbox is not None:
            self._outbox.close()
        with self._lock:
            self._stream = None
            if self.arm.moving or self._busy():
                with best_effort(f"armctl serve {self.name}: holding the arm", log,
                                 "serving ends; the arm's owner closes it (its exit policy)"):
                    self.arm.stop()
        self.arm.on_tick = self._previous_on_tick
        for entity in self._entities:
            with best_effort(f"armctl serve {self.name}: undeclaring {entity!r}", log,
                             "the session is closed next, which ends it too"):
                entity.undeclare()
        self._entities = []
        if self._session is not None:
            with best_effort(f"armctl serve {self.name}: closing the Zenoh session", log,
                             "serving has ended; the process lets it go"):
                self._session.close()
            self._session = None
        self._pool.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> ArmServer:
        return self.start() if self._session is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def ready_line(self) -> str:
        label = "SIMULATED" if self.arm.simulated else str(self.arm.port)
        return (f"serving {self.arm.cfg.name} ({label}) as '{self.name}' on {self.listen} "
                f"(loop {self.rate_hz:g} Hz, watchdog {self.watchdog:.2f} s); Ctrl-C to stop")

    # ------------------------------------------------------------------ control loop
    def _on_tick(self, result: TickResult) -> None:
        self._last_tick = result
        self._cycles += 1
        if self._previous_on_tick is not None:
            self._previous_on_tick(result)

    def _loop(self) -> None:
        """Tick every period of the arm's clock (a :class:`~armctl.clock.Rate` on it: its
        overrun policy, never a burst); between ticks, wake when the driver's silence passes
        the watchdog time, so the hold comes then and not up to a period later.

        On a stepped clock (tests) each period the loop owns, when no move or job runs
        (those advance the clock themselves), advances the arm's clock by one period, so
        every streamed goal gets one period of the arm's time whatever the machine's load;
        the loop then waits a period of wall time, so an idle server does not spin."""
        clock = self.arm.clock
        rate = Rate(self.rate_hz, clock)
        while not self._stop.is_set():
            self._loop_cycles += 1
            if not self._guarded("control tick", self._tick):
                rate.reset()  # a failed tick: the next one a whole period later
            if not clock.stepped:
                rate.sleep(self._between_cycles)
                continue
            with self._lock:  # a move is registered under the lock: none begins meanwhile
                if self.arm.moving or self._busy():
                    rate.reset()  # the move's own loop advances the clock
                else:
                    rate.sleep()  # advances the stepped clock to the next tick
            self._between_cycles(self.period)  # a stepped clock has no speed: a wall period

    def _guarded(self, what: str, step: Callable[[], dict[str, object] | None]) -> bool:
        """Run one step of the loop and hand its state to the publisher; False when it
        failed. A failure must not end serving: it is logged (once while it repeats)."""
        try:
            state = step()
        except Exception as exc:
            text = f"{type(exc).__name__}: {exc}"
            if text != self._loop_error:
                log.error("armctl serve %s: %s failed: %s (serving goes on)", self.name,
                          what, text)
            self._loop_error = text
            return False
        if state is not None and self._outbox is not None:
            self._outbox.offer(state)  # published on its own thread: never waits
        self._loop_error = None
        return True

    def _between_cycles(self, seconds: float) -> bool:
        """Wait ``seconds`` of the arm's clock for the next tick (the rate's ``wait``); the
        moment the driver's silence passes the watchdog time (monotonic, as the client's
        messages), hold the arm and publish that. True when serving ends meanwhile."""
        end = time.monotonic() + max(0.0, seconds) / self._speed
        watching = True
        while True:
            wake = self._wake_at(end) if watching else end
            if self._stop.wait(max(0.0, wake - time.monotonic())):
                return True
            if time.monotonic() >= end:
                return False
            watching = self._guarded("watchdog", self._watch)  # failed: wait for the tick

    def _wake_at(self, next_tick: float) -> float:
        """When the loop must run next (monotonic s): the next tick, or sooner the moment
        the driver's silence passes the watchdog time."""
        return min(next_tick, self.lease.deadline() + WATCHDOG_SLACK)

    def tick(self) -> bytes:
        """One control period: watchdog, streaming target, state. Returns the state message."""
        return codec.dumps(self._tick())

    def watch(self) -> bytes | None:
        """The watchdog alone (between ticks): the state message if it just held the arm."""
        state = self._watch()
        return None if state is None else codec.dumps(state)

    def _tick(self) -> dict[str, object]:
        with self._lock:
            self._watchdog()
            self._stream_step()
            return self._state_message()

    def _watch(self) -> dict[str, object] | None:
        with self._lock:
            return self._state_message() if self._watchdog() else None

    def _watchdog(self) -> bool:
        gone = self.lease.expired()
        if gone is not None:
            self._hold_for_watchdog(gone)
        return gone is not None

    def _busy(self) -> bool:
        """A move is being planned or runs (the stream waits for it)."""
        return bool(self._planning) or any(not m.done for m in self._moves.values())

    def _hold_for_watchdog(self, token: str) -> None:
        running = [m for m in (*self._moves.values(), *self._planning.values())
                   if m.token == token and not m.done]
        for m in running:
            m.held = self.lease.tripped
            m.cancel()  # a job that moves nothing (a recording) ends too
        if running or self._stream is not None or self.arm.moving:
            with best_effort(f"armctl serve {self.name}: holding the arm for the watchdog", log,
                             "the move is cancelled and the stream ended: nothing more is sent"):
                self.arm.stop()
        self._stream = None
        self._cached_at = -1.0
        log.warning("armctl serve %s: %s", self.name, self.lease.tripped)

    def _stream_step(self) -> None:
        stream = self._stream
        if stream is None or self.arm.moving or self._busy():
            return
        if self.lease.owner != stream.token:
            self._stream = None
            return
        if stream.q is None:  # a Cartesian target not solved yet
            return
        try:
            self.arm.stream_goal(stream.q, speed=stream.target.speed,
                                 gripper=stream.target.gripper)
        except ArmctlError as exc:  # a fault or a refusal: hold, tell the client, stop streaming
            self._stream_errors.put(public_label(stream.token),
                                    dict(codec.error_to_wire(exc), n=next(self._ids)))
            self._stream = None
            with best_effort(f"armctl serve {self.name}: holding the arm after a stream error",
                             log, "the client is told the stream's own error"):
                self.arm.stop()

    def _solved(self, job: Job, q: np.ndarray | None, error: Exception | None) -> None:
        """A Cartesian target was solved (off the control thread): stream toward it, or
        tell the client why not and keep the last good goal."""
        with self._lock:
            stream = self._stream
            if stream is None or stream.token != job.token or stream.target.kind == "joints" \
                    or not stream.solved < job.n <= stream.wanted:
                return  # the stream ended, turned to joints, or a newer result came
            if error is not None:
                self._notes.put(public_label(job.token), str(error))
                return
            self._notes.pop(public_label(job.token))
            stream.q, stream.solved = q, job.n

    # ------------------------------------------------------------------ state
    def _refresh(self) -> np.ndarray:
        """Read the whole state (goal, health) now; returns the joints read."""
        st = self.arm.state()
        self._cached = {
            "goal": None if st.goal is None else np.asarray(st.goal, dtype=float),
            "temperatures": st.temperatures, "loads": st.loads, "voltages": st.voltages,
            "errors": st.errors, "gripper": st.gripper}
        self._cached_at = time.monotonic()
        return np.asarray(st.joints, dtype=float)

    def _state_message(self) -> dict[str, object]:
        moving = self.arm.moving
        now = time.monotonic()
        tick = self._last_tick
        if (self._was_moving and not moving) or now - self._cached_at > HEALTH_PERIOD:
            cycles = self._cycles
            q = self._refresh()  # newer than any tick before it (a hold resets the goal)
            self._published_cycles = cycles
        elif self._cycles != self._published_cycles and tick is not None:
            self._published_cycles = self._cycles
            q = np.asarray(tick.present, dtype=float)
            self._cached["goal"] = np.asarray(tick.goal, dtype=float)
        else:
            q = np.asarray(self.arm.joints(), dtype=float)
        self._was_moving = moving
        goal = self._cached.get("goal")
        self._seq += 1
        pose = np.asarray(self.arm.fk(q))
        self._read = (time.monotonic(), q, pose, self._moves_begun, moving)
        return {
            "name": self.name, "seq": self._seq, "time": float(self.arm.clock.now()),
            "stamp": time.time(), "joints": q.tolist(),
            "goal": goal.tolist() if isinstance(goal, np.ndarray) else None,
            "pose": pose.tolist(), "torque": bool(self.arm.torque_enabled),
            "moving": moving, "streaming": self._stream is not None,
            "driver": self.lease.owner_label, "watchdog_s": self.lease.timeout,
            "held": self.lease.tripped, "rate_hz": self.rate_hz, "tick": self._loop_cycles,
            "gripper": self._cached.get("gripper"),
            "temperatures": self._cached.get("temperatures", {}),
            "loads": self._cached.get("loads", {}), "voltages": self._cached.get("voltages", {}),
            "errors": self._cached.get("errors", {}),
            "notes": self._notes.snapshot(), "stream_errors": self._stream_errors.snapshot(),
            "dropped": dict(self._dropped),
            "stale": 0 if self._outbox is None else self._outbox.stale}

    def info(self) -> dict[str, object]:
        cfg = self.arm.cfg
        path = getattr(cfg, "path", None)
        text = None
        if path is not None:
            with contextlib.suppress(OSError, UnicodeDecodeError):
                text = Path(path).read_text(encoding="utf-8")
        return {
            "protocol": PROTOCOL_VERSION, "name": self.name, "config": cfg.name,
            "config_text": text, "config_path": None if path is None else str(path),
            "names": list(self.arm.names), "rate_hz": self.rate_hz,
            "watchdog_s": self.lease.timeout, "simulated": bool(self.arm.simulated),
            "port": "sim" if self.arm.simulated else str(self.arm.port),
            "endpoint": self.listen, "torque": bool(self.arm.torque_enabled),
            "driver": self.lease.owner_label, "max_message": door.MAX_MESSAGE}

    # ------------------------------------------------------------------ the link
    def _drop(self, kind: str, exc: Exception) -> None:
        """Count a message refused at the door; log the first, then at most one summary
        every DROP_LOG_PERIOD s (a flood of bad messages must not flood the log)."""
        self._dropped[kind] += 1
        now = time.monotonic()
        if now - self._dropped_logged >= DROP_LOG_PERIOD:
            self._dropped_logged = now
            log.warning("armctl serve %s: dropped a message on %s: %s (dropped so far: %s)",
                        self.name, kind, door.short(str(exc)), dict(self._dropped))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        try:
            msg = door.fields(door.read(sample.payload), door.SIGNED, "a heartbeat")
            token = door.token(msg, required=True)
        except door.DroppedMessage as exc:
            self._drop("alive", exc)
            return
        self.lease.seen(token)

    def _on_target(self, sample: zenoh.Sample) -> None:
        try:
            msg = door.read(sample.payload)
            token = door.token(msg, required=True)
            target = door.target(msg, self.arm.names)
        except door.DroppedMessage as exc:
            self._drop("target", exc)
            return
        label = public_label(token)
        with self._lock:
            try:
                self.lease.claim(token)
            except MotionRefusedError as exc:
                self._notes.put(label, str(exc))
                return
            self._stream_errors.pop(label)
            stream = self._stream if self._stream is not None and \
                self._stream.token == token else None
            if target.kind == "joints":
                self._notes.pop(label)
                self._stream = _Stream(token, target, target.value)
                return
            if stream is not None and target.same_as(stream.target):
                self._stream = _Stream(token, target, stream.q, stream.wanted,
                                       stream.solved)  # only its speed may differ
                return
            seed = None if stream is None else stream.q
            n = next(self._ids)
            # a Cartesian stream going on takes any newer result; a new one only its own
            going_on = stream is not None and stream.target.kind != "joints"
            solved = stream.solved if stream is not None and going_on else n - 1
            self._stream = _Stream(token, target, seed, n, solved)
            if self._solver is not None:
                self._solver.submit(Job(token, n, target, seed))

    def _on_query(self, query: zenoh.Query) -> None:
        """Check the query at the door (in Zenoh's thread: cheap, bounded by the size
        limit); answer a refused one at once, hand the rest to the pool (a full pool is
        a refusal too: every query gets an answer, even when this code has a bug)."""
        try:
            self._take_query(query)
        except Exception as exc:
            log.exception("armctl serve %s: a query failed", self.name)
            self._reply(query, codec.reply_error(RemoteError(
                f"the server failed on this query: {type(exc).__name__}: {door.short(str(exc))}")))

    def _take_query(self, query: zenoh.Query) -> None:
        try:
            key = str(query.key_expr)
            method = "info" if key == keys.info(self.name) else keys.method_of(key)
            limit = door.MAX_UPLOAD if method in FILES else door.MAX_MESSAGE
            token, args, kwargs = door.call(door.read(query.payload, limit=limit))
            call = self.check_call(method, args, kwargs)
        except (door.DroppedMessage, TypeError) as exc:
            self._drop("query", exc)
            self._reply(query, codec.reply_error(exc))
            return
        with self._pending_lock:
            full = self._pending >= MAX_PENDING
            self._pending += 0 if full else 1
        if full:
            self._reply(query, codec.reply_error(RemoteError(
                f"the server is busy ({MAX_PENDING} queries waiting): try again")))
            return
        try:
            self._pool.submit(self._answer, query, method, token, call)
        except RuntimeError as exc:  # the pool shut down: serving ends
            self._done_pending()
            self._reply(query, codec.reply_error(RemoteError(f"the server is stopping: {exc}")))

    def _done_pending(self) -> None:
        with self._pending_lock:
            self._pending -= 1

    def _reply(self, query: zenoh.Query, body: bytes) -> None:
        try:
            query.reply(query.key_expr, body)
        except Exception as exc:  # the asker gave up (timed out) or the session closed
            log.debug("armctl serve %s: a reply could not be sent: %s", self.name, exc)
        finally:
            with best_effort(f"armctl serve {self.name}: dropping a query", log,
                             "its answer is sent or given up already"):
                query.drop()

    def check_call(self, method: str, args: list[object], kwargs: dict[str, object]
                   ) -> inspect.BoundArguments:
        """The command ``method(*args, **kwargs)`` checked before it may run: an Arm method
        bound to the Arm's own signature (a move gets ``wait=False``), one of the link's
        own with its keyword arguments only (move ids integers, times finite); a
        DroppedMessage or TypeError saying what does not fit. Returns the bound call."""
        signature = self._signatures.get(method)
        if signature is None:
            raise door.DroppedMessage(f"unknown command {door.short(method, 60)!r} for a "
                                      "served arm")
        sent = [k for k in CALLBACKS if k in kwargs and not (method == "stop" or
                                                             method.startswith("scene_"))]
        if sent:
            raise door.DroppedMessage(f"{method}: {sent[0]} is a function of the client's: "
                                      "it does not cross the link")
        if method == "record" and (args or "path" in kwargs):
            raise door.DroppedMessage("record: the server records to a file of its own and "
                                      "sends its text (give no path)")
        params = dict(kwargs, wait=False) if method in MOVES else \
            dict(kwargs, path="") if method == "record" else kwargs
        try:
            call = signature.bind(*args, **params)
        except TypeError as exc:
            raise TypeError(door.short(f"{method}: {exc}")) from None
        if method == "execute":
            door.integer(call.arguments, "plan")
        if method in FILES:
            door.text(call.arguments, FILES[method])
        if "move" in OTHERS.get(method, ()):
            door.integer(kwargs, "move")
        if "timeout" in kwargs and method in OTHERS:
            door.number(kwargs, "timeout", WAIT_SLICE)
        return call

    def _answer(self, query: zenoh.Query, method: str, token: str,
                call: inspect.BoundArguments) -> None:
        try:
            self.lease.seen(token)
            try:
                body = codec.reply_ok(self._dispatch(method, token, call))
            except Exception as exc:  # every error goes back to the caller
                body = codec.reply_error(exc)
            self._reply(query, body)
        finally:
            self._done_pending()

    def _dispatch(self, method: str, token: str, call: inspect.BoundArguments) -> object:
        """Run a checked command (see :meth:`check_call`) for the client with ``token``."""
        arm = self.arm
        kwargs = call.arguments
        if method == "info":
            return self.info()
        if method == "ping":
            return {"driver": self.lease.owner_label}
        if method in ("joints", "pose"):
            at, q, pose, begun, was_moving = self._read  # the loop's read: no bus, no lock
            # ... unless a move began or ended since (on a stepped clock a whole move may
            # run between two loop periods: the read would predate its end)
            fresh = time.monotonic() - at <= 2.0 * self.period
            if fresh and begun == self._moves_begun and (arm.moving or not was_moving):
                return q.copy() if method == "joints" else pose.copy()
        if method in READS:  # the Arm serializes its own bus use: the control loop never waits
            return getattr(arm, method)(*call.args, **call.kwargs)
        if method in PLANS:  # reads only: any client may plan; the plan waits here
            return self._make_plan(method, token, call)
        if method == "scene":
            return {"active": bool(arm.scene.active),
                    "obstacles": [self._obstacle(o) for o in arm.scene.obstacles]}
        if method.startswith("scene_"):  # the obstacles are the arm's: the driver's to change
            with self._lock:
                self._refuse_unless_driving(token, "change the scene")
                getattr(arm.scene, method.removeprefix("scene_"))(*call.args, **call.kwargs)
            return None
        if method == "stop":  # any client may stop the arm (the driver keeps its lease)
            with self._lock:
                self._stream = None
                arm.stop()
                self._cached_at = -1.0
            return None
        if method == "wait":
            seen = door.integer(dict(kwargs, seen=kwargs.get("seen") or 0), "seen")
            return self._wait(door.integer(kwargs, "move"),
                              door.number(kwargs, "timeout", WAIT_SLICE), seen)
        if method == "release":
            with self._lock:
                was_driver = self.lease.release(token)
                if was_driver and (self._stream is not None or arm.moving or self._busy()):
                    arm.stop()  # the driver left: nothing it started keeps moving
                    self._cached_at = -1.0
                if was_driver:
                    self._stream = None
            return was_driver
        if method == "cancel":
            move_id = door.integer(kwargs, "move")
            with self._lock:
                move = self._moves.get(move_id) or self._planning.get(move_id)
                if move is not None:
                    move.cancel()
            return None
        if method == "claim":
            with self._lock:
                self.lease.claim(token)
                self._stream_errors.pop(public_label(token))
            return None
        if method in DRIVES:
            with self._lock:
                tripped = self.lease.tripped
                took = self.lease.claim(token)
                try:
                    out = getattr(arm, method)(*call.args, **call.kwargs)
                except BaseException:
                    if took:
                        self.lease.give_back(token, tripped)
                    raise
                self._stream_errors.pop(public_label(token))
                self._stream = None
                self._cached_at = -1.0
                return out
        if method == "execute":  # the plan made here, by this client
            call.arguments["plan"] = self._stored_plan(call.arguments["plan"], token)
        with self._lock:
            tripped = self.lease.tripped
            took = self.lease.claim(token)
            move_id = next(self._move_ids)
            move = self._planning[move_id] = _Move(token)
        try:  # planning (IK, a line of IK solves) may take a while: the reply does not wait
            self._pool.submit(self._plan, move_id, move, method, call, took, tripped)
        except BaseException:
            with self._lock:
                self._planning.pop(move_id, None)
                if took:
                    self.lease.give_back(token, tripped)
            raise
        return {"move": move_id}

    def _plan(self, move_id: int, move: _Move, method: str, call: inspect.BoundArguments,
              took: bool, tripped: str | None) -> None:
        try:
            # not under the server lock: the control loop keeps publishing and watching
            # (it streams nothing while a move is being planned)
            if move.held is None:
                move.handle = self._start(method, move, call)
                if move.held is not None or move.cancelled:  # held or cancelled meanwhile
                    move.handle.cancel()
        except Exception as exc:  # a refusal: the client's wait raises it
            move.error = exc
        finally:
            with self._lock:
                self._planning.pop(move_id, None)
                if move.error is not None and took:
                    self.lease.give_back(move.token, tripped)  # a refused move leaves nothing
                if move.handle is not None:
                    self._stream = None  # the move replaces the stream
                    self._moves_begun += 1
                self._moves[move_id] = move
                finished = [k for k, m in self._moves.items() if m.done]
                for k in finished[:-KEPT_MOVES]:  # finished moves are kept a while
                    del self._moves[k]
            move.planned.set()

    # ------------------------------------------------------------------ plans, files, jobs
    def _make_plan(self, method: str, token: str, call: inspect.BoundArguments
                   ) -> dict[str, object]:
        """Plan on the arm (its limits, scene and held goal are here), keep the plan for an
        ``execute`` by the same client, and describe it: what the client's RemotePlan holds."""
        arm = self.arm
        kwargs = dict(call.arguments)
        if method in FILES:
            kwargs[FILES[method]] = self._parse_file(method, kwargs[FILES[method]])
        plan = getattr(arm, method)(**kwargs)
        plan_id = next(self._plan_ids)
        self._plans.put(str(plan_id), (token, plan))
        return {"plan": plan_id, "end": np.asarray(plan.end, dtype=float),
                "duration": plan.duration, "changes": list(plan.changes),
                "warnings": list(plan.warnings), "steps": [[st.kind, st.note] for st in plan.steps]}

    def _stored_plan(self, plan_id: int, token: str) -> Plan:
        """The plan ``plan_id`` this client made here (executing it checks it is still
        valid: it starts at the goal held now and keeps clear of the scene as it is now)."""
        from armctl.motion.plan import Plan

        kept = self._plans.get(str(plan_id))
        if not isinstance(kept, tuple):  # None: gone (what _make_plan keeps is a tuple)
            raise MotionRefusedError(
                f"no plan {plan_id} on this server (a plan is kept {PLAN_TTL:g} s, the latest "
                f"{KEPT_PLANS}): plan it again")
        maker, plan = kept
        if maker != token or not isinstance(plan, Plan):
            raise MotionRefusedError(f"plan {plan_id} was made by another client: plan it here")
        return plan

    def _parse_file(self, method: str, text: str) -> Recording | KeyframeSequence:
        """A sequence (TOML) or recording (JSONL) sent as its text, read as the Arm reads
        its files (every error names the key or line)."""
        from armctl.teach_files import parse_recording, sequence_from_text

        if FILES[method] == "recording":
            return parse_recording(text)
        return sequence_from_text(text, dof=self.arm.dof, joint_types=self.arm.types)

    def _start(self, method: str, move: _Move, call: inspect.BoundArguments
               ) -> MoveLike[object]:
        """Start a checked move or job (in the background); its notes (the steps run, the
        samples recorded) go to ``move.notes`` for the client's ``wait``."""
        if method == "execute":
            call.arguments["on_step"] = move.notes.append
        if method != "record":
            return getattr(self.arm, method)(*call.args, **call.kwargs)
        import shutil
        import tempfile

        from armctl.motion.handle import MoveHandle

        folder = Path(tempfile.mkdtemp(prefix="armctl-record-"))
        path = folder / "recording.jsonl"
        kwargs = dict(call.arguments)  # bound to record's signature (its values: inspect's Any)
        kwargs.pop("path", None)

        def record(cancel: threading.Event) -> dict[str, object]:
            try:
                self.arm.record(path, **kwargs, stop=cancel,
                                on_sample=lambda k, t, q: move.notes.append([k, t, q]))
                return {"text": path.read_text(encoding="utf-8")}
            finally:
                shutil.rmtree(folder, ignore_errors=True)

        return MoveHandle(record, name="armctl-remote-record")

    def _refuse_unless_driving(self, token: str, what: str) -> None:
        """MotionRefusedError unless nobody else drives (the driver's lease is the arm's)."""
        if not token:
            raise MotionRefusedError(f"to {what}, a client gives its token (use Arm.remote)")
        if self.lease.owner not in (None, token):
            raise MotionRefusedError(f"another client ({self.lease.owner_label}) drives this "
                                     f"arm: only the driver may {what}")

    @staticmethod
    def _obstacle(obstacle: Obstacle) -> dict[str, object]:
        """An obstacle of the scene as data: name, shape kind and its fields (m, base frame)."""
        import dataclasses

        shape = obstacle.shape
        return {"name": obstacle.name, "kind": shape.kind,
                **{f.name: getattr(shape, f.name) for f in dataclasses.fields(shape)}}

    def _wait(self, move_id: int, timeout: float, seen: int = 0) -> dict[str, object]:
        """Wait up to ``timeout`` s (at most WAIT_SLICE) for move ``move_id``; the reply
        carries its notes from number ``seen`` on (steps run, samples recorded), at most
        NOTES_PER_WAIT of them: a move counts as done once the client has every note."""
        with self._lock:  # a move passes from _planning to _moves under the lock
            move = self._moves.get(move_id) or self._planning.get(move_id)
        if move is None:
            raise MotionRefusedError(f"no move {move_id} on this server (finished long ago?)")
        t_end = time.monotonic() + min(max(timeout, 0.0), WAIT_SLICE)

        def running() -> dict[str, object]:
            return {"running": True, "notes": move.notes[seen:seen + NOTES_PER_WAIT]}

        if not move.planned.wait(max(0.0, t_end - time.monotonic())):
            return running()
        if move.error is not None:
            raise move.error
        if move.handle is None:  # held by the watchdog before it started
            raise SafetyError(move.held or "the move was held before it started")
        try:
            result = move.handle.wait(max(0.0, t_end - time.monotonic()))
        except TimeoutError:
            return running()
        finally:
            if move.handle.done:
                self._cached_at = -1.0
        if move.held is not None and getattr(result, "cancelled", False):
            raise SafetyError(move.held)
        if len(move.notes) - seen > NOTES_PER_WAIT:  # more to tell before the end
            return running()
        # the state number now: a state after it was read after the move ended
        return {"done": result, "notes": move.notes[seen:], "seq": self._seq}
