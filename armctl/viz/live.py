"""``armctl view``: a live 3D view of the arm in the browser (the ``[viz]`` extra: viser).

:class:`LiveView` is the scene (usable from any program, e.g. a jog loop in the same
process: ``view.update(q, goal=q_goal)``); :func:`serve` is the command: it opens the arm
through the Arm API, reads the present joints at ``rate_hz`` and mirrors them.

Safety: the server binds to 127.0.0.1 unless the user names another address. On a real
port the arm is opened with torque untouched and nothing is ever written: the view only
reads. Only on the simulator does the page offer joint sliders, which move the simulated
arm through the normal limited Arm API.
"""

from __future__ import annotations

import contextlib
import io
import sys

import numpy as np

from armctl.clock import Rate
from armctl.errors import ArmctlError
from armctl.viz.geometry import STATUS_COLOURS, limit_status, reach_estimate

LOOPBACK = {"127.0.0.1", "localhost", "::1"}


def require_viser():
    """Import viser or explain how to get it."""
    try:
        import viser
    except ImportError as exc:
        raise ArmctlError("the live view needs viser: pip install 'armctl-servos[viz]'") from exc
    return viser


def _wxyz(R: np.ndarray) -> np.ndarray:
    from armctl.kinematics.spatial import matrix_to_quat

    x, y, z, w = matrix_to_quat(R)
    return np.array([w, x, y, z])


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


class LiveView:
    """A viser scene of one chain: links, joint frames (coloured by limit status), the
    tool frame, a goal ghost, the table grid, and a text panel with the joint values.

    World frame, metres. ``port=0`` picks a free port (see :attr:`url`).
    """

    def __init__(self, chain, *, host: str = "127.0.0.1", port: int = 8080,
                 title: str = "armctl", table_z: float = 0.0, soft_limits=None, bodies=(),
                 joint_table: bool = True):
        """``bodies``: collision shapes to draw (:class:`armctl.kinematics.geometry.Body`,
        e.g. :func:`armctl.motion.safety.collision_bodies`), moving with their frames.
        ``joint_table``: the text panel of joint values, rewritten on every update (a page
        with its own status leaves it out: each rewrite re-lays out the page's controls)."""
        viser = require_viser()
        self.chain = chain
        self.soft_limits = soft_limits
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner regardless
            self.server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        self.reach = reach_estimate(chain)
        scene = self.server.scene
        # cheap to render (many pages render in software, without a GPU): no shadow pass,
        # no environment map (its lighting prefilter is slow at load); the default lights
        scene.configure_default_lights(True, cast_shadow=False)
        scene.configure_environment_map(None)
        self.shapes: list = []  # the collision shapes' scene handles
        base = np.asarray(chain.base, dtype=float)
        # the camera frames the arm (viser's default looks at a 10 m scene)
        centre = base[:3, 3] + base[:3, :3] @ np.array([0.0, 0.0, 0.3 * self.reach])
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.position = tuple(
            centre + base[:3, :3] @ (self.reach * np.array([1.1, -1.1, 0.8])))
        scene.add_grid("/table", width=2.5 * self.reach, height=2.5 * self.reach,
                       cell_size=0.05 if self.reach < 1.0 else 0.1,
                       position=base[:3, :3] @ np.array([0.0, 0.0, table_z]) + base[:3, 3],
                       wxyz=_wxyz(base[:3, :3]))
        L = 0.06 * self.reach
        self._joints = [
            scene.add_frame(f"/arm/{name}", axes_length=L, axes_radius=L / 15,
                            origin_radius=L / 5)
            for name in chain.joint_names
        ]
        self._tool = scene.add_frame("/arm/tool", axes_length=2 * L, axes_radius=L / 10)
        scene.add_frame("/arm/base", show_axes=False, position=base[:3, 3],
                        wxyz=_wxyz(base[:3, :3]))
        # the nodes of Chain.fk_frames: base, joints, tool (what carries shapes and links)
        nodes = ["/arm/base", *(f"/arm/{n}" for n in chain.joint_names), "/arm/tool"]
        # a revolute chain's links are rigid in the frame before them: drawn once under that
        # frame's node, they move with it and nothing is sent per link (else redrawn per update)
        self._rigid_links = all(t == "revolute" for t in chain.joint_types)
        if self._rigid_links:
            F = np.asarray(chain.fk_frames(chain.mid()), dtype=float)
            for k in range(len(F) - 1):
                end = np.linalg.solve(F[k], F[k + 1][:, 3])[:3]
                scene.add_line_segments(f"{nodes[k]}/link", np.array([[[0.0, 0.0, 0.0], end]]),
                                        colors=(64, 64, 64), thickness=0.012 * self.reach)
        if bodies:
            from armctl.viz.shapes import add_bodies

            self.shapes = add_bodies(scene, bodies, nodes)
        self._status: list[str | None] = [None] * chain.dof  # the joint colours now shown
        self._goal = scene.add_frame("/goal", axes_length=1.5 * L, axes_radius=L / 20,
                                     visible=False)
        self._target = scene.add_icosphere("/target", radius=L / 4, color=(214, 39, 40),
                                           visible=False)
        self._text = None
        if joint_table:
            with self.server.gui.add_folder("joints"):
                self._text = self.server.gui.add_markdown("")
        self.q: np.ndarray | None = None
        self.update(chain.mid())

    @property
    def url(self) -> str:
        host = self.server.get_host()
        shown = "127.0.0.1" if host in {"0.0.0.0", "localhost"} else host
        return f"http://{shown}:{self.server.get_port()}"

    def update(self, q, *, goal=None, target=None) -> None:
        """Show joints ``q`` (rad/m); ``goal`` (a joint vector) as a ghost tool frame;
        ``target`` (4x4 world pose or 3-vector, m) as a red marker."""
        q = np.asarray(q, dtype=float).reshape(-1)
        frames = np.asarray(self.chain.fk_frames(q), dtype=float)
        status = limit_status(q, self.chain.limits, self.soft_limits)
        with self.server.atomic():
            for k, (handle, T, st) in enumerate(zip(self._joints, frames[1:-1], status)):
                handle.position = T[:3, 3]
                handle.wxyz = _wxyz(T[:3, :3])
                if self._status[k] != st:  # sent only when it changes
                    self._status[k] = st
                    handle.origin_color = _rgb(STATUS_COLOURS[st])
            self._tool.position = frames[-1][:3, 3]
            self._tool.wxyz = _wxyz(frames[-1][:3, :3])
            if not self._rigid_links:
                pts = frames[:, :3, 3]
                segments = np.stack([pts[:-1], pts[1:]], axis=1)
                self.server.scene.add_line_segments("/arm/links", segments, colors=(64, 64, 64),
                                                    thickness=0.012 * self.reach)
            if goal is not None:
                G = np.asarray(self.chain.fk(np.asarray(goal, dtype=float)), dtype=float)
                self._goal.position, self._goal.wxyz = G[:3, 3], _wxyz(G[:3, :3])
            self._goal.visible = goal is not None
            if target is not None:
                t = np.asarray(target, dtype=float)
                self._target.position = t[:3, 3] if t.shape == (4, 4) else t.reshape(3)
            self._target.visible = target is not None
        if self._text is not None:
            self._text.content = self._joint_table(q, status, frames[-1])
        self.q = q

    def show_jog(self, snapshot) -> None:
        """Show a jog tick (:class:`armctl.jog.controller.JogSnapshot`: ``q`` present joints,
        ``q_goal`` the goal just sent): the arm at ``q``, the goal as the ghost frame and its
        tool position as the target marker. One call per screen refresh is enough."""
        goal = getattr(snapshot, "q_goal", None)
        target = None
        if goal is not None:
            target = np.asarray(self.chain.fk(np.asarray(goal, dtype=float)))[:3, 3]
        self.update(snapshot.q, goal=goal, target=target)

    def _joint_table(self, q, status, tool) -> str:
        rows = ["| joint | value | |", "|---|---:|---|"]
        for name, kind, v, st in zip(self.chain.joint_names, self.chain.joint_types, q, status):
            value = f"{v * 1000:.1f} mm" if kind == "prismatic" else f"{np.degrees(v):.1f}°"
            rows.append(f"| {name} | {value} | {'' if st == 'ok' else st} |")
        x, y, z = tool[:3, 3] * 1000
        rows.append(f"\ntool x {x:.1f} y {y:.1f} z {z:.1f} mm")
        return "\n".join(rows)

    def close(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


def _add_sliders(view: LiveView, arm) -> list:
    """Joint sliders (simulator only): moving one sends a limited move to the sim arm."""
    sliders = []
    soft = np.stack([arm.soft_lower, arm.soft_upper], axis=1)
    with view.server.gui.add_folder("move (simulator)"):
        for i, name in enumerate(arm.names):
            lo, hi = soft[i]
            scale = 1000.0 if arm.types[i] == "prismatic" else 180.0 / np.pi
            at = 0.0 if view.q is None else float(view.q[i])  # rad / m; no reading yet: 0
            s = view.server.gui.add_slider(name, min=float(lo * scale), max=float(hi * scale),
                                           step=0.5, initial_value=at * scale)
            sliders.append((s, scale))

    def on_change(_event) -> None:
        goal = np.array([s.value / scale for s, scale in sliders])
        arm.move_joints(goal, wait=False)

    for s, _ in sliders:
        s.on_update(on_change)
    return sliders


def mirror(view: LiveView, arm, *, show_goal: bool) -> np.ndarray:
    """One refresh: read the arm's present joints (and its goal) and show them."""
    q = arm.joints()
    goal = arm.executor.goal if show_goal else None
    view.update(q, goal=goal)
    return q


def serve(config, *, port: str = "sim", host: str = "127.0.0.1", http_port: int = 8080,
          rate_hz: float = 20.0, duration: float | None = None, stream=None) -> int:
    """Run the live view of ``config`` on arm ``port`` until Ctrl-C (or ``duration`` s)."""
    require_viser()
    from armctl.arm import Arm
    from armctl.config import load_config

    stream = stream or sys.stdout
    cfg = load_config(config)
    if host not in LOOPBACK:
        print(f"armctl: warning: serving on {host}: anyone who can reach this machine can see "
              "the view", file=sys.stderr)
    simulated = port == "sim"
    arm = Arm.open(cfg, port, torque=simulated)  # a real arm is only read, never written
    soft = np.array([j.soft_limits for j in cfg.joints], dtype=float)
    table_z = cfg.safety.table_z if cfg.safety.table_z is not None else 0.0
    view = None
    try:
        view = LiveView(cfg.chain, host=host, port=http_port, title=f"armctl {cfg.name}",
                        table_z=table_z, soft_limits=soft)
        view.update(arm.joints())
        if simulated:
            _add_sliders(view, arm)
        print(f"live view of {cfg.name} on {view.url} (port {port}); Ctrl-C to stop",
              file=stream, flush=True)
        rate = Rate(rate_hz)  # a refresh of the page: wall time, whatever the arm's clock
        end = None if duration is None else rate.clock.now() + duration
        while end is None or rate.clock.now() < end:
            mirror(view, arm, show_goal=simulated)
            rate.sleep()
    except KeyboardInterrupt:
        pass
    finally:
        if view is not None:
            view.close()
        arm.close()
    return 0
