"""Strict JSON text: what every footplan file and ``--json`` output is written as.

JSON (RFC 8259) has no NaN or infinity; Python's :func:`json.dumps` writes them as the bare
words ``NaN``/``Infinity`` unless told not to, and strict parsers (browsers, ``jq``, Rust's
serde) reject the whole document. Here they become ``null`` ("no value"), and
``allow_nan=False`` makes any that slipped through an error instead of invalid output.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float (in nested dicts, lists and tuples too)
    replaced by ``None``; tuples become lists, as JSON has only arrays."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def strict_dumps(obj: Any, *, indent: int | None = 2, sort_keys: bool = False) -> str:
    """Strict JSON text of ``obj`` (NaN and infinities as ``null``), without a final newline."""
    return json.dumps(finite(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)
