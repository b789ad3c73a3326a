"""Benchmark: 1,000 agents at 10 Hz through the DDS bridge.

One run starts a real hub, the bridge CLI and a DDS reader process (cyclonedds directly), then
publishes N agents' states at R Hz from a SignalR client. Each state carries its send time (wall
clock, seconds) in `t`; the receivers subtract it from their own clock (one machine, one clock).
The baseline is a direct SignalR subscriber of the same hub in the same run.

Prints samples per second and median / p90 / p99 latency for both paths, and the ratio of the
medians (bridge path / direct path). Usage:
  .venv/bin/python bench/dds-bridge.py [--agents 1000] [--rate 10] [--seconds 10] [--reliable]
"""

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bridges" / "dds" / "tests"))

from procs import Proc, dds_env, domain_for, start_bridge, start_hub  # noqa: E402

from cam_dds_bridge.client import CamClient  # noqa: E402

READER = r'''
import json, sys, time
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cam_dds_bridge.types import AgentState
domain, start, stop, reliable = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4] == "1"
dp = DomainParticipant(domain)
rel = Policy.Reliability.Reliable(max_blocking_time=0) if reliable else Policy.Reliability.BestEffort
reader = DataReader(dp, Topic(dp, "cam/AgentState", AgentState), Qos(rel, Policy.History.KeepLast(1)))
print(json.dumps({"ready": True}), flush=True)
lat, count = [], 0
while time.time() < stop + 2.0:
    samples = reader.take(N=4096)
    if not samples:
        time.sleep(0.0005)
        continue
    now = time.time()
    for s in samples:
        if start <= s.t < stop:
            count += 1
            lat.append(now - s.t)
print(json.dumps({"count": count, "latencies": lat}), flush=True)
'''


def summary(name: str, latencies: list[float], count: int, seconds: float, expected: int) -> dict[str, float]:
    lat = sorted(latencies)
    if not lat:
        print(f"{name:>22}: no samples received")
        return {"median_ms": float("nan")}
    pick = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))] * 1000  # noqa: E731
    result = {"rate": count / seconds, "median_ms": statistics.median(lat) * 1000, "p90_ms": pick(0.9),
              "p99_ms": pick(0.99), "delivered": count / expected}
    print(f"{name:>22}: {result['rate']:8.0f} samples/s  delivered {100 * result['delivered']:6.2f}%  "
          f"latency median {result['median_ms']:7.2f} ms  p90 {result['p90_ms']:7.2f} ms  p99 {result['p99_ms']:7.2f} ms")
    return result


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, from /proc (Linux)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def publish_and_listen(url: str, agents: int, rate: float, start: float, stop: float,
                             bridge_pid: int) -> tuple[list[float], int, float, int]:
    publisher = await CamClient.connect(url, "bench-publisher", "external", "bench publisher")
    listener = await CamClient.connect(url, "bench-listener", "external", "bench listener")
    latencies: list[float] = []
    count = 0

    def on_batch(batch: dict) -> None:
        nonlocal count
        now = time.time()
        for s in batch["states"]:
            if start <= s["t"] < stop:
                count += 1
                latencies.append(now - s["t"])

    listener.on("AgentStateBatch", on_batch)
    listener.on("AgentState", lambda s: on_batch({"states": [s]}))
    await listener.subscribe(["AgentState"], batched=True)
    ids = [f"bench-{i:04d}" for i in range(agents)]
    for i, agent_id in enumerate(ids):
        await publisher.announce({"id": agent_id, "type": "quadrotor", "ownerId": "bench-publisher",
                                  "ownerKind": "external", "name": agent_id, "state": _state(agent_id, 0, i, time.time())})
    period, tick = 1.0 / rate, 0
    next_at = time.monotonic()
    cpu_before = cpu_seconds(bridge_pid)
    while time.time() < stop + 0.5:
        tick += 1
        now = time.time()
        publisher.publish_states([_state(agent_id, tick, i, now) for i, agent_id in enumerate(ids)])
        next_at += period
        await asyncio.sleep(max(0.0, next_at - time.monotonic()))
    await asyncio.sleep(1.0)  # let the last ticks arrive
    bridge_cpu = cpu_seconds(bridge_pid) - cpu_before
    await publisher.close()
    await listener.close()
    return latencies, count, bridge_cpu, tick * agents


def _state(agent_id: str, seq: int, index: int, now: float) -> dict:
    return {"id": agent_id, "seq": seq, "t": now, "position": [index * 3.0, seq * 0.5, 50.0],
            "velocity": [5.0, 0.0, 0.0], "attitude": [0.0, 0.0, 0.0], "mode": "waypoint"}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--warmup", type=float, default=3.0)
    parser.add_argument("--reliable", action="store_true", help="reliable cam/AgentState (default best-effort)")
    args = parser.parse_args()

    hub, base = start_hub()
    url = base + "/hub"
    domain = domain_for(177)
    extra = ["--state-reliability", "reliable"] if args.reliable else []
    bridge = start_bridge(url, domain, "--log-level", "WARNING", *extra)
    reader = None
    try:
        time.sleep(0.5)
        start = time.time() + args.warmup + 2.0 + args.agents / 500  # after the announcements and warm-up
        stop = start + args.seconds
        reader = Proc([sys.executable, "-c", READER, str(domain), str(start), str(stop), "1" if args.reliable else "0"],
                      dds_env(), REPO, "dds-reader")
        reader.wait_line(r'"ready"', 30)
        direct, direct_count, bridge_cpu, published = asyncio.run(
            publish_and_listen(url, args.agents, args.rate, start, stop, bridge.popen.pid))
        line = reader.wait_line(r'"count"', 60)
        dds = json.loads(line.string)
        expected = int(args.agents * args.rate * args.seconds)
        load = os.getloadavg()
        print(f"DDS bridge benchmark: {args.agents} agents at {args.rate:g} Hz for {args.seconds:g} s "
              f"({expected} states), cam/AgentState {'reliable' if args.reliable else 'best-effort'}; "
              f"{os.cpu_count()} CPUs, load average {load[0]:.1f}")
        base_result = summary("direct SignalR (base)", direct, direct_count, args.seconds, expected)
        dds_result = summary("hub -> bridge -> DDS", dds["latencies"], dds["count"], args.seconds, expected)
        ratio = dds_result["median_ms"] / base_result["median_ms"]
        print(f"{'bridge CPU':>22}: {bridge_cpu:.2f} s for {published} states published = "
              f"{1e6 * bridge_cpu / max(1, published):.1f} us per state")
        print(f"{'ratio':>22}: median latency bridge/direct = {ratio:.2f}x; "
              f"added by the bridge (median) {dds_result['median_ms'] - base_result['median_ms']:.2f} ms")
        results = REPO / "bench" / "results"
        results.mkdir(parents=True, exist_ok=True)
        (results / "dds-bridge.json").write_text(json.dumps({
            "agents": args.agents, "rateHz": args.rate, "seconds": args.seconds, "reliable": args.reliable,
            "loadAverage": load[0], "direct": base_result, "bridge": dds_result, "medianRatio": ratio,
            "bridgeCpuUsPerState": 1e6 * bridge_cpu / max(1, published)}, indent=2) + "\n")
    finally:
        for proc in (reader, bridge, hub):
            if proc is not None:
                proc.stop()


if __name__ == "__main__":
    main()
