"""Injected time: the real clock for live runs, a virtual one for simulation and tests."""

from __future__ import annotations

import threading
import time
from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    """Monotonic seconds. ``sleep`` advances a virtual clock instead of blocking."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class RealClock:
    """Wall time from ``time.monotonic``."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


class VirtualClock:
    """Deterministic time that moves only when told to; thread-safe."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._t

    def sleep(self, seconds: float) -> None:
        self.advance(max(0.0, seconds))

    def advance(self, seconds: float) -> float:
        if seconds < 0:
            raise ValueError("a virtual clock cannot go backwards; use jump() to model a clock fault")
        with self._lock:
            self._t += seconds
            return self._t

    def jump(self, seconds: float) -> float:
        """Move the clock by any amount, backwards included (models a clock fault)."""
        with self._lock:
            self._t += seconds
            return self._t
