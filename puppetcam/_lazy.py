"""Names of a package imported on first use, the way napari's ``__init__`` and ``lazy_loader.attach`` do it:
``import puppetcam`` stays cheap (no numpy, OpenCV, numba or scipy) until a script touches a name.

The package keeps the list of its public names and where each lives; type checkers read the same list from
the package's ``__init__.pyi``, and a test checks that the two agree and that every name resolves.
"""

from __future__ import annotations

import importlib
import sys


def attach(package: str, *, submodules=(), names=None):
    """``(__getattr__, __dir__, __all__)`` for the package ``package``.

    submodules : names of its submodules (``puppetcam.data``) imported when first used as attributes
    names : {relative module: [names]}, e.g. ``{".pipeline.replay": ["replay"]}``: each name is that module's
    attribute, imported when first asked for and then kept in the package (later look-ups are plain)
    """
    where = {n: module for module, listed in (names or {}).items() for n in listed}
    clash = set(where) & set(submodules)
    if clash:
        raise ValueError(f"{package}: {sorted(clash)} are both submodules and names")
    public = sorted(set(submodules) | set(where))

    def __getattr__(name):
        if name in where:
            value = getattr(importlib.import_module(where[name], package), name)
        elif name in submodules:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(public) | set(vars(sys.modules[package])))

    return __getattr__, __dir__, public
