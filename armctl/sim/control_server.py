"""Transports of the hand commands (``armctl.sim.control``): a unix socket and text lines.

``ControlServer(control, path).start()`` listens on a unix-domain socket (mode 0600: only
this user): each connection sends command lines and gets one answer line per command.
``serve_lines(control, stdin, stdout)`` does the same on text streams until they end.
``ask(path, line)`` sends one command to a server and returns its answer. Nothing here
opens a network port.
"""

from __future__ import annotations

import contextlib
import os
import socket
import socketserver
import threading
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from armctl.sim.control import SimControl


def serve_lines(control: SimControl, lines_in: TextIO, lines_out: TextIO) -> None:
    """Answer every command line of ``lines_in`` on ``lines_out`` until it ends."""
    for line in lines_in:
        if line.strip():
            lines_out.write(control.execute(line) + "\n")
            lines_out.flush()


class _Handler(socketserver.StreamRequestHandler):
    server: _Server

    def handle(self) -> None:
        for raw in self.rfile:
            line = raw.decode("utf-8", "replace")
            if line.strip():
                self.wfile.write((self.server.control.execute(line) + "\n").encode())
                self.wfile.flush()


class _Server(socketserver.ThreadingMixIn, socketserver.UnixStreamServer):
    daemon_threads = True
    control: SimControl


class ControlServer:
    """Hand commands on a unix-domain socket at ``path`` (see module doc)."""

    def __init__(self, control: SimControl, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if self.path.is_socket():
            self.path.unlink()  # left over from a server that was killed
        old = os.umask(0o177)
        try:
            self._server = _Server(str(self.path), _Handler)
        finally:
            os.umask(old)
        self._server.control = control
        self._thread: threading.Thread | None = None

    def start(self) -> ControlServer:
        self._thread = threading.Thread(target=self._server.serve_forever,
                                        name="armctl-sim-control", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._thread is not None:
            self._server.shutdown()
        self._server.server_close()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


def ask(path: str | os.PathLike, line: str, timeout: float = 10.0) -> str:
    """Send one command line to the server at ``path``; its one-line answer."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        s.connect(str(path))
        s.sendall(line.strip().encode() + b"\n")
        with s.makefile("rb") as answer:
            return answer.readline().decode("utf-8", "replace").strip()
