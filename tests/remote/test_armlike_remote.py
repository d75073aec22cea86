"""The served arm offers the whole Arm interface (issue 23 item 3): plans made and kept on the
server, executed there only while still valid; splines, sequences, recordings, the scene; a
refusal on the server is the same exception, with the same message, as on a local Arm.

One served arm in this process (its Arm is the local reference: every plan_* compared is
made on the very arm the server holds), `Arm.remote` as the client; 127.0.0.1, a free
port, scouting off."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from armctl import Arm, ConfigError, MotionRefusedError
from armctl.armlike import ArmLike
from armctl.clock import SimClock
from armctl.errors import SafetyError
from armctl.motion.executor import MotionStats, TickResult
from armctl.remote import ArmServer
from armctl.remote.client import RemotePlan
from tests.remote.conftest import free_endpoint

WAIT = 30.0  # s: a hang guard, never a speed bound
HOME = np.array([0.0, -1.0, 1.0, 0.8, 0.0])
PAN = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
REACHABLE = [0.20, 0.0, 0.12]  # m, base frame, with pitch 1.2 rad
FAR = [1.0, 0.0, 0.1]  # m: out of the so101's reach
SEQUENCE = """
units = { length = "mm", angle = "deg" }
[[keyframe]]
joints = [10, -50, 55, 45, 0]
[[keyframe]]
wait = 0.1
[[keyframe]]
pose = "home"
"""


@pytest.fixture(scope="module")
def served() -> Iterator[tuple[ArmServer, Any]]:
    """An in-process served so101 on the stepped clock (its moves take no wall time and
    end the same whatever the machine's load) and a client of it."""
    with Arm.open("so101", port="sim", clock=SimClock()) as arm:
        server = ArmServer(arm, listen=free_endpoint(), watchdog=1.0).start()
        try:
            with Arm.remote(server.listen, arm="so101", timeout=WAIT) as remote:
                yield server, remote
        finally:
            server.close()


def raised(call: Any) -> BaseException:
    with pytest.raises(Exception) as info:
        call()
    return info.value


def test_both_are_armlikes_with_the_same_facts(served) -> None:
    server, remote = served
    local = server.arm
    assert isinstance(remote, ArmLike) and isinstance(local, ArmLike)
    for name in ("names", "types", "port", "on_exit", "dof", "simulated"):
        assert type(getattr(remote, name)) is type(getattr(local, name)), name
    assert remote.names == local.names and remote.types == local.types
    np.testing.assert_allclose(remote.soft_lower, local.soft_lower)
    np.testing.assert_allclose(remote.soft_upper, local.soft_upper)
    assert remote.simulated and remote.cfg.name == local.cfg.name


def test_a_plan_is_made_on_the_server_and_runs_there(served) -> None:
    server, remote = served
    remote.home(speed=1.0)
    plan = remote.plan_move_to(REACHABLE, pitch=1.2, speed=1.0)
    here = server.arm.plan_move_to(REACHABLE, pitch=1.2, speed=1.0)  # the same arm, locally
    assert isinstance(plan, RemotePlan)
    np.testing.assert_allclose(plan.end, here.end, atol=1e-9)
    assert plan.duration == pytest.approx(here.duration) and plan.duration > 0
    assert [note for _, note in plan.steps] == [s.note for s in here.steps]
    notes: list[str] = []
    stats = remote.execute(plan, on_step=notes.append)
    assert isinstance(stats, MotionStats) and stats.settled
    np.testing.assert_allclose(remote.joints(), plan.end, atol=5e-3)
    assert notes == [note for _, note in plan.steps if note]
    handle = remote.execute(remote.plan_go("home", speed=1.0), wait=False)  # a handle, too
    assert isinstance(handle.wait(WAIT), MotionStats) and handle.done


def test_a_plan_no_longer_valid_is_refused_on_the_server_as_locally(served) -> None:
    server, remote = served
    remote.home(speed=1.0)
    stale = remote.plan_move_joints(HOME + 0.2 * PAN, speed=1.0)
    stale_here = server.arm.plan_move_joints(HOME + 0.2 * PAN, speed=1.0)
    remote.move_joints(HOME - 0.3 * PAN, speed=1.0)  # the arm moved since
    remote_error = raised(lambda: remote.execute(stale))
    local_error = raised(lambda: server.arm.execute(stale_here))
    assert type(remote_error) is type(local_error) is MotionRefusedError
    assert str(remote_error) == str(local_error) and "plan it again" in str(remote_error)
    np.testing.assert_allclose(remote.joints(), HOME - 0.3 * PAN, atol=5e-3)  # nothing ran
    with pytest.raises(ConfigError, match="made by this served arm"):
        remote.execute(stale_here)  # a local plan is no remote one


def test_a_refusal_on_the_server_is_the_local_exception_with_its_message(served) -> None:
    server, remote = served
    remote.home(speed=1.0)
    for name, args, kwargs in [
            ("plan_move_to", (FAR,), {}),
            ("plan_go", ("nowhere",), {}),
            ("plan_move_joints", ([4.0, 0.0, 0.0, 0.0, 0.0],), {}),
            ("plan_gripper", (2.0,), {}),
            ("move_spline", ([[0.2, 0.0, 0.12], FAR],), {"pitch": 1.2}),
            ("plan_move_relative", ((0.0, 0.0, float("nan")),), {})]:
        local_error = raised(lambda n=name, a=args, k=kwargs: getattr(server.arm, n)(*a, **k))
        remote_error = raised(lambda n=name, a=args, k=kwargs: getattr(remote, n)(*a, **k))
        assert type(remote_error) is type(local_error), (name, remote_error, local_error)
        assert str(remote_error) == str(local_error), name
    np.testing.assert_allclose(remote.joints(), HOME, atol=5e-3)  # nothing moved


def test_a_plan_is_its_maker_s(served) -> None:
    server, remote = served
    plan = remote.plan_go("home")
    with Arm.remote(server.listen, arm="so101", timeout=WAIT) as other:
        stolen = RemotePlan(plan.plan_id, plan.arm, plan.end, plan.duration)
        with pytest.raises(MotionRefusedError, match="made by another client"):
            other.execute(stolen)


def test_a_spline_runs_on_the_server(served) -> None:
    server, remote = served
    remote.home(speed=1.0)
    points = [[0.20, 0.02, 0.12], [0.20, -0.02, 0.12]]
    stats = remote.move_spline(points, pitch=1.2, speed=1.0)
    assert isinstance(stats, MotionStats) and stats.settled
    np.testing.assert_allclose(remote.pose_at_goal()[:3, 3], points[-1], atol=1e-3)
    np.testing.assert_allclose(remote.pose_at_goal(), server.arm.pose_at_goal(), atol=1e-9)
    q = server.arm.joints()
    np.testing.assert_allclose(remote.snap_to_ticks(q, remote.fk(q)),
                               server.arm.snap_to_ticks(q, server.arm.fk(q)), atol=1e-12)


def test_a_sequence_travels_as_its_file(served, tmp_path) -> None:
    server, remote = served
    remote.home(speed=1.0)
    path = tmp_path / "seq.toml"
    path.write_text(SEQUENCE, encoding="utf-8")
    here = server.arm.plan_sequence(path, speed=1.0)
    told: list[str] = []
    log = remote.run_sequence(path, speed=1.0, on_step=told.append)
    assert log == told == [s.note for s in here.steps if s.note]
    np.testing.assert_allclose(remote.joints(), HOME, atol=5e-3)
    bad = tmp_path / "bad.toml"
    bad.write_text("[[keyframe]]\njoints = [1, 2]\n", encoding="utf-8")
    error = raised(lambda: remote.run_sequence(bad))  # refused here, naming the file
    assert isinstance(error, ConfigError) and str(bad) in str(error)
    with pytest.raises(ConfigError, match="not found"):
        remote.plan_sequence(tmp_path / "none.toml")


def test_a_recording_is_made_there_written_here_and_played(served, tmp_path) -> None:
    server, remote = served
    remote.home(speed=1.0)
    samples: list[tuple[int, float, np.ndarray]] = []
    path = tmp_path / "take.jsonl"
    with pytest.raises(SafetyError, match="raised and would fall"):  # as the Arm refuses
        remote.record(path, rate_hz=20.0, duration=0.3)
    assert remote.torque_enabled and server.arm.torque_enabled and not path.exists()
    rec = remote.record(path, rate_hz=20.0, duration=0.3, force=True,  # a hand holds it
                        on_sample=lambda k, t, q: samples.append((k, t, q)))
    assert path.is_file() and len(rec) == len(samples) >= 4  # 0.3 s at 20 Hz
    assert [k for k, _, _ in samples] == list(range(len(samples)))
    np.testing.assert_allclose(rec.q[-1], samples[-1][2], atol=1e-9)
    assert not remote.torque_enabled and not server.arm.torque_enabled  # a hand moves it now
    remote.torque(True)
    stats = remote.play(path, speed=1.0)
    assert isinstance(stats, MotionStats)
    np.testing.assert_allclose(remote.joints(), rec.q[-1], atol=5e-3)
    with pytest.raises(ConfigError, match="folder"):
        remote.record(tmp_path / "no" / "such.jsonl", duration=0.1)  # refused before torque
    assert remote.torque_enabled


def test_record_ends_when_asked(served, tmp_path) -> None:
    _, remote = served
    stop = threading.Event()
    timer = threading.Timer(0.3, stop.set)
    timer.start()
    rec = remote.record(tmp_path / "open.jsonl", rate_hz=20.0, stop=stop,  # no duration
                        force=True)
    timer.join()
    assert len(rec) >= 1 and stop.is_set()
    remote.torque(True)


def test_the_scene_is_the_server_s(served) -> None:
    server, remote = served
    remote.home(speed=1.0)
    remote.scene.add_box("wall", size=(0.05, 0.4, 0.3), center=(0.2, 0.0, 0.15))
    try:
        assert [o.name for o in remote.scene.obstacles] == ["wall"]
        assert [o.name for o in server.arm.scene.obstacles] == ["wall"]
        assert remote.scene.active == server.arm.scene.active
        # the plan goes through the wall: executing it is refused, there as here
        local_error = raised(lambda: server.arm.execute(server.arm.plan_move_to(
            REACHABLE, pitch=1.2)))
        remote_error = raised(lambda: remote.execute(remote.plan_move_to(REACHABLE, pitch=1.2)))
        assert type(remote_error) is type(local_error) and str(remote_error) == str(local_error)
        assert "wall" in str(remote_error)
        np.testing.assert_allclose(remote.joints(), HOME, atol=5e-3)  # nothing moved
        error = raised(lambda: remote.scene.add_box("table", size=(1, 1, 1), center=(0, 0, 0)))
        assert type(error) is type(raised(lambda: server.arm.scene.add_box(
            "table", size=(1, 1, 1), center=(0, 0, 0))))
    finally:
        remote.scene.remove("wall")
    assert remote.scene.obstacles == ()


def test_on_tick_tells_each_published_state(served) -> None:
    _, remote = served
    ticks: list[TickResult] = []
    remote.on_tick = ticks.append
    try:
        deadline = time.monotonic() + WAIT
        while len(ticks) < 3:
            assert time.monotonic() < deadline, "no state told"
            time.sleep(0.01)
    finally:
        remote.on_tick = None
    assert all(isinstance(t, TickResult) and t.present.shape == (remote.dof,) for t in ticks)


def test_following_a_local_leader_runs_on_the_leader_s_clock(served) -> None:
    """The remote follow loop is stepped by a stepped leader's clock: a 0.5 s session is 25
    periods at 50 Hz exactly, and 0.5 s of the leader's time, whatever the machine's load."""
    _, remote = served
    remote.move_joints(HOME + 0.1 * PAN, speed=1.0)
    with Arm.open("so101", port="sim", clock=SimClock(), torque=False) as leader:
        plan = remote.plan_follow(leader, approach_speed=1.0)
        np.testing.assert_allclose(plan.end, leader.joints(), atol=1e-9)
        t0 = leader.clock.now()
        status = remote.follow(leader, duration=0.5, approach_speed=1.0)
        assert leader.clock.now() - t0 == pytest.approx(0.5, abs=1e-9)
        assert status.ticks == round(0.5 * remote.rate_hz)
        np.testing.assert_allclose(remote.joints(), leader.joints(), atol=5e-3)  # it came over
        with pytest.raises(ConfigError, match="duration"):
            remote.plan_follow(leader, duration=-1.0)


def test_a_served_stepped_arm_streams_on_its_own_clock(served) -> None:
    """The server's loop runs on the arm's clock (issue 23 item 1): on a stepped clock it
    advances the arm one period per tick it streams, so a streamed goal is reached, in whole
    control periods of the arm's time, whatever the machine's load."""
    server, remote = served
    remote.home(speed=1.0)
    clock = server.arm.clock
    assert clock.stepped
    goal = HOME + 0.2 * PAN
    t0 = clock.now()
    deadline = time.monotonic() + WAIT
    try:
        while not np.allclose(server.arm.joints(), goal, atol=5e-3):
            assert time.monotonic() < deadline, "the stream never reached its goal"
            remote.stream_goal(goal)
            time.sleep(0.01)
    finally:
        remote.stop()
    periods = (clock.now() - t0) * server.rate_hz
    assert periods >= 1 and periods == pytest.approx(round(periods), abs=1e-6)


def test_reads_after_a_move_are_of_a_state_after_its_end(served) -> None:
    """A finished move's reply carries the server's state number: the next read waits for a
    later state (a stepped move ends between two published states); a server started again
    (its numbers start again) does not leave the client waiting."""
    from types import SimpleNamespace

    from armctl.remote import codec

    server, remote = served
    remote.move_joints(HOME + 0.1 * PAN, speed=1.0)
    after = remote._fresh_seq
    assert after > 0 and remote.last_state().seq >= after
    # the state reader, fed a state numbered far below the one it waits for (a restart)
    message = dict(server._state_message(), seq=1)
    reader = object.__new__(type(remote))
    vars(reader).update(_closed=False, _latest={"seq": 10 ** 6}, _fresh_seq=10 ** 6 + 1,
                        names=remote.names, dropped_states=0, _on_tick=None, name="t",
                        _state_event=threading.Event())

    def recv() -> Any:
        if reader._latest["seq"] == 1:
            reader._closed = True
            raise RuntimeError("closed")
        return SimpleNamespace(payload=codec.dumps(message))

    reader._subscriber = SimpleNamespace(recv=recv)
    reader._read_states()
    assert reader._latest["seq"] == 1 and reader._fresh_seq == 0
