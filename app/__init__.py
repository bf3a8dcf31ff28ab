"""puppetcam's desktop app (PyQt6): camera views with the fit overlay, a 3D view, the timeline, capturing keys.

Only this package imports Qt; it calls into :mod:`puppetcam` for capture, detection, solving, the timeline,
project files and export, and contains none of that itself. Start it with ``puppetcam app`` or
``puppetcam-app`` (:mod:`app.main`).
"""
