"""The jog's terminal going away without a signal: a failed write or a hung-up input ends it
(the tmux test, tests/cli/test_jog_terminal_gone.py, kills a real terminal)."""

from __future__ import annotations

import errno
import io
import os
import threading

from armctl.jog.terminal import Once, SafeOutput, TerminalWatch

HANG_GUARD = 30.0  # s


class DeadTerminal(io.StringIO):
    """A terminal that hung up: every write and flush fails with EIO."""

    def write(self, text: str) -> int:
        raise OSError(errno.EIO, "Input/output error")

    def flush(self) -> None:
        raise OSError(errno.EIO, "Input/output error")


def test_a_failed_write_says_the_terminal_is_gone_instead_of_killing_the_ui():
    gone = []
    out = SafeOutput(DeadTerminal(), lambda: gone.append(1))
    assert out.write("frame") == len("frame")  # dropped, not raised: the writer thread lives
    out.flush()
    assert gone == [1, 1]


def test_a_hung_up_input_is_noticed_once_and_a_live_one_never():
    read_end, write_end = os.pipe()
    live_r, live_w = os.pipe()
    noticed = threading.Event()
    calls = []
    once = Once(lambda: (calls.append(1), noticed.set()))
    watch = TerminalWatch(once, fds=(live_r, read_end)).start()
    quiet = TerminalWatch(lambda: calls.append("live"), fds=(live_r,)).start()
    try:
        os.close(write_end)  # the other end went away: the input hangs up
        assert noticed.wait(HANG_GUARD)
        once()  # a second report (the failed write racing the watch) runs nothing
    finally:
        watch.stop()
        quiet.stop()
        for fd in (read_end, live_r, live_w):
            os.close(fd)
    assert calls == [1]
