"""Which Python has Blender 5's ``bpy`` module, for the tests that run Blender in a subprocess: the finder the
stream bench uses (:func:`puppetcam.stream.addon.bpy_python`), and what to do when there is none.

bpy 5 pins numpy < 2, and pip then picks an OpenCV 4 for it, which the calibration tests do not pass with: so
.ci/run installs the ``blender`` extra into a virtualenv of its own, ``.venv-blender`` in the checkout.
"""

from puppetcam.stream.addon import bpy_python

__all__ = ["HINT", "bpy_python"]

HINT = ("python3.11 -m venv .venv-blender && .venv-blender/bin/pip install -e '.[blender]' in the checkout "
        "(.ci/run does), or PUPPETCAM_BPY_PYTHON=/path/to/python with bpy")
