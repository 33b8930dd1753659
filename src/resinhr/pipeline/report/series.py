"""Angle, velocity and acceleration of every joint, planned (the motion's curves) and executed.

The planned curves are motion.json's timeline sampled with its own derivatives (exact Bezier
evaluation); the executed ones are finite differences of the angles the robot had. The page gets
each series quantised to int16 over its own range (a few micro-radians for an angle), or a
single number when it is constant, which most leg joints are.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from typing import Any

import numpy as np

from resinhr.motion.timeline import Timeline
from resinhr.pipeline.report.folder import Executed

PLANNED_RATE_HZ = 50.0
QUANTITIES = ("angle", "velocity", "acceleration")
UNITS = {"angle": "rad", "velocity": "rad/s", "acceleration": "rad/s²"}
DEFAULT_JOINTS = ("LShoulderPitch", "LElbowRoll", "HeadPitch")


@dataclass(frozen=True)
class Curves:
    """(N, J) arrays per quantity on one time axis, joints in ``names`` order."""

    times: np.ndarray
    names: tuple[str, ...]
    angle: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def of(self, quantity: str) -> np.ndarray:
        return getattr(self, quantity)


def planned_curves(timeline: Timeline, names: tuple[str, ...], rate_hz: float = PLANNED_RATE_HZ) -> Curves:
    """The plan on a uniform grid from 0 to its end; joints it does not move hold their start."""
    traj = timeline.sample(rate_hz, all_joints=True)
    cols = [traj.names.index(n) for n in names]
    return Curves(traj.times, names, traj.q[:, cols], traj.dq[:, cols], traj.ddq[:, cols])


def executed_curves(ex: Executed, step: int = 1) -> Curves:
    """Central differences on the executed samples (every ``step``-th row); rows at one instant are
    merged so that a join between two performances does not divide by zero."""
    t, q = ex.times[::step], ex.angles[::step]
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    t, q = t[keep], q[keep]
    if len(t) < 2:
        zero = np.zeros_like(q)
        return Curves(t, ex.names, q, zero, zero)
    v = np.gradient(q, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return Curves(t, ex.names, q, v, a)


def encode_series(x: np.ndarray) -> dict[str, Any]:
    """{"c": value} for a constant series, else {"o": offset, "s": scale, "d": base64 int16}."""
    lo, hi = float(np.min(x)), float(np.max(x))
    if hi - lo < 1e-9:
        return {"c": round(lo, 6)}
    scale = (hi - lo) / 65000.0
    ints = np.rint((x - lo) / scale - 32500.0).astype("<i2")
    return {"o": lo, "s": scale, "d": base64.b64encode(ints.tobytes()).decode("ascii")}


def encode_curves(c: Curves) -> dict[str, Any]:
    return {
        "t": [round(float(v), 4) for v in c.times],
        "joints": {name: {q: encode_series(c.of(q)[:, j]) for q in QUANTITIES} for j, name in enumerate(c.names)},
    }
