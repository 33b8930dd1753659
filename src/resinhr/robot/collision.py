"""Capsule model of NAO's head, torso, arms and thighs for self-collision distances.

NAOqi protects the arms with its own sphere/capsule model at run time, but a planner must not rely
on it. The reference gives no link radii, so these capsules are sized from the link geometry
(shoulders 98 mm off the midline, hip joints 50 mm off it, neck at 126.5 mm) to enclose the shells
with a few millimetres to spare; they are parameters, not facts, and tests pin that the standard
postures are clear and that a hand driven into the chest or the head is caught.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from resinhr.robot.kinematics import ChainFrames


@dataclass(frozen=True)
class Capsule:
    """A segment between two points, each a frame (joint name or "Torso") plus an offset, and a radius."""

    name: str
    a_frame: str
    a_offset: tuple[float, float, float]
    b_frame: str
    b_offset: tuple[float, float, float]
    radius: float


def _arm(side: str) -> list[Capsule]:
    s = side
    return [
        Capsule(f"{s}UpperArm", f"{s}ShoulderRoll", (0.02, 0, 0), f"{s}ElbowYaw", (0, 0, 0), 0.03),
        Capsule(f"{s}ForeArm", f"{s}ElbowRoll", (0, 0, 0), f"{s}WristYaw", (0, 0, 0), 0.028),
        Capsule(f"{s}HandLink", f"{s}WristYaw", (0.0, 0, 0), f"{s}HandTip", (0, 0, 0), 0.022),
    ]


CAPSULES: tuple[Capsule, ...] = (
    Capsule("Chest", "Torso", (-0.01, -0.04, 0.045), "Torso", (-0.01, 0.04, 0.045), 0.05),
    Capsule("Belly", "Torso", (-0.01, -0.03, -0.04), "Torso", (-0.01, 0.03, -0.04), 0.045),
    Capsule("Head", "HeadPitch", (0.0, 0.0, 0.045), "HeadPitch", (0.0, 0.0, 0.07), 0.06),
    *_arm("L"),
    *_arm("R"),
    Capsule("LThigh", "LHipPitch", (0, 0, -0.01), "LKneePitch", (0, 0, 0), 0.04),
    Capsule("RThigh", "RHipPitch", (0, 0, -0.01), "RKneePitch", (0, 0, 0), 0.04),
)
CAPSULE_BY_NAME = {c.name: c for c in CAPSULES}


def _pairs() -> tuple[tuple[str, str], ...]:
    body = ("Chest", "Belly", "Head", "LThigh", "RThigh")
    pairs: list[tuple[str, str]] = []
    for s, o in (("L", "R"), ("R", "L")):
        for part in ("ForeArm", "HandLink"):
            pairs += [(f"{s}{part}", b) for b in body]
        pairs.append((f"{s}UpperArm", "Head"))
    # arm against arm: every segment of the left against every segment of the right
    for a in ("UpperArm", "ForeArm", "HandLink"):
        for b in ("UpperArm", "ForeArm", "HandLink"):
            pairs.append((f"L{a}", f"R{b}"))
    return tuple(pairs)


#: Pairs that can touch. Neighbours sharing a joint (upper arm and chest at the shoulder) are left
#: out: their contact is prevented by the joint's own range.
COLLISION_PAIRS = _pairs()


def _point(frames: Mapping[str, ChainFrames], frame: str, offset: tuple[float, float, float], n: int) -> np.ndarray:
    off = np.asarray(offset, dtype=float)
    if frame == "Torso":
        return np.broadcast_to(off, (n, 3))
    for cf in frames.values():
        if frame in cf.positions:
            p = cf.positions[frame]
            if frame in cf.rotations and off.any():
                p = p + cf.rotations[frame] @ off
            return np.broadcast_to(p, (n, 3))
    raise KeyError(frame)


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Closest distance between segments p1-q1 and p2-q2, vectorised over rows (Ericson, 5.1.9)."""
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    denom = a * e - b * b
    eps = 1e-12
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / np.where(e > eps, e, 1.0)
    # clamp t, then recompute s for the clamped t
    t_low = t < 0.0
    t_high = t > 1.0
    s = np.where(t_low, np.clip(-c / np.where(a > eps, a, 1.0), 0.0, 1.0), s)
    s = np.where(t_high, np.clip((b - c) / np.where(a > eps, a, 1.0), 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    c1 = p1 + d1 * s[:, None]
    c2 = p2 + d2 * t[:, None]
    return np.linalg.norm(c1 - c2, axis=1)


@dataclass(frozen=True)
class PairClearance:
    a: str
    b: str
    clearance: np.ndarray  # (N,) surface-to-surface distance in metres, negative when interpenetrating


def clearances(
    frames: Mapping[str, ChainFrames], n: int, pairs: tuple[tuple[str, str], ...] = COLLISION_PAIRS
) -> list[PairClearance]:
    """Surface distance of every checked capsule pair for N frames."""
    cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def seg(name: str) -> tuple[np.ndarray, np.ndarray]:
        if name not in cache:
            c = CAPSULE_BY_NAME[name]
            cache[name] = (_point(frames, c.a_frame, c.a_offset, n), _point(frames, c.b_frame, c.b_offset, n))
        return cache[name]

    # one vectorised distance call for all pairs
    P1, Q1, P2, Q2, R = [], [], [], [], []
    for a, b in pairs:
        pa, qa = seg(a)
        pb, qb = seg(b)
        P1.append(pa)
        Q1.append(qa)
        P2.append(pb)
        Q2.append(qb)
        R.append(CAPSULE_BY_NAME[a].radius + CAPSULE_BY_NAME[b].radius)
    d = segment_distance(np.concatenate(P1), np.concatenate(Q1), np.concatenate(P2), np.concatenate(Q2))
    d = d.reshape(len(pairs), n) - np.asarray(R)[:, None]
    return [PairClearance(a, b, d[i]) for i, (a, b) in enumerate(pairs)]
