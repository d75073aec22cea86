"""A client reads a server's replies as untrusted JSON (issue 23, item 4): each reader in
armctl.remote.replies narrows ``object`` to what the client uses, or raises a RemoteError
saying what came instead; none hands on a value it did not check. No network here."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armctl.errors import MotionRefusedError
from armctl.motion.executor import MotionStats
from armctl.motion.plan import PlanChange
from armctl.remote import codec, door, replies
from armctl.remote.client import RemoteMoveHandle, RemotePlan
from armctl.remote.errors import RemoteError

INFO = {"protocol": 3, "name": "so101", "config": "so101", "config_text": None,
        "config_path": None, "names": ["a", "b"], "rate_hz": 100, "watchdog_s": 0.5,
        "simulated": True, "port": "sim", "endpoint": "tcp/127.0.0.1:7447", "torque": False,
        "driver": None, "max_message": 65536, "newer_field": "kept"}


def _decoded(value: object) -> object:
    """``value`` as it arrives: through the wire format and back."""
    return codec.loads(codec.dumps(value))


def test_an_info_is_narrowed_field_by_field() -> None:
    info = replies.info(_decoded(INFO))
    assert info["name"] == "so101" and info["names"] == ["a", "b"]
    assert replies.info({"name": "old"}) == {"name": "old"}  # what it lacks is absent
    for bad in ({"name": 3}, {"rate_hz": "fast"}, {"simulated": 1}, {"names": [1, 2]},
                {"protocol": True}, ["not", "an", "object"]):
        with pytest.raises(RemoteError):
            replies.info(bad)
    with pytest.raises(RemoteError, match="has no rate_hz"):
        replies.require(replies.info({"name": "x"}), "name", "rate_hz")


def test_a_plan_reply_becomes_a_remote_plan_of_checked_fields() -> None:
    change = PlanChange("duration_lengthened", "move", 0.5, 1.0, "velocity", "a", 1.0, "rad/s")
    reply = _decoded({"plan": 4, "end": np.array([0.1, 0.2]), "duration": 1.5,
                      "changes": [change], "warnings": ["w"], "steps": [["joints", "n"]]})
    plan = RemotePlan.from_reply("so101", replies.plan(reply, "`plan_go`"))
    assert plan.plan_id == 4 and plan.duration == 1.5 and plan.changes == (change,)
    np.testing.assert_allclose(plan.end, [0.1, 0.2])
    assert plan.steps == [("joints", "n")] and plan.warnings == ["w"]
    for bad in ({"plan": "4", "end": [0.0], "duration": 1.0},
                {"plan": 4, "end": ["x"], "duration": 1.0},
                {"plan": 4, "end": [0.0], "duration": True},
                {"plan": 4, "end": [0.0], "duration": 1.0, "changes": [{"kind": "x"}]},
                {"plan": 4, "end": [0.0], "duration": 1.0, "steps": [["only-a-kind"]]}):
        with pytest.raises(RemoteError, match="plan_go"):
            replies.plan(bad, "`plan_go`")


def test_the_small_replies_are_checked() -> None:
    assert replies.started({"move": 7}, "`go`") == 7
    with pytest.raises(RemoteError):
        replies.started({"move": "7"}, "`go`")
    assert replies.recovered(_decoded({1: "rebooted"})) == {1: "rebooted"}  # keys: text
    with pytest.raises(RemoteError):
        replies.recovered({"one": "rebooted"})
    assert replies.goal(None) is None and replies.goal(0.02) == 0.02
    with pytest.raises(RemoteError):
        replies.goal("open")
    assert replies.recording({"text": "{}\n"}) == "{}\n"
    k, t, q = replies.sample(_decoded([3, 0.06, np.array([0.0, 1.0])]))
    assert (k, t) == (3, 0.06) and q.tolist() == [0.0, 1.0]
    with pytest.raises(RemoteError):
        replies.sample([3])
    assert replies.waited({"running": True}) == {"notes": []}
    assert replies.waited({"done": None, "seq": True}) == {"notes": [], "done": None,
                                                           "seq": None}


def test_a_scene_reply_gives_the_shapes_or_says_what_is_wrong() -> None:
    scene = replies.scene({"obstacles": [{"name": "ball", "kind": "sphere",
                                          "center": [0.3, 0.0, 0.1], "radius": 0.05}],
                           "active": True})
    (ball,) = (replies.obstacle(o) for o in scene["obstacles"])
    assert ball.name == "ball" and ball.shape.radius == 0.05
    assert ball.shape.center == (0.3, 0.0, 0.1)
    with pytest.raises(RemoteError, match="kind 'torus'"):
        replies.obstacle({"name": "t", "kind": "torus"})
    with pytest.raises(RemoteError, match="cannot read"):
        replies.obstacle({"name": "b", "kind": "sphere", "colour": "red"})


def test_an_error_that_is_no_object_is_a_remote_error() -> None:
    with pytest.raises(RemoteError, match="no object"):
        codec.unwrap({"error": "boom"})
    with pytest.raises(ValueError, match="bad"):  # the error itself, its fields not an object
        codec.unwrap({"error": {"type": "ValueError", "message": "bad", "fields": 3}})


def test_a_state_whose_objects_hold_the_wrong_values_is_dropped() -> None:
    state = {"name": "so101", "seq": 1, "time": 0.0, "stamp": 0.0, "torque": True,
             "moving": False, "streaming": False, "driver": None, "watchdog_s": 0.5,
             "held": None, "rate_hz": 100.0, "joints": [0.0, 0.0], "pose": np.eye(4).tolist()}
    assert door.state(door.read(json.dumps(state).encode()), 2)["seq"] == 1
    for key, value in (("temperatures", {"a": "hot"}), ("dropped", {"query": 1.5}),
                       ("stream_errors", {"c": "boom"}), ("notes", {"c": 3})):
        with pytest.raises(door.DroppedMessage, match=key):
            door.state(dict(state, **{key: value}), 2)


class _Served:
    """What a RemoteMoveHandle asks of its arm: one scripted ``wait`` reply."""

    name, timeout = "so101", 1.0

    def __init__(self, reply: object) -> None:
        self.reply = reply

    def _call(self, method: str, **kw: object) -> object:
        return self.reply

    def _state_after(self, seq: object) -> None:
        pass


def test_a_move_s_result_is_read_by_its_reader() -> None:
    stats = MotionStats()
    done = RemoteMoveHandle(_Served(_decoded({"done": stats, "seq": 3})), 1,
                            replies.motion_stats)
    assert isinstance(done.wait(1.0), MotionStats)
    wrong = RemoteMoveHandle(_Served({"done": 0.5, "seq": 3}), 1,
                             replies.motion_stats)
    with pytest.raises(RemoteError, match="not a MotionStats"):
        wrong.wait(1.0)


def test_a_waited_gripper_move_with_no_goal_is_the_local_refusal() -> None:
    """A served gripper move that ended with no goal (a stop before its first cycle) is
    the MotionRefusedError a local Arm.gripper raises, not None as a float."""
    from armctl.motion.gripper_motion import ended_at

    assert ended_at(0.01) == 0.01
    with pytest.raises(MotionRefusedError, match="did not move"):
        ended_at(None)


def test_the_state_message_and_the_served_state_have_the_same_fields() -> None:
    """The wire form the door checks (door.StateMessage) and what the client makes of it
    (ServedState) name the same fields: one cannot gain a field the other lacks."""
    import dataclasses
    import typing

    from armctl.remote.client import ServedState

    wire = set(typing.get_type_hints(door.StateMessage))
    assert wire == {f.name for f in dataclasses.fields(ServedState)} - {"received"}
