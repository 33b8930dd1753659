"""NAO V6 body: joints and limits, kinematics, balance and self-collision (robot backends later)."""

from resinhr.robot.balance import TOTAL_MASS, SupportState, center_of_mass, support_state
from resinhr.robot.body import CoupledLimit, Joint, NaoBody, default_body, facts
from resinhr.robot.collision import CAPSULES, COLLISION_PAIRS, Capsule, clearances
from resinhr.robot.kinematics import CHAINS, all_chain_frames, forward_kinematics

__all__ = [
    "CAPSULES",
    "CHAINS",
    "COLLISION_PAIRS",
    "TOTAL_MASS",
    "Capsule",
    "CoupledLimit",
    "Joint",
    "NaoBody",
    "SupportState",
    "all_chain_frames",
    "center_of_mass",
    "clearances",
    "default_body",
    "facts",
    "forward_kinematics",
    "support_state",
]
