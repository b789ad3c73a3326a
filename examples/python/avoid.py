"""Detect and avoid for quadrotors: an on-board intelligence module that runs as its own process on the hub.

    CAM_TOKEN=$(npx cam token --role operator) python examples/python/avoid.py --hub URL

It watches every state (cam_sim, the Python SDK, is all it uses), projects each pair of quadrotors ahead in a
straight line (the horizontal closest point of approach within --lookahead seconds, and the vertical gap there),
and when a pair will come within --rpz metres horizontally and --hpz metres vertically it commands the
lower-priority vehicle of the pair (priority: the smaller agent id goes first) to climb (or, with --manoeuvre
sidestep, to turn 60 degrees, level, to the side that clears the pair soonest) with an ordinary `velocity` command. A
climb levels off once the vehicle is --clearance metres above or below every vehicle it avoids. Once the pair is past its closest approach (moving apart and more
than rpz apart) the vehicle gets its task back: the last command anyone else gave it (from the snapshot and the
AgentCommand topic), sent again; a vehicle with no known task is told to hold where it is.

Prints a JSON line per manoeuvre and resumption on stdout, and `avoid: ready on URL` on stderr once subscribed.
Needs a token with role operator or service (commands to vehicles it does not own).
"""

import argparse
import asyncio
import json
import logging
import math
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from cam_sim import CamClient, HubError, HubUnavailable
from cam_sim.models import (
    AgentAnnouncement,
    AgentCommand,
    AgentRemoved,
    AgentState,
    AgentStateBatch,
    Command,
    WorldSnapshot,
)

log = logging.getLogger("avoid")


@dataclass
class Track:
    state: AgentState
    received: float  # monotonic seconds
    type: str = "quadrotor"

    def at(self, now: float) -> tuple[list[float], list[float]]:
        """Position and velocity extrapolated to `now` (straight line, at most 1 s: older states stay as they are)."""
        age = min(max(now - self.received, 0.0), 1.0)
        p, v = self.state["position"], self.state["velocity"]
        return [p[i] + v[i] * age for i in range(3)], list(v)


@dataclass
class Manoeuvre:
    kind: str  # "climb" or "sidestep"
    against: set[str] = field(default_factory=set)
    levelled: bool = False


@dataclass
class Settings:
    lookahead: float = 10.0
    rpz: float = 30.0
    hpz: float = 15.0
    climb_rate: float = 4.0
    clearance: float = 25.0
    manoeuvre: str = "climb"
    period: float = 0.2


def closest_approach(pa: list[float], va: list[float], pb: list[float], vb: list[float]) -> tuple[float, float, float]:
    """(tcpa, horizontal distance at it, vertical gap at it) of b relative to a; tcpa >= 0."""
    d = [pb[i] - pa[i] for i in range(3)]
    v = [vb[i] - va[i] for i in range(3)]
    vv = v[0] * v[0] + v[1] * v[1]
    tcpa = max(0.0, -(d[0] * v[0] + d[1] * v[1]) / vv) if vv > 1e-9 else 0.0
    dh = math.hypot(d[0] + v[0] * tcpa, d[1] + v[1] * tcpa)
    dz = abs(d[2] + v[2] * tcpa)
    return tcpa, dh, dz


class Avoider:
    def __init__(self, client: CamClient, settings: Settings) -> None:
        self.client = client
        self.s = settings
        self.tracks: dict[str, Track] = {}
        self.tasks: dict[str, Command] = {}
        self.active: dict[str, Manoeuvre] = {}
        self.manoeuvres = 0
        self.resumptions = 0
        client.on_snapshot(self._on_snapshot)
        client.on_agent_announcement(self._on_announcement)
        client.on_agent_state(self._on_state)
        client.on_agent_state_batch(self._on_batch)
        client.on_agent_command(self._on_command)
        client.on_agent_removed(self._on_removed)

    # ---- what the module sees -----------------------------------------------------------------

    def _on_snapshot(self, snapshot: WorldSnapshot) -> None:
        now = time.monotonic()
        for agent in snapshot["agents"]:
            ann = agent["announcement"]
            self.tracks[ann["id"]] = Track(agent["state"], now, ann["type"])
            command = agent.get("command")
            if command is not None and ann["id"] not in self.active:
                self.tasks[ann["id"]] = command

    def _on_announcement(self, ann: AgentAnnouncement) -> None:
        self.tracks[ann["id"]] = Track(ann["state"], time.monotonic(), ann["type"])

    def _on_state(self, state: AgentState) -> None:
        track = self.tracks.get(state["id"])
        if track is None:
            self.tracks[state["id"]] = Track(state, time.monotonic())
        elif state["seq"] >= track.state["seq"] or state.get("epoch", 0) != track.state.get("epoch", 0):
            track.state, track.received = state, time.monotonic()

    def _on_batch(self, batch: AgentStateBatch) -> None:
        for state in batch["states"]:
            self._on_state(state)

    def _on_command(self, command: AgentCommand) -> None:
        if command["issuedBy"] == self.client.owner_id:
            return  # our own manoeuvre, not a task
        self.tasks[command["agentId"]] = command["command"]
        self.active.pop(command["agentId"], None)  # someone else took over: their command is the task now

    def _on_removed(self, removed: AgentRemoved) -> None:
        self.tracks.pop(removed["id"], None)
        self.tasks.pop(removed["id"], None)
        self.active.pop(removed["id"], None)

    # ---- the cycle ----------------------------------------------------------------------------

    def conflicts(self, now: float) -> list[tuple[str, str]]:
        """Pairs (a, b), a < b, of flying quadrotors predicted to come within rpz and hpz within the lookahead."""
        ids = sorted(i for i, t in self.tracks.items() if t.type == "quadrotor" and t.state["mode"] != "landed")
        seen = {i: self.tracks[i].at(now) for i in ids}
        found = []
        for n, a in enumerate(ids):
            pa, va = seen[a]
            for b in ids[n + 1:]:
                pb, vb = seen[b]
                if math.hypot(pb[0] - pa[0], pb[1] - pa[1]) > self.s.rpz + 2 * 16.0 * self.s.lookahead:
                    continue  # too far apart to meet within the lookahead at any quadrotor speed
                tcpa, dh, dz = closest_approach(pa, va, pb, vb)
                if tcpa <= self.s.lookahead and dh < self.s.rpz and dz < self.s.hpz:
                    found.append((a, b))
        return found

    async def cycle(self) -> None:
        now = time.monotonic()
        for a, b in self.conflicts(now):
            if b in self.active or a in self.active and b in self.active[a].against:
                if b in self.active:
                    self.active[b].against.add(a)
                continue
            await self._start(b, a, now)  # b: the lower priority (the greater id)
        for agent, m in list(self.active.items()):
            await self._follow_up(agent, m, now)

    async def _start(self, agent: str, against: str, now: float) -> None:
        p, v = self.tracks[agent].at(now)
        if self.s.manoeuvre == "climb":
            velocity = [v[0], v[1], self.s.climb_rate]
        else:  # sidestep: the same speed, level, turned 60 degrees to one side or the other
            q, w = self.tracks[against].at(now)
            turns = []
            for angle in (math.pi / 3, -math.pi / 3):
                c, s = math.cos(angle), math.sin(angle)
                turned = [v[0] * c - v[1] * s, v[0] * s + v[1] * c, 0.0]
                tcpa, dh, _ = closest_approach(p, turned, q, w)
                # The side that clears the protected zone and gets past soonest; else the one that opens the gap more.
                turns.append((dh >= self.s.rpz, -tcpa if dh >= self.s.rpz else dh, turned))
            velocity = max(turns, key=lambda t: (t[0], t[1]))[2]
        if await self._command(agent, {"kind": "velocity", "velocity": velocity}):
            self.active[agent] = Manoeuvre(self.s.manoeuvre, {against})
            self.manoeuvres += 1
            report("manoeuvre", agent=agent, against=[against], kind=self.s.manoeuvre, at=[round(x, 1) for x in p])

    async def _follow_up(self, agent: str, m: Manoeuvre, now: float) -> None:
        track = self.tracks.get(agent)
        if track is None:
            self.active.pop(agent, None)
            return
        p, v = track.at(now)
        others = [self.tracks[o].at(now) for o in m.against if o in self.tracks]
        if m.kind == "climb" and not m.levelled and all(abs(p[2] - q[2]) >= self.s.clearance for q, _ in others):
            if await self._command(agent, {"kind": "velocity", "velocity": [v[0], v[1], 0.0]}):
                m.levelled = True
        past = all(
            (q[0] - p[0]) * (w[0] - v[0]) + (q[1] - p[1]) * (w[1] - v[1]) > 0  # moving apart
            and math.hypot(q[0] - p[0], q[1] - p[1]) > self.s.rpz
            for q, w in others
        )
        if past:
            task = self.tasks.get(agent, {"kind": "hold", "position": p})
            if await self._command(agent, task):
                del self.active[agent]
                self.resumptions += 1
                report("resume", agent=agent, task=task["kind"])

    async def _command(self, agent: str, command: Any) -> bool:
        try:
            await self.client.send_command({"agentId": agent, "issuedBy": self.client.owner_id, "command": command})
            return True
        except (HubError, HubUnavailable) as exc:
            log.warning("command for %s not sent: %s", agent, exc)
            return False


def report(event: str, **fields: Any) -> None:
    print(json.dumps({"event": event, **fields}), flush=True)


async def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="avoid.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--hub", required=True, help="the hub's /hub URL (http://localhost:8080/hub)")
    ap.add_argument("--token", help="bearer token with role operator or service (default: CAM_TOKEN)")
    ap.add_argument("--owner-id", default="avoid", help="this module's owner id (default avoid)")
    ap.add_argument("--lookahead", type=float, default=10.0, help="seconds ahead (default 10)")
    ap.add_argument("--rpz", type=float, default=30.0, help="horizontal protected radius, metres (default 30)")
    ap.add_argument("--hpz", type=float, default=15.0, help="vertical protected half-height, metres (default 15)")
    ap.add_argument("--climb-rate", type=float, default=4.0, help="m/s (default 4; a quadrotor climbs at most 5)")
    ap.add_argument("--clearance", type=float, default=25.0, help="vertical gap at which a climb levels off, m")
    ap.add_argument("--manoeuvre", choices=["climb", "sidestep"], default="climb")
    ap.add_argument("--period", type=float, default=0.2, help="seconds between detection cycles (default 0.2)")
    ap.add_argument("--protocol", choices=["json", "messagepack"], default="messagepack")
    args = ap.parse_args(argv)
    for name in ("lookahead", "rpz", "hpz", "climb_rate", "clearance", "period"):
        if not getattr(args, name) > 0:
            ap.error(f"--{name.replace('_', '-')}: must be greater than 0, got {getattr(args, name)}")
    settings = Settings(args.lookahead, args.rpz, args.hpz, args.climb_rate, args.clearance, args.manoeuvre, args.period)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="avoid: %(message)s")
    logging.getLogger("pysignalr").setLevel(logging.ERROR)

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    client = CamClient(args.hub, args.owner_id, "external", "Detect and avoid", access_token=args.token,
                       protocol=args.protocol)
    avoider = Avoider(client, settings)
    await client.keep_subscribed(["AgentAnnouncement", "AgentState", "AgentCommand", "AgentRemoved"], batched=True)
    client.start()
    try:
        await client.wait_connected(30)
    except (HubError, HubUnavailable) as exc:
        print(f"avoid: {exc}", file=sys.stderr)
        await client.close()
        return 1
    print(f"avoid: ready on {args.hub} as {args.owner_id}", file=sys.stderr, flush=True)
    try:
        while not stop.is_set():
            if client.connected:
                await avoider.cycle()
            try:
                await asyncio.wait_for(stop.wait(), settings.period)
            except (asyncio.TimeoutError, TimeoutError):
                pass
    finally:
        await client.close()
    print(f"avoid: {avoider.manoeuvres} manoeuvres, {avoider.resumptions} resumptions", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main()))
