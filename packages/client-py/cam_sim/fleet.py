"""Fleet: agents a program owns and flies itself, for modules that bring their own vehicles.

Each agent is a point mass that follows the commands the hub delivers for it (hold, takeoff, land, waypoints,
velocity; others hold), within its vehicle type's speed, acceleration and climb limits. States go out at `rate`
per second in one batch; after every reconnect the fleet announces its agents again, with their current states,
so they stay in the world (the hub holds them while the owner is away). This is deliberately simple kinematics;
the browser and the worker fly the full vehicle models of packages/sim.
"""

import asyncio
import logging
import math
from dataclasses import dataclass, field
from typing import Any

from .client import CamClient, Status
from .errors import HubError, HubUnavailable
from .models import AgentCommand, AgentState, Command, FlightMode, VehicleType

log = logging.getLogger("cam.fleet")


@dataclass(frozen=True)
class Limits:
    speed: float  # m/s, horizontal
    accel: float  # m/s^2
    climb: float  # m/s
    descent: float  # m/s


# The orders of magnitude of packages/sim's vehicles (a quadrotor: 16 m/s, 4 m/s^2, 5 m/s up, 3 m/s down).
LIMITS: dict[str, Limits] = {"quadrotor": Limits(16.0, 4.0, 5.0, 3.0), "vtol": Limits(70.0, 3.0, 6.0, 4.0)}


@dataclass
class FlownAgent:
    id: str
    type: VehicleType
    name: str
    position: list[float]
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw: float = 0.0
    mode: FlightMode = "hold"
    command: Command | None = None
    target: list[float] | None = None  # hold point
    leg: int = 0  # next waypoint
    epoch: int | None = None
    seq: int = 0
    t: float = 0.0

    def state(self) -> AgentState:
        state: AgentState = {"id": self.id, "seq": self.seq, "t": round(self.t, 6), "position": list(self.position),
                             "velocity": list(self.velocity), "attitude": [0.0, 0.0, self.yaw], "mode": self.mode}
        if self.epoch is not None:
            state["epoch"] = self.epoch
        return state


def _toward(a: FlownAgent, point: list[float], speed: float, limits: Limits) -> list[float]:
    """The velocity that flies to `point` at `speed`, slowing down to stop there."""
    d = [point[i] - a.position[i] for i in range(3)]
    dist = math.sqrt(sum(x * x for x in d))
    if dist < 1e-6:
        return [0.0, 0.0, 0.0]
    v = min(speed, math.sqrt(2 * limits.accel * 0.5 * dist))  # brake at half the acceleration limit
    return [x / dist * v for x in d]


class Fleet:
    def __init__(self, client: CamClient, rate: float = 10.0) -> None:
        if not rate > 0:
            raise ValueError(f"rate: must be greater than 0 states per second, got {rate}")
        self.client = client
        self.rate = rate
        self.agents: dict[str, FlownAgent] = {}
        self._task: asyncio.Task[None] | None = None
        client.on_agent_command(self._on_command)
        client.on_status(self._on_status)

    async def add(self, agent_id: str, type: VehicleType, position: list[float], name: str | None = None,
                  yaw: float = 0.0, command: Command | None = None) -> FlownAgent:
        """Announces a new agent of this client and starts flying it (hover at `position` unless `command`)."""
        a = FlownAgent(agent_id, type, name or agent_id, [float(x) for x in position], yaw=yaw)
        a.target = list(a.position)
        await self._announce(a)
        self.agents[agent_id] = a
        if command is not None:
            self.apply(agent_id, command)
        return a

    def apply(self, agent_id: str, command: Command) -> None:
        a = self.agents[agent_id]
        a.command, a.leg = command, 0
        if command["kind"] == "hold":
            a.target, a.mode = list(command.get("position") or a.position), "hold"
        elif command["kind"] == "takeoff":
            a.target, a.mode = [a.position[0], a.position[1], float(command["altitude"])], "takeoff"
        elif command["kind"] == "land":
            a.target, a.mode = [a.position[0], a.position[1], 0.0], "land"
        elif command["kind"] == "waypoints":
            a.mode = "waypoint"
        elif command["kind"] == "velocity":
            a.mode = "velocity"
        else:  # attitude and convoy control need the full models: hover where it is
            log.warning("%s: %s commands are not flown by a Fleet; holding", agent_id, command["kind"])
            a.command, a.target, a.mode = {"kind": "hold"}, list(a.position), "hold"

    def step(self, dt: float) -> None:
        for a in self.agents.values():
            limits = LIMITS.get(a.type, LIMITS["quadrotor"])
            want = self._wanted_velocity(a, limits)
            for i in range(3):  # acceleration limit, per axis
                dv = max(-limits.accel * dt, min(limits.accel * dt, want[i] - a.velocity[i]))
                a.velocity[i] += dv
            h = math.hypot(a.velocity[0], a.velocity[1])
            if h > limits.speed:
                a.velocity[0] *= limits.speed / h
                a.velocity[1] *= limits.speed / h
            a.velocity[2] = max(-limits.descent, min(limits.climb, a.velocity[2]))
            for i in range(3):
                a.position[i] += a.velocity[i] * dt
            if h > 0.5:
                a.yaw = math.atan2(a.velocity[1], a.velocity[0])
            if a.mode == "land" and a.position[2] <= 0.05:
                a.position[2], a.velocity, a.mode = 0.0, [0.0, 0.0, 0.0], "landed"
            a.t += dt
            a.seq += 1

    def _wanted_velocity(self, a: FlownAgent, limits: Limits) -> list[float]:
        c = a.command
        if a.mode == "landed":
            return [0.0, 0.0, 0.0]
        if c is not None and c["kind"] == "velocity":
            return [float(x) for x in c["velocity"]]
        if c is not None and c["kind"] == "waypoints":
            points: list[Any] = c["waypoints"]
            tolerance = float(c.get("tolerance", 5.0))
            while a.leg < len(points) and math.dist(points[a.leg], a.position) < tolerance:
                a.leg += 1
                if a.leg == len(points) and c.get("loop"):
                    a.leg = 0
            if a.leg >= len(points):
                a.command, a.target, a.mode = {"kind": "hold"}, [float(x) for x in points[-1]], "hold"
            else:
                return _toward(a, [float(x) for x in points[a.leg]], float(c.get("speed", 10.0)), limits)
        return _toward(a, a.target or a.position, limits.speed, limits)

    def start(self) -> None:
        if self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._run())

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except BaseException:
                pass
            self._task = None

    async def _run(self) -> None:
        dt = 1.0 / self.rate
        loop = asyncio.get_running_loop()
        next_at = loop.time()
        while True:
            self.step(dt)
            if self.client.connected:
                self.client.publish_states([a.state() for a in self.agents.values() if a.epoch is not None])
            next_at += dt
            await asyncio.sleep(max(0.0, next_at - loop.time()))

    async def _announce(self, a: FlownAgent) -> None:
        reply = await self.client.announce({"id": a.id, "type": a.type, "ownerId": self.client.owner_id,
                                            "ownerKind": self.client.owner_kind, "name": a.name, "state": a.state()})
        a.epoch = reply["epoch"]

    def _on_command(self, message: AgentCommand) -> None:
        if message["agentId"] in self.agents:
            self.apply(message["agentId"], message["command"])

    async def _on_status(self, status: Status) -> None:
        if status != "connected" or self.client.connects < 2:
            return
        for a in list(self.agents.values()):  # back after a reconnect: announce again, where they are now
            try:
                await self._announce(a)
            except (HubError, HubUnavailable) as exc:
                log.warning("%s not announced again: %s", a.id, exc)
