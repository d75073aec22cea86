"""A bad flag or argument of the faces (panel, jog, pictures, ik, check, shapes, the remote
client) is an ArgumentError (issue 23 item 6): still a ConfigError with exit code 2, so the
CLI's words and exit codes stay, and a ValueError, as the plain ValueErrors it replaces. A
problem of a file stays a plain ConfigError."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.cli.main import build_parser
from armctl.config import load_config
from armctl.errors import ArgumentError, ConfigError
from armctl.jog.frames import frame_rotation
from armctl.jog.session import _with_rate
from armctl.viz.render import parse_size
from armctl.viz.sampling import sample_workspace


def _run(argv: list[str]) -> None:
    args = build_parser().parse_args(argv)
    args.func(args)


@pytest.mark.parametrize("argv, words", [
    (["panel", "so101", "--http-port", "70000"], "0..65535"),
    (["panel", "so101", "--duration", "0"], "--duration"),
    (["panel", "so101", "--remote", "tcp/127.0.0.1:7447", "--physics"], "--physics"),
    (["panel", "so101", "--host", "0.0.0.0"], "--allow-remote"),
    (["panel", "so101", "--host", "0.0.0.0", "--allow-remote"], "password"),
    (["panel", "so101", "--password-file", "no/such/file"], "--password-file"),
    (["check", "so101", "--pose", "home", "--top", "0"], "--top"),
])
def test_a_bad_flag_is_an_argument_error(argv, words):
    pytest.importorskip("viser", reason="the panel needs the [viz] extra (viser)")
    with pytest.raises(ArgumentError, match=words) as info:
        _run(argv)
    assert isinstance(info.value, ConfigError) and info.value.exit_code == 2


def test_an_empty_password_file_is_an_argument_error(tmp_path):
    pytest.importorskip("viser", reason="the panel needs the [viz] extra (viser)")
    empty = tmp_path / "pw"
    empty.write_text("\n", encoding="utf-8")
    with pytest.raises(ArgumentError, match="is empty"):
        _run(["panel", "so101", "--password-file", str(empty)])


@pytest.mark.parametrize("call, words", [
    (lambda: parse_size("big"), "--size"),
    (lambda: parse_size("50x50"), "100..8000"),
    (lambda: _with_rate(None, 1e6), "--rate"),
    (lambda: frame_rotation("elbow", np.eye(4), 0.0), "unknown jog frame"),
    (lambda: sample_workspace(load_config("koch").chain, 0), "at least 1"),
])
def test_a_bad_argument_of_the_faces_is_an_argument_error(call, words):
    with pytest.raises(ArgumentError, match=words):
        call()


def test_a_config_without_shapes_stays_a_config_error(tmp_path):
    """`check` on a config that declares no collision shapes: the file's problem."""
    kept, skip = [], False
    for line in load_config("koch").path.read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[[link]]", "[collision]")
        if not skip:
            kept.append(line)
    path = tmp_path / "koch_no_shapes.toml"
    path.write_text("\n".join(kept) + "\n")
    with pytest.raises(ConfigError, match="no collision shapes") as info:
        _run(["check", str(path), "--pose", "home"])
    assert not isinstance(info.value, ArgumentError)
