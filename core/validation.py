"""Parameter checks every stage constructor uses: each names the parameter and the defect
(a ValueError)."""

from __future__ import annotations

import math


def check_positive(value, name: str) -> float:
    """A finite positive scalar parameter."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(number) or number <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return number


def check_positive_integer(value, name: str) -> int:
    """A positive integer parameter (a float with an integer value is accepted)."""
    try:
        whole = int(value) == value
    except (TypeError, ValueError, OverflowError):
        whole = False
    if isinstance(value, bool) or not whole or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_choice(value, choices, name: str):
    """One of ``choices`` (their names listed in the error)."""
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; known: {', '.join(map(str, choices))}")
    return value
