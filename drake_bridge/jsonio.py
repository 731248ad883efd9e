"""JSON for reports: NaN and infinities become null (JSON has neither), numpy to Python."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np


def json_ready(value: Any) -> Any:
    """`value` as plain JSON data: dicts (text keys), lists, Python numbers (NaN and
    infinities None), text, booleans; numpy arrays, numbers and dataclasses converted."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if hasattr(value, "__dataclass_fields__"):
        return json_ready(dataclasses.asdict(value))
    return value


def dumps(value, indent: int | None = 2) -> str:
    """Strict JSON (no NaN or Infinity: any strict parser reads it)."""
    return json.dumps(json_ready(value), indent=indent, allow_nan=False)
