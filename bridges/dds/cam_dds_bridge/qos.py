"""DDS topic names and QoS of each CAM topic (the table in README.md).

- AgentState: keep-last 1 per agent, volatile; best-effort by default (the newest state matters,
  a lost one is replaced 0.1 s later), reliable when configured.
- AgentAnnouncement and the world events (NoFlyZone, SarOperation, ConvoyPlan): reliable,
  transient-local, keep-last 1 per key, so a reader that joins late learns every live agent and
  the current zones, operations and plans. Removed agents are disposed.
- AgentCommand, AgentRemoved, OwnershipChanged: reliable and volatile: a command is never
  replayed to a late joiner (a stale command flown late is worse than none).

The bridge reads with volatile durability, so writers of any durability match it; it requests
reliable delivery on every topic but AgentState, so DDS writers of commands, announcements and
events must be reliable (the default of most DDS vendors for writers).
"""

from cyclonedds.core import Policy, Qos
from cyclonedds.util import duration

TOPIC_PREFIX = "cam/"

RELIABLE = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))

LATCHED = {"AgentAnnouncement", "NoFlyZone", "SarOperation", "ConvoyPlan"}
HISTORY_DEPTH = {"AgentCommand": 16, "AgentRemoved": 4, "OwnershipChanged": 4}


def topic_name(topic: str) -> str:
    return TOPIC_PREFIX + topic


def writer_qos(topic: str, state_reliable: bool = False) -> Qos:
    if topic == "AgentState":
        reliability = RELIABLE if state_reliable else Policy.Reliability.BestEffort
        return Qos(reliability, Policy.Durability.Volatile, Policy.History.KeepLast(1))
    durability = Policy.Durability.TransientLocal if topic in LATCHED else Policy.Durability.Volatile
    return Qos(RELIABLE, durability, Policy.History.KeepLast(HISTORY_DEPTH.get(topic, 1)))


def reader_qos(topic: str, ignore_own: bool = True) -> Qos:
    """The bridge's readers: volatile (match any writer), and deaf to the bridge's own writers."""
    policies = [Policy.Durability.Volatile, Policy.History.KeepLast(HISTORY_DEPTH.get(topic, 1) if topic != "AgentState" else 1)]
    policies.append(Policy.Reliability.BestEffort if topic == "AgentState" else RELIABLE)
    if ignore_own:
        policies.append(Policy.IgnoreLocal.Participant)
    return Qos(*policies)
