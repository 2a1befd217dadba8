"""
A scripted trot for the reference's ant, and a two-ant push built on it: the proof that ``AntPush-v0`` is solvable
in this physics (``docs/envs_ant.md`` has its figures).

The trot is a joint-space target trajectory (one sine per hinge) tracked by a PD controller on the hinge angles.
Its nine numbers were found by a random search with local perturbations on ``AntPush-v0`` (score: box displacement
along +x minus penalties for falls and box turn, mean of three seeds); they are facts of this controller, not of
the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sb3_sbd.envs.ant import scene
from sb3_sbd.envs.ant.push import AntPushEnv
from sb3_sbd.envs.ant.scene import AntHandle


@dataclass(frozen=True)
class Trot:
    """
    Hinge targets ``hip_i = hip_amplitude sin(w t + phase_i)`` and ``|ankle_i| = ankle_offset + ankle_amplitude
    sin(w t + phase_i + ankle_lag)`` (the sign is that of leg i's ankle range), clipped to the joint ranges and
    tracked by ``ctrl = kp (target - q) - kd dq/dt``.
    """

    frequency: float = 17.878  # w, rad/s
    hip_amplitude: float = 0.237  # rad
    ankle_amplitude: float = 0.437  # rad
    ankle_offset: float = 0.72  # rad
    phases: tuple[float, float, float, float] = (5.017, 0.184, 2.345, 4.938)  # legs 1-4, rad
    ankle_lag: float = 2.624  # rad
    kp: float = 5.79  # ctrl per rad
    kd: float = 0.3  # ctrl per rad/s

    def targets(self, time: float, amplitude: float = 1.0) -> np.ndarray:
        """The 8 hinge targets at ``time`` (s), model order (hip_1, ankle_1 ... ankle_4), swings scaled by ``amplitude``."""
        targets = np.empty(8)
        for i, (_, _, _, ankle_range) in enumerate(scene.LEGS):
            angle = self.frequency * time + self.phases[i]
            ankle = self.ankle_offset + amplitude * self.ankle_amplitude * np.sin(angle + self.ankle_lag)
            targets[2 * i] = amplitude * self.hip_amplitude * np.sin(angle)
            targets[2 * i + 1] = np.sign(ankle_range[0]) * ankle
        return np.clip(targets, _HINGE_LOW, _HINGE_HIGH)

    def action(self, data: mujoco.MjData, ant: AntHandle, targets: np.ndarray) -> np.ndarray:
        """The 8 actions (the ant's actuator order) of the PD controller tracking ``targets``."""
        angles, rates = data.qpos[ant.qpos[7:]], data.qvel[ant.dof[6:]]
        return np.clip(self.kp * (targets - angles) - self.kd * rates, -1.0, 1.0)[_HINGE_OF_ACTUATOR]


#: joint ranges of the hinges, in model order
_HINGE_LOW = np.array([bound for *_, ankle in scene.LEGS for bound in (scene.HIP_RANGE[0], np.deg2rad(ankle[0]))])
_HINGE_HIGH = np.array([bound for *_, ankle in scene.LEGS for bound in (scene.HIP_RANGE[1], np.deg2rad(ankle[1]))])
#: model-order hinge index of each actuator
_HINGE_OF_ACTUATOR = np.array(
    [2 * (int(joint[-1]) - 1) + (joint.startswith("ankle")) for joint in scene.ACTUATED_JOINTS], dtype=np.int64
)


class ScriptedPush:
    """
    Both ants trot along +x into the box. With ``balance`` > 0 the loop is closed on the box's turn: the ant whose
    box part is ahead of the other's by ``lead`` metres swings its legs with amplitude ``1 - balance * lead``
    (clipped to [0, 1]), so that the part behind catches up.

    :param balance: gain of the heading balance (0: open loop)
    :param trot: the gait of both ants
    """

    def __init__(self, balance: float = 0.0, trot: Trot | None = None) -> None:
        self.balance = balance
        self.trot = trot or Trot()

    def __call__(self, env: AntPushEnv) -> np.ndarray:
        """The action for the current state of ``env`` (the unwrapped env), at its step count since reset."""
        time = env.elapsed_steps * env.dt
        lead = env.part_position(0)[0] - env.part_position(1)[0]
        actions = []
        for ant, ahead in zip(env.ants, (lead, -lead), strict=True):
            amplitude = float(np.clip(1.0 - self.balance * ahead, 0.0, 1.0))
            actions.append(self.trot.action(env.data, ant, self.trot.targets(time, amplitude)))
        return np.concatenate(actions)
