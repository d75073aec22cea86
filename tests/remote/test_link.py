"""Nobody drives an arm who should not: loopback by default, other addresses only with a
flag, scouting off, user/password authentication from a Zenoh config file."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from armctl import Arm, ConfigError
from armctl.cli.main import build_parser, main
from armctl.remote.link import (
    DEFAULT_ENDPOINT,
    check_listen,
    is_loopback,
    listen_warnings,
    session_config,
    split_endpoint,
)
from tests.remote.conftest import free_endpoint


def test_serve_listens_on_loopback_unless_told_otherwise() -> None:
    args = build_parser().parse_args(["serve", "so101"])
    assert args.listen == DEFAULT_ENDPOINT and is_loopback(args.listen)
    assert args.port == "sim" and not args.allow_remote and not args.scout


@pytest.mark.parametrize("endpoint", ["tcp/0.0.0.0:7447", "tcp/192.168.1.20:7447",
                                      "tls/pi.local:7447", "tcp/[::]:7447"])
def test_listening_beyond_loopback_is_refused_without_the_flag(
        endpoint: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert not is_loopback(endpoint)
    # refused before the arm or any socket is opened: exit 2 and what to do
    assert main(["serve", "so101", "--listen", endpoint]) == 2
    err = capsys.readouterr().err
    assert "--allow-remote" in err and "docs/remote.md" in err and "Traceback" not in err
    assert check_listen(endpoint, allow_remote=True) == []


def test_an_open_listener_without_tls_or_password_is_warned_about(tmp_path) -> None:
    assert listen_warnings(["tcp/127.0.0.1:7447"], None) == []
    assert "without TLS or user/password" in listen_warnings(["tcp/0.0.0.0:7447"], None)[0]
    secured = tmp_path / "zenoh.json5"
    (tmp_path / "users.txt").write_text("laptop:secret\n")
    secured.write_text(json.dumps({"transport": {"auth": {"usrpwd": {
        "dictionary_file": str(tmp_path / "users.txt")}}}}))
    assert listen_warnings(["tcp/0.0.0.0:7447"], secured) == []
    assert listen_warnings(["tls/0.0.0.0:7447"], None) == []


def test_sessions_scout_nothing_and_connect_only_where_told() -> None:
    cfg = session_config(connect=["tcp/127.0.0.1:7447"])
    assert cfg.get_json("scouting/multicast/enabled") == "false"
    assert cfg.get_json("scouting/gossip/enabled") == "false"
    assert json.loads(cfg.get_json("listen/endpoints")) == []
    assert json.loads(cfg.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]
    assert session_config(scout=True).get_json("scouting/multicast/enabled") == "true"


@pytest.mark.parametrize("bad", ["127.0.0.1:7447", "tcp/127.0.0.1", "http/x:1", "tcp/:80",
                                 "tcp/h:99999"])
def test_a_malformed_endpoint_is_a_config_error(bad: str) -> None:
    with pytest.raises(ConfigError, match="endpoint"):
        split_endpoint(bad)


def test_user_password_from_a_zenoh_config_file(tmp_path) -> None:
    from armctl.remote import ArmServer, LinkLostError

    users = tmp_path / "users.txt"
    users.write_text("laptop:s3cret\n")

    def conf(name: str, **usrpwd: str):
        path = tmp_path / f"{name}.json5"
        path.write_text(json.dumps({"transport": {"auth": {"usrpwd": usrpwd}}}))
        return path

    server_conf = conf("server", user="pi", password="pi-pass", dictionary_file=str(users))
    endpoint = free_endpoint()
    with Arm.open("so101", port="sim") as arm, \
            ArmServer(arm, listen=endpoint, zenoh_config=server_conf, watchdog=1.0):
        with pytest.raises(LinkLostError, match="credentials"):
            Arm.remote(endpoint, arm="so101", timeout=0.5,
                       zenoh_config=conf("wrong", user="laptop", password="guess"))
        with pytest.raises(LinkLostError):
            Arm.remote(endpoint, arm="so101", timeout=0.5)  # no credentials at all
        good = conf("good", user="laptop", password="s3cret")
        with Arm.remote(endpoint, arm="so101", zenoh_config=good) as remote:
            assert remote.joints().shape == (5,)


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make certificates")
def test_tls_with_a_certificate_and_a_password_from_zenoh_config_files(tmp_path) -> None:
    from armctl.remote import ArmServer, LinkLostError, list_arms

    def run(*args: str) -> None:
        subprocess.run(["openssl", *args], cwd=tmp_path, check=True, capture_output=True)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
        "-days", "2", "-subj", "/CN=armctl test CA")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "pi.key", "-out", "pi.csr", "-subj",
        "/CN=localhost")
    (tmp_path / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    run("x509", "-req", "-in", "pi.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
        "-out", "pi.pem", "-days", "2", "-extfile", "ext.cnf")
    (tmp_path / "users.txt").write_text("laptop:s3cret\n")
    pi = tmp_path / "pi.json5"
    pi.write_text(json.dumps({"transport": {
        "link": {"tls": {"listen_private_key": str(tmp_path / "pi.key"),
                         "listen_certificate": str(tmp_path / "pi.pem")}},
        "auth": {"usrpwd": {"user": "pi", "password": "x",
                            "dictionary_file": str(tmp_path / "users.txt")}}}}))
    laptop = tmp_path / "laptop.json5"
    laptop.write_text(json.dumps({"transport": {
        "link": {"tls": {"root_ca_certificate": str(tmp_path / "ca.pem")}},
        "auth": {"usrpwd": {"user": "laptop", "password": "s3cret"}}}}))
    endpoint = free_endpoint().replace("tcp/127.0.0.1", "tls/localhost")
    with Arm.open("so101", port="sim") as arm, \
            ArmServer(arm, listen=endpoint, zenoh_config=pi, watchdog=1.0):
        assert [a["name"] for a in list_arms(endpoint, zenoh_config=laptop)] == ["so101"]
        with pytest.raises(LinkLostError):  # no CA, no password: no link
            Arm.remote(endpoint, arm="so101", timeout=0.5)
