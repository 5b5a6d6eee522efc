"""
Stamps, written once (no rclpy).

A ``builtin_interfaces/Time`` (any object with ``sec`` and ``nanosec``) as text,
nanoseconds or seconds, and seconds as the same text.
"""
from __future__ import annotations

import math

__all__ = ['NANOSEC_PER_SEC', 'stamp_text', 'stamp_ns', 'stamp_seconds', 'seconds_text']

#: nanoseconds in a second: ``nanosec`` of a stamp is in [0, this)
NANOSEC_PER_SEC = 1_000_000_000


def stamp_text(stamp) -> str:
    """``sec.nanosec`` of a stamp (nanosec zero-padded to 9 digits)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def stamp_ns(stamp) -> int:
    """Nanoseconds of a stamp since its clock's epoch."""
    return int(stamp.sec) * NANOSEC_PER_SEC + int(stamp.nanosec)


def stamp_seconds(stamp) -> float:
    """Seconds of a stamp since its clock's epoch (s)."""
    return stamp.sec + 1e-9 * stamp.nanosec


def seconds_text(seconds: float) -> str:
    """``sec.nanosec`` of a time in seconds, as :func:`stamp_text` writes a stamp."""
    sec = math.floor(seconds)
    ns = int(round((seconds - sec) * 1e9))
    if ns >= NANOSEC_PER_SEC:
        sec, ns = sec + 1, ns - NANOSEC_PER_SEC
    return f'{sec}.{ns:09d}'
