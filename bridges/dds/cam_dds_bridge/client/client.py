"""CamClient: the CAM hub over SignalR (JSON hub protocol, WebSockets) from asyncio Python.

Each connection is a fresh pysignalr client: negotiate, handshake, Hello, then the remembered
subscriptions. When the socket drops the client says 'reconnecting', waits with exponential
backoff (with jitter) and connects again from scratch, so a hub restart never leaves a stale
connection id behind. Hub refusals reject the awaited call with HubError carrying the hub's text
(``AgentState: position.2: must be a finite number``).
"""

import asyncio
import inspect
import logging
import os
import random
import time
from collections import defaultdict
from collections.abc import Awaitable, Callable
from typing import Any, Literal

import orjson
from pysignalr.client import SignalRClient
from pysignalr.messages import CompletionMessage, Message
from pysignalr.protocol.json import JSONProtocol

from .messages import (
    PROTOCOL_VERSION,
    TOPICS,
    AgentAnnouncement,
    AgentCommand,
    AgentRemoved,
    AgentState,
    ConvoyPlan,
    NoFlyZone,
    OwnerKind,
    SarOperation,
    Subscription,
    TopicName,
    Welcome,
    WorldDescription,
    WorldSnapshot,
)

Status = Literal["connecting", "connected", "reconnecting", "disconnected"]
Handler = Callable[[Any], Awaitable[None] | None]

log = logging.getLogger("cam.client")


class _JsonProtocol(JSONProtocol):
    """pysignalr's JSON hub protocol, encoding with orjson: several times faster, and a NaN or
    infinity becomes null (which the hub refuses, naming the field) instead of invalid JSON."""

    def encode(self, message: Message | Any) -> str:
        return orjson.dumps(message.dump()).decode() + self.record_separator


class HubError(Exception):
    """The hub refused an invocation; the message is the hub's (topic, field and problem)."""


class HubUnavailable(ConnectionError):
    """No connection to the hub right now (it is down, or the client is reconnecting)."""


class ProtocolMismatch(RuntimeError):
    """The hub speaks another protocol version; reconnecting cannot help."""


class CamClient:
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
    ) -> None:
        self.url = url
        # A bearer token for hubs that need a role (a bridge needs 'bridge'); CAM_TOKEN by default.
        self.access_token = access_token if access_token is not None else (os.environ.get("CAM_TOKEN") or None)
        # The hub's proof of owner_id (Welcome.ownerToken): presented in every Hello, kept from every Welcome.
        # Persist it beside owner_id to come back as the same owner after a restart.
        self.owner_token = owner_token
        self.owner_id = owner_id
        self.owner_kind = owner_kind
        self.name = name
        self.capacity = capacity
        self.reconnect = reconnect
        self.invoke_timeout = invoke_timeout
        self.connect_timeout = connect_timeout
        self.backoff_initial = backoff_initial
        self.backoff_max = backoff_max
        self._random = random.Random(seed)
        self.max_batch_bytes = max_batch_bytes

        self.connection_id: str | None = None
        self.world: WorldDescription | None = None
        self.welcome: Welcome | None = None
        self.status: Status = "disconnected"
        self.last_error: BaseException | None = None
        self.clock_offset_ms = 0.0  # hub clock minus local clock

        self._handlers: defaultdict[str, list[Handler]] = defaultdict(list)
        self._snapshot_handlers: list[Handler] = []
        self._status_handlers: list[Handler] = []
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
        """Connects and says Hello; raises if the hub cannot be reached within connect_timeout."""
        client = cls(url, owner_id, owner_kind, name, **options)
        client.start()
        try:
            await client.wait_connected(client.connect_timeout)
        except BaseException:
            await client.close()
            raise
        return client

    def start(self) -> None:
        """Starts connecting in the background (and reconnecting, unless reconnect=False)."""
        if self._supervisor is None:
            self._supervisor = asyncio.get_running_loop().create_task(self._supervise())

    async def wait_connected(self, timeout: float) -> None:
        waiter = asyncio.ensure_future(self._connected.wait())
        assert self._supervisor is not None, "start() first"
        done, _ = await asyncio.wait({waiter, self._supervisor}, timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
        if waiter in done:
            return
        waiter.cancel()
        if self._fatal is not None:
            raise self._fatal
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
        self._set_status("disconnected")

    # ---- handlers ---------------------------------------------------------------------------

    def on(self, topic: TopicName, handler: Handler) -> Callable[[], None]:
        """Calls handler(payload) for every message of `topic`; returns a function that unsubscribes it."""
        if topic not in TOPICS:
            raise ValueError(f"unknown topic {topic!r}; topics: {', '.join(TOPICS)}")
        self._handlers[topic].append(handler)
        return lambda: self._handlers[topic].remove(handler) if handler in self._handlers[topic] else None

    def on_snapshot(self, handler: Handler) -> Callable[[], None]:
        self._snapshot_handlers.append(handler)
        return lambda: self._snapshot_handlers.remove(handler) if handler in self._snapshot_handlers else None

    def on_status(self, handler: Handler) -> Callable[[], None]:
        self._status_handlers.append(handler)
        return lambda: self._status_handlers.remove(handler) if handler in self._status_handlers else None

    # ---- hub methods ------------------------------------------------------------------------

    async def subscribe(self, topics: list[TopicName], agent_ids: list[str] | None = None,
                        batched: bool | None = None) -> WorldSnapshot:
        """Subscribes (again after every reconnect) and returns the world snapshot."""
        sub: Subscription = {"topics": list(topics)}
        if agent_ids is not None:
            sub["agentIds"] = list(agent_ids)
        if batched is not None:
            sub["batched"] = batched
        snapshot: WorldSnapshot = await self.invoke("Subscribe", sub)
        self._subscriptions.append(sub)
        await self._emit(self._snapshot_handlers, snapshot)
        return snapshot

    async def keep_subscribed(self, topics: list[TopicName], agent_ids: list[str] | None = None,
                              batched: bool | None = None) -> None:
        """Like subscribe, but also works while offline: applied on every (re)connect."""
        if self._sr is not None and self._connected.is_set():
            await self.subscribe(topics, agent_ids, batched)
            return
        sub: Subscription = {"topics": list(topics)}
        if agent_ids is not None:
            sub["agentIds"] = list(agent_ids)
        if batched is not None:
            sub["batched"] = batched
        self._subscriptions.append(sub)

    async def unsubscribe(self, topics: list[TopicName]) -> None:
        sub: Subscription = {"topics": list(topics)}
        await self.invoke("Unsubscribe", sub)
        for kept in self._subscriptions:
            kept["topics"] = [t for t in kept["topics"] if t not in topics]
        self._subscriptions = [s for s in self._subscriptions if s["topics"]]

    async def announce(self, announcement: AgentAnnouncement) -> dict[str, int]:
        return await self.invoke("Announce", announcement)

    def publish_state(self, state: AgentState) -> None:
        """Fire-and-forget; states published in one loop turn go out as one PublishStates batch."""
        self._pending_states[state["id"]] = state  # the newest state of an agent replaces a queued one
        if not self._flush_scheduled:
            self._flush_scheduled = True
            asyncio.get_running_loop().call_soon(self._flush_states)

    def publish_states(self, states: list[AgentState]) -> None:
        for state in states:
            self.publish_state(state)

    async def send_command(self, command: AgentCommand) -> Any:
        return await self.invoke("SendCommand", command)

    async def remove_agent(self, removed: AgentRemoved) -> Any:
        return await self.invoke("RemoveAgent", removed)

    async def publish_no_fly_zone(self, zone: NoFlyZone) -> Any:
        return await self.invoke("PublishNoFlyZone", zone)

    async def publish_sar_operation(self, operation: SarOperation) -> Any:
        return await self.invoke("PublishSarOperation", operation)

    async def publish_convoy_plan(self, plan: ConvoyPlan) -> Any:
        return await self.invoke("PublishConvoyPlan", plan)

    async def get_snapshot(self) -> WorldSnapshot:
        return await self.invoke("GetSnapshot")

    async def time(self) -> int:
        return await self.invoke("Time")

    def hub_now(self) -> float:
        """Estimated hub clock, ms since the Unix epoch."""
        return time.time() * 1000.0 + self.clock_offset_ms

    async def invoke(self, method: str, *args: Any) -> Any:
        """Invokes a hub method and returns its result; HubError if refused, HubUnavailable if offline."""
        sr = self._sr
        if sr is None:
            return await self._invoke_on(None, method, args)
        return await self._invoke_on(sr, method, args)

    def send(self, method: str, *args: Any) -> None:
        """Invokes a hub method without waiting for (or getting) a result."""
        sr = self._sr
        if sr is None or not self._connected.is_set():
            raise HubUnavailable(f"{method}: not connected to the hub")
        task = asyncio.get_running_loop().create_task(sr.send(method, list(args)))
        task.add_done_callback(_log_send_failure(method))

    # ---- internals --------------------------------------------------------------------------

    async def _invoke_on(self, sr: SignalRClient | None, method: str, args: tuple[Any, ...]) -> Any:
        if sr is None:
            raise HubUnavailable(f"{method}: not connected to the hub ({self.status})")
        future: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._pending.add(future)

        async def on_completion(message: CompletionMessage) -> None:
            if future.done():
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
            length = len(orjson.dumps(state)) + 1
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
            log.warning("hub %s: %s; reconnecting in %.2f s", self.url,
                        self.last_error or "connection lost", delay)
            await asyncio.sleep(delay)
        self._set_status("disconnected")

    def hello(self) -> dict[str, Any]:
        """The Hello this client sends on every (re)connect."""
        hello: dict[str, Any] = {"protocolVersion": PROTOCOL_VERSION, "ownerId": self.owner_id,
                                 "ownerKind": self.owner_kind}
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

    async def _connect_once(self) -> bool:
        """One connection from negotiate to loss; returns True if it got as far as Hello."""
        headers = {"Authorization": f"Bearer {self.access_token}"} if self.access_token else None
        sr = SignalRClient(self.url, protocol=_JsonProtocol(), retry_count=1,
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
        for topic in TOPICS:
            sr.on(topic, self._dispatcher(topic))

        run = asyncio.get_running_loop().create_task(sr.run())
        hello_done = False
        try:
            await _first(run, opened.wait(), timeout=self.connect_timeout, what=f"connect to {self.url}")
            welcome: Welcome = await self._invoke_on(sr, "Hello", (self.hello(),))
            if welcome.get("protocolVersion") != PROTOCOL_VERSION:
                raise ProtocolMismatch(
                    f"hub {self.url} speaks protocol version {welcome.get('protocolVersion')}, "
                    f"this client speaks {PROTOCOL_VERSION}")
            hello_done = True
            self.welcomed(welcome)
            sent = time.time() * 1000.0
            hub_time = await self._invoke_on(sr, "Time", ())
            self.clock_offset_ms = float(hub_time) - (sent + time.time() * 1000.0) / 2
            self._sr = sr
            for sub in list(self._subscriptions):
                snapshot = await self._invoke_on(sr, "Subscribe", (sub,))
                await self._emit(self._snapshot_handlers, snapshot)
            self._connected.set()
            self.last_error = None
            self._set_status("connected")
            log.info("connected to %s as %s (connection %s)", self.url, self.owner_id, self.connection_id)
            await _first(run, closed.wait(), timeout=None, what="connection")
            self.last_error = ConnectionError("connection lost")
        finally:
            self._connected.clear()
            self._sr = None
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
            await self._emit(self._handlers.get(topic, []), payload)

        return dispatch

    async def _emit(self, handlers: list[Handler], payload: Any) -> None:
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


async def _first(run: "asyncio.Task[None]", waitable: Awaitable[Any], timeout: float | None, what: str) -> None:
    """Waits for `waitable`; raises the reason if the pysignalr run task ends first."""
    waiter = asyncio.ensure_future(waitable)
    done, _ = await asyncio.wait({run, waiter}, timeout=timeout, return_when=asyncio.FIRST_COMPLETED)
    if waiter in done:
        return
    waiter.cancel()
    if run in done:
        exc = run.exception()
        raise ConnectionError(f"{what}: {exc or 'closed'}")
    raise TimeoutError(f"{what}: timed out after {timeout:g} s")


def _log_send_failure(method: str) -> Callable[["asyncio.Task[None]"], None]:
    def done(task: "asyncio.Task[None]") -> None:
        if not task.cancelled() and task.exception() is not None:
            log.warning("%s not sent: %s", method, task.exception())

    return done
