"""Strict JSON output, the one way the project writes JSON: numpy values become plain numbers, and
non-finite floats the strings 'inf', '-inf', 'nan' (never the non-standard `Infinity` or `NaN`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def plain(value):
    """`value` with numpy arrays/scalars, tuples and non-finite floats made JSON-safe, recursively."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def dumps(data, indent: int = 2) -> str:
    """`data` as strict JSON text (see `plain`)."""
    return json.dumps(plain(data), indent=indent, allow_nan=False)


def write_json(path: Path, data, indent: int = 2) -> None:
    path.write_text(dumps(data, indent) + "\n")
