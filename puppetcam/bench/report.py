"""What every benchmark shares: its report written as JSON, NaN and infinities as null (JSON has neither)."""

from __future__ import annotations

import math

import numpy as np

from ..fileio import atomic_write_json


def json_ready(value):
    """``value`` with numpy scalars and arrays as plain Python, and every non-finite float as None."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(report, path):
    """Write a benchmark report as indented JSON, atomically; NaN becomes null."""
    atomic_write_json(path, json_ready(report))
