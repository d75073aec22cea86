"""A served arm holds against bad and hostile clients: every message is checked at the door,
every query is answered, a refused command leaves nothing behind, Cartesian targets cost the
control tick nothing, the state stays small, and the lease cannot be copied.

One served arm in this process (so the tests can look at what it published and counted), a
raw Zenoh session for the hostile side, `Arm.remote` for the well-behaved one; 127.0.0.1
only, scouting off."""

from __future__ import annotations

import contextlib
import json
import logging
import math
import pickle
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from armctl import Arm, ConfigError, MotionRefusedError
from armctl.remote import ArmServer, codec, keys
from armctl.remote.link import open_session
from armctl.remote.notes import Notes
from armctl.remote.watchdog import Lease
from tests.remote.conftest import ROOT, env, free_endpoint

HOME = np.array([0.0, -1.0, 1.0, 0.8, 0.0])
PAN = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
WAIT = 30.0  # s: a hang guard, never a speed bound
FAR = [1.0, 0.0, 0.1]  # m: out of the so101's reach


def until(what: Callable[[], Any], message: str) -> Any:
    deadline = time.monotonic() + WAIT
    while not (got := what()):
        assert time.monotonic() < deadline, message
        time.sleep(0.01)
    return got


def every_period_told(server: ArmServer, states: list[dict[str, Any]]) -> bool:
    """Whether every control period among ``states`` (published in order) sent its state,
    or had it replaced by a newer one before the network took it, counted in ``stale``
    (under load the publishing thread may lag; the control loop does not wait for it)."""
    ticks = np.array([s["tick"] for s in states])
    unsent = int(np.sum(np.maximum(np.diff(ticks) - 1, 0)))
    return unsent <= server._outbox.stale - states[0]["stale"]


class Recorder:
    """Stands in for the server's state publisher: keeps every message it published."""

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self.states: list[dict[str, Any]] = []

    def put(self, message: bytes) -> None:
        self.states.append(json.loads(message))
        self.publisher.put(message)

    def undeclare(self) -> None:
        self.publisher.undeclare()


@pytest.fixture(scope="module")
def hosted() -> Iterator[tuple[ArmServer, Any]]:
    """An in-process served so101 (watchdog 1 s) and a raw session connected to it."""
    endpoint = free_endpoint()
    with Arm.open("so101", port="sim") as arm:
        server = ArmServer(arm, listen=endpoint, watchdog=1.0).start()
        server._publisher = Recorder(server._publisher)
        raw = open_session(connect=[endpoint])
        try:
            until(lambda: ask(raw, keys.info("so101"), b"{}"), "the raw session never connected")
            yield server, raw
        finally:
            raw.close()
            server.close()


def ask(session: Any, key: str, payload: bytes) -> list[dict[str, Any]]:
    """Every reply to one query (decoded), within a hang guard."""
    return [json.loads(r.ok.payload.to_bytes()) if r.ok is not None else {"zenoh_error": 1}
            for r in session.get(key, payload=payload, timeout=WAIT)]


def put(session: Any, key: str, payload: bytes) -> None:
    """Publish without dropping (Zenoh drops a put on a congested link by default)."""
    import zenoh

    session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)


def remote(server: ArmServer) -> Any:
    return Arm.remote(server.listen, arm="so101", timeout=WAIT)


def drive_to(arm: Any, target: np.ndarray) -> None:
    """Stream ``target`` until the arm is there (the stream is taken)."""
    def there() -> bool:
        res = arm.stream_goal(target)
        time.sleep(1.0 / arm.rate_hz)
        return res.refused is None and bool(np.max(np.abs(res.present - target)) < 0.01)
    until(there, "the well-behaved client's stream was not taken")


# --------------------------------------------------------------------------- 1. the door
def test_a_command_that_cannot_bind_is_refused_and_leaves_no_state(hosted) -> None:
    server, raw = hosted
    for body in ({"client": "evil", "kwargs": [1, 2]},  # the wedge
                 {"client": "evil", "args": {"q": 1}},
                 {"client": "evil", "kwargs": {"bogus": 1}},
                 {"client": "evil", "args": [1, 2, 3, 4, 5, 6]}):
        replies = ask(raw, keys.command("so101", "move_joints"), json.dumps(body).encode())
        assert len(replies) == 1 and "error" in replies[0], (body, replies)
        assert replies[0]["error"]["type"] in ("DroppedMessage", "TypeError")
    assert server.lease.owner is None and not server._planning and not server._busy()
    with remote(server) as arm:  # streaming still works for everyone
        arm.home(speed=1.0)
        drive_to(arm, HOME + 0.05 * PAN)
        assert arm.last_state().driver == arm.client_id
        arm.home(speed=1.0)


def test_the_commands_of_the_whole_interface_are_checked_at_the_door(hosted) -> None:
    """Plans, execute, record, files and the scene (issue 23): each refused before it runs,
    with what is wrong; a file's text may be bigger than a command, nothing else."""
    server, raw = hosted

    def error(method: str, body: dict[str, Any] | bytes) -> dict[str, Any]:
        payload = body if isinstance(body, bytes) else json.dumps(body).encode()
        replies = ask(raw, keys.command("so101", method), payload)
        assert len(replies) == 1 and "error" in replies[0], (method, replies)
        return replies[0]["error"]

    signed = {"client": "evil", "lease": "evil"}
    assert "give no path" in error("record", dict(signed, kwargs={"path": "/tmp/x"}))["message"]
    assert "integer" in error("execute", dict(signed, kwargs={"plan": "1"}))["message"]
    assert "text of a file" in error("plan_sequence",
                                     dict(signed, kwargs={"sequence": 5}))["message"]
    assert "does not cross the link" in error(
        "plan_sequence", dict(signed, kwargs={"sequence": "x", "on_step": "print"}))["message"]
    big = "#" + "x" * (200 * 1024) + "\n"  # 200 KB: a file may be that big, a command not
    assert error("plan_sequence", dict(signed, kwargs={"sequence": big}))["type"] == \
        "ConfigError"  # read as a file (and refused as one)
    assert "limit" in error("plan_go", dict(signed, kwargs={"name": big}))["message"]
    assert "token" in error("scene_clear", {"kwargs": {}})["message"]
    assert error("execute", dict(signed, kwargs={"plan": 10**6}))["type"] == \
        "MotionRefusedError"  # no such plan: nothing ran
    assert server.lease.owner is None and not server._busy()
    assert server.arm.scene.obstacles == ()


def test_a_message_of_another_kind_on_a_command_key_does_not_run_it(hosted) -> None:
    server, raw = hosted
    with remote(server) as arm:
        arm.home(speed=1.0)
        drive_to(arm, HOME)
        target = json.dumps({"client": "x", "joints": HOME.tolist()}).encode()
        replies = ask(raw, keys.command("so101", "stop"), target)  # a target, sent to stop
        assert "has only the fields" in replies[0]["error"]["message"]
        beat = json.dumps({"client": "x", "kwargs": {}}).encode()
        put(raw, keys.alive("so101"), beat)  # a command, sent as a heartbeat
        until(lambda: server._stream is not None, "the stream was stopped")
        assert server._stream.token == arm._token  # the stop did not run


def test_a_refused_move_gives_the_lease_back(hosted) -> None:
    server, _ = hosted
    with remote(server) as arm, remote(server) as other:
        with pytest.raises(Exception, match="unreachable"):
            arm.move_to(FAR)
        assert server.lease.owner is None  # refused: it did not become the driver
        assert other.move_joints(HOME, speed=1.0).settled  # so another client may drive


BAD_TARGETS = [
    b'{"client": "t1", "position": [NaN, 0, 0.1]}',
    b'{"client": "t1", "position": [0.2, 0, 0.1], "pitch": NaN}',
    b'{"client": "t1", "position": [0.2, 0, 0.1], "pitch": "down"}',
    b'{"client": "t1", "joints": ["a", "b", "c", "d", "e"]}',
    b'{"client": "t1", "joints": [0, 0, 0]}',
    b'{"client": "t1", "position": [0.2, 0.0]}',
    b'{"client": "t1", "pose": [1, 0, 0]}',
    b'{"client": "t1", "pose": [[1,0,0,0.2],[0,1,0,0],[0,0,1,0.1],[1,1,1,1]]}',
    b'{"client": "t1", "pose": [[2,0,0,0.2],[0,1,0,0],[0,0,1,0.1],[0,0,0,1]]}',
    b'{"client": "t1", "joints": [0, -1, 1, 0.8, 0], "speed": Infinity}',
    b'{"client": "t1", "joints": {"__nd__": "x"}}',
    b'{"joints": [0, -1, 1, 0.8, 0]}',  # no token
    b'{"client": 5, "joints": [0, -1, 1, 0.8, 0]}',
    b'{"client": "has space", "joints": [0, -1, 1, 0.8, 0]}',
    json.dumps({"client": "x" * 65, "joints": HOME.tolist()}).encode(),
    json.dumps({"client": "x" * 1_000_000, "joints": HOME.tolist()}).encode(),  # over the limit
    b"[" * 5000 + b"]" * 5000,
    b"not json",
    b"\xff\xfe",
    b"[1, 2]",
]


def test_malformed_targets_are_dropped_and_counted_and_control_never_fails(hosted, caplog):
    server, raw = hosted
    caplog.set_level(logging.ERROR, logger="armctl.remote")
    before = server._dropped["target"]
    cycles0 = server._loop_cycles
    for payload in BAD_TARGETS:
        put(raw, keys.target("so101"), payload)
    until(lambda: server._dropped["target"] >= before + len(BAD_TARGETS),
          f"not every bad target was dropped: {server._dropped}")
    until(lambda: server._loop_cycles > cycles0 + 5, "the control loop stopped")
    assert server._dropped["target"] == before + len(BAD_TARGETS)
    assert server._stream is None and server.lease.owner is None  # nothing was taken
    assert not [r for r in caplog.records if "control tick failed" in r.getMessage()]
    states = [s for s in server._publisher.states if s["tick"] > cycles0]
    assert every_period_told(server, states), "a control period passed without a state"
    until(lambda: server._publisher.states[-1]["dropped"]["target"] == server._dropped["target"],
          "the state does not count the dropped targets")


def test_the_client_refuses_a_bad_streaming_target_before_sending_it(hosted) -> None:
    server, _ = hosted
    with remote(server) as arm:
        before = dict(server._dropped)
        p = arm.fk(HOME)[:3, 3]
        with pytest.raises(ConfigError, match="finite"):
            arm.stream_pose([math.nan, 0.0, 0.1])
        with pytest.raises(ConfigError, match=r"pitch \(rad\) must be a finite number"):
            arm.stream_pose(p, pitch=math.nan)  # as move_to refuses it
        with pytest.raises(ConfigError, match="rigid transform"):
            arm.stream_pose(p, pose=np.diag([2.0, 1.0, 1.0, 1.0]))
        with pytest.raises(ConfigError, match="3 numbers"):
            arm.stream_pose([0.2, 0.0])
        with pytest.raises(ConfigError, match="5 values"):
            arm.stream_goal([0.0, 0.0])
        assert server._dropped == before  # nothing bad was sent
        assert server._stream is None


# ------------------------------------------------------------------ 2. every query answered
BAD_QUERIES = [b"not json", b"\x00\x01\x02", b"[1, 2, 3]", b'"text"', b"null", b"42",
               b'{"kwargs": []}', b'{"args": 7}', b'{"client": ["x"]}', b"[" * 10000,
               b'{"kwargs": {"move": "one"}}', b'{"kwargs": {"move": 1, "timeout": NaN}}']


def test_every_query_gets_an_answer_whatever_its_payload(hosted) -> None:
    _, raw = hosted
    rng = np.random.default_rng(26)
    big = rng.integers(0, 256, 10 * 1024 * 1024, dtype=np.uint8).tobytes()  # 10 MB of noise
    methods = ("joints", "wait", "cancel", "move_to", "release")
    cases = [(m, p) for m in methods for p in BAD_QUERIES]
    cases += [("joints", big), ("no_such_method", b"{}"), ("__init__", b"{}")]
    for method, payload in cases:
        replies = ask(raw, keys.command("so101", method), payload)
        assert len(replies) == 1 and ("ok" in replies[0] or "error" in replies[0]), \
            (method, payload[:40], replies)
        if payload[:1] != b"{":
            assert "error" in replies[0], (method, payload[:40], replies)
    replies = ask(raw, keys.info("so101"), big)
    assert len(replies) == 1 and "limit" in replies[0]["error"]["message"]
    assert ask(raw, keys.command("so101", "joints"), b"")[0]["ok"]  # and good ones still are


def test_a_full_pool_answers_busy_at_once(hosted) -> None:
    from armctl.remote import server as server_mod

    server, raw = hosted
    release = threading.Event()
    real = server._dispatch
    server._dispatch = lambda *a: release.wait(WAIT) and real(*a)  # every worker stalls
    try:
        replies: list[Any] = []
        for _ in range(server_mod.MAX_PENDING + 5):
            raw.get(keys.command("so101", "joints"), payload=b"{}", timeout=WAIT,
                    handler=lambda r: replies.append(r))
        until(lambda: len(replies) >= 5, "a query beyond the pool's limit was not answered")
        busy = [json.loads(r.ok.payload.to_bytes()) for r in replies[:5]]
        assert all("busy" in b["error"]["message"] for b in busy)
    finally:
        release.set()
        server._dispatch = real
    until(lambda: server._pending == 0, "the stalled queries never finished")


# --------------------------------------------------------------------------- 3. Cartesian targets
def test_an_unreachable_stream_target_is_searched_once_refused_and_reported(hosted) -> None:
    server, _ = hosted
    calls: list[str] = []
    solve = server._solver._solve

    def counted(target, seed):
        calls.append(threading.current_thread().name)
        return solve(target, seed)

    server._solver._solve = counted
    try:
        with remote(server) as arm:
            arm.home(speed=1.0)
            for _ in range(20):
                res = arm.stream_pose(FAR)
                time.sleep(1.0 / arm.rate_hz)
            st = until(lambda: (s := arm.last_state()).notes.get(arm.client_id) and s,
                       "the refusal never reached the state")
            assert "unreachable" in st.notes[arm.client_id]
            assert res.refused is None or "unreachable" in res.refused
            # nothing waits for the solver (a repeated target handed over again would wait
            # out the rest after the refusal, then be searched: taken, then counted)
            until(lambda: server._solver._job is None, "the solver kept a job waiting")
            time.sleep(0.05)
            assert len(calls) == 1  # one search for the same target, however often it came
            np.testing.assert_allclose(arm.joints(), HOME, atol=0.01)  # the last good goal
            reach = arm.fk(HOME + 0.05 * PAN)[:3, 3]
            until(lambda: np.max(np.abs(arm.stream_pose(reach).present - (HOME + 0.05 * PAN))
                                 ) < 0.01, "a reachable target after it was not streamed")
            assert arm.client_id not in arm.last_state().notes
            arm.home(speed=1.0)
    finally:
        server._solver._solve = solve
    assert set(calls) == {"armctl-remote-ik"}  # never on the control thread


def test_a_late_ik_result_never_replaces_a_newer_target(hosted) -> None:
    from armctl.remote.door import Target
    from armctl.remote.server import _Stream
    from armctl.remote.solver import Job

    server, _ = hosted
    far = HOME + 0.3 * PAN
    with server._lock:  # the control loop waits: this is the stream's bookkeeping alone
        saved = server._stream
        try:
            server._stream = _Stream("tok", Target("joints", HOME), HOME)  # turned to joints
            server._solved(Job("tok", 5, Target("position", np.ones(3)), None), far, None)
            np.testing.assert_array_equal(server._stream.q, HOME)
            cart = Target("position", np.ones(3))
            server._stream = _Stream("tok", cart, None, wanted=9, solved=7)
            server._solved(Job("tok", 6, cart, None), far, None)  # older than the one applied
            assert server._stream.q is None
            server._solved(Job("other", 9, cart, None), far, None)  # not this client's
            assert server._stream.q is None
            server._solved(Job("tok", 9, cart, None), HOME + 0.1 * PAN, None)
            np.testing.assert_allclose(server._stream.q, HOME + 0.1 * PAN)
        finally:
            server._stream = saved


# --------------------------------------------------------------------------- 4. bounded state
def test_the_state_stays_small_whatever_clients_send(hosted) -> None:
    server, raw = hosted
    with remote(server) as arm:
        arm.home(speed=1.0)
        drive_to(arm, HOME)
        before = server._dropped["target"]
        for k in range(1000):  # a thousand ids, every one refused: another client drives
            put(raw, keys.target("so101"), json.dumps({"client": f"id{k:04d}" + "y" * 58,
                                                      "joints": HOME.tolist()}).encode())
        put(raw, keys.target("so101"), json.dumps({"client": "z" * 1_000_000,
                                                  "joints": HOME.tolist()}).encode())
        until(lambda: server._dropped["target"] == before + 1,  # the last one: all were read
              "the refusals never came")
        assert len(server._notes) == 16
        time.sleep(0.2)
        size = max(len(json.dumps(s)) for s in server._publisher.states[-5:])
        assert size < 8000, size  # ~1.2 KB of state, 16 short notes at most (183 KB before)
        assert arm.last_state().driver == arm.client_id  # still driving


def test_notes_are_bounded_and_expire() -> None:
    now = [0.0]
    notes = Notes(limit=3, ttl=5.0, now=lambda: now[0])
    for k in range(10):
        notes.put(f"c{k}", "x" * 10_000)
    assert list(notes.snapshot()) == ["c7", "c8", "c9"]  # the newest few
    assert all(len(v) <= 300 for v in notes.snapshot().values())
    now[0] = 6.0
    assert notes.snapshot() == {} and len(notes) == 0


# --------------------------------------------------------------------------- 5. the lease
def test_a_session_that_copies_everything_public_cannot_drive_or_release(hosted) -> None:
    server, raw = hosted
    seen: list[bytes] = []  # whatever the impersonator can overhear of the driver
    subs = [raw.declare_subscriber(k, lambda s: seen.append(s.payload.to_bytes()))
            for k in (keys.target("so101"), keys.alive("so101"))]
    try:
        with remote(server) as arm:
            arm.home(speed=1.0)
            drive_to(arm, HOME)
            label = arm.last_state().driver
            info = ask(raw, keys.info("so101"), b"{}")[0]["ok"]
            assert label == arm.client_id == info["driver"]
            stolen = {"client": label, "lease": label}
            for body in ({"client": label}, {"lease": label}, stolen):
                put(raw, keys.target("so101"),
                        json.dumps(dict(body, joints=(HOME + 0.3 * PAN).tolist())).encode())
                put(raw, keys.alive("so101"), json.dumps(body).encode())
                released = ask(raw, keys.command("so101", "release"), json.dumps(body).encode())
                assert released[0]["ok"] is False
                moved = ask(raw, keys.command("so101", "move_joints"), json.dumps(
                    dict(body, kwargs={"q": (HOME + 0.3 * PAN).tolist()})).encode())
                assert "another client" in moved[0]["error"]["message"]
            time.sleep(0.3)
            st = arm.last_state()
            assert st.driver == arm.client_id  # the real client still drives
            np.testing.assert_allclose(st.joints, HOME, atol=0.01)  # the fake target was not
            assert arm._token not in json.dumps(server._publisher.states[-1])
            assert all(arm._token.encode() not in m for m in seen)  # never overheard
    finally:
        for s in subs:
            s.undeclare()


def test_an_old_client_s_form_still_drives_and_its_id_is_not_shown(hosted) -> None:
    server, raw = hosted
    body = {"client": "old-client-7f3a"}  # the form clients sent before the lease token
    replies = ask(raw, keys.command("so101", "claim"), json.dumps(body).encode())
    assert "ok" in replies[0]
    state = until(lambda: server._publisher.states[-1]["driver"] and
                  server._publisher.states[-1], "the old client never drove")
    assert state["driver"] != "old-client-7f3a" and "old-client" not in json.dumps(state)
    assert ask(raw, keys.command("so101", "release"), json.dumps(body).encode())[0]["ok"]
    assert server.lease.owner is None


def test_lease_messages_name_the_label_not_the_token() -> None:
    now = [0.0]
    lease = Lease(0.1, now=lambda: now[0], label=lambda t: "label-" + t[:2])
    assert lease.claim("secret-a") is True and lease.owner_label == "label-se"
    with pytest.raises(MotionRefusedError) as info:
        lease.claim("other")
    assert "secret-a" not in str(info.value) and "label-se" in str(info.value)
    now[0] = 0.2
    assert lease.expired() == "secret-a" and "secret-a" not in lease.tripped
    assert lease.claim("b") and lease.deadline() == pytest.approx(0.3)
    lease.give_back("b", "before")
    assert lease.owner is None and lease.tripped == "before"


# ------------------------------------------------------------------ 6. timeouts, age, watchdog
def test_a_state_says_how_old_it_is(hosted) -> None:
    server, _ = hosted
    with remote(server) as arm:
        st = arm.last_state()
        assert 0.0 <= st.age < WAIT
        time.sleep(0.05)
        assert st.age >= 0.05  # it ages as it is kept


def test_the_watchdog_holds_between_ticks_at_its_time(hosted) -> None:
    server, _ = hosted
    with remote(server) as arm:
        arm.home(speed=1.0)
        arm._beat_stop.set()  # this client goes silent: no heartbeat, no target
        arm._beat.join()
        deadline = server.lease.deadline()
        assert deadline < float("inf")
        # the loop wakes when the silence passes the watchdog time, not at the next tick
        later_tick = deadline + 10 * server.period
        assert server._wake_at(later_tick) == pytest.approx(deadline, abs=1e-3)
        assert server.watch() is None  # before the deadline: nothing to do between ticks
        until(lambda: time.monotonic() > deadline + 0.01, "time stood still")
        with server._lock:  # the moment it wakes: watch() alone holds and says so
            if server.lease.owner is not None:
                message = json.loads(server.watch())
                assert "watchdog" in message["held"] and message["driver"] is None
        assert server.lease.owner is None and "watchdog" in server.lease.tripped
        assert server._wake_at(later_tick) == later_tick  # nobody drives: ticks only


def test_timeouts_count_the_connection_set_up(monkeypatch) -> None:
    """A login the server refuses raises within ``timeout`` in all, the session's opening
    included (on a fake clock: the opening takes 0.8 of the 1.0 s)."""
    from armctl.remote import client
    from armctl.remote.errors import LinkLostError

    t = [100.0]

    class Clock:
        @staticmethod
        def monotonic() -> float:
            return t[0]

        @staticmethod
        def sleep(dt: float) -> None:
            t[0] += dt

    class Silent:
        def get(self, key, payload, timeout):
            t[0] += timeout
            return []

        def close(self) -> None:
            pass

    def slow_open(**kw):
        t[0] += 0.8
        return Silent()

    monkeypatch.setattr(client, "time", Clock)
    monkeypatch.setattr(client, "open_session", slow_open)
    with pytest.raises(LinkLostError, match="within 1 s"):
        client.RemoteArm("tcp/127.0.0.1:9", arm="so101", timeout=1.0)
    assert t[0] - 100.0 <= 1.0 + 0.011  # the deadline, plus at most one 10 ms poll
    t[0] = 100.0
    assert client.list_arms("tcp/127.0.0.1:9", timeout=1.0) == []
    assert t[0] - 100.0 <= 1.0 + 0.011


def test_the_door_checks_the_size_before_reading() -> None:
    from armctl.remote import door

    with pytest.raises(door.DroppedMessage, match="limit"):
        door.read(b"x" * (door.MAX_MESSAGE + 1))
    assert door.read(codec.dumps({"q": np.arange(3.0)}))["q"].tolist() == [0.0, 1.0, 2.0]


# --------------------------------------------------------------------------- 8. load
class Stalled:
    """A state publisher whose network hangs (Zenoh's fan-out to many slow peers) until
    ``go`` is set."""

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self.go = threading.Event()
        self.waiting = threading.Event()

    def put(self, message: bytes) -> None:
        self.waiting.set()
        self.go.wait(WAIT)
        self.publisher.put(message)

    def undeclare(self) -> None:
        self.publisher.undeclare()


def test_a_stalled_network_never_stops_the_control_tick(hosted) -> None:
    """While a state's send hangs, the control loop goes on ticking (and watching); the
    states that could not go out are dropped for the newest one and counted, never queued;
    once the network is back, the newest state goes out."""
    server, _ = hosted
    recorder = server._publisher
    stalled = Stalled(recorder)
    server._publisher = stalled
    try:
        until(stalled.waiting.is_set, "no state was sent")
        cycles0, stale0 = server._loop_cycles, server._outbox.stale
        until(lambda: server._loop_cycles >= cycles0 + 10, "the control tick waited on the network")
        assert server._outbox.stale - stale0 >= 8  # each tick's state replaced the one before
        assert server._outbox._slot is not None  # one state waits: the newest, not a queue
    finally:
        stalled.go.set()
        server._publisher = recorder
    until(lambda: recorder.states and recorder.states[-1]["tick"] >= cycles0 + 10,
          "the newest state never went out")
    assert recorder.states[-1]["stale"] >= server._outbox.stale - 2  # the state tells


def test_the_outbox_keeps_only_the_newest_state() -> None:
    from armctl.remote.outbox import Outbox

    sent: list[bytes] = []
    go, busy = threading.Event(), threading.Event()

    def send(message: bytes) -> None:
        busy.set()
        go.wait(WAIT)
        sent.append(message)

    box = Outbox(send, encode=lambda state: json.dumps(state).encode())
    try:
        box.offer({"n": 0})
        until(busy.is_set, "the first state was not taken")
        for n in range(1, 101):  # never blocks: the control thread goes on
            box.offer({"n": n})
        assert box.stale == 99 and box.offered == 101
        go.set()
        until(lambda: len(sent) == 2, "the newest state was not sent")
        assert [json.loads(m)["n"] for m in sent] == [0, 100]
    finally:
        go.set()
        box.close()
    assert not box._thread.is_alive()


# --------------------------------------------------------------------------- 7. fuzz
JUNK = [json.dumps(v) for v in (  # as JSON text: each use parses a fresh copy
    math.nan, math.inf, -math.inf, 1e308, -0.0, 10**30, "text", "", [], {}, [[[]]], None, True,
    False, "x" * 70, {"__nd__": "q"}, {"__nd__": [[1], 2]}, {"__dc__": "os.system"},
    {"__dc__": "MotionStats", "x": 1}, list(range(200)), [math.nan] * 5, ["a"] * 5, [0.1] * 4,
    [[0.0] * 4] * 4)]


def _junk(rng: np.random.Generator) -> Any:
    return json.loads(JUNK[int(rng.integers(len(JUNK)))])


def _templates(token: str) -> dict[str, list[dict[str, Any]]]:
    signed = {"client": token, "lease": token}
    return {
        "target": [dict(signed, joints=HOME.tolist(), speed=0.5),
                   dict(signed, position=[0.2, 0.0, 0.1], pitch=1.0),
                   dict(signed, pose=np.eye(4).tolist())],
        "alive": [dict(signed)],
        "query": [dict(signed, args=[], kwargs={}),
                  dict(signed, args=[HOME.tolist()], kwargs={"speed": 0.5}),
                  dict(signed, kwargs={"move": 1, "timeout": 0.1}),
                  # the commands of one Arm interface (issue 23): plans, files, scene, record
                  dict(signed, kwargs={"plan": 1}),
                  dict(signed, kwargs={"sequence": '[[keyframe]]\npose = "home"\n'}),
                  dict(signed, kwargs={"recording": '{"format": "armctl-recording"}\n'}),
                  dict(signed, kwargs={"rate_hz": 20.0, "duration": 0.1}),
                  dict(signed, kwargs={"name": "box", "size": [0.1, 0.1, 0.1],
                                       "center": [0.3, 0.0, 0.1]}),
                  dict(signed, kwargs={"positions": [[0.2, 0.0, 0.1]], "pitch": 1.0})],
    }


def _mutate(rng: np.random.Generator, msg: dict[str, Any]) -> bytes:
    msg = json.loads(json.dumps(msg))
    for _ in range(int(rng.integers(1, 4))):
        key = str(rng.choice([*msg, "kwargs", "args", "speed", "pitch", "extra"]))
        roll = rng.random()
        if roll < 0.2 and key in msg:
            del msg[key]
        elif roll < 0.5 and isinstance(msg.get(key), list) and msg[key]:
            msg[key][int(rng.integers(len(msg[key])))] = _junk(rng)
        elif roll < 0.6 and isinstance(msg.get("kwargs"), dict):
            msg["kwargs"][str(rng.choice(["q", "move", "timeout", "speed", "bogus", "plan",
                                          "sequence", "recording", "path", "on_step",
                                          "seen"]))] = _junk(rng)
        else:
            msg[key] = _junk(rng)
    return json.dumps(msg).encode()


def _noise(rng: np.random.Generator, limit: int) -> bytes:
    roll = rng.random()
    if roll < 0.3:
        return rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
    if roll < 0.5:
        return json.dumps(_junk(rng)).encode()  # JSON, no object
    if roll < 0.6:
        depth = int(rng.integers(100, 20000))
        return b'{"a":' + b"[" * depth + b"]" * depth + b"}"
    if roll < 0.62:
        return b'{"client": "' + b"z" * (limit + int(rng.integers(1, 100_000))) + b'"}'
    return b'{"client": "' + rng.integers(0x21, 0x7f, 8, dtype=np.uint8).tobytes() + b'", '


def _malformed(server: ArmServer, rng: np.random.Generator, kind: str, method: str,
               token: str) -> bytes:
    """A message of ``kind`` the door refuses (for a query: the call cannot run either)."""
    from armctl.remote import door

    while True:
        payload = _noise(rng, door.MAX_MESSAGE) if rng.random() < 0.4 else \
            _mutate(rng, _templates(token)[kind][int(rng.integers(len(_templates(token)[kind])))])
        try:
            msg = door.read(payload)
            if kind == "query":
                server.check_call(method, *door.call(msg)[1:])
            elif kind == "target":
                door.token(msg, required=True)
                door.target(msg, server.arm.names)
            else:
                door.token(door.fields(msg, door.SIGNED, "a heartbeat"), required=True)
        except (door.DroppedMessage, TypeError):
            return payload


def _fuzz(server: ArmServer, state: dict[str, Any], n: int, seed: int,
          dof: int) -> list[tuple[str, str, bytes]]:
    """``n`` malformed messages (kind, key, payload), seeded: queries to every command (and
    unknown ones), targets, heartbeats, and states (what a client's door must drop: each
    one is checked to be dropped or readable here)."""
    from armctl.remote import ServedState, door

    rng = np.random.default_rng(seed)
    methods = [*sorted(server._signatures), "nope", "__class__"]
    out = []
    for k in range(n):
        kind = str(rng.choice(["query", "query", "target", "alive", "state"]))
        method = str(rng.choice(methods))
        if kind == "state":
            payload = _noise(rng, 100_000) if rng.random() < 0.5 else _mutate(rng, state)
            with contextlib.suppress(door.DroppedMessage):  # dropped, or it reads
                ServedState.from_message(door.state(door.read(payload, limit=door.MAX_REPLY),
                                                    dof))
            key = keys.state("so101")
        elif kind == "query":
            key = keys.info("so101") if method == "info" else keys.command("so101", method)
            payload = _malformed(server, rng, "query", method, f"fuzz{k}")
        else:
            key = getattr(keys, kind)("so101")
            payload = _malformed(server, rng, kind, method, f"fuzz{k}")
        out.append((kind, key, payload))
    return out


SENDER = """
import json, pickle, sys, time
import zenoh
from armctl.remote.link import open_session
with open(sys.argv[2], "rb") as f:
    messages = pickle.load(f)
session = open_session(connect=[sys.argv[1]])
deadline = time.monotonic() + 30.0
while not [r for r in session.get("armctl/so101/info", timeout=1.0) if r.ok is not None]:
    assert time.monotonic() < deadline, "no server"
print("connected", flush=True)
sys.stdin.readline()  # the test says go
block = zenoh.CongestionControl.BLOCK
replies = []
t0 = time.monotonic()
for kind, key, payload in messages:
    if kind == "query":
        replies.append([])
        session.get(key, payload=payload, timeout=30.0, handler=replies[-1].append)
    else:
        session.put(key, payload, congestion_control=block)
session.put("armctl/so101/alive", b"x", congestion_control=block)  # the last one
while not all(replies) and time.monotonic() < deadline + 60.0:
    time.sleep(0.01)
answers = [json.loads(r[0].ok.payload.to_bytes()) if len(r) == 1 and r[0].ok is not None
           else {} for r in replies]
print(json.dumps({"queries": len(replies), "one_reply": sum(len(r) == 1 for r in replies),
                  "errors": sum("error" in a for a in answers),
                  "took": time.monotonic() - t0}), flush=True)
session.close()
"""


@pytest.mark.slow
def test_a_fuzz_on_every_key_never_stops_control_or_the_driver(hosted, caplog,
                                                               tmp_path) -> None:
    """2,000 malformed messages (seeded) on every key while a normal client streams: every
    query is answered, every state is published (no control period without one, counted in
    the server's own ticks), the stream goes on, no joint passes its soft limits."""
    server, _ = hosted
    caplog.set_level(logging.ERROR, logger="armctl.remote")
    messages = _fuzz(server, server._publisher.states[-1], 2000, 2026, server.arm.dof)
    sent = {kind: sum(1 for m in messages if m[0] == kind) for kind in
            ("query", "target", "alive", "state")}
    dropped0 = dict(server._dropped)
    stop = threading.Event()
    batch = tmp_path / "fuzz.pickle"
    batch.write_bytes(pickle.dumps(messages))
    sender = subprocess.Popen(  # its own process: it does not share the served arm's GIL
        [sys.executable, "-c", SENDER, server.listen, str(batch)], stdin=subprocess.PIPE,
        stdout=subprocess.PIPE, text=True, env=env(), cwd=ROOT)
    results: list[Any] = []
    with remote(server) as arm:
        arm.home(speed=1.0)
        drive_to(arm, HOME)
        first = len(server._publisher.states)

        def stream() -> None:
            t0 = time.monotonic()
            try:
                while not stop.is_set():
                    wave = 0.2 * math.sin(2.0 * (time.monotonic() - t0))
                    results.append(arm.stream_goal(HOME + wave * PAN))
                    time.sleep(1.0 / arm.rate_hz)
            except Exception as exc:  # the test says so below
                results.append(exc)

        try:
            assert sender.stdout.readline().strip() == "connected"
            streamer = threading.Thread(target=stream, daemon=True)
            streamer.start()
            sender.stdin.write("go\n")
            sender.stdin.flush()
            # the last heartbeat counted: all were read; the sender waits for every answer
            until(lambda: server._dropped["alive"] == dropped0["alive"] + sent["alive"] + 1,
                  f"not every heartbeat was read: {server._dropped}")
            out, _ = sender.communicate(timeout=120)
        finally:
            if sender.poll() is None:
                sender.kill()
                sender.wait(30)
        summary = json.loads(out.strip().splitlines()[-1])
        took = summary["took"]
        time.sleep(0.5)  # the stream goes on a little after the fuzz
        stop.set()
        streamer.join(WAIT)
        states = server._publisher.states[first:]
        final = arm.last_state()
        drive_to(arm, HOME + 0.1 * PAN)  # and the stream still takes a new target
    assert summary["queries"] == sent["query"]
    assert summary["one_reply"] == sent["query"]  # every query: exactly one answer
    assert summary["errors"] == sent["query"]  # each said what is wrong
    assert server._dropped["query"] - dropped0["query"] == sent["query"]
    assert server._dropped["target"] - dropped0["target"] == sent["target"]
    assert every_period_told(server, states), "a control period passed without a state"
    assert not [r for r in caplog.records if "failed" in r.getMessage()]
    q = np.array([s["joints"] for s in states])
    assert np.all(q >= server.arm.soft_lower - 0.02) and np.all(q <= server.arm.soft_upper + 0.02)
    assert all(s["driver"] == arm.client_id and s["streaming"] for s in states[5:])
    assert np.ptp(q[:, 0]) > 0.005  # the pan moved with the wave (as fast as the load let it)
    assert all(getattr(r, "refused", r) is None for r in results)  # no refusal, no error
    assert final.dropped["query"] >= sent["query"]
    gaps = np.diff([s["stamp"] for s in states])
    print(f"\nfuzz: {len(messages)} messages {sent} sent and read in {took:.2f} s; "
          f"{len(states)} states, wall-clock gaps p50 {1e3 * np.median(gaps):.1f} ms p99 "
          f"{1e3 * np.percentile(gaps, 99):.1f} ms max {1e3 * gaps.max():.1f} ms (period "
          f"{1e3 * server.period:.0f} ms)")
