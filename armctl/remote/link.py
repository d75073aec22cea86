"""Zenoh sessions for armctl: who listens where, who connects to whom, nothing else.

Safe defaults, stated once:

* a server listens on loopback only unless ``allow_remote`` is given (then it should use
  TLS and user/password authentication from a Zenoh config file: see docs/remote.md);
* multicast scouting is off unless ``scout=True`` (no packet to any address nobody named);
* every session is a Zenoh peer that connects only to the endpoints it is given.
"""

from __future__ import annotations

import ipaddress
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any  # Any: the zenoh module, imported when needed

if TYPE_CHECKING:  # zenoh is an optional extra, imported when a session opens; it ships types
    import zenoh

from armctl.errors import ArgumentError, ConfigError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream")
INSTALL_HINT = "the remote link needs Eclipse Zenoh: pip install 'armctl-servos[remote]'"


def zenoh_module() -> Any:
    """The ``zenoh`` package, or a ConfigError that says how to install it (the module, as
    Any: its attributes are zenoh's own types once read)."""
    try:
        import zenoh
    except ImportError:
        raise ConfigError(INSTALL_HINT) from None
    return zenoh


def split_endpoint(endpoint: str) -> tuple[str, str, int | None]:
    """``"tcp/127.0.0.1:7447"`` -> ``("tcp", "127.0.0.1", 7447)`` (Zenoh's locator form)."""
    text = str(endpoint).strip()
    proto, sep, rest = text.partition("/")
    if not sep or proto not in PROTOCOLS or not rest:
        raise ArgumentError(f"endpoint {endpoint!r}: expected PROTOCOL/HOST:PORT, e.g. "
                            f"{DEFAULT_ENDPOINT} (protocols: {', '.join(PROTOCOLS)})")
    if proto == "unixsock-stream":
        return proto, rest, None
    address = rest.split("#", 1)[0].split("?", 1)[0]
    host, colon, port = address.rpartition(":")
    if not colon or not port.isdigit() or not 0 < int(port) < 65536 or not host:
        raise ArgumentError(f"endpoint {endpoint!r}: expected HOST:PORT after {proto}/, e.g. "
                            f"{DEFAULT_ENDPOINT}")
    return proto, host.strip("[]"), int(port)


def is_loopback(endpoint: str) -> bool:
    """Whether ``endpoint`` is reachable from this machine only."""
    proto, host, _ = split_endpoint(endpoint)
    if proto == "unixsock-stream" or host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to anything


def check_listen(endpoint: str, *, allow_remote: bool) -> list[str]:
    """Refuse to listen beyond loopback without ``allow_remote``; returns warnings."""
    if is_loopback(endpoint):
        return []
    if not allow_remote:
        raise ArgumentError(
            f"--listen {endpoint}: that address lets other machines drive the arm. Pass "
            "--allow-remote to mean it, and protect it with TLS and a user/password in a "
            "Zenoh config file (--zenoh-config FILE, see docs/remote.md); the default "
            f"listens on loopback only ({DEFAULT_ENDPOINT})")
    return []


def _secured(cfg: zenoh.Config, endpoints: Sequence[str]) -> bool:
    """TLS on every endpoint, or a user/password dictionary (clients must log in)."""
    if all(e.startswith(("tls/", "quic/")) for e in endpoints):
        return True
    zenoh = zenoh_module()
    try:
        auth = json.loads(cfg.get_json("transport/auth/usrpwd")) or {}
    except (zenoh.ZError, ValueError):  # no such key in this Zenoh's config: not secured
        return False
    return bool(auth.get("dictionary_file"))


def session_config(*, listen: Sequence[str] = (), connect: Sequence[str] = (),
                   config_file: str | Path | None = None, scout: bool = False,
                   wait: float | None = None) -> zenoh.Config:
    """A Zenoh config: a peer listening on ``listen`` and connecting to ``connect`` only;
    TLS and authentication (and anything else) from the Zenoh ``config_file`` (JSON5),
    whose endpoints and scouting are overridden by these arguments. ``wait``: the longest
    (s) opening the session waits for its connections (Zenoh's scouting delay, 0.5 s by
    default; opening returns as soon as they are up, so a refused login costs all of it)."""
    zenoh = zenoh_module()
    for ep in (*listen, *connect):
        split_endpoint(ep)
    if config_file is not None:
        path = Path(config_file)
        if not path.is_file():
            raise ConfigError(f"Zenoh config file not found: {path}", key="zenoh-config")
        try:
            cfg = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises its own ZError with the parser's message
            raise ConfigError(f"Zenoh config: {exc}", path=str(path)) from None
    else:
        cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    cfg.insert_json5("scouting/multicast/enabled", "true" if scout else "false")
    # gossip tells peers about each other's addresses: off too, unless scouting is asked for
    cfg.insert_json5("scouting/gossip/enabled", "true" if scout else "false")
    if wait is not None:
        cfg.insert_json5("scouting/delay", str(max(0, round(1000.0 * wait))))
    return cfg


def listen_warnings(listen: Sequence[str], config_file: str | Path | None) -> list[str]:
    """A warning when a non-loopback listener has neither TLS nor authentication."""
    outside = [e for e in listen if not is_loopback(e)]
    if not outside:
        return []
    if _secured(session_config(config_file=config_file), outside):
        return []
    return [f"listening on {', '.join(outside)} without TLS or user/password: anyone who "
            "reaches this address can drive the arm (see docs/remote.md)"]


def open_session(*, listen: Sequence[str] = (), connect: Sequence[str] = (),
                 config_file: str | Path | None = None, scout: bool = False,
                 wait: float | None = None) -> zenoh.Session:
    """An open Zenoh session (see :func:`session_config`)."""
    zenoh = zenoh_module()
    cfg = session_config(listen=listen, connect=connect, config_file=config_file, scout=scout,
                         wait=wait)
    try:
        return zenoh.open(cfg)
    except Exception as exc:  # e.g. the port is taken: say so in one line
        where = ", ".join(listen) or ", ".join(connect)
        raise ConfigError(f"cannot open the Zenoh session on {where}: {exc}") from None
