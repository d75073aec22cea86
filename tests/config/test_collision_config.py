"""[[link]] collision shapes, [collision] allowed pairs and [[obstacle]]: loaded in SI, bad input
refused naming the key, and the shipped arms' shapes and allowed lists hold what they claim."""

from __future__ import annotations

import numpy as np
import pytest
from cfg_text import VALID, load_text

from armctl.config import bundled_config_names, load_config
from armctl.errors import ConfigError
from armctl.kinematics.geometry import CollisionModel
from armctl.motion.safety import CollisionGuard

F = "configs/tiny.toml"
LINKS = """
[[link]]
name = "upper"
joint = "shoulder"
collision = [{ capsule = [[-0.1, 0, 0], [0, 0, 0]], radius = 0.02 }]

[[link]]
name = "fore"
joint = "elbow"
collision = [{ capsule = [[-0.08, 0, 0], [0, 0, 0]], radius = 0.015 },
             { box = [0.02, 0.02, 0.02], center = [0.01, 0, 0], rpy = [0, 0, 0.5] }]

[[link]]
name = "foot"
joint = "base"
collision = [{ sphere = [0, 0, 0], radius = 0.03 }]

[collision]
clearance = 0.004
allow = [{ links = ["upper", "fore"], reason = "adjacent: joined by the elbow" },
         { links = ["foot", "upper"], reason = "adjacent: joined by the shoulder" }]

[[obstacle]]
name = "post"
box = [0.05, 0.05, 0.3]
center = [0.3, 0.2, 0.1]
"""


def _text(extra: str = LINKS, old: str = "", new: str = "") -> str:
    text = VALID + extra
    if old:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def test_links_allowed_pairs_and_obstacles_load_in_si():
    cfg = load_text(_text(), F)
    c = cfg.collision
    assert [lk.name for lk in c.links] == ["upper", "fore", "foot"]
    assert c.links[1].shapes[1].kind == "box" and c.links[1].shapes[1].size == (0.02, 0.02, 0.02)
    assert c.clearance == 0.004  # metres even in a mm/deg file: the schema fixes SI
    assert c.allowed[0].links == ("upper", "fore") and c.allowed[0].apart_at_most == 0.0
    assert c.obstacles[0].name == "post" and c.obstacles[0].shape.center == (0.3, 0.2, 0.1)


BAD = {
    "negative radius": (("radius = 0.02", "radius = -0.02"),
                        f"{F}: link[0].collision[0].radius: radius must be > 0 m, got [-0.02]"),
    "nan size": (("box = [0.02, 0.02, 0.02]", "box = [0.02, nan, 0.02]"),
                 f"{F}: link[1].collision[1].box: size must be finite numbers, got "
                 "[0.02, nan, 0.02]"),
    "unknown link in allow": (('links = ["upper", "fore"]', 'links = ["upper", "forearm"]'),
                              f"{F}: collision.allow[0].links: unknown link 'forearm' (known: "
                              "foot, fore, post, table, upper)"),
    "unknown joint": (('joint = "elbow"', 'joint = "knee"'),
                      f"{F}: link[1].joint: unknown frame 'knee' (a moving joint: shoulder, "
                      "elbow; or base / tool)"),
    "obstacle inside the base": (("center = [0.3, 0.2, 0.1]", "center = [0.02, 0, 0.01]"),
                                 None),
    "two shapes in one": (("{ sphere = [0, 0, 0], radius = 0.03 }",
                           "{ sphere = [0, 0, 0], box = [1, 1, 1], radius = 0.03 }"),
                          f"{F}: link[2].collision[0]: give exactly one shape (capsule, sphere, "
                          "box), got sphere, box"),
    "cylinder on a link": (("{ sphere = [0, 0, 0], radius = 0.03 }", "{ cylinder = [0.1, 0.2] }"),
                           None),
    "negative clearance": (("clearance = 0.004", "clearance = -0.004"),
                           f"{F}: collision.clearance: must be >= 0 m, got -0.004"),
    # an infinite angle has no rotation: refused by name (it was a math domain error)
    "infinite rpy": (("rpy = [0, 0, 0.5]", "rpy = [0, inf, 0.5]"),
                     f"{F}: link[1].collision[1].rpy: must be finite numbers"),
    "nan rpy": (("rpy = [0, 0, 0.5]", "rpy = [nan, 0, 0.5]"),
                f"{F}: link[1].collision[1].rpy: must be finite numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_collision_input_is_refused_naming_the_key(case):
    (old, new), expected = BAD[case]
    with pytest.raises(ConfigError) as info:
        load_text(_text(old=old, new=new), F)
    msg = str(info.value)
    assert "Traceback" not in msg and info.value.exit_code == 2
    if expected is not None:
        assert msg == expected
    if case == "obstacle inside the base":
        assert msg.startswith(f"{F}: obstacle[0]: obstacle 'post' is inside the base (it "
                              "overlaps link foot's sphere by")
    if case == "cylinder on a link":
        assert "link[2].collision[0].cylinder: a link carries capsules" in msg


SHAPED = [n for n in bundled_config_names() if load_config(n).collision.links]


def _random_q(cfg, n, seed):
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    return lo + np.random.default_rng(seed).random((n, len(lo))) * (hi - lo)


def test_every_shipped_arm_has_shapes():
    assert bundled_config_names() == SHAPED


@pytest.mark.parametrize("name", SHAPED)
def test_named_poses_of_shipped_arms_are_clear(name):
    """Every named pose but panda's "zero" (the hand folded beside link 5 at joint 6 = 0: a
    self-collision, tests/config/test_shipped_shapes.py)."""
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    for pose, q in cfg.poses.items():
        if (name, pose) == ("panda", "zero"):
            continue
        assert g.violation(q) is None, (pose, g.nearest(q))


@pytest.mark.parametrize("name", SHAPED)
def test_no_allowed_pair_is_ever_farther_apart_than_its_reason_says(name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    bodies = {b.name: b for b in g.model.bodies}
    F_ = cfg.chain.model.frames_batch(_random_q(cfg, 1000, 5))
    for pair in cfg.collision.allowed:
        model = CollisionModel([bodies[n] for n in pair.links])
        gap = float(np.max(np.min(model.distances(F_), axis=1)))
        assert gap <= pair.apart_at_most + 1e-4, (pair, gap)


def test_the_workspace_leaves_self_colliding_poses_out():
    from armctl.viz.sampling import sample_workspace

    cfg = load_config("so101")
    g = CollisionGuard.from_config(cfg)
    ws = sample_workspace(cfg.chain, 2000, keep=g.clear_mask)
    assert len(ws.task_q) == 2000 and g.clear_mask(ws.task_q).all()
    raw = sample_workspace(cfg.chain, 2000)
    assert not g.clear_mask(raw.task_q).all()  # without it, some would collide


def test_plot_draws_the_collision_shapes():
    from armctl.viz.pose import collision_outlines, draw_pose

    cfg = load_config("so101")
    q = cfg.pose("home")
    outlines = collision_outlines(cfg, q)
    assert len(outlines) == sum(len(lk.shapes) for lk in cfg.collision.links)
    fig = draw_pose(cfg.chain, q, outlines=outlines)
    drawn = [a for ax in fig.axes for a in ax.get_lines() if a.get_gid() == "collision-shape"]
    assert len(drawn) == len(outlines)
    # the upper arm's outline moves with shoulder_lift
    moved = collision_outlines(cfg, q + np.array([0, 0.3, 0, 0, 0]))
    assert not np.allclose(moved[-1], outlines[-1])
