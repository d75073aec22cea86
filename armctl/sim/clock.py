"""Time sources for the simulated bus: re-exported from :mod:`armctl.clock`, the one
clock module below both the simulator and the Arm (old imports keep working)."""

from __future__ import annotations

from armctl.clock import Clock, RealTimeClock, SimClock, WallClock

__all__ = ["Clock", "RealTimeClock", "SimClock", "WallClock"]
