"""puppetcam's desktop app (PyQt6): camera views, fit overlay, 3D view and timeline.

Only this package imports Qt; it calls into :mod:`puppetcam` for everything else. The app itself is still
to be built (its issue depends on capture, detection, timeline and export); this package exists so that the
layout and the packaging are in place.
"""
