"""Child processes for the tests: the real hub, the bridge CLI and the standalone DDS peer.

Every wait is bounded; every process started here is ended by its fixture.
"""

import json
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[3]
TESTS = Path(__file__).resolve().parent

# Loopback only; unicast discovery to localhost, because multicast on lo may be off.
CYCLONEDDS_URI = (
    "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>"
    "<Peers><Peer address='localhost'/></Peers></Discovery></Domain></CycloneDDS>"
)


def dds_env() -> dict[str, str]:
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = CYCLONEDDS_URI
    return env


def domain_for(offset: int = 0) -> int:
    """A DDS domain id from the pid, so parallel runs do not meet (0..232 are valid)."""
    return 1 + (os.getpid() * 7 + offset) % 230


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    """A child process whose output lines are collected by a thread, to be awaited with a bound."""

    def __init__(self, args: list[str], env: dict[str, str], cwd: Path, name: str, stdin: bool = False) -> None:
        self.name = name
        self.popen = subprocess.Popen(args, cwd=cwd, env=env, text=True, bufsize=1,
                                      stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        self.lines: list[str] = []
        self._new = threading.Condition()
        self.replies: "queue.Queue[str]" = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            line = line.rstrip("\n")
            with self._new:
                self.lines.append(line)
                self._new.notify_all()
            if line.startswith("{"):
                self.replies.put(line)

    def wait_line(self, pattern: str, timeout: float, start: int = 0) -> re.Match[str]:
        """Waits for an output line matching `pattern` (a regex), among lines from index `start`."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        with self._new:
            while True:
                for line in self.lines[start:]:
                    found = regex.search(line)
                    if found:
                        return found
                left = deadline - time.monotonic()
                if left <= 0 or self.popen.poll() is not None and not self._pending(regex, start):
                    raise AssertionError(f"{self.name}: no line matching {pattern!r} within {timeout} s; "
                                         f"output:\n" + "\n".join(self.lines[-40:]))
                self._new.wait(min(left, 0.5))

    def _pending(self, regex: re.Pattern[str], start: int) -> bool:
        return any(regex.search(line) for line in self.lines[start:])

    def mark(self) -> int:
        with self._new:
            return len(self.lines)

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, timeout: float = 5.0) -> None:
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, signal.SIGTERM)
                self.popen.wait(timeout)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                try:
                    os.killpg(self.popen.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.popen.wait(timeout)


def start_hub(port: int = 0, timeout: float = 90.0) -> tuple[Proc, str]:
    # The bridge (ownerKind bridge) and `cam run` (ownerKind service) need those roles: this loopback test hub grants
    # it to anonymous connections (a deployed bridge presents a token with the role instead).
    env = dict(os.environ, PORT=str(port), HOST="127.0.0.1", CAM_ANON_ROLES="pilot,operator,service,bridge")
    proc = Proc(["node", "--import", "tsx", "apps/hub/src/main.ts"], env, REPO, "hub")
    found = proc.wait_line(r"CAM hub listening on (http://\S+)", timeout)
    base = found.group(1).rstrip("/")
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(base + "/healthz", timeout=2) as response:
                if response.status == 200:
                    break
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.stop()
            raise AssertionError(f"hub at {base} never answered /healthz")
        time.sleep(0.05)
    return proc, base


def start_bridge(hub_url: str, domain: int, *extra: str) -> Proc:
    args = [sys.executable, "-m", "cam_dds_bridge", "--hub", hub_url, "--domain", str(domain), *extra]
    return Proc(args, dds_env(), REPO, "bridge")


class Peer:
    """The standalone DDS participant (dds_peer.py) in its own process."""

    def __init__(self, domain: int) -> None:
        self.proc = Proc([sys.executable, str(TESTS / "dds_peer.py"), str(domain)], dds_env(), TESTS, "dds-peer",
                         stdin=True)
        first = self._reply(60.0)
        assert first.get("ready"), first

    def _reply(self, timeout: float) -> dict[str, Any]:
        try:
            return json.loads(self.proc.replies.get(timeout=timeout))
        except queue.Empty:
            raise AssertionError("dds peer did not answer; output:\n" + "\n".join(self.proc.lines[-40:])) from None

    def call(self, op: str, timeout: float = 15.0, **fields: Any) -> dict[str, Any]:
        assert self.proc.popen.stdin is not None
        self.proc.popen.stdin.write(json.dumps({"op": op, **fields}) + "\n")
        self.proc.popen.stdin.flush()
        return self._reply(timeout + float(fields.get("timeout", 0)))

    def write(self, topic: str, sample: dict[str, Any]) -> None:
        reply = self.call("write", topic=topic, sample=sample)
        assert reply["ok"], reply

    def wait(self, topic: str, match: dict[str, Any], timeout: float = 15.0,
             near: dict[str, Any] | None = None) -> dict[str, Any]:
        reply = self.call("wait", topic=topic, match=match, timeout=timeout, near=near)
        assert reply["ok"], reply
        return reply["sample"]

    def count(self, topic: str, match: dict[str, Any]) -> int:
        return self.call("count", topic=topic, match=match)["count"]

    def stop(self) -> None:
        if self.proc.popen.stdin is not None:
            try:
                self.proc.popen.stdin.close()
            except OSError:
                pass
        self.proc.stop()
