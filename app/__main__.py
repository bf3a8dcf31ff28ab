"""``python -m app``: the same as ``puppetcam-app``."""

import sys

from .cli import main

if __name__ == "__main__":  # not when the solver process (spawned) imports this module as its parent's main
    sys.exit(main())
