"""Choregraphe's automatic Bezier handles for plain angle keys, and straight-line handles.

Handles reach a third of the neighbouring interval in time. The slope is 0 at a local extreme and
the mean slope otherwise, reduced so that no handle passes the neighbouring key's angle (no
overshoot). Each curve's first point is the start pose at t = 0, and a motion starts and ends at
rest, so the first point and the last key have slope 0.

Functions work on many curves at once: points of all curves are concatenated, and ``starts`` holds
the index of each curve's first point plus the total (like CSR offsets).
"""

from __future__ import annotations

import numpy as np


def _neighbours(times: np.ndarray, angles: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, ...]:
    P = len(times)
    first = np.zeros(P, dtype=bool)
    first[starts[:-1]] = True
    last = np.zeros(P, dtype=bool)
    last[starts[1:] - 1] = True
    dt = np.diff(times, append=times[-1:])  # dt[i] = t[i+1] - t[i], junk on a curve's last point
    da = np.diff(angles, append=angles[-1:])
    # the previous interval of each point (junk on a curve's first point, which is masked)
    dt_prev = np.concatenate((dt[-1:], dt[:-1]))
    da_prev = np.concatenate((da[-1:], da[:-1]))
    return first, last, dt, da, dt_prev, da_prev


def auto_handles(times: np.ndarray, angles: np.ndarray, starts: np.ndarray | None = None) -> np.ndarray:
    """Handles (P, 4) [left dt, left da, right dt, right da] for every point."""
    if starts is None:
        starts = np.array([0, len(times)])
    first, last, dt, da, dt_prev, da_prev = _neighbours(times, angles, starts)
    interior = ~(first | last)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (da_prev + da) / (dt_prev + dt)
        bound = np.minimum(3.0 * np.abs(da_prev) / dt_prev, 3.0 * np.abs(da) / dt)
        slope = np.sign(mean) * np.minimum(np.abs(mean), bound)
    slope = np.where(interior & (da_prev * da > 0.0), slope, 0.0)
    h = np.zeros((len(times), 4))
    h[:, 0] = np.where(first, 0.0, -dt_prev / 3.0)
    h[:, 1] = h[:, 0] * slope
    h[:, 2] = np.where(last, 0.0, dt / 3.0)
    h[:, 3] = h[:, 2] * slope
    return h


def linear_handles(times: np.ndarray, angles: np.ndarray, starts: np.ndarray | None = None) -> np.ndarray:
    """Handles that make every interval a straight line (a third of the way along each side)."""
    if starts is None:
        starts = np.array([0, len(times)])
    first, last, dt, da, dt_prev, da_prev = _neighbours(times, angles, starts)
    h = np.zeros((len(times), 4))
    h[:, 0] = np.where(first, 0.0, -dt_prev / 3.0)
    h[:, 1] = np.where(first, 0.0, -da_prev / 3.0)
    h[:, 2] = np.where(last, 0.0, dt / 3.0)
    h[:, 3] = np.where(last, 0.0, da / 3.0)
    return h
