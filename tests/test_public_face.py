"""The public face (``armctl``): every name is listed, typed and documented, and it is enough
for a program outside the package. The names for such programs (the LeRobot plugins use
them) are tested here through the face only, as such a program imports them."""

from __future__ import annotations

import ast
import inspect
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import armctl
from armctl import (
    ArgumentError,
    JoggedArm,
    JointHealth,
    KeyJog,
    SimClock,
    gripper_span,
    load_config,
    rotation_vector,
)

FACE = Path(armctl.__file__)


def _type_checking_imports() -> dict[str, str]:
    """name -> module of the face's ``if TYPE_CHECKING:`` imports."""
    tree = ast.parse(FACE.read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.module
                found.update({a.name: imp.module for a in imp.names})
    return found


def test_all_lists_the_version_every_error_and_every_lazy_name():
    errors = {n for n, v in vars(armctl.errors).items() if inspect.isclass(v)
              and issubclass(v, Exception) and v.__module__ == "armctl.errors"}
    assert set(armctl.__all__) == {"__version__", *errors, *armctl._LAZY}
    assert len(armctl.__all__) == len(set(armctl.__all__))
    assert set(armctl.__all__) <= set(dir(armctl))


def test_the_type_checker_sees_each_lazy_name_from_its_module():
    assert _type_checking_imports() == armctl._LAZY


@pytest.mark.parametrize("name", sorted(armctl._LAZY))
def test_every_public_name_resolves_and_says_what_it_is(name):
    obj = getattr(armctl, name)
    assert (obj.__doc__ or "").strip(), f"armctl.{name} has no docstring"


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        armctl.nope  # noqa: B018


# ------------------------------------------------------------------------- rotation_vector
def _turn(axis: np.ndarray, angle: float) -> np.ndarray:
    """The test's own oracle: Rodrigues' rotation by ``angle`` about the unit ``axis``."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


def test_rotation_vector_is_axis_times_angle_of_a_pose_or_a_rotation():
    axis = np.array([1.0, -2.0, 0.5]) / math.sqrt(5.25)
    for angle in (0.0, 1e-9, 0.3, 2.0, math.pi - 1e-7):
        R = _turn(axis, angle)
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = R, (0.1, -0.2, 0.3)
        assert rotation_vector(pose) == pytest.approx(angle * axis, abs=1e-9)
        assert rotation_vector(R) == pytest.approx(rotation_vector(pose), abs=0.0)


def test_rotation_vector_of_an_arm_pose_is_in_world_axes():
    cfg = load_config("so101")
    q = np.array([0.6, -0.4, 0.5, 0.2, -0.3])
    pose = cfg.chain.fk(q)  # world <- tool
    w = rotation_vector(pose)
    assert 0.0 <= np.linalg.norm(w) <= math.pi
    # the vector is in the reference frame's axes: the same rotation seen from axes turned
    # by A (R' = A R A^T) has the vector A w
    A = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert rotation_vector(A @ pose[:3, :3] @ A.T) == pytest.approx(A @ w, abs=1e-9)
    # the vector is the rotation: back through Rodrigues to the pose's own rotation
    angle = float(np.linalg.norm(w))
    assert pytest.approx(pose[:3, :3], abs=1e-9) == _turn(w / angle, angle)


# ---------------------------------------------------------------------------- gripper_span
def test_gripper_span_without_a_calibration_is_the_configs_closed_and_open():
    cfg = load_config("so101")
    assert gripper_span(cfg) == (pytest.approx(cfg.gripper.closed), pytest.approx(cfg.gripper.open))


def test_gripper_span_of_a_config_without_a_gripper_is_refused_saying_why():
    with pytest.raises(ArgumentError, match="no gripper servo"):
        gripper_span(load_config("ur5"))


def test_gripper_span_reads_armctls_calibration_file(tmp_path):
    cfg = load_config("so101")
    g = cfg.gripper
    path = tmp_path / "so101-left.toml"
    path.write_text(f"""schema_version = 1
config = "so101"
arm_id = "so101-left"

[joints.{g.name}]
servo_id = {g.servo.id}
model = "{g.servo.model}"
zero_ticks = 2048
range_ticks = [2048, 2848]
""", encoding="utf-8")
    closed, opened = gripper_span(cfg, path)
    assert (closed, opened) != (pytest.approx(g.closed), pytest.approx(g.open))
    # the recorded travel, 800 ticks, is the span
    assert abs(opened - closed) == pytest.approx(800 * 2 * math.pi / 4096, rel=1e-6)


def test_gripper_span_of_a_missing_file_says_which():
    with pytest.raises(armctl.ConfigError, match="not found"):
        gripper_span(load_config("so101"), "no-such-calibration.toml")


# ---------------------------------------------------------------------------------- KeyJog
class _Arm:
    """The smallest JoggedArm: servos that reach every goal at once."""

    label = "TEST"

    def __init__(self, q0: np.ndarray) -> None:
        self.q = np.array(q0, dtype=float)
        self.goals = 0
        self.gripper: float | None = None
        self.torque_calls = 0

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def send_goal(self, q: np.ndarray) -> None:
        self.q = np.array(q, dtype=float)
        self.goals += 1

    def idle(self) -> None:
        """Nothing in flight."""

    def stop(self) -> None:
        """Goals arrive at once: nothing to stop."""

    def set_torque(self, on: bool) -> None:
        self.torque_calls += 1

    def set_gripper(self, fraction: float) -> None:
        self.gripper = fraction

    def read_health(self) -> list[JointHealth]:
        return [JointHealth() for _ in self.q]

    def run_exit_policy(self, abort: threading.Event) -> str:
        return "hold"


@pytest.fixture
def so101_jog():
    cfg = load_config("so101")
    arm = _Arm(cfg.poses["home"])
    assert isinstance(arm, JoggedArm)
    clock = SimClock()
    jog = KeyJog(cfg, arm, clock=clock, gripper=0.5).start()
    yield cfg, arm, clock, jog
    jog.stop()


def _run(jog: KeyJog, clock: SimClock, cfg, seconds: float) -> None:
    dt = 1.0 / cfg.safety.control_rate_hz
    for _ in range(round(seconds / dt)):
        jog.tick()
        clock.advance(dt)


def test_a_key_jog_steps_the_tool_one_tap_at_a_time(so101_jog):
    cfg, arm, clock, jog = so101_jog
    start = cfg.chain.fk(arm.q)[:3, 3]
    linear, angular = jog.steps
    assert linear == pytest.approx(cfg.jog.linear_steps[1]) and angular > 0.0
    for _ in range(3):  # three taps of q: +X
        assert jog.press("q")
        _run(jog, clock, cfg, 0.5)
    end = cfg.chain.fk(arm.q)[:3, 3]
    assert end[0] - start[0] == pytest.approx(3 * linear, abs=0.3e-3)
    assert np.abs(end[1:] - start[1:]).max() < 0.5e-3
    assert jog.status.startswith("OK")


def test_the_gripper_starts_where_told_and_a_key_moves_it(so101_jog):
    cfg, arm, clock, jog = so101_jog
    assert jog.press("x")  # open one step from the 0.5 it started at
    _run(jog, clock, cfg, 0.1)
    assert arm.gripper == pytest.approx(0.6)


def test_quit_help_torque_and_unbound_keys_are_the_programs(so101_jog):
    cfg, arm, clock, jog = so101_jog
    for key in ("ctrl+c", "ctrl+q", "question_mark", "exclamation_mark", "F13"):
        assert not jog.press(key), key
    assert jog.press("exclamation_mark") is False and jog.press("y")  # y: nothing to confirm
    _run(jog, clock, cfg, 0.2)
    assert arm.torque_calls == 0 and arm.goals == 0


def test_space_stops_and_the_status_says_so(so101_jog):
    cfg, _arm, clock, jog = so101_jog
    assert jog.press("space")
    _run(jog, clock, cfg, 0.1)
    assert jog.status.startswith("STOPPED: ")
    assert jog.press("r")
    _run(jog, clock, cfg, 0.1)
    assert jog.status.startswith("OK")


def test_on_wall_time_the_jog_runs_its_own_thread_until_stopped():
    cfg = load_config("so101")
    arm = _Arm(cfg.poses["home"])
    jog = KeyJog(cfg, arm).start()
    try:
        assert any(t.name == "armctl-jog-loop" for t in threading.enumerate())
        with pytest.raises(ArgumentError, match="stepped clock"):
            jog.tick()  # the thread ticks: a second ticker would race it
    finally:
        jog.stop()
    assert not any(t.name == "armctl-jog-loop" and t.is_alive() for t in threading.enumerate())


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_jog_whose_loop_died_says_so_and_refuses_keys():
    """An exception of the program's own JoggedArm ends the loop's thread: the jog keeps it
    (error) and the next key raises it, instead of taking keys that reach nothing."""
    cfg = load_config("so101")

    class Broken(_Arm):
        def send_goal(self, q: np.ndarray) -> None:
            raise RuntimeError("the program's arm broke")

    jog = KeyJog(cfg, Broken(cfg.poses["home"])).start()
    try:
        jog.press("q")  # a goal to send: the first send raises in the loop's thread
        end = time.monotonic() + 30.0  # a hang guard, not a speed bound
        while jog.error is None and time.monotonic() < end:
            time.sleep(0.01)
        assert isinstance(jog.error, RuntimeError)
        with pytest.raises(RuntimeError, match="arm broke"):
            jog.press("q")
    finally:
        jog.stop()
