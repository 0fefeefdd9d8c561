"""Small checks and renderings of values read from user files (TOML, JSON, CSV)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["is_finite_number", "short_repr"]


def is_finite_number(value: Any) -> bool:
    """A finite int or float, not a bool (TOML's ``true`` is not 1).

    >>> is_finite_number(2), is_finite_number(True), is_finite_number(float("nan")), is_finite_number(10**400)
    (True, False, False, False)
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an int too long for a float
        return False


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
