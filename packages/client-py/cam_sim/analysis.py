"""Rows for analysis: the snapshot, a live stream and MCAP recordings (`cam run --record`, `cam record`) as flat
dicts, one per state, that pandas takes as they are (`to_frame(rows)`; `pip install 'cam-sim-client[pandas]'`).

A state row: id, seq, t (the owner's simulation seconds), x, y, z (m, local ENU), vx, vy, vz (m/s), roll, pitch,
yaw (rad), mode, epoch; stream rows add `time` (hub clock at receipt, seconds since the Unix epoch), recording
rows add `log_time` (seconds: simulation time in a headless recording, hub time in a live one).
"""

import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .models import AgentState, WorldSnapshot

if TYPE_CHECKING:
    import pandas  # type: ignore[import-untyped, unused-ignore]

    from .client import CamClient
    from .frames import StateFrame

Row = dict[str, Any]


def state_row(state: AgentState) -> Row:
    p, v, a = state["position"], state["velocity"], state["attitude"]
    return {"id": state["id"], "seq": state["seq"], "t": state["t"], "x": p[0], "y": p[1], "z": p[2],
            "vx": v[0], "vy": v[1], "vz": v[2], "roll": a[0], "pitch": a[1], "yaw": a[2],
            "mode": state["mode"], "epoch": state.get("epoch")}


def snapshot_rows(snapshot: WorldSnapshot) -> list[Row]:
    """One row per agent of a snapshot: its last state plus type, name, owner and the kind of its command."""
    rows = []
    for agent in snapshot["agents"]:
        ann = agent["announcement"]
        command = agent.get("command")
        rows.append({**state_row(agent["state"]), "epoch": agent["epoch"], "type": ann["type"], "name": ann["name"],
                     "ownerId": ann["ownerId"], "ownerKind": ann["ownerKind"],
                     "command": command["kind"] if command else None})
    return rows


def flatten(message: Any, prefix: str = "") -> Row:
    """Any message as dotted keys (`area.center.lat`, `position.0`), for topics other than AgentState."""
    out: Row = {}
    items: Iterable[tuple[Any, Any]]
    if isinstance(message, dict):
        items = message.items()
    elif isinstance(message, list):
        items = enumerate(message)
    else:
        return {prefix.rstrip("."): message}
    for key, value in items:
        name = f"{prefix}{key}"
        if isinstance(value, (dict, list)) and value:
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


class StateStream:
    """Collects every AgentState a client receives (batched, or in compact frames, or not) as rows; `frame()` gives
    the DataFrame.

        stream = StateStream(client)
        await client.subscribe(["AgentState"])
        ...
        df = stream.frame()
    """

    def __init__(self, client: "CamClient", limit: int | None = None) -> None:
        self.rows: list[Row] = []
        self.limit = limit
        self._client = client
        self._off = [client.on_agent_state(self._add), client.on_agent_state_batch(self._add_batch),
                     client.on_state_frame(self._add_frame)]

    def _add(self, state: AgentState) -> None:
        self.rows.append({**state_row(state), "time": self._client.hub_now() / 1000.0})
        if self.limit is not None and len(self.rows) > self.limit:
            del self.rows[: len(self.rows) - self.limit]

    def _add_batch(self, batch: Any) -> None:
        for state in batch["states"]:
            self._add(state)

    def _add_frame(self, frame: "StateFrame") -> None:
        for state in frame.states():  # compact subscriptions: states of known handles, float32 vectors
            self._add(state)

    def close(self) -> None:
        for off in self._off:
            off()

    def frame(self) -> "pandas.DataFrame":
        return to_frame(self.rows)


def recording_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[tuple[str, float, Any]]:
    """(topic, log_time in seconds, message) of an MCAP recording, in log-time order (needs the `mcap` extra)."""
    try:
        from mcap.reader import make_reader  # type: ignore[import-not-found, unused-ignore]
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("reading recordings needs the mcap extra: pip install 'cam-sim-client[mcap]'") from exc
    wanted = list(topics) if topics is not None else None
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for _schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=True):
            yield channel.topic, message.log_time / 1e9, json.loads(message.data)


def recording_rows(path: str | Path, topic: str = "AgentState") -> list[Row]:
    """The recording's messages of one topic as rows (state rows for AgentState, dotted keys otherwise)."""
    rows = []
    for name, log_time, message in recording_messages(path, [topic]):
        row = state_row(message) if name == "AgentState" else flatten(message)
        rows.append({"log_time": log_time, **row})
    return rows


def to_frame(rows: Iterable[Row]) -> "pandas.DataFrame":
    try:
        import pandas  # type: ignore[import-untyped, unused-ignore]
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("to_frame needs pandas: pip install 'cam-sim-client[pandas]'") from exc
    return pandas.DataFrame(list(rows))
