"""Open a panel: the arm (local or served), the jog loop ticking the panel's driver, the page.

    with open_panel("so101", http_port=0) as panel:   # the simulator of so101
        print(panel.url)                               # http://127.0.0.1:PORT
        ...                                            # closing: loop stopped, exit policy

Listening on another address than loopback needs ``allow_remote=True`` and a password:
pages must enter it before they drive (anyone who reaches the address can watch).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from armctl.errors import ArgumentError
from armctl.viz.live import LOOPBACK, require_viser

if TYPE_CHECKING:  # pragma: no cover
    import os
    from pathlib import Path

    from typing_extensions import Unpack

    from armctl.arm import OpenOptions
    from armctl.config_types import ArmConfig
    from armctl.jog.session import JogSession
    from armctl.servos.calibration_file import CalibrationFile


def check_host(host: str, *, allow_remote: bool, password: str | None) -> list[str]:
    """Refuse a non-loopback ``host`` unless allowed and password-protected; warnings."""
    if host in LOOPBACK:
        return []
    if not allow_remote:
        raise ArgumentError(f"--host {host} can be reached from other machines: the panel "
                            "moves the arm, so this needs --allow-remote and a password "
                            "(--password-file; or stay on 127.0.0.1 and use an SSH tunnel)")
    if not password:
        raise ArgumentError("--allow-remote needs a password (--password-file): pages must "
                            "enter it to drive")
    return [f"serving the panel on {host}: anyone who can reach it can watch the arm; "
            "driving needs the password (the page is plain HTTP: use a trusted network)"]


class Panel:
    """A running panel (see module doc): ``session`` (the jog session), ``driver``,
    ``page``, ``url``. ``close()`` stops the page and the loop and runs the exit policy."""

    def __init__(self, session: JogSession, *, host: str = "127.0.0.1", http_port: int = 8080,
                 password: str | None = None, calibration_path: str | None = None,
                 recording_path: str | None = None) -> None:
        from armctl.jog.loop import JogLoop
        from armctl.panel.driver import PanelDriver
        from armctl.panel.page import PanelPage

        self.session = session
        self.driver = PanelDriver(session)
        # the loop ticks the panel's driver; on a stepped clock (tests) the caller ticks it
        # with ``panel.loop.run_for``, as the jog's own loop
        clock = getattr(session.arm, "clock", None)
        stepped = clock if getattr(clock, "stepped", False) else None
        session.loop = self.loop = JogLoop(self.driver, clock=stepped)
        name = session.cfg.name
        self.page = PanelPage(self.driver, self.loop, host=host, port=http_port,
                              title=f"armctl panel {name}", password=password,
                              calibration_path=calibration_path or f"calibration-{name}.toml",
                              recording_path=recording_path or f"recording-{name}.jsonl")
        self.loop.start()
        self.exit_message = ""
        self.warnings: list[str] = []

    @property
    def url(self) -> str:
        return self.page.url

    def close(self) -> str:
        """Run the exit policy through the loop (it owns the bus), then close everything."""
        self.driver.request_exit()
        if self.loop.clock is not None:
            self.loop.run_for(float(self.session.cfg.safety.park_timeout) + 1.0)
        else:
            self.loop.join(float(self.session.cfg.safety.park_timeout) + 2.0)
        self.page.close()
        self.exit_message = self.session.close()
        return self.exit_message

    def __enter__(self) -> Panel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_panel(config: ArmConfig | str | os.PathLike[str] = "so101", port: str = "sim", *,
               remote: str | None = None,
               host: str = "127.0.0.1", http_port: int = 8080, allow_remote: bool = False,
               password: str | None = None, zenoh_config: str | Path | None = None,
               calibration: CalibrationFile | str | os.PathLike[str] | None = None,
               **arm_kwargs: Unpack[OpenOptions]) -> Panel:
    """Check everything, open the arm (``port``; or the arm served as ``config`` at the Zenoh
    endpoint ``remote``) and serve its panel on ``host:http_port`` (0: a free port)."""
    require_viser()
    warnings = check_host(host, allow_remote=allow_remote, password=password)
    if remote is not None:
        from armctl.remote.jog import open_remote_session

        session = open_remote_session(str(config), remote, zenoh_config=zenoh_config)
    else:
        from armctl.jog.session import open_session

        session = open_session(config, port=port, calibration=calibration, **arm_kwargs)
    try:
        panel = Panel(session, host=host, http_port=http_port, password=password)
    except BaseException:
        session.close()
        raise
    panel.warnings = warnings
    return panel
