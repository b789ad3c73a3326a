"""cam_sim: the Python SDK of the CAM hub.

    async with CamClient("http://localhost:8080/hub", "my-module") as cam:
        cam.on_agent_state(lambda s: print(s["id"], s["position"]))
        snapshot = await cam.subscribe(["AgentState"])

Typed models of every topic and hub method are in cam_sim.models (generated from the protocol's JSON Schema);
compact state frames in cam_sim.frames; rows for pandas in cam_sim.analysis; own agents flown by simple kinematics in cam_sim.fleet.
"""

from .client import TOKEN_ENV, CamClient, Status
from .errors import HubError, HubUnavailable, ProtocolMismatch
from .fleet import Fleet
from .frames import FrameError, HandleTable, StateFrame, decode_frame
from .models import CLIENT_METHODS, METHODS, PROTOCOL_VERSION, TOPIC_TYPES, TOPICS

__all__ = [
    "CLIENT_METHODS",
    "METHODS",
    "PROTOCOL_VERSION",
    "TOKEN_ENV",
    "TOPICS",
    "TOPIC_TYPES",
    "CamClient",
    "Fleet",
    "FrameError",
    "HandleTable",
    "HubError",
    "HubUnavailable",
    "ProtocolMismatch",
    "StateFrame",
    "Status",
    "decode_frame",
]
