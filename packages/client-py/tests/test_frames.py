"""Compact state frames in the SDK: the decoder against the protocol's TypeScript encoder, and subscribers with
encoding 'compact' (JSON and MessagePack) and regions against a real hub."""

import asyncio
import json
import random
import struct
import subprocess
from collections.abc import Callable
from typing import Any

import pytest

from conftest import run
from hubproc import REPO, token

from cam_sim import CamClient, FrameError, StateFrame, decode_frame
from cam_sim.analysis import StateStream
from cam_sim.frames import FLIGHT_MODES, NO_EPOCH, HandleTable

PROTOCOLS = ["json", "messagepack"]
SCHEMA = REPO / "packages/protocol/schema/AgentStateFrame.schema.json"


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def random_state(rng: random.Random, agent: str, seq: int) -> dict[str, Any]:
    """A state anywhere within 20 km of the origin, where the docs promise 1 mm."""
    return {"id": agent, "seq": seq, "t": seq * 0.1 + rng.random(),
            "position": [rng.uniform(-20_000, 20_000), rng.uniform(-20_000, 20_000), rng.uniform(0, 3_000)],
            "velocity": [rng.uniform(-40, 40) for _ in range(3)],
            "attitude": [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3.1, 3.1)],
            "mode": rng.choice(FLIGHT_MODES)}


def assert_same(frame: StateFrame, i: int, want: dict[str, Any]) -> None:
    """State i of a frame is `want` at the documented precision: the float32 of each vector component (so within
    1 mm for a position within 20 km), t, seq and mode exactly."""
    got = frame.state(i)
    assert got["id"] == want["id"] and got["seq"] == want["seq"] and got["t"] == want["t"]
    assert got["mode"] == want["mode"]
    for key, tolerance in (("position", 1e-3), ("velocity", 1e-4), ("attitude", 1e-6)):
        assert got[key] == [f32(x) for x in want[key]], key  # type: ignore[literal-required]
        assert all(abs(g - w) <= tolerance for g, w in zip(got[key], want[key])), key  # type: ignore[literal-required]


def ts_encode(states: list[dict[str, Any]], handles: dict[str, int], handle_space: int, hub_time: float,
              blocks: list[list[int]] | None = None) -> str:
    """A frame from the protocol's TypeScript encoder (base64)."""
    payload = {"states": states, "handles": handles, "handleSpace": handle_space, "hubTime": hub_time}
    if blocks is not None:
        payload["blocks"] = blocks
    done = subprocess.run(["node", "--import", "tsx", str(REPO / "packages/protocol/scripts/encode-frame.ts")],
                          input=json.dumps(payload), capture_output=True, text=True, cwd=REPO, timeout=90, check=True)
    return done.stdout.strip()


class Frames:
    """Decoded frames a client receives, awaited with a bound."""

    def __init__(self, client: CamClient) -> None:
        self.frames: list[StateFrame] = []
        self.errors: list[FrameError] = []
        self.raw: list[Any] = []
        self._changed = asyncio.Event()
        client.on_state_frame(self._put)
        client.on_frame_error(self._put)
        client.on_agent_state_frame(lambda message: self.raw.append(message["frame"]))

    def _put(self, item: Any) -> None:
        (self.errors if isinstance(item, FrameError) else self.frames).append(item)
        self._changed.set()

    def latest(self, agent: str) -> tuple[StateFrame, int] | None:
        for frame in reversed(self.frames):
            for i in range(frame.count):
                if frame.ids[i] == agent:
                    return frame, i
        return None

    async def until(self, done: Callable[[], Any], what: str, timeout: float = 15.0) -> Any:
        async def wait() -> Any:
            while not (result := done()):
                self._changed.clear()
                await self._changed.wait()
            return result

        try:
            return await asyncio.wait_for(wait(), timeout)
        except (asyncio.TimeoutError, TimeoutError):
            raise AssertionError(f"{what} within {timeout} s; got {len(self.frames)} frames, errors {self.errors}") from None


def has_seq(frames: Frames, agents: list[str], seq: int) -> Callable[[], bool]:
    def done() -> bool:
        found = [frames.latest(a) for a in agents]
        return all(f is not None and f[0].seq[f[1]] >= seq for f in found)

    return done


async def own(hub: str, owner: str, agents: dict[str, dict[str, Any]]) -> tuple[CamClient, dict[str, int]]:
    """An owner that announced `agents` (id -> first state); returns it and each agent's ownership epoch."""
    client = await CamClient.connect(hub, owner, access_token=token("pilot"))
    epochs = {}
    for agent, first in agents.items():
        result = await client.announce({"id": agent, "type": "quadrotor", "ownerId": owner, "ownerKind": "external",
                                        "name": agent, "state": first})
        epochs[agent] = result["epoch"]
    return client, epochs


def test_decoder_reads_the_schema_example_and_frames_of_the_typescript_encoder() -> None:
    example = json.loads(SCHEMA.read_text())["examples"][0]["frame"]
    frame = decode_frame(example, {1: "a", 2: "b"})
    assert frame.count == 2 and frame.ids == ["a", "b"] and list(frame.handles) == [1, 2]
    assert frame.state(0)["id"] == "a" and frame.mode_of(0) in FLIGHT_MODES

    rng = random.Random(20)
    states = [random_state(rng, f"ts-{i}", rng.randrange(1, 2**31)) for i in range(7)]
    states[2]["epoch"] = 5
    handles = {s["id"]: 100 + i for i, s in enumerate(states)}
    # Three blocks, as a region subscriber gets them (one per grid cell), the middle one empty.
    text = ts_encode(states, handles, 77, 1_765_000_000_123.5, blocks=[[0, 1, 2], [], [3, 4, 5, 6]])
    ids = {h: a for a, h in handles.items()}
    for encoded in (text, __import__("base64").b64decode(text)):  # JSON's base64 text and MessagePack's bin
        frame = decode_frame(encoded, ids)
        assert (frame.count, frame.handle_space, frame.hub_time) == (7, 77, 1_765_000_000_123.5)
        for i, want in enumerate(states):
            assert_same(frame, i, want)
        assert frame.epoch[2] == 5 and frame.state(2)["epoch"] == 5
        assert frame.epoch[0] == NO_EPOCH and "epoch" not in frame.state(0)
        assert [s["id"] for s in frame.states()] == [s["id"] for s in states]


def test_columns_as_numpy_arrays_and_a_bad_encoding_argument() -> None:
    np = pytest.importorskip("numpy")
    rng = random.Random(11)
    states = [random_state(rng, f"np-{i}", i + 1) for i in range(4)]
    frame = decode_frame(ts_encode(states, {s["id"]: i + 1 for i, s in enumerate(states)}, 1, 0.0))
    cols = frame.numpy()
    assert cols["position"].shape == (4, 3) and cols["position"].dtype == np.float32
    assert cols["position"][3].tolist() == [f32(x) for x in states[3]["position"]]
    assert cols["handle"].tolist() == [1, 2, 3, 4] and cols["t"].tolist() == [s["t"] for s in states]
    with pytest.raises(ValueError, match=r"^encoding: 'binary' is not an encoding; use 'json' or 'compact'$"):
        run(CamClient("http://127.0.0.1:1/hub", "x").subscribe(["AgentState"], encoding="binary"))  # type: ignore[arg-type]


def test_truncated_or_corrupt_frames_raise_an_error_naming_the_problem() -> None:
    rng = random.Random(7)
    good = __import__("base64").b64decode(ts_encode([random_state(rng, "c-1", 1)], {"c-1": 1}, 3, 0.0))
    cases = [
        (good[:10], r"frame: 10 bytes, shorter than the 24-byte header"),
        (good[:40], r"frame: block 0 of 1 states overruns the frame \(40 bytes, 1 states\)"),
        (bytes([9]) + good[1:], r"frame: layout version 9, this decoder reads version 1"),
        (good[:4] + struct.pack("<I", 2) + good[8:], r"frame: header says 2 states, blocks hold 1"),
        (good[:12] + struct.pack("<I", 2) + good[16:], r"frame: block 1 starts past the end"),
        ("not*base64", r"frame: not base64"),
        (12, r"frame: expected bytes \(MessagePack bin\) or base64 text, got int"),
    ]
    for data, message in cases:
        with pytest.raises(FrameError, match=r"^AgentStateFrame: " + message):
            decode_frame(data)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_a_compact_subscriber_decodes_exactly_the_states_published(hub: str, protocol: str) -> None:
    async def body() -> None:
        rng = random.Random(14)
        agents = [f"cf-{protocol}-{i}" for i in range(6)]
        owner, epochs = await own(hub, f"cf-owner-{protocol}", {a: random_state(rng, a, 0) for a in agents})
        watcher = await CamClient.connect(hub, f"cf-watch-{protocol}", access_token=token("viewer"), protocol=protocol)
        try:
            frames, stream = Frames(watcher), StateStream(watcher)
            snapshot = await watcher.subscribe(["AgentState"], encoding="compact")
            assert watcher.frames.space == snapshot["handleSpace"]
            assert all(watcher.frames.ids[e["handle"]] == e["announcement"]["id"] for e in snapshot["agents"])
            for seq in (1, 2):
                published = [random_state(rng, a, seq) for a in agents]
                owner.publish_states(published)  # one loop turn: one PublishStates batch, one frame
                await frames.until(has_seq(frames, agents, seq), f"frames with seq {seq} of every agent")
            for want in published:
                frame, i = frames.latest(want["id"])  # type: ignore[misc]
                assert_same(frame, i, want)
                assert frame.epoch[i] in (NO_EPOCH, epochs[want["id"]])
            last = frames.frames[-1]
            assert last.handle_space == snapshot["handleSpace"] and abs(last.hub_time - await watcher.time()) < 60_000
            assert len(last.position) == 3 * last.count and len(last.t) == last.count  # columns, not dicts
            assert isinstance(frames.raw[-1], bytes if protocol == "messagepack" else str)
            assert not frames.errors and watcher.frames.foreign == 0
            rows = {(r["id"], r["seq"]): r for r in stream.rows}  # the analysis rows take frames too
            assert all(rows[(w["id"], 2)]["x"] == f32(w["position"][0]) for w in published)
        finally:
            await watcher.close()
            await owner.close()

    run(body())


def test_unknown_handles_are_kept_as_none_until_a_snapshot_or_announcement_names_them(hub: str) -> None:
    async def body() -> None:
        rng = random.Random(3)
        watcher = await CamClient.connect(hub, "cf-unknown-watch", access_token=token("viewer"), protocol="messagepack")
        owner = None
        try:
            frames = Frames(watcher)
            await watcher.subscribe(["AgentState"], encoding="compact")  # no AgentAnnouncement: new handles unknown
            owner, _ = await own(hub, "cf-unknown-owner", {"cf-late": random_state(rng, "cf-late", 0)})
            owner.publish_state(random_state(rng, "cf-late", 1))
            frame = await frames.until(lambda: frames.frames[-1] if frames.frames else None, "a frame of cf-late")
            assert frame.ids == [None] and list(frame.states()) == [] and watcher.frames.unknown >= 1
            await watcher.get_snapshot()  # its entries name the handle
            want = random_state(rng, "cf-late", 2)
            owner.publish_state(want)
            found = await frames.until(lambda: frames.latest("cf-late"), "a frame naming cf-late")
            assert_same(found[0], found[1], want)
            assert [s["id"] for s in found[0].states()] == ["cf-late"]
        finally:
            await watcher.close()
            if owner is not None:
                await owner.close()

    run(body())


def test_a_foreign_or_corrupt_frame_is_dropped_and_the_client_keeps_receiving(hub: str) -> None:
    async def body() -> None:
        rng = random.Random(5)
        owner, _ = await own(hub, "cf-bad-owner", {"cf-bad-1": random_state(rng, "cf-bad-1", 0)})
        watcher = await CamClient.connect(hub, "cf-bad-watch", access_token=token("viewer"))
        try:
            frames = Frames(watcher)
            snapshot = await watcher.subscribe(["AgentState"], encoding="compact")
            handle = next(e["handle"] for e in snapshot["agents"] if e["announcement"]["id"] == "cf-bad-1")
            foreign = ts_encode([random_state(rng, "cf-bad-1", 9)], {"cf-bad-1": handle}, snapshot["handleSpace"] + 1, 0)
            receive = watcher._dispatcher("AgentStateFrame")  # the path a frame from the socket takes
            await receive([{"frame": foreign}])
            assert watcher.frames.foreign == 1 and frames.frames == []
            await receive([{"frame": foreign[:20]}])
            await receive([{"nothing": 1}])
            assert [str(e) for e in frames.errors] == [
                "AgentStateFrame: frame: 15 bytes, shorter than the 24-byte header",
                "AgentStateFrame: frame: missing (expected an object with the frame's bytes)"]
            assert watcher.frame_errors == 2 and watcher.connected
            want = random_state(rng, "cf-bad-1", 3)
            owner.publish_state(want)
            found = await frames.until(lambda: frames.latest("cf-bad-1"), "a real frame after the bad ones")
            assert_same(found[0], found[1], want)
        finally:
            await watcher.close()
            await owner.close()

    run(body())


def test_a_region_subscription_gets_states_inside_not_outside_and_update_region_brings_the_rest(hub: str) -> None:
    async def body() -> None:
        rng = random.Random(9)

        def at(agent: str, seq: int, east: float) -> dict[str, Any]:
            return dict(random_state(rng, agent, seq), position=[east + rng.uniform(-50, 50), 500.0, 60.0])

        inside, outside = "cf-region-in", "cf-region-out"  # 10 km apart: far beyond the one-cell margin
        owner, _ = await own(hub, "cf-region-owner", {inside: at(inside, 0, 500), outside: at(outside, 0, 10_500)})
        watcher = await CamClient.connect(hub, "cf-region-watch", access_token=token("viewer"), protocol="messagepack")
        try:
            frames = Frames(watcher)
            box = {"kind": "box", "min": [0.0, 0.0, 0.0], "max": [1_000.0, 1_000.0, 200.0]}
            await watcher.subscribe(["AgentState"], encoding="compact", region=box)  # type: ignore[arg-type]
            for seq in (1, 2, 3):
                batch = [at(inside, seq, 500), at(outside, seq, 10_500)]  # one batch: the hub cuts it by cell
                owner.publish_states(batch)
                await frames.until(has_seq(frames, [inside], seq), f"{inside} seq {seq}")
            assert_same(*frames.latest(inside), batch[0])  # type: ignore[misc]
            assert frames.latest(outside) is None
            count = len(frames.frames)
            await watcher.update_region({"kind": "circle", "center": [10_500.0, 500.0], "radius": 800.0})
            # Agents that come into the region arrive with their latest state before UpdateRegion completes.
            await frames.until(lambda: frames.latest(outside), f"{outside} after update_region", timeout=5)
            assert_same(*frames.latest(outside), batch[1])  # type: ignore[misc]
            assert all(inside not in f.ids for f in frames.frames[count:])
            assert watcher._subscriptions[-1]["region"]["kind"] == "circle"  # what a reconnect subscribes with
        finally:
            await watcher.close()
            await owner.close()

    run(body())



def test_a_frame_that_arrives_before_the_snapshot_waits_for_it_and_is_named_by_it(hub: str) -> None:
    async def body() -> None:
        rng = random.Random(2)
        owner, _ = await own(hub, "cf-early-owner", {"cf-early": random_state(rng, "cf-early", 0)})
        watcher = await CamClient.connect(hub, "cf-early-watch", access_token=token("viewer"))
        try:
            known = await owner.get_snapshot()  # the same hub process: the handle the watcher's snapshot will name
            handle = next(e["handle"] for e in known["agents"] if e["announcement"]["id"] == "cf-early")
            want = random_state(rng, "cf-early", 4)
            early = ts_encode([want], {"cf-early": handle}, known["handleSpace"], 0.0)
            frames = Frames(watcher)
            subscribing = asyncio.ensure_future(watcher.subscribe(["AgentState"], encoding="compact"))
            await asyncio.sleep(0)  # Subscribe is on its way; its snapshot is not back yet
            await watcher._dispatcher("AgentStateFrame")([{"frame": early}])  # as if it overtook the completion
            assert frames.frames == []
            await subscribing
            assert len(frames.frames) >= 1 and frames.frames[0].ids == ["cf-early"]
            assert_same(frames.frames[0], 0, want)
        finally:
            await watcher.close()
            await owner.close()

    run(body())


def test_a_removed_agents_handle_is_forgotten_and_names_the_agent_announced_with_it_next() -> None:
    table = HandleTable()
    table.snapshot({"handleSpace": 9, "agents": [{"announcement": {"id": "a", "handle": 1}, "handle": 1},  # type: ignore[typeddict-item]
                                                 {"announcement": {"id": "b", "handle": 2}, "handle": 2}]})
    table.announced({"id": "c", "handle": 3})  # type: ignore[typeddict-item]
    assert (table.id_of(1), table.id_of(3), len(table.handles)) == ("a", "c", 3)
    table.removed("a")
    assert table.id_of(1) is None and "a" not in table.handles
    table.removed("a")  # again, or an agent never known: nothing happens
    table.removed("zz")
    assert decode_frame(ts_encode([{"id": "x", "seq": 1, "t": 0.5, "position": [1, 2, 3], "velocity": [0, 0, 0],
                                    "attitude": [0, 0, 0], "mode": "hold"}], {"x": 1}, 9, 0.0), table.ids).ids == [None]
    # The hub gives the handle to the next agent announced after its reuse delay.
    table.announced({"id": "d", "handle": 1})  # type: ignore[typeddict-item]
    assert table.id_of(1) == "d"
    # A late removal of the old holder (a client that missed it) leaves the new one; an id announced with another
    # handle leaves its old one naming nobody.
    table.announced({"id": "b", "handle": 5})  # type: ignore[typeddict-item]
    table.removed("a")
    assert (table.id_of(1), table.id_of(2), table.id_of(5), sorted(table.handles)) == ("d", None, "b", ["b", "c", "d"])
    # A snapshot of another handle space starts afresh.
    table.snapshot({"handleSpace": 10, "agents": []})  # type: ignore[typeddict-item]
    assert table.ids == {} and table.handles == {}


def test_a_compact_subscriber_forgets_the_handle_of_an_agent_removed_at_the_hub(hub: str) -> None:
    async def body() -> None:
        rng = random.Random(11)
        watcher = await CamClient.connect(hub, "cf-removed-watch", access_token=token("viewer"))
        owner = None
        try:
            removed = asyncio.Event()
            watcher.on("AgentRemoved", lambda r: removed.set() if r["id"] == "cf-gone" else None)
            await watcher.subscribe(["AgentAnnouncement", "AgentRemoved", "AgentState"], encoding="compact")
            owner, _ = await own(hub, "cf-removed-owner", {"cf-gone": random_state(rng, "cf-gone", 0)})
            frames = Frames(watcher)
            owner.publish_state(random_state(rng, "cf-gone", 1))
            await frames.until(lambda: frames.latest("cf-gone"), "a frame naming cf-gone")
            handle = watcher.frames.handles["cf-gone"]
            assert watcher.frames.id_of(handle) == "cf-gone"
            await owner.remove_agent({"id": "cf-gone", "reason": "removed"})
            await asyncio.wait_for(removed.wait(), 15)
            assert watcher.frames.id_of(handle) is None and "cf-gone" not in watcher.frames.handles
        finally:
            await watcher.close()
            if owner is not None:
                await owner.close()

    run(body())
