# pip install pysignalr==1.3.3
# Connects to the CAM hub, says Hello, subscribes to AgentState and prints every state.
import asyncio
import sys

from pysignalr.client import SignalRClient
from pysignalr.messages import CompletionMessage

HUB_URL = sys.argv[1] if len(sys.argv) > 1 else "http://localhost:8080/hub"
PROTOCOL_VERSION = 1


async def main() -> None:
    client = SignalRClient(HUB_URL)

    async def on_state(arguments: list) -> None:
        state = arguments[0]  # a topic arrives as one argument: a dict shaped like AgentState
        east, north, up = state["position"]
        print(f"{state['id']} seq={state['seq']} at [{east:.1f}, {north:.1f}, {up:.1f}] m, {state['mode']}", flush=True)

    async def on_subscribed(message: CompletionMessage) -> None:
        if message.error is None:
            print(f"{len(message.result['agents'])} agents in the world now", flush=True)

    async def on_welcome(message: CompletionMessage) -> None:
        if message.error is not None:
            return  # on_error below has printed it
        print(f"connected to world {message.result['world']['name']}", flush=True)
        await client.send("Subscribe", [{"topics": ["AgentState"]}], on_invocation=on_subscribed)

    async def on_open() -> None:
        # Runs on every (re)connect: the hub sees a new connection, so say Hello and subscribe again.
        hello = {"protocolVersion": PROTOCOL_VERSION, "ownerId": "python-demo", "ownerKind": "external", "name": "Python demo"}
        await client.send("Hello", [hello], on_invocation=on_welcome)

    async def on_error(message: CompletionMessage) -> None:
        print(f"hub refused a call: {message.error}", file=sys.stderr, flush=True)

    client.on("AgentState", on_state)
    client.on_open(on_open)
    client.on_error(on_error)
    await client.run()


if __name__ == "__main__":
    asyncio.run(main())
