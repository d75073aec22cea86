"""MuJoCo's contacts (the `[physics]` extra) agree with armctl's collision verdicts on the same
shapes: on random SO-101 configurations among a box, a cylinder, a sphere and the table, every
checked pair more than 1 mm into each other is a MuJoCo contact and none more than 1 mm apart
is."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.config import load_config
from armctl.config_types import Obstacle
from armctl.kinematics.geometry import Box, Capsule, Cylinder, HalfSpace, Sphere, posed
from armctl.motion.safety import CollisionGuard

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the [physics] extra")

BAND = 1e-3  # m: verdicts are compared outside it
N = 150


def _frame_z(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``axis`` (unit)."""
    x = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(axis, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(axis, x), axis], axis=1)


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _world_pose(shape) -> tuple[np.ndarray, np.ndarray]:
    """(position, rotation) of a world-posed shape's MuJoCo geom (capsules along z)."""
    if isinstance(shape, Capsule):
        a, b = np.asarray(shape.a), np.asarray(shape.b)
        if np.linalg.norm(b - a) < 1e-9:
            return a, np.eye(3)
        return (a + b) / 2, _frame_z((b - a) / np.linalg.norm(b - a))
    if isinstance(shape, Sphere):
        return np.asarray(shape.center), np.eye(3)
    if isinstance(shape, HalfSpace):
        n = np.asarray(shape.normal) / np.linalg.norm(shape.normal)
        return n * shape.offset, _frame_z(n)
    return np.asarray(shape.center), np.asarray(shape.rotation)


def _geom(shape, name: str, pose: str = "") -> str:
    if isinstance(shape, Capsule):
        half = float(np.linalg.norm(np.subtract(shape.b, shape.a))) / 2
        if half < 1e-9:
            return f'<geom name="{name}" type="sphere" size="{shape.radius}" {pose}/>'
        return f'<geom name="{name}" type="capsule" size="{shape.radius} {half}" {pose}/>'
    if isinstance(shape, Sphere):
        return f'<geom name="{name}" type="sphere" size="{shape.radius}" {pose}/>'
    if isinstance(shape, Box):
        h = " ".join(str(v / 2) for v in shape.size)
        return f'<geom name="{name}" type="box" size="{h}" {pose}/>'
    if isinstance(shape, Cylinder):
        return (f'<geom name="{name}" type="cylinder" size="{shape.radius} {shape.length / 2}" '
                f'{pose}/>')
    return f'<geom name="{name}" type="plane" size="0 0 1" {pose}/>'


def _model(guard: CollisionGuard):
    """One MuJoCo model: each moving shape in a free body of its own (posed per configuration
    through qpos), the fixed ones in the world body."""
    world, bodies = [], []
    for k, s in enumerate(guard.model.shapes):
        if guard.model.body_of(k).frame is None:
            p, R = _world_pose(s)
            q = _quat(R)
            world.append(_geom(s, f"g{k}", f'pos="{p[0]} {p[1]} {p[2]}" '
                                           f'quat="{q[0]} {q[1]} {q[2]} {q[3]}"'))
        else:
            bodies.append(f'<body name="b{k}"><freejoint/>{_geom(s, f"g{k}")}</body>')
    xml = ('<mujoco><option><flag filterparent="disable" gravity="disable"/></option>'
           f'<worldbody>{"".join(world)}{"".join(bodies)}</worldbody></mujoco>')
    return mujoco.MjModel.from_xml_string(xml)


def test_mujoco_contacts_agree_with_the_verdicts_outside_the_band():
    cfg = load_config("so101")
    scene = [Obstacle("block", Box((0.2, 0.05, 0.05), (0.08, 0.08, 0.08),
                                   ((0.8, -0.6, 0.0), (0.6, 0.8, 0.0), (0.0, 0.0, 1.0)))),
             Obstacle("post", Cylinder((0.15, -0.12, 0.1), 0.03, 0.2)),
             Obstacle("ball", Sphere((0.1, 0.15, 0.12), 0.04))]
    g = CollisionGuard.from_config(cfg, scene)
    m = _model(g)
    d = mujoco.MjData(m)
    gid = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i): i for i in range(m.ngeom)}
    shape_of_geom = {gid[f"g{k}"]: k for k in range(len(g.model.shapes))}
    moving = [k for k in range(len(g.model.shapes)) if g.model.body_of(k).frame is not None]
    adr = {k: m.jnt_qposadr[m.body_jntadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                             f"b{k}")]] for k in moving}
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(21).random((N, len(lo))) * (hi - lo)
    D = g.distances(Q)
    frames = cfg.chain.model.frames_batch(Q)
    into = apart = 0
    for n in range(N):
        for k in moving:
            p, R = _world_pose(posed(g.model.shapes[k], frames[n, g.model.body_of(k).frame]))
            d.qpos[adr[k]:adr[k] + 3] = p
            d.qpos[adr[k] + 3:adr[k] + 7] = _quat(R)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        touching = {frozenset((shape_of_geom[c.geom1], shape_of_geom[c.geom2]))
                    for c in d.contact[:d.ncon] if c.dist < 0}
        for p, pr in enumerate(g.model.pairs):
            contact = frozenset((pr.i, pr.j)) in touching
            if D[n, p] < -BAND:
                assert contact, (n, g.model.pair_names(p), D[n, p])
                into += 1
            elif D[n, p] > BAND:
                assert not contact, (n, g.model.pair_names(p), D[n, p])
                apart += 1
    assert into > 30 and apart > 1000, (into, apart)
    print(f"{N} configurations: {into} pairs into each other, {apart} apart, all agree")
