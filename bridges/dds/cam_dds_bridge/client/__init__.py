"""Python client of the CAM hub: typed publish/subscribe of the protocol's topics over SignalR."""

from .client import CamClient, HubError, HubUnavailable, ProtocolMismatch
from .messages import *  # noqa: F401,F403  (the TypedDicts of every topic)

__all__ = ["CamClient", "HubError", "HubUnavailable", "ProtocolMismatch"]
