"""Environment ids of sb3-sbd, registered with gymnasium on ``import sb3_sbd``."""

from gymnasium.envs.registration import register, registry

from sb3_sbd.envs.agents import AgentLayout, check_layout, get_agents, get_meta_obs_indices

__all__ = ["ENV_IDS", "AgentLayout", "check_layout", "get_agents", "get_meta_obs_indices", "register_envs"]

# id -> (entry point, max_episode_steps, kwargs)
_ENVS: dict[str, tuple[str, int, dict]] = {
    "JacoPick-v0": ("sb3_sbd.envs.jaco.pick:JacoPickEnv", 100, {}),
    "JacoPlaceCenter-v0": ("sb3_sbd.envs.jaco.place:JacoPlaceCenterEnv", 100, {}),
    "JacoPlaceTowardsArm-v0": ("sb3_sbd.envs.jaco.place:JacoPlaceTowardsArmEnv", 100, {}),
    "JacoPush-v0": ("sb3_sbd.envs.jaco.push:JacoPushEnv", 100, {}),
    "JacoPickPushPlace-v0": ("sb3_sbd.envs.jaco.pick_push_place:JacoPickPushPlaceEnv", 150, {}),
    "JacoBarMoving-v0": ("sb3_sbd.envs.jaco.bar_moving:JacoBarMovingEnv", 100, {}),
    "AntMove-v0": ("sb3_sbd.envs.ant.move:AntMoveEnv", 200, {}),
    "AntMoveUp-v0": ("sb3_sbd.envs.ant.move:AntMoveEnv", 200, {"direction": "up"}),
    "AntMoveDown-v0": ("sb3_sbd.envs.ant.move:AntMoveEnv", 200, {"direction": "down"}),
    "AntMoveLeft-v0": ("sb3_sbd.envs.ant.move:AntMoveEnv", 200, {"direction": "left"}),
    "AntMoveRight-v0": ("sb3_sbd.envs.ant.move:AntMoveEnv", 200, {"direction": "right"}),
    "AntPush-v0": ("sb3_sbd.envs.ant.push:AntPushEnv", 200, {}),
}
ENV_IDS = tuple(_ENVS)


def register_envs() -> None:
    """Register every env id with gymnasium (idempotent)."""
    for env_id, (entry_point, max_steps, kwargs) in _ENVS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps, kwargs=kwargs)
