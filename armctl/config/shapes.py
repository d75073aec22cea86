"""One collision shape of a ``[[link]]`` or an ``[[obstacle]]`` (metres and radians,
whatever ``[arm].units`` says: the schema fixes them) → a shape of
:mod:`armctl.kinematics.geometry`."""

from __future__ import annotations

import numpy as np

from armctl import config_schema as S
from armctl.config.reader import Keys, vec3
from armctl.errors import ConfigError, KinematicsError
from armctl.kinematics.geometry import Box, Capsule, Cylinder, Shape, Sphere, check_shape
from armctl.kinematics.spatial import rpy_to_matrix

_KINDS = ("capsule", "sphere", "box", "cylinder")


def read_shape(keys: Keys, key: str, r: S.ShapeRaw, *, fixed: bool) -> Shape:
    """The one shape ``r`` gives (``fixed``: a scene obstacle, which may be a cylinder)."""
    kind = _kind(keys, key, r, fixed=fixed)
    rpy = r.rpy or (0.0, 0.0, 0.0)
    finite = bool(np.all(np.isfinite(rpy)))
    # an angle that is not finite has no rotation (math.cos(inf) raises): refused below,
    # after the shape's own numbers, as a nan angle always was
    rot = tuple(map(tuple, rpy_to_matrix(*rpy) if finite else np.eye(3)))
    center = vec3(r.center or (0.0, 0.0, 0.0))
    # exactly one shape is given (checked above), and a radius with a capsule or a sphere
    shape: Shape
    if r.capsule is not None and r.radius is not None:
        shape = Capsule(vec3(r.capsule[0]), vec3(r.capsule[1]), r.radius)
    elif r.sphere is not None and r.radius is not None:
        shape = Sphere(vec3(r.sphere), r.radius)
    elif r.box is not None:
        shape = Box(center, vec3(r.box), rot)
    elif r.cylinder is not None:
        shape = Cylinder(center, r.cylinder[0], r.cylinder[1], rot)
    else:
        raise _not_one_shape(keys, key, [kind], fixed=fixed)
    try:
        check_shape(shape)
    except KinematicsError as exc:
        what = str(exc).split(": ", 1)[1]
        field_name = what.split(" ", 1)[0]
        sub = {"size": kind, "a": kind, "b": kind, "length": kind}.get(field_name, field_name)
        raise keys.fail(f"{key}.{sub}", what) from None
    keys.finite(f"{key}.rpy", rpy)
    return shape


def _kind(keys: Keys, key: str, r: S.ShapeRaw, *, fixed: bool) -> str:
    """Which shape ``r`` is: exactly one kind, with the keys that kind takes."""
    given = [k for k in _KINDS if getattr(r, k) is not None]
    if len(given) != 1:
        raise _not_one_shape(keys, key, given, fixed=fixed)
    kind = given[0]
    if kind == "cylinder" and not fixed:
        raise keys.fail(f"{key}.cylinder", "a link carries capsules, spheres and boxes "
                        "(a cylinder is a scene obstacle; use a capsule)")
    needs_radius = kind in ("capsule", "sphere")
    if needs_radius and r.radius is None:
        raise keys.fail(f"{key}.radius", f"missing required key (a {kind} needs a radius "
                        "in m)")
    if not needs_radius and r.radius is not None:
        raise keys.fail(f"{key}.radius", f"not allowed with a {kind}")
    if needs_radius and (r.center is not None or r.rpy is not None):
        raise keys.fail(key, f"a {kind} is placed by its own points (no center or rpy)")
    return kind


def _not_one_shape(keys: Keys, key: str, given: list[str], *, fixed: bool) -> ConfigError:
    kinds = "capsule, sphere, box" + (", cylinder" if fixed else "")
    return keys.fail(key, f"give exactly one shape ({kinds}), got "
                     f"{', '.join(given) or 'none'}")
