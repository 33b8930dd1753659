"""Shared types, errors, clocks and configuration. Knows nothing about any backend."""

from resinhr.core.clock import Clock, RealClock, VirtualClock
from resinhr.core.errors import ConfigError, MotionFormatError, ResinError
from resinhr.core.violations import Repair, Violation, ViolationKind

__all__ = [
    "Clock",
    "ConfigError",
    "MotionFormatError",
    "RealClock",
    "Repair",
    "ResinError",
    "Violation",
    "ViolationKind",
    "VirtualClock",
]
