"""A bad argument to the remote (an endpoint, a name, a flag) is an ArgumentError (issue 23
item 6), and still a ConfigError and a ValueError: ``except ConfigError`` written before
the two were told apart keeps catching it."""

from __future__ import annotations

import pytest

from armctl.errors import ArgumentError, ArmctlError, ConfigError
from armctl.remote.keys import check_name
from armctl.remote.link import check_listen, split_endpoint


@pytest.mark.parametrize("call, words", [
    (lambda: split_endpoint("nonsense"), "expected PROTOCOL/HOST:PORT"),
    (lambda: split_endpoint("tcp/nohostport"), "expected HOST:PORT"),
    (lambda: check_name("no spaces please"), "arm name"),
    (lambda: check_listen("tcp/0.0.0.0:7447", allow_remote=False), "--allow-remote"),
])
def test_a_bad_remote_argument_is_an_argument_error(call, words) -> None:
    with pytest.raises(ArgumentError, match=words) as info:
        call()
    error = info.value
    assert isinstance(error, ConfigError) and isinstance(error, ValueError)
    assert isinstance(error, ArmctlError) and error.exit_code == 2
