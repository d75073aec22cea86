"""The client side: an object with the Arm's API that drives a served arm.

    arm = armctl.Arm.remote("tcp/127.0.0.1:7447", arm="so101")
    with arm:
        arm.move_to([0.20, 0.0, 0.12], pitch=1.2)   # same arguments, results, errors

Every call is one Zenoh query with a bounded timeout: a server that is gone raises
:class:`~armctl.remote.errors.LinkLostError` within ``timeout`` s, never a hang (opening
the connection counts in the first call's ``timeout``). Moves run
on the server; ``wait=True`` waits for them in bounded slices, ``wait=False`` returns a
:class:`RemoteMoveHandle`. Once it has moved the arm, and while it is open, the client says
it is alive a few times per watchdog time, so the server holds the arm when this program
stops or the link breaks (a client that only watches sends no heartbeat).
Kinematics (``fk``, ``solve``, ``chain``) run locally on the arm's own config.

The client drives with a secret token it makes at random (its lease, see
:mod:`armctl.remote.watchdog`); ``client_id`` is the public label the server's state shows.
Streaming targets pass the same door checks (:mod:`armctl.remote.door`) here as on the
server, so a bad one is refused before it is sent.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import secrets
import threading
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Generic, Literal, TypeVar, overload

import numpy as np

from armctl.errors import ArgumentError, ConfigError, MotionTimeoutError, best_effort
from armctl.motion.core import is_raised, solve_within_limits
from armctl.motion.gripper_motion import ended_at
from armctl.remote import codec, door, keys, replies
from armctl.remote.errors import LinkLostError, RemoteError
from armctl.remote.link import open_session, split_endpoint
from armctl.remote.server import PROTOCOL_VERSION, WAIT_SLICE
from armctl.remote.watchdog import HEARTBEATS_PER_TIMEOUT, public_label

if TYPE_CHECKING:  # pragma: no cover
    from types import TracebackType

    import zenoh
    from numpy.typing import ArrayLike

    from armctl.arm import ArmState
    from armctl.armlike import ArmLike, PlanLike, RecordingSource, SequenceSource
    from armctl.config_types import Obstacle
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.motion.executor import MotionStats, TickResult
    from armctl.motion.plan import PlanChange
    from armctl.motion.safety import CollisionGuard, Scene
    from armctl.motion.teach_ops import FollowStatus
    from armctl.teach_files import Recording

log = logging.getLogger("armctl.remote")

DEFAULT_TIMEOUT = 2.0  # s a query may take before the server counts as gone
OPEN_WAIT = 0.5  # s opening a session waits at most for its connections (Zenoh's default)


T = TypeVar("T")  # what a move's wait returns (MotionStats; the gripper: its goal)

# the state's field ``time`` hides the module inside its class body
_monotonic = time.monotonic


@dataclass
class ServedState:
    """The state a server publishes at its loop rate (SI; pose 4x4 in the world frame).

    ``driver``: public label (``client_id``) of the client that drives the arm (None:
    nobody); ``held``: why the watchdog last held the arm, if it did since the last client
    took over; ``notes`` and ``stream_errors``: by client label, why a streaming target was
    not taken or what stopped a stream (each kept a few seconds); ``tick``: the server's
    control period count; ``dropped``: messages the server refused at its door, by key
    (``query``, ``target``, ``alive``); ``stale``: states the server did not send because a
    newer one was ready first (its network was slower than its control loop); ``received``:
    when this client got the state (``time.monotonic()``), so ``age`` says how old it is (s)."""

    name: str
    seq: int
    time: float
    stamp: float
    joints: np.ndarray
    goal: np.ndarray | None
    pose: np.ndarray
    torque: bool
    moving: bool
    streaming: bool
    driver: str | None
    watchdog_s: float
    held: str | None
    rate_hz: float
    gripper: float | None = None
    temperatures: dict[str, float] = field(default_factory=dict)
    loads: dict[str, float] = field(default_factory=dict)
    voltages: dict[str, float] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    stream_errors: dict[str, dict[str, object]] = field(default_factory=dict)
    tick: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    stale: int = 0
    received: float = field(default_factory=_monotonic)

    @property
    def age(self) -> float:
        """Seconds since this client received the state (its freshness, on this machine)."""
        return time.monotonic() - self.received

    @classmethod
    def from_message(cls, m: door.StateMessage, received: float | None = None) -> ServedState:
        """The state in a message :func:`armctl.remote.door.state` checked."""
        goal = m.get("goal")
        return cls(
            name=m["name"], seq=m["seq"], time=float(m["time"]), stamp=float(m["stamp"]),
            joints=np.asarray(m["joints"], dtype=float),
            goal=None if goal is None else np.asarray(goal, dtype=float),
            pose=np.asarray(m["pose"], dtype=float), torque=m["torque"], moving=m["moving"],
            streaming=m["streaming"], driver=m["driver"], watchdog_s=float(m["watchdog_s"]),
            held=m["held"], rate_hz=float(m["rate_hz"]), gripper=m.get("gripper"),
            temperatures=dict(m.get("temperatures", {})), loads=dict(m.get("loads", {})),
            voltages=dict(m.get("voltages", {})), errors=dict(m.get("errors", {})),
            notes=dict(m.get("notes", {})), stream_errors=dict(m.get("stream_errors", {})),
            tick=m.get("tick", 0), dropped=dict(m.get("dropped", {})), stale=m.get("stale", 0),
            received=time.monotonic() if received is None else received)


def _endpoints(endpoint: str | Sequence[str]) -> list[str]:
    eps = [e.strip() for e in endpoint.split(",")] if isinstance(endpoint, str) \
        else [str(e) for e in endpoint]
    eps = [e for e in eps if e]
    if not eps:
        raise ArgumentError("give the endpoint of a served arm, e.g. tcp/127.0.0.1:7447")
    for e in eps:
        split_endpoint(e)
    return eps


def _get(session: zenoh.Session, key: str, payload: bytes, timeout: float
         ) -> list[dict[str, object]]:
    """The readable replies to a query (a reply too big or not JSON is left out)."""
    out = []
    for r in session.get(key, payload=payload, timeout=timeout):
        if r.ok is not None:
            with contextlib.suppress(door.DroppedMessage):
                out.append(door.read(r.ok.payload, limit=door.MAX_REPLY))
    return out


def _infos(session: zenoh.Session, key: str, timeout: float) -> list[replies.ServedInfo]:
    out = []
    for reply in _get(session, key, b"{}", timeout):
        with best_effort("reading a served arm's info", log, "that arm is left out of the "
                         "list (it answered with an error, or with no info)"):
            out.append(replies.info(codec.unwrap(reply)))
    return out


def list_arms(endpoint: str | Sequence[str], *, timeout: float = DEFAULT_TIMEOUT,
              zenoh_config: str | Path | None = None, session: zenoh.Session | None = None
              ) -> list[replies.ServedInfo]:
    """The arms served at ``endpoint`` (one or more, comma-separated or a list): one
    ``info`` dict each (name, config, names, rate_hz, watchdog_s, simulated, endpoint),
    sorted by name. Waits up to ``timeout`` s for the connections to come up."""
    deadline = time.monotonic() + timeout  # opening the connections counts
    own = session is None
    seen = session if session is not None else open_session(
        connect=_endpoints(endpoint), config_file=zenoh_config,
        wait=min(OPEN_WAIT, 0.5 * timeout))
    try:
        found: dict[str, replies.ServedInfo] = {}
        want = len(_endpoints(endpoint))
        while True:
            for info in _infos(seen, keys.ALL_INFO, _poll(deadline)):
                found[str(info.get("name"))] = info
            if len(found) >= want or time.monotonic() >= deadline:
                break
            time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
        return [found[k] for k in sorted(found)]
    finally:
        if own:
            seen.close()


def _poll(deadline: float) -> float:
    """How long one discovery query may wait: up to 0.5 s, never past ``deadline``."""
    return max(0.01, min(0.5, deadline - time.monotonic()))


class RemoteMoveHandle(Generic[T]):
    """A move running on the server (like :class:`armctl.motion.handle.MoveHandle`);
    ``read`` narrows the server's decoded result to what ``wait`` returns (a RemoteError
    when it is something else)."""

    _result: T  # set by _poll once the move ended without an error: wait() reads it then

    def __init__(self, arm: RemoteArm, move_id: int, read: Callable[[object], T],
                 on_note: Callable[[object], None] | None = None) -> None:
        self._arm = arm
        self.move_id = move_id
        self.notes: list[object] = []  # what the move told so far (steps run, samples recorded)
        self._read = read
        self._on_note = on_note
        self._done = False
        self._cancelled = False
        self._error: BaseException | None = None

    @property
    def done(self) -> bool:
        if not self._done:
            self._poll(0.0)
        return self._done

    @property
    def cancelled(self) -> bool:
        return self._cancelled

    def cancel(self) -> None:
        """Ask the move to stop where it is (hold); does not wait."""
        self._cancelled = True
        self._arm._call("cancel", move=self.move_id)

    def _poll(self, timeout: float) -> None:
        seen = {"seen": len(self.notes)} if self._on_note is not None else {}
        reply = self._arm._call("wait", _timeout=timeout + self._arm.timeout, move=self.move_id,
                                timeout=timeout, _raise=False, **seen)
        if isinstance(reply, BaseException):
            self._done, self._error = True, reply
            return
        try:
            waited = replies.waited(reply)
            if "done" in waited:
                self._result = self._read(waited["done"])
        except RemoteError as exc:  # a reply this client cannot read
            self._done, self._error = True, exc
            return
        on_note = self._on_note
        if on_note is not None:
            for note in waited.get("notes", []):
                self.notes.append(note)
                on_note(note)
        if "done" in waited:
            self._done = True
            self._arm._state_after(waited.get("seq"))

    def wait(self, timeout: float | None = None) -> T:
        """Wait for the end (``timeout`` s, None = as long as it runs); returns the move's
        stats (the gripper: its goal), raises its error; LinkLostError if the server goes."""
        deadline = None if timeout is None else time.monotonic() + timeout
        try:
            while not self._done:
                left = WAIT_SLICE if deadline is None else min(WAIT_SLICE,
                                                               deadline - time.monotonic())
                if left <= 0:
                    raise MotionTimeoutError(f"motion still running after {timeout} s")
                self._poll(left)
        except KeyboardInterrupt:  # Ctrl-C while waiting: the arm stops, as a local one does
            with best_effort(f"stopping arm '{self._arm.name}' after Ctrl-C", log,
                             "Ctrl-C is raised; the server's watchdog holds the arm"):
                self._arm.stop()
            raise
        if isinstance(self._error, LinkLostError):
            raise self._error
        if self._error is not None:
            raise self._error
        return self._result

    def __repr__(self) -> str:
        return f"<RemoteMoveHandle {self.move_id} {'done' if self._done else 'running'}>"


@dataclass
class RemotePlan:
    """A plan made and kept on the server (``arm.plan_*``), as the client sees it: its
    ``end`` (joints held when done, rad/m), ``duration`` (s), ``changes`` (what the planner
    changed of what was asked), ``warnings`` and ``steps`` (kind and note of each).
    ``execute`` runs the server's own copy, and only while it is still valid there (it
    starts at the goal held then, it keeps clear of the scene as it is then)."""

    plan_id: int
    arm: str  # the served name it was made on
    end: np.ndarray
    seconds: float  # the planned time, as the server's plan says
    made: tuple[PlanChange, ...] = ()  # the planner's changes, as the server's plan says
    warnings: list[str] = field(default_factory=list)
    steps: list[tuple[str, str]] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Planned time (s) of the joint moves and waits."""
        return self.seconds

    @property
    def changes(self) -> tuple[PlanChange, ...]:
        """Every change the planner made to what was asked (:class:`PlanChange`)."""
        return self.made

    @classmethod
    def from_reply(cls, arm: str, r: replies.PlanReply) -> RemotePlan:
        return cls(r["plan"], arm, r["end"], r["duration"], r["changes"], r["warnings"],
                   r["steps"])


class RemoteScene:
    """The served arm's scene (obstacles in its base frame, m), as :attr:`Arm.scene`: every
    plan and tick on the server keeps clear of it. Changing it is the driver's (or anyone's
    while nobody drives)."""

    def __init__(self, arm: RemoteArm) -> None:
        self._arm = arm
        self._local: Scene | None = None  # a Scene here with the server's obstacles (see guard)

    @property
    def guard(self) -> CollisionGuard | None:
        """A collision guard here over the server's obstacles as they were when first
        asked (for a jog's advisory checks: the server checks every plan and tick itself)."""
        if self._local is None:
            from armctl.motion.safety import Scene

            local = Scene(self._arm.cfg)
            for o in self.obstacles:
                local.add(o.name, o.shape)
            self._local = local
        return self._local.guard

    def _changed(self, method: str, **kwargs: object) -> None:
        self._local = None
        self._arm._query(method, (), kwargs)

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        scene = replies.scene(self._arm._call("scene"))
        return tuple(replies.obstacle(o) for o in scene["obstacles"])

    @property
    def active(self) -> bool:
        return replies.scene(self._arm._call("scene"))["active"]

    def add_box(self, name: str, size: Sequence[float], center: Sequence[float],
                rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self._changed("scene_add_box", name=name, size=_floats(size), center=_floats(center),
                        rpy=_floats(rpy))

    def add_cylinder(self, name: str, radius: float, length: float, center: Sequence[float],
                     rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self._changed("scene_add_cylinder", name=name, radius=radius, length=length,
                        center=_floats(center), rpy=_floats(rpy))

    def add_sphere(self, name: str, radius: float, center: Sequence[float]) -> None:
        self._changed("scene_add_sphere", name=name, radius=radius, center=_floats(center))

    def remove(self, name: str) -> None:
        self._changed("scene_remove", name=name)

    def clear(self) -> None:
        self._changed("scene_clear")


def _floats(v: Sequence[float]) -> object:
    """A vector as a list of floats when it is one (else as given: the server refuses it)."""
    with contextlib.suppress(TypeError, ValueError):
        return [float(x) for x in v]
    return v


def _file_text(value: object, what: str, load: Callable[[Path], object]) -> str:
    """The text of the file ``value`` names (a path, or a loaded object with its ``path``),
    read here after ``load`` checked it (so a bad file is refused here, naming it)."""
    path = value if isinstance(value, (str, os.PathLike)) else getattr(value, "path", None)
    if path is None:
        raise ArgumentError(f"a served arm takes the {what} as a file: give its path (or one "
                            f"loaded from a file)", key=what)
    load(Path(path))
    return Path(path).read_text(encoding="utf-8")


class RemoteArm:
    """A served arm with the :class:`~armctl.arm.Arm` API (see module doc).

    ``endpoint``: where the server listens (``tcp/127.0.0.1:7447``; several,
    comma-separated, to see several arms); ``arm``: the served name (may be omitted when
    exactly one arm is served there); ``timeout``: seconds any call may wait for the
    server; ``zenoh_config``: a Zenoh config file (TLS, user/password)."""

    def __init__(self, endpoint: str | Sequence[str], *, arm: str | None = None,
                 timeout: float = DEFAULT_TIMEOUT, zenoh_config: str | Path | None = None,
                 scout: bool = False) -> None:
        deadline = time.monotonic() + timeout  # opening the connection counts
        if not timeout > 0:
            raise ArgumentError(f"timeout must be > 0 s, got {timeout}")
        self.endpoints = _endpoints(endpoint)
        self.timeout = float(timeout)
        self._token = secrets.token_hex(16)  # the lease: sent to the server only
        self.client_id = public_label(self._token)  # what the server's state shows of us
        self._closed = False
        self._latest: door.StateMessage | None = None
        self._fresh_seq = 0  # the first state number read after the latest move ended
        self._latest_at = 0.0
        self._state_event = threading.Event()
        self._stream_seq = 0
        self._driving = False  # this client sent a moving command: its heartbeat runs
        self.dropped_states = 0  # state messages refused at this client's door
        self._raised_stream_error: int | None = None
        self._on_tick: Callable[[TickResult], None] | None = None
        self.warnings: list[str] = []
        self._session = open_session(connect=self.endpoints, config_file=zenoh_config,
                                     scout=scout, wait=min(OPEN_WAIT, 0.5 * self.timeout))
        try:
            self._info = self._find(arm, deadline)
            replies.require(self._info, "name", "names", "rate_hz", "watchdog_s")
            self.name = self._info["name"]
            self._setup_config()
            zenoh = __import__("zenoh")
            # the latest state only (a ring of one), read by a daemon thread of ours: zenoh's
            # own callback threads would keep a script that forgets close() from ending
            self._subscriber = self._session.declare_subscriber(
                keys.state(self.name), zenoh.handlers.RingChannel(1))
            self._target_pub = self._session.declare_publisher(
                keys.target(self.name), congestion_control=zenoh.CongestionControl.DROP,
                express=True)
            self._alive_pub = self._session.declare_publisher(keys.alive(self.name),
                                                              express=True)
        except BaseException:
            self._session.close()
            raise
        self._beat_stop = threading.Event()
        self._beat = threading.Thread(target=self._heartbeat, name="armctl-remote-alive",
                                      daemon=True)
        self._beat.start()
        threading.Thread(target=self._read_states, name="armctl-remote-state",
                         daemon=True).start()
        # a script that forgets close() still releases the arm and ends cleanly
        ref = weakref.ref(self)
        self._atexit = lambda: (a := ref()) is not None and a.close()
        atexit.register(self._atexit)

    # ------------------------------------------------------------------ connecting
    def _find(self, arm: str | None, deadline: float) -> replies.ServedInfo:
        where = ", ".join(self.endpoints)
        if arm is not None:
            keys.check_name(arm)
        key = keys.info(arm) if arm is not None else keys.ALL_INFO
        found: dict[str, replies.ServedInfo] = {}
        while True:
            for info in _infos(self._session, key, _poll(deadline)):
                found[str(info.get("name"))] = info
            # a named arm: the first answer; any arm: every endpoint's connection, or time out
            enough = len(found) >= (1 if arm is not None else len(self.endpoints))
            if enough or (found and time.monotonic() >= deadline):
                break
            if time.monotonic() >= deadline:
                what = f"arm '{arm}'" if arm else "any arm"
                raise LinkLostError(
                    f"no answer from {what} at {where} within {self.timeout:g} s: is `armctl "
                    "serve` running there (same name, port and credentials)?")
            time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
        infos = [found[k] for k in sorted(found)]
        if arm is None and len(infos) > 1:
            names = sorted(str(i.get("name")) for i in infos)
            raise ArgumentError(f"{len(infos)} arms are served at {where} ({', '.join(names)}): "
                                "name one with arm=NAME")
        info = infos[0]
        if info.get("protocol") != PROTOCOL_VERSION:
            raise RemoteError(f"the server speaks armctl remote protocol {info.get('protocol')}, "
                              f"this client {PROTOCOL_VERSION}: use the same armctl version")
        return info

    def _setup_config(self) -> None:
        from armctl.config import load_config, parse_config

        info = self._info
        text = info.get("config_text")
        cfg = None
        if text:
            with contextlib.suppress(ConfigError, OSError):
                cfg = parse_config(text, path=info.get("config_path") or "<served>")
        if cfg is None:
            replies.require(info, "config")
            cfg = load_config(info["config"])  # a bundled config of the same name
        self.cfg = cfg
        self.chain = cfg.chain
        self.names = tuple(j.name for j in cfg.joints)
        self.types = tuple(j.type for j in cfg.joints)
        if list(self.names) != list(info["names"]):
            raise RemoteError(f"the served arm's joints {info['names']} differ from its config "
                              f"here {list(self.names)}")
        self.soft_lower = np.array([j.soft_limits[0] for j in cfg.joints], dtype=float)
        self.soft_upper = np.array([j.soft_limits[1] for j in cfg.joints], dtype=float)
        self.ik_chain = self.chain.with_limits(np.stack([self.soft_lower, self.soft_upper], 1))
        self._simulated = bool(info.get("simulated"))
        self.port = f"{self.name}@{self.endpoints[0]}"
        self.rate_hz = float(info["rate_hz"])
        self.watchdog = float(info["watchdog_s"])
        self.on_exit = "hold"  # leaving the link holds; the server runs the exit policy

    def _heartbeat(self) -> None:
        period = self.watchdog / HEARTBEATS_PER_TIMEOUT
        beat = codec.dumps(self._signed({}))
        failing = False  # a beat that fails is said once, not at every period
        while not self._beat_stop.wait(period):
            if not self._driving:  # only a driver's silence matters: a watcher says nothing
                continue
            try:
                self._alive_pub.put(beat)
                failing = False
            except Exception as exc:
                if not failing and not self._closed:
                    log.warning("arm '%s': a heartbeat could not be sent (%s: %s); not "
                                "raised: the next calls fail if the link is gone, and the "
                                "server's watchdog holds the arm", self.name,
                                type(exc).__name__, exc)
                failing = True

    def _read_states(self) -> None:
        while not self._closed:
            try:
                sample = self._subscriber.recv()
            except Exception as exc:  # the session closed: no more states
                if not self._closed:
                    log.warning("arm '%s': the state subscription ended (%s: %s): no more "
                                "states; calls that need one fail with the link lost",
                                self.name, type(exc).__name__, exc)
                return
            try:  # a state that is too big or not one is dropped (counted), never read
                state = door.state(door.read(sample.payload, limit=door.MAX_REPLY), self.dof)
            except door.DroppedMessage:
                self.dropped_states += 1
                continue
            if self._latest is not None and state["seq"] < self._latest["seq"]:
                self._fresh_seq = 0  # the server started again: its numbers start again
            self._latest, self._latest_at = state, time.monotonic()
            self._state_event.set()
            callback = self._on_tick
            if callback is not None:
                callback(_tick_of(ServedState.from_message(state, self._latest_at)))

    # ------------------------------------------------------------------ calls
    def _signed(self, body: dict[str, object]) -> dict[str, object]:
        """``body`` with this client's label and token (the token is the lease: the server
        alone gets it; ``client`` is what older servers read)."""
        return dict(body, client=self.client_id, lease=self._token)

    def _call(self, method: str, *args: object, _timeout: float | None = None,
              _raise: bool = True, **kwargs: object) -> object:
        """The server's answer to ``method(*args, **kwargs)``, decoded (``object``: the
        caller narrows it, see :mod:`armctl.remote.replies`); its error raised, or returned
        when not ``_raise``."""
        return self._query(method, args, kwargs, _timeout, _raise)

    def _query(self, method: str, args: Sequence[object], kwargs: Mapping[str, object],
               timeout: float | None = None, raise_: bool = True) -> object:
        """:meth:`_call` with the arguments as given (a caller's forwarded keywords)."""
        if self._closed:
            raise RemoteError("this remote arm is closed")
        body = codec.dumps(self._signed({"args": list(args), "kwargs": dict(kwargs)}))
        timeout = self.timeout if timeout is None else timeout
        answers = _get(self._session, keys.command(self.name, method), body, timeout)
        if not answers:
            error = LinkLostError(
                f"arm '{self.name}' at {', '.join(self.endpoints)} did not answer `{method}` "
                f"within {timeout:g} s: the server stopped or the link is down")
            if raise_:
                raise error
            return error
        try:
            return codec.unwrap(answers[0])
        except BaseException as exc:
            if raise_:
                raise
            return exc

    def _start(self, method: str, read: Callable[[object], T],
               on_note: Callable[[object], None] | None = None, **kwargs: object
               ) -> RemoteMoveHandle[T]:
        """Start a move (or a job) on the server; ``read`` narrows its result."""
        self._driving = True
        move_id = replies.started(self._query(method, (), kwargs), f"`{method}`")
        return RemoteMoveHandle(self, move_id, read, on_note)

    def _motion(self, method: str, wait: bool, on_note: Callable[[object], None] | None = None,
                **kwargs: object) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """A move that ends in the server's MotionStats: waited for, or its handle."""
        handle = self._start(method, replies.motion_stats, on_note, **kwargs)
        return handle.wait() if wait else handle

    def _plan(self, method: str, **kwargs: object) -> RemotePlan:
        return RemotePlan.from_reply(self.name, replies.plan(self._query(method, (), kwargs),
                                                             f"`{method}`"))

    def last_state(self, max_age: float | None = None) -> ServedState:
        """The latest state the server published (waits up to ``timeout`` s for a fresh
        one: no older than ``max_age`` s, default two watchdog times, and none from before
        the end of a move this client waited for); its ``age`` says how old it is (s since
        it arrived here)."""
        max_age = 2.0 * max(self.watchdog, 1.0 / self.rate_hz) if max_age is None else max_age
        deadline = time.monotonic() + self.timeout
        while self._latest is None or time.monotonic() - self._latest_at > max_age \
                or self._latest["seq"] < self._fresh_seq:  # no state from before a move's end
            if time.monotonic() >= deadline:
                raise LinkLostError(f"no state from arm '{self.name}' for {self.timeout:g} s: "
                                    "the server stopped or the link is down")
            self._state_event.clear()
            self._state_event.wait(0.05)
        return ServedState.from_message(self._latest, received=self._latest_at)

    def _state_after(self, seq: int | None) -> None:
        """A move ended when the server's state number was ``seq`` (None from a server
        that does not say): the states read from now on are the ones after it (torque,
        goal and health as the move left them)."""
        if seq is not None:
            self._fresh_seq = max(self._fresh_seq, seq + 1)

    def list_arms(self) -> list[replies.ServedInfo]:
        """Every arm this client's session sees (see :func:`list_arms`)."""
        return list_arms(self.endpoints, timeout=self.timeout, session=self._session)

    # ------------------------------------------------------------------ the Arm's API
    @property
    def dof(self) -> int:
        return len(self.names)

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def simulated(self) -> bool:
        """Whether the server drives its simulator."""
        return self._simulated

    @property
    def scene(self) -> RemoteScene:
        """The served arm's obstacles (see :class:`RemoteScene`)."""
        return RemoteScene(self)

    @property
    def on_tick(self) -> Callable[[TickResult], None] | None:
        """Called with a TickResult (goal, present) for every state the server publishes
        (its control loop's rate, the newest first when the link lags), on this client's
        state thread: keep it short."""
        return self._on_tick

    @on_tick.setter
    def on_tick(self, callback: Callable[[TickResult], None] | None) -> None:
        self._on_tick = callback

    @property
    def moving(self) -> bool:
        return bool(self.last_state().moving)

    @property
    def torque_enabled(self) -> bool:
        return bool(self.last_state().torque)

    def joints(self) -> np.ndarray:
        """Present joint values (rad, m): the served arm's control loop reads them every
        period, and this is its latest read (at most two periods old)."""
        return replies.array(self._call("joints"), "`joints`")

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tool pose (4x4, world frame) at joints ``q`` (computed here)."""
        return self.chain.fk(np.asarray(q, dtype=float))

    def pose(self) -> np.ndarray:
        """Present tool pose (4x4, m, world frame), from the control loop's latest read."""
        return replies.array(self._call("pose"), "`pose`")

    def state(self) -> ArmState:
        """An :class:`~armctl.arm.ArmState` read on the server now."""
        from armctl.arm import ArmState

        return replies.instance(self._call("state"), ArmState, "`state`")

    def read_gripper(self) -> float | None:
        """The served gripper's present position (its joint unit, rad or m), read on the
        server now; None when the arm has no gripper."""
        value = self._call("read_gripper")
        return None if value is None else replies.number(value, "`read_gripper`")

    def pose_at_goal(self) -> np.ndarray:
        """Tool pose (world) of the goal the server holds now."""
        return replies.array(self._call("pose_at_goal"), "`pose_at_goal`")

    def snap_to_ticks(self, q: np.ndarray, Tw: np.ndarray, *, rotation: bool = False
                      ) -> np.ndarray:
        """As :meth:`armctl.arm.Arm.snap_to_ticks`, on the server (it knows the servos' grid)."""
        return replies.array(self._call("snap_to_ticks", q=np.asarray(q, dtype=float),
                                        Tw=np.asarray(Tw, dtype=float), rotation=bool(rotation)),
                             "`snap_to_ticks`")

    # ------------------------------------------------------------------ planning, on the server
    def plan_move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                         duration: float | None = None, *, profile: str = "minjerk"
                         ) -> RemotePlan:
        """The checked plan of :meth:`move_joints`, made and kept on the server."""
        return self._plan("plan_move_joints", q=np.asarray(q, dtype=float), speed=speed,
                          duration=duration, profile=profile)

    def plan_go(self, name: str, speed: float | None = None) -> RemotePlan:
        return self._plan("plan_go", name=name, speed=speed)

    def plan_move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                     pitch: float | None = None, axis: Sequence[float] | None = None,
                     frame: str = "base", path: str = "joint",
                     speed: float | None = None) -> RemotePlan:
        return self._plan("plan_move_to", position=np.asarray(position, dtype=float),
                          rpy=None if rpy is None else np.asarray(rpy, dtype=float),
                          pitch=pitch, axis=None if axis is None else np.asarray(axis, float),
                          frame=frame, path=path, speed=speed)

    def plan_move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                         pitch: ArrayLike | None = None, frame: str = "base",
                         speed: float | None = None) -> RemotePlan:
        return self._plan("plan_move_spline", positions=_array(positions), rpys=_array(rpys),
                          pitch=_array(pitch), frame=frame, speed=speed)

    def plan_move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                           drpy: Sequence[float] | None = None, *, frame: str = "base",
                           path: str = "line", speed: float | None = None) -> RemotePlan:
        return self._plan("plan_move_relative", dxyz=np.asarray(dxyz, dtype=float),
                          drpy=None if drpy is None else np.asarray(drpy, dtype=float),
                          frame=frame, path=path, speed=speed)

    def plan_sequence(self, sequence: SequenceSource, *, speed: float | None = None
                      ) -> RemotePlan:
        """A keyframe sequence file (a path here), checked here as a file and planned on
        the server (its text travels)."""
        from armctl.teach_files import load_sequence

        text = _file_text(sequence, "sequence",
                          lambda p: load_sequence(p, dof=self.dof, joint_types=self.types))
        return self._plan("plan_sequence", sequence=text, speed=speed)

    def plan_play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
                  approach_speed: float = 0.25) -> RemotePlan:
        """A recording file (a path here), checked here as a file and planned on the
        server (its text travels, up to 1 MiB: about two minutes at 50 Hz)."""
        from armctl.teach_files import load_recording

        text = _file_text(recording, "recording", load_recording)
        return self._plan("plan_play", recording=text, speed=speed, on_limit=on_limit,
                          approach_speed=approach_speed)

    def plan_follow(self, leader: ArmLike, *, duration: float | None = None,
                    approach_speed: float = 0.25, mapping: str = "auto") -> RemotePlan:
        """Check a :meth:`follow` session and plan its approach on the server."""
        from armctl.remote.follow import plan_follow_remote

        return plan_follow_remote(self, leader, duration=duration,
                                  approach_speed=approach_speed, mapping=mapping)[0]

    def plan_gripper(self, fraction: float | None = None, *, width: float | None = None,
                     speed: float | None = None) -> RemotePlan:
        return self._plan("plan_gripper", fraction=fraction, width=width, speed=speed)

    @overload
    def execute(self, plan: PlanLike, wait: Literal[True] = ..., *,
                on_step: Callable[[str], None] | None = ...) -> MotionStats: ...

    @overload
    def execute(self, plan: PlanLike, wait: Literal[False], *,
                on_step: Callable[[str], None] | None = ...) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def execute(self, plan: PlanLike, wait: bool = ..., *,
                on_step: Callable[[str], None] | None = ...
                ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def execute(self, plan: PlanLike, wait: bool = True, *,
                on_step: Callable[[str], None] | None = None
                ) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """Run a plan this client made on this server: the server runs its own copy if it
        is still valid (it starts at the goal held now, it keeps clear of the scene as it is
        now; else it refuses: plan again). ``on_step(note)`` here after each step."""
        if not isinstance(plan, RemotePlan) or plan.arm != self.name:
            raise ArgumentError(f"execute takes a plan made by this served arm's plan_* "
                                f"(arm '{self.name}'), got {type(plan).__name__}", key="plan")
        return self._motion("execute", wait, on_note=None if on_step is None else
                            (lambda note: on_step(str(note))), plan=plan.plan_id)

    def solve(self, target: IKTargetLike, seed: np.ndarray | None = None) -> np.ndarray:
        """IK within the soft limits (computed here, seeded at ``seed`` or the present
        goal); UnreachableError if none."""
        if seed is None:
            st = self.last_state()
            seed = st.goal if st.goal is not None else st.joints
        return solve_within_limits(self.ik_chain, target,
                                   np.clip(seed, self.soft_lower, self.soft_upper))

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: Literal[True] = ..., *,
                    profile: str = ...) -> MotionStats: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., *, wait: Literal[False],
                    profile: str = ...) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: bool = ..., *,
                    profile: str = ...) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                    duration: float | None = None, wait: bool = True, *,
                    profile: str = "minjerk") -> MotionStats | RemoteMoveHandle[MotionStats]:
        """As :meth:`armctl.arm.Arm.move_joints`, on the server."""
        return self._motion("move_joints", wait, q=np.asarray(q, dtype=float), speed=speed,
                            duration=duration, profile=profile)

    @overload
    def go(self, name: str, speed: float | None = ..., wait: Literal[True] = ...
           ) -> MotionStats: ...

    @overload
    def go(self, name: str, speed: float | None = ..., *, wait: Literal[False]
           ) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def go(self, name: str, speed: float | None = ..., wait: bool = ...
           ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def go(self, name: str, speed: float | None = None, wait: bool = True
           ) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """Move to the named pose ``name`` of the config (``home``, ``park``, ...)."""
        return self._motion("go", wait, name=name, speed=speed)

    @overload
    def home(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def home(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def home(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def home(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | RemoteMoveHandle[MotionStats]:
        return self._motion("home", wait, speed=speed)

    @overload
    def park(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def park(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def park(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def park(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | RemoteMoveHandle[MotionStats]:
        return self._motion("park", wait, speed=speed)

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[False]) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: bool = ...) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                pitch: float | None = None, axis: Sequence[float] | None = None,
                frame: str = "base", path: str = "joint", speed: float | None = None,
                wait: bool = True) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """As :meth:`armctl.arm.Arm.move_to`, on the server."""
        return self._motion("move_to", wait, position=np.asarray(position, dtype=float),
                            rpy=None if rpy is None else np.asarray(rpy, dtype=float),
                            pitch=pitch, axis=None if axis is None else np.asarray(axis, float),
                            frame=frame, path=path, speed=speed)

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[False]) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: bool = ...) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                      drpy: Sequence[float] | None = None, *, frame: str = "base",
                      path: str = "line", speed: float | None = None,
                      wait: bool = True) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """As :meth:`armctl.arm.Arm.move_relative`, on the server."""
        return self._motion("move_relative", wait, dxyz=np.asarray(dxyz, dtype=float),
                            drpy=None if drpy is None else np.asarray(drpy, dtype=float),
                            frame=frame, path=path, speed=speed)

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[False]
                    ) -> RemoteMoveHandle[MotionStats]: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: bool = ...
                    ) -> MotionStats | RemoteMoveHandle[MotionStats]: ...

    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                    pitch: ArrayLike | None = None, frame: str = "base",
                    speed: float | None = None, wait: bool = True
                    ) -> MotionStats | RemoteMoveHandle[MotionStats]:
        """As :meth:`armctl.arm.Arm.move_spline`, on the server."""
        return self._motion("move_spline", wait, positions=_array(positions), rpys=_array(rpys),
                            pitch=_array(pitch), frame=frame, speed=speed)

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[True] = ..., speed: float | None = ...) -> float: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[False], speed: float | None = ...
                ) -> RemoteMoveHandle[float | None]: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: bool = ..., speed: float | None = ...
                ) -> float | RemoteMoveHandle[float | None]: ...

    def gripper(self, fraction: float | None = None, *, width: float | None = None,
                wait: bool = True, speed: float | None = None
                ) -> float | RemoteMoveHandle[float | None]:
        """As :meth:`armctl.arm.Arm.gripper`, on the server."""
        # wait=True: the goal width (m) the server's gripper ended at
        handle = self._start("gripper", replies.goal, fraction=fraction, width=width,
                             speed=speed)
        return ended_at(handle.wait()) if wait else handle

    def stop(self) -> None:
        """Hold where the arm is, now (any client may stop an arm)."""
        self._call("stop")

    def torque(self, on: bool, *, force: bool = False) -> None:
        """As :meth:`armctl.arm.Arm.torque`, on the server."""
        self._driving = True
        self._call("torque", bool(on), force=bool(force))

    def recover(self) -> dict[int, str]:
        """As :meth:`armctl.arm.Arm.recover`, on the server."""
        self._driving = True
        return replies.recovered(self._call("recover"))

    def is_raised(self, q: np.ndarray | None = None) -> bool:
        """Whether torque off would let the arm fall (see :meth:`armctl.arm.Arm.is_raised`)."""
        return is_raised(self.cfg, self.fk, self.joints() if q is None else q)

    def _publish_target(self, body: dict[str, object], what: str) -> TickResult:
        """Check the target as the server will (a refusal here is an ArgumentError naming
        ``what``), then send it."""
        if self._closed:
            raise RemoteError("this remote arm is closed")
        try:
            target = door.target(body, self.names)
        except door.DroppedMessage as exc:
            raise ArgumentError(f"{what}: {exc}") from None
        self._stream_seq += 1
        self._driving = True
        self._target_pub.put(codec.dumps(self._signed(dict(target.wire(),
                                                           seq=self._stream_seq))))
        return self._stream_result()

    def _stream_result(self) -> TickResult:
        st = self.last_state()
        err = st.stream_errors.get(self.client_id)
        n = None if err is None else err.get("n")
        if err is not None and n != self._raised_stream_error:
            self._raised_stream_error = n if isinstance(n, int) else None  # raised once
            raise codec.error_from_wire(err)
        return _tick_of(st, refused=st.notes.get(self.client_id))

    def stream_goal(self, q: Sequence[float] | np.ndarray, *, speed: float = 1.0,
                    gripper: float | None = None) -> TickResult:
        """Send joints ``q`` as the streaming target (the latest one wins): the server
        streams it through the Arm's safety chain every control tick while this client
        is alive; ``gripper`` (its joint unit, rad or m) heads there in the same cycles,
        as :meth:`armctl.arm.Arm.stream_goal`'s. Returns a TickResult from the latest
        published state (``refused``: why the server did not take the target, e.g.
        another client drives)."""
        body: dict[str, object] = {"joints": q, "speed": speed}
        if gripper is not None:
            body["gripper"] = gripper
        return self._publish_target(body, "stream_goal")

    def stream_pose(self, position: Sequence[float], *, pitch: float | None = None,
                    pose: np.ndarray | None = None, speed: float = 1.0) -> TickResult:
        """A Cartesian streaming target: a tool ``position`` (m, world) with an optional
        approach ``pitch`` (rad), or a full 4x4 world ``pose``; the server solves each new
        one once within the soft limits (an unreachable one is refused, said in
        ``refused``, and the arm keeps the last good goal). Not finite, a pitch that is not
        a number or a pose that is no rigid transform: ArgumentError here, nothing sent."""
        if pose is not None:
            return self._publish_target({"pose": pose, "speed": speed}, "stream_pose")
        return self._publish_target({"position": position, "pitch": pitch, "speed": speed},
                                    "stream_pose")

    def follow(self, leader: ArmLike, *, duration: float | None = None,
               stop: threading.Event | None = None, approach_speed: float = 0.25,
               on_status: Callable[[FollowStatus], None] | None = None,
               mapping: str = "auto") -> FollowStatus:
        """This served arm mirrors ``leader`` (a local or remote arm, torque off), as
        :meth:`armctl.arm.Arm.follow`; the targets stream over the link."""
        from armctl.remote.follow import follow_remote

        return follow_remote(self, leader, duration=duration, stop=stop,
                             approach_speed=approach_speed, on_status=on_status,
                             mapping=mapping)

    def record(self, path: str | Path, *, rate_hz: float = 50.0, duration: float | None = None,
               stop: threading.Event | None = None,
               on_sample: Callable[[int, float, np.ndarray], None] | None = None,
               force: bool = False) -> Recording:
        """As :meth:`armctl.arm.Arm.record`: the served arm records (torque off there,
        moved by hand there) and ``path`` is written here. The path is checked before
        torque changes; ``on_sample(k, t, q)`` runs here as samples arrive (a few times a
        second); ``stop`` or Ctrl-C end it, keeping what was recorded. A raised arm with
        torque on is refused there unless ``force=True`` (a hand holds it). Returns the
        Recording."""
        from armctl.teach_files import check_writable, load_recording

        target = check_writable(path)
        note = None if on_sample is None else (lambda n: on_sample(*replies.sample(n)))
        handle = self._start("record", replies.recording, note or (lambda n: None),
                             rate_hz=rate_hz, duration=duration, force=force)
        try:
            while True:
                if stop is not None and stop.is_set() and not handle.cancelled:
                    handle.cancel()
                with contextlib.suppress(MotionTimeoutError):
                    result = handle.wait(WAIT_SLICE)
                    break
        except KeyboardInterrupt:  # Ctrl-C ends a recording: what was recorded is kept
            handle.cancel()
            result = handle.wait()
        target.write_text(result, encoding="utf-8")
        return load_recording(target)

    def play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
             approach_speed: float = 0.25) -> MotionStats:
        """As :meth:`armctl.arm.Arm.play` (a recording file here), planned and run on the
        server; the stats are the whole plan's (the approach included)."""
        plan = self.plan_play(recording, speed, on_limit=on_limit, approach_speed=approach_speed)
        return self.execute(plan)

    def run_sequence(self, sequence: SequenceSource, *, speed: float | None = None,
                     on_step: Callable[[str], None] | None = None) -> list[str]:
        """As :meth:`armctl.arm.Arm.run_sequence` (a sequence file here): every keyframe
        solved and every move checked on the server before the arm moves."""
        said: list[str] = []

        def say(note: str) -> None:
            said.append(note)
            if on_step is not None:
                on_step(note)

        self.execute(self.plan_sequence(sequence, speed=speed), on_step=say)
        return said

    # ------------------------------------------------------------------ leaving
    def run_exit_policy(self, abort: threading.Event | None = None, *,
                        policy: str | None = None) -> str:
        """A client leaves a served arm holding (goal = present); the server runs the
        arm's own exit policy when `armctl serve` stops."""
        self.stop()
        return f"hold (arm '{self.name}' stays served; its exit policy runs when serve stops)"

    def close(self, policy: str | None = None) -> str:
        """Stop driving (the arm holds if this client moved it), stop the heartbeat and
        close the session. Safe to call twice; never raises for a server already gone."""
        if self._closed:
            return "already closed"
        done = f"released arm '{self.name}' (it holds; the server keeps it)"
        try:
            self._call("release", _timeout=min(self.timeout, 1.0))
        except LinkLostError:
            done = f"arm '{self.name}' was already unreachable"
        except Exception as exc:  # leaving must not fail: say what happened
            done = f"release failed: {exc}"
        finally:
            self._closed = True
            self._beat_stop.set()
            atexit.unregister(self._atexit)  # never raises (an unknown callable is no error)
            with best_effort(f"arm '{self.name}': closing the Zenoh session", log,
                             "leaving must not fail; the arm is released already"):
                self._session.close()
        return done

    def __enter__(self) -> RemoteArm:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"<RemoteArm '{self.name}' ({self.cfg.name}) at {', '.join(self.endpoints)}"
                f"{' (SIMULATED)' if self.simulated else ''}>")


def _tick_of(st: ServedState, refused: str | None = None) -> TickResult:
    """A state as the TickResult of the control period it reports (goal, present)."""
    from armctl.motion.executor import TickResult

    goal = st.goal if st.goal is not None else st.joints
    return TickResult(goal=goal, present=st.joints, clamps=[], refused=refused)


def _array(v: ArrayLike | None) -> object:
    """Numbers as a float array (None, and what is no array of numbers, as given: the
    server's planner says what is wrong with it)."""
    if v is None:
        return None
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return v


def connect(endpoint: str | Sequence[str], *, arm: str | None = None,
            timeout: float = DEFAULT_TIMEOUT, zenoh_config: str | Path | None = None,
            scout: bool = False) -> RemoteArm:
    """A :class:`RemoteArm` for the arm served as ``arm`` at ``endpoint``."""
    return RemoteArm(endpoint, arm=arm, timeout=timeout, zenoh_config=zenoh_config,
                     scout=scout)


__all__ = ["DEFAULT_TIMEOUT", "RemoteArm", "RemoteMoveHandle", "RemotePlan", "RemoteScene",
           "ServedState", "connect", "list_arms"]
