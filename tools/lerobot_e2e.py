"""LeRobot's own commands driving armctl arms on the simulator, end to end, with numbers.

Run it in a Python that has LeRobot and the two armctl plugins installed (see
integrations/lerobot/README.md):

    python tools/lerobot_e2e.py teleoperate   # lerobot-teleoperate, leader -> follower
    python tools/lerobot_e2e.py record        # lerobot-record, a one-episode local dataset

Two simulated SO-101s are served on pseudo-terminals (``armctl sim serve`` does the same for
one arm): a leader whose servos a scripted "hand" moves while torque is off, and a follower.
LeRobot opens both devices through the plugins (``--robot.type=armctl`` on the follower's
device, ``--teleop.type=armctl_leader`` on the leader's). The hand moves each joint for a few
seconds (at most 4 s, at most half the run) and then holds; when LeRobot has exited, the
follower's final joints are compared with the leader's, read from the simulated servos.
Printed: the follower's largest joint error (deg), armctl's control-loop rate held during the
run (Hz, p50 / p99 period, overruns) and LeRobot's own loop rate. All HF/LeRobot folders are
temporary. Exit code 0 when the follower ended within 1 deg of the leader (and, for
``record``, the dataset was written). The last line of output is a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HAND_AMPLITUDE_DEG = 15.0  # each joint swings this much around where it started
HAND_PERIOD_S = 3.0


def move_for(seconds: float) -> float:
    """How long the hand moves in a run of ``seconds``: the rest is for the follower to settle
    (at least half the run, so a loaded machine's slower loop still gets there)."""
    return max(1.0, min(4.0, seconds / 2.0))


# ------------------------------------------------------------------------- the hand side
def serve(folder: Path, arm: str, move_for: float) -> int:
    """Serve a leader and a follower on ptys in ``folder``; move the leader by hand for
    ``move_for`` s once the follower's torque is on; on SIGTERM print both arms' joints."""
    from armctl.cli.sim_cmds import build_sim
    from armctl.config import load_config
    from armctl.servos.calibration import Calibration
    from armctl.sim.pty import PtyBridge

    cfg = load_config(arm)
    cal = Calibration.from_config(cfg)
    leader, follower = build_sim(cfg), build_sim(cfg)
    bridges = [PtyBridge(leader.bus, link=folder / "leader").start(),
               PtyBridge(follower.bus, link=folder / "follower").start()]
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    entries = list(cal.joints)
    start = {e.servo_id: leader.bus.servo(e.servo_id).position for e in entries}
    print("ready", flush=True)
    t0 = None
    while not done.wait(0.01):
        if t0 is None:
            if all(follower.bus.servo(e.servo_id).torque for e in entries):
                t0 = time.monotonic()
            continue
        t = min(time.monotonic() - t0, move_for)
        for k, e in enumerate(entries):
            servo = leader.bus.servo(e.servo_id)
            if servo.torque:  # the leader plugin turns torque off first; a hand waits for it
                continue
            swing = math.radians(HAND_AMPLITUDE_DEG) * math.sin(2 * math.pi * t / HAND_PERIOD_S
                                                                + k)
            servo.move_by_hand(start[e.servo_id] + swing / abs(e.calibration.q_per_tick))
    out = {}
    span = cal.gripper_span(cfg.gripper) if cfg.gripper is not None else (0.0, 0.0)
    for e in entries:
        moved = e.calibration.to_q(leader.bus.servo(e.servo_id).position) - \
            e.calibration.to_q(start[e.servo_id])
        lq = e.calibration.to_q(leader.bus.servo(e.servo_id).position)
        fq = e.calibration.to_q(follower.bus.servo(e.servo_id).position)
        wanted = lq
        if cfg.gripper is not None and e.name == cfg.gripper.name:
            # the leader's opening (0..1 of its span) is what the follower takes: a hand that
            # squeezes the leader past its closed end asks the follower for closed, no further
            wanted = min(max(lq, min(span)), max(span))
        out[e.name] = {"leader_deg": math.degrees(lq), "follower_deg": math.degrees(fq),
                       "wanted_deg": math.degrees(wanted),
                       "leader_moved_deg": math.degrees(moved)}
    print(json.dumps({"joints": out, "moved": t0 is not None}), flush=True)
    for b in bridges:
        b.stop()
    leader.close()
    follower.close()
    return 0


# ----------------------------------------------------------------------- LeRobot's side
def _lerobot_command(name: str) -> str:
    exe = shutil.which(name) or str(Path(sys.executable).with_name(name))
    if not Path(exe).exists():
        raise SystemExit(f"{name} not found: install LeRobot and the armctl plugins next to "
                         "this Python (integrations/lerobot/README.md)")
    return exe


def _env(folder: Path) -> dict[str, str]:
    env = dict(os.environ)
    for key, sub in (("HF_HOME", "hf"), ("HF_LEROBOT_HOME", "lerobot"),
                     ("HF_LEROBOT_CALIBRATION", "calibration")):
        env[key] = str(folder / sub)
    env["HF_HUB_OFFLINE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def run(mode: str, arm: str, seconds: float, fps: int, keep: Path | None) -> dict:
    folder = Path(keep or tempfile.mkdtemp(prefix="armctl-lerobot-"))
    folder.mkdir(parents=True, exist_ok=True)
    hand = subprocess.Popen([sys.executable, __file__, "serve", str(folder), "--arm", arm,
                             "--move-for", str(move_for(seconds))],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert hand.stdout is not None
        if hand.stdout.readline().strip() != "ready":
            raise SystemExit("the simulated arms did not start")
        common = ["--robot.type=armctl", f"--robot.arm={arm}",
                  f"--robot.port={folder / 'follower'}", "--robot.id=follower",
                  "--teleop.type=armctl_leader", f"--teleop.arm={arm}",
                  f"--teleop.port={folder / 'leader'}", "--teleop.id=leader"]
        if mode == "teleoperate":
            cmd = [_lerobot_command("lerobot-teleoperate"), *common, f"--fps={fps}",
                   f"--teleop_time_s={seconds}"]
        else:
            cmd = [_lerobot_command("lerobot-record"), *common,
                   "--dataset.repo_id=local/armctl_sim", f"--dataset.root={folder / 'dataset'}",
                   "--dataset.num_episodes=1", f"--dataset.episode_time_s={seconds}",
                   "--dataset.reset_time_s=0", f"--dataset.fps={fps}",
                   "--dataset.single_task=follow the leader", "--dataset.push_to_hub=false",
                   "--dataset.video=false", "--dataset.no_stamp=true", "--display_data=false",
                   "--play_sounds=false"]
        started = time.monotonic()
        proc = subprocess.run(cmd, env=_env(folder), capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, timeout=300)
        wall = time.monotonic() - started
    finally:
        hand.send_signal(signal.SIGTERM)
        final_line = hand.communicate(timeout=30)[0].strip().splitlines()
    log = proc.stdout + proc.stderr
    (folder / f"{mode}.log").write_text(log)
    joints = json.loads(final_line[-1])["joints"] if final_line else {}
    errors = {n: abs(v["follower_deg"] - v.get("wanted_deg", v["leader_deg"]))
              for n, v in joints.items()}
    loop = re.search(r"armctl loop: (\d+) cycles at ([\d.]+) Hz \(target (\d+) Hz\), period "
                     r"p50 ([\d.]+) ms p99 ([\d.]+) ms, (\d+) overruns", log)
    summary = {
        "mode": mode, "exit_code": proc.returncode, "wall_s": round(wall, 1),
        "max_follower_error_deg": round(max(errors.values()), 3) if errors else None,
        "worst_joint": max(errors, key=errors.get) if errors else None,
        "leader_swing_deg": HAND_AMPLITUDE_DEG, "fps": fps,
        "leader_moved_deg": round(max((abs(v["leader_moved_deg"]) for v in joints.values()),
                                      default=0.0), 2), "log": str(folder / f"{mode}.log"),
    }
    if loop:
        summary.update(armctl_cycles=int(loop[1]), armctl_rate_hz=float(loop[2]),
                       armctl_target_hz=int(loop[3]), armctl_p50_ms=float(loop[4]),
                       armctl_p99_ms=float(loop[5]), armctl_overruns=int(loop[6]))
    lerobot_rates = [float(x) for x in re.findall(r"loop time: [\d.]+ms \((\d+) Hz\)", log)]
    if lerobot_rates:
        lerobot_rates.sort()
        summary["lerobot_loop_hz_median"] = lerobot_rates[len(lerobot_rates) // 2]
    if mode == "record":
        info = folder / "dataset" / "meta" / "info.json"
        meta = json.loads(info.read_text()) if info.is_file() else {}
        summary["dataset_frames"] = meta.get("total_frames", 0)
        summary["dataset_episodes"] = meta.get("total_episodes", 0)
        summary["dataset_features"] = sorted(meta.get("features", {}))
    return summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("serve", help="(internal) serve the leader and follower ptys")
    s.add_argument("folder", type=Path)
    s.add_argument("--arm", default="so101")
    s.add_argument("--move-for", type=float, default=4.0)
    for name in ("teleoperate", "record"):
        r = sub.add_parser(name)
        r.add_argument("--arm", default="so101", help="bundled armctl config (default so101)")
        r.add_argument("--seconds", type=float, default=10.0, help="LeRobot's run time (s)")
        r.add_argument("--fps", type=int, default=30, help="LeRobot's loop rate (Hz)")
        r.add_argument("--keep", type=Path, default=None, help="folder to keep logs and data")
    args = p.parse_args(argv)
    if args.mode == "serve":
        return serve(args.folder, args.arm, args.move_for)
    summary = run(args.mode, args.arm, args.seconds, args.fps, args.keep)
    print(f"{args.mode} on the simulator ({args.arm}): LeRobot exit code "
          f"{summary['exit_code']}, {summary['wall_s']} s")
    if summary.get("armctl_rate_hz"):
        print(f"armctl loop: {summary['armctl_rate_hz']:.1f} Hz held of "
              f"{summary['armctl_target_hz']} Hz (p50 {summary['armctl_p50_ms']:.1f} ms, p99 "
              f"{summary['armctl_p99_ms']:.1f} ms, {summary['armctl_overruns']} overruns)")
    if summary.get("lerobot_loop_hz_median"):
        print(f"LeRobot loop: {summary['lerobot_loop_hz_median']:.0f} Hz median "
              f"(asked {summary['fps']} Hz)")
    print(f"follower vs leader at the end: {summary['max_follower_error_deg']} deg max "
          f"({summary['worst_joint']}), after a +-{HAND_AMPLITUDE_DEG:g} deg swing (leader "
          f"{summary['leader_moved_deg']} deg from its start at the end)")
    if args.mode == "record":
        print(f"dataset: {summary['dataset_episodes']} episode(s), "
              f"{summary['dataset_frames']} frame(s)")
    print(json.dumps(summary))
    ok = summary["exit_code"] == 0 and (summary["max_follower_error_deg"] or 99) < 1.0
    if args.mode == "record":
        ok = ok and summary["dataset_frames"] > 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
