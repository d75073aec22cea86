"""How fast the physics simulator runs: stepped speed, served real-time factor, open time.

    PYTHONPATH=. python3 tools/bench_physics.py [--arm koch] [--seconds 5]

1. stepped: the world alone (every servo's firmware loop + MuJoCo, 1 kHz), the gripper
   holding a box, on the stepped clock: simulated seconds per wall second; then the same
   with the host's control loop on top (an Arm on the stepped clock moving joints); the
   kinematic simulator's figure beside it as the reference.
2. served: the arm on the real-time clock as `armctl sim serve --physics` runs it (wire
   timing on), driven by a move: the share of each real second the physics needs (under 1 =
   it keeps real time) and the real-time factor that leaves.
3. open: Arm.open(physics=True) in a fresh interpreter, imports included and after them.

Needs the [physics] extra. Numbers depend on the machine (and on what else runs on it: the
load average is printed); nothing here is a test.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def _grip_box(arm) -> None:
    from armctl.motion.sim_factory import box_between_jaws

    table = arm.cfg.safety.table_z or 0.0
    arm.gripper(1.0)
    arm.move_relative((0.0, 0.0, table + 0.035 - arm.pose()[2, 3]))
    arm.sim.world.place("box", box_between_jaws(arm.cfg, arm.sim.world, arm.joints(), 0.025,
                                                0.05, 0.05))
    arm.gripper(0.0)


def stepped(name: str, seconds: float) -> None:
    from armctl import Arm
    from armctl.clock import SimClock

    arm = Arm.open(name, clock=SimClock(), physics=True)
    try:
        _grip_box(arm)
        w, clock = arm.sim.world, arm.sim.clock
        n = len(w.drives)
        t, rested = time.perf_counter(), w.rest_steps
        clock.advance(seconds)
        w.advance_to(clock.now())
        wall = time.perf_counter() - t
        rested = (w.rest_steps - rested) * 1e-3  # s the world was at rest, not stepped
        print(f"stepped, world only ({name}, {n} servos, gripper holding a box): "
              f"{seconds / wall:.1f}x real time ({seconds:g} s simulated in {wall:.2f} s, "
              f"{rested:.1f} s of it at rest)")
        # the ceiling: MuJoCo's own step of the same model, no servo in the loop
        import mujoco

        d = mujoco.MjData(w.model)
        d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = w.data.qpos, w.data.qvel, w.data.act, \
            w.data.ctrl
        steps = round(seconds / w.model.opt.timestep)
        t = time.perf_counter()
        mujoco.mj_step(w.model, d, steps)
        ceiling = time.perf_counter() - t
        print(f"  reference, MuJoCo's mj_step alone on that model: "
              f"{seconds / ceiling:.1f}x real time")
    finally:
        arm.close(policy="hold")
    for physics in (True, False):
        arm = Arm.open(name, clock=SimClock(), physics=physics)
        try:
            q = arm.joints().copy()
            q[0] += 0.5
            c0, t = arm.sim.clock.now(), time.perf_counter()
            arm.move_joints(q)
            sim_s, wall = arm.sim.clock.now() - c0, time.perf_counter() - t
            label = "physics" if physics else "kinematic (reference)"
            print(f"stepped, control loop + {label}: {sim_s / wall:.1f}x real time "
                  f"({sim_s:.2f} s move in {wall:.2f} s)")
        finally:
            arm.close(policy="hold")


def served(name: str, seconds: float) -> None:
    from armctl.cli.sim_cmds import build_sim
    from armctl.config import load_config

    sim = build_sim(load_config(name), wire_timing=True, physics=True)
    w = sim.world
    spent = 0.0
    advance = w.advance_to

    def timed(now: float) -> None:
        nonlocal spent
        t = time.perf_counter()
        advance(now)
        spent += time.perf_counter() - t

    w.advance_to = timed
    for d in w.drives:  # hold the arm up while the host connects (the real clock runs)
        d.servo.set("torque_enable", 1)
    try:
        from armctl import Arm

        arm = Arm.open(name, port=sim.url, clock=sim.clock, torque=True)
        try:
            t0, s0 = time.perf_counter(), spent
            q = arm.joints().copy()
            q[0] += 0.5  # the base turns: the sagged pose keeps its height and reach
            arm.move_joints(q)
            end = time.perf_counter() + max(0.0, seconds - (time.perf_counter() - t0))
            while time.perf_counter() < end:
                arm.joints()
                time.sleep(0.02)
            wall = time.perf_counter() - t0
            load = (spent - s0) / wall
            print(f"served, real-time clock, wire timing ({name}): physics takes "
                  f"{load * 100:.0f} % of each real second -> real-time factor "
                  f"{1 / load:.1f} ({wall:.1f} s)")
        finally:
            arm.close(policy="hold")
    finally:
        sim.close()


def open_time(name: str) -> None:
    def fresh(physics: bool) -> list[str]:
        load = ("from armctl.sim.physics.world import load_mujoco; load_mujoco(); "
                if physics else "")
        code = ("import time; t0 = time.perf_counter(); from armctl import Arm; "
                f"from armctl.clock import SimClock; import armctl.config; {load}"
                "t1 = time.perf_counter(); "
                f"arm = Arm.open({name!r}, clock=SimClock(), physics={physics}); "
                "t2 = time.perf_counter(); arm.close(policy='hold'); "
                "print(f'{t2 - t0:.2f} {t2 - t1:.2f}')")
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout.split()
    phys, kin = fresh(True), fresh(False)
    print(f"open Arm(physics=True) ({name}): {phys[0]} s with imports, {phys[1]} s after them "
          f"(target: under 2 s); kinematic (reference): {kin[0]} s, {kin[1]} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="koch", help="a desk arm with a gripper (default koch)")
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per figure")
    a = ap.parse_args()
    print(f"load average (1 min) {os.getloadavg()[0]:.1f} on {os.cpu_count() or 0} cores")
    stepped(a.arm, a.seconds)
    served(a.arm, a.seconds)
    open_time(a.arm)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
