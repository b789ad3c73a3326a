"""SignalR <-> DDS bridge of CAM Sim on Eclipse Cyclone DDS, and a Python client of the CAM hub."""

from .bridge import Bridge
from .convert import ConversionError, to_message, to_struct

__all__ = ["Bridge", "ConversionError", "to_message", "to_struct"]
__version__ = "0.1.0"
