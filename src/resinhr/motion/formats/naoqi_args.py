"""The arguments of ALMotion's interpolation calls, the form a robot backend sends.

- ``angleInterpolationBezier(names, times, keys)`` with explicit handles: exactly the curve the
  Timeline draws (automatic handles are made explicit).
- ``angleInterpolation(names, angleLists, timeLists, True)``: plain absolute angles; the robot's
  own (undocumented) curve is used between keys.
"""

from __future__ import annotations

from typing import Any, Literal

from resinhr.core.errors import MotionFormatError
from resinhr.motion.timeline import Timeline

Method = Literal["angleInterpolationBezier", "angleInterpolation"]


def to_naoqi_args(timeline: Timeline, method: Method = "angleInterpolationBezier") -> list[Any]:
    if method == "angleInterpolationBezier":
        return list(timeline.to_naoqi("bezier"))
    if method == "angleInterpolation":
        names, times, keys = timeline.to_naoqi("plain")
        return [names, keys, times, True]
    raise MotionFormatError(f"unknown ALMotion method {method!r}", "use angleInterpolationBezier or angleInterpolation")


def from_naoqi_args(method: str, args: list[Any] | tuple[Any, ...]) -> Timeline:
    """A Timeline from the arguments of either call."""
    if method == "angleInterpolationBezier":
        if len(args) != 3:
            raise MotionFormatError("angleInterpolationBezier takes names, times, keys", "pass three lists")
        return Timeline.from_naoqi(args[0], args[1], args[2])
    if method == "angleInterpolation":
        if len(args) != 4:
            raise MotionFormatError(
                "angleInterpolation takes names, angleLists, timeLists, isAbsolute", "pass four arguments"
            )
        if args[3] is not True:
            raise MotionFormatError("relative angles (isAbsolute False) are not supported", "send absolute angles")
        return Timeline.from_naoqi(args[0], args[2], args[1])
    raise MotionFormatError(f"unknown ALMotion method {method!r}", "use angleInterpolationBezier or angleInterpolation")
