"""A restarted bridge reclaims its owner id: the CLI's --owner-token, --owner-token-file and --token.

Against the real hub and the bridge CLI as child processes. The hub keeps an owner's record while it
runs, so a second bridge with the same owner id must present the ownerToken the first one was given.
"""

import os
import stat
from pathlib import Path

import pytest

from cam_dds_bridge.__main__ import parse_args
from cam_dds_bridge.owner_token import read_owner_token, write_owner_token
from procs import Proc, start_bridge

CONNECTED = r"connected to \S+ as {owner}"
TIMEOUT = 60


def run_bridge(hub: str, domain: int, owner: str, *extra: str, env: dict[str, str] | None = None) -> Proc:
    saved = dict(os.environ)
    os.environ.update(env or {})
    try:
        return start_bridge(hub, domain, "--owner-id", owner, "--log-level", "INFO", *extra)
    finally:
        os.environ.clear()
        os.environ.update(saved)


def test_options_and_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CAM_OWNER_TOKEN", raising=False)
    monkeypatch.delenv("CAM_OWNER_TOKEN_FILE", raising=False)
    monkeypatch.delenv("CAM_TOKEN", raising=False)
    assert parse_args([]).owner_token is None
    assert parse_args(["--owner-token", "abc", "--token", "jwt"]).owner_token == "abc"
    monkeypatch.setenv("CAM_OWNER_TOKEN", "from-env")
    monkeypatch.setenv("CAM_TOKEN", "jwt-from-env")
    args = parse_args([])
    assert (args.owner_token, args.token) == ("from-env", "jwt-from-env")
    monkeypatch.delenv("CAM_OWNER_TOKEN")
    # A file that does not exist yet is a first start; one that does is read.
    path = tmp_path / "owner-token"
    assert parse_args(["--owner-token-file", str(path)]).owner_token is None
    write_owner_token(path, "kept-token")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    monkeypatch.setenv("CAM_OWNER_TOKEN_FILE", str(path))
    assert parse_args([]).owner_token == "kept-token"
    path.write_text("two tokens\n")
    with pytest.raises(SystemExit):
        parse_args([])


def test_a_restarted_bridge_reclaims_its_owner_id_with_the_kept_token(hub: str, domain: int, tmp_path: Path) -> None:
    owner = f"dds-bridge-restart-{domain}"
    path = tmp_path / "owner-token"
    first = run_bridge(hub, domain, owner, "--owner-token-file", str(path))
    try:
        first.wait_line(CONNECTED.format(owner=owner), TIMEOUT)
        first.wait_line(r"owner token of \S+ kept in", TIMEOUT)
    finally:
        first.stop()
    token = read_owner_token(path)
    assert token and len(token) >= 32
    assert stat.S_IMODE(path.stat().st_mode) == 0o600

    # Without the token the hub refuses the known owner id, and says why; the bridge keeps trying.
    bare = run_bridge(hub, domain, owner)
    try:
        bare.wait_line(r"present its ownerToken", TIMEOUT)
        assert not any("connected to" in line for line in bare.lines)
    finally:
        bare.stop()

    # A wrong token is refused as such.
    wrong = run_bridge(hub, domain, owner, "--owner-token", "not-the-token")
    try:
        wrong.wait_line(r"not the ownerToken of owner", TIMEOUT)
    finally:
        wrong.stop()

    # The kept token, from the file or from the environment, brings the bridge back as the same owner.
    again = run_bridge(hub, domain, owner, "--owner-token-file", str(path))
    try:
        again.wait_line(CONNECTED.format(owner=owner), TIMEOUT)
    finally:
        again.stop()
    assert read_owner_token(path) == token
    by_env = run_bridge(hub, domain, owner, env={"CAM_OWNER_TOKEN": token})
    try:
        by_env.wait_line(CONNECTED.format(owner=owner), TIMEOUT)
    finally:
        by_env.stop()


def test_the_bearer_token_option_reaches_the_hub(hub: str, domain: int) -> None:
    # A token the hub cannot verify is refused at negotiate (401), never a silent anonymous connection:
    # the bridge keeps trying and never connects (without --token this hub lets it in, as above).
    bridge = run_bridge(hub, domain, f"dds-bridge-jwt-{domain}", "--token", "not-a-jwt")
    try:
        for _ in range(3):
            bridge.wait_line(r"reconnecting in", TIMEOUT, bridge.mark())
        assert not any("connected to" in line for line in bridge.lines)
    finally:
        bridge.stop()
    plain = run_bridge(hub, domain, f"dds-bridge-jwt-{domain}")
    try:
        plain.wait_line(CONNECTED.format(owner=f"dds-bridge-jwt-{domain}"), TIMEOUT)
    finally:
        plain.stop()
