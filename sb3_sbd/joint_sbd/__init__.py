"""JointSBD: a meta policy and a low-level SACSBD policy trained together (the RL-SBD and MARL-SBD baselines)."""

from sb3_sbd.joint_sbd.joint_sbd import JointSBD
from sb3_sbd.joint_sbd.policies import MARLPolicy, MARLSBDPolicy

__all__ = ["JointSBD", "MARLPolicy", "MARLSBDPolicy"]
