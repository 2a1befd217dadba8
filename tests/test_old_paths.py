"""Files saved before the package moved (commit 43bd910) still load: the old module paths they name resolve."""

import importlib
import pathlib

import numpy as np
import pytest
from stable_baselines3 import PPO, SAC
from toy_envs import register_toy_envs

from sb3_sbd import SACSBD
from sb3_sbd.common.latent_space import HybridBox
from sb3_sbd.common.moved_modules import MOVED_MODULES
from sb3_sbd.composition import MetaPolicy
from sb3_sbd.joint_sbd import MARLPolicy
from sb3_sbd.sac_sbd import SACSBDPolicy
from sb3_sbd.sac_sbd.buffers import LatentReplayBuffer

#: Made at commit 43bd910 by tiny runs (Pendulum-v1, HybridBandit, TwoPointReach-v0), with the predictions they gave.
DATA = pathlib.Path(__file__).resolve().parent / "data"
EXPECTED = np.load(DATA / "base_predictions.npz")


@pytest.mark.parametrize(("old", "new"), [(old, new) for old, new in MOVED_MODULES.items() if new is not None])
def test_an_old_path_is_the_new_module(old, new):
    assert importlib.import_module(old) is importlib.import_module(new)


def test_an_old_package_parents_its_moved_modules():
    from sb3_sbd.policies.sac_policy import SACSBDPolicy as old

    assert old is SACSBDPolicy


def test_sacsbd_zip_of_the_base_commit():
    model = SACSBD.load(DATA / "base_sacsbd.zip", device="cpu")
    assert type(model.policy) is SACSBDPolicy and model.replay_buffer_class is LatentReplayBuffer
    actions, _ = model.predict(EXPECTED["obs"], state=EXPECTED["z"], deterministic=True)
    np.testing.assert_array_equal(actions, EXPECTED["sac_actions"])


def test_meta_policy_zip_of_the_base_commit():
    model = PPO.load(DATA / "base_meta_ppo.zip", device="cpu")
    assert type(model.policy) is MetaPolicy and isinstance(model.action_space, HybridBox)
    actions, _ = model.predict(EXPECTED["bandit_obs"], deterministic=True)
    np.testing.assert_array_equal(actions, EXPECTED["meta_actions"])


def test_marl_zip_of_the_base_commit():
    register_toy_envs()  # the policy reads its agent layout from TwoPointReach-v0, as it was saved
    model = SAC.load(DATA / "base_sac_marl.zip", device="cpu")
    assert type(model.policy) is MARLPolicy
    actions, _ = model.predict(EXPECTED["marl_obs"], deterministic=True)
    np.testing.assert_array_equal(actions, EXPECTED["marl_actions"])
