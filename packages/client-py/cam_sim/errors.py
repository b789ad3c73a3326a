"""The SDK's exceptions. A refusal carries the hub's own text, which names the field and the limit."""

import re

# The hub words every refusal `<Topic or method>: <field path>: <problem>` (docs/protocol.md).
_REFUSAL = re.compile(r"(?P<subject>[A-Z][A-Za-z]*): (?:(?P<field>[A-Za-z_][\w.\[\]-]*): )?(?P<problem>.+)", re.S)


class HubError(Exception):
    """The hub refused an invocation. `subject` is the topic or method, `field` the field path (None when the
    refusal is about the call, a missing role for one), `problem` the rest of the hub's sentence."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message
        found = _REFUSAL.search(message)
        self.subject: str | None = found.group("subject") if found else None
        self.field: str | None = found.group("field") if found else None
        self.problem: str = found.group("problem") if found else message


class HubUnavailable(ConnectionError):
    """No connection to the hub right now (it is down, refused the token, or the client is reconnecting)."""


class ProtocolMismatch(RuntimeError):
    """The hub speaks another protocol version; reconnecting cannot help."""
