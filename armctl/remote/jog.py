"""``armctl jog NAME --remote ENDPOINT``: the jog (controller, loop, UI) on this machine,
the arm served elsewhere. Every jog goal becomes a streaming target (the latest wins); the
server runs it through the arm's own safety chain at its loop rate and holds the arm when
this jog goes silent (watchdog)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from armctl.errors import ArgumentError

if TYPE_CHECKING:
    from armctl.armlike import ArmLike
    from armctl.jog.session import JogSession


def remote_label(arm: ArmLike) -> str:
    """What the jog screen calls a served arm: REMOTE, where it is served (``name@endpoint``)
    and, when the server drives its simulator, that (never just SIMULATED: the keys move
    whatever is served there)."""
    from armctl.jog.jogged_arm import REMOTE_LABEL

    return f"{REMOTE_LABEL} {arm.port}" + (" (simulator there)" if arm.simulated else "")


def open_remote_session(name: str, endpoint: str, *, rate_hz: float | None = None,
                        zenoh_config: str | Path | None = None, timeout: float = 2.0
                        ) -> JogSession:
    """A :class:`~armctl.jog.session.JogSession` on the arm served as ``name`` at
    ``endpoint``; closing it releases the arm (it holds, still served)."""
    from armctl.jog.session import JogSession
    from armctl.remote import connect

    if rate_hz is not None:
        raise ArgumentError("--rate: a served arm's loop rate is set where it is served "
                            "(`armctl serve ... --rate HZ`)")
    arm = connect(endpoint, arm=name, timeout=timeout, zenoh_config=zenoh_config)
    try:
        return JogSession(arm.cfg, arm, label=remote_label(arm))
    except BaseException:
        arm.close()
        raise
