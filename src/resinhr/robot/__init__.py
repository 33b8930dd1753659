"""NAO V6 body (joints and limits, kinematics, balance, self-collision) and the robot backends.

The backends (``Robot``, ``SimulatedNao``, ``NaoqiRobot``, ``make_robot``) use ``resinhr.motion``,
which itself uses the body modules here, so they are imported on first use rather than eagerly.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from resinhr.robot.balance import TOTAL_MASS, SupportState, center_of_mass, support_state
from resinhr.robot.body import CoupledLimit, Joint, NaoBody, default_body, facts
from resinhr.robot.collision import CAPSULES, COLLISION_PAIRS, Capsule, clearances
from resinhr.robot.kinematics import CHAINS, all_chain_frames, forward_kinematics

if TYPE_CHECKING:
    from resinhr.core.clock import Clock
    from resinhr.core.config import ResinConfig
    from resinhr.robot.protocol import Robot

_LAZY = {
    "Robot": "resinhr.robot.protocol",
    "Utterance": "resinhr.robot.protocol",
    "PerformanceResult": "resinhr.robot.protocol",
    "MotionProgress": "resinhr.robot.protocol",
    "SpeechWord": "resinhr.robot.protocol",
    "ConnectionLost": "resinhr.robot.protocol",
    "SafetyGate": "resinhr.robot.safety",
    "SimulatedNao": "resinhr.robot.simulated",
    "NaoqiRobot": "resinhr.robot.naoqi_robot",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'resinhr.robot' has no attribute {name!r}")


def make_robot(config: ResinConfig | None = None, clock: Clock | None = None) -> Robot:
    """The configured backend (``robot.backend``): the simulator by default, or a NAO over qi
    (not yet connected: call ``connect()``)."""
    from resinhr.core.config import load_config

    config = config or load_config()
    if config.robot.backend == "naoqi":
        from resinhr.robot.naoqi_robot import NaoqiRobot

        return NaoqiRobot.from_config(config, clock)
    from resinhr.robot.simulated import SimulatedNao

    return SimulatedNao.from_config(config, clock)


__all__ = [
    "CAPSULES",
    "CHAINS",
    "COLLISION_PAIRS",
    "TOTAL_MASS",
    "Capsule",
    "ConnectionLost",
    "CoupledLimit",
    "Joint",
    "MotionProgress",
    "NaoBody",
    "NaoqiRobot",
    "PerformanceResult",
    "Robot",
    "SafetyGate",
    "SimulatedNao",
    "SpeechWord",
    "SupportState",
    "Utterance",
    "all_chain_frames",
    "center_of_mass",
    "clearances",
    "default_body",
    "facts",
    "forward_kinematics",
    "make_robot",
    "support_state",
]
