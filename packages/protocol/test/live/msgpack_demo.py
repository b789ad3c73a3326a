"""The Python snippet of docs/protocol.md over the MessagePack hub protocol, as the page's MessagePack
section describes it: the same calls and dicts, only the protocol object differs."""

import asyncio
import sys

from pysignalr.client import SignalRClient
from pysignalr.messages import CompletionMessage
from pysignalr.protocol.messagepack import MessagepackProtocol

HUB_URL = sys.argv[1]


async def main() -> None:
    client = SignalRClient(HUB_URL, protocol=MessagepackProtocol())

    async def on_state(arguments: list) -> None:
        state = arguments[0]
        east, north, up = state["position"]
        print(f"{state['id']} seq={state['seq']} at [{east:.1f}, {north:.1f}, {up:.1f}] m, {state['mode']}", flush=True)

    async def on_subscribed(message: CompletionMessage) -> None:
        if message.error is None:
            print(f"{len(message.result['agents'])} agents in the world now", flush=True)

    async def on_welcome(message: CompletionMessage) -> None:
        if message.error is None:
            print(f"connected to world {message.result['world']['name']}", flush=True)
            await client.send("Subscribe", [{"topics": ["AgentState"]}], on_invocation=on_subscribed)

    async def on_open() -> None:
        hello = {"protocolVersion": 1, "ownerId": "python-msgpack-demo", "ownerKind": "external"}
        await client.send("Hello", [hello], on_invocation=on_welcome)

    async def on_error(message: CompletionMessage) -> None:
        print(f"hub refused a call: {message.error}", file=sys.stderr, flush=True)

    client.on("AgentState", on_state)
    client.on_open(on_open)
    client.on_error(on_error)
    await client.run()


if __name__ == "__main__":
    asyncio.run(main())
