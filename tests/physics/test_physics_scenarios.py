"""What a real desk arm does, on the physics simulator, through the real bytes: it sags under
its own weight by what its servos' gains say, falls when torque goes off, stalls against an
obstacle, and a payload it cannot carry stops the motion. Stepped clock throughout."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from armctl import Arm
from armctl.clock import SimClock
from armctl.errors import SafetyError, ServoFaultError
from armctl.motion.sim_factory import box_between_jaws
from armctl.sim.physics import drive
from armctl.sim.physics.mjcf import BoxObject

DESK_ARMS = ["so101", "koch", "wx250s", "px100", "omx"]
RAISE_FOR_PRESS = {"so101": 0.11, "koch": 0.08}  # m
BLOCK_GAP = 0.01  # m: a pressed block's top under the tool
# m: its side: wide enough to stand when pressed off its centre (a 5 cm block 10 cm tall
# toppled under the SO-101's jaws once friction held like a grasp's, impratio 10)
BLOCK_SIDE = 0.08
# the PX100 / WX250s's finger pads hang 14.5 mm below the TCP and stand 55 mm apart open:
# their block is wider than that (the pads land on it, not around it) and starts under them
FINGER_BLOCK = (0.1, 0.02)  # m: side, gap under the TCP
# m: a press stops the tool this high over the table: the fingers' collision shapes reach
# ~2 cm below the TCP, and a target whose shapes reach the table is refused before anything
# moves (the SO-101 is raised higher to press as deep as before)
PRESS_STOP = 0.04


def _open(name: str, **kw) -> Arm:
    return Arm.open(name, clock=SimClock(), physics=True, **kw)


def _settle(arm: Arm, seconds: float) -> np.ndarray:
    arm.sim.clock.advance(seconds)
    return arm.joints()


def _stiffness(servo) -> float:
    """Horn torque per tick of position error (N m / tick) of a servo's P loop at rest."""
    d = servo.drive
    kp = d._gains[0]
    return kp * d.motor.stall_nm * servo.supply_voltage / d.motor.volts


@pytest.mark.parametrize("name", DESK_ARMS)
def test_the_arm_sags_by_what_its_gains_and_gravity_predict(name):
    import mujoco

    arm = _open(name)
    try:
        q = _settle(arm, 1.0)
        w = arm.sim.world
        mujoco.mj_forward(w.model, w.data)
        sags = []
        for jname in arm.names[:arm.dof]:
            drives = [d for d in w.drives if d.joint == jname]
            j = w.model.joint(jname)
            gravity = float(w.data.qfrc_bias[j.dofadr[0]])  # N m the servos must hold
            per_tick = sum(_stiffness(d.servo) * abs(d.gear) for d in drives)  # N m per tick
            band = sum(drive.GEAR_FRICTION * d.motor.stall_nm * abs(d.gear) for d in drives)
            servo = drives[0].servo
            error = servo.get("goal_position") - servo.get("present_position")  # ticks
            predicted = gravity / per_tick * np.sign(drives[0].k)
            assert abs(error - predicted) <= band / per_tick + 1.0, (jname, error, predicted)
            sags.append(abs(predicted))
        assert max(sags) > 5.0  # ticks: gravity really loads the arm in this pose
        # armctl reports the pose the physics holds, not the goal
        physics_q = np.array([w.joint_q(j) for j in arm.names[:arm.dof]])
        one_tick = max(abs(1.0 / d.k) for d in w.drives)  # rad: the encoder's resolution
        assert np.abs(q - physics_q).max() <= one_tick
    finally:
        arm.close()


@pytest.mark.parametrize("name", DESK_ARMS)
def test_after_a_move_the_base_joint_holds_its_goal(name):
    """The base turns about the vertical: gravity spares it, so once its move has arrived
    it stays where it stopped (within the gear friction's band of its goal) to the
    encoder's tick however long the arm then rests: the loop is planned again at rest, not
    replayed from the last stretch of the move."""
    arm = _open(name)
    try:
        q = _settle(arm, 0.2).copy()
        q[0] += 0.3
        arm.move_joints(q)
        one_tick = abs(1.0 / arm.sim.world.drives[0].k)  # rad
        stopped = _settle(arm, 0.1)[0]
        assert abs(stopped - q[0]) < np.radians(0.5)
        for _ in range(4):
            assert abs(_settle(arm, 0.3)[0] - stopped) <= one_tick + 1e-9
    finally:
        arm.close(policy="hold")


@pytest.mark.parametrize("name", DESK_ARMS)
def test_torque_off_while_raised_is_refused_because_the_arm_would_fall(name):
    arm = _open(name)
    try:
        q = _settle(arm, 0.3)  # the sag under its own weight, at home
        assert arm.is_raised(q)  # the Koch too: its tool 2.8 cm over its park's, yet it falls
        z0 = arm.pose()[2, 3]
        with pytest.raises(SafetyError, match="would fall"):
            arm.torque(False)
        assert all(arm.sim.bus.servo(i).torque for i in arm.sim.ids.values())  # nothing written
        _settle(arm, 0.3)
        assert arm.pose()[2, 3] == pytest.approx(z0, abs=2e-3)  # still held
        arm.torque(False, force=True)
        _settle(arm, 0.6)
        assert arm.pose()[2, 3] < z0 - 0.01  # m: it fell
    finally:
        arm.close(policy="hold")


def test_a_sagging_arm_is_raised_by_the_goal_its_servos_hold_up():
    """3.7 cm down from home the SO-101's goal holds the tool 3.8 cm over the table and it
    sags to 2.7 cm, under the 3 cm of "raised": the measured pose alone would let torque go
    off; the goal held decides too."""
    arm = _open("so101")
    try:
        _settle(arm, 0.3)
        arm.move_relative((0.0, 0.0, -0.037))
        q = _settle(arm, 0.5)
        assert not arm.is_raised(q)  # the measured pose alone would let it drop
        assert arm.is_raised(arm.motion.goal())
        assert arm.is_raised()
        with pytest.raises(SafetyError, match="would fall"):
            arm.torque(False)
        assert all(arm.sim.bus.servo(i).torque for i in arm.sim.ids.values())  # nothing written
    finally:
        arm.close(policy="hold")


def _press_setup(arm: Arm) -> tuple[np.ndarray, float, tuple[float, float, float],
                                     tuple[float, float, float]]:
    """Settle at home (the SO-101 and Koch raised: from home their short way down bends no
    joint past the 20 deg following-error bound) and size a block standing on the table
    under the tool, its top :data:`BLOCK_GAP` below it. Returns (tool pose, table z, block
    size, block centre), m, base frame."""
    _settle(arm, 0.5)
    if arm.cfg.name in RAISE_FOR_PRESS:
        arm.move_relative((0.0, 0.0, RAISE_FOR_PRESS[arm.cfg.name]))
    P = arm.pose()
    table = arm.cfg.safety.table_z or 0.0
    side, gap = FINGER_BLOCK if arm.sim.world.spec.fingers else (BLOCK_SIDE, BLOCK_GAP)
    top = P[2, 3] - gap  # m: just under the tool
    return P, table, (side, side, top - table), (P[0, 3], P[1, 3], table + (top - table) / 2)


def _press_down(arm: Arm, P: np.ndarray, table: float) -> None:
    """Move the tool straight down to :data:`PRESS_STOP` over the table."""
    arm.move_relative((0.0, 0.0, -(P[2, 3] - table - PRESS_STOP)))


@pytest.mark.slow
@pytest.mark.parametrize("name", DESK_ARMS)
def test_the_tool_pressed_onto_an_obstacle_stops_the_motion_naming_the_joint(name):
    """A block only the physics knows of (placed in the physics world, not in armctl's
    scene: a thing nobody told armctl about) is met on the way down: the press ends in a
    following-error stop naming the joint, before the servo's overload trips (a tripped
    overload would switch the servo's torque off and drop the arm). The path itself is one
    the planner accepts: the block is the only thing in the way."""
    arm = _open(name)
    try:
        P, table, size, center = _press_setup(arm)
        arm.sim.world.place("block", BoxObject(size, 0.5, center))
        with pytest.raises(SafetyError) as err:
            _press_down(arm, P, table)
        msg = str(err.value)
        assert "refused" not in msg, msg  # it moved, and the block stopped it
        assert any(j in msg for j in arm.names), msg
        # m: stopped on the block's top (the physics' own tool pose: a Dynamixel servo with a
        # latched overload answers no more reads)
        assert arm.sim.world.tool_pose()[2, 3] > center[2] + size[2] / 2
        overloaded = [j for j, i in arm.sim.ids.items()
                      if arm.sim.bus.servo(i).hardware_error & (1 << 5)]
        assert "not following" in msg and not overloaded  # before the overload trips
    finally:
        arm.close(policy="hold")


@pytest.mark.parametrize("name", DESK_ARMS)
def test_a_press_into_an_obstacle_in_the_scene_is_refused_before_moving(name):
    """The same block in armctl's scene: the planned path into it is refused before the
    first byte, naming the block; nothing is written, the arm stays where it was."""
    arm = _open(name)
    try:
        P, table, size, center = _press_setup(arm)
        arm.scene.add_box("block", size=size, center=center)
        _settle(arm, 0.5)  # the sag after the raise
        z0 = arm.pose()[2, 3]  # m
        goals = {i: arm.sim.bus.servo(i).get("goal_position") for i in arm.sim.ids.values()}
        with pytest.raises(SafetyError, match=r"refused.*block box"):
            _press_down(arm, P, table)
        assert {i: arm.sim.bus.servo(i).get("goal_position")
                for i in arm.sim.ids.values()} == goals  # nothing written
        _settle(arm, 0.2)
        assert arm.pose()[2, 3] == pytest.approx(z0, abs=2e-3)  # m: still where it was
    finally:
        arm.close(policy="hold")


@pytest.mark.slow
@pytest.mark.parametrize("name", DESK_ARMS)
def test_a_payload_beyond_the_servos_torque_stops_the_motion_naming_the_joint(name):
    arm = _open(name)
    try:
        _settle(arm, 0.2)
        w = arm.sim.world
        lever = max(float(np.linalg.norm(arm.pose()[:2, 3])), 0.05)  # m from the base axis
        strongest = max(d.motor.stall_nm * abs(d.gear) for d in w.drives)  # N m at a joint
        w.set_payload(3.0 * strongest / (9.81 * lever))  # kg: three times what it can lift
        try:
            ends = [arm.home()]
            target = arm.joints().copy()
            target[0] += 0.3
            ends.append(arm.move_joints(target))
        except (SafetyError, ServoFaultError) as exc:  # a following-error stop or the overload
            assert any(j in str(exc) for j in arm.names), str(exc)
        else:
            # the bound came first (docs/arm.md "How a motion ends"): the move ended short of
            # its goal, holding where the arm is, and says which joint did not follow
            short = [st for st in ends if not st.settled]
            assert short, "a payload three times what the arm lifts, and every move arrived"
            assert all(set(st.held) & set(arm.names) for st in short), [st.held for st in short]
    finally:
        arm.close(policy="hold")


def _run_trace(path) -> bytes:
    arm = _open("so101", trace=path)
    try:
        q = arm.joints().copy()
        q[0] += 0.2
        arm.move_joints(q)
        arm.sim.world.push("elbow_flex", (0.0, 0.0, -2.0), 0.1)
        _settle(arm, 0.2)
    finally:
        arm.close(policy="hold")
    lines = path.read_text(encoding="utf-8").splitlines()[1:]  # after the header (port name)
    # every byte each way; the record port stamps "t" from the wall clock, so not that
    return "\n".join(f'{row["tx"]} -> {row["rx"]}' for row in map(json.loads, lines)).encode()


def test_the_same_commands_give_the_same_trace_byte_for_byte(tmp_path):
    first = _run_trace(tmp_path / "a.jsonl")
    second = _run_trace(tmp_path / "b.jsonl")
    assert first.count(b"\n") > 100 and first == second


# The SO-101's home leans its jaws' flat faces 31 deg from vertical: a standing box then
# touches the fixed jaw along its tip's edge and pivots there (17 deg as it was lifted);
# the wrist first turns them within 10 deg of vertical, as a user squares a gripper to a box
SQUARE_JAWS = {"so101": ("wrist_flex", 0.4)}  # joint, rad


# The SO-101 and Koch (revolute jaws), OMX (sliding fingers on a prismatic joint) and the
# PX100 / WX250s (two sliding fingers driven by the gripper servo's horn through their
# linkage: armctl/data/physics/<arm>.toml [fingers]) close on the box and squeeze it where
# it stands.
def _grasp(arm: Arm) -> tuple[Any, float]:
    """Lower the open gripper to 3.5 cm over the table (it ends lower where the arm sags),
    stand a 25 mm x 25 mm x 50 mm box of 50 g between the jaws and close them: (the
    gripper's drive, its full torque N m)."""
    cfg, w = arm.cfg, arm.sim.world
    table = cfg.safety.table_z or 0.0
    if cfg.name in SQUARE_JAWS:
        joint, turn = SQUARE_JAWS[cfg.name]
        q = arm.joints()
        q[cfg.joint_names.index(joint)] += turn
        arm.move_joints(q)
    arm.gripper(1.0)
    arm.move_relative((0.0, 0.0, table + 0.035 - arm.pose()[2, 3]))
    w.place("cube", box_between_jaws(cfg, w, arm.joints(), 0.025, 0.05, 0.05))
    arm.gripper(0.0)
    _settle(arm, 1.0)
    grip = next(d for d in w.drives if d.joint == cfg.gripper.name)
    return grip, grip.motor.stall_nm * grip.servo.supply_voltage / grip.motor.volts


@pytest.mark.parametrize("name", DESK_ARMS)
def test_a_grasp_squeezes_no_harder_than_max_effort_and_stays_cool(name):
    arm = _open(name)
    try:
        cfg, w = arm.cfg, arm.sim.world
        table = cfg.safety.table_z or 0.0
        grip, full = _grasp(arm)
        servo, motor = grip.servo, grip.motor
        cube = w.object_pose("cube")
        # still standing, held (the SO-101's jaws, closing at an angle, lift it 2.4 mm)
        assert cube[2, 3] == pytest.approx(table + 0.025, abs=3e-3)
        assert servo.get("goal_position") != round(servo.position)  # stopped by the box
        # the cap, to the solver's rounding (3e-8 N m over it on the WX250s)
        assert 0.05 * full < abs(grip.torque_nm) <= cfg.gripper.max_effort * full * (1 + 1e-6)
        # the winding's steady state at this holding current (10 minutes of it, stepped:
        # the test below)
        rise = drive.HEAT_AT_STALL_C * (grip.current_a / motor.stall_a) ** 2
        assert servo.physics.ambient_c + rise < _temperature_limit(servo)
        assert not servo.hardware_error
    finally:
        arm.close(policy="hold")


# The arms with parallel fingers, the SO-101 and the Koch (flat jaw faces: armctl/data/
# physics/<arm>.toml [jaws]) pick the box up. The SO-101's home is 8.6 cm over the table and
# turns the wrist back, the Koch's 6.2 cm: they lift straight up instead.
LIFT_UP = {"so101": 0.08, "koch": 0.08}  # m


@pytest.mark.parametrize("name", DESK_ARMS)
def test_a_grasped_box_goes_up_with_the_gripper_squeezed_no_harder_than_max_effort(name):
    """Grasp the box on the table and go home (a lift of 10-24 cm; the SO-101 and Koch 8 cm
    straight up): the box rises with the tool, held where the jaws took it (its pose in the
    tool frame within 3 mm and 10 deg), the squeeze still within max_effort all the way."""
    arm = _open(name)
    try:
        w = arm.sim.world
        grip, full = _grasp(arm)
        P0, B0 = w.tool_pose(), w.object_pose("cube")
        worst = [0.0]
        arm.on_tick = lambda _res: worst.append(abs(grip.torque_nm))  # N m, every cycle
        if name in LIFT_UP:
            arm.move_relative((0.0, 0.0, LIFT_UP[name]))
        else:
            arm.home()
        _settle(arm, 0.5)
        arm.on_tick = None
        P1, B1 = w.tool_pose(), w.object_pose("cube")
        assert P1[2, 3] - P0[2, 3] > 0.05  # m: the tool went up
        assert B1[2, 3] - B0[2, 3] == pytest.approx(P1[2, 3] - P0[2, 3], abs=3e-3)  # m
        held0, held1 = np.linalg.solve(P0, B0), np.linalg.solve(P1, B1)  # tool <- box
        assert np.abs(held1[:3, 3] - held0[:3, 3]).max() < 3e-3  # m
        turn = np.degrees(np.arccos(np.clip((np.trace(held0[:3, :3].T @ held1[:3, :3]) - 1)
                                            / 2, -1.0, 1.0)))
        assert turn < 10.0  # deg
        # +0.1 %: the motor gives a little more than its duty while the box's weight and
        # swing push the fingers open against it (its back-EMF then adds)
        assert len(worst) > 20 and max(worst) <= arm.cfg.gripper.max_effort * full * 1.001
        assert not grip.servo.hardware_error
    finally:
        arm.close(policy="hold")


def _temperature_limit(servo) -> float:
    """The servo's own temperature limit register (degC)."""
    return servo.get("temperature_limit" if "temperature_limit" in servo.table.registers
                     else "max_temperature_limit")


# The heat model is the same for every servo (its constants per model); the arms with
# parallel fingers (a horn's linkage, a prismatic joint) and the SO-101's and Koch's flat jaw
# faces show it.
# While it holds still the world rests (armctl/sim/physics/world.py, REST_MOVE): the ten
# minutes cost MuJoCo the few seconds the grasp takes to settle, not 600,000 steps.
@pytest.mark.parametrize("name", DESK_ARMS)
def test_ten_simulated_minutes_of_holding_keep_the_gripper_below_its_temperature_limit(name):
    """Grasp the box, hold it ten minutes on the stepped clock and read the gripper's
    Present Temperature through the bus each minute, as a user would: it warms toward the
    winding's steady state at the holding current (first order, 300 s) and stays under the
    servo's limit, with no hardware error."""
    arm = _open(name)
    try:
        cfg, w = arm.cfg, arm.sim.world
        table = cfg.safety.table_z or 0.0
        grip, _full = _grasp(arm)
        servo = grip.servo

        def read() -> float:  # degC: the Present Temperature register, through the bus
            return arm.state().temperatures[cfg.gripper.name]

        start = read()
        temps = [start]
        for _minute in range(10):
            _settle(arm, 60.0)
            temps.append(read())
        assert temps == sorted(temps)  # it only warms while it holds
        rise = drive.HEAT_AT_STALL_C * (grip.current_a / grip.motor.stall_a) ** 2  # degC
        expect = servo.physics.ambient_c + rise * (1.0 - np.exp(-601.0 / drive.THERMAL_TAU_S))
        assert temps[-1] == pytest.approx(expect, abs=1.0)  # whole degrees on the wire
        assert temps[-1] > start + 1.0 or rise < 2.0  # the squeeze really heats it
        assert temps[-1] < _temperature_limit(servo)
        assert not servo.hardware_error
        assert w.object_pose("cube")[2, 3] == pytest.approx(table + 0.025, abs=2e-3)  # held
        # most of the hold needed no MuJoCo step (the SO-101 rests after ~112 s: its elbow
        # settles into its sag through MuJoCo's soft friction, time constant ~18 s)
        assert w.rest_steps > 450_000
    finally:
        arm.close(policy="hold")


def test_a_world_at_rest_is_not_stepped_and_gives_what_stepping_it_gives(monkeypatch):
    """The rest (no MuJoCo step while the held grasp is still) changes nothing measurable:
    35 s of holding (the PX100's grasp comes to rest after ~29 s), with and without it, end
    in the same joints (within 10 microradians: the creep left when it rests) and the
    same winding temperature (to a millidegree); a push wakes it."""
    from armctl.sim.physics import world as world_module

    def hold(rest: bool) -> tuple[np.ndarray, float, int, object]:
        if not rest:
            monkeypatch.setattr(world_module, "REST_MOVE", -1.0)  # never at rest
        arm = _open("px100")
        try:
            grip, _full = _grasp(arm)
            _settle(arm, 34.0)
            w = arm.sim.world
            q = np.array([w.joint_q(b.name) for b in w.spec.bodies])
            return q, grip.servo.temperature, w.rest_steps, arm
        finally:
            if not rest:
                arm.close(policy="hold")
            monkeypatch.undo()

    q1, t1, resting, arm = hold(True)
    try:
        q0, t0, never, _ = hold(False)
        assert never == 0 and resting > 3_000
        assert np.abs(q1 - q0).max() < 1e-5  # rad (measured 3.2e-6)
        assert t1 == pytest.approx(t0, abs=1e-3)  # degC
        w = arm.sim.world
        z = w.tool_pose()[2, 3]
        w.push("wrist_angle", (0.0, 0.0, -10.0), 0.2)  # N, s
        before = w.rest_steps
        _settle(arm, 0.2)
        assert w.rest_steps == before  # stepped while pushed
        assert w.tool_pose()[2, 3] < z - 1e-5  # m: and it gave
    finally:
        arm.close(policy="hold")


@pytest.mark.parametrize("name", ["so101", "px100"])
def test_moves_one_after_another_never_lower_a_sagging_arm(name):
    # a move that ends short by its sag keeps the goal it was given: goal = present would
    # let the arm sink by one sag more at every move (the SO-101's tool went 74 -> 62 -> 50
    # -> 40 mm over the table in three base turns)
    arm = _open(name)
    try:
        q = arm.cfg.pose("home")
        arm.move_joints(q)
        _settle(arm, 1.0)
        first = arm.pose()[2, 3]
        for pan in (0.3, -0.3, 0.0, 0.3):
            arm.move_joints(np.r_[q[0] + pan, q[1:]])
            _settle(arm, 0.5)
            assert arm.pose()[2, 3] == pytest.approx(first, abs=2e-3)
    finally:
        arm.close(policy="hold")
