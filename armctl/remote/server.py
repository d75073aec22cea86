"""Serve one :class:`~armctl.arm.Arm` on Zenoh (see :mod:`armctl.remote`).

The server owns the arm. A control thread ticks at the arm's loop rate: it asks the
watchdog whether the driving client went silent (then holds the arm), streams the latest
target of the driving client through :meth:`Arm.stream_goal` (the Arm's own soft limits,
rate limiter, step limit and workspace check), and publishes the state. Commands arrive
as queries and run in a small thread pool; a move always runs in the background on the
server (the client waits for it with ``wait`` queries of bounded length), so no query
ever blocks for the length of a move. Only the Arm's public API is used.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armctl.errors import ArmctlError, ConfigError, MotionRefusedError, SafetyError
from armctl.remote import codec, keys
from armctl.remote.link import DEFAULT_ENDPOINT, check_listen, listen_warnings, open_session
from armctl.remote.watchdog import Lease, default_timeout

log = logging.getLogger("armctl.remote")

PROTOCOL_VERSION = 1
READS = ("joints", "pose", "state")
MOVES = ("move_joints", "move_to", "move_relative", "go", "home", "park", "gripper")
DRIVES = ("torque", "recover")
WAIT_SLICE = 0.5  # s: longest a ``wait`` query blocks on the server
HEALTH_PERIOD = 0.25  # s between full state reads (temperatures, loads, voltages, errors)


@dataclass
class _Move:
    """A move started over the link: planned in the pool (the reply does not wait for the
    planning), then run by the Arm in the background."""

    client: str
    handle: Any = None
    error: BaseException | None = None  # the planning refused it
    planned: threading.Event = field(default_factory=threading.Event)
    held: str | None = None  # why the watchdog cancelled it, if it did

    @property
    def done(self) -> bool:
        return self.planned.is_set() and (self.handle is None or self.handle.done)

    def cancel(self) -> None:
        if self.handle is not None:
            self.handle.cancel()


class ArmServer:
    """Serve ``arm`` as ``name`` on ``listen`` (see module doc). ``watchdog``: seconds of
    silence of the driving client before the arm holds (default a few control periods,
    :func:`~armctl.remote.watchdog.default_timeout`). ``start()`` opens the session;
    ``close()`` stops serving (the arm itself stays open: its owner closes it)."""

    def __init__(self, arm: Any, *, name: str | None = None, listen: str = DEFAULT_ENDPOINT,
                 allow_remote: bool = False, watchdog: float | None = None,
                 zenoh_config: str | Path | None = None, scout: bool = False,
                 connect: tuple[str, ...] = ()) -> None:
        self.arm = arm
        self.name = keys.check_name(name or arm.cfg.name)
        self.listen = str(listen)
        self.warnings = check_listen(self.listen, allow_remote=allow_remote)
        self.rate_hz = float(arm.cfg.safety.control_rate_hz)
        self.period = 1.0 / self.rate_hz
        if watchdog is not None and not watchdog > 0:
            raise ConfigError(f"--watchdog must be > 0 s, got {watchdog}")
        self.lease = Lease(watchdog if watchdog is not None else default_timeout(self.rate_hz))
        self._zenoh_config = zenoh_config
        self._scout = scout
        self._connect = tuple(connect)
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._moves: dict[int, _Move] = {}
        self._ids = itertools.count(1)
        self._target: tuple[str, str, Any, float] | None = None  # client, kind, value, speed
        self._target_q: np.ndarray | None = None
        self._notes: dict[str, str] = {}  # client -> why its last target was not taken
        self._stream_errors: dict[str, dict[str, Any]] = {}  # client -> error that stopped it
        self._last_tick: Any = None
        self._ticks = 0
        self._published_ticks = 0
        self._cached: dict[str, Any] = {}
        self._cached_at = -1.0
        self._was_moving = False
        self._seq = 0
        self._session: Any = None
        self._entities: list[Any] = []
        self._thread: threading.Thread | None = None
        self._pool = ThreadPoolExecutor(max_workers=8, thread_name_prefix="armctl-remote")
        self._previous_on_tick: Any = None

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
        self._previous_on_tick = self.arm.on_tick
        self.arm.on_tick = self._on_tick
        self._refresh()
        self._thread = threading.Thread(target=self._loop, name="armctl-remote-loop",
                                        daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving: hold any motion started over the link, close the session."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0 + self.period)
        with self._lock:
            self._target = None
            if self.arm.moving or self._moving_gripper():
                with contextlib.suppress(Exception):
                    self.arm.stop()
        self.arm.on_tick = self._previous_on_tick
        for entity in self._entities:
            with contextlib.suppress(Exception):
                entity.undeclare()
        self._entities = []
        if self._session is not None:
            with contextlib.suppress(Exception):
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
    def _on_tick(self, result: Any) -> None:
        self._last_tick = result
        self._ticks += 1
        if self._previous_on_tick is not None:
            self._previous_on_tick(result)

    def _loop(self) -> None:
        next_t = time.perf_counter()
        last_error = None
        while not self._stop.is_set():
            try:
                message = self.tick()
                self._publisher.put(message)
                last_error = None
            except Exception as exc:  # a bad tick must not end serving: say it (once), go on
                text = f"{type(exc).__name__}: {exc}"
                if text != last_error:
                    log.error("armctl serve %s: control tick failed: %s", self.name, text)
                last_error = text
            next_t += self.period
            now = time.perf_counter()
            if next_t < now - self.period:  # fell behind: do not burst to catch up
                next_t = now
            self._stop.wait(max(0.0, next_t - now))

    def tick(self) -> bytes:
        """One control period: watchdog, streaming target, state. Returns the state message."""
        with self._lock:
            gone = self.lease.expired()
            if gone is not None:
                self._hold_for_watchdog(gone)
            self._stream_step()
            return codec.dumps(self._state_message())

    def _moving_gripper(self) -> bool:
        return any(not m.done for m in self._moves.values())

    def _hold_for_watchdog(self, client: str) -> None:
        running = [m for m in self._moves.values() if m.client == client and not m.done]
        for m in running:
            m.held = self.lease.tripped
        if running or self._target is not None or self.arm.moving:
            with contextlib.suppress(Exception):
                self.arm.stop()
        self._target = None
        self._target_q = None
        self._cached_at = -1.0
        log.warning("armctl serve %s: %s", self.name, self.lease.tripped)

    def _stream_step(self) -> None:
        if self._target is None or self.arm.moving or self._moving_gripper():
            return
        client, kind, value, speed = self._target
        if self.lease.owner != client:
            self._target = None
            return
        if kind == "joints":
            self._target_q = np.asarray(value, dtype=float)
        else:
            try:
                self._target_q = self._solve(kind, value)
            except MotionRefusedError as exc:
                self._notes[client] = str(exc)  # keep streaming toward the last good goal
            else:
                self._notes.pop(client, None)
        if self._target_q is None:
            return
        try:
            self.arm.stream_goal(self._target_q, speed=speed)
        except ArmctlError as exc:  # a fault or a refusal: hold, tell the client, stop streaming
            self._stream_errors[client] = dict(codec.error_to_wire(exc), n=next(self._ids))
            self._target = None
            self._target_q = None
            with contextlib.suppress(Exception):
                self.arm.stop()

    def _solve(self, kind: str, value: Any) -> np.ndarray:
        from armctl.kinematics.ik import IKTarget

        seed = self._target_q
        if kind == "pose":  # a 4x4 world pose (full orientation)
            return self.arm.solve(np.asarray(value, dtype=float).reshape(4, 4), seed=seed)
        position = np.asarray(value["position"], dtype=float).reshape(3)
        target: Any = position
        if value.get("pitch") is not None:
            target = IKTarget(position=position, pitch=float(value["pitch"]))
        return self.arm.solve(target, seed=seed)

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

    def _state_message(self) -> dict[str, Any]:
        moving = self.arm.moving
        now = time.monotonic()
        tick = self._last_tick
        if (self._was_moving and not moving) or now - self._cached_at > HEALTH_PERIOD:
            ticks = self._ticks
            q = self._refresh()  # newer than any tick before it (a hold resets the goal)
            self._published_ticks = ticks
        elif self._ticks != self._published_ticks and tick is not None:
            self._published_ticks = self._ticks
            q = np.asarray(tick.present, dtype=float)
            self._cached["goal"] = np.asarray(tick.goal, dtype=float)
        else:
            q = np.asarray(self.arm.joints(), dtype=float)
        self._was_moving = moving
        goal = self._cached.get("goal")
        self._seq += 1
        return {
            "name": self.name, "seq": self._seq, "time": float(self.arm.clock.now()),
            "stamp": time.time(), "joints": q.tolist(),
            "goal": None if goal is None else goal.tolist(),
            "pose": np.asarray(self.arm.fk(q)).tolist(), "torque": bool(self.arm.torque_enabled),
            "moving": moving, "streaming": self._target is not None,
            "driver": self.lease.owner, "watchdog_s": self.lease.timeout,
            "held": self.lease.tripped, "rate_hz": self.rate_hz,
            "gripper": self._cached.get("gripper"),
            "temperatures": self._cached.get("temperatures", {}),
            "loads": self._cached.get("loads", {}), "voltages": self._cached.get("voltages", {}),
            "errors": self._cached.get("errors", {}),
            "notes": dict(self._notes), "stream_errors": dict(self._stream_errors)}

    def info(self) -> dict[str, Any]:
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
            "driver": self.lease.owner}

    # ------------------------------------------------------------------ the link
    def _on_alive(self, sample: Any) -> None:
        with contextlib.suppress(Exception):
            self.lease.seen(codec.loads(sample.payload.to_bytes()).get("client"))

    def _on_target(self, sample: Any) -> None:
        try:
            msg = codec.loads(sample.payload.to_bytes())
            client = str(msg.get("client") or "")
            kind = "joints" if "joints" in msg else "pose" if "pose" in msg else "position"
            value = msg.get(kind) if kind != "position" else {"position": msg["position"],
                                                              "pitch": msg.get("pitch")}
            speed = float(min(max(float(msg.get("speed", 1.0)), 1e-3), 1.0))
        except Exception as exc:
            log.warning("armctl serve %s: unreadable target: %s", self.name, exc)
            return
        with self._lock:
            try:
                self.lease.claim(client)
            except MotionRefusedError as exc:
                self._notes[client] = str(exc)
                return
            self._stream_errors.pop(client, None)
            if kind == "joints" and np.asarray(value).shape != (len(self.arm.names),):
                self._notes[client] = (f"a joint target needs {len(self.arm.names)} values "
                                       f"({', '.join(self.arm.names)})")
                return
            self._notes.pop(client, None)
            self._target = (client, kind, value, speed)

    def _on_query(self, query: Any) -> None:
        self._pool.submit(self._answer, query)

    def _answer(self, query: Any) -> None:
        try:
            key = str(query.key_expr)
            method = "info" if key == keys.info(self.name) else keys.method_of(key)
            payload = query.payload
            msg = codec.loads(payload.to_bytes() if payload is not None else b"")
            client = str(msg.get("client") or "")
            self.lease.seen(client)
            try:
                body = codec.reply_ok(self._dispatch(method, client, msg.get("args") or [],
                                                     msg.get("kwargs") or {}))
            except BaseException as exc:  # every error goes back to the caller
                body = codec.reply_error(exc)
            query.reply(query.key_expr, body)
        except Exception:
            log.exception("armctl serve: cannot answer a query")
        finally:
            with contextlib.suppress(Exception):
                query.drop()

    def _dispatch(self, method: str, client: str, args: list[Any],
                  kwargs: dict[str, Any]) -> Any:
        arm = self.arm
        if method == "info":
            return self.info()
        if method == "ping":
            return {"driver": self.lease.owner}
        if method in READS:
            with self._lock:
                return getattr(arm, method)()
        if method == "stop":  # any client may stop the arm (the driver keeps its lease)
            with self._lock:
                self._target = None
                self._target_q = None
                arm.stop()
                self._cached_at = -1.0
            return None
        if method == "wait":
            return self._wait(int(kwargs["move"]), float(kwargs.get("timeout", WAIT_SLICE)))
        if method == "release":
            with self._lock:
                was_driver = self.lease.release(client)
                if was_driver and (self._target is not None or arm.moving
                                   or self._moving_gripper()):
                    arm.stop()  # the driver left: nothing it started keeps moving
                    self._cached_at = -1.0
                self._target = None if was_driver else self._target
            return was_driver
        if method == "cancel":
            with self._lock:
                move = self._moves.get(int(kwargs["move"]))
                if move is not None:
                    move.cancel()
            return None
        if method in MOVES or method in DRIVES or method == "claim":
            with self._lock:
                self.lease.claim(client)
                self._stream_errors.pop(client, None)
                if method == "claim":
                    return None
                self._target = None
                self._target_q = None
                if method in DRIVES:
                    out = getattr(arm, method)(*args, **kwargs)
                    self._cached_at = -1.0
                    return out
                move_id = next(self._ids)
                self._moves = {k: m for k, m in self._moves.items() if not m.done
                               or k > move_id - 32}  # finished moves are kept a while
                move = self._moves[move_id] = _Move(client)
            # planning (IK, a line of IK solves) may take a while: the reply does not wait
            self._pool.submit(self._plan, move, method, args, dict(kwargs, wait=False))
            return {"move": move_id}
        raise ConfigError(f"unknown command {method!r} for a served arm")

    def _plan(self, move: _Move, method: str, args: list[Any], kwargs: dict[str, Any]) -> None:
        try:
            # not under the server lock: the control loop keeps publishing and watching
            # (it streams nothing while a move is pending)
            if move.held is None:
                move.handle = getattr(self.arm, method)(*args, **kwargs)
                if move.held is not None:  # the watchdog held the arm while this planned
                    move.handle.cancel()
        except BaseException as exc:  # a refusal: the client's wait raises it
            move.error = exc
        finally:
            move.planned.set()

    def _wait(self, move_id: int, timeout: float) -> dict[str, Any]:
        move = self._moves.get(move_id)
        if move is None:
            raise MotionRefusedError(f"no move {move_id} on this server (finished long ago?)")
        t_end = time.monotonic() + min(max(timeout, 0.0), WAIT_SLICE)
        if not move.planned.wait(max(0.0, t_end - time.monotonic())):
            return {"running": True}
        if move.error is not None:
            raise move.error
        if move.handle is None:  # held by the watchdog before it started
            raise SafetyError(move.held or "the move was held before it started")
        try:
            result = move.handle.wait(max(0.0, t_end - time.monotonic()))
        except TimeoutError:
            return {"running": True}
        finally:
            if move.handle.done:
                self._cached_at = -1.0
        if move.held is not None and getattr(result, "cancelled", False):
            raise SafetyError(move.held)
        return {"done": result}
