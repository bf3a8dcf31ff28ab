"""Capture: frames from USB cameras, video files and image sequences, read alone or several in lockstep,
recorded to and replayed from session folders. No Qt here.

The first stage of the pipeline; it imports nothing from the later stages.
"""

from .device import DeviceMode, DeviceSource, parse_size
from .faults import FaultySource
from .frames import Frame, SourceProperties
from .images import ImageSequenceSource
from .memory import MemorySource
from .probe import CameraInfo, list_cameras
from .multi import CameraStatus, CaptureStats, FrameSet, MultiCapture
from .recorder import SessionWriter, record, stop_on_interrupt
from .session import (SESSION_FORMAT, SESSION_VERSION, Session, SessionCamera, load_session, open_session,
                      recover_session)
from .source import CaptureError, FrameSource
from .spec import source_from_spec, source_kind
from .video import VideoFileSource

__all__ = [
    "CameraInfo", "CameraStatus", "CaptureError", "CaptureStats", "DeviceMode", "DeviceSource", "FaultySource",
    "Frame", "FrameSet", "FrameSource", "ImageSequenceSource", "MemorySource", "MultiCapture", "SESSION_FORMAT",
    "SESSION_VERSION", "Session", "SessionCamera", "SessionWriter", "SourceProperties", "VideoFileSource",
    "list_cameras", "load_session", "open_session", "parse_size", "record", "recover_session", "source_from_spec",
    "source_kind", "stop_on_interrupt",
]
