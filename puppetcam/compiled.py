"""Whether numba has compiled puppetcam's inner loops on this machine yet, so a first run can say why it waits.

The detector's and the solver's kernels are compiled on first use and kept in numba's on-disk cache
(``cache=True``, next to the sources or in ``NUMBA_CACHE_DIR``). A fresh install pays that once, 45-60 s on the
2-core build machine when idle and longer when it is busy, before the first frame-set; without a word that looks
like a hang. Later runs load the cache in about a second.
"""

from __future__ import annotations

import importlib
from pathlib import Path

# every module with cached kernels that a replay, a solve or a calibration runs
KERNEL_MODULES = ("puppetcam.markers.kernels", "puppetcam.markers.refine", "puppetcam.model.kinematics",
                  "puppetcam.solve.kernel", "puppetcam.solve.kernel_init", "puppetcam.solve.lm",
                  "puppetcam.solve.prior_rows")

NOTE = ("first run on this machine: compiling puppetcam's inner loops (numba), once; about a minute, longer on a "
        "busy machine. Later runs start at once.")


def uncached(modules=KERNEL_MODULES):
    """Names (``module.function``) of the cached kernels of ``modules`` that numba's cache holds nothing for yet.

    All of them on a fresh install, none once a replay has run. A kernel whose cache index this numba does not
    expose is counted as cached: the check may stay silent, never cry wolf.
    """
    missing = []
    for name in modules:
        module = importlib.import_module(name)
        for attr, value in vars(module).items():
            if getattr(value, "__module__", None) != name or getattr(value, "_cache", None) is None:
                continue
            index = _index_path(value)
            if index is not None and not index.exists():
                missing.append(f"{name}.{attr}")
    return missing


def _index_path(dispatcher):
    """The file numba's cache keeps ``dispatcher``'s compiled signatures in, or None where numba does not say
    (the attributes are numba's own, stable since 0.49 but not public)."""
    path = getattr(getattr(getattr(dispatcher, "_cache", None), "_cache_file", None), "_index_path", None)
    return Path(path) if isinstance(path, str) else None


def first_run_note():
    """:data:`NOTE` when some kernel still has to be compiled here, else None."""
    return NOTE if uncached() else None
