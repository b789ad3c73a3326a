"""Child processes for the SDK tests: the real hub (node apps/hub/src/main.ts) and other programs, with their
output collected by a thread so tests await lines with a bound; and HS256 tokens as `cam token` mints them."""

import base64
import hashlib
import hmac
import json
import os
import re
import signal
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
SECRET = "sdk-tests-secret-0123456789abcdef-0123456789"  # the test hub's CAM_AUTH_SECRET (at least 32 characters)


def _b64(data: bytes) -> str:
    return base64.urlsafe_b64encode(data).rstrip(b"=").decode()


def token(*roles: str, sub: str = "sdk-test", ttl: int = 3600, secret: str = SECRET) -> str:
    """A bearer token with the claims the hub checks: sub, roles, aud 'cam', exp."""
    now = int(time.time())
    header = _b64(json.dumps({"alg": "HS256", "typ": "JWT"}).encode())
    claims = _b64(json.dumps({"sub": sub, "roles": list(roles), "aud": "cam", "iat": now, "exp": now + ttl}).encode())
    signature = hmac.new(secret.encode(), f"{header}.{claims}".encode(), hashlib.sha256).digest()
    return f"{header}.{claims}.{_b64(signature)}"


class Proc:
    def __init__(self, args: list[str], env: dict[str, str], name: str) -> None:
        self.name = name
        self.popen = subprocess.Popen(args, cwd=REPO, env=env, text=True, bufsize=1, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        self.lines: list[str] = []
        self._new = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            with self._new:
                self.lines.append(line.rstrip("\n"))
                self._new.notify_all()
        with self._new:
            self._new.notify_all()

    def wait_line(self, pattern: str, timeout: float) -> re.Match[str]:
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        with self._new:
            while True:
                for line in self.lines:
                    found = regex.search(line)
                    if found:
                        return found
                left = deadline - time.monotonic()
                if left <= 0 or self.popen.poll() is not None:
                    raise AssertionError(f"{self.name}: no line matching {pattern!r} within {timeout} s; output:\n"
                                         + "\n".join(self.lines[-40:]))
                self._new.wait(min(left, 0.5))

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout)

    def stop(self, timeout: float = 10.0) -> None:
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


def spawn_hub(port: int = 0, **env_extra: str) -> Proc:
    """A hub on loopback that needs tokens signed with SECRET; anonymous connections are viewers."""
    env = dict(os.environ, PORT=str(port), HOST="127.0.0.1", CAM_AUTH_SECRET=SECRET, CAM_ANON_ROLES="viewer",
               CAM_WORKERS="0", **env_extra)
    env.pop("CAM_TOKEN", None)
    return Proc(["node", "--import", "tsx", "apps/hub/src/main.ts"], env, "hub")


def start_hub(port: int = 0, timeout: float = 90.0, **env_extra: str) -> tuple[Proc, str]:
    return proc_ready(spawn_hub(port, **env_extra), timeout)


def proc_ready(proc: Proc, timeout: float = 90.0) -> tuple[Proc, str]:
    """Waits for a spawned hub to listen and answer /healthz; returns it and its base URL."""
    base = proc.wait_line(r"CAM hub listening on (http://\S+)", timeout).group(1).rstrip("/")
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(base + "/healthz", timeout=2) as response:
                if response.status == 200:
                    return proc, base
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.stop()
            raise AssertionError(f"hub at {base} never answered /healthz")
        time.sleep(0.05)
