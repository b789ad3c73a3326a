"""CamClient: the CAM hub over SignalR (WebSockets; JSON or MessagePack) from asyncio Python.

Each connection is a fresh pysignalr client: negotiate, handshake, Hello (with the owner token the hub gave
earlier), the hub clock, then the remembered subscriptions. When the socket drops the client says
'reconnecting', waits with exponential backoff (with jitter) and connects again from scratch, so a hub restart
never leaves a stale connection id behind. Hub refusals reject the awaited call with HubError carrying the hub's
text (``AgentState: position.2: must be a finite number``), its subject and field parsed out.
"""

import asyncio
import inspect
import logging
import os
import random
import time
from collections import defaultdict
from collections.abc import Awaitable, Callable, Sequence
from typing import Any, Literal

import aiohttp
from pysignalr.client import SignalRClient
from pysignalr.exceptions import AuthorizationError
from pysignalr.messages import CompletionMessage, Message

from .errors import HubError, HubUnavailable, ProtocolMismatch
from .frames import FrameError, HandleTable, StateFrame
from .models import (
    CLIENT_METHODS,
    PROTOCOL_VERSION,
    TOPICS,
    AgentAnnouncement,
    AgentCommand,
    AgentRemoved,
    AgentState,
    AnnounceResult,
    ConvoyPlan,
    Handler,
    Hello,
    HubMethods,
    NoFlyZone,
    OwnerKind,
    Region,
    SarOperation,
    Subscription,
    TopicHandlers,
    TopicName,
    Welcome,
    WorldDescription,
    WorldSnapshot,
)
from .wire import HubProtocol, encoded_size, make_protocol

Status = Literal["connecting", "connected", "reconnecting", "disconnected"]

log = logging.getLogger("cam.client")

#: The environment variable a hub client reads its bearer token from (as `cam token` prints it).
TOKEN_ENV = "CAM_TOKEN"


class CamClient(TopicHandlers):
    """One owner on the hub. `hub` holds every hub method as a typed coroutine; the methods here add what a
    program wants on top (remembered subscriptions, batched states, the clock offset)."""

    def __init__(
        self,
        url: str,
        owner_id: str,
        owner_kind: OwnerKind = "external",
        name: str | None = None,
        *,
        capacity: int | None = None,
        reconnect: bool = True,
        invoke_timeout: float = 10.0,
        connect_timeout: float = 10.0,
        backoff_initial: float = 0.25,
        backoff_max: float = 5.0,
        seed: int | None = None,
        max_batch_bytes: int = 24_000,
        access_token: str | None = None,
        owner_token: str | None = None,
        protocol: HubProtocol = "json",
    ) -> None:
        make_protocol(protocol)  # refuses an unknown protocol name now, not at the first connect
        self.url = url
        self.protocol: HubProtocol = protocol
        # A bearer token for hubs that need a role (a bridge needs 'bridge'); CAM_TOKEN by default.
        self.access_token = access_token if access_token is not None else (os.environ.get(TOKEN_ENV) or None)
        # The hub's proof of owner_id (Welcome.ownerToken): presented in every Hello, kept from every Welcome.
        # Persist it beside owner_id to come back as the same owner after a restart of this program.
        self.owner_token = owner_token
        self.owner_id = owner_id
        self.owner_kind: OwnerKind = owner_kind
        self.name = name
        self.capacity = capacity
        self.reconnect = reconnect
        self.invoke_timeout = invoke_timeout
        self.connect_timeout = connect_timeout
        self.backoff_initial = backoff_initial
        self.backoff_max = backoff_max
        self._random = random.Random(seed)
        self.max_batch_bytes = max_batch_bytes
        self.hub = HubMethods(self.invoke)

        self.connection_id: str | None = None
        self.world: WorldDescription | None = None
        self.welcome: Welcome | None = None
        self.status: Status = "disconnected"
        self.last_error: BaseException | None = None
        self.clock_offset_ms = 0.0  # hub clock minus local clock
        self.connects = 0  # successful Hellos so far

        self._handlers: defaultdict[str, list[Handler[Any]]] = defaultdict(list)
        self._snapshot_handlers: list[Handler[WorldSnapshot]] = []
        self._status_handlers: list[Handler[Status]] = []
        self._frame_handlers: list[Handler[StateFrame]] = []
        self._frame_error_handlers: list[Handler[FrameError]] = []
        # handle -> agent id for compact state frames, from snapshots and announcements, forgotten on removals
        self.frames = HandleTable()
        self.frame_errors = 0  # frames that could not be decoded
        # Frames that arrive while a Subscribe is under way wait for its snapshot, which names their handles.
        self._subscribing = 0
        self._held_frames: list[Any] = []
        self._subscriptions: list[Subscription] = []
        self._sr: SignalRClient | None = None
        self._pending: set[asyncio.Future[Any]] = set()
        self._connected = asyncio.Event()
        self._closing = False
        self._supervisor: asyncio.Task[None] | None = None
        self._fatal: BaseException | None = None
        self._pending_states: dict[str, AgentState] = {}
        self._flush_scheduled = False
        self.dropped_states = 0  # states published while not connected

    # ---- lifecycle --------------------------------------------------------------------------

    @classmethod
    async def connect(cls, url: str, owner_id: str, owner_kind: OwnerKind = "external", name: str | None = None,
                      **options: Any) -> "CamClient":
        """Connects and says Hello; raises HubUnavailable if the hub cannot be reached within connect_timeout,
        HubError if it refuses the Hello (a missing role, a wrong owner token)."""
        client = cls(url, owner_id, owner_kind, name, **options)
        client.start()
        try:
            await client.wait_connected(client.connect_timeout)
        except BaseException:
            await client.close()
            raise
        return client

    async def __aenter__(self) -> "CamClient":
        if self._supervisor is None:
            self.start()
            await self.wait_connected(self.connect_timeout)
        return self

    async def __aexit__(self, *_exc: object) -> None:
        await self.close()

    def start(self) -> None:
        """Starts connecting in the background (and reconnecting, unless reconnect=False)."""
        if self._supervisor is None:
            self._closing = False
            self._supervisor = asyncio.get_running_loop().create_task(self._supervise())

    async def wait_connected(self, timeout: float) -> None:
        assert self._supervisor is not None, "start() first"
        waiter = asyncio.ensure_future(self._connected.wait())
        done, _ = await asyncio.wait({waiter, self._supervisor}, timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
        if waiter in done:
            return
        waiter.cancel()
        if self._fatal is not None:
            raise self._fatal
        if isinstance(self.last_error, HubError) and not self.reconnect:
            raise self.last_error
        reason = f": {self.last_error}" if self.last_error else ""
        raise HubUnavailable(f"could not connect to {self.url} within {timeout:g} s{reason}")

    async def close(self) -> None:
        self._closing = True
        if self._supervisor is not None:
            self._supervisor.cancel()
            try:
                await self._supervisor
            except BaseException:
                pass
            self._supervisor = None
        self._set_status("disconnected")

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    # ---- handlers ---------------------------------------------------------------------------

    def on(self, topic: Any, handler: Handler[Any]) -> Callable[[], None]:
        """Calls handler(payload) for every message of `topic` (or client method such as StatesRefused); returns
        a function that removes it. `on_agent_state(handler)` and the like are the typed spellings."""
        if topic not in TOPICS and topic not in CLIENT_METHODS:
            raise ValueError(f"unknown topic {topic!r}; topics: {', '.join(TOPICS)}; "
                             f"client methods: {', '.join(CLIENT_METHODS)}")
        self._handlers[topic].append(handler)
        return lambda: self._handlers[topic].remove(handler) if handler in self._handlers[topic] else None

    def on_snapshot(self, handler: Handler[WorldSnapshot]) -> Callable[[], None]:
        """Called with the snapshot of every Subscribe, the ones after a reconnect too."""
        self._snapshot_handlers.append(handler)
        return lambda: self._snapshot_handlers.remove(handler) if handler in self._snapshot_handlers else None

    def on_status(self, handler: Handler[Status]) -> Callable[[], None]:
        self._status_handlers.append(handler)
        return lambda: self._status_handlers.remove(handler) if handler in self._status_handlers else None

    def on_state_frame(self, handler: Handler[StateFrame]) -> Callable[[], None]:
        """Called with every compact state frame, decoded into columns (`StateFrame`; `frame.states()` gives
        AgentState dicts). Frames of another handleSpace are ignored (`client.frames.foreign` counts them).
        `on_agent_state_frame` still gets the raw message."""
        self._frame_handlers.append(handler)
        return lambda: self._frame_handlers.remove(handler) if handler in self._frame_handlers else None

    def on_frame_error(self, handler: Handler[FrameError]) -> Callable[[], None]:
        """Called with the FrameError of a frame that could not be decoded (the connection carries on)."""
        self._frame_error_handlers.append(handler)
        return lambda: self._frame_error_handlers.remove(handler) if handler in self._frame_error_handlers else None

    # ---- hub methods ------------------------------------------------------------------------

    async def subscribe(self, topics: Sequence[TopicName] | Subscription, agent_ids: Sequence[str] | None = None,
                        batched: bool | None = None, *, encoding: Literal["json", "compact"] | None = None,
                        region: Region | None = None) -> WorldSnapshot:
        """Subscribes (again after every reconnect) and returns the world snapshot. encoding="compact": states
        arrive as AgentStateFrame (see on_state_frame); region: only states of agents in it (ENU metres)."""
        sub = _subscription(topics, agent_ids, batched, encoding, region)
        self._subscribing += 1
        try:
            snapshot: WorldSnapshot = await self.invoke("Subscribe", sub)
            self.frames.snapshot(snapshot)
        finally:
            await self._subscribed()
        self._subscriptions.append(sub)
        await self._emit(self._snapshot_handlers, snapshot)
        return snapshot

    async def keep_subscribed(self, topics: Sequence[TopicName] | Subscription,
                              agent_ids: Sequence[str] | None = None, batched: bool | None = None, *,
                              encoding: Literal["json", "compact"] | None = None, region: Region | None = None) -> None:
        """Like subscribe, but also works while offline: applied on every (re)connect."""
        if self._sr is not None and self._connected.is_set():
            await self.subscribe(topics, agent_ids, batched, encoding=encoding, region=region)
            return
        self._subscriptions.append(_subscription(topics, agent_ids, batched, encoding, region))

    async def update_region(self, region: Region | None) -> None:
        """Moves the region of the state subscription (None: the whole world). Agents that come into it arrive
        with their latest state before this returns; the new region is also the one used after a reconnect."""
        await self.hub.update_region({"region": region})
        for kept in self._subscriptions:
            if "AgentState" in kept["topics"] and "agentIds" not in kept:
                if region is None:
                    kept.pop("region", None)
                else:
                    kept["region"] = region

    async def unsubscribe(self, topics: Sequence[TopicName]) -> None:
        await self.invoke("Unsubscribe", {"topics": list(topics)})
        for kept in self._subscriptions:
            kept["topics"] = [t for t in kept["topics"] if t not in topics]
        self._subscriptions = [s for s in self._subscriptions if s["topics"]]

    async def announce(self, announcement: AgentAnnouncement) -> AnnounceResult:
        return await self.hub.announce(announcement)

    def publish_state(self, state: AgentState) -> None:
        """Fire-and-forget; states published in one loop turn go out as one PublishStates batch."""
        self._pending_states[state["id"]] = state  # the newest state of an agent replaces a queued one
        if not self._flush_scheduled:
            self._flush_scheduled = True
            asyncio.get_running_loop().call_soon(self._flush_states)

    def publish_states(self, states: Sequence[AgentState]) -> None:
        for state in states:
            self.publish_state(state)

    async def send_command(self, command: AgentCommand) -> None:
        await self.hub.send_command(command)

    async def remove_agent(self, removed: AgentRemoved) -> None:
        await self.hub.remove_agent(removed)

    async def publish_no_fly_zone(self, zone: NoFlyZone) -> None:
        await self.hub.publish_no_fly_zone(zone)

    async def publish_sar_operation(self, operation: SarOperation) -> None:
        await self.hub.publish_sar_operation(operation)

    async def publish_convoy_plan(self, plan: ConvoyPlan) -> None:
        await self.hub.publish_convoy_plan(plan)

    async def get_snapshot(self) -> WorldSnapshot:
        snapshot = await self.hub.get_snapshot()
        self.frames.snapshot(snapshot)
        return snapshot

    async def time(self) -> int:
        """The hub clock now (ms since the Unix epoch), as the hub answers Time."""
        return await self.hub.time()

    async def sync_clock(self) -> float:
        """Measures the hub clock offset again (Time, halfway through the round trip); returns it in ms."""
        self.clock_offset_ms = await self._measure_offset(self._sr)
        return self.clock_offset_ms

    def hub_now(self) -> float:
        """Estimated hub clock, ms since the Unix epoch."""
        return time.time() * 1000.0 + self.clock_offset_ms

    async def invoke(self, method: str, *args: Any) -> Any:
        """Invokes a hub method and returns its result; HubError if refused, HubUnavailable if offline."""
        return await self._invoke_on(self._sr, method, args)

    def send(self, method: str, *args: Any) -> None:
        """Invokes a hub method without waiting for (or getting) a result."""
        sr = self._sr
        if sr is None or not self._connected.is_set():
            raise HubUnavailable(f"{method}: not connected to the hub")
        task = asyncio.get_running_loop().create_task(sr.send(method, list(args)))
        task.add_done_callback(_log_send_failure(method))

    def hello(self) -> Hello:
        """The Hello this client sends on every (re)connect."""
        hello: Hello = {"protocolVersion": PROTOCOL_VERSION, "ownerId": self.owner_id, "ownerKind": self.owner_kind}
        if self.name is not None:
            hello["name"] = self.name
        if self.capacity is not None:
            hello["capacity"] = self.capacity
        if self.owner_token is not None:
            hello["ownerToken"] = self.owner_token
        return hello

    def welcomed(self, welcome: Welcome) -> None:
        """Takes in the hub's Welcome: connection id, world, and the owner token if it issued one."""
        self.welcome, self.connection_id, self.world = welcome, welcome["connectionId"], welcome["world"]
        token = welcome.get("ownerToken")
        if isinstance(token, str) and token:
            self.owner_token = token

    # ---- internals --------------------------------------------------------------------------

    async def _invoke_on(self, sr: SignalRClient | None, method: str, args: tuple[Any, ...]) -> Any:
        if sr is None:
            raise HubUnavailable(f"{method}: not connected to the hub ({self.status})")
        future: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._pending.add(future)

        async def on_completion(message: Message) -> None:
            if future.done() or not isinstance(message, CompletionMessage):
                return
            if message.error:
                future.set_exception(HubError(message.error))
            else:
                future.set_result(message.result)

        try:
            await sr.send(method, list(args), on_invocation=on_completion)
            return await asyncio.wait_for(asyncio.shield(future), self.invoke_timeout)
        except (asyncio.TimeoutError, TimeoutError):
            raise HubUnavailable(f"{method}: no answer from the hub within {self.invoke_timeout:g} s") from None
        except RuntimeError as exc:  # pysignalr: the socket is closed or not open yet
            raise HubUnavailable(f"{method}: {exc}") from exc
        finally:
            self._pending.discard(future)

    async def _refusal(self, headers: dict[str, str] | None) -> str:
        """The hub's reason for a 401 at negotiate (an expired token, a bad signature, no anonymous access)."""
        try:
            async with aiohttp.ClientSession(headers=headers) as session:
                async with session.post(self.url.rstrip("/") + "/negotiate?negotiateVersion=1",
                                        timeout=aiohttp.ClientTimeout(total=self.connect_timeout)) as response:
                    return (await response.text()).strip() or f"HTTP {response.status}"
        except (aiohttp.ClientError, TimeoutError) as exc:
            return f"no reason given ({exc})"

    async def _measure_offset(self, sr: SignalRClient | None) -> float:
        sent = time.time() * 1000.0
        hub_time = await self._invoke_on(sr, "Time", ())
        return float(hub_time) - (sent + time.time() * 1000.0) / 2

    def _flush_states(self) -> None:
        self._flush_scheduled = False
        states = list(self._pending_states.values())
        self._pending_states.clear()
        if not states:
            return
        if self._sr is None or not self._connected.is_set():
            self.dropped_states += len(states)
            return
        # Batches stay below the hub's message size limit (32 KB by default, as in ASP.NET Core).
        batch: list[AgentState] = []
        size = 0
        for state in states:
            length = encoded_size(state, self.protocol)
            if batch and size + length > self.max_batch_bytes:
                self.send("PublishStates", {"states": batch})
                batch, size = [], 0
            batch.append(state)
            size += length
        if batch:
            self.send("PublishStates", {"states": batch})

    async def _supervise(self) -> None:
        attempt = 0
        while not self._closing:
            self._set_status("connecting" if attempt == 0 and self.connection_id is None else "reconnecting")
            was_connected = False
            try:
                was_connected = await self._connect_once()
            except asyncio.CancelledError:
                raise
            except ProtocolMismatch as exc:
                self._fatal = exc
                log.error("%s", exc)
                break
            except Exception as exc:  # the hub is down, refused us, or went away
                self.last_error = exc
            if self._closing or not self.reconnect:
                break
            attempt = 0 if was_connected else attempt + 1
            delay = min(self.backoff_max, self.backoff_initial * 2 ** max(0, attempt - 1))
            delay *= 0.5 + self._random.random() / 2
            self._set_status("reconnecting")
            log.warning("hub %s: %s; reconnecting in %.2f s", self.url, self.last_error or "connection lost", delay)
            await asyncio.sleep(delay)
        self._set_status("disconnected")

    async def _connect_once(self) -> bool:
        """One connection from negotiate to loss; returns True if it got as far as Hello."""
        headers = {"Authorization": f"Bearer {self.access_token}"} if self.access_token else None
        sr = SignalRClient(self.url, protocol=make_protocol(self.protocol), retry_count=1,
                           connection_timeout=int(max(1, self.connect_timeout)), headers=headers)
        opened, closed = asyncio.Event(), asyncio.Event()

        async def on_open() -> None:
            opened.set()

        async def on_close() -> None:
            closed.set()

        async def on_error(_message: CompletionMessage) -> None:
            return None  # each invocation gets its own completion

        sr.on_open(on_open)
        sr.on_close(on_close)
        sr.on_error(on_error)
        for topic in (*TOPICS, *CLIENT_METHODS):
            sr.on(topic, self._dispatcher(topic))

        run = asyncio.get_running_loop().create_task(sr.run())
        hello_done = False
        try:
            try:
                await _first(run, opened.wait(), timeout=self.connect_timeout, what=f"connect to {self.url}")
            except ConnectionError as exc:
                if _caused_by(exc, AuthorizationError):  # pysignalr keeps no reason: ask the hub for it
                    raise ConnectionError(f"the hub refused the connection (401): {await self._refusal(headers)}") from None
                raise
            welcome: Welcome = await self._invoke_on(sr, "Hello", (self.hello(),))
            if welcome.get("protocolVersion") != PROTOCOL_VERSION:
                raise ProtocolMismatch(
                    f"hub {self.url} speaks protocol version {welcome.get('protocolVersion')}, "
                    f"this client speaks {PROTOCOL_VERSION}")
            hello_done = True
            self.welcomed(welcome)
            self.clock_offset_ms = await self._measure_offset(sr)
            self._sr = sr
            for sub in list(self._subscriptions):
                self._subscribing += 1
                try:
                    snapshot = await self._invoke_on(sr, "Subscribe", (sub,))
                    self.frames.snapshot(snapshot)
                finally:
                    await self._subscribed()
                await self._emit(self._snapshot_handlers, snapshot)
            self.connects += 1
            self._connected.set()
            self.last_error = None
            self._set_status("connected")
            log.info("connected to %s as %s (connection %s)", self.url, self.owner_id, self.connection_id)
            await _first(run, closed.wait(), timeout=None, what="connection")
            self.last_error = ConnectionError("connection lost")
        finally:
            self._connected.clear()
            self._sr = None
            await _close_socket(sr)
            run.cancel()
            try:
                await run
            except BaseException:
                pass
            for future in list(self._pending):
                if not future.done():
                    future.set_exception(HubUnavailable("connection to the hub lost"))
        return hello_done

    def _dispatcher(self, topic: str) -> Callable[[Any], Awaitable[None]]:
        async def dispatch(arguments: Any) -> None:
            payload = arguments[0] if isinstance(arguments, list) and arguments else arguments
            if topic == "AgentAnnouncement" and isinstance(payload, dict):
                self.frames.announced(payload)  # type: ignore[arg-type]
            elif topic == "AgentRemoved" and isinstance(payload, dict) and isinstance(payload.get("id"), str):
                self.frames.removed(payload["id"])
            elif topic == "AgentStateFrame" and self._frame_handlers:
                await self._deliver_frame(payload)
            await self._emit(self._handlers.get(topic, []), payload)

        return dispatch

    async def _subscribed(self) -> None:
        self._subscribing -= 1
        if self._subscribing == 0 and self._held_frames:
            held, self._held_frames = self._held_frames, []
            for payload in held:
                await self._deliver_frame(payload)

    async def _deliver_frame(self, payload: Any) -> None:
        if self._subscribing > 0 and len(self._held_frames) < 10_000:
            self._held_frames.append(payload)
            return
        try:
            if not isinstance(payload, dict) or "frame" not in payload:
                raise FrameError("AgentStateFrame: frame: missing (expected an object with the frame's bytes)")
            frame = self.frames.decode(payload["frame"])
        except FrameError as exc:
            self.frame_errors += 1
            log.warning("%s", exc)
            await self._emit(self._frame_error_handlers, exc)
            return
        if frame is not None:
            await self._emit(self._frame_handlers, frame)

    async def _emit(self, handlers: Sequence[Handler[Any]], payload: Any) -> None:
        for handler in list(handlers):
            try:
                result = handler(payload)
                if inspect.isawaitable(result):
                    await result
            except Exception:  # a failing handler must not take the connection down
                log.exception("handler %r failed", handler)

    def _set_status(self, status: Status) -> None:
        if status == self.status:
            return
        self.status = status
        for handler in list(self._status_handlers):
            try:
                result = handler(status)
                if inspect.isawaitable(result):
                    asyncio.ensure_future(result)
            except Exception:
                log.exception("status handler failed")


def _subscription(topics: Sequence[TopicName] | Subscription, agent_ids: Sequence[str] | None,
                  batched: bool | None, encoding: str | None = None, region: Region | None = None) -> Subscription:
    if encoding is not None and encoding not in ("json", "compact"):
        raise ValueError(f"encoding: {encoding!r} is not an encoding; use 'json' or 'compact'")
    if isinstance(topics, dict):
        given: Subscription = dict(topics)  # type: ignore[assignment]
        if encoding is not None:
            given["encoding"] = encoding  # type: ignore[typeddict-item]
        if region is not None:
            given["region"] = region
        return given
    if isinstance(topics, str):
        raise TypeError("topics: a list of topic names, not one string")
    sub: Subscription = {"topics": list(topics)}
    if agent_ids is not None:
        sub["agentIds"] = list(agent_ids)
    if batched is not None:
        sub["batched"] = batched
    if encoding is not None:
        sub["encoding"] = encoding  # type: ignore[typeddict-item]
    if region is not None:
        sub["region"] = region
    return sub


async def _close_socket(sr: SignalRClient) -> None:
    """Closes the WebSocket with a close frame, so the hub ends the session at once. pysignalr has no stop(): a
    cancelled run() leaves its socket open until the hub's keep-alive timeout, and the hub would hand the
    owner's agents to nobody (or keep a worker that is gone) meanwhile."""
    ws = getattr(getattr(sr, "_transport", None), "_ws", None)
    if ws is None:
        return
    try:
        await asyncio.wait_for(ws.close(), 2.0)
    except Exception:  # already closed, or the hub went away: nothing left to tell it
        pass


def _caused_by(exc: BaseException, kind: type[BaseException]) -> bool:
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, kind):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


async def _first(run: "asyncio.Task[None]", waitable: Awaitable[Any], timeout: float | None, what: str) -> None:
    """Waits for `waitable`; raises the reason if the pysignalr run task ends first."""
    waiter = asyncio.ensure_future(waitable)
    done, _ = await asyncio.wait({run, waiter}, timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
    if waiter in done:
        return
    waiter.cancel()
    if run in done:
        exc = run.exception()
        reason = (str(exc) or type(exc).__name__) if exc is not None else "closed"
        raise ConnectionError(f"{what}: {reason}") from exc
    raise TimeoutError(f"{what}: timed out after {timeout:g} s")


def _log_send_failure(method: str) -> Callable[["asyncio.Task[None]"], None]:
    def done(task: "asyncio.Task[None]") -> None:
        if not task.cancelled() and task.exception() is not None:
            log.warning("%s not sent: %s", method, task.exception())

    return done
