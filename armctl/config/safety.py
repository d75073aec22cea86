"""``[safety]``: timeouts, speeds, margins, temperatures, voltages, the workspace box, the
table and the keep-out around the base (SI; unset keys take :class:`SafetyConfig`'s
defaults)."""

from __future__ import annotations

from armctl import config_schema as S
from armctl.config.reader import Reader, fmt, given, given_si, vec3
from armctl.config_types import ON_EXIT, KeepOut, SafetyConfig


def read_safety(rd: Reader, s: S.SafetyRaw) -> SafetyConfig:
    d = SafetyConfig()
    ang, lng = rd.units.angle, rd.units.length
    on_exit = rd.choice("safety.on_exit", given(s.on_exit, d.on_exit), ON_EXIT,
                        "on_exit action")
    park_timeout = given(s.park_timeout, d.park_timeout)
    settle_timeout = given(s.settle_timeout, d.settle_timeout)
    command_timeout = given(s.command_timeout, d.command_timeout)
    control_rate_hz = given(s.control_rate_hz, d.control_rate_hz)
    warn_c = given(s.warn_temperature_c, d.warn_temperature_c)
    max_c = given(s.max_temperature_c, d.max_temperature_c)
    read_retries = given(s.read_retries, d.read_retries)
    max_failures = given(s.max_consecutive_failures, d.max_consecutive_failures)
    checks = [("park_timeout", park_timeout, "s"), ("settle_timeout", settle_timeout, "s"),
              ("max_tool_speed", s.max_tool_speed,
              f"{lng}/s"), ("max_step_per_tick", s.max_step_per_tick, ang),
              ("following_error", s.following_error, ang),
              ("command_timeout", command_timeout, "s"),
              ("control_rate_hz", control_rate_hz, "Hz")]
    for name, value, unit in checks:
        rd.positive(f"safety.{name}", value, unit)
    rd.positive("safety.soft_margin", s.soft_margin, ang, allow_zero=True)
    if warn_c >= max_c:
        raise rd.fail("safety.warn_temperature_c", f"({warn_c:g} °C) must "
                      f"be below max_temperature_c ({max_c:g} °C)")
    if (s.min_voltage_v is not None and s.max_voltage_v is not None
            and s.min_voltage_v >= s.max_voltage_v):
        raise rd.fail("safety.min_voltage_v", f"({s.min_voltage_v:g} V) must be below "
                      f"max_voltage_v ({s.max_voltage_v:g} V)")
    if read_retries < 0:
        raise rd.fail("safety.read_retries", f"must be >= 0, got {read_retries}")
    if max_failures < 1:
        raise rd.fail("safety.max_consecutive_failures", f"must be >= 1, got "
                      f"{max_failures}")
    return SafetyConfig(
        on_exit=on_exit, park_timeout=park_timeout, settle_timeout=settle_timeout,
        soft_margin=given_si(s.soft_margin, rd.to_radians, d.soft_margin),
        max_tool_speed=given_si(s.max_tool_speed, rd.to_metres, d.max_tool_speed),
        max_step_per_tick=given_si(s.max_step_per_tick, rd.to_radians, d.max_step_per_tick),
        workspace=_workspace(rd, s.workspace),
        table_z=_table_z(rd, s.table_z),
        base_keepout=_keepout(rd, s.base_keepout, s.table_z),
        following_error=given_si(s.following_error, rd.to_radians, d.following_error),
        command_timeout=command_timeout, control_rate_hz=control_rate_hz,
        warn_temperature_c=warn_c, max_temperature_c=max_c,
        min_voltage_v=s.min_voltage_v, max_voltage_v=s.max_voltage_v,
        read_retries=read_retries, max_consecutive_failures=max_failures,
    )


def _workspace(rd: Reader, w: S.WorkspaceRaw | None
               ) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    """The box the TCP stays in (base frame, m): min below max on every axis."""
    if w is None:
        return None
    lng = rd.units.length
    for axis, a, b in zip("xyz", w.min, w.max):
        if not a < b:
            raise rd.fail("safety.workspace", f"min {axis} ({fmt(a, lng)}) must be "
                          f"below max {axis} ({fmt(b, lng)})")
    return (vec3(w.min, rd.to_metres), vec3(w.max, rd.to_metres))


def _table_z(rd: Reader, table_z: float | None) -> float | None:
    """The table plane's height (base frame, m), when given."""
    if table_z is None:
        return None
    rd.finite("safety.table_z", [table_z])
    return table_z * rd.to_metres


def _keepout(rd: Reader, k: S.KeepOutRaw | None, table_z: float | None) -> KeepOut | None:
    """The cylinder around the base (m), its top above the table (``table_z``, file unit)."""
    if k is None:
        return None
    lng = rd.units.length
    rd.finite("safety.base_keepout.center", k.center)
    rd.finite("safety.base_keepout.top", [k.top])
    if not k.radius > 0:
        raise rd.fail("safety.base_keepout.radius", f"must be > 0, got "
                      f"{fmt(k.radius, lng)}")
    top = k.top * rd.to_metres
    if table_z is not None and not top > table_z * rd.to_metres:
        raise rd.fail("safety.base_keepout.top", f"({fmt(k.top, lng)}) must be above "
                      f"table_z ({fmt(table_z, lng)})")
    return KeepOut((k.center[0] * rd.to_metres, k.center[1] * rd.to_metres),
                   k.radius * rd.to_metres, top)
