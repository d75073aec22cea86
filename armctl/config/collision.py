"""``[[link]]``, ``[[obstacle]]`` and ``[collision]``: the links' shapes, the scene's fixed
obstacles, the pairs allowed to touch and the clearance (metres: fixed by the schema)."""

from __future__ import annotations

import math

from armctl import config_schema as S
from armctl.config.reader import Keys
from armctl.config.shapes import read_shape
from armctl.config_types import (
    AllowedPair,
    CollisionConfig,
    LinkShapes,
    Obstacle,
    SafetyConfig,
    base_overlap,
)
from armctl.kinematics.chain import Chain

TABLE = "table"  # the table plane's body name: no link or obstacle takes it


def read_collision(keys: Keys, raw: S.ConfigRaw, chain: Chain, safety: SafetyConfig
                   ) -> CollisionConfig:
    links = _links(keys, raw.link, chain)
    obstacles = _obstacles(keys, raw.obstacle, links, safety)
    bodies = {x.name for x in links} | {x.name for x in obstacles} | {TABLE}
    allowed = [_allowed(keys, f"collision.allow[{i}]", a, bodies)
               for i, a in enumerate(raw.collision.allow)]
    clearance = CollisionConfig().clearance
    if raw.collision.clearance is not None:
        clearance = raw.collision.clearance
        if not (math.isfinite(clearance) and clearance >= 0):
            raise keys.fail("collision.clearance", f"must be >= 0 m, got {clearance}")
    return CollisionConfig(tuple(links), tuple(allowed), clearance, tuple(obstacles))


def _links(keys: Keys, raw: list[S.LinkRaw], chain: Chain) -> list[LinkShapes]:
    """Each link's shapes, in the frame of a moving joint of ``chain``, the base or the tool."""
    frames = ("base", *chain.joint_names, "tool")
    links: list[LinkShapes] = []
    for i, lk in enumerate(raw):
        key = f"link[{i}]"
        if lk.name in {x.name for x in links}:
            raise keys.fail(f"{key}.name", f"duplicate link name {lk.name!r}")
        if lk.joint not in frames:
            raise keys.fail(f"{key}.joint", f"unknown frame {lk.joint!r} (a moving joint: "
                            f"{', '.join(chain.joint_names)}; or base / tool)")
        shapes = tuple(read_shape(keys, f"{key}.collision[{k}]", r, fixed=False)
                       for k, r in enumerate(lk.collision))
        links.append(LinkShapes(lk.name, lk.joint, shapes))
    return links


def _obstacles(keys: Keys, raw: list[S.ObstacleRaw], links: list[LinkShapes],
               safety: SafetyConfig) -> list[Obstacle]:
    """The scene's obstacles (base frame): each its own name, none inside the base."""
    obstacles: list[Obstacle] = []
    for i, ob in enumerate(raw):
        key = f"obstacle[{i}]"
        if ob.name in {x.name for x in links} | {x.name for x in obstacles} | {TABLE}:
            raise keys.fail(f"{key}.name", f"{ob.name!r} already names a link, an obstacle "
                            "or the table")
        shape = read_shape(keys, key, ob, fixed=True)
        why = base_overlap(shape, links, safety)
        if why:
            raise keys.fail(key, f"obstacle {ob.name!r} is inside the base ({why}): move "
                            "it away from the arm's base")
        obstacles.append(Obstacle(ob.name, shape))
    return obstacles


def _allowed(keys: Keys, key: str, a: S.AllowRaw, bodies: set[str]) -> AllowedPair:
    """One pair of known ``bodies`` allowed to touch, with the reason and its bound (m)."""
    unknown = [n for n in a.links if n not in bodies]
    if unknown:
        raise keys.fail(f"{key}.links", f"unknown link {unknown[0]!r} (known: "
                        f"{', '.join(sorted(bodies))})")
    if a.links[0] == a.links[1]:
        raise keys.fail(f"{key}.links", "a pair of two different links")
    if not (math.isfinite(a.apart_at_most) and a.apart_at_most >= 0):
        raise keys.fail(f"{key}.apart_at_most", f"must be >= 0 m, got {a.apart_at_most}")
    if not a.reason.strip():
        raise keys.fail(f"{key}.reason", "say why the pair may touch")
    return AllowedPair((a.links[0], a.links[1]), a.reason, a.apart_at_most)
