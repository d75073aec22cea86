"""``[jog]``: the jog's speeds (fractions and SI speeds at 100 %), step sizes and default
frame (unset keys take :class:`JogConfig`'s defaults)."""

from __future__ import annotations

from armctl import config_schema as S
from armctl.config.reader import Reader, given, given_si
from armctl.config_types import JogConfig

JOG_FRAMES = ("base", "arm", "tool")


def read_jog(rd: Reader, j: S.JogRaw) -> JogConfig:
    d = JogConfig()
    initial = given(j.initial_speed, d.initial_speed)
    cap = given(j.speed_cap, d.speed_cap)
    for name, v in (("initial_speed", initial), ("speed_cap", cap)):
        if not 0.0 < v <= 1.0:
            raise rd.fail(f"jog.{name}", f"must be a fraction in (0, 1], got {v:g}")
    if initial > cap:
        raise rd.fail("jog.initial_speed", f"({initial:g}) must not exceed "
                      f"speed_cap ({cap:g})")
    lng, ang = rd.units.length, rd.units.angle
    rd.positive("jog.linear_speed", j.linear_speed, f"{lng}/s")
    rd.positive("jog.angular_speed", j.angular_speed, f"{ang}/s")
    rd.positive("jog.joint_speed", j.joint_speed, f"{ang}/s")
    frame = rd.choice("jog.default_frame", given(j.default_frame, d.default_frame),
                      JOG_FRAMES, "jog frame")
    return JogConfig(
        initial_speed=initial, speed_cap=cap,
        linear_speed=given_si(j.linear_speed, rd.to_metres, d.linear_speed),
        angular_speed=given_si(j.angular_speed, rd.to_radians, d.angular_speed),
        joint_speed=given_si(j.joint_speed, rd.to_radians, d.joint_speed),
        linear_steps=_steps(rd, "jog.linear_steps", j.linear_steps, rd.to_metres,
                            d.linear_steps, lng),
        angular_steps=_steps(rd, "jog.angular_steps", j.angular_steps, rd.to_radians,
                             d.angular_steps, ang),
        default_frame=frame,
    )


def _steps(rd: Reader, key: str, values: list[float] | None, scale: float,
           default: tuple[float, ...], unit: str) -> tuple[float, ...]:
    """Step sizes in SI (``scale``: SI per file unit): at least one, each above 0."""
    if values is None:
        return default
    if not values:
        raise rd.fail(key, "needs at least one step size")
    for v in values:
        rd.positive(key, v, unit)
    return tuple(v * scale for v in values)
