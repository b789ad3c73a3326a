"""The /diag hub driven by pysignalr (asyncio, WebSockets, JSON, negotiate version 0)."""
import asyncio
from contextlib import asynccontextmanager
from typing import Any, AsyncIterator

from pysignalr.client import SignalRClient
from pysignalr.messages import CompletionMessage
from pysignalr.protocol.abstract import Protocol
from pysignalr.protocol.messagepack import MessagepackProtocol

WAIT_S = 10


@asynccontextmanager
async def running(url: str, protocol: Protocol | None = None) -> AsyncIterator[SignalRClient]:
    """A connected client; its run loop is stopped on the way out."""
    client = SignalRClient(url, protocol=protocol, retry_count=1)
    opened = asyncio.Event()

    async def on_open() -> None:
        opened.set()

    client.on_open(on_open)
    task = asyncio.create_task(client.run())
    try:
        done, _ = await asyncio.wait({task, asyncio.create_task(opened.wait())}, timeout=WAIT_S,
                                     return_when=asyncio.FIRST_COMPLETED)
        if task in done:
            task.result()  # re-raises why the client stopped
        assert opened.is_set(), f"pysignalr did not connect to {url} within {WAIT_S} s"
        yield client
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)


async def invoke(client: SignalRClient, method: str, args: list[Any]) -> CompletionMessage:
    loop = asyncio.get_running_loop()
    completed: asyncio.Future[CompletionMessage] = loop.create_future()

    async def on_completion(message: Any) -> None:
        if not completed.done():
            completed.set_result(message)

    await client.send(method, args, on_invocation=on_completion)
    return await asyncio.wait_for(completed, WAIT_S)


def test_echo(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url) as client:
            done = await invoke(client, "Echo", ["hello from pysignalr"])
            assert done.error is None
            assert done.result == "hello from pysignalr"
            obj = {"lat": 37.7786, "lon": -122.3893, "tags": ["a", "b"]}
            assert (await invoke(client, "Echo", [obj])).result == obj

    asyncio.run(scenario())


def test_throw_reports_the_message(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url) as client:
            errors: list[str] = []

            async def on_error(message: Any) -> None:
                errors.append(message.error)

            client.on_error(on_error)
            done = await invoke(client, "Throw", ["no landing slot"])
            assert done.error is not None and "no landing slot" in done.error
            assert errors and "no landing slot" in errors[0]

    asyncio.run(scenario())


def test_counter_stream(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url) as client:
            loop = asyncio.get_running_loop()
            items: list[int] = []
            finished: asyncio.Future[Any] = loop.create_future()

            async def on_next(item: Any) -> None:
                items.append(item)

            async def on_complete(message: Any) -> None:
                finished.set_result(message)

            async def on_error(message: Any) -> None:
                finished.set_exception(AssertionError(f"stream failed: {message.error}"))

            await client.stream("Counter", [5, 10], on_next=on_next, on_complete=on_complete, on_error=on_error)
            await asyncio.wait_for(finished, WAIT_S)
            assert items == [0, 1, 2, 3, 4]

    asyncio.run(scenario())


def test_broadcast_reaches_two_connections(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url) as a, running(diag_url) as b:
            loop = asyncio.get_running_loop()
            at_a: asyncio.Future[Any] = loop.create_future()
            at_b: asyncio.Future[Any] = loop.create_future()

            def receiver(fut: asyncio.Future[Any]):
                async def on_broadcast(args: list[Any]) -> None:
                    if not fut.done():
                        fut.set_result(args)
                return on_broadcast

            a.on("Broadcast", receiver(at_a))
            b.on("Broadcast", receiver(at_b))
            done = await invoke(a, "Broadcast", [{"from": "pysignalr"}])
            assert done.error is None
            assert await asyncio.wait_for(at_a, WAIT_S) == [{"from": "pysignalr"}]
            assert await asyncio.wait_for(at_b, WAIT_S) == [{"from": "pysignalr"}]

    asyncio.run(scenario())


def test_client_result(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url) as client:
            async def on_ask(args: list[Any]) -> str:
                return f"pysignalr answers {args[0]}"

            client.on("Ask", on_ask)
            done = await invoke(client, "AskClient", ["how"])
            assert done.error is None
            assert done.result == "pysignalr answers how"

    asyncio.run(scenario())


def test_messagepack_echo_stream_and_broadcast(diag_url: str) -> None:
    async def scenario() -> None:
        async with running(diag_url, MessagepackProtocol()) as a, running(diag_url, MessagepackProtocol()) as b:
            loop = asyncio.get_running_loop()
            done = await invoke(a, "Echo", [{"n": 3, "list": [1, 2]}])
            assert done.error is None
            assert done.result == {"n": 3, "list": [1, 2]}

            items: list[int] = []
            finished: asyncio.Future[Any] = loop.create_future()

            async def on_next(item: Any) -> None:
                items.append(item)

            async def on_complete(message: Any) -> None:
                finished.set_result(message)

            await a.stream("Counter", [3, 5], on_next=on_next, on_complete=on_complete)
            await asyncio.wait_for(finished, WAIT_S)
            assert items == [0, 1, 2]

            at_b: asyncio.Future[Any] = loop.create_future()

            async def on_broadcast(args: list[Any]) -> None:
                if not at_b.done():
                    at_b.set_result(args)

            b.on("Broadcast", on_broadcast)
            await invoke(a, "Broadcast", ["packed"])
            assert await asyncio.wait_for(at_b, WAIT_S) == ["packed"]

    asyncio.run(scenario())
