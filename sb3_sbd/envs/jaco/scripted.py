"""
Scripted controllers for the Jaco tasks: the proof that each task is solvable in its physics.

Each arm is driven in joint space: a target posture comes from inverse kinematics of the grip centre (damped
least squares on a scratch copy of the state, within the joint ranges, the hand kept at its start
orientation), and a PD law plus the model's bias forces (gravity, Coriolis) gives the torques, clipped to the
motors. A task script is a short schedule of such targets and finger commands. The scripts read the
simulator state (privileged information) through the unwrapped env. Each controller follows the interface of
:class:`sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback`: ``controller(env)``, ``reset()`` after each
``env.reset``, ``controller(obs) -> action``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_sbd.common.episodes import run_episode
from sb3_sbd.envs.jaco import bar_moving, scene

FINGERS_OPEN = -1.0
FINGERS_CLOSED = 1.0


class ArmController:
    """
    Joint-space control of one arm towards postures found by inverse kinematics of its grip centre.

    :param env: an (unwrapped) Jaco env
    :param arm: the arm to control
    :param kp: joint stiffness per N m of motor gear (1 / rad): each joint's stiffness is ``kp x gear``
    :param kd: joint damping per N m of motor gear (s / rad)
    """

    def __init__(self, env: Any, arm: str, kp: float = 10.0, kd: float = 0.6) -> None:
        m = env.model
        self.model, self.data = m, env.data
        first = m.joint(f"{arm}_joint_1")
        self.qpos = int(first.qposadr[0]) + np.arange(6)
        self.dofs = int(first.dofadr[0]) + np.arange(6)
        self.low, self.high = m.jnt_range[int(first.id) + np.arange(6)].T
        self.gear = np.array(scene.GEARS[:6])
        self.site = m.site(f"{arm}_grip").id
        self.hand = m.body(f"{arm}_hand").id
        self.kp, self.kd = kp * self.gear, kd * self.gear
        self._scratch = mujoco.MjData(m)
        self._jac = np.zeros((6, m.nv))

    @property
    def grip(self) -> np.ndarray:
        """The grip centre now (a view)."""
        return self.data.site_xpos[self.site]

    def hand_rotation(self) -> np.ndarray:
        """The hand's rotation matrix now (a copy)."""
        return self.data.xmat[self.hand].reshape(3, 3).copy()

    def solve(
        self,
        target: np.ndarray,
        rotation: np.ndarray | None = None,
        point: np.ndarray | None = None,
        iterations: int = 60,
        orientation_weight: float = 0.3,
        restarts: int = 0,
    ) -> np.ndarray:
        """
        The arm posture (6 joints) that puts a point of the hand at ``target``.

        :param target: where the point goes (world frame)
        :param rotation: the hand's rotation there; ``None``: the hand points down, its yaw free
        :param point: the point in the hand frame (default: the grip centre), e.g. a held object's centre
        :param iterations: damped least-squares iterations from the current posture
        :param orientation_weight: weight of the orientation error next to the position error (m per rad)
        :param restarts: further tries from random postures; the best solution is kept
        """
        m, s = self.model, self._scratch
        local = self.model.site_pos[self.site] if point is None else point
        best, best_error = self.data.qpos[self.qpos].copy(), np.inf
        # the same random starts every call, so that a script is a function of the state
        starts = [self.data.qpos[self.qpos]] + [np.random.default_rng(k).uniform(self.low, self.high) for k in range(restarts)]
        for start in starts:
            s.qpos[:] = self.data.qpos
            s.qpos[self.qpos] = start
            for _ in range(iterations):
                mujoco.mj_kinematics(m, s)
                mujoco.mj_comPos(m, s)
                hand = s.xmat[self.hand].reshape(3, 3)
                position = s.xpos[self.hand] + hand @ local
                mujoco.mj_jac(m, s, self._jac[:3], self._jac[3:], position, self.hand)
                if rotation is None:  # the hand's z axis up, i.e. the fingers pointing down
                    turn = np.cross(hand[:, 2], np.array([0.0, 0.0, 1.0]))
                else:
                    turn = 0.5 * np.sum([np.cross(hand[:, i], rotation[:, i]) for i in range(3)], axis=0)
                w = orientation_weight
                error = np.concatenate([target - position, w * turn])
                jac = np.concatenate([self._jac[:3, self.dofs], w * self._jac[3:, self.dofs]])
                step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), error)
                s.qpos[self.qpos] = np.clip(s.qpos[self.qpos] + step, self.low, self.high)
            if float(error @ error) < best_error - 1e-8:
                best, best_error = s.qpos[self.qpos].copy(), float(error @ error)
        return best

    def cartesian(self, target: np.ndarray, stiffness: float = 400.0, damping: float = 40.0) -> np.ndarray:
        """
        The 6 arm commands of an impedance law at the grip centre: a spring of ``stiffness`` (N/m) towards
        ``target`` with ``damping`` (N s/m), the hand held upright by a torsional spring, plus bias forces.
        """
        m, d = self.model, self.data
        mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.site)
        jp, jr = self._jac[:3, self.dofs], self._jac[3:, self.dofs]
        qvel = d.qvel[self.dofs]
        force = stiffness * (target - self.grip) - damping * (jp @ qvel)
        hand = d.xmat[self.hand].reshape(3, 3)
        moment = 5.0 * np.cross(hand[:, 2], np.array([0.0, 0.0, 1.0])) - 0.5 * (jr @ qvel)
        torque = jp.T @ force + jr.T @ moment + d.qfrc_bias[self.dofs]
        return np.clip(torque / self.gear, -1.0, 1.0)

    def in_hand_frame(self, position: np.ndarray) -> np.ndarray:
        """A world point in the hand frame now."""
        return self.data.xmat[self.hand].reshape(3, 3).T @ (position - self.data.xpos[self.hand])

    def action(self, posture: np.ndarray) -> np.ndarray:
        """The 6 arm commands that drive the arm to ``posture`` (PD plus bias forces, clipped to the motors)."""
        d = self.data
        torque = self.kp * (posture - d.qpos[self.qpos]) - self.kd * d.qvel[self.dofs] + d.qfrc_bias[self.dofs]
        return np.clip(torque / self.gear, -1.0, 1.0)


def position_of(env: Any, name: str) -> np.ndarray:
    """A view of the centre of a body (``"block"``, ``"container"``) or, if there is none by that name, a geom."""
    model, data = env.model, env.data
    try:
        return data.xpos[model.body(name).id]
    except KeyError:
        return data.geom_xpos[model.geom(name).id]


class ScriptedPick:
    """
    Pick an object: bring the grip centre to the object's centre with the fingers open (the hand at its start
    orientation), close them, lift the grasp point ``lift`` above its start and hold it there.

    :param env: a JacoPick env, or any Jaco env with the object (wrapped or not)
    :param arm: the arm (default: the env's first agent)
    :param grasp: the body or geom to grasp
    :param lift: how high (m) to lift the grasp point
    :param close_steps: steps the arm waits for the fingers to close before lifting
    """

    def __init__(
        self, env: Any, arm: str | None = None, grasp: str = "block", lift: float = 0.16, close_steps: int = 8
    ) -> None:
        self.env = env.unwrapped
        self.arm = ArmController(self.env, arm or self.env.agents[0].name)
        self.position = position_of(self.env, grasp)
        self.lift = lift
        self.close_steps = close_steps
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``): the plan is made on the next call."""
        self.t = 0
        self.closed_at: int | None = None
        self._grasp: np.ndarray | None = None
        self._lifted: np.ndarray | None = None

    @property
    def closed(self) -> bool:
        """Whether the fingers have had their time to close on the object."""
        return self.closed_at is not None and self.t - self.closed_at >= self.close_steps

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        if self._grasp is None:
            self._rotation = self.arm.hand_rotation()
            self._target = self.position.copy()
            self._grasp = self.arm.solve(self._target, self._rotation)
        fingers, posture = FINGERS_OPEN, self._grasp
        if self.closed_at is None and (np.linalg.norm(self.arm.grip - self._target) < 0.012 or self.t >= 35):
            self.closed_at = self.t
        if self.closed_at is not None:
            fingers = FINGERS_CLOSED
            if self.closed:
                if self._lifted is None:
                    self._lifted = self.arm.solve(self._target + np.array([0.0, 0.0, self.lift]), self._rotation)
                posture = self._lifted
        self.t += 1
        return np.concatenate([self.arm.action(posture), [fingers] * 3])


class Carry:
    """
    Move a held object through waypoints of capped speed, fingers closed: the object is treated as a point of
    the hand (where it sat in the hand when the carry began) and the arm follows it by inverse kinematics.

    :param arm: the arm's controller
    :param position: a view of the held object's centre
    :param speed: the waypoints' top speed (m per env step)
    """

    def __init__(self, arm: ArmController, position: np.ndarray, speed: float) -> None:
        self.arm, self.position, self.speed = arm, position, speed
        self.waypoint = position.copy()
        self._held = arm.in_hand_frame(position)

    def __call__(self, target: np.ndarray) -> np.ndarray:
        """The arm's 9 commands for one step towards ``target`` (where the object should go)."""
        step = target - self.waypoint
        self.waypoint = self.waypoint + step * min(1.0, self.speed / max(1e-9, float(np.linalg.norm(step))))
        # position only: the joint ranges leave little room for holding the hand upright as well
        posture = self.arm.solve(self.waypoint, point=self._held, iterations=30, orientation_weight=0.0)
        return np.concatenate([self.arm.action(posture), [FINGERS_CLOSED] * 3])

    def arrived(self, target: np.ndarray, tolerance: float = 1e-3) -> bool:
        """Whether the waypoint has reached ``target``."""
        return float(np.linalg.norm(self.waypoint - target)) < tolerance


class ScriptedPlace:
    """
    Place the held block: carry it at its start height (at least 0.96 m) over the goal, then lower it to the
    goal height, fingers closed throughout.

    :param env: a JacoPlaceCenter or JacoPlaceTowardsArm env, or any Jaco env with a held block
    :param arm: the arm (default: the env's first agent)
    :param goal: where the block goes (default: the env's ``goal``); it may be changed between calls
    :param speed: the waypoints' speed (m per env step)
    """

    def __init__(self, env: Any, arm: str | None = None, goal: np.ndarray | None = None, speed: float = 0.006) -> None:
        self.env = env.unwrapped
        self.arm = ArmController(self.env, arm or self.env.agents[0].name)
        self.block = position_of(self.env, "block")
        self.goal = self.env.goal if goal is None else np.asarray(goal, dtype=float)
        self.speed = speed
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        self._carry: Carry | None = None
        self._over = False

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        if self._carry is None:
            self._carry = Carry(self.arm, self.block, self.speed)
            self._height = max(float(self.block[2]), 0.96)
        above = np.array([self.goal[0], self.goal[1], self._height])
        # over the goal first (the move stage), then down
        self._over = self._over or self._carry.arrived(above)
        return self._carry(self.goal + np.array([0.0, 0.0, 0.004]) if self._over else above)


class ScriptedPush:
    """
    Push the tray: move the closed hand behind it (on the far side from the destination) above its walls,
    lower it beside the wall, then push the tray towards the destination along waypoints of capped speed,
    slowing down near it, and stop there.

    :param env: a JacoPush env, or any Jaco env with the tray (wrapped or not)
    :param arm: the arm (default: the env's first agent)
    :param destination: where the tray goes (default: the env's ``destination``)
    :param push_height: the grip-centre height while pushing (m)
    :param speed: the waypoints' top speed while pushing (m per env step)
    :param stiffness: the impedance law's stiffness while pushing (N/m)
    """

    def __init__(
        self,
        env: Any,
        arm: str | None = None,
        destination: np.ndarray | None = None,
        push_height: float = 0.85,
        speed: float = 0.008,
        stiffness: float = 800.0,
    ) -> None:
        self.env = env.unwrapped
        self.stiffness = stiffness
        self.arm = ArmController(self.env, arm or self.env.agents[0].name)
        self.tray = position_of(self.env, "container")
        self.destination = self.env.destination if destination is None else np.asarray(destination, dtype=float)
        self.push_height = push_height
        self.speed = speed
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        self._stage = "over"
        self._posture: np.ndarray | None = None
        self._waypoint = np.zeros(3)

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        tray, destination = self.tray, self.destination
        error = destination[:2] - tray[:2]
        remaining = float(np.linalg.norm(error))
        if self._posture is None:
            self._direction = error / remaining
        # The hand's place behind the tray: half its outer width plus the closed fingers.
        clearance = scene.CONTAINER_HALF_WIDTH + 0.05
        behind = tray[:2] - clearance * self._direction
        if self._stage == "over":
            if self._posture is None:
                # higher if the way there passes over the tray's centre (its hidden cube stands 2 cm above the walls)
                start, centre = self.arm.grip[:2], tray[:2]
                along = np.clip((centre - start) @ (behind - start) / float(np.sum((behind - start) ** 2)), 0.0, 1.0)
                crosses = np.linalg.norm(start + along * (behind - start) - centre) < 0.05
                height = 0.95 if crosses else 0.9
                self._posture = self.arm.solve(np.array([*behind, height]), orientation_weight=0.0, iterations=100, restarts=4)
            if np.linalg.norm(self.arm.grip[:2] - behind) < 0.015:
                self._stage = "down"
        if self._stage == "down":
            self._posture = self.arm.solve(np.array([*behind, self.push_height]), orientation_weight=0.0)
            if self.arm.grip[2] < self.push_height + 0.01:
                self._stage, self._waypoint = "push", self.arm.grip.copy()
        if self._stage == "push":
            # The fingers push the wall and hold it by friction, so the tray moves as the hand does: move
            # the hand by the tray's remaining error, at a speed that drops near the destination.
            desired = np.array([*(self.arm.grip[:2] + error), self.push_height])
            speed = min(self.speed, 0.3 * remaining + 0.0005)
            step = desired - self._waypoint
            self._waypoint = self._waypoint + step * min(1.0, speed / max(1e-9, float(np.linalg.norm(step))))
            return np.concatenate([self.arm.cartesian(self._waypoint, self.stiffness), [FINGERS_CLOSED] * 3])
        assert self._posture is not None
        return np.concatenate([self.arm.action(self._posture), [FINGERS_CLOSED] * 3])


class ScriptedPickPushPlace:
    """
    A fixed schedule for JacoPickPushPlace: the left arm pushes the tray to the centre (0.3, -0.03) while the
    right arm picks the block; once the tray has arrived (or by step 90), the right arm carries the block over the tray, beside
    its hidden centre cube, and lowers it onto the tray's floor.

    :param env: a JacoPickPushPlace env (wrapped or not)
    :param centre: where the tray is pushed
    """

    def __init__(self, env: Any, centre: tuple[float, float] = (0.3, -0.03)) -> None:
        self.env = env.unwrapped
        self.tray = position_of(self.env, "container")
        self.pick = ScriptedPick(self.env, arm="right")
        self.push = ScriptedPush(self.env, arm="left", destination=np.array([*centre, scene.OBJECT_Z]))
        self.place = ScriptedPlace(self.env, arm="right", goal=np.zeros(3))
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        self.pick.reset()
        self.push.reset()
        self.place.reset()
        self._placing = False

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        left = self.push()
        # the tray is where the push leaves it (near the centre, or wherever it is at step 90)
        arrived = np.linalg.norm(self.tray[:2] - self.push.destination[:2]) < 0.02 or self.pick.t >= 90
        if not self._placing and self.pick.closed and self.pick.t > 40 and arrived:
            self._placing = True
            # beside the centre cube (the block's 4 cm side along x), its bottom on the tray's floor
            self.place.goal = np.array([self.tray[0] + 0.06, self.tray[1], self.tray[2] + 0.015])
        right = self.place() if self._placing else self.pick()
        return np.concatenate([right, left])


class ScriptedBarMoving:
    """
    A fixed schedule for JacoBarMoving: each arm grasps the bar's end piece on its side; once both have
    closed, both carry their ends up 10 cm, 0.15 m towards the arms and down onto the table, along the same
    waypoints.

    :param env: a JacoBarMoving env (wrapped or not)
    :param lift: how high (m) the ends are carried
    :param speed: the waypoints' speed (m per env step)
    """

    def __init__(self, env: Any, lift: float = 0.1, speed: float = 0.006) -> None:
        self.env = env.unwrapped
        self.picks = [ScriptedPick(self.env, arm=arm, grasp=f"bar_{arm}", lift=0.0) for arm in scene.ARMS]
        self.ends = [position_of(self.env, f"bar_{arm}") for arm in scene.ARMS]
        self.lift, self.speed = lift, speed
        self.reset()

    def reset(self) -> None:
        """Start a new episode (call after ``env.reset``)."""
        for pick in self.picks:
            pick.reset()
        self._carries: list[Carry] | None = None
        self._stage = 0

    def __call__(self, obs: np.ndarray | None = None) -> np.ndarray:
        if self._carries is None:
            if not all(pick.closed for pick in self.picks):
                return np.concatenate([pick() for pick in self.picks])
            self._carries = [Carry(pick.arm, end, self.speed) for pick, end in zip(self.picks, self.ends, strict=True)]
            self._starts = [end.copy() for end in self.ends]
        up, move = np.array([0.0, 0.0, self.lift]), np.array([*bar_moving.MOVE, 0.0])
        offsets = (up, up + move, move)
        targets = [start + offsets[self._stage] for start in self._starts]
        if self._stage < 2 and all(c.arrived(t) for c, t in zip(self._carries, targets, strict=True)):
            self._stage += 1
        return np.concatenate([carry(target) for carry, target in zip(self._carries, targets, strict=True)])


def scripted_successes(env_id: str, script_class: type, seeds: Any, **env_kwargs: Any) -> int:
    """
    How many episodes a scripted controller solves (``info["is_success"]`` on the last step).

    :param env_id: a Jaco env id
    :param script_class: one of this module's controllers
    :param seeds: the reset seeds of the episodes
    :param env_kwargs: the env's arguments (``arm=...``)
    """
    env = gym.make(env_id, **env_kwargs)
    script = script_class(env)
    count = 0
    for seed in seeds:
        script.reset()  # it only forgets its plan, which its first call makes from the new start state
        count += run_episode(env, script, seed).success
    env.close()
    return count
