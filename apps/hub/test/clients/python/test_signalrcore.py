"""The /diag hub driven by signalrcore (threads, negotiate version 0, handshake version 0)."""
import socket
import threading
from contextlib import contextmanager, suppress
from typing import Any, Iterator

from signalrcore.hub_connection_builder import HubConnectionBuilder
from signalrcore.protocol.messagepack_protocol import MessagePackHubProtocol
from signalrcore.types import HttpTransportType

WAIT_S = 10


class Box:
    """One value handed from the client's thread to the test, with a bounded wait."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.value: Any = None

    def put(self, value: Any) -> None:
        if not self._event.is_set():
            self.value = value
            self._event.set()

    def get(self, what: str) -> Any:
        assert self._event.wait(WAIT_S), f"waited {WAIT_S} s for {what}"
        return self.value


@contextmanager
def connected(url: str, transport: HttpTransportType = HttpTransportType.web_sockets, messagepack: bool = False) -> Iterator[Any]:
    errors: list[Any] = []
    builder = HubConnectionBuilder().with_url(url, options={"transport": transport})
    if messagepack:
        builder = builder.with_hub_protocol(MessagePackHubProtocol())
    connection = builder.build()
    opened = Box()
    connection.on_open(lambda: opened.put(True))
    connection.on_error(lambda message: errors.append(message))
    connection.errors = errors
    connection.start()
    try:
        opened.get(f"signalrcore to connect to {url}")
        yield connection
    finally:
        # signalrcore's stop() closes its socket and joins a reader thread blocked in recv(), which
        # only returns when the server next sends something (a keep-alive Ping, 15 s). Shutting the
        # socket down first wakes the reader at once; the server sees TCP end without a close frame,
        # as it does whenever signalrcore stops.
        client = getattr(connection.transport, "_client", None)
        sock = getattr(client, "sock", None)
        if isinstance(sock, socket.socket):
            with suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
        connection.stop()


def invoke(connection: Any, method: str, args: list[Any]) -> Any:
    box = Box()
    connection.send(method, args, on_invocation=box.put)
    return box.get(f"the completion of {method}")


def test_echo(diag_url: str) -> None:
    with connected(diag_url) as c:
        assert invoke(c, "Echo", ["hello from signalrcore"]).result == "hello from signalrcore"
        assert invoke(c, "Echo", [[1, 2.5, None, {"k": "v"}]]).result == [1, 2.5, None, {"k": "v"}]
        assert c.errors == []


def test_throw_reaches_on_error(diag_url: str) -> None:
    with connected(diag_url) as c:
        seen = Box()
        c.on_error(seen.put)
        c.send("Throw", ["airspace closed"])
        message = seen.get("the error of Throw")
        assert "airspace closed" in message.error


def test_counter_stream(diag_url: str) -> None:
    with connected(diag_url) as c:
        items: list[Any] = []
        done = Box()
        c.stream("Counter", [5, 50]).subscribe({
            "next": items.append,
            "complete": done.put,
            "error": lambda e: done.put(AssertionError(f"stream failed: {e}")),
        })
        result = done.get("the end of the Counter stream")
        assert not isinstance(result, AssertionError), result
        assert items == [0, 1, 2, 3, 4]


def test_broadcast_reaches_two_connections(diag_url: str) -> None:
    with connected(diag_url) as a, connected(diag_url) as b:
        at_a, at_b = Box(), Box()
        a.on("Broadcast", at_a.put)
        b.on("Broadcast", at_b.put)
        invoke(a, "Broadcast", ["from signalrcore"])
        assert at_a.get("Broadcast at a") == ["from signalrcore"]
        assert at_b.get("Broadcast at b") == ["from signalrcore"]


def test_echo_over_long_polling(diag_url: str) -> None:
    with connected(diag_url, HttpTransportType.long_polling) as c:
        assert invoke(c, "Echo", ["polled"]).result == "polled"


def test_echo_over_server_sent_events(diag_url: str) -> None:
    with connected(diag_url, HttpTransportType.server_sent_events) as c:
        assert invoke(c, "Echo", ["streamed"]).result == "streamed"


def test_messagepack_echo_and_broadcast(diag_url: str) -> None:
    with connected(diag_url, messagepack=True) as a, connected(diag_url, messagepack=True) as b:
        assert invoke(a, "Echo", [{"packed": [1, 2, 3]}]).result == {"packed": [1, 2, 3]}
        at_b = Box()
        b.on("Broadcast", at_b.put)
        invoke(a, "Broadcast", ["packed broadcast"])
        assert at_b.get("Broadcast at b") == ["packed broadcast"]
