"""Master time as integer nanoseconds (as libcosim's time.hpp): 500 steps of 0.05 s are exactly 25 s."""

from __future__ import annotations

from decimal import Decimal, InvalidOperation

from .errors import ScenarioError

NS_PER_S = 1_000_000_000


def seconds_to_ns(value: str | float | int, what: str = "time") -> int:
    """Exact conversion of a time in seconds to integer nanoseconds.

    Strings are converted exactly ('0.05' -> 50_000_000); floats go through
    their shortest decimal representation. Sub-nanosecond values are refused.
    """
    try:
        exact = Decimal(str(value)) * NS_PER_S
    except (InvalidOperation, ValueError):
        raise ScenarioError(f"{what} = {value!r}: not a number of seconds") from None
    if not exact.is_finite():
        raise ScenarioError(f"{what} = {value!r}: must be finite")
    if exact != exact.to_integral_value():
        raise ScenarioError(f"{what} = {value!r}: finer than a nanosecond")
    return int(exact)


def ns_to_seconds(ns: int) -> float:
    """Nanoseconds as seconds (float)."""
    return ns / NS_PER_S
