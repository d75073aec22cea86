"""Real signals to a real process: Ctrl-C and SIGTERM run the exit policy; a second Ctrl-C
while parking holds at once."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

# Printed by a child once its goals have really left where they started: the parent signals
# then, not after a fixed delay (which a loaded machine can outrun either way).
ANNOUNCE = textwrap.dedent("""
    def announce_motion(word):
        start = []
        def on_tick(tick):
            if not start:
                start.append(tick.goal.copy())
            elif start[0] is not None and abs(tick.goal - start[0]).max() > 0.01:
                start[0] = None
                print(word, flush=True)
        return on_tick
""")

CHILD = ANNOUNCE + textwrap.dedent("""
    import sys, numpy as np
    from armctl import Arm
    policy = sys.argv[1]
    arm = Arm.open("so101", port="sim", on_exit=policy, sim_speed=1.0)
    servos = arm.sim.bus.all_servos()
    try:
        with arm:
            q = np.asarray(arm.cfg.poses["home"]) + np.array([1.2, 0, 0, 0, 0])
            print("READY", flush=True)
            arm.on_tick = announce_motion("MOVING")
            arm.move_joints(q, speed=0.1)   # slow: still moving when the signal comes
            print("FINISHED", flush=True)
    except KeyboardInterrupt:
        print("INTERRUPTED", flush=True)
    finally:
        print("TORQUE", [s.torque for s in servos], flush=True)
""")

PARK_CHILD = ANNOUNCE + textwrap.dedent("""
    import sys
    from armctl import Arm
    arm = Arm.open("so101", port="sim", on_exit="park_then_release", sim_speed=1.0)
    servos = arm.sim.bus.all_servos()
    print("PARKING", flush=True)
    arm.on_tick = announce_motion("PARK-MOVING")
    print("RESULT", arm.close(), flush=True)
    print("TORQUE", [s.torque for s in servos], flush=True)
""")


def _spawn(code, *args, tmp_path):
    env = dict(os.environ, ARMCTL_LOCK_DIR=str(tmp_path))
    # A shell without job control starts background jobs with SIGINT ignored, and Python
    # leaves an ignored SIGINT ignored: give the child the default, as a terminal would.
    return subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for(proc, word, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if word in line:
            return
        if not line:  # the child ended without it
            break
    raise AssertionError(f"child never printed {word}")


def test_ctrl_c_runs_release_policy(tmp_path):
    proc = _spawn(CHILD, "release", tmp_path=tmp_path)
    _wait_for(proc, "READY")
    _wait_for(proc, "MOVING")  # the slow move is under way
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert "INTERRUPTED" in out and "FINISHED" not in out, err
    assert "TORQUE [False, False, False, False, False, False]" in out


def test_sigterm_runs_the_policy_too(tmp_path):
    proc = _spawn(CHILD, "release", tmp_path=tmp_path)
    _wait_for(proc, "READY")
    _wait_for(proc, "MOVING")  # the slow move is under way
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "TORQUE [False, False, False, False, False, False]" in out


def test_second_ctrl_c_while_parking_holds(tmp_path):
    proc = _spawn(PARK_CHILD, tmp_path=tmp_path)
    _wait_for(proc, "PARKING")
    _wait_for(proc, "PARK-MOVING")  # the park (about 1.5 s in real time) is under way
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert "RESULT hold: parking interrupted" in out, out + err
    assert "TORQUE [True, True, True, True, True, True]" in out


# ---------------------------------------------------------------- a signal never cuts a write
# In-process: the signal is sent from inside the simulated bus's exchange (on the main thread,
# as a real signal would land while the bytes are on the wire).

def _signal_inside(sim, when, signum=signal.SIGTERM):
    """From the first exchange ``when(data)`` picks, send ``signum`` to this process before
    the servos answer; returns a record of whether that exchange got its answer back."""
    seen = {"sent": False, "answered": False}
    inner = sim.bus.exchange

    def exchange(data, **kw):
        if not seen["sent"] and when(bytes(data)):
            seen["sent"] = True
            os.kill(os.getpid(), signum)
            reply = inner(data, **kw)
            seen["answered"] = True
            return reply
        return inner(data, **kw)

    sim.bus.exchange = exchange
    return seen


def _torque_off_packet(data: bytes) -> bool:
    # STS: a sync write (0x83) to torque_enable (address 40) with every value 0
    return len(data) > 7 and data[4] == 0x83 and data[5] == 40 and not any(data[8:-1:2])


def test_a_signal_during_the_exit_policy_neither_cuts_nor_stops_it(open_sim):
    box = {}
    arm, _tap = open_sim("so101", on_exit="release",
                         setup=lambda sim: box.update(seen=_signal_inside(sim, _torque_off_packet)))
    assert arm.close().startswith("release")  # no SystemExit out of the policy
    assert box["seen"] == {"sent": True, "answered": True}
    assert not any(s.torque for s in arm.sim.bus.all_servos())


def test_a_signal_mid_exchange_ends_the_move_after_the_reply(open_sim):
    import numpy as np

    box = {}
    arm, _tap = open_sim("so101", on_exit="release",
                         setup=lambda sim: box.update(calls=0))
    goal = np.asarray(arm.cfg.poses["home"]) + np.array([0.5, 0, 0, 0, 0])

    def tick(result):  # once the move is under way, the next exchange carries the signal
        if box["calls"] == 0:
            box["calls"] = 1
            box["seen"] = _signal_inside(arm.sim, lambda data: True, signal.SIGHUP)

    arm.on_tick = tick
    try:
        arm.move_joints(goal, speed=0.2)
    except SystemExit as exc:
        box["code"] = exc.code
    assert box.get("code") == 128 + signal.SIGHUP
    assert box["seen"] == {"sent": True, "answered": True}
    assert arm.close().startswith("release")
