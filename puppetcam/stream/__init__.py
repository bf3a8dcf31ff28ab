"""The live pose stream: every solved frame and key to listeners on this machine (docs/stream.md).

:class:`Publisher` is puppetcam's end (a TCP server sending JSON lines, never blocking the solver);
:mod:`puppetcam.stream.client` is a reference client in the standard library alone, which the Blender add-on
(integrations/blender/puppetcam_live) vendors.
"""

from .client import DEFAULT_PORT, PROTOCOL, VERSION, NewerVersion, ProtocolError, StreamClient, parse_message
from .publisher import Publisher, StreamStats, parse_address

__all__ = ["DEFAULT_PORT", "PROTOCOL", "VERSION", "NewerVersion", "ProtocolError", "Publisher", "StreamClient",
           "StreamStats", "parse_address", "parse_message"]
