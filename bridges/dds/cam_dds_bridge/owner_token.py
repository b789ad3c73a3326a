"""The bridge's owner token on disk, so that a restarted bridge comes back as the same owner.

The hub gives the first Hello for an owner id a secret (Welcome.ownerToken) and refuses a later Hello
for that id without it. A bridge started with ``--owner-token-file FILE`` presents the token the file
holds (if any) and writes the newest one the hub sends back into it, readable by its user only.
"""

import os
from pathlib import Path


def read_owner_token(path: str | os.PathLike[str]) -> str | None:
    """The token the file holds, or None when there is no file yet (a first start)."""
    try:
        text = Path(path).read_text(encoding="utf-8").strip()
    except FileNotFoundError:
        return None
    if not text or any(c.isspace() for c in text):
        raise ValueError(f"owner token file {path}: expected one token on one line")
    return text


def write_owner_token(path: str | os.PathLike[str], token: str) -> None:
    """Writes the token atomically, mode 0600 (a temporary file beside it, then a rename)."""
    target = Path(path)
    temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(token + "\n")
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
