"""Forward kinematics of NAO V6, vectorised over frames.

Each chain step is "translate in the parent frame, then rotate about the joint axis" (nao-v6.md).
Positions are metres in the torso frame (x forward, y left, z up). Chains are computed independently
so that a caller can evaluate a chain that does not move once and broadcast it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from resinhr.robot.body import facts

_MM = 1e-3


@dataclass(frozen=True)
class ChainStep:
    joint: str
    offset: tuple[float, float, float]  # metres, in the parent frame
    axis: tuple[float, float, float] | str  # "x" / "y" / "z" or a unit vector


@dataclass(frozen=True)
class Chain:
    name: str
    steps: tuple[ChainStep, ...]
    tip_name: str | None
    tip_offset: tuple[float, float, float]  # in the last joint's frame


def _build_chains() -> tuple[Chain, ...]:
    L = {k: v * _MM for k, v in facts()["links_mm"].items()}
    chains = [
        Chain("Head", (
            ChainStep("HeadYaw", (0.0, 0.0, L["NeckOffsetZ"]), "z"),
            ChainStep("HeadPitch", (0.0, 0.0, 0.0), "y"),
        ), None, (0.0, 0.0, 0.0)),
    ]  # fmt: skip
    for side, s in (("L", 1.0), ("R", -1.0)):
        chains.append(Chain(f"{side}Arm", (
            ChainStep(f"{side}ShoulderPitch", (0.0, s * L["ShoulderOffsetY"], L["ShoulderOffsetZ"]), "y"),
            ChainStep(f"{side}ShoulderRoll", (0.0, 0.0, 0.0), "z"),
            ChainStep(f"{side}ElbowYaw", (L["UpperArmLength"], s * L["ElbowOffsetY"], 0.0), "x"),
            ChainStep(f"{side}ElbowRoll", (0.0, 0.0, 0.0), "z"),
            ChainStep(f"{side}WristYaw", (L["LowerArmLength"], 0.0, 0.0), "x"),
        ), f"{side}HandTip", (L["HandOffsetX"], 0.0, -L["HandOffsetZ"])))  # fmt: skip
        r = 0.5**0.5
        chains.append(Chain(f"{side}Leg", (
            ChainStep(f"{side}HipYawPitch", (0.0, s * L["HipOffsetY"], -L["HipOffsetZ"]), (0.0, r, -s * r)),
            ChainStep(f"{side}HipRoll", (0.0, 0.0, 0.0), "x"),
            ChainStep(f"{side}HipPitch", (0.0, 0.0, 0.0), "y"),
            ChainStep(f"{side}KneePitch", (0.0, 0.0, -L["ThighLength"]), "y"),
            ChainStep(f"{side}AnklePitch", (0.0, 0.0, -L["TibiaLength"]), "y"),
            ChainStep(f"{side}AnkleRoll", (0.0, 0.0, 0.0), "x"),
        ), f"{side}Sole", (0.0, 0.0, -L["FootHeight"])))  # fmt: skip
    return tuple(chains)


CHAINS: tuple[Chain, ...] = _build_chains()
CHAIN_BY_NAME: dict[str, Chain] = {c.name: c for c in CHAINS}
#: Hand-chain joints (LHand/RHand) carry no geometry; they are listed for completeness.
GEOMETRY_FREE_JOINTS = ("LHand", "RHand")


def _rotate(R: np.ndarray, axis: tuple[float, float, float] | str, q: np.ndarray) -> np.ndarray:
    """R @ Rot(axis, q) for stacks of frames; principal axes combine columns instead of matmul."""
    c = np.cos(q)[:, None]
    s = np.sin(q)[:, None]
    c0, c1, c2 = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    if axis == "z":
        cols = (c * c0 + s * c1, c * c1 - s * c0, c2)
    elif axis == "y":
        cols = (c * c0 - s * c2, c1, s * c0 + c * c2)
    elif axis == "x":
        cols = (c0, c * c1 + s * c2, c * c2 - s * c1)
    else:
        k = np.asarray(axis, dtype=float)
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        cq = c[:, :, None]
        sq = s[:, :, None]
        rot = np.eye(3)[None] + sq * K[None] + (1.0 - cq) * (K @ K)[None]
        return R @ rot
    return np.stack(cols, axis=2)


@dataclass
class ChainFrames:
    """Joint origins and orientations of one chain for N frames (N may be 1 for a still chain)."""

    positions: dict[str, np.ndarray]  # name -> (N, 3)
    rotations: dict[str, np.ndarray]  # joint name -> (N, 3, 3)


def chain_frames(chain: Chain, angles: Mapping[str, np.ndarray], n: int) -> ChainFrames:
    """Evaluate one chain. ``angles`` maps its joint names to (n,) arrays."""
    R = np.broadcast_to(np.eye(3), (n, 3, 3))
    p = np.zeros((n, 3))
    positions: dict[str, np.ndarray] = {}
    rotations: dict[str, np.ndarray] = {}
    for step in chain.steps:
        if any(step.offset):
            p = p + R @ np.asarray(step.offset)
        q = np.broadcast_to(np.asarray(angles[step.joint], dtype=float), (n,))
        R = _rotate(R, step.axis, q)
        positions[step.joint] = p
        rotations[step.joint] = R
    if chain.tip_name is not None:
        positions[chain.tip_name] = p + R @ np.asarray(chain.tip_offset)
    return ChainFrames(positions, rotations)


def _as_columns(angles: Mapping[str, object]) -> tuple[dict[str, np.ndarray], int, bool]:
    """Normalise a name->angle mapping to (n,) arrays; scalar input means one frame."""
    arrays = {k: np.asarray(v, dtype=float) for k, v in angles.items()}
    shapes = {a.shape for a in arrays.values()}
    scalar = all(a.ndim == 0 for a in arrays.values())
    if scalar:
        return {k: a.reshape(1) for k, a in arrays.items()}, 1, True
    lengths = {a.shape[0] for a in arrays.values() if a.ndim == 1}
    if len(lengths) != 1 or any(a.ndim > 1 for a in arrays.values()):
        raise ValueError(f"joint angle arrays must be scalars or one common length, got shapes {shapes}")
    n = lengths.pop()
    return {k: np.broadcast_to(a, (n,)) for k, a in arrays.items()}, n, False


def all_chain_frames(angles: Mapping[str, object]) -> tuple[dict[str, ChainFrames], int, bool]:
    """Frames of every chain; joints missing from ``angles`` take 0 (the zero pose)."""
    cols, n, scalar = _as_columns(angles)
    out: dict[str, ChainFrames] = {}
    for chain in CHAINS:
        needed = {s.joint: cols.get(s.joint, np.zeros(n)) for s in chain.steps}
        out[chain.name] = chain_frames(chain, needed, n)
    return out, n, scalar


def forward_kinematics(angles: Mapping[str, object]) -> dict[str, np.ndarray]:
    """Positions (m, torso frame) of every joint origin plus LHandTip/RHandTip and LSole/RSole.

    ``angles`` maps joint names to floats, or to equal-length arrays for many frames; missing joints
    take 0. Scalar input gives (3,) positions, array input (N, 3). Unknown names raise ValueError.
    ``LHand``/``RHand`` (finger opening) are reported at the wrist, where the hand is mounted.
    """
    from resinhr.robot.body import facts as _facts

    known = set(_facts()["body_order"])
    unknown = sorted(set(angles) - known)
    if unknown:
        raise ValueError(f"unknown joint names {unknown}; use NAOqi names such as LShoulderPitch")
    frames, _n, scalar = all_chain_frames(angles)
    result: dict[str, np.ndarray] = {}
    for cf in frames.values():
        result.update(cf.positions)
    result["LHand"] = result["LWristYaw"]
    result["RHand"] = result["RWristYaw"]
    if scalar:
        return {k: v[0] for k, v in result.items()}
    return result
